"""Training the learned lifter (core/train/lifter.py) on a tiny synthetic fixture:
torch and numpy agree, training lowers the loss, runs are reproducible and resume exactly,
and the command line refuses bad settings with one clear error."""

import argparse
import os

import numpy as np
import pytest
import torch
from lift.dances import synthetic_dance

from core.cli import train as train_cli
from core.data.camera import Camera
from core.errors import DanceError
from core.lift import learned, views
from core.lift.mocap import MocapSet
from core.train import lifter as tl

TINY = {"seed": 0, "channels": 32, "filter_widths": [3, 3], "dropout": 0.0, "batch": 4, "frames": 8,
        "steps_per_epoch": 3, "lr": 3e-3, "final_lr": 1e-3, "epochs": 2, "bone_weight": 0.5,
        "symmetry_weight": 0.5, "velocity_weight": 1.0, "max_yaw": 60.0, "noise": 1.0, "data": "fixture",
        "fps": 24.0}


@pytest.fixture(scope="module")
def mocap():
    seqs = [synthetic_dance(n=120, seed=s).astype(np.float32) for s in range(4)]
    return MocapSet(trials=("a_1", "a_2", "b_1", "b_2"), styles=("ballet", "salsa", "ballet", "salsa"),
                    sequences=seqs, is_val=np.array([False, False, False, True]), fps=24.0)


def _random_batch_norm(model, seed=1):
    g = torch.Generator().manual_seed(seed)
    for module in model.modules():
        if isinstance(module, torch.nn.BatchNorm1d):
            module.running_mean.copy_(torch.randn(module.num_features, generator=g) * 0.3)
            module.running_var.copy_(torch.rand(module.num_features, generator=g) + 0.5)
            module.weight.data.copy_(torch.rand(module.num_features, generator=g) + 0.5)
            module.bias.data.copy_(torch.randn(module.num_features, generator=g) * 0.1)


def test_numpy_runtime_matches_torch(tmp_path):
    torch.manual_seed(0)
    model = tl.make_model(64, (3, 3, 3), dropout=0.25)
    _random_batch_norm(model)
    model.eval()
    path = tl.export_lifter(model, str(tmp_path / "lifter.npz"))
    runtime = learned.load_lifter(path)
    x = np.random.default_rng(0).normal(size=(90, learned.IN_CHANNELS)).astype(np.float32)
    with torch.no_grad():
        expected = model(torch.from_numpy(x)[None])[0].numpy()
    got = runtime.forward(x)
    assert got.shape == (90 - 26, learned.OUT_CHANNELS) == expected.shape
    assert np.abs(got - expected).max() <= 1e-4
    assert runtime.meta["filter_widths"] == [3, 3, 3] and runtime.receptive_field == 27


def test_pairs_are_body_units_and_root_relative_truth(mocap):
    rng = np.random.default_rng(0)
    x, y, torso = tl.make_pair(mocap.sequences[0], rng, 30, 8, 60.0, 0.0)
    assert x.shape == (30, learned.IN_CHANNELS) and y.shape == (8, 25, 3)
    assert np.allclose(y[:, 8], 0.0)
    assert np.median(np.linalg.norm(y[:, 1], axis=-1)) == pytest.approx(1.0)
    assert 0.4 < torso < 0.6  # metres: the synthetic dancer's torso is 0.5 m
    # a level orthographic camera sees the avatar frame's X and Z, mirrored or not
    seq = mocap.sequences[1].astype(np.float64)
    for mirror in (False, True):
        view = views.View("orthographic", Camera(yaw=0.3, elevation=0.0, distance=10.0, target=(0.0, 0.0, 1.0)), mirror)
        image, avatar = views.render(seq, view)
        assert np.allclose(image, avatar[..., [0, 2]])
    plain, _ = views.render(seq, views.View("orthographic", view.camera, False))
    assert np.allclose(image[:, 5], plain[:, 2] * [-1, 1])  # mirrored: the left shoulder is the right one flipped


def test_training_lowers_the_loss_and_is_reproducible(mocap):
    config = dict(TINY, steps_per_epoch=20, epochs=1)
    a = tl.LifterTrainer(mocap, config)
    x, y, _ = a.sampler.batch(np.random.default_rng(7), 8)
    before = tl.lifter_loss(torch, a.model.eval()(torch.from_numpy(x)), torch.from_numpy(y), a.weights)[1]["mpjpe"]
    a.train_epoch()
    after = tl.lifter_loss(torch, a.model.eval()(torch.from_numpy(x)), torch.from_numpy(y), a.weights)[1]["mpjpe"]
    assert after < 0.8 * before, (before, after)
    b = tl.LifterTrainer(mocap, config)
    b.train_epoch()
    for (name, p), q in zip(a.model.state_dict().items(), b.model.state_dict().values()):
        assert torch.equal(p, q), name
    assert a.validate() > 0  # held-out MPJPE in mm on the val trial


def test_resumed_training_continues_exactly(mocap, tmp_path):
    straight = tl.LifterTrainer(mocap, TINY)
    straight.train_epoch()
    straight.train_epoch()
    first = tl.LifterTrainer(mocap, TINY)
    first.train_epoch()
    path = str(tmp_path / "ckpt.pt")
    torch.save(first.state(), path)
    resumed = tl.LifterTrainer(mocap, TINY)
    resumed.load_state(torch.load(path, weights_only=True))
    resumed.train_epoch()
    for (name, p), q in zip(straight.model.state_dict().items(), resumed.model.state_dict().values()):
        assert torch.equal(p, q), name


def test_command_is_registered_and_refuses_bad_settings(tmp_path, mocap, monkeypatch):
    parser = argparse.ArgumentParser()
    train_cli.add_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["train", "lifter", "--data", "x", "--out", str(tmp_path / "run"),
                              "--filter-widths", "3,4"])
    assert args.run is tl.run
    with pytest.raises(DanceError, match="odd"):
        tl.run(args)
    monkeypatch.setattr(tl, "load_mocap", lambda *a, **k: mocap)
    run_dir = str(tmp_path / "run2")

    def command(*extra, channels="16", epochs="1"):
        return parser.parse_args(["train", "lifter", "--data", "fixture", "--out", run_dir, "--channels", channels,
                                  "--filter-widths", "3,3", "--batch", "2", "--frames", "4", "--steps-per-epoch", "2",
                                  "--epochs", epochs, *extra])

    assert tl.run(command()) == 0
    assert os.path.isfile(os.path.join(run_dir, "lifter.npz")) and os.path.isfile(os.path.join(run_dir, "log.jsonl"))
    assert learned.load_lifter(os.path.join(run_dir, "lifter.npz")).meta["epoch"] == 1
    with pytest.raises(DanceError, match="already holds a run"):
        tl.run(command())
    with pytest.raises(DanceError, match="different settings.*channels"):
        tl.run(command("--resume", channels="8"))
    assert tl.run(command("--resume", epochs="2")) == 0  # a longer run continues
    assert learned.load_lifter(os.path.join(run_dir, "lifter.npz")).meta["epoch"] == 2


def test_widened_network_computes_the_same_and_its_copies_then_learn_apart():
    torch.manual_seed(0)
    narrow = tl.make_model(16, (3, 3, 3), dropout=0.1)
    _random_batch_norm(narrow)
    narrow.eval()
    wide = tl.make_model(40, (3, 3, 3), dropout=0.1)
    wide.load_state_dict(tl.widen_state(narrow.state_dict(), 40, np.random.default_rng(0), torch))
    wide.eval()
    x = torch.from_numpy(np.random.default_rng(1).normal(size=(3, 40, learned.IN_CHANNELS)).astype(np.float32))
    with torch.no_grad():
        assert torch.allclose(wide(x), narrow(x), atol=1e-3 * float(narrow(x).abs().mean()))
    # a few training steps: dropout gives the copies of a channel different gradients
    wide.train()
    opt = torch.optim.Adam(wide.parameters(), lr=1e-2)
    for _ in range(3):
        loss = wide(x).square().mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    w = wide.expand.weight.detach()
    copies = np.arange(16, 40)
    assert not torch.allclose(w[copies], w[torch.from_numpy(np.arange(16))].repeat(2, 1, 1)[:24], atol=1e-4)


def test_init_fine_tunes_another_runs_network_and_refuses_one_that_does_not_fit(tmp_path, mocap, monkeypatch):
    parser = argparse.ArgumentParser()
    train_cli.add_parser(parser.add_subparsers(dest="command"))
    monkeypatch.setattr(tl, "load_mocap", lambda *a, **k: mocap)

    def command(out, *extra, channels="16", widths="3,3"):
        return parser.parse_args(["train", "lifter", "--data", "fixture", "--out", str(tmp_path / out),
                                  "--channels", channels, "--filter-widths", widths, "--batch", "2", "--frames", "4",
                                  "--steps-per-epoch", "2", "--epochs", "1", *extra])

    assert tl.run(command("source")) == 0
    source = str(tmp_path / "source" / tl.CHECKPOINT)
    loaded = []  # the network each fine-tune starts from
    real_init = tl.init_network

    def init_and_record(trainer, path, t):
        real_init(trainer, path, t)
        loaded.append({k: v.clone() for k, v in trainer.model.state_dict().items()})

    monkeypatch.setattr(tl, "init_network", init_and_record)
    assert tl.run(command("same", "--init", source)) == 0
    assert tl.run(command("wider", "--init", source, channels="24")) == 0
    src = torch.load(source, weights_only=True)["model"]
    assert torch.equal(loaded[0]["expand.weight"], src["expand.weight"])  # the source's network, not a new one
    assert loaded[1]["expand.weight"].shape[0] == 24
    assert torch.allclose(loaded[1]["expand.weight"][:16], src["expand.weight"])
    monkeypatch.setattr(tl, "init_network", real_init)
    with pytest.raises(DanceError, match="filter widths"):
        tl.run(command("w", "--init", source, widths="3,3,3"))
    with pytest.raises(DanceError, match="16 channels, more than this run's 8"):
        tl.run(command("n", "--init", source, channels="8"))
    with pytest.raises(DanceError, match="not a file"):
        tl.run(command("m", "--init", str(tmp_path / "nothing.pt")))
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint")
    with pytest.raises(DanceError, match="not a lifter run's checkpoint.pt"):
        tl.run(command("j", "--init", str(junk)))


def test_init_from_an_exported_file_starts_from_what_it_computes_and_keeps_its_norms_frozen(tmp_path, mocap,
                                                                                               monkeypatch):
    torch.manual_seed(0)
    model = tl.make_model(16, (3, 3), dropout=0.0)
    _random_batch_norm(model)  # folded into the file: the fine-tune must not see batch statistics
    model.eval()
    exported = tl.export_lifter(model, str(tmp_path / "shipped.npz"))
    parser = argparse.ArgumentParser()
    train_cli.add_parser(parser.add_subparsers(dest="command"))
    monkeypatch.setattr(tl, "load_mocap", lambda *a, **k: mocap)
    started = []
    real_init = tl.init_network

    def init_and_record(trainer, path, t):
        real_init(trainer, path, t)
        trainer.train_mode()
        x = np.random.default_rng(3).normal(size=(1, 40, learned.IN_CHANNELS)).astype(np.float32)
        with torch.no_grad():  # in training mode, as the first step sees it
            started.append((trainer.model(torch.from_numpy(x))[0].numpy(), learned.load_lifter(exported).forward(x[0])))

    monkeypatch.setattr(tl, "init_network", init_and_record)
    out = tmp_path / "tuned"
    args = parser.parse_args(["train", "lifter", "--data", "fixture", "--out", str(out), "--channels", "16",
                              "--filter-widths", "3,3", "--dropout", "0", "--batch", "2", "--frames", "4",
                              "--steps-per-epoch", "3", "--epochs", "1", "--lr", "1e-3", "--init", exported])
    assert tl.run(args) == 0
    got, expected = started[0]
    assert np.abs(got - expected).max() <= 1e-4
    state = torch.load(out / tl.CHECKPOINT, weights_only=True)
    assert state["config"]["frozen_norm"] is True
    assert torch.equal(state["model"]["expand_bn.running_mean"], torch.zeros(16))  # statistics never updated
    x = np.random.default_rng(4).normal(size=(40, learned.IN_CHANNELS)).astype(np.float32)
    tuned = learned.load_lifter(str(out / tl.EXPORT)).forward(x)
    assert np.abs(tuned - learned.load_lifter(exported).forward(x)).max() > 1e-4  # and it learned
    with pytest.raises(DanceError, match="filter widths"):
        monkeypatch.setattr(tl, "init_network", real_init)
        tl.run(parser.parse_args(["train", "lifter", "--data", "fixture", "--out", str(tmp_path / "w"), "--channels",
                                  "16", "--filter-widths", "3,3,3", "--init", exported]))


def test_views_setting_draws_only_the_named_camera_kinds(mocap, monkeypatch):
    seen = []
    real_render = views.render
    monkeypatch.setattr(views, "render", lambda joints, view: (seen.append(view.kind), real_render(joints, view))[1])
    for kinds in (["gan"], ["orthographic", "wide"]):
        trainer = tl.LifterTrainer(mocap, dict(TINY, views=kinds))
        seen.clear()  # the fixed held-out windows keep every kind
        trainer.sampler.batch(np.random.default_rng(0), 24)
        assert set(seen) == set(kinds)
    with pytest.raises(DanceError, match="--views"):
        tl.parse_views("gan,fisheye")


def test_feet_velocity_term_weighs_the_feet_motion_error_alone():
    truth = torch.from_numpy(np.random.default_rng(0).normal(size=(2, 6, 25, 3)).astype(np.float32))
    truth[:, :, 8] = 0.0
    flat = truth[:, :, list(learned.INPUT_JOINTS)].reshape(2, 6, -1)
    shaky_feet, shaky_hands = flat.clone().reshape(2, 6, 24, 3), flat.clone().reshape(2, 6, 24, 3)
    wobble = torch.tensor([0.0, 0.05, 0.0, 0.05, 0.0, 0.05])[None, :, None]
    column = {j: k for k, j in enumerate(learned.INPUT_JOINTS)}
    shaky_feet[:, :, column[tl.FEET[0]], 1] += wobble[..., 0]  # the left ankle jitters in depth
    shaky_hands[:, :, column[4], 1] += wobble[..., 0]  # the right wrist, as much
    weights = {"bone": 0.0, "symmetry": 0.0, "velocity": 1.0}
    feet = tl.lifter_loss(torch, shaky_feet.reshape(2, 6, -1), truth, dict(weights, feet_velocity=2.0))
    hands = tl.lifter_loss(torch, shaky_hands.reshape(2, 6, -1), truth, dict(weights, feet_velocity=2.0))
    plain = tl.lifter_loss(torch, shaky_feet.reshape(2, 6, -1), truth, weights)
    assert feet[1]["velocity"] == pytest.approx(hands[1]["velocity"])
    assert hands[1]["feet_velocity"] == pytest.approx(0.0, abs=1e-7) and feet[1]["feet_velocity"] > 0
    assert float(feet[0]) == pytest.approx(float(plain[0]) + 2.0 * feet[1]["feet_velocity"], rel=1e-5)
    assert float(feet[0]) > float(hands[0])


def test_planted_term_weighs_a_foot_only_where_the_truth_plants_it(mocap):
    rng = np.random.default_rng(0)
    x, y, torso, planted = tl.make_pair(mocap.sequences[0], rng, 30, 8, 60.0, 0.0, with_planted=True)
    assert planted.shape == (8, 2) and planted.dtype == bool
    truth = torch.from_numpy(np.random.default_rng(1).normal(size=(1, 6, 25, 3)).astype(np.float32))
    truth[:, :, 8] = 0.0
    column = {j: k for k, j in enumerate(learned.INPUT_JOINTS)}
    shaky = truth[:, :, list(learned.INPUT_JOINTS)].clone()
    shaky[0, 3, column[tl.FEET[0]], 1] += 0.1  # the left ankle jumps in depth on frame 3
    weights = {"bone": 0.0, "symmetry": 0.0, "velocity": 0.0, "planted": 1.0}
    left_planted, right_planted = np.zeros((1, 6, 2), dtype=bool), np.zeros((1, 6, 2), dtype=bool)
    left_planted[0, :, 0] = True
    right_planted[0, :, 1] = True
    on = tl.lifter_loss(torch, shaky.reshape(1, 6, -1), truth, weights, torch.from_numpy(left_planted))[1]
    off = tl.lifter_loss(torch, shaky.reshape(1, 6, -1), truth, weights, torch.from_numpy(right_planted))[1]
    assert on["planted_velocity"] > 0.01 and off["planted_velocity"] == pytest.approx(0.0, abs=1e-7)
    assert tl.lifter_loss(torch, shaky.reshape(1, 6, -1), truth, weights)[1]["planted_velocity"] == 0.0
    # the trainer draws the same pairs with or without the planted test, which it runs only when weighed
    plain = tl.LifterTrainer(mocap, TINY).sampler
    weighed = tl.LifterTrainer(mocap, dict(TINY, planted_weight=1.0)).sampler
    xa, ya, none = plain.batch(np.random.default_rng(5), 3)
    xb, yb, held = weighed.batch(np.random.default_rng(5), 3)
    assert none is None and held.shape == (3, TINY["frames"], 2)
    assert np.array_equal(xa, xb) and np.array_equal(ya, yb)
