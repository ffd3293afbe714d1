import json
import os
import socket
import subprocess
import sys

import numpy as np
import pytest
import torch
from support import paper_layout_dataset, tiny_data

from core.errors import DanceError
from core.skeleton import JOINT_INDEX
from core.train.gan import (
    ANCHOR_LEG_JOINTS,
    BODY_BONES,
    EXCURSION_JOINTS,
    FEET_TERM_JOINTS,
    FEET_TERM_SPANS,
    ORIENTATION_BONES,
    GanTrainer,
    balanced_indices,
    band_shares,
    body_mismatch,
    anchored_bones,
    anchored_leg_joints,
    body_term_spans,
    bone_statistics,
    contact_mismatch,
    excursion_mismatch,
    feet_hold,
    feet_mismatch,
    feet_statistics,
    foot_slide,
    jerk_mismatch,
    jerk_power,
    kinetic_mismatch,
    kinetic_statistics,
    load_checkpoint,
    motion_mismatch,
    novelty_shortfall,
    orientation_histograms,
    orientation_mismatch,
    rigidity_mismatch,
    save_checkpoint,
    style_motion_reference,
    style_novelty_references,
    style_orientation_quantiles,
    style_rigidity_quantiles,
    spectrum_mismatch,
    speed_spread_mismatch,
    style_speed_quantiles,
    style_bone_quantiles,
    style_feet_quantiles,
    style_contact_shares,
    style_excursion_quantiles,
    style_kinetic_quantiles,
    style_spectra,
    velocity_band_power,
)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


CONFIG = {"seed": 3, "batch_size": 4, "windows_per_epoch": 8, "width": 0.25}


def test_training_lowers_the_l1_term():
    torch.set_num_threads(1)
    windows, styles = tiny_data()
    trainer = GanTrainer(windows, styles, ["a", "b", "c"], dict(CONFIG, windows_per_epoch=16))
    first = trainer.train_epoch()["l1"]
    for _ in range(4):
        last = trainer.train_epoch()["l1"]
    assert last < 0.85 * first


def test_resume_reproduces_the_same_weights(tmp_path):
    torch.set_num_threads(1)
    windows, styles = tiny_data(1)
    straight = GanTrainer(windows, styles, ["a", "b", "c"], CONFIG)
    for _ in range(3):
        straight.train_epoch()

    interrupted = GanTrainer(windows, styles, ["a", "b", "c"], CONFIG)
    interrupted.train_epoch()
    save_checkpoint(interrupted, tmp_path)
    del interrupted
    resumed = GanTrainer(windows, styles, ["a", "b", "c"], CONFIG)
    resumed.load_state(load_checkpoint(str(tmp_path)))
    assert resumed.epoch == 1
    resumed.train_epoch()
    resumed.train_epoch()
    for (name, a), b in zip(straight.G.state_dict().items(), resumed.G.state_dict().values()):
        assert torch.equal(a, b), name
    for a, b in zip(straight.D.state_dict().values(), resumed.D.state_dict().values()):
        assert torch.equal(a, b)


def test_class_balanced_sampling():
    styles = np.array([0] * 1000 + [1] * 50 + [2] * 10)
    idx = balanced_indices(np.random.default_rng(0), styles, 3, 3000)
    counts = np.bincount(styles[idx], minlength=3)
    assert (np.abs(counts - 1000) < 100).all()


def test_diverging_loss_is_an_error_not_a_skip():
    from core.errors import DanceError

    windows, styles = tiny_data()
    windows[:] = np.nan
    trainer = GanTrainer(windows, styles, ["a", "b", "c"], CONFIG)
    with pytest.raises(DanceError, match="diverged"):
        trainer.train_epoch()


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("judge_mode", [[], ["adversarial"]], ids=["no_judge", "adversarial_judge"])
def test_ddp_one_step_with_two_cpu_processes(tmp_path, judge_mode):
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=ROOT)
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node=2", "--master_addr=127.0.0.1",
           f"--master_port={_free_port()}", os.path.join(ROOT, "tests", "ddp_one_step.py"), str(tmp_path), *judge_mode]
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    a, b = np.load(tmp_path / "rank0.npy"), np.load(tmp_path / "rank1.npy")
    assert np.array_equal(a, b)  # gradients were averaged: both ranks hold the same model (and judge)


def test_nearest_reconstruction_rewards_covering_the_real_clips_not_their_mean():
    windows, styles = tiny_data()
    trainer = GanTrainer(windows, styles, ["a", "b", "c"], dict(CONFIG, reconstruction="nearest"))
    real = torch.from_numpy(windows[:6])
    same = torch.zeros(6, dtype=torch.long)
    covering = real[torch.tensor([1, 0, 3, 2, 5, 4])]  # every real clip has an exact generated match
    collapsed = real.median(dim=0).values.expand_as(real)  # one clip, the minimiser of random pairing
    assert trainer.reconstruction(covering, real, same) < 1e-6
    assert trainer.reconstruction(collapsed, real, same) > 0.1
    # clips of another style are never matched
    assert trainer.reconstruction(covering, real, torch.tensor([0, 1, 0, 1, 0, 1])) > 0.1
    paired = GanTrainer(windows, styles, ["a", "b", "c"], dict(CONFIG, reconstruction="paired"))
    assert paired.reconstruction(covering, real, same) > paired.reconstruction(collapsed, real, same)


def test_candidate_search_picks_the_closest_sample_and_leaves_the_generator_untouched():
    from core.motion.latent import sample_gp_noise

    torch.set_num_threads(1)
    windows, styles = tiny_data()
    trainer = GanTrainer(windows, styles, ["a", "b", "c"], dict(CONFIG, candidates=5))
    trainer.G.train()
    noise = torch.from_numpy(sample_gp_noise(4, trainer.G.noise_channels, rng=np.random.default_rng(0), batch=2 * 5))
    step_styles = torch.tensor([[0] * 4, [2] * 4])
    before = {k: v.clone() for k, v in trainer.G.state_dict().items()}
    with trainer.search_mode():
        clips = trainer.G(noise, step_styles.repeat_interleave(5, dim=0)).view(2, 5, 64, 25, 2)
    real = torch.stack([clips[0, 3], clips[1, 1]]) + 1e-4  # close to candidates 3 and 1
    picked = trainer.closest_candidates(noise, real, step_styles)
    assert torch.equal(picked, noise.view(2, 5, *noise.shape[1:])[torch.tensor([0, 1]), torch.tensor([3, 1])])
    for k, v in trainer.G.state_dict().items():  # no running statistic moved
        assert torch.equal(v, before[k]), k
    assert all(m.training for m in trainer.G.modules() if isinstance(m, torch.nn.Dropout))  # dropout back on


def test_training_with_candidates_lowers_the_l1_term_and_resumes_identically(tmp_path):
    torch.set_num_threads(1)
    windows, styles = tiny_data(2)
    config = dict(CONFIG, windows_per_epoch=16, candidates=4, d_optimizer="adam")
    trainer = GanTrainer(windows, styles, ["a", "b", "c"], config)
    assert isinstance(trainer.d_opt, torch.optim.Adam)
    first = trainer.train_epoch()["l1"]
    save_checkpoint(trainer, tmp_path)
    for _ in range(4):
        last = trainer.train_epoch()["l1"]
    assert last < 0.85 * first
    resumed = GanTrainer(windows, styles, ["a", "b", "c"], config)
    resumed.load_state(load_checkpoint(str(tmp_path)))
    for _ in range(4):
        resumed.train_epoch()
    for a, b in zip(trainer.G.state_dict().values(), resumed.G.state_dict().values()):
        assert torch.equal(a, b)


def test_train_gan_command_keeps_epochs_logs_and_resumes(tmp_path):
    paper_layout_dataset(tmp_path / "data")
    out = tmp_path / "run"
    base = [sys.executable, "-m", "core", "train", "gan", "--data", str(tmp_path / "data"), "--out", str(out),
            "--batch-size", "4", "--windows-per-epoch", "8", "--width", "0.25", "--threads", "1",
            "--candidates", "2", "--keep-every", "1", "--style-weight", "1"]
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=ROOT)
    r = subprocess.run(base + ["--epochs", "1"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    again = subprocess.run(base + ["--epochs", "2"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert again.returncode != 0 and "--resume" in again.stderr and "Traceback" not in again.stderr
    r = subprocess.run(base + ["--epochs", "2", "--resume"], cwd=ROOT, env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(out / "epochs")) == ["ep1.pt", "ep2.pt"]
    log = [json.loads(line) for line in open(out / "log.jsonl")]
    assert set(log[0]["style_judge_val_recall"]) == {"ballet", "michael", "salsa"}  # trained once, not on resume
    log = log[1:]
    assert [rec["epoch"] for rec in log] == [1, 2] and "val" in log[-1] and "style" in log[-1]
    assert "judge" in load_checkpoint(str(out))
    assert load_checkpoint(str(out / "epochs" / "ep1.pt"))["epoch"] == 1
    assert load_checkpoint(str(out))["config"]["styles"] == ["ballet", "michael", "salsa"]
    # the held-out clips are the matched rule's; resuming on another split is refused; the export says which
    assert load_checkpoint(str(out))["config"]["split"] == "matched"
    r = subprocess.run(base + ["--epochs", "3", "--resume", "--split", "random"], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode != 0 and "different settings" in r.stderr and "split" in r.stderr
    assert "Traceback" not in r.stderr
    r = subprocess.run([sys.executable, "-m", "core", "export", str(out), "--out", str(tmp_path / "g.npz")],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    from core.metrics.real_data import training_split
    from core.motion.runtime import GeneratorRuntime

    assert training_split(GeneratorRuntime.load(str(tmp_path / "g.npz")).meta) == "matched"
    assert training_split({"training": {"seed": 0}}) == "random"  # exported before the rule was recorded


def test_resuming_with_another_architecture_is_a_clear_error():
    from core.errors import DanceError

    windows, styles = tiny_data()
    v3 = GanTrainer(windows, styles, ["a", "b", "c"], dict(CONFIG, architecture=3))
    assert any(name.endswith("node_gain") for name in v3.G.state_dict())
    with pytest.raises(DanceError, match="architecture 3.*--architecture 3"):
        GanTrainer(windows, styles, ["a", "b", "c"], CONFIG).load_state(v3.state())


def test_progress_in_a_log_file_is_one_line_a_minute_not_carriage_returns():
    import io

    from core.train.gan import Progress

    stream = io.StringIO()
    progress = Progress(100, stream=stream)
    for step in range(1, 51):
        progress.update(1, step, {"l1": 0.5})
    progress.update(1, 50, {"l1": 0.4}, final=True)
    lines = stream.getvalue().splitlines()
    assert "\r" not in stream.getvalue() and len(lines) == 2
    assert lines[0].startswith("epoch 1 [") and "1/100" in lines[0] and "l1 0.400" in lines[1]


def test_style_weight_with_one_style_is_one_clear_line(tmp_path):
    paper_layout_dataset(tmp_path / "data")
    cmd = [sys.executable, "-m", "core", "train", "gan", "--data", str(tmp_path / "data"), "--styles", "salsa",
           "--out", str(tmp_path / "run"), "--epochs", "1", "--width", "0.25", "--threads", "1",
           "--style-weight", "2"]
    r = subprocess.run(cmd, cwd=ROOT, env=dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=ROOT),
                       capture_output=True, text=True, timeout=300)
    assert r.returncode != 0 and "Traceback" not in r.stderr
    assert "--style-weight" in r.stderr and "salsa" in r.stderr


def test_jerk_term_is_zero_for_the_real_jerk_and_grows_with_jitter_and_with_stillness():
    windows, _ = tiny_data(count=4)
    real = torch.from_numpy(windows)
    assert jerk_mismatch(torch, real, real).item() == 0.0
    alternating = torch.tensor([1.0, -1.0]).repeat(32)[None, :, None, None]
    small = jerk_mismatch(torch, real + 0.01 * alternating, real).item()
    large = jerk_mismatch(torch, real + 0.05 * alternating, real).item()
    assert 0 < small < large
    # a frozen dance is penalised too: a one-sided term let the generator stand still
    still = real[:, :1].expand_as(real)
    assert jerk_mismatch(torch, still, real).item() > 1.0


def trained_with_and_without(extra, epochs):
    """Two tiny trainers, the second with the `extra` settings, trained side by side: their last
    epoch's losses and their clips for the same 16 noise draws."""
    torch.set_num_threads(1)
    from core.motion.latent import sample_gp_noise

    windows, styles = tiny_data(count=48)
    config = dict(CONFIG, windows_per_epoch=16, candidates=2)
    plain = GanTrainer(windows, styles, ["a", "b", "c"], config)
    other = GanTrainer(windows, styles, ["a", "b", "c"], dict(config, **extra))
    for _ in range(epochs):
        losses_plain, losses_other = plain.train_epoch(), other.train_epoch()
    noise = torch.from_numpy(sample_gp_noise(4, plain.G.noise_channels, rng=np.random.default_rng(0), batch=16))
    step_styles = torch.from_numpy(styles[:16])[:, None].expand(16, 4)
    with plain.search_mode(), other.search_mode():
        return losses_plain, losses_other, plain.G(noise, step_styles), other.G(noise, step_styles)


def test_training_with_the_jerk_term_lowers_the_generated_jerk():
    losses_plain, losses, plain, smooth = trained_with_and_without({"jerk_weight": 20.0}, epochs=4)
    assert "jerk" in losses and "jerk" not in losses_plain
    assert jerk_power(smooth).mean().item() < 0.5 * jerk_power(plain).mean().item()  # measured 0.33


def test_motion_term_is_zero_for_real_motion_and_grows_when_the_dance_shrinks_or_shakes():
    windows, styles = tiny_data(count=12)
    reference = style_motion_reference(torch, windows, styles, 3)
    real, labels = torch.from_numpy(windows), torch.from_numpy(styles)
    assert motion_mismatch(torch, real, labels, reference).item() == pytest.approx(0.0, abs=1e-5)
    centre = real.mean(dim=1, keepdim=True)
    assert motion_mismatch(torch, centre + 0.5 * (real - centre), labels, reference).item() == pytest.approx(
        np.log(2.0), rel=1e-3)  # half the speed and half the amplitude
    alternating = torch.tensor([1.0, -1.0]).repeat(32)[None, :, None, None]
    assert motion_mismatch(torch, real + 0.05 * alternating, labels, reference).item() > 0.2


def test_training_with_the_motion_term_moves_the_dance_at_the_real_speed():
    losses_plain, losses, plain, moved = trained_with_and_without({"motion_weight": 200.0}, epochs=6)
    assert "motion" in losses and "motion" not in losses_plain
    windows, styles = tiny_data(count=48)
    reference = style_motion_reference(torch, windows, styles, 3)
    labels = torch.from_numpy(styles[:16])
    before = motion_mismatch(torch, plain, labels, reference).item()
    after = motion_mismatch(torch, moved, labels, reference).item()
    assert after < before - 0.2, (before, after)


def bimodal_style(count=40, seed=0):
    """One style whose clips either stand nearly still or move a lot (like real pop), as
    (windows, styles); and clips that all move at one moderate speed, with the same mean."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 2 * np.pi, 64)[None, :, None, None]
    phase = rng.uniform(0, 6, (count, 1, 25, 2))
    gain = np.where(np.arange(count) % 4 == 0, 1.0, 0.02)[:, None, None, None]  # a quarter of the clips move
    windows = (gain * np.sin(t + phase)).astype(np.float32)
    even = (gain.mean() * np.sin(t + phase)).astype(np.float32)
    return windows, np.zeros(count, dtype=np.int64), even


def test_spread_term_tells_moving_in_every_clip_from_moving_in_a_few():
    windows, styles, even = bimodal_style()
    quantiles = style_speed_quantiles(torch, windows, styles, 1)
    labels = torch.from_numpy(styles)
    real, moderate = torch.from_numpy(windows), torch.from_numpy(even).requires_grad_(True)
    same_mean = style_motion_reference(torch, windows, styles, 1)
    # the motion term (batch means) barely tells them apart; the spread term does
    assert abs(motion_mismatch(torch, real, labels, same_mean).item()
               - motion_mismatch(torch, moderate, labels, same_mean).item()) < 0.1
    assert speed_spread_mismatch(torch, real, labels, quantiles).item() < 0.05
    spread = speed_spread_mismatch(torch, moderate, labels, quantiles)
    assert spread.item() > 1.0
    spread.backward()
    assert torch.isfinite(moderate.grad).all() and moderate.grad.abs().sum() > 0
    one_clip = speed_spread_mismatch(torch, real[:1], labels[:1], quantiles)
    assert one_clip.item() == 0.0  # one clip of a style has no spread to compare


def test_training_with_the_spread_term_reports_it_and_stays_finite():
    losses_plain, losses, _, spread = trained_with_and_without({"spread_weight": 10.0}, epochs=1)
    assert "spread" in losses and "spread" not in losses_plain
    assert np.isfinite(losses["spread"]) and torch.isfinite(spread).all()


def test_kinetic_features_are_the_checks_own():
    from core.metrics.kinetic import kinetic_features

    windows, _ = tiny_data(4, count=3)
    ours = kinetic_statistics(torch, torch.from_numpy(windows).double(), 24.0).numpy()
    check = np.stack([kinetic_features(w, 24.0) for w in windows])
    assert np.allclose(np.exp(ours) - 1e-4, check, rtol=1e-6, atol=1e-9)


def test_kinetic_term_tells_the_real_spread_from_moderate_shaking_shrunken_or_turned_motion():
    windows, styles, even = bimodal_style(count=64)
    quantiles = style_kinetic_quantiles(torch, windows, styles, 1, 24.0)
    labels = torch.from_numpy(styles)
    real = torch.from_numpy(windows)
    assert kinetic_mismatch(torch, real, labels, quantiles, 24.0).item() < 0.1
    rng = np.random.default_rng(0)
    shaking = real + torch.from_numpy(rng.normal(0, 0.01, windows.shape).astype(np.float32))
    for other in (torch.from_numpy(even), shaking, 0.5 * real, real * torch.tensor([0.5, 1.0])):
        other = other.clone().requires_grad_(True)
        term = kinetic_mismatch(torch, other, labels, quantiles, 24.0)
        assert term.item() > 0.3  # real: 0.03
        term.backward()
        assert torch.isfinite(other.grad).all() and other.grad.abs().sum() > 0
    assert kinetic_mismatch(torch, real[:1], labels[:1], quantiles, 24.0).item() == 0.0


def standing_clip(frames=64):
    """A (1, frames, 25, 2) figure: every joint at its height, feet on the floor (y = 0)."""
    pose = np.zeros((25, 2), np.float32)
    pose[:, 1] = np.linspace(3.0, 0.5, 25)
    for joint in (11, 14, 19, 20, 21, 22, 23, 24):  # ankles, toes and heels
        pose[joint, 1] = 0.0
    return torch.from_numpy(np.repeat(pose[None, None], frames, axis=1))


def test_contact_term_counts_feet_sliding_on_the_floor_not_feet_that_stand_or_fly():
    glide = torch.linspace(0, 3, 64)[None, :, None]  # 3 torso lengths in 64 frames: 0.048 a frame
    still = standing_clip()
    sliding = still.clone()
    sliding[..., 0] += glide
    flying = still.clone()
    swing = [14, 19, 20, 21]  # the left foot, lifted 0.5 torso lengths and swinging
    flying[:, :, swing, 1] += 0.5
    flying[:, :, swing, 0] += glide
    assert foot_slide(torch, still, 24.0).item() == 0.0
    assert foot_slide(torch, flying, 24.0).item() < 1e-3
    sliding.requires_grad_(True)
    term = foot_slide(torch, sliding, 24.0)
    assert term.item() > 0.5  # ~0.9 of the skating speed over the limit, every contact frame
    term.backward()
    assert torch.isfinite(sliding.grad).all() and sliding.grad.abs().sum() > 0


def test_contact_term_has_a_floor_so_never_standing_is_no_way_out():
    """Half the real clips stand on both feet: real motion costs nothing, a dance always on its
    toes (heels up, no contact) pays the whole floor, and the gradient lowers the heels."""
    still = standing_clip()
    on_toes = still.clone()
    on_toes[:, :, [21, 24], 1] += 0.2  # both heels a fifth of a torso up
    real = torch.cat([still, on_toes]).numpy()
    shares = style_contact_shares(torch, real, np.array([0, 0]), 1)
    assert shares[0].item() == pytest.approx(0.5, abs=0.02)
    labels = torch.zeros(2, dtype=torch.long)
    assert contact_mismatch(torch, torch.from_numpy(real), labels, shares, 24.0).item() < 0.01
    never = torch.cat([on_toes, on_toes]).requires_grad_(True)
    term = contact_mismatch(torch, never, labels, shares, 24.0)
    assert term.item() > 0.95
    term.backward()
    assert never.grad[:, :, [21, 24], 1].sum() > 0  # raising the heels more would cost: lower them


def test_training_with_the_kinetic_and_contact_terms_reports_them_and_stays_finite():
    losses_plain, losses, _, moved = trained_with_and_without({"kinetic_weight": 10.0, "contact_weight": 10.0},
                                                              epochs=1)
    assert {"kinetic", "contact"} <= set(losses) and not {"kinetic", "contact"} & set(losses_plain)
    assert np.isfinite(losses["kinetic"]) and np.isfinite(losses["contact"]) and torch.isfinite(moved).all()


def test_novelty_margin_is_how_far_one_trial_is_from_the_others():
    rng = np.random.default_rng(0)
    windows = rng.normal(0, 1, (12, 8, 25, 2)).astype(np.float32)
    styles = np.array([0] * 8 + [1] * 4)
    groups = np.array(["a"] * 4 + ["b"] * 4 + ["c"] * 4)  # style 1 has one trial: no margin, no bank
    banks, margins = style_novelty_references(torch, windows, styles, groups, 2, quantile=0.5)
    flat = (windows - windows[:, :, 8:9]).reshape(12, -1).astype(np.float64)  # every frame about its mid-hip
    across = [np.sqrt(((flat[i] - flat[:8][np.arange(8) // 4 != i // 4]) ** 2).mean(axis=1)).min() for i in range(8)]
    assert margins[0] == pytest.approx(np.median(across), rel=1e-4)
    assert banks[0].shape == (8, 8 * 50) and banks[1] is None and margins[1] == 0.0


def test_novelty_term_scores_copies_even_travelling_not_other_poses_and_pushes_copies_away():
    rng = np.random.default_rng(1)
    windows = rng.normal(0, 1, (6, 8, 25, 2)).astype(np.float32)
    banks, margins = style_novelty_references(torch, windows, np.zeros(6, int), np.arange(6) // 2, 1, quantile=0.5)
    styles = torch.zeros(2, dtype=torch.long)
    near_copies = torch.from_numpy(windows[:2] + 0.01 * rng.normal(0, 1, (2, 8, 25, 2)).astype(np.float32))
    far = torch.from_numpy(windows[:2].copy())
    far[:, :, :8] *= 10.0  # another pose: every joint above the hips far out
    travelled = torch.from_numpy(windows[:2] + 0.01 * rng.normal(0, 1, (2, 8, 25, 2)).astype(np.float32))
    travelled += torch.linspace(0, 40, 8)[None, :, None, None]  # the same dance travelling is still a copy
    near_copies.requires_grad_(True)
    term = novelty_shortfall(torch, near_copies, styles, banks, margins)
    assert term.item() > 0.9
    assert novelty_shortfall(torch, far, styles, banks, margins).item() == 0.0
    assert novelty_shortfall(torch, travelled, styles, banks, margins).item() > 0.9
    term.backward()
    step = near_copies - 0.5 * near_copies.grad  # a gradient step moves the clips off their training windows
    assert novelty_shortfall(torch, step.detach(), styles, banks, margins).item() < term.item()


def test_body_term_tells_another_body_from_the_real_one_whatever_it_does():
    windows, styles = tiny_data(count=24)
    real = torch.from_numpy(windows)
    quantiles = style_bone_quantiles(torch, windows, styles, 3)
    labels = torch.from_numpy(styles)
    same_body_still = real[:, :1].expand_as(real).contiguous()  # the bones of its first frame, standing still
    smaller = (0.6 * real).requires_grad_(True)
    assert body_mismatch(torch, real, labels, quantiles).item() < 0.05
    assert body_mismatch(torch, same_body_still, labels, quantiles).item() < 0.3
    term = body_mismatch(torch, smaller, labels, quantiles)
    assert term.item() > 0.4  # |log 0.6| = 0.51
    term.backward()
    assert torch.isfinite(smaller.grad).all() and smaller.grad.abs().sum() > 0


def folded_pelvis(windows, share):
    """The same clips with each leg moved (whole, every tree bone kept) so the hips sit on a
    circle about the mid-hip at `share` of their width apart: the mid-hip leaves the hip line."""
    out = windows.copy()
    centre = out[:, :, 8]
    for hip, leg, side in ((9, [9, 10, 11, 22, 23, 24], -1.0), (12, [12, 13, 14, 19, 20, 21], 1.0)):
        radius = np.linalg.norm(out[:, :, hip] - centre, axis=-1, keepdims=True)
        target = centre + radius * np.stack([np.full(radius.shape[:2], side * share),
                                             -np.full(radius.shape[:2], np.sqrt(1 - share ** 2))], axis=-1)
        out[:, :, leg] += (target - out[:, :, hip])[:, :, None]
    return out


def test_body_term_sees_a_folded_pelvis_that_keeps_every_bone_of_the_tree():
    windows, styles = tiny_data(count=24)
    windows[:, :, 8] = 0.5 * (windows[:, :, 9] + windows[:, :, 12])  # as in real data: hips and mid-hip in line
    quantiles = style_bone_quantiles(torch, windows, styles, 3)
    labels = torch.from_numpy(styles)
    folded = torch.from_numpy(folded_pelvis(windows, 0.5).astype(np.float32))
    real = torch.from_numpy(windows)
    assert torch.allclose(bone_statistics(torch, folded), bone_statistics(torch, real), atol=1e-4)  # the tree's bones
    term_real, term_folded = (body_mismatch(torch, w, labels, quantiles).item() for w in (real, folded))
    assert term_folded > 0.02 and term_folded > 5 * term_real  # |log 0.5| = 0.69 on 1 of 28 spans


def heels_under_the_toes(windows):
    """The same clips with each heel swung about its ankle (its bone's length kept) to point
    the way the big toe does, half the toe's distance out: a foot folded onto itself."""
    out = windows.copy()
    for ankle, heel, toe in ((11, 24, 22), (14, 21, 19)):
        length = np.linalg.norm(out[:, :, heel] - out[:, :, ankle], axis=-1, keepdims=True)
        toward = out[:, :, toe] - out[:, :, ankle]
        toward /= np.linalg.norm(toward, axis=-1, keepdims=True) + 1e-9
        out[:, :, heel] = out[:, :, ankle] + length * toward
    return out


def test_body_term_sees_a_heel_folded_under_the_toe_that_keeps_both_foot_bones():
    windows, styles = tiny_data(count=24)
    for ankle, heel, toe in ((11, 24, 22), (14, 21, 19)):  # as in real data: the heel behind the ankle, the toe ahead
        windows[:, :, heel] = windows[:, :, ankle] + [-0.1, -0.05]
        windows[:, :, toe] = windows[:, :, ankle] + [0.2, -0.1]
    quantiles = style_bone_quantiles(torch, windows, styles, 3)
    labels = torch.from_numpy(styles)
    folded = torch.from_numpy(heels_under_the_toes(windows).astype(np.float32))
    real = torch.from_numpy(windows)
    assert torch.allclose(bone_statistics(torch, folded), bone_statistics(torch, real), atol=1e-4)  # the tree's bones
    term_real, term_folded = (body_mismatch(torch, w, labels, quantiles).item() for w in (real, folded))
    assert term_folded > 0.03 and term_folded > 5 * term_real
    # where --anchor-legs-weight holds the legs, the body term leaves them to it and holds the rest
    spans = body_term_spans({"anchor_legs_weight": 300.0})
    assert (8, 1) in spans and (3, 2) in spans and (10, 9) not in spans and (21, 19) not in spans
    quantiles = style_bone_quantiles(torch, windows, styles, 3, spans=spans)
    assert body_mismatch(torch, folded, labels, quantiles, spans).item() < 1e-3 + 2 * term_real


def test_feet_term_sees_ankles_raised_over_their_feet_and_takes_them_from_the_legs_anchor():
    windows, styles = tiny_data(count=24)
    for ankle, heel, toe in ((11, 24, 22), (14, 21, 19)):
        windows[:, :, heel] = windows[:, :, ankle] + [-0.05, -0.07]
        windows[:, :, toe] = windows[:, :, ankle] + [0.12, -0.08]
    quantiles = style_feet_quantiles(torch, windows, styles, 3)
    labels = torch.from_numpy(styles)
    raised = windows.copy()  # the shipped generator's fault: each ankle 0.1 up its shin, the feet where they were
    for knee, ankle in ((10, 11), (13, 14)):
        shin = raised[:, :, ankle] - raised[:, :, knee]
        raised[:, :, ankle] -= 0.1 * shin / np.linalg.norm(shin, axis=-1, keepdims=True)
    term_real, term_raised = (feet_mismatch(torch, torch.from_numpy(w), labels, quantiles).item()
                              for w in (windows, raised))
    assert term_raised > 0.05 and term_raised > 5 * term_real
    hanging = windows.copy()  # each toe turned about its ankle to hang straight down: its bone's length kept
    for ankle, toe in ((11, 22), (14, 19)):
        hanging[:, :, toe] = hanging[:, :, ankle] - [0.0, np.hypot(0.12, 0.08)]
    drops = feet_statistics(torch, torch.from_numpy(hanging)) - feet_statistics(torch, torch.from_numpy(windows))
    toes = [len(FEET_TERM_SPANS), len(FEET_TERM_SPANS) + 2]  # the big toes' drops (left, right)
    assert drops[:, toes].min() > np.log(1.5)
    # a heel raised above its ankle is not a heel hanging below it by as much (real pop's heels hang
    # 0.011 torso lengths: a pop tune met that by raising one over the ankle)
    heels = [len(FEET_TERM_SPANS) + 1, len(FEET_TERM_SPANS) + 3]
    below, above = windows.copy(), windows.copy()
    for ankle, heel in ((11, 24), (14, 21)):
        below[:, :, heel] = below[:, :, ankle] + [-0.05, -0.044]
        above[:, :, heel] = above[:, :, ankle] + [-0.05, 0.044]
    low, high = (feet_statistics(torch, torch.from_numpy(w))[:, heels] for w in (below, above))
    assert (low - high).min() > np.log(10)
    assert torch.allclose(low, torch.log(torch.tensor(0.044 + 1e-4, dtype=low.dtype)), atol=0.02)
    real_pop = style_feet_quantiles(torch, below, styles, 3)
    assert feet_mismatch(torch, torch.from_numpy(above), labels, real_pop) > \
        5 * feet_mismatch(torch, torch.from_numpy(below), labels, real_pop)
    # with the term on, the legs' and bones' anchors hold the hips and knees and leave it the ankles and feet
    config = {"anchor_legs_weight": 300.0, "anchor_bones_weight": 300.0, "feet_weight": 100.0}
    legs = anchored_leg_joints(config)
    assert set(legs) == set(ANCHOR_LEG_JOINTS) - set(FEET_TERM_JOINTS) and 10 in legs and 11 not in legs
    assert not set(anchored_bones(config)) & set(FEET_TERM_SPANS) and (10, 9) in anchored_bones(config)
    assert set(anchored_leg_joints({"anchor_legs_weight": 300.0})) == set(ANCHOR_LEG_JOINTS)
    assert (11, 10) in body_term_spans(config) and (11, 10) not in body_term_spans({"anchor_legs_weight": 300.0})


def test_feet_hold_keeps_the_other_styles_feet_in_place_and_the_tuned_styles_moving_as_the_anchors():
    windows, _ = tiny_data(count=4)
    start = torch.from_numpy(windows)
    feet = list(FEET_TERM_JOINTS)
    shifted, bobbing = start.clone(), start.clone()
    shifted[:, :, feet] += torch.tensor([0.0, 0.05])  # the same feet, reshaped: 0.05 lower all clip long
    bobbing[:, 1::2, feet] += torch.tensor([0.0, 0.05])  # up and down every other frame
    other, tuned = torch.zeros(4, dtype=torch.bool), torch.ones(4, dtype=torch.bool)
    assert feet_hold(torch, start, start, other).item() == 0.0
    assert feet_hold(torch, shifted, start, other).item() == pytest.approx(0.05, rel=1e-4)  # other styles: where
    assert feet_hold(torch, shifted, start, tuned).item() < 1e-6  # the tuned style: only how they move
    assert feet_hold(torch, bobbing, start, tuned).item() == pytest.approx(0.05, rel=1e-4)
    mixed = torch.tensor([True, False, True, False])
    assert feet_hold(torch, shifted, start, mixed).item() == pytest.approx(0.025, rel=1e-4)  # a mean over clips


def test_an_anchored_tune_with_the_feet_term_brings_the_tuned_styles_feet_towards_real_ones():
    windows, styles, parent, _ = _parent_and_its_dances()
    before = _generated(parent, 1, count=32)
    labels = torch.full((32,), 1, dtype=torch.long)
    quantiles = style_feet_quantiles(torch, windows, styles, 3)
    gap = lambda clips: feet_mismatch(torch, torch.from_numpy(clips), labels, quantiles).item()  # noqa: E731
    after = {}
    for weight in (0.0, 300.0):
        config = dict(_anchored_config(100.0), anchor_legs_weight=300.0, feet_weight=weight)
        tuned = GanTrainer(windows, styles, ["a", "b", "c"], config)
        tuned.load_state(parent.state(), generator_optimiser=False)
        losses = tuned.train_epoch()
        assert ("feet" in losses) == (weight > 0)
        tuned.train_epoch()
        after[weight] = _generated(tuned, 1, count=32)
    # two epochs on the tiny data: 4.63 at the start, 4.67 without the term, 3.84 with it
    assert gap(after[300.0]) < 0.9 * gap(before) and gap(after[300.0]) < 0.9 * gap(after[0.0])


def test_training_with_the_novelty_term_reports_it_and_needs_the_trials():
    torch.set_num_threads(1)
    windows, styles = tiny_data(count=24)
    groups = np.arange(24) % 6  # two trials per style
    config = dict(CONFIG, windows_per_epoch=8, candidates=2, novelty_weight=10.0)
    losses = GanTrainer(windows, styles, ["a", "b", "c"], config, groups=groups).train_epoch()
    assert 0.0 <= losses["novelty"] <= 1.0
    with pytest.raises(DanceError, match="trial"):
        GanTrainer(windows, styles, ["a", "b", "c"], config)


def test_orientation_histograms_are_the_independent_checks_own():
    from core.metrics.independent import orientation_histograms as check_histograms

    windows = tiny_data(5, count=3)[0].astype(np.float64)  # as window_features hands them to the check
    ours = orientation_histograms(torch, torch.from_numpy(windows)).numpy()
    assert np.allclose(ours, np.stack([check_histograms(w) for w in windows]), atol=1e-12)


def arms_at(angle_degrees, count=8, frames=16, seed=0):
    """(count, frames, 25, 2) standing figures whose arms (both elbows and wrists) point at
    `angle_degrees` in the image plane, give or take a few degrees of sway."""
    from core.skeleton import MIRROR

    pose = np.zeros((25, 2), np.float32)
    pose[:, 1] = np.linspace(3.0, 0.5, 25)
    pose[:, 0] = np.random.default_rng(0).normal(0, 0.3, 25)
    mirrored = pose[list(MIRROR)] * [-1.0, 1.0]
    pose = 0.5 * (pose + mirrored)  # left and right mirror images of each other, as the reference's copies are
    rng = np.random.default_rng(seed)
    clips = np.repeat(pose[None, None], count, axis=0).repeat(frames, axis=1)
    return point_arms(clips, np.radians(angle_degrees + rng.normal(0, 4, (count, frames))))


def point_arms(clips, angle):
    """`clips` with both upper arms and forearms (0.8 long each) pointing at `angle` (radians,
    one per clip and frame) in the image plane, from the shoulders."""
    step = 0.8 * np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    for shoulder, elbow, wrist in ((2, 3, 4), (5, 6, 7)):
        clips[:, :, elbow] = clips[:, :, shoulder] + step
        clips[:, :, wrist] = clips[:, :, elbow] + step
    return clips.astype(np.float32)


def test_orientation_term_tells_where_the_limbs_point_and_a_step_turns_them_towards_the_real_ones():
    real = arms_at(-90.0)  # arms hanging down
    quantiles = style_orientation_quantiles(torch, real, np.zeros(len(real), int), 1)
    labels = torch.zeros(len(real), dtype=torch.long)
    same = orientation_mismatch(torch, torch.from_numpy(arms_at(-90.0, seed=1)), labels, quantiles).item()
    raised = torch.from_numpy(arms_at(-60.0, seed=1)).requires_grad_(True)  # out by 30 degrees
    term = orientation_mismatch(torch, raised, labels, quantiles)
    assert same < 0.01 and term.item() > 5 * same
    term.backward()
    arms = [2, 4, 5, 7]  # shoulders and wrists: the gradient turns each straight arm about its elbow
    assert torch.isfinite(raised.grad).all() and raised.grad[:, :, arms].abs().min() > 0
    stepped = raised.detach().clone()
    stepped[:, :, arms] -= 0.05 * raised.grad[:, :, arms] / raised.grad[:, :, arms].abs().max()
    assert orientation_mismatch(torch, stepped, labels, quantiles).item() < term.item()


def test_orientation_reference_pools_the_mirror_so_neither_side_is_the_style():
    from core.metrics.independent import mirror_windows

    right_only = arms_at(-90.0)
    right_only[:, :, 6] = right_only[:, :, 5] + [0.8, 0.0]  # left arm out to the side, right arm down
    right_only[:, :, 7] = right_only[:, :, 6] + [0.8, 0.0]
    quantiles = style_orientation_quantiles(torch, right_only, np.zeros(len(right_only), int), 1)
    labels = torch.zeros(len(right_only), dtype=torch.long)
    as_is = orientation_mismatch(torch, torch.from_numpy(right_only), labels, quantiles).item()
    mirrored = torch.from_numpy(mirror_windows(right_only).astype(np.float32))
    assert orientation_mismatch(torch, mirrored, labels, quantiles).item() == pytest.approx(as_is, abs=1e-6)


def test_training_with_the_orientation_term_reports_it_and_stays_finite():
    losses_plain, losses, _, moved = trained_with_and_without({"orientation_weight": 100.0}, epochs=1)
    assert "orientation" in losses and "orientation" not in losses_plain
    assert 0.0 <= losses["orientation"] <= 1.0 and torch.isfinite(moved).all()


def pumping_hips(amount, count=8, frames=32, seed=0):
    """arms_at figures whose hip width swings by +-`amount` of itself within each clip (the
    right hip moving in and out about the left one), as generated pop's pelvis does."""
    clips = arms_at(-90.0, count, frames, seed)
    phase = np.random.default_rng(seed).uniform(0, 2 * np.pi, (count, 1))
    swing = 1.0 + amount * np.sin(np.linspace(0, 4 * np.pi, frames)[None] + phase)
    left, right = clips[:, :, 12], clips[:, :, 9]
    clips[:, :, 9] = left + swing[..., None] * (right - left)
    return clips.astype(np.float32)


def test_rigidity_term_tells_a_pumping_pelvis_and_a_step_steadies_it():
    real = pumping_hips(0.02)  # real pop's hip width varies by a few percent within a clip
    quantiles = style_rigidity_quantiles(torch, real, np.zeros(len(real), int), 1)
    labels = torch.zeros(len(real), dtype=torch.long)
    same = rigidity_mismatch(torch, torch.from_numpy(pumping_hips(0.02, seed=1)), labels, quantiles).item()
    pumping = torch.from_numpy(pumping_hips(0.25, seed=1)).requires_grad_(True)
    term = rigidity_mismatch(torch, pumping, labels, quantiles)
    assert term.item() > 5 * max(same, 1e-3)
    term.backward()
    assert torch.isfinite(pumping.grad).all() and pumping.grad[:, :, 9].abs().max() > 0
    stepped = pumping.detach().clone()  # the right hip alone: the other bones are as rigid as the reference's
    stepped[:, :, 9] -= 0.01 * pumping.grad[:, :, 9] / pumping.grad[:, :, 9].abs().max()
    assert rigidity_mismatch(torch, stepped, labels, quantiles).item() < term.item()


def test_rigidity_term_does_not_mind_the_body_size():
    real = pumping_hips(0.05)
    quantiles = style_rigidity_quantiles(torch, real, np.zeros(len(real), int), 1)
    labels = torch.zeros(len(real), dtype=torch.long)
    as_is = rigidity_mismatch(torch, torch.from_numpy(real), labels, quantiles).item()
    bigger = rigidity_mismatch(torch, torch.from_numpy(1.7 * real), labels, quantiles).item()
    assert bigger == pytest.approx(as_is, abs=3e-3)  # a pumping pelvis scores 0.28


def test_training_with_the_rigidity_term_reports_it_and_stays_finite():
    losses_plain, losses, _, moved = trained_with_and_without({"rigidity_weight": 30.0}, epochs=1)
    assert "rigidity" in losses and "rigidity" not in losses_plain
    assert losses["rigidity"] >= 0.0 and torch.isfinite(moved).all()


def test_output_filter_is_the_generators_last_layer_and_removes_its_shake():
    losses_plain, _, plain, filtered = trained_with_and_without({"output_filter_share": 0.99}, epochs=1)
    assert high_band_share(filtered) < 0.2 * high_band_share(plain)


def test_context_steps_score_the_middle_of_longer_clips():
    torch.set_num_threads(1)
    windows, styles = tiny_data()
    trainer = GanTrainer(windows, styles, ["a", "b", "c"], dict(CONFIG, context_steps=1, candidates=2))
    real, clip_styles, noise, rng = next(trainer.epoch_batches(0))
    assert noise.shape[-1] == 4 + 2  # a latent step of context on each side
    with trainer.search_mode():
        full = trainer.G(torch.from_numpy(noise[:4]), torch.zeros(4, 6, dtype=torch.long))
        middle = trainer.middle(full)
    assert full.shape[1] == 96 and middle.shape[1] == 64
    assert torch.allclose(middle[:, 0, 8], torch.zeros(4, 2), atol=1e-6)  # origin at the first mid-hip, like real
    assert torch.allclose(middle[:, 1:] - middle[:, :1], full[:, 17:80] - full[:, 16:17], atol=1e-5)
    losses = trainer.train_epoch()
    assert np.isfinite(list(losses.values())).all()


def test_centre_limbs_puts_every_generated_frame_on_the_body25_midpoints_and_keeps_checkpoints_alike():
    from core.motion.midpoints import midpoint_error

    torch.set_num_threads(1)
    windows, styles = tiny_data()
    plain = GanTrainer(windows, styles, ["a", "b", "c"], CONFIG)
    centred = GanTrainer(windows, styles, ["a", "b", "c"], dict(CONFIG, centre_limbs=True))
    assert np.isfinite(list(centred.train_epoch().values())).all()
    assert midpoint_error(_generated(plain, 1)).mean() > 1e-3
    assert midpoint_error(_generated(centred, 1)).max() < 1e-5
    assert set(centred.G.state_dict()) == set(plain.G.state_dict())  # one checkpoint format, with or without


def test_default_training_has_no_filter_and_no_motion_term():
    windows, styles = tiny_data()
    trainer = GanTrainer(windows, styles, ["a", "b", "c"], CONFIG)
    assert trainer.G.output_filter is None and trainer.motion_reference is None
    assert "output_filter.taps" not in trainer.G.state_dict()


@pytest.mark.parametrize("option", ["--jerk-weight", "--spectrum-weight", "--motion-weight", "--spread-weight",
                                    "--kinetic-weight", "--contact-weight", "--novelty-weight",
                                    "--body-weight", "--orientation-weight", "--rigidity-weight", "--part-mix",
                                    "--excursion-weight", "--anchor-legs-weight", "--anchor-bones-weight",
                                    "--feet-weight", "--anchor-feet-weight",
                                    "--discriminator-only-until", "--learning-rate", "--tune-learning-rate"])
def test_negative_loss_weight_is_one_clear_line(tmp_path, option):
    cmd = [sys.executable, "-m", "core", "train", "gan", "--data", str(tmp_path), "--out", str(tmp_path / "run"),
           option, "-1"]
    r = subprocess.run(cmd, cwd=ROOT, env=dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=ROOT),
                       capture_output=True, text=True, timeout=300)
    assert r.returncode != 0 and "Traceback" not in r.stderr and option in r.stderr


def high_band_share(clips):
    """Share of velocity power above 6 Hz at 24 fps (the last two bands)."""
    power = velocity_band_power(torch, clips, 24.0)
    return (power[:, -2:].sum() / power.sum()).item()


def test_velocity_bands_put_a_sine_in_its_band_and_a_frame_to_frame_flicker_in_the_last():
    t = torch.arange(64, dtype=torch.float32) / 24.0
    slow = torch.sin(2 * np.pi * 1.5 * t)[None, :, None, None].expand(1, 64, 25, 2)
    shares = band_shares(velocity_band_power(torch, slow, 24.0))[0]
    assert shares[1] > 0.9  # 1-2 Hz
    flicker = torch.tensor([1.0, -1.0]).repeat(32)[None, :, None, None].expand(1, 64, 25, 2)
    assert high_band_share(flicker) > 0.99


def test_spectrum_term_is_zero_for_the_reference_grows_with_jitter_and_ignores_amplitude():
    windows, styles = tiny_data(count=12)
    reference = style_spectra(torch, windows, styles, 3, 24.0)
    real, labels = torch.from_numpy(windows), torch.from_numpy(styles)
    assert spectrum_mismatch(torch, real, labels, reference, 24.0).item() == pytest.approx(0.0, abs=1e-5)
    alternating = torch.tensor([1.0, -1.0]).repeat(32)[None, :, None, None]
    small = spectrum_mismatch(torch, real + 0.01 * alternating, labels, reference, 24.0).item()
    large = spectrum_mismatch(torch, real + 0.05 * alternating, labels, reference, 24.0).item()
    assert 0 < small < large
    # shares, not powers: a dance shrunk towards stillness is not rewarded (the jerk term froze dances)
    centre = real.mean(dim=1, keepdim=True)
    shrunk = centre + 0.1 * (real - centre)
    assert spectrum_mismatch(torch, shrunk, labels, reference, 24.0).item() == pytest.approx(0.0, abs=1e-5)


def test_training_with_the_spectrum_term_moves_power_out_of_the_high_bands():
    losses_plain, losses, plain, shaped = trained_with_and_without({"spectrum_weight": 20.0}, epochs=6)
    assert "spectrum" in losses and "spectrum" not in losses_plain
    assert high_band_share(shaped) < 0.6 * high_band_share(plain)  # measured 0.43


def test_progress_estimate_of_a_resumed_run_counts_only_its_own_steps(monkeypatch):
    import io

    from core.train import gan as train_gan

    clock = iter([1000.0, 1010.0])  # created, then 10 s later
    monkeypatch.setattr(train_gan.time, "time", lambda: next(clock))
    stream = io.StringIO()
    progress = train_gan.Progress(100, stream=stream, first_step=50)
    progress.update(6, 60, {"l1": 0.5})  # 10 steps in 10 s, 40 left
    assert "eta 40s" in stream.getvalue()


def _generated(trainer, style, seed=5, count=4):
    from core.motion.latent import sample_gp_noise

    noise = torch.from_numpy(sample_gp_noise(4, trainer.G.noise_channels, rng=np.random.default_rng(seed),
                                             batch=count))
    trainer.G.eval()
    with torch.no_grad():
        return trainer.G(noise, torch.full((count, 4), style, dtype=torch.long)).numpy()


def _parent_and_its_dances():
    """(windows, styles, a parent trained one epoch on them, its dance per style) for the tune tests."""
    torch.set_num_threads(1)
    windows, styles = tiny_data(2)
    parent = GanTrainer(windows, styles, ["a", "b", "c"], dict(CONFIG, motion_weight=5.0))
    parent.train_epoch()
    return windows, styles, parent, {s: _generated(parent, s) for s in range(3)}


def test_tuning_a_style_moves_its_dance_and_leaves_every_other_style_untouched():
    windows, styles, parent, before = _parent_and_its_dances()
    weights_before = {k: v.clone() for k, v in parent.G.state_dict().items()}

    tuned = GanTrainer(windows, styles, ["a", "b", "c"], dict(CONFIG, motion_weight=5.0, tune_style="b"))
    tuned.load_state(parent.state(), generator_optimiser=False)
    for _ in range(2):
        tuned.train_epoch()
    after = {s: _generated(tuned, s) for s in range(3)}
    assert np.array_equal(before[0], after[0]) and np.array_equal(before[2], after[2])
    assert np.abs(before[1] - after[1]).mean() > 1e-4
    changed = [k for k, v in tuned.G.state_dict().items() if not torch.equal(v, weights_before[k])]
    assert changed == ["style_embedding.weight"]  # batch-norm statistics included: nothing else moved
    rows = tuned.G.state_dict()["style_embedding.weight"] != weights_before["style_embedding.weight"]
    assert rows[1].any() and not rows[0].any() and not rows[2].any()
    # the discriminator goes on learning
    assert any(not torch.equal(a, b) for a, b in zip(parent.D.state_dict().values(), tuned.D.state_dict().values()))


def _anchored_config(weight):
    return dict(CONFIG, motion_weight=5.0, tune_style="b", anchor_weight=weight, learning_rate=5e-4)


def _anchored_tune(parent, windows, styles, weight, epochs=2):
    tuned = GanTrainer(windows, styles, ["a", "b", "c"], _anchored_config(weight))
    tuned.load_state(parent.state(), generator_optimiser=False)
    tuned.G.eval()  # as train_epoch runs a tune
    first = tuned.step(*next(iter(tuned.epoch_batches(tuned.epoch))))
    for _ in range(epochs):
        tuned.train_epoch()
    return tuned, first


def test_an_anchored_tune_trains_the_whole_generator_and_holds_the_other_styles_to_where_they_started():
    windows, styles, parent, before = _parent_and_its_dances()
    held, first = _anchored_tune(parent, windows, styles, 100.0)
    loose, _ = _anchored_tune(parent, windows, styles, 1e-4)
    assert first["anchor"] == 0.0  # the starting generator is the anchor
    drift = {name: {s: np.abs(_generated(t, s) - before[s]).mean() for s in range(3)}
             for name, t in (("held", held), ("loose", loose))}
    assert drift["held"][1] > 1e-4
    for s in (0, 2):  # the anchor holds the styles that are not tuned
        assert drift["held"][s] < 0.5 * drift["loose"][s]
    # every weight may learn, batch-norm statistics stay as they were (as at inference)
    shared = [k for k, v in held.G.state_dict().items() if not torch.equal(v, parent.G.state_dict()[k])]
    assert any(not k.startswith("style_embedding") for k in shared)
    assert not any(k.endswith(("running_mean", "running_var")) for k in shared)
    # the tuned style's rows learn; the other styles' rows stay as they were (only the anchor pulls on them)
    rows = held.G.state_dict()["style_embedding.weight"] != parent.G.state_dict()["style_embedding.weight"]
    assert rows[1].any() and not rows[0].any() and not rows[2].any()
    # a resumed run keeps the generator it started from as its anchor, not the tuned one
    resumed = GanTrainer(windows, styles, ["a", "b", "c"], _anchored_config(100.0))
    resumed.load_state(held.state())
    assert all(torch.equal(v, parent.G.state_dict()[k]) for k, v in resumed.anchor.state_dict().items())
    assert [group["lr"] for group in resumed.g_opt.param_groups] == [2e-3, 5e-4]  # rows, shared
    with pytest.raises(DanceError, match="--tune-style"):
        GanTrainer(windows, styles, ["a", "b", "c"], dict(CONFIG, anchor_weight=1.0))


def test_an_anchored_tune_can_hold_the_other_styles_to_another_generator_than_its_start(tmp_path):
    windows, styles, parent, before = _parent_and_its_dances()
    started, _ = _anchored_tune(parent, windows, styles, 100.0, epochs=1)  # the chain's next link starts here
    save_checkpoint(parent, str(tmp_path))
    tuned = GanTrainer(windows, styles, ["a", "b", "c"], _anchored_config(100.0))
    tuned.load_state(started.state(), generator_optimiser=False, new_run=True)
    tuned.anchor_to(str(tmp_path / "checkpoint.pt"))
    assert all(torch.equal(v, parent.G.state_dict()[k]) for k, v in tuned.anchor.state_dict().items())
    tuned.G.eval()
    first = tuned.step(*next(iter(tuned.epoch_batches(tuned.epoch))))
    assert first["anchor"] > 0.0  # the start has drifted from the parent it is held to
    resumed = GanTrainer(windows, styles, ["a", "b", "c"], _anchored_config(100.0))
    resumed.load_state(tuned.state())
    assert all(torch.equal(v, parent.G.state_dict()[k]) for k, v in resumed.anchor.state_dict().items())
    other = GanTrainer(windows, styles, ["a", "b", "c"], dict(_anchored_config(100.0), width=0.5))
    with pytest.raises(DanceError, match="checkpoint.pt holds another generator"):
        other.anchor_to(str(tmp_path / "checkpoint.pt"))


def test_the_anchor_can_also_hold_the_other_styles_limb_orientations():
    windows, styles, parent, before = _parent_and_its_dances()
    tuned = GanTrainer(windows, styles, ["a", "b", "c"], dict(_anchored_config(100.0), anchor_orientation_weight=50.0))
    tuned.load_state(parent.state(), generator_optimiser=False)
    tuned.G.eval()
    batch = next(iter(tuned.epoch_batches(tuned.epoch)))
    assert tuned.step(*batch)["anchor_orientation"] == 0.0  # the start is the anchor
    tuned.train_epoch()
    drifted = tuned.step(*batch)["anchor_orientation"]
    assert 0.0 < drifted < 2.0 * len(ORIENTATION_BONES[0])  # each bone's histogram sums to 1
    plain = GanTrainer(windows, styles, ["a", "b", "c"], _anchored_config(100.0))
    plain.load_state(parent.state(), generator_optimiser=False)
    assert "anchor_orientation" not in plain.step(*batch)


def _tuned_with_a_hold(hold, weights=(0.0, 300.0)):
    """{weight: (the parent's dance of the tuned style b, its dance after two epochs)} of anchored tunes
    with the excursion term moving b's arms and `hold` ("anchor_legs" or "anchor_bones") at each weight;
    the hold's first loss is 0 where it is on (the start is the anchor) and absent where it is off."""
    windows, styles, parent, _ = _parent_and_its_dances()
    before = _generated(parent, 1, count=32)  # 4 clips were too few: on another machine the holds read 0.70 x free
    dances = {}
    for weight in weights:
        tuned = GanTrainer(windows, styles, ["a", "b", "c"], dict(_anchored_config(100.0), excursion_weight=50.0,
                                                                   **{hold + "_weight": weight}))
        tuned.load_state(parent.state(), generator_optimiser=False)
        tuned.G.eval()
        first = tuned.step(*next(iter(tuned.epoch_batches(tuned.epoch))))
        assert (hold in first) == (weight > 0) and first.get(hold, 0.0) == 0.0
        for _ in range(2):
            tuned.train_epoch()
        dances[weight] = before, _generated(tuned, 1, count=32)
    return dances


def test_the_anchor_can_hold_the_tuned_styles_legs_while_a_term_moves_its_arms():
    legs, arms = list(ANCHOR_LEG_JOINTS), list(EXCURSION_JOINTS)
    drift = {}
    for weight, (before, after) in _tuned_with_a_hold("anchor_legs").items():
        centred = [d[:, :, arms] - d[:, :, 8:9] for d in (after, before)]  # the arms about the mid-hip
        drift[weight] = np.abs(after[:, :, legs] - before[:, :, legs]).mean(), np.abs(centred[0] - centred[1]).mean()
    (free_legs, free_arms), (held_legs, held_arms) = drift[0.0], drift[300.0]
    assert held_legs < 0.6 * free_legs  # the tuned style's legs stay nearer where they started
    assert held_arms / held_legs > 1.15 * free_arms / free_legs  # while the excursion term moves its arms


def test_the_anchor_can_hold_the_tuned_styles_bone_lengths():
    lengths = lambda clips: bone_statistics(torch, torch.from_numpy(clips), BODY_BONES).numpy()
    drift = {weight: (np.abs(lengths(after) - lengths(before)).mean(), np.abs(after - before).mean())
             for weight, (before, after) in _tuned_with_a_hold("anchor_bones").items()}
    (free_bones, free_joints), (held_bones, held_joints) = drift[0.0], drift[300.0]
    assert held_bones < 0.6 * free_bones  # the tuned style's bones keep their lengths
    assert held_joints > 0.3 * free_joints  # while its joints still move


def test_a_resumed_tune_goes_on_at_its_tune_learning_rate():
    windows, styles = tiny_data()
    config = dict(CONFIG, tune_style="b", tune_learning_rate=3e-3, learning_rate=2e-4)
    first = GanTrainer(windows, styles, ["a", "b", "c"], config)
    resumed = GanTrainer(windows, styles, ["a", "b", "c"], config)
    resumed.load_state(first.state())
    assert [group["lr"] for group in resumed.g_opt.param_groups] == [3e-3]


def _one_epoch_checkpoint(tmp_path):
    """(windows, styles, saved state) of a run of the tiny data trained one epoch, as --init-from reads it."""
    torch.set_num_threads(1)
    windows, styles = tiny_data()
    parent = GanTrainer(windows, styles, ["a", "b", "c"], CONFIG)
    parent.train_epoch()
    return windows, styles, load_checkpoint(save_checkpoint(parent, str(tmp_path)))


def test_a_run_started_from_a_checkpoint_without_the_style_term_trains_its_own_judge(tmp_path):
    windows, styles, state = _one_epoch_checkpoint(tmp_path)
    styled = GanTrainer(windows, styles, ["a", "b", "c"], dict(CONFIG, style_weight=1.0))
    with pytest.raises(DanceError, match="without --style-weight"):
        styled.load_state(state)  # resuming it with the term added is refused
    styled.load_state(state, new_run=True)  # --init-from: the judge is this run's to train
    assert styled.judge is None
    styled.train_style_judge()
    losses = styled.train_epoch()
    assert np.isfinite(losses["style"]) and losses["style"] > 0


def test_learning_rate_sets_how_far_one_step_moves_the_generator_even_from_a_checkpoint_of_another(tmp_path):
    windows, styles, state = _one_epoch_checkpoint(tmp_path)

    def moved(rate):
        child = GanTrainer(windows, styles, ["a", "b", "c"], dict(CONFIG, learning_rate=rate))
        child.load_state(state, new_run=True)  # --init-from RUN/epochs/epN.pt: the parent's optimiser, this rate
        assert [group["lr"] for group in child.g_opt.param_groups] == [rate]
        before = torch.cat([p.detach().flatten().clone() for p in child.G.parameters()])
        child.train_epoch()
        return (torch.cat([p.detach().flatten() for p in child.G.parameters()]) - before).abs().max().item()

    assert GanTrainer(windows, styles, ["a", "b", "c"], CONFIG).g_opt.param_groups[0]["lr"] == 2e-3
    slow, fast = moved(2e-5), moved(2e-3)
    assert 0 < slow < fast / 10


def test_an_exported_generator_seeds_a_run_and_the_discriminator_catches_up_first(tmp_path):
    from core.train.export import export_generator, read_exported_generator

    torch.set_num_threads(1)
    windows, styles = tiny_data()
    config = dict(CONFIG, output_filter_share=0.98, style_norms=True)
    parent = GanTrainer(windows, styles, ["a", "b", "c"], config)
    parent.train_epoch()
    parent.G.eval()
    path = str(tmp_path / "g.npz")
    export_generator(parent.G, path, ["a", "b", "c"], extra={"epochs": 1})
    tensors, meta = read_exported_generator(path)

    seeded = GanTrainer(windows, styles, ["a", "b", "c"], dict(config, seed=9, discriminator_only_until=2))
    seeded.load_exported(tensors, meta, path)
    assert seeded.epoch == 1
    for name, value in parent.G.state_dict().items():
        if not name.endswith("num_batches_tracked"):
            assert torch.equal(value, seeded.G.state_dict()[name]), name
    before_g = {k: v.clone() for k, v in seeded.G.state_dict().items()}
    before_d = {k: v.clone() for k, v in seeded.D.state_dict().items()}
    losses = seeded.train_epoch()  # epoch 1 < 2: the discriminator alone learns
    assert set(losses) == {"d"}
    params = {n for n, _ in seeded.G.named_parameters()}
    assert all(torch.equal(before_g[k], v) for k, v in seeded.G.state_dict().items() if k in params)
    assert any(not torch.equal(before_d[k], v) for k, v in seeded.D.state_dict().items())
    assert "l1" in seeded.train_epoch()  # from epoch 2 on the generator trains too
    assert any(not torch.equal(before_g[k], v) for k, v in seeded.G.state_dict().items() if k in params)


@pytest.mark.parametrize("change, message", [
    ({"width": 0.5}, "--width 0.25"),
    ({"style_norms": False}, "--style-norms"),
    ({"output_filter_share": 0.0}, "output filter"),
])
def test_an_exported_generator_of_other_settings_is_refused_with_the_settings_to_give(tmp_path, change, message):
    from core.train.export import export_generator, read_exported_generator

    windows, styles = tiny_data()
    config = dict(CONFIG, output_filter_share=0.98, style_norms=True)
    parent = GanTrainer(windows, styles, ["a", "b", "c"], config)
    path = str(tmp_path / "g.npz")
    export_generator(parent.G.eval(), path, ["a", "b", "c"])
    tensors, meta = read_exported_generator(path)
    with pytest.raises(DanceError, match=message):
        GanTrainer(windows, styles, ["a", "b", "c"], dict(config, **change)).load_exported(tensors, meta, path)
    with pytest.raises(DanceError, match="generates a, b, c, this run trains a, b, z"):
        GanTrainer(windows, styles, ["a", "b", "z"], config).load_exported(tensors, meta, path)


def test_tuning_an_unknown_style_names_the_styles_there_are():
    from core.errors import DanceError

    windows, styles = tiny_data()
    with pytest.raises(DanceError, match="--tune-style pop.*a, b, c"):
        GanTrainer(windows, styles, ["a", "b", "c"], dict(CONFIG, tune_style="pop"))


def test_train_gan_command_tunes_one_style_from_a_checkpoint_and_resumes(tmp_path):
    paper_layout_dataset(tmp_path / "data")
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=ROOT)

    def train(out, *extra):
        cmd = [sys.executable, "-m", "core", "train", "gan", "--data", str(tmp_path / "data"), "--out", str(out),
               "--batch-size", "4", "--windows-per-epoch", "8", "--width", "0.25", "--threads", "1",
               "--candidates", "2", "--style-weight", "1", *extra]
        return subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300, check=False)

    r = train(tmp_path / "parent", "--epochs", "1")
    assert r.returncode == 0, r.stderr
    r = train(tmp_path / "tuned", "--epochs", "2", "--tune-style", "salsa")
    assert r.returncode != 0 and "--init-from" in r.stderr and "Traceback" not in r.stderr
    tune = ("--tune-style", "salsa", "--style-norms", "--kinetic-weight", "5", "--keep-every", "1")
    r = train(tmp_path / "tuned", "--epochs", "2", *tune, "--init-from", str(tmp_path / "parent"))
    assert r.returncode == 0, r.stderr
    r = train(tmp_path / "tuned", "--epochs", "3", *tune, "--resume")
    assert r.returncode == 0, r.stderr
    parent, tuned = load_checkpoint(str(tmp_path / "parent")), load_checkpoint(str(tmp_path / "tuned"))
    assert tuned["epoch"] == 3 and tuned["config"]["tune_style"] == "salsa"
    moved = [k for k in parent["G"] if not torch.equal(parent["G"][k], tuned["G"][k])]
    assert moved == ["style_embedding.weight"]  # and the style norms, which the parent has not
    assert any(k.endswith("style_gain") for k in tuned["G"])
    with open(tmp_path / "tuned" / "init.json") as f:
        assert json.load(f)["epoch"] == 1
    r = train(tmp_path / "tuned", "--epochs", "4", "--resume")  # tuning is part of the run's settings
    assert r.returncode != 0 and "tune_style" in r.stderr and "Traceback" not in r.stderr
    r = subprocess.run([sys.executable, "-m", "core", "export", str(tmp_path / "tuned"), "--out",
                        str(tmp_path / "tuned.npz")], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300,
                       check=False)
    assert r.returncode == 0, r.stderr
    from core.motion.runtime import GeneratorRuntime

    runtime = GeneratorRuntime.load(str(tmp_path / "tuned.npz"))
    assert runtime.style_norms and runtime.meta["training"]["tuned_style"] == "salsa"
    # averaged tune epochs: only salsa's rows differ from one epoch's file; batch norm is the parent's
    epochs = [str(tmp_path / "tuned" / "epochs" / f"ep{e}.pt") for e in (2, 3)]
    r = subprocess.run([sys.executable, "-m", "core", "export", *epochs, "--out", str(tmp_path / "mean.npz")],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=300, check=False)
    assert r.returncode == 0, r.stderr
    one, mean = np.load(tmp_path / "tuned.npz", allow_pickle=False), np.load(tmp_path / "mean.npz", allow_pickle=False)
    salsa = runtime.style_names.index("salsa")
    for key in one.files:
        if key == "__meta__":
            continue
        if key.endswith(("style_embedding.weight", "style_gain", "style_bias")):
            axis = 0 if key.endswith("weight") else 1
            others = [i for i in range(3) if i != salsa]
            assert np.array_equal(np.take(one[key], others, axis), np.take(mean[key], others, axis)), key
            assert not np.array_equal(one[key], mean[key]), key
        else:
            assert np.array_equal(one[key], mean[key]), key
    assert "batch_norm" not in GeneratorRuntime.load(str(tmp_path / "mean.npz")).meta
    # the exported file seeds a new tune (all a shipped model keeps): discriminator first, then salsa
    r = train(tmp_path / "from_npz", "--epochs", "5", *tune, "--init-from", str(tmp_path / "tuned.npz"),
              "--discriminator-only-until", "4")
    assert r.returncode == 0, r.stderr
    log = [e for e in map(json.loads, open(tmp_path / "from_npz" / "log.jsonl")) if "epoch" in e]  # not the judge's
    assert [e["epoch"] for e in log] == [4, 5] and "l1" not in log[0] and "l1" in log[1]
    seeded = load_checkpoint(str(tmp_path / "from_npz" / "epochs" / "ep4.pt"))
    assert all(torch.equal(tuned["G"][k], seeded["G"][k]) for k in tuned["G"] if not k.endswith("tracked"))
    with open(tmp_path / "from_npz" / "init.json") as f:
        assert json.load(f)["meta_there"]["training"]["tuned_style"] == "salsa"
    # an anchored tune trains the whole generator: its file says so, and is no tune to merge
    r = train(tmp_path / "anchored", "--epochs", "2", "--anchor-weight", "10")
    assert r.returncode != 0 and "--tune-style" in r.stderr and "Traceback" not in r.stderr
    r = train(tmp_path / "anchored", "--epochs", "2", "--tune-style", "salsa", "--anchor-weight", "10",
              "--learning-rate", "2e-4", "--init-from", str(tmp_path / "parent"))
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, "-m", "core", "export", str(tmp_path / "anchored"), "--out",
                        str(tmp_path / "anchored.npz")], cwd=ROOT, env=env, capture_output=True, text=True,
                       timeout=300, check=False)
    assert r.returncode == 0, r.stderr
    training = GeneratorRuntime.load(str(tmp_path / "anchored.npz")).meta["training"]
    assert training["anchored_tune"] == {"style": "salsa", "anchor_weight": 10.0} and "tuned_style" not in training
    # the next run of a chain may hold the other styles to the generator the chain began from
    anchored_to = ("--tune-style", "salsa", "--anchor-weight", "10", "--learning-rate", "2e-4",
                   "--anchor-from", str(tmp_path / "parent"))
    r = train(tmp_path / "anchored_to", "--epochs", "3", *anchored_to)
    assert r.returncode != 0 and "--init-from" in r.stderr and "Traceback" not in r.stderr
    r = train(tmp_path / "anchored_to", "--epochs", "3", *anchored_to, "--init-from", str(tmp_path / "anchored"))
    assert r.returncode == 0, r.stderr
    parent_g, chained = load_checkpoint(str(tmp_path / "parent"))["G"], load_checkpoint(str(tmp_path / "anchored_to"))
    assert all(torch.equal(parent_g[k], v) for k, v in chained["anchor"].items())
    assert chained["config"]["anchor_from"] == str(tmp_path / "parent")
    r = train(tmp_path / "orientation", "--epochs", "2", "--tune-style", "salsa", "--anchor-orientation-weight", "5",
              "--init-from", str(tmp_path / "parent"))
    assert r.returncode != 0 and "--anchor-weight" in r.stderr and "Traceback" not in r.stderr


def test_tuning_a_style_with_style_norms_moves_only_its_own_rows():
    torch.set_num_threads(1)
    windows, styles = tiny_data(3)
    parent = GanTrainer(windows, styles, ["a", "b", "c"], CONFIG)
    parent.train_epoch()
    before = {s: _generated(parent, s) for s in range(3)}
    tuned = GanTrainer(windows, styles, ["a", "b", "c"], dict(CONFIG, tune_style="c", style_norms=True))
    tuned.load_state(parent.state(), generator_optimiser=False)  # seeded by a generator without style norms
    assert np.array_equal(_generated(tuned, 2), before[2])  # identity at the start
    for _ in range(2):
        tuned.train_epoch()
    assert np.array_equal(_generated(tuned, 0), before[0]) and np.array_equal(_generated(tuned, 1), before[1])
    assert np.abs(_generated(tuned, 2) - before[2]).mean() > 1e-4
    gains = tuned.G.block4.style_gain.detach()
    assert not torch.equal(gains[:, 2], torch.ones_like(gains[:, 2]))
    assert torch.equal(gains[:, :2], torch.ones_like(gains[:, :2]))
    # a run without style norms cannot continue from one with them: one clear line
    from core.errors import DanceError

    with pytest.raises(DanceError, match="style norms off.*style norms on"):
        GanTrainer(windows, styles, ["a", "b", "c"], CONFIG).load_state(tuned.state())


def arms_swinging(reach, count=8, frames=32, seed=0):
    """arms_at figures whose arms swing up and down by `reach` radians over the clip, slowly
    (one swing a clip), each clip in its own phase: how far the wrists travel over seconds."""
    clips = arms_at(-90.0, count, frames, seed)
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0, 2 * np.pi, (count, 1))
    return point_arms(clips, np.radians(-90.0) + reach * np.sin(np.linspace(0, 2 * np.pi, frames)[None] + phase))


def test_excursion_term_tells_a_held_arm_and_a_step_frees_it():
    real = arms_swinging(1.0)
    quantiles = style_excursion_quantiles(torch, real, np.zeros(len(real), int), 1, 24.0)
    labels = torch.zeros(len(real), dtype=torch.long)
    same = excursion_mismatch(torch, torch.from_numpy(arms_swinging(1.0, seed=1)), labels, quantiles, 24.0).item()
    held = torch.from_numpy(arms_swinging(0.1, seed=1)).requires_grad_(True)  # the arm shakes in place
    term = excursion_mismatch(torch, held, labels, quantiles, 24.0)
    assert term.item() > 5 * max(same, 1e-2)
    term.backward()
    wrists = [JOINT_INDEX["RWrist"], JOINT_INDEX["LWrist"]]
    assert torch.isfinite(held.grad).all() and held.grad[:, :, wrists].abs().max() > 0
    arms = [JOINT_INDEX[n] for n in ("RElbow", "RWrist", "LElbow", "LWrist")]
    stepped = held.detach().clone()  # the arms alone: the legs stand as still as the reference's
    stepped[:, :, arms] -= 0.05 * held.grad[:, :, arms] / held.grad[:, :, arms].abs().max()
    assert excursion_mismatch(torch, stepped, labels, quantiles, 24.0).item() < term.item()
    assert set(EXCURSION_JOINTS) == set(arms)


def test_training_with_the_excursion_term_reports_it_and_stays_finite():
    losses_plain, losses, _, moved = trained_with_and_without({"excursion_weight": 30.0}, epochs=1)
    assert "excursion" in losses and "excursion" not in losses_plain
    assert losses["excursion"] >= 0.0 and torch.isfinite(moved).all()
