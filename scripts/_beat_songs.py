"""Synthetic test songs with a known beat grid, for scripts/bench_beats.py: drums, bass,
chords and a melody rendered in numpy (mma and fluidsynth are not needed), humanised
with seeded timing and loudness jitter. Each function returns (samples float32 at
`rate`, beat times, downbeat times); the grid is the written one, not the jittered
note onsets.

    groove(120)         4/4 pop groove: kick 1 and 3, snare 2 and 4, hi-hat eighths
    waltz(90)           3/4: bass on 1, chord on 2 and 3, a legato melody, no drums
    clave(180)          son clave 2-3, cowbell quarters, conga tumbao, anticipated bass
    tempo_change(100, 130)  the groove, its tempo jumping half-way
"""

import numpy as np

RATE = 16000
A4 = 440.0


def _hz(midi):
    return A4 * 2.0 ** ((midi - 69) / 12.0)


class Score:
    def __init__(self, seconds, rate, seed):
        self.rate = rate
        self.out = np.zeros(int(round(seconds * rate)) + rate, dtype=np.float64)
        self.rng = np.random.default_rng(seed)

    def add(self, time, sound, gain=1.0, jitter=0.006):
        sound = sound.copy()
        fade = min(len(sound), int(0.02 * self.rate))  # no click where a note stops
        sound[len(sound) - fade:] *= np.linspace(1.0, 0.0, fade)
        t = time + self.rng.normal(0.0, jitter)
        i = max(0, int(round(t * self.rate)))
        seg = sound[:max(0, len(self.out) - i)] * gain * (1.0 + self.rng.normal(0.0, 0.08))
        self.out[i:i + len(seg)] += seg

    def finish(self, seconds):
        x = self.out[:int(round(seconds * self.rate))]
        return (0.5 * x / max(1e-9, np.abs(x).max())).astype(np.float32)


def _t(seconds, rate):
    return np.arange(int(seconds * rate)) / rate


def kick(rate):
    t = _t(0.35, rate)
    freq = 50.0 + 90.0 * np.exp(-t * 30.0)
    return np.sin(2 * np.pi * np.cumsum(freq) / rate) * np.exp(-t * 9.0)


def snare(rate, rng):
    t = _t(0.2, rate)
    noise = rng.normal(0, 1, len(t))
    noise = noise - np.concatenate([[0.0], noise[:-1]]) * 0.6  # a little brighter
    return 0.5 * noise * np.exp(-t * 25.0) + 0.4 * np.sin(2 * np.pi * 190.0 * t) * np.exp(-t * 30.0)


def hihat(rate, rng, length=0.05):
    t = _t(length, rate)
    noise = rng.normal(0, 1, len(t))
    noise = np.diff(noise, prepend=0.0)  # high-passed
    return 0.25 * noise * np.exp(-t / (length / 4.0))


def tone(rate, midi, seconds, harmonics=(1.0, 0.5, 0.25), attack=0.005, decay=4.0):
    t = _t(seconds, rate)
    f = _hz(midi)
    x = sum(a * np.sin(2 * np.pi * f * (k + 1) * t) for k, a in enumerate(harmonics) if f * (k + 1) < rate / 2)
    env = np.minimum(1.0, t / attack) * np.exp(-t * decay)
    return x * env


def clave_click(rate):
    t = _t(0.06, rate)
    return np.sin(2 * np.pi * 2500.0 * t) * np.exp(-t * 80.0)


def cowbell(rate):
    t = _t(0.15, rate)
    sq = np.sign(np.sin(2 * np.pi * 560.0 * t)) + np.sign(np.sin(2 * np.pi * 845.0 * t))
    return 0.3 * sq * np.exp(-t * 18.0)


def conga(rate, open_tone=True):
    t = _t(0.25, rate)
    f = 200.0 if open_tone else 330.0
    return np.sin(2 * np.pi * f * t) * np.exp(-t * (12.0 if open_tone else 30.0))


PROGRESSION = [(57, (0, 3, 7)), (53, (0, 4, 7)), (48, (0, 4, 7)), (55, (0, 4, 7))]  # Am F C G


def _grid(bpm_parts, seconds, first=0.5):
    """Beat times for [(bpm, until_seconds), ...] (a tempo that changes at the given times)."""
    beats, t = [], first
    for bpm, until in bpm_parts:
        while t < min(until, seconds - 0.05):
            beats.append(t)
            t += 60.0 / bpm
    return np.array(beats)


def _pop(beats, seconds, rate, seed, meter=4):
    s = Score(seconds, rate, seed)
    k, sn = kick(rate), snare(rate, s.rng)
    for n, b in enumerate(beats):
        period = (beats[n + 1] - b) if n + 1 < len(beats) else (b - beats[n - 1])
        pos = n % meter
        bar = n // meter
        root, chord = PROGRESSION[bar % len(PROGRESSION)]
        if pos in (0, 2):
            s.add(b, k, 1.0)
        else:
            s.add(b, sn, 0.8)
        s.add(b, hihat(rate, s.rng), 0.5)
        s.add(b + period / 2, hihat(rate, s.rng), 0.3)
        s.add(b, tone(rate, root - 12, period * 0.9, (1.0, 0.3), decay=3.0), 0.5)
        if pos == 0:
            for iv in chord:
                s.add(b, tone(rate, root + 12 + iv, period * meter, (0.6, 0.2, 0.1), attack=0.05, decay=0.6), 0.12)
    return s.finish(seconds), beats, beats[0::meter]


def groove(bpm=120.0, seconds=20.0, rate=RATE, seed=0):
    return _pop(_grid([(bpm, seconds)], seconds), seconds, rate, seed)


def tempo_change(bpm1=100.0, bpm2=130.0, seconds=20.0, rate=RATE, seed=0):
    return _pop(_grid([(bpm1, seconds / 2.0), (bpm2, seconds)], seconds), seconds, rate, seed)


def waltz(bpm=90.0, seconds=20.0, rate=RATE, seed=0):
    beats = _grid([(bpm, seconds)], seconds)
    s = Score(seconds, rate, seed)
    period = 60.0 / bpm
    melody = [76, 74, 72, 74, 76, 76, 76, 74, 74, 74, 76, 79]
    for n, b in enumerate(beats):
        pos, bar = n % 3, n // 3
        root, chord = PROGRESSION[bar % len(PROGRESSION)]
        if pos == 0:
            s.add(b, tone(rate, root - 12, period * 1.5, (1.0, 0.4, 0.2), decay=2.0), 0.8)
            s.add(b, tone(rate, melody[bar % len(melody)], period * 3, (0.5, 0.2), attack=0.06, decay=0.5), 0.35)
        else:
            for iv in chord:
                s.add(b, tone(rate, root + 12 + iv, period * 0.6, (0.6, 0.3, 0.1), decay=5.0), 0.22)
    return s.finish(seconds), beats, beats[0::3]


# son clave 2-3 over two bars of 4 beats, in beats from the first downbeat
CLAVE_23 = (1.0, 2.0, 4.0, 5.5, 7.0)
TUMBAO_SLAP = (1.0, 5.0)
TUMBAO_OPEN = (3.0, 3.5, 7.0, 7.5)
BASS_TUMBAO = (1.5, 3.0, 5.5, 7.0)  # anticipated: on 2-and and 4 of each bar
MONTUNO = (0.0, 1.0, 1.5, 2.5, 3.0, 4.0, 4.5, 5.5, 6.0, 6.5, 7.5)


def clave(bpm=180.0, seconds=20.0, rate=RATE, seed=0):
    beats = _grid([(bpm, seconds)], seconds)
    s = Score(seconds, rate, seed)
    period = 60.0 / bpm
    click, bell = clave_click(rate), cowbell(rate)
    slap, open_tone = conga(rate, False), conga(rate, True)
    two_bars = 8 * period
    n_cycles = int(np.ceil((beats[-1] - beats[0]) / two_bars)) + 1
    for c in range(n_cycles):
        start = beats[0] + c * two_bars
        root, chord = PROGRESSION[c % len(PROGRESSION)]
        for pos in CLAVE_23:
            s.add(start + pos * period, click, 0.7)
        for pos in TUMBAO_SLAP:
            s.add(start + pos * period, slap, 0.5)
        for pos in TUMBAO_OPEN:
            s.add(start + pos * period, open_tone, 0.5)
        for pos in BASS_TUMBAO:
            s.add(start + pos * period, tone(rate, root - 12, period * 1.4, (1.0, 0.3), decay=2.0), 0.7)
        for k, pos in enumerate(MONTUNO):
            note = root + 12 + chord[k % 3]
            s.add(start + pos * period, tone(rate, note, period * 0.45, (0.6, 0.3, 0.15), decay=6.0), 0.25)
    for b in beats:
        s.add(b, bell, 0.45)
    sound = s.finish(seconds)
    return sound, beats[beats < seconds], beats[0::4]


SONGS = {
    "groove 120 BPM 4/4": lambda seconds, seed: groove(120.0, seconds, seed=seed),
    "waltz 90 BPM 3/4": lambda seconds, seed: waltz(90.0, seconds, seed=seed),
    "clave 180 BPM": lambda seconds, seed: clave(180.0, seconds, seed=seed),
    "tempo change 100 -> 130 BPM": lambda seconds, seed: tempo_change(100.0, 130.0, seconds, seed=seed),
}
