import numpy as np
import pytest

from core.music import classifier_runtime as cr
from core.music import features as af


def test_mu_law_round_trip_within_one_quantisation_step():
    x = np.linspace(-1, 1, 20001).astype(np.float32)
    enc = af.mu_law_encode(x)
    assert enc.min() == -1.0 and enc.max() == 1.0
    assert len(np.unique(enc)) == 256
    assert np.all(np.diff(enc) >= 0)  # monotonic
    dec = af.mu_law_decode(enc)
    # mu-law steps are fine near 0 and coarse near full scale: compare in the companded domain
    mu = 255.0
    comp = np.sign(x) * np.log1p(mu * np.abs(x)) / np.log1p(mu)
    comp_dec = np.sign(dec) * np.log1p(mu * np.abs(dec)) / np.log1p(mu)
    assert np.abs(comp - comp_dec).max() <= 1.0 / mu + 1e-6
    # quiet audio survives with small absolute error
    quiet = np.linspace(-0.01, 0.01, 101)
    assert np.abs(af.mu_law_decode(af.mu_law_encode(quiet)) - quiet).max() < 5e-4


def _reference_log_mel(x, rate, n_fft, hop, n_mels, fmin, fmax, frames):
    """Straight-line reference: explicit DFT of each frame, filters built per filter."""
    pad = np.pad(x.astype(np.float64), (n_fft // 2, n_fft // 2 + hop))
    n = np.arange(n_fft)
    window = 0.5 - 0.5 * np.cos(2 * np.pi * n / n_fft)
    k = np.arange(n_fft // 2 + 1)
    dft = np.exp(-2j * np.pi * np.outer(k, n) / n_fft)
    mel = lambda f: 2595 * np.log10(1 + f / 700)  # noqa: E731
    inv = lambda m: 700 * (10 ** (m / 2595) - 1)  # noqa: E731
    pts = inv(np.linspace(mel(fmin), mel(fmax), n_mels + 2))
    freqs = k * rate / n_fft
    out = []
    for f in frames:
        seg = pad[f * hop:f * hop + n_fft] * window
        power = np.abs(dft @ seg) ** 2
        row = []
        for m in range(n_mels):
            lo, c, hi = pts[m], pts[m + 1], pts[m + 2]
            w = np.where(freqs <= c, (freqs - lo) / (c - lo), (hi - freqs) / (hi - c))
            row.append(np.sum(np.clip(w, 0, None) * power))
        out.append(10 * np.log10(np.maximum(row, 1e-10)))
    return np.array(out)


def test_log_mel_matches_reference_computation():
    rng = np.random.default_rng(1)
    t = np.arange(16000) / 16000
    x = (0.3 * np.sin(2 * np.pi * 440 * t) + 0.1 * rng.normal(size=t.size)).astype(np.float32)
    frames = [0, 7, 25, 50]
    ours = af.log_mel(x)[frames]
    ref = _reference_log_mel(x, 16000, af.N_FFT, af.HOP, af.N_MELS, af.FMIN, af.FMAX, frames)
    assert np.abs(ours - ref).max() < 0.05  # dB
    # the 440 Hz tone lands in the band whose centre is nearest 440 Hz
    centres = af.mel_to_hz(np.linspace(af.hz_to_mel(af.FMIN), af.hz_to_mel(af.FMAX), af.N_MELS + 2))[1:-1]
    assert abs(int(np.argmax(ours[2])) - int(np.argmin(np.abs(centres - 440)))) <= 1


@pytest.mark.parametrize("seconds", [0.6, 4.0, cr.WINDOW_SECONDS, 10.3, 31.0])
def test_shapes_for_several_lengths(seconds):
    n = int(seconds * 16000)
    x = np.random.default_rng(0).normal(0, 0.1, n).astype(np.float32)
    lm = af.log_mel(x)
    assert lm.shape == (af.frame_count(n), af.N_MELS)
    analysis = cr.SongAnalysis(x)
    spans = cr.window_spans(analysis.duration)
    assert spans[0][0] == 0.0 and abs(spans[-1][1] - seconds) < 1e-3
    assert all(abs(a[1] - b[0]) < 1e-9 for a, b in zip(spans, spans[1:]))
    stats, patches = cr.mel_inputs(analysis, [s for s, _ in spans])
    assert stats.shape == (len(spans), cr.n_stat_features())
    assert patches.shape == (len(spans), 1, af.N_MELS, cr.WINDOW_MEL_FRAMES)
    assert np.all(np.isfinite(stats)) and np.all(np.isfinite(patches))
    waves = cr.soundnet_inputs(analysis, [s for s, _ in spans])
    assert waves.shape == (len(spans), 1, cr.WINDOW_SAMPLES)


def test_band_mean_normalisation_removes_fixed_eq():
    rng = np.random.default_rng(2)
    lm = rng.normal(-40, 10, (200, af.N_MELS)).astype(np.float32)
    eq = np.linspace(-12, 6, af.N_MELS).astype(np.float32)  # a fixed tilt, as from another soundfont
    a, b = af.normalise_bands(lm), af.normalise_bands(lm + eq)
    assert np.abs(a.mean(axis=0)).max() < 1e-3
    assert np.abs(a - b).max() < 1e-3


def test_stats_do_not_depend_on_playback_level():
    rng = np.random.default_rng(3)
    x = (rng.normal(0, 0.05, 16000 * 6) * np.sin(np.arange(16000 * 6) / 800.0) ** 2).astype(np.float32)
    s1, _ = cr.mel_inputs(cr.SongAnalysis(x), [0.0])
    s2, _ = cr.mel_inputs(cr.SongAnalysis(x * 0.1), [0.0])
    assert np.abs(s1 - s2).max() < 0.05


def test_numpy_resample_keeps_pitch():
    rate = 44100
    t = np.arange(rate * 2) / rate
    x = np.sin(2 * np.pi * 1000 * t).astype(np.float32)
    y = af.resample(x, rate, 16000)
    assert len(y) == 32000
    spec = np.abs(np.fft.rfft(y))
    assert abs(np.argmax(spec) * 16000 / len(y) - 1000) < 2
