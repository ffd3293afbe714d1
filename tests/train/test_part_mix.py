"""Body-part mixing of real training windows (train gan --part-mix)."""

import numpy as np
import pytest
import torch

from core.errors import DanceError
from core.skeleton import MID_HIP
from core.train.gan import GanTrainer
from core.train.part_mix import LOWER_BODY, UPPER_BODY, PartMixer, combine


def trial_windows(rng, count, facing, travel):
    """Windows of one 'trial': a body whose hip line has x-width `facing`, arms waving with
    a trial-specific phase, walking `travel` body units to the right over the window."""
    t = np.linspace(0, 1, 64)[:, None]
    out = []
    for _ in range(count):
        w = rng.normal(0, 0.02, (64, 25, 2))
        w[:, :, 1] += np.linspace(1.5, -1.5, 25)[None]  # joints stacked head to feet
        w[:, 9, 0] += facing / 2  # right hip
        w[:, 12, 0] -= facing / 2  # left hip
        w[:, UPPER_BODY, 0] += np.sin(6 * t + rng.uniform(0, 6))
        w[:, :, 0] += travel * t
        out.append(w - w[:1, MID_HIP:MID_HIP + 1])
    return np.stack(out)


def test_a_mix_is_one_windows_legs_and_path_under_the_other_windows_upper_body():
    rng = np.random.default_rng(0)
    upper, lower = trial_windows(rng, 1, 0.4, 0.0)[0], trial_windows(rng, 1, 0.4, 2.0)[0]
    mixed = combine(upper, lower)
    assert np.array_equal(mixed[:, LOWER_BODY], lower[:, LOWER_BODY])
    around_hip = lambda w: w[:, UPPER_BODY] - w[:, MID_HIP:MID_HIP + 1]  # noqa: E731
    assert np.allclose(around_hip(mixed), around_hip(upper))
    assert np.allclose(mixed[0, MID_HIP], 0.0)  # still starts at the origin
    assert mixed[-1, 1, 0] - mixed[0, 1, 0] == pytest.approx(2.0, abs=0.1)  # the neck travels with the legs


def test_mixing_takes_partners_of_another_trial_facing_alike_and_repeats_with_its_seed():
    rng = np.random.default_rng(1)
    windows = np.concatenate([trial_windows(rng, 6, 0.4, 0.0), trial_windows(rng, 6, 0.4, 1.0),
                              trial_windows(rng, 6, 0.05, -1.0),  # side-on
                              trial_windows(rng, 6, 0.4, 0.0)])  # another style, one trial
    styles = np.repeat([0, 0, 0, 1], 6)
    groups = np.repeat(["a", "b", "side", "lone"], 6)
    mixer = PartMixer(windows, styles, groups, [0, 1])
    assert mixer.mixed_styles == {0}  # one trial: nothing to mix with
    batch = np.array([0, 1, 2, 18, 19])
    out = mixer.mix(batch, 1.0, np.random.default_rng(5))
    again = mixer.mix(batch, 1.0, np.random.default_rng(5))
    assert np.array_equal(out, again)
    assert np.array_equal(out[3:], windows[[18, 19]])  # the single-trial style is left as it is
    for row, i in enumerate(batch[:3]):
        legs = out[row][:, LOWER_BODY]
        donors = [j for j in range(18) if np.array_equal(windows[j][:, LOWER_BODY], legs)]
        assert len(donors) == 1 and groups[donors[0]] == "b"  # another trial, facing alike (not side-on)
    untouched = mixer.mix(batch, 0.0, np.random.default_rng(5))
    assert np.array_equal(untouched, windows[batch])


def test_training_with_part_mixing_changes_what_the_discriminator_sees_and_checks_its_settings():
    torch.set_num_threads(1)
    rng = np.random.default_rng(2)
    windows = np.concatenate([trial_windows(rng, 4, 0.4, t) for t in (0.0, 1.0, 0.0, 1.0, 0.0, 1.0)]).astype(np.float32)
    styles = np.repeat([0, 0, 1, 1, 2, 2], 4)
    groups = np.repeat(np.arange(6), 4)
    config = {"seed": 3, "batch_size": 4, "windows_per_epoch": 8, "width": 0.25}
    plain = [real for real, *_ in GanTrainer(windows, styles, ["a", "b", "c"], config, groups=groups).epoch_batches(0)]
    mixed_trainer = GanTrainer(windows, styles, ["a", "b", "c"], dict(config, part_mix=1.0, part_mix_styles=["b"]),
                               groups=groups)
    mixed = [real for real, *_ in mixed_trainer.epoch_batches(0)]
    changed = [not np.allclose(p, m) for p, m in zip(np.concatenate(plain), np.concatenate(mixed))]
    batches = [styles for _, styles, *_ in mixed_trainer.epoch_batches(0)]
    assert np.array_equal(np.array(changed), np.concatenate(batches) == 1)  # exactly the windows of style b
    assert np.isfinite(list(mixed_trainer.train_epoch().values())).all()
    with pytest.raises(DanceError, match="trial"):
        GanTrainer(windows, styles, ["a", "b", "c"], dict(config, part_mix=0.5))
    with pytest.raises(DanceError, match="salsa"):
        GanTrainer(windows, styles, ["a", "b", "c"], dict(config, part_mix=0.5, part_mix_styles=["salsa"]),
                   groups=groups)
