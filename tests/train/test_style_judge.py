"""The style judge behind `train gan --style-weight`: it tells styles apart, is the same for
the same seed, cannot be won with jitter, and its loss trains and resumes; the adversarial
one (`--judge-mode adversarial`) also learns to spot generated clips during the run."""

import numpy as np
import pytest
import torch
from support import STANDING

from core.errors import DanceError
from core.train.gan import GanTrainer, limb_noise, load_checkpoint, save_checkpoint
from core.train.style_judge import add_generated_class, judge_accuracy, judge_input, train_judge

BODY = (STANDING[:, [0, 2]] / 0.5).astype(np.float32)  # front view, torso lengths


def waving(count, seed):
    """Windows of 3 styles: both wrists wave at a style's own tempo and height."""
    rng = np.random.default_rng(seed)
    styles = np.arange(count) % 3
    t = np.arange(64)[None, :]
    phase = rng.uniform(0, 2 * np.pi, (count, 1))
    wave = np.sin(2 * np.pi * (0.03 + 0.04 * styles[:, None]) * t + phase)
    windows = np.repeat(BODY[None, None], 64, axis=1).repeat(count, axis=0)
    for wrist in (4, 7):
        windows[:, :, wrist, 1] += (0.3 + 0.2 * styles[:, None]) * wave
    windows += rng.normal(0, 0.02, windows.shape)
    return windows.astype(np.float32), styles


def test_judge_tells_styles_apart_is_seeded_frozen_and_leaves_the_random_stream_alone():
    torch.set_num_threads(1)
    windows, styles = waving(90, seed=0)
    torch.manual_seed(123)
    expected_next = torch.rand(3)
    torch.manual_seed(123)
    judge = train_judge(windows, styles, 3, seed=5, epochs=4, batch=16)
    assert torch.equal(torch.rand(3), expected_next)
    held_out, held_styles = waving(45, seed=1)
    assert min(judge_accuracy(judge, held_out, held_styles).values()) >= 0.9
    assert not any(p.requires_grad for p in judge.parameters()) and not judge.training
    again = train_judge(windows, styles, 3, seed=5, epochs=4, batch=16)
    for a, b in zip(judge.state_dict().values(), again.state_dict().values()):
        assert torch.equal(a, b)


def test_judge_does_not_see_frame_to_frame_jitter():
    still = torch.from_numpy(np.repeat(BODY[None, None], 64, axis=1))
    wrist = torch.zeros(1, 1, 25, 2)
    wrist[0, 0, 4] = 1.0
    alternating = torch.tensor([1.0, -1.0]).repeat(32)[None, :, None, None] * wrist
    slow = torch.sin(torch.arange(64) * 2 * np.pi / 32)[None, :, None, None] * wrist
    base = judge_input(torch, still)
    jitter_response = (judge_input(torch, still + 0.1 * alternating) - base).abs().mean()
    slow_response = (judge_input(torch, still + 0.1 * slow) - base).abs().mean()
    assert jitter_response < 0.1 * slow_response


def oscillation_response(input_filter, hz, fps=24):
    """Mean change of the judge's input when one wrist oscillates at `hz` by 0.1 body units."""
    still = torch.from_numpy(np.repeat(BODY[None, None], 96, axis=1))
    wave = torch.zeros(1, 96, 25, 2)
    wave[0, :, 4, 0] = 0.1 * torch.cos(torch.arange(96) * 2 * np.pi * hz / fps)
    base = judge_input(torch, still, input_filter)
    return (judge_input(torch, still + wave, input_filter) - base)[..., 4:-4].abs().mean()


def test_binomial_filter_blocks_the_jitter_band_that_box4_lets_through():
    # box4's side lobe passes 8-10 Hz at about a quarter, folded to 2-4 Hz by taking every
    # 2nd frame: the shipped model's raw output has much of its motion there
    for hz in (9, 10):
        assert oscillation_response("binomial", hz) < 0.05 * oscillation_response("binomial", 2)
        assert oscillation_response("box4", hz) > 0.15 * oscillation_response("box4", 2)
    assert oscillation_response("binomial", 4) > 0.5 * oscillation_response("binomial", 2)


def test_unknown_judge_filter_is_a_clear_error():
    with pytest.raises(DanceError, match="unknown style judge filter 'sinc'.*binomial"):
        judge_input(torch, torch.zeros(1, 8, 25, 2), "sinc")


def test_judge_needs_two_styles():
    windows, _ = waving(12, seed=0)
    with pytest.raises(DanceError, match="at least 2 styles"):
        train_judge(windows, np.zeros(12, dtype=np.int64), 3, seed=0)


CONFIG = {"seed": 2, "batch_size": 6, "windows_per_epoch": 24, "width": 0.25, "candidates": 2, "style_weight": 5.0}


@pytest.mark.parametrize("settings", [{}, {"judge_filter": "binomial", "jerk_weight": 1.0, "spectrum_weight": 1.0},
                                      {"judge_mode": "adversarial"}])
def test_style_loss_is_trained_saved_and_resumed_identically(tmp_path, settings):
    torch.set_num_threads(1)
    windows, styles = waving(60, seed=2)
    names = ["a", "b", "c"]
    config = dict(CONFIG, **settings)
    straight = GanTrainer(windows, styles, names, config)
    straight.train_style_judge()
    judge_before = [v.clone() for v in straight.judge.state_dict().values()]
    first = straight.train_epoch()
    assert "style" in first
    for _ in range(3):
        last = straight.train_epoch()
    assert last["style"] < first["style"]

    interrupted = GanTrainer(windows, styles, names, config)
    interrupted.train_style_judge()
    interrupted.train_epoch()
    interrupted.train_epoch()
    save_checkpoint(interrupted, tmp_path)
    resumed = GanTrainer(windows, styles, names, config)
    resumed.load_state(load_checkpoint(str(tmp_path)))  # the judge comes from the checkpoint, not retrained
    resumed.train_epoch()
    resumed.train_epoch()
    for a, b in zip(straight.G.state_dict().values(), resumed.G.state_dict().values()):
        assert torch.equal(a, b)
    for a, b in zip(straight.judge.state_dict().values(), resumed.judge.state_dict().values()):
        assert torch.equal(a, b)
    judge_moved = any(not torch.equal(a, b) for a, b in zip(judge_before, straight.judge.state_dict().values()))
    assert judge_moved == (config.get("judge_mode") == "adversarial")


def test_resuming_a_run_without_a_judge_with_style_weight_is_a_clear_error():
    windows, styles = waving(12, seed=0)
    plain = GanTrainer(windows, styles, ["a", "b", "c"], dict(CONFIG, style_weight=0.0))
    with pytest.raises(DanceError, match="without --style-weight"):
        GanTrainer(windows, styles, ["a", "b", "c"], CONFIG).load_state(plain.state())


def test_adversarial_judge_starts_as_the_real_classifier_and_learns_to_spot_generated_clips():
    torch.set_num_threads(1)
    windows, styles = waving(60, seed=2)
    names = ["a", "b", "c"]
    trainer = GanTrainer(windows, styles, names, dict(CONFIG, judge_mode="adversarial"))
    real_only = train_judge(windows, styles, 3, seed=CONFIG["seed"], augment=limb_noise)  # as the run trains it
    trainer.train_style_judge()
    clips = torch.from_numpy(windows[:12])
    with torch.no_grad():
        logits = trainer.judge(clips)
        assert logits.shape == (12, 4)
        assert torch.allclose(logits[:, :3], real_only(clips), atol=1e-5) and torch.all(logits[:, 3] == 0)

    def generated_share():
        """The judge's mean probability of "generated" on fresh generated clips and on real ones."""
        from core.motion.latent import sample_gp_noise

        noise = torch.from_numpy(sample_gp_noise(4, trainer.G.noise_channels, rng=np.random.default_rng(9), batch=12))
        with trainer.search_mode():
            fake = trainer.G(noise, torch.from_numpy(styles[:12])[:, None].expand(12, 4))
            return (trainer.judge(fake).softmax(1)[:, 3].mean().item(),
                    trainer.judge(clips).softmax(1)[:, 3].mean().item())

    fake_before, _ = generated_share()
    for _ in range(3):
        losses = trainer.train_epoch()
    fake_after, real_after = generated_share()
    assert "judge" in losses and "style" in losses
    assert fake_after > 2 * fake_before and fake_after > 2 * real_after
    # counted over all 4 classes: a real clip called "generated" is a miss
    assert min(judge_accuracy(trainer.judge, *waving(45, seed=1)).values()) >= 0.9


def test_adversarial_judge_needs_the_style_term(tmp_path):
    import os
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    cmd = [sys.executable, "-m", "core", "train", "gan", "--data", str(tmp_path), "--out", str(tmp_path / "run"),
           "--judge-mode", "adversarial"]
    r = subprocess.run(cmd, cwd=root, env=dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=root),
                       capture_output=True, text=True, timeout=300)
    assert r.returncode != 0 and "Traceback" not in r.stderr
    assert "--judge-mode" in r.stderr and "--style-weight" in r.stderr
