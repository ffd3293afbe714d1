"""Time the numpy style classifier on a 3-minute song (what `--style auto` costs).

    python scripts/bench_classifier.py [--weights assets/weights/classifier.npz] [--audio SONG]

Without --audio it synthesises a 3-minute test signal (drum-like pulses over chords)."""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from core.music import classifier_runtime as cr  # noqa: E402
from core.music import style_timeline as st  # noqa: E402


def synth_song(seconds=180.0, rate=16000, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * rate)) / rate
    beat = (t * 2.0) % 1.0
    drums = rng.normal(0, 0.3, t.size) * np.exp(-beat * 20)
    chords = sum(0.1 * np.sin(2 * np.pi * f * t) for f in (220, 277, 330))
    return (drums + chords).astype(np.float32)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--weights", default=None)
    p.add_argument("--audio", default=None)
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args(argv)
    if args.audio:
        from core.music.decode import decode_audio

        samples, rate = decode_audio(args.audio, cr.RATE)
    else:
        samples, rate = synth_song(), cr.RATE
    runtime = st.load_runtime(args.weights)
    print(f"song {len(samples) / rate:.1f} s, front end {runtime.front_end}/{runtime.head}, "
          f"threads OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}")
    times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        analysis = cr.SongAnalysis(samples, rate)
        t1 = time.perf_counter()
        segs, info = st.classify_samples(samples, rate, runtime)
        t2 = time.perf_counter()
        times.append((t1 - t0, t2 - t1))
    best = min(times, key=lambda x: x[1])
    print(f"analysis (log-mel + onset envelope) {best[0]:.3f} s; full timeline {best[1]:.3f} s "
          f"(best of {args.repeats}); {info['windows']} windows, {len(segs)} segments, tempo {info['tempo']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
