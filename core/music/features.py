"""Audio front ends in numpy: mu-law companding for the raw-waveform CNN, and the
log-mel spectrogram (STFT + mel filterbank, per-band mean normalisation)."""

import numpy as np

RATE = 16000
N_FFT = 1024
HOP = 320  # 50 frames per second at 16 kHz
N_MELS = 64
FMIN = 30.0
FMAX = 8000.0
LOG_FLOOR_DB = -100.0


def mu_law_encode(samples, levels=256):
    """Compand [-1, 1] audio with mu = levels - 1, quantise to `levels` steps and scale
    the step index back to [-1, 1] (the network input)."""
    mu = float(levels - 1)
    x = np.clip(np.asarray(samples, dtype=np.float64), -1.0, 1.0)
    y = np.sign(x) * np.log1p(mu * np.abs(x)) / np.log1p(mu)
    index = np.round((y + 1.0) / 2.0 * mu)
    return (index / mu * 2.0 - 1.0).astype(np.float32)


def mu_law_decode(encoded, levels=256):
    mu = float(levels - 1)
    y = np.asarray(encoded, dtype=np.float64)
    return (np.sign(y) * np.expm1(np.abs(y) * np.log1p(mu)) / mu).astype(np.float32)


def hz_to_mel(f):
    return 2595.0 * np.log10(1.0 + np.asarray(f, dtype=np.float64) / 700.0)


def mel_to_hz(m):
    return 700.0 * (10.0 ** (np.asarray(m, dtype=np.float64) / 2595.0) - 1.0)


def mel_filterbank(rate=RATE, n_fft=N_FFT, n_mels=N_MELS, fmin=FMIN, fmax=FMAX):
    """(n_mels, n_fft // 2 + 1) triangular HTK-mel filters, each with unit peak."""
    freqs = np.arange(n_fft // 2 + 1) * rate / n_fft
    edges = mel_to_hz(np.linspace(hz_to_mel(fmin), hz_to_mel(fmax), n_mels + 2))
    lower, centre, upper = edges[:-2, None], edges[1:-1, None], edges[2:, None]
    rising = (freqs[None, :] - lower) / (centre - lower)
    falling = (upper - freqs[None, :]) / (upper - centre)
    return np.maximum(0.0, np.minimum(rising, falling)).astype(np.float32)


def frame_count(num_samples, hop=HOP):
    return int(num_samples) // hop + 1


def stft_power(samples, n_fft=N_FFT, hop=HOP):
    """Power spectrogram (frames, n_fft // 2 + 1) of a Hann-windowed STFT. Frame i is
    centred on sample i * hop (the signal is zero-padded by n_fft / 2 on both sides)."""
    x = np.asarray(samples, dtype=np.float32)
    padded = np.pad(x, (n_fft // 2, n_fft // 2 + hop))
    n = frame_count(len(x), hop)
    frames = np.lib.stride_tricks.as_strided(
        padded, shape=(n, n_fft), strides=(padded.strides[0] * hop, padded.strides[0]), writeable=False)
    window = np.hanning(n_fft + 1)[:-1].astype(np.float32)  # periodic Hann
    spec = np.fft.rfft(frames * window, axis=1)
    return (spec.real ** 2 + spec.imag ** 2).astype(np.float32)


_FILTER_CACHE = {}


def log_mel(samples, rate=RATE, n_fft=N_FFT, hop=HOP, n_mels=N_MELS, fmin=FMIN, fmax=FMAX):
    """(frames, n_mels) log-mel energies in dB (floored at LOG_FLOOR_DB)."""
    key = (rate, n_fft, n_mels, fmin, fmax)
    if key not in _FILTER_CACHE:
        _FILTER_CACHE[key] = mel_filterbank(rate, n_fft, n_mels, fmin, fmax)
    mel = stft_power(samples, n_fft, hop) @ _FILTER_CACHE[key].T
    return (10.0 * np.log10(np.maximum(mel, 10.0 ** (LOG_FLOOR_DB / 10.0)))).astype(np.float32)


def normalise_bands(logmel):
    """Subtract each band's mean over time: removes fixed EQ/level differences between
    recordings (and soundfonts) while keeping the temporal patterns."""
    logmel = np.asarray(logmel, dtype=np.float32)
    return logmel - logmel.mean(axis=0, keepdims=True)


def resample(samples, source_rate, target_rate):
    """Band-limited resampling in numpy (FFT), for callers without scipy (Blender)."""
    x = np.asarray(samples, dtype=np.float32)
    if int(source_rate) == int(target_rate) or x.size == 0:
        return x
    n_out = int(round(len(x) * float(target_rate) / float(source_rate)))
    spec = np.fft.rfft(x.astype(np.float64))
    keep = min(len(spec), n_out // 2 + 1)
    out_spec = np.zeros(n_out // 2 + 1, dtype=np.complex128)
    out_spec[:keep] = spec[:keep]
    return (np.fft.irfft(out_spec, n_out) * (n_out / len(x))).astype(np.float32)
