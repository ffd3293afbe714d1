"""Beats to dance to: beat times whose tempo may drift or change within a song, the
metrical level a dancer steps on, the meter (3 or 4 beats a bar) and the downbeats.

1. Local tempo: the onset envelope's autocorrelation in 8 s windows every second (a
   tempogram), a comb over one and two beat periods, a log-normal prior around
   PRIOR_BPM; a Viterbi path through it lets the tempo drift smoothly or jump
   (a tempo change) at a fixed cost.
2. Beats: Ellis' dynamic-programming tracker with the local period from that path.
3. Metrical level: the prior prefers ~120 BPM, so a fast pulse (a 190 BPM click) is first
   found at half speed; when the onsets half-way between the beats are about as strong
   as those on them, the pulse is twice as fast and is tracked again at that tempo.
4. Meter and downbeats: the bar's first beat has the strongest bass (kick, bass note)
   and the most harmonic change; the meter whose bar phase stands out most wins.

numpy only (the add-on runs this in Blender). The classifier's rhythm features keep
using core.music.tempo's fixed-tempo pieces, unchanged."""

from dataclasses import dataclass, field

import numpy as np

from . import tempo

WINDOW_SECONDS = 8.0
HOP_SECONDS = 1.0
MIN_BPM, MAX_BPM = 50.0, 220.0  # tempi searched for the beat
PRIOR_BPM, PRIOR_OCTAVES = 120.0, 1.0
DRIFT_COST = 300.0  # x (octaves of tempo change per hop)^2
JUMP_COST = 2.0  # most a tempo change costs, in units of tempogram salience
# evidence that the beat is twice as fast as tracked (see twice_as_fast); measured: 0.59 for
# accented clicks at 190-210 BPM, 0.85 for the demo's salsa, 0.51 for a rumba with eighths
DOUBLE_EVIDENCE = 0.55
MIN_CLARITY = 0.05  # below this no pulse at all: no beats


@dataclass
class SongBeats:
    beat_times: np.ndarray  # seconds
    tempo_bpm: float  # median over the song
    meter: int  # 3 or 4
    downbeats: np.ndarray  # seconds, a subset of beat_times
    pulse_clarity: float  # 0..1
    tempo_curve: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (time s, bpm) per hop
    triple_score: float = 0.0

    @property
    def beats(self):
        return self.beat_times


def _windows(env, fps):
    """(centres in frames, (W, window) frames of env), zero-padded at the ends."""
    win = int(round(WINDOW_SECONDS * fps))
    hop = int(round(HOP_SECONDS * fps))
    n = len(env)
    centres = np.arange(0, max(n, 1), hop)
    padded = np.concatenate([np.zeros(win // 2), env, np.zeros(win)])
    idx = centres[:, None] + np.arange(win)[None, :]
    return centres, padded[idx]


def tempogram(env, fps):
    """(centres in s, lags in frames, salience (W, lags)): per window, autocorrelation at
    the lag plus half of it at twice the lag, weighted by the tempo prior."""
    centres, frames = _windows(np.asarray(env, dtype=np.float64), fps)
    frames = frames - frames.mean(axis=1, keepdims=True)
    w = frames.shape[1]
    spec = np.fft.rfft(frames, 2 * w, axis=1)
    ac = np.fft.irfft(spec * np.conj(spec), axis=1)[:, :w]
    energy = ac[:, :1]
    ac = np.where(energy > 1e-9, ac / np.maximum(energy, 1e-12), 0.0)
    lo = int(np.floor(fps * 60.0 / MAX_BPM))
    hi = int(np.ceil(fps * 60.0 / MIN_BPM))
    lags = np.arange(lo, hi + 1)

    def at(l):
        # peak within +-1 lag: a beat period rarely falls on a whole frame
        l = np.minimum(l, w - 2)
        return np.maximum(np.maximum(ac[:, l - 1], ac[:, l]), ac[:, l + 1])

    sal = np.maximum(at(lags), 0.0) + 0.5 * np.maximum(at(2 * lags), 0.0)
    bpm = 60.0 * fps / lags
    prior = np.exp(-0.5 * (np.log2(bpm / PRIOR_BPM) / PRIOR_OCTAVES) ** 2)
    return centres / fps, lags, sal * prior[None, :]


def tempo_path(sal, lags):
    """Viterbi path of lags through the tempogram: drift costs DRIFT_COST x octaves^2 per
    hop, any change costs at most JUMP_COST."""
    octave = np.log2(lags.astype(np.float64))
    trans = -np.minimum(DRIFT_COST * (octave[:, None] - octave[None, :]) ** 2, JUMP_COST)  # [to, from]
    score = sal[0].copy()
    back = np.zeros(sal.shape, dtype=np.int64)
    for w in range(1, len(sal)):
        cand = score[None, :] + trans
        back[w] = np.argmax(cand, axis=1)
        score = cand[np.arange(len(lags)), back[w]] + sal[w]
    path = np.empty(len(sal), dtype=np.int64)
    path[-1] = int(np.argmax(score))
    for w in range(len(sal) - 1, 0, -1):
        path[w - 1] = back[w, path[w]]
    return lags[path]


def refine_lag(ac, lag):
    """Sub-frame lag of the autocorrelation peak near `lag` (parabolic)."""
    lag = int(lag)
    if lag < 1 or lag + 1 >= len(ac):
        return float(lag)
    j = lag - 1 + int(np.argmax(ac[lag - 1:lag + 2]))
    j = min(max(j, 1), len(ac) - 2)
    a, b, c = ac[j - 1], ac[j], ac[j + 1]
    denom = a - 2 * b + c
    return float(j) + (float(np.clip(0.5 * (a - c) / denom, -0.5, 0.5)) if abs(denom) > 1e-12 else 0.0)


def track_with_period(env, fps, period, tightness=tempo.TIGHTNESS):
    """Ellis' dynamic-programming beat tracker with a period (frames) per envelope frame."""
    env = np.asarray(env, dtype=np.float64)
    n = len(env)
    period = np.asarray(period, dtype=np.float64)
    if n < 2 * period.min() or env.max() <= 0:
        return np.zeros(0, dtype=np.int64)
    p_mean = float(np.median(period))
    sigma = max(p_mean / 32.0, 1e-3)
    half = int(round(4 * sigma))
    g = np.exp(-0.5 * (np.arange(-half, half + 1) / sigma) ** 2)
    local = np.convolve(env, g, mode="same")
    score = local.copy()
    back = np.full(n, -1, dtype=np.int64)
    offsets = np.arange(-int(round(2 * period.max())), -int(round(period.min() / 2)) + 1)
    block = max(1, -int(offsets[-1]))
    for b0 in range(0, n, block):
        t = np.arange(b0, min(n, b0 + block))
        ratio = -offsets[None, :] / period[t][:, None]
        prev = t[:, None] + offsets[None, :]
        ok = (prev >= 0) & (ratio >= 0.5) & (ratio <= 2.0)
        penalty = -tightness * np.log(np.maximum(ratio, 1e-9)) ** 2
        cand = np.where(ok, score[np.maximum(prev, 0)] + penalty, -np.inf)
        j = np.argmax(cand, axis=1)
        best = cand[np.arange(len(t)), j]
        has = np.isfinite(best)
        score[t[has]] = local[t[has]] + best[has]
        back[t[has]] = prev[np.arange(len(t)), j][has]
    tail = np.arange(max(0, n - int(round(period[-1]))), n)
    t = int(tail[np.argmax(score[tail])])
    beats = [t]
    while back[t] >= 0:
        t = int(back[t])
        beats.append(t)
    beats = np.array(beats[::-1], dtype=np.int64)
    strong = local[beats] > 0.3 * np.median(local[beats])
    if strong.any():
        first, last = np.flatnonzero(strong)[[0, -1]]
        beats = beats[first:last + 1]
    return beats


def _strength(env, frames, reach=3):
    """Onset strength near each frame (max within +-reach)."""
    env = np.asarray(env, dtype=np.float64)
    frames = np.clip(np.round(frames).astype(np.int64), 0, len(env) - 1)
    idx = np.clip(frames[:, None] + np.arange(-reach, reach + 1)[None, :], 0, len(env) - 1)
    return env[idx].max(axis=1)


def halfway_ratio(env, beat_frames):
    """Mean onset strength half-way between beats over that on the beats."""
    if len(beat_frames) < 4:
        return 0.0
    on = _strength(env, beat_frames).mean()
    mid = _strength(env, 0.5 * (beat_frames[:-1] + beat_frames[1:])).mean()
    return float(mid / on) if on > 1e-9 else 0.0


def _ac_peak(ac, lag):
    lag = int(round(lag))
    return float(ac[max(0, lag - 2):lag + 3].max()) if lag + 1 < len(ac) else 0.0


def twice_as_fast(env, ac, beat_frames, period, fps):
    """True when the pulse is twice the tracked tempo: the onsets half-way between beats
    are nearly as strong as those on them (halfway_ratio) times the song repeats about as
    well at half the period as at the period (eighths over a slower beat repeat worse)."""
    if 60.0 * fps / period * 2.0 > MAX_BPM:
        return False
    repeat = _ac_peak(ac, period / 2.0) / max(_ac_peak(ac, period), 1e-9)
    return halfway_ratio(env, beat_frames) * repeat >= DOUBLE_EVIDENCE


def bar_means(strength, meter):
    """Mean strength of the beats at each position of a `meter`-beat bar."""
    return np.array([strength[p::meter].mean() for p in range(meter)])


def bar_contrast(strength, meter):
    """How far the strongest bar position stands out: its mean minus the mean of all beats,
    in standard errors of a position's mean (about 1 for beats without a bar pattern)."""
    strength = np.asarray(strength, dtype=np.float64)
    n = len(strength) // meter
    if n < 2:
        return 0.0
    strength = strength[:n * meter]
    means = bar_means(strength, meter)
    within = strength.reshape(n, meter) - means[None, :]  # spread of the beats around their position's mean
    spread = np.sqrt((within ** 2).sum() / max(1, n * meter - meter)) / np.sqrt(n)
    return float((means.max() - strength.mean()) / max(spread, 1e-9))


TRIPLE_CONTRAST = 3.0  # standard errors a 3/4 bar position must stand out by
PARITY_CONTRAST = 2.5  # ... and the strong beats of a 4/4 bar, else no downbeats are given


def meter_and_downbeats(env, low_env, beat_frames):
    """(meter, downbeat indices into beat_frames, triple score). Beat strength: the bass
    bands' onsets plus the whole band's, each over its mean; a 3/4 bar makes one beat in
    three stand out, a 4/4 bar one in four and one in two (kick on 1 and 3). The
    downbeat of a 4/4 bar: of the two strongest beats (1 and 3), the stronger; none when
    no bar position stands out by PARITY_CONTRAST."""
    if len(beat_frames) < 8:
        return 4, np.arange(0, len(beat_frames), 4), 0.0
    low = _strength(low_env if low_env is not None else env, beat_frames)
    full = _strength(env, beat_frames)
    low, full = low / max(low.mean(), 1e-9), full / max(full.mean(), 1e-9)
    strength = low + full
    best = None
    # the whole band alone as well: where there is no bass (clicks), the bass bands' onsets
    # are noise that can hide a 3/4 accent
    for s in (strength, full):
        z2, z3, z4 = (bar_contrast(s, m) for m in (2, 3, 4))
        if z3 >= TRIPLE_CONTRAST and z3 > max(z2, z4) and (best is None or z3 - max(z2, z4) > best[0]):
            best = (z3 - max(z2, z4), s)
    z2, z3, z4 = (bar_contrast(strength, m) for m in (2, 3, 4))
    triple = z3 - max(z2, z4)
    if best is not None:
        phase = int(np.argmax(bar_means(best[1], 3)))
        return 3, np.arange(phase, len(beat_frames), 3), float(best[0])
    if z2 < PARITY_CONTRAST and z4 < PARITY_CONTRAST:
        return 4, np.zeros(0, dtype=np.int64), float(triple)  # no bar pattern to tell the downbeat by
    parity = int(np.argmax(bar_means(strength, 2)))
    four = bar_means(strength, 4)
    phase = parity if four[parity] >= four[parity + 2] else parity + 2
    return 4, np.arange(phase, len(beat_frames), 4), float(triple)


def track_envelope(env, fps, low_env=None):
    """SongBeats from onset envelopes (core.music.tempo.onset_envelopes)."""
    env = np.asarray(env, dtype=np.float64)
    empty = SongBeats(np.zeros(0), tempo.PRIOR_BPM, 4, np.zeros(0), 0.0)
    if len(env) < 4 or env.max() <= 0:
        return empty
    _, clarity = tempo.tempo_from_envelope(env, fps)
    if clarity < MIN_CLARITY:
        return SongBeats(np.zeros(0), tempo.PRIOR_BPM, 4, np.zeros(0), float(clarity))
    centres, lags, sal = tempogram(env, fps)
    path = tempo_path(sal, lags).astype(np.float64)
    # sub-frame periods from the whole song's autocorrelation near each path lag
    ac = tempo.autocorrelation(env)
    exact = {int(l): refine_lag(ac, l) for l in np.unique(path)}
    path = np.array([exact[int(l)] for l in path])
    frame_period = np.interp(np.arange(len(env)), centres * fps, path)
    beats = track_with_period(env, fps, frame_period)
    if twice_as_fast(env, ac, beats, float(np.median(frame_period)), fps):
        path = path / 2.0
        frame_period = frame_period / 2.0
        beats = track_with_period(env, fps, frame_period)
    if len(beats) == 0:
        return SongBeats(np.zeros(0), tempo.PRIOR_BPM, 4, np.zeros(0), float(clarity))
    meter, down, triple = meter_and_downbeats(env, low_env, beats)
    curve = np.stack([centres, 60.0 * fps / path], axis=1)
    bpm = float(60.0 * fps / np.median(path))
    return SongBeats(beats / fps, bpm, int(meter), beats[down] / fps, float(clarity), curve, triple)


def track(samples, rate):
    """SongBeats of mono audio."""
    env, low, fps = tempo.onset_envelopes(samples, rate)
    return track_envelope(env, fps, low)
