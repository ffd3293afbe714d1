
import numpy as np
import pytest
import torch

from core.errors import DanceError
from core.motion.models import Generator, xavier_init
from core.motion.runtime import SUPPORTED_VERSIONS, GeneratorRuntime
from core.train.export import export_generator, random_generator_weights
from core.weights import META_KEY, load_weights, save_weights


def randomised_generator(seed, width=1.0):
    torch.manual_seed(seed)
    g = Generator(3, width=width)
    xavier_init(g)
    for m in g.modules():  # non-trivial BatchNorm statistics so parity tests them
        if isinstance(m, torch.nn.BatchNorm2d):
            m.running_mean.uniform_(-0.5, 0.5)
            m.running_var.uniform_(0.5, 2.0)
            m.weight.data.uniform_(0.5, 1.5)
            m.bias.data.uniform_(-0.2, 0.2)
    for name, p in g.named_parameters():
        if name.endswith("weight") and name.startswith("up"):
            p.data.uniform_(0.2, 1.0)
        if name.endswith("node_bias"):
            p.data.uniform_(-0.5, 0.5)
    return g.eval()


@pytest.mark.parametrize("width,steps", [(1.0, 4), (1.0, 13), (0.5, 6)])
def test_numpy_matches_torch(tmp_path, width, steps):
    g = randomised_generator(3, width)
    path = export_generator(g, tmp_path / "g.npz", ["ballet", "salsa", "pop"])
    rt = GeneratorRuntime.load(path)
    rng = np.random.default_rng(0)
    noise = rng.standard_normal((rt.noise_channels, steps)).astype(np.float32)
    styles = rng.integers(0, 3, steps)
    with torch.no_grad():
        ref = g(torch.from_numpy(noise)[None], torch.from_numpy(styles)[None])[0].numpy()
    out = rt.forward(noise, styles)
    assert out.shape == (16 * steps, 25, 2)
    assert np.abs(out - ref).max() < 1e-4


def test_chunked_long_song_equals_one_pass(tmp_path):
    rt = GeneratorRuntime.load(random_generator_weights(tmp_path / "g.npz", seed=1))
    noise = np.random.default_rng(1).standard_normal((512, 40)).astype(np.float32)
    styles = np.repeat([0, 1, 2, 0], 10)
    whole = rt.forward(noise, styles, chunk_steps=64)
    chunked = rt.forward(noise, styles, chunk_steps=7)
    assert np.abs(whole - chunked).max() < 1e-5


def test_round_trip_keeps_metadata_and_arrays(tmp_path):
    path = random_generator_weights(tmp_path / "g.npz", style_names=("ballet", "salsa", "pop"), seed=2)
    arrays, meta = load_weights(path, "generator", SUPPORTED_VERSIONS)
    assert meta["style_names"] == ["ballet", "salsa", "pop"]
    assert meta["fps"] == 24.0 and meta["normalisation"]["method"] == "root_window"
    assert meta["architecture_version"] == 2
    with np.load(path, allow_pickle=False) as data:  # no pickles inside
        assert META_KEY in data.files
    rt = GeneratorRuntime.load(path)
    assert rt.style_names == ["ballet", "salsa", "pop"] and rt.noise_channels == 512


def _rewrite(path, out, arrays_edit=None, meta_edit=None):
    arrays, meta = load_weights(path, "generator", SUPPORTED_VERSIONS)
    if arrays_edit:
        arrays_edit(arrays)
    if meta_edit:
        meta_edit(meta)
    save_weights(out, arrays, meta)
    return out


def test_mismatches_are_clear_errors(tmp_path):
    good = random_generator_weights(tmp_path / "g.npz", seed=0, width=0.5)

    def shrink(a):
        a["block4.tcn.weight"] = a["block4.tcn.weight"][:, :, :1]

    bad_shape = _rewrite(good, tmp_path / "shape.npz", arrays_edit=shrink)
    with pytest.raises(DanceError, match=r"block4.tcn.weight.*expected"):
        GeneratorRuntime.load(bad_shape)

    bad_version = _rewrite(good, tmp_path / "v.npz", meta_edit=lambda m: m.update(architecture_version=99))
    with pytest.raises(DanceError, match="architecture version 99"):
        GeneratorRuntime.load(bad_version)

    wrong_width = _rewrite(good, tmp_path / "w.npz", meta_edit=lambda m: m.update(width=1.0))
    with pytest.raises(DanceError, match="shape"):
        GeneratorRuntime.load(wrong_width)

    other_kind = _rewrite(good, tmp_path / "k.npz", meta_edit=lambda m: m.update(kind="classifier"))
    with pytest.raises(DanceError, match="expected 'generator'"):
        GeneratorRuntime.load(other_kind)

    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip file")
    with pytest.raises(DanceError, match="not a readable"):
        GeneratorRuntime.load(garbage)

    no_meta = tmp_path / "nometa.npz"
    np.savez(no_meta, x=np.zeros(3))
    with pytest.raises(DanceError, match="metadata"):
        GeneratorRuntime.load(no_meta)
    with pytest.raises(DanceError, match="not found"):
        GeneratorRuntime.load(tmp_path / "missing.npz")


def test_architecture_3_weights_match_torch(tmp_path):
    import torch

    from core.motion.models import Generator
    from core.train.export import export_generator

    torch.manual_seed(0)
    g = Generator(3, width=0.25, version=3).eval()
    for name, p in g.named_parameters():  # gains away from 1, so a runtime ignoring them fails
        if name.endswith("node_gain"):
            p.data.uniform_(0.5, 1.5)
    path = export_generator(g, tmp_path / "v3.npz", ["ballet", "salsa", "pop"])
    rt = GeneratorRuntime.load(path)
    assert rt.version == 3
    noise = np.random.default_rng(0).standard_normal((rt.noise_channels, 4)).astype(np.float32)
    with torch.no_grad():
        want = g(torch.from_numpy(noise)[None], torch.zeros(1, 4, dtype=torch.long))[0].numpy()
    assert np.abs(rt.forward(noise, np.zeros(4, dtype=np.int64)) - want).max() < 1e-4


def test_style_norm_weights_match_torch_across_a_style_change_and_in_chunks(tmp_path):
    torch.manual_seed(0)
    g = Generator(3, width=0.25, style_norms=True)
    xavier_init(g)
    for name, p in g.named_parameters():  # per-style gains and biases away from identity
        if name.endswith("style_gain"):
            p.data.uniform_(0.5, 1.5)
        elif name.endswith("style_bias"):
            p.data.uniform_(-0.3, 0.3)
    g.eval()
    path = export_generator(g, tmp_path / "sn.npz", ["ballet", "salsa", "pop"])
    rt = GeneratorRuntime.load(path)
    assert rt.style_norms and rt.meta["style_norms"] is True
    noise = np.random.default_rng(4).standard_normal((rt.noise_channels, 12)).astype(np.float32)
    styles = np.repeat([0, 2, 1], 4)
    with torch.no_grad():
        want = g(torch.from_numpy(noise)[None], torch.from_numpy(styles)[None])[0].numpy()
    assert np.abs(rt.forward(noise, styles) - want).max() < 1e-4
    assert np.abs(rt.forward(noise, styles, chunk_steps=5) - want).max() < 1e-4
    # the norms matter: the same file without them dances differently
    plain = Generator(3, width=0.25)
    plain.load_state_dict({k: v for k, v in g.state_dict().items() if "style_" not in k or "embedding" in k})
    with torch.no_grad():
        other = plain.eval()(torch.from_numpy(noise)[None], torch.from_numpy(styles)[None])[0].numpy()
    assert np.abs(other - want).max() > 1e-2


def test_style_norms_at_identity_change_nothing():
    torch.manual_seed(1)
    plain = randomised_generator(1, width=0.25)
    normed = Generator(3, width=0.25, style_norms=True)
    missing, unexpected = normed.load_state_dict(plain.state_dict(), strict=False)
    assert not unexpected and missing and all("style_gain" in k or "style_bias" in k for k in missing)
    noise = torch.randn(2, plain.noise_channels, 4)
    styles = torch.tensor([[0, 1, 2, 0], [2, 2, 1, 1]])
    with torch.no_grad():
        assert torch.allclose(plain(noise, styles), normed.eval()(noise, styles), atol=1e-6)
