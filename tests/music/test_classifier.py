import json
import os

import numpy as np
import pytest
import soundfile as sf

torch = pytest.importorskip("torch")

from core.errors import DanceError  # noqa: E402
from core.music import classifier as C  # noqa: E402
from core.music import classifier_runtime as cr  # noqa: E402
from core.weights import save_weights  # noqa: E402

NAMES = ["ballet", "salsa", "pop"]


def _randomise_batchnorm(model, seed=0):
    g = torch.Generator().manual_seed(seed)
    for m in model.modules():
        if isinstance(m, (torch.nn.BatchNorm1d, torch.nn.BatchNorm2d)):
            m.running_mean.copy_(torch.rand(m.running_mean.shape, generator=g) * 0.4 - 0.2)
            m.running_var.copy_(torch.rand(m.running_var.shape, generator=g) + 0.5)
            m.weight.data.copy_(torch.rand(m.weight.shape, generator=g) + 0.5)
            m.bias.data.copy_(torch.rand(m.bias.shape, generator=g) - 0.5)


def _song(seconds=9.0, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * 16000)) / 16000
    return (0.2 * np.sin(2 * np.pi * 220 * t) * (np.sin(2 * np.pi * 2 * t) > 0) + 0.05 * rng.normal(size=t.size)).astype(np.float32)


def _meta(front_end, head="linear"):
    return {"kind": "classifier", "architecture_version": 1, "front_end": front_end, "head": head,
            "hidden": 64, "style_names": NAMES, "fallback_style": "ballet"}


@pytest.mark.parametrize("head", ["linear", "mlp", "cnn"])
def test_mel_parity_torch_numpy_through_weights_file(tmp_path, head):
    torch.manual_seed(0)
    analysis = cr.SongAnalysis(_song())
    stats, patches = cr.mel_inputs(analysis, [0.0, 1.3, 4.2])
    model = C.MelClassifier(3, head)
    model.set_standardisation(np.concatenate([stats, stats * 1.5 + 1.0]))
    _randomise_batchnorm(model)
    model.eval()
    path = tmp_path / "c.npz"
    save_weights(str(path), C.export_arrays(model), _meta("mel", head))
    rt = cr.ClassifierRuntime.load(str(path))
    with torch.no_grad():
        ref = model(torch.from_numpy(stats), torch.from_numpy(patches)).numpy()
    ours = rt.mel_logits(stats, patches)
    assert np.abs(ref - ours).max() <= 1e-4


def test_soundnet_parity_and_size(tmp_path):
    torch.manual_seed(1)
    model = C.SoundNetClassifier(3)
    assert 4.5e6 < sum(p.numel() for p in model.parameters()) < 4.9e6  # the paper's ~4.7 M
    _randomise_batchnorm(model)
    model.eval()
    waves = cr.soundnet_inputs(cr.SongAnalysis(_song(6.0)), [0.0, 1.0])
    assert waves.min() >= -1 and waves.max() <= 1
    path = tmp_path / "s.npz"
    save_weights(str(path), C.export_arrays(model), _meta("soundnet"))
    rt = cr.ClassifierRuntime.load(str(path))
    with torch.no_grad():
        ref = model(torch.from_numpy(waves)).numpy()
    assert np.abs(ref - rt.soundnet_logits(waves)).max() <= 1e-4


def test_weights_that_do_not_match_the_metadata_are_refused(tmp_path):
    model = C.MelClassifier(3, "linear").eval()
    path = tmp_path / "c.npz"
    save_weights(str(path), C.export_arrays(model), _meta("mel", "mlp"))  # says mlp, holds linear
    with pytest.raises(DanceError, match="missing"):
        cr.ClassifierRuntime.load(str(path))
    save_weights(str(path), C.export_arrays(model), {"kind": "generator", "architecture_version": 1})
    with pytest.raises(DanceError, match="expected 'classifier'"):
        cr.ClassifierRuntime.load(str(path))


def _tiny_music_set(root, seconds=6.0):
    """Three audibly different synthetic 'styles' in the music set layout."""
    rate = 16000
    t = np.arange(int(seconds * rate)) / rate
    for style, k in (("ballet", 0), ("salsa", 1), ("pop", 2)):
        os.makedirs(root / style, exist_ok=True)
        for i in range(4):
            rng = np.random.default_rng(10 * k + i)
            if style == "ballet":  # sustained tones, no beat
                x = 0.2 * np.sin(2 * np.pi * (220 + 30 * i) * t) + 0.1 * np.sin(2 * np.pi * 330 * t)
            else:  # noise bursts at 100 or 180 BPM
                bpm = 100 if style == "salsa" else 180
                gate = ((t * bpm / 60) % 1.0) < 0.1
                x = rng.normal(0, 0.3, t.size) * gate
            x = (x + 0.003 * rng.normal(size=t.size)).astype(np.float32)
            sf.write(str(root / style / f"{style}_train_{i:04d}.flac"), x, rate)
            group = f"{style}-g{i % 2}"
            with open(root / style / f"{style}_train_{i:04d}.json", "w") as f:
                json.dump({"id": f"{style}_train_{i:04d}", "style": style, "split": "train", "group": group}, f)


def test_train_command_learns_separable_styles_and_resumes(tmp_path, capsys):
    from core.cli.main import main

    _tiny_music_set(tmp_path / "music")
    out = tmp_path / "w.npz"
    argv = ["train", "classifier", "--data", str(tmp_path / "music"), "--epochs", "30", "--folds", "2",
            "--out", str(out), "--run-dir", str(tmp_path / "run"), "--device", "cpu", "--batch", "8"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "fold" in text and "epoch 30/30" in text
    report = json.load(open(tmp_path / "run" / "metrics-mel-linear.json"))
    assert report["train"]["file_acc"] == 1.0
    rt = cr.ClassifierRuntime.load(str(out))
    assert rt.style_names == NAMES
    # resuming a finished run trains no further epochs and gives the same weights
    before = dict(np.load(out))
    assert main(argv + ["--resume"]) == 0
    assert "resumed" in capsys.readouterr().out
    after = dict(np.load(out))
    assert np.allclose(before["out.weight"], after["out.weight"])


def test_train_command_soundnet_front_end_runs_end_to_end(tmp_path, capsys):
    from core.cli.main import main

    _tiny_music_set(tmp_path / "music", seconds=4.5)
    out = tmp_path / "sn.npz"
    assert main(["train", "classifier", "--front-end", "soundnet", "--data", str(tmp_path / "music"),
                 "--epochs", "1", "--folds", "0", "--batch", "4", "--lr", "1e-3", "--out", str(out),
                 "--run-dir", str(tmp_path / "run"), "--device", "cpu"]) == 0
    rt = cr.ClassifierRuntime.load(str(out))
    assert rt.front_end == "soundnet"
    from core.music.style_timeline import classify_samples

    segs, info = classify_samples(_song(5.0), 16000, rt)
    assert segs[-1].end == pytest.approx(5.0) and info["front_end"] == "soundnet"


def test_feature_group_subset_parity(tmp_path):
    groups = ["tempo", "rhythm", "modulation"]
    mask = cr.feature_mask(groups)
    analysis = cr.SongAnalysis(_song())
    stats, _ = cr.mel_inputs(analysis, [0.0, 3.0])
    model = C.build_model(dict(_meta("mel", "mlp"), feature_groups=groups))
    model.set_standardisation(stats[:, mask] + np.array([[0.0], [1.0]]))
    model.eval()
    path = tmp_path / "g.npz"
    save_weights(str(path), C.export_arrays(model), dict(_meta("mel", "mlp"), feature_groups=groups))
    rt = cr.ClassifierRuntime.load(str(path))
    with torch.no_grad():
        ref = model(torch.from_numpy(stats[:, mask])).numpy()
    assert np.abs(ref - rt.mel_logits(stats)).max() <= 1e-4  # the runtime selects the groups itself
    with pytest.raises(DanceError, match="unknown classifier feature groups"):
        cr.feature_mask(["timbre"])
