"""The learned-feature protocol on constructed styles a classifier can tell apart:
arms waving at 1 Hz, a 2 Hz knee bounce, a side-to-side sway."""

import numpy as np
import pytest

pytest.importorskip("torch")

from core.metrics.learned import learned_metrics, split_by_group  # noqa: E402

FPS = 24.0
# a standing BODY_25 pose in body units (x right, y up, torso 1, mid-hip origin)
BASE = np.array([
    (0.0, 1.3), (0.0, 1.0), (-0.36, 0.94), (-0.4, 0.4), (-0.44, -0.1), (0.36, 0.94), (0.4, 0.4),
    (0.44, -0.1), (0.0, 0.0), (-0.2, 0.0), (-0.2, -0.9), (-0.2, -1.74), (0.2, 0.0), (0.2, -0.9),
    (0.2, -1.74), (-0.06, 1.38), (0.06, 1.38), (-0.14, 1.34), (0.14, 1.34), (0.24, -1.9),
    (0.32, -1.88), (0.2, -1.84), (-0.24, -1.9), (-0.32, -1.88), (-0.2, -1.84),
])
ARMS, LEGS = [3, 4, 6, 7], [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 12, 15, 16, 17, 18]


def window(style, rng):
    t = np.arange(64) / FPS
    phase, amp = rng.uniform(0, 2 * np.pi), rng.uniform(0.7, 1.3)
    w = np.repeat(BASE[None], 64, axis=0).copy()
    if style == 0:
        w[:, ARMS, 1] += 0.5 * amp * np.sin(2 * np.pi * 1.0 * t + phase)[:, None]
    elif style == 1:
        w[:, LEGS, 1] += 0.25 * amp * np.abs(np.sin(2 * np.pi * 1.0 * t + phase))[:, None]
    else:
        w[:, :, 0] += 0.4 * amp * np.sin(2 * np.pi * 0.5 * t + phase)[:, None]
    return w + rng.normal(scale=0.02, size=w.shape)


def dataset(per_style, seed):
    rng = np.random.default_rng(seed)
    styles = np.repeat(np.arange(3), per_style)
    return {"windows": np.stack([window(s, rng) for s in styles]), "styles": styles,
            "groups": np.arange(len(styles))}


def test_split_keeps_clips_together_and_covers_every_style():
    styles = np.repeat([0, 1], [20, 8])
    groups = np.repeat(np.arange(7), 4)
    parts = split_by_group(styles, groups, seed=0)
    assert sorted(np.concatenate(parts).tolist()) == list(range(28))
    for p in parts:
        assert set(styles[p]) == {0, 1}
    # style 0 has 5 clips: each lies whole in one part; style 1 has only 2 clips, so it
    # is cut into runs of windows to reach every part
    for g in range(5):
        assert sum(np.isin(np.nonzero(groups == g)[0], p).any() for p in parts) == 1


def test_matching_generator_beats_a_mislabelled_one():
    names = ["wave", "bounce", "sway"]
    real = dataset(28, seed=0)
    good = dataset(12, seed=1)
    bad = dict(good, styles=(good["styles"] + 1) % 3)  # every clip labelled with the wrong style
    res_good, feats = learned_metrics(real, good, names, repeats=1, seed=0, epochs=8, progress=lambda m: None)
    res_bad, _ = learned_metrics(real, bad, names, repeats=1, seed=0, epochs=8, progress=lambda m: None)
    assert res_good["average"]["real_accuracy"]["mean"] > 0.9
    assert res_good["average"]["gan_test"]["mean"] > 0.9
    assert res_good["average"]["gan_train"]["mean"] > 0.9
    assert res_bad["average"]["gan_test"]["mean"] < 0.2
    assert res_good["average"]["fid"]["mean"] < res_bad["average"]["fid"]["mean"]
    assert set(res_good["per_style"]) == set(names)
    assert feats["generated"].shape[0] == len(good["styles"])


def test_repeats_are_checkpointed_and_resumed(tmp_path):
    names = ["wave", "bounce", "sway"]
    real, gen = dataset(10, seed=0), dataset(6, seed=1)
    ckpt = str(tmp_path / "ckpt")
    messages = []
    one, _ = learned_metrics(real, gen, names, repeats=1, seed=0, epochs=2, progress=messages.append, checkpoint=ckpt)
    two, _ = learned_metrics(real, gen, names, repeats=2, seed=0, epochs=2, progress=messages.append, checkpoint=ckpt)
    assert any("resuming after 1 finished repeats" in m for m in messages)
    assert two["per_repeat"][0] == one["per_repeat"][0]
    assert two["average"]["fid"]["n"] == 2
