import numpy as np
import pytest

from core.errors import DanceError
from core.music import classifier_runtime as cr
from core.music import style_timeline as st

NAMES = ["ballet", "salsa", "pop"]


def _probs(labels, strength=0.8):
    p = np.full((len(labels), 3), (1 - strength) / 2)
    p[np.arange(len(labels)), labels] = strength
    return p


def test_one_window_flickers_become_clean_segments():
    truth = [0] * 8 + [2] * 8 + [1] * 6
    noisy = list(truth)
    for i in (3, 10, 13, 19):  # single-window flickers
        noisy[i] = (noisy[i] + 1) % 3
    ids = st.smooth_decisions(_probs(noisy))
    assert ids.tolist() == truth


def test_hysteresis_keeps_style_on_weak_evidence():
    p = _probs([0] * 6)
    p[2:4] = [0.42, 0.46, 0.12]  # salsa barely ahead for two windows
    assert st.smooth_decisions(p, min_windows=1).tolist() == [0] * 6
    p[2:4] = [0.2, 0.7, 0.1]  # clearly ahead: switches
    assert st.smooth_decisions(p, min_windows=1).tolist() == [0, 0, 1, 1, 0, 0]


def test_segments_cover_the_song_contiguously():
    duration = 30.0
    spans = cr.window_spans(duration)
    labels = [0] * 3 + [1] * (len(spans) - 3)
    probs = _probs(labels)
    segs = st.segments_from_ids(st.smooth_decisions(probs), probs, spans, NAMES)
    assert segs[0].start == 0.0 and segs[-1].end == pytest.approx(duration)
    assert all(a.end == b.start for a, b in zip(segs, segs[1:]))
    assert [s.style for s in segs] == ["ballet", "salsa"]
    assert segs[1].confidence == pytest.approx(0.8)


def test_silent_windows_follow_neighbours_and_carry_no_confidence():
    probs = _probs([1] * 6)
    silent = np.array([False, False, True, True, False, False])
    probs[silent] = 1 / 3
    ids = st.smooth_decisions(probs, silent)
    assert ids.tolist() == [1] * 6
    segs = st.segments_from_ids(ids, probs, cr.window_spans(6 * cr.WINDOW_SECONDS), NAMES, silent)
    assert len(segs) == 1 and segs[0].confidence == pytest.approx(0.8)


def _runtime(seed=0):
    """A real (randomly initialised) linear classifier, exported to arrays."""
    rng = np.random.default_rng(seed)
    n = cr.n_stat_features()
    arrays = {"feat_mean": np.zeros(n, np.float32), "feat_std": np.ones(n, np.float32),
              "out.weight": rng.normal(0, 0.3, (3, n)).astype(np.float32), "out.bias": np.zeros(3, np.float32)}
    return cr.ClassifierRuntime(arrays, {"style_names": NAMES, "front_end": "mel", "head": "linear",
                                         "fallback_style": "ballet"})


def test_silence_gives_the_visible_fallback():
    segs, info = st.classify_samples(np.zeros(16000 * 10, np.float32), 16000, _runtime())
    assert len(segs) == 1
    assert (segs[0].style, segs[0].confidence, segs[0].end) == ("ballet", 0.0, pytest.approx(10.0))
    assert "no audible music" in info["warnings"][0]


def test_classify_samples_resamples_and_covers_duration():
    rate = 22050
    t = np.arange(int(rate * 13.0)) / rate
    x = (0.3 * np.sin(2 * np.pi * 330 * t) * ((t * 2) % 1 < 0.2)).astype(np.float32)
    segs, info = st.classify_samples(x, rate, _runtime())
    assert segs[0].start == 0 and segs[-1].end == pytest.approx(13.0, abs=1e-3)
    assert info["windows"] == 4 and np.array(info["window_probabilities"]).shape == (4, 3)
    assert info["tempo"] == pytest.approx(120, rel=0.03)


def test_missing_weights_say_how_to_get_them(tmp_path):
    with pytest.raises(DanceError, match="train"):
        st.timeline_for_audio(np.zeros(16000, np.float32), 16000, str(tmp_path / "nope.npz"))


def test_timeline_runs_without_torch_scipy_or_soundfile():
    """Blender has numpy only: the whole auto-style path must run with nothing else."""
    import os
    import subprocess
    import sys

    code = (
        "import sys\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('torch', 'scipy', 'soundfile'): raise ImportError(name)\n"
        "sys.meta_path.insert(0, Block())\n"
        "import numpy as np\n"
        "from core.music import classifier_runtime as cr, style_timeline as st\n"
        "n = cr.n_stat_features()\n"
        "rt = cr.ClassifierRuntime({'feat_mean': np.zeros(n), 'feat_std': np.ones(n),\n"
        "    'out.weight': np.ones((3, n)) * np.arange(3)[:, None] * 0.01, 'out.bias': np.zeros(3)},\n"
        "    {'style_names': ['ballet', 'salsa', 'pop']})\n"
        "x = np.random.default_rng(0).normal(0, 0.1, 44100 * 5).astype(np.float32)\n"
        "segs, info = st.classify_samples(x, 44100, rt)\n"
        "print(segs[-1].end)\n"
    )
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    proc = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True,
                          env=dict(os.environ, OMP_NUM_THREADS="1"))
    assert proc.returncode == 0, proc.stderr
    assert float(proc.stdout.strip()) == pytest.approx(5.0)
