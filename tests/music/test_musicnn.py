"""musicnn in numpy against the original (TensorFlow 1.x graph + librosa, run once in a
throwaway venv; its outputs are in tests/data/musicnn_tf_reference.npz), no TensorFlow
needed here. The weights come from the musicnn wheel via scripts/convert_musicnn.py."""

import os

import numpy as np
import pytest

from core.errors import DanceError
from core.music import musicnn as em
from core.weights import save_weights

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
REFERENCE = os.path.join(ROOT, "tests", "data", "musicnn_tf_reference.npz")
WEIGHTS = {
    "msd": os.path.join(ROOT, "assets", "weights", "musicnn_msd.npz"),
    "mtt": os.path.join(ROOT, "assets", "weights", "musicnn_mtt.npz"),
}


def synthetic_music(seconds=6.0, rate=16000):
    """Deterministic test music (no RNG): a chord progression of harmonic tones, a
    decaying kick every 0.5 s and hashed-phase 'hi-hat' noise, at about -34 dBFS RMS
    (musicnn's float16 log overflows on louder tones). The reference was computed on
    exactly this signal."""
    t = np.arange(int(seconds * rate)) / rate
    x = np.zeros_like(t)
    roots = [220.0, 261.63, 196.0, 174.61]
    for k, root in enumerate(roots):
        on = (t >= k * seconds / 4) & (t < (k + 1) * seconds / 4)
        for ratio in (1.0, 1.25, 1.5):
            for h in range(1, 6):
                x += on * np.sin(2 * np.pi * root * ratio * h * t) * 0.3 / h
    beat = (t % 0.5)
    x += np.sin(2 * np.pi * (50 + 100 * np.exp(-beat * 30)) * beat) * np.exp(-beat * 12) * 1.5
    hat = np.sin(t * 1e7 % 6.283 * 977.0)
    x += hat * np.exp(-((t + 0.25) % 0.5) * 60) * 0.4
    x = x / np.sqrt(np.mean(x ** 2)) * 0.02
    return x.astype(np.float32)


@pytest.fixture(scope="module")
def reference():
    with np.load(REFERENCE) as d:
        return {k: d[k] for k in d.files}


def _model(key):
    if not os.path.isfile(WEIGHTS[key]):
        pytest.skip(f"{WEIGHTS[key]} not converted (scripts/convert_musicnn.py)")
    return em.Musicnn.load(WEIGHTS[key])


def test_mel_matches_librosa_musicnn_front_end(reference):
    mel = em.log_mel(synthetic_music())
    assert mel.shape == reference["mel"].shape == (376, 96)
    # the original takes the log in float16 (rounding ~1e-3 at the top of the range)
    assert np.abs(mel - reference["mel"]).max() < 3e-3


def test_slaney_filterbank_properties():
    fb = em.mel_filterbank()
    assert fb.shape == (96, 257)
    assert (fb >= 0).all()
    # Slaney area normalisation: each triangle integrates to ~2/(bandwidth) * bandwidth/2 = 1 per Hz spacing
    bin_hz = 16000 / 512
    areas = fb.sum(axis=1) * bin_hz
    assert np.allclose(areas[10:], 1.0, atol=0.1)
    centres = (fb * np.arange(257)).sum(1) / fb.sum(1)
    assert (np.diff(centres) > 0).all()


@pytest.mark.parametrize("key", ["msd", "mtt"])
def test_network_parity_with_tensorflow(reference, key):
    model = _model(key)
    batch = np.stack([reference["mel"][:187], reference["mel"][187:374]])
    pen, tags = model.patches(batch)
    assert pen.shape == (2, 200) and tags.shape == (2, 50)
    assert np.abs(pen - reference[f"{key}_penultimate"]).max() < 1e-4
    assert np.abs(tags - reference[f"{key}_tags"]).max() < 1e-4


def test_song_pass_equals_patch_pass_away_from_edges():
    """One convolution pass over the song equals a pass over an excerpt wherever the
    receptive field (64 + 3 + 9 frames each side) lies inside the excerpt, so pooling
    whole-song features over a window is the network run on that window in context."""
    model = _model("msd")
    mel = em.log_mel(synthetic_music())
    feats = model.song_features(mel)
    assert feats.shape == (len(mel), em.MID_CHANNELS)
    margin = 80
    excerpt = model.song_features(mel[100 - margin:150 + margin])
    assert np.abs(excerpt[margin:margin + 50] - feats[100:150]).max() < 1e-4
    pen_song, _ = model.pool_spans(feats, [(100, 150)])
    pen_excerpt, _ = model.back_end(excerpt[margin:margin + 50][None])
    assert np.abs(pen_song - pen_excerpt).max() < 1e-4
    # without context (zero padding at the excerpt's edges) the embedding differs
    alone, _ = model.patches(mel[None, 100:150])
    assert np.abs(alone - pen_song).max() > 1e-3


def test_window_embeddings_shapes_and_levelling():
    model = _model("mtt")
    x = synthetic_music(seconds=9.0)
    starts = [0.0, 4.0, 8.5]  # the last one runs past the end and is moved back
    pen, tags = em.window_embeddings(model, x, starts, 4.0)
    assert pen.shape == (3, 200) and tags.shape == (3, 50)
    assert np.isfinite(pen).all() and ((tags > 0) & (tags < 1)).all()
    # whole-song levelling: the same music 20 dB louder gives the same embedding
    pen_loud, _ = em.window_embeddings(model, x * 10.0, starts, 4.0)
    assert np.abs(pen - pen_loud).max() < 0.02 * np.abs(pen).max()
    # a song shorter than a window still gives one embedding per window
    pen_short, _ = em.window_embeddings(model, x[:8000], [0.0], 4.0)
    assert pen_short.shape == (1, 200) and np.isfinite(pen_short).all()


def test_bad_weights_file_is_one_clear_error(tmp_path):
    bad = tmp_path / "musicnn.npz"
    save_weights(bad, {"dense.kernel": np.zeros((3, 3), np.float32)},
                 {"kind": em.KIND, "architecture_version": 1, "tags": ["a", "b"]})
    with pytest.raises(DanceError, match="missing"):
        em.Musicnn.load(bad)
    with pytest.raises(DanceError, match="not found"):
        em.Musicnn.load(tmp_path / "nope.npz")
