"""Onset envelope, tempo, beat tracking and a 3/4 vs 4/4 estimate, in numpy.

`estimate_beats(samples, rate)` is the entry point (it runs core.music.beats: tempo that
may change, the beat's metrical level, downbeats); the style classifier uses the
fixed-tempo, lower-level pieces here on windows of one song (unchanged, so its trained
features stay the same), and the dance side uses the beat times."""

from dataclasses import dataclass, field

import numpy as np

from . import features as af

ENV_FPS = 100.0
MIN_BPM = 40.0
MAX_BPM = 240.0
PRIOR_BPM = 120.0
PRIOR_OCTAVES = 1.0
TIGHTNESS = 100.0


@dataclass
class BeatInfo:
    tempo_bpm: float
    beat_times: np.ndarray  # seconds
    meter: int  # 3 or 4 beats per bar
    pulse_clarity: float = 0.0  # 0..1, how periodic the onsets are (0: no beat)
    triple_score: float = 0.0  # > 0 favours 3/4
    extra: dict = field(default_factory=dict)

    @property
    def beats(self):
        return self.beat_times


ENV_MELS = 40
LOW_MELS = 6  # the lowest mel bands (30 to ~250 Hz): kick drum and bass, for downbeats


def _band_flux(samples, rate):
    """Positive spectral flux per mel band (frames, ENV_MELS) at ENV_FPS."""
    hop = int(round(rate / ENV_FPS))
    # a short (32 ms) window: a long one peaks the flux when an onset enters the window's
    # edge, which would place beats half a window early
    n_fft = int(2 ** round(np.log2(rate * 0.032)))
    fmax = min(8000.0, rate / 2.0)
    power = 10.0 ** (af.log_mel(samples, rate=rate, n_fft=n_fft, hop=hop, n_mels=ENV_MELS, fmin=30.0, fmax=fmax) / 10.0)
    # log(1 + C x) compression relative to the song's mean band power: loud onsets count
    # more than quiet ones, and rising out of digital silence does not explode
    ref = power.mean(axis=0, keepdims=True) + 1e-10
    mel = np.log1p(10.0 * power / ref)
    return np.maximum(0.0, np.diff(mel, axis=0))


def _envelope_from_flux(flux):
    flux = np.concatenate([[0.0], flux])
    # remove slow loudness changes: keep what rises above a 0.5 s local mean
    k = int(ENV_FPS * 0.5) | 1
    local = np.convolve(flux, np.ones(k) / k, mode="same")
    env = np.maximum(0.0, flux - local)
    std = env.std()
    return (env / std if std > 1e-6 else np.zeros_like(env)).astype(np.float32)


def onset_envelope(samples, rate):
    """Spectral-flux onset strength at ENV_FPS frames per second (float32, >= 0, unit std
    unless the audio has no onsets)."""
    return _envelope_from_flux(_band_flux(samples, rate).mean(axis=1)), ENV_FPS


def onset_envelopes(samples, rate):
    """(all bands, low bands, ENV_FPS): onset_envelope, and the same from the bass bands
    only (kick and bass mark the bar's strong beats)."""
    flux = _band_flux(samples, rate)
    return _envelope_from_flux(flux.mean(axis=1)), _envelope_from_flux(flux[:, :LOW_MELS].mean(axis=1)), ENV_FPS


def autocorrelation(env):
    """Autocorrelation over lags 0..len-1, normalised so lag 0 is 1 (0 for silence)."""
    env = np.asarray(env, dtype=np.float64) - np.mean(env)
    n = len(env)
    if n < 2:
        return np.zeros(max(n, 1))
    spec = np.fft.rfft(env, 2 * n)
    ac = np.fft.irfft(spec * np.conj(spec))[:n]
    return ac / ac[0] if ac[0] > 1e-12 else np.zeros(n)


def tempo_from_envelope(env, fps=ENV_FPS):
    """(bpm, pulse_clarity) from the autocorrelation peak, weighted by a log-normal
    tempo prior around PRIOR_BPM (reduces octave errors)."""
    ac = autocorrelation(env)
    lo = int(np.floor(fps * 60.0 / MAX_BPM))
    hi = min(len(ac) - 2, int(np.ceil(fps * 60.0 / MIN_BPM)))
    if hi <= lo + 2:
        return PRIOR_BPM, 0.0
    lags = np.arange(lo, hi + 1)
    bpm = 60.0 * fps / lags
    weight = np.exp(-0.5 * (np.log2(bpm / PRIOR_BPM) / PRIOR_OCTAVES) ** 2)
    score = np.maximum(ac[lags], 0.0) * weight
    i = int(np.argmax(score))
    if score[i] <= 0:
        return PRIOR_BPM, 0.0
    lag = float(lags[i])
    if 0 < i < len(lags) - 1:  # parabolic refinement of the peak lag
        a, b, c = ac[lags[i] - 1], ac[lags[i]], ac[lags[i] + 1]
        denom = a - 2 * b + c
        if abs(denom) > 1e-12:
            lag += float(np.clip(0.5 * (a - c) / denom, -0.5, 0.5))
    return 60.0 * fps / lag, float(np.clip(ac[lags[i]], 0.0, 1.0))


def track_beats(env, fps, bpm):
    """Dynamic-programming beat tracker (Ellis 2007): beats that sit on strong onsets
    and are spaced close to the tempo period. Returns beat frame indices."""
    env = np.asarray(env, dtype=np.float64)
    n = len(env)
    period = fps * 60.0 / bpm
    if n < 2 * period or env.max() <= 0:
        return np.zeros(0, dtype=np.int64)
    half = int(round(period / 32.0 * 4))
    g = np.exp(-0.5 * (np.arange(-half, half + 1) / max(period / 32.0, 1e-3)) ** 2)
    local = np.convolve(env, g, mode="same")
    score = local.copy()
    back = np.full(n, -1, dtype=np.int64)
    offsets = np.arange(-int(round(2 * period)), -int(round(period / 2)) + 1)
    penalty = -TIGHTNESS * np.log(-offsets / period) ** 2
    # every predecessor of t lies at least period/2 earlier, so a block of that many
    # frames depends only on frames before it and is computed in one vector step
    block = max(1, -int(offsets[-1]))
    for b0 in range(0, n, block):
        t = np.arange(b0, min(n, b0 + block))
        prev = t[:, None] + offsets[None, :]
        ok = prev >= 0
        cand = np.where(ok, score[np.maximum(prev, 0)] + penalty[None, :], -np.inf)
        j = np.argmax(cand, axis=1)
        best = cand[np.arange(len(t)), j]
        has = np.isfinite(best)
        score[t[has]] = local[t[has]] + best[has]
        back[t[has]] = prev[np.arange(len(t)), j][has]
    # last beat: best score within the final period, among frames with real onsets
    tail = np.arange(max(0, n - int(round(period))), n)
    t = int(tail[np.argmax(score[tail])])
    beats = [t]
    while back[t] >= 0:
        t = int(back[t])
        beats.append(t)
    beats = np.array(beats[::-1], dtype=np.int64)
    # drop leading/trailing beats that sit on no onset (silence around the music)
    strong = local[beats] > 0.3 * np.median(local[beats]) if len(beats) else beats
    if len(beats) and strong.any():
        first, last = np.flatnonzero(strong)[[0, -1]]
        beats = beats[first:last + 1]
    return beats


def meter_from_beats(env, beat_frames):
    """(meter, triple_score): accent periodicity of the beat-synchronous onset strength.
    A bar of 3 makes the accents repeat every 3 beats, a bar of 4 every 2 and 4."""
    if len(beat_frames) < 8:
        return 4, 0.0
    env = np.asarray(env, dtype=np.float64)
    bounds = np.concatenate([beat_frames, [min(len(env), beat_frames[-1] + np.median(np.diff(beat_frames)))]]).astype(int)
    # strength around each beat (a few frames either side)
    strength = np.array([env[max(0, b - 4):b + 5].max() for b in bounds[:-1]])
    ac = autocorrelation(strength)

    def at(lag):
        return ac[lag] if lag < len(ac) else 0.0

    triple = 0.5 * (at(3) + at(6)) - 0.5 * (at(2) + at(4))
    return (3 if triple > 0.05 else 4), float(triple)


def beat_info_from_envelope(env, fps, low_env=None):
    """BeatInfo of a song from its onset envelope(s), by core.music.beats (a tempo that
    may drift or change, the metrical level fixed, downbeats in extra['downbeats'])."""
    from .beats import track_envelope

    song = track_envelope(env, fps, low_env)
    return BeatInfo(float(song.tempo_bpm), song.beat_times, int(song.meter), song.pulse_clarity, song.triple_score,
                    {"downbeats": song.downbeats, "tempo_curve": song.tempo_curve})


def estimate_beats(samples, rate):
    """Tempo (BPM), beat times (s) and meter (3 or 4) of mono audio."""
    env, low, fps = onset_envelopes(samples, rate)
    return beat_info_from_envelope(env, fps, low)


RHYTHM_BEAT_LAGS = (0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0)
RHYTHM_SECONDS_LAGS = np.geomspace(0.1, 2.0, 16)
RHYTHM_FEATURES = 4 + len(RHYTHM_BEAT_LAGS) + len(RHYTHM_SECONDS_LAGS)


def rhythm_features(env, fps=ENV_FPS, beat_frames=None):
    """Tempo and meter descriptors of one window of onset envelope, for the classifier:
    log2 tempo / 120, pulse clarity, triple score, mean onset strength, the onset
    autocorrelation at beat-relative lags and at fixed lags (log-spaced 0.1-2 s).
    beat_frames: beats already tracked over a longer stretch (indices into env), else
    they are tracked here."""
    env = np.asarray(env, dtype=np.float64)
    ac = autocorrelation(env)
    bpm, clarity = tempo_from_envelope(env, fps)
    beats = track_beats(env, fps, bpm) if beat_frames is None else np.asarray(beat_frames, dtype=np.int64)
    _, triple = meter_from_beats(env, beats)
    period = fps * 60.0 / bpm

    def ac_at(lag_frames):
        lag = int(round(lag_frames))
        window = ac[max(0, lag - 1):lag + 2]
        return float(window.max()) if lag < len(ac) and len(window) else 0.0

    beat_lags = [ac_at(m * period) for m in RHYTHM_BEAT_LAGS]
    sec_lags = [ac_at(s * fps) for s in RHYTHM_SECONDS_LAGS]
    head = [np.log2(bpm / PRIOR_BPM), clarity, triple, float(np.log1p(env.mean()))]
    return np.array(head + beat_lags + sec_lags, dtype=np.float32)


BEAT_PROFILE_POSITIONS = 8


def beat_profile(env, beat_frames, positions=BEAT_PROFILE_POSITIONS):
    """Mean onset strength at `positions` evenly spaced points inside each beat (beat
    onset first), normalised to sum 1: where the onsets fall between the beats (eighths,
    syncopation, the cha-cha's 4-and). Uniform when there are too few beats."""
    env = np.asarray(env, dtype=np.float64)
    beats = np.asarray(beat_frames, dtype=np.float64)
    if len(beats) < 3:
        return np.full(positions, 1.0 / positions, dtype=np.float32)
    acc = np.zeros(positions)
    for a, b in zip(beats[:-1], beats[1:]):
        idx = np.round(a + (b - a) * np.arange(positions) / positions).astype(int)
        lo, hi = np.clip(idx - 1, 0, len(env) - 1), np.clip(idx + 1, 0, len(env) - 1)
        acc += np.maximum(np.maximum(env[lo], env[np.clip(idx, 0, len(env) - 1)]), env[hi])
    total = acc.sum()
    return (acc / total if total > 1e-9 else np.full(positions, 1.0 / positions)).astype(np.float32)
