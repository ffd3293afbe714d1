"""Beat annotations for the real validation recordings (../../../../shared/data/music_real_val):
algorithm-assisted, decided by eye. See README.md here for the procedure.

    python tests/data/beats/annotate.py inspect FILE [--bpm B --phase S] --png OUT.png
    python tests/data/beats/annotate.py fit                    # decisions.json -> *.beats

Deliberately independent of core/music (the tracker these annotations test): its own
onset detector (three bands of a 64 ms, 5 ms-hop STFT), its own tempo candidates and
its own grid fit."""

import argparse
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))
DATA = os.path.join(os.path.dirname(REPO), "shared", "data", "music_real_val")
FPS = 200.0
BANDS = ((30.0, 150.0), (150.0, 2000.0), (2000.0, 8000.0))


def load(path):
    import soundfile

    x, rate = soundfile.read(path, dtype="float64", always_2d=True)
    return x.mean(axis=1), rate


def band_novelty(x, rate):
    """(3, frames) positive log-energy flux per band at FPS, each scaled to unit std."""
    hop = int(round(rate / FPS))
    n_fft = 1024
    pad = np.concatenate([np.zeros(n_fft // 2), x, np.zeros(n_fft)])
    n = (len(pad) - n_fft) // hop
    idx = np.arange(n_fft)[None, :] + hop * np.arange(n)[:, None]
    spec = np.abs(np.fft.rfft(pad[idx] * np.hanning(n_fft)[None, :], axis=1)) ** 2
    freqs = np.fft.rfftfreq(n_fft, 1.0 / rate)
    out = []
    for lo, hi in BANDS:
        band = spec[:, (freqs >= lo) & (freqs < hi)]
        loge = np.log1p(1000.0 * band / (band.mean() + 1e-12))
        flux = np.maximum(0.0, np.diff(loge, axis=0, prepend=loge[:1])).mean(axis=1)
        k = int(FPS * 0.4) | 1
        flux = np.maximum(0.0, flux - np.convolve(flux, np.ones(k) / k, mode="same"))
        out.append(flux / (flux.std() + 1e-12))
    return np.array(out)


def novelty(bands):
    return bands.sum(axis=0)


def tempo_candidates(nov, lo_bpm=50, hi_bpm=230, top=6):
    """[(bpm, autocorrelation)] of the strongest autocorrelation peaks."""
    v = nov - nov.mean()
    ac = np.fft.irfft(np.abs(np.fft.rfft(v, 2 * len(v))) ** 2)[:len(v)]
    ac /= ac[0]
    lags = np.arange(int(FPS * 60 / hi_bpm), int(FPS * 60 / lo_bpm))
    a = ac[lags]
    peaks = [i for i in range(1, len(a) - 1) if a[i] > a[i - 1] and a[i] >= a[i + 1]]
    peaks = sorted(peaks, key=lambda i: -a[i])[:top]
    return [(60.0 * FPS / lags[i], float(a[i])) for i in peaks], ac


def grid_phase(nov, bpm):
    """Phase (s) of a bpm grid that collects the most onset strength."""
    period = FPS * 60.0 / bpm
    best = (-1.0, 0.0)
    for ph in np.arange(0, period, 1.0):
        idx = np.round(np.arange(ph, len(nov), period)).astype(int)
        idx = idx[idx < len(nov)]
        best = max(best, (float(nov[idx].mean()), ph / FPS))
    return best[1]


def refine_grid(nov, bpm, span=0.015):
    """(bpm, phase s): the constant-tempo grid within +-span of bpm that collects the most
    onset strength (within +-1 frame of each grid beat)."""
    wide = np.maximum(np.maximum(nov, np.roll(nov, 1)), np.roll(nov, -1))
    best = (-1.0, bpm, 0.0)
    for b in bpm * np.linspace(1 - span, 1 + span, 151):
        period = FPS * 60.0 / b
        for ph in np.arange(0, period, 1.0):
            idx = np.round(np.arange(ph, len(nov) - 1, period)).astype(int)
            best = max(best, (float(wide[idx].mean()), float(b), ph / FPS))
    return best[1], best[2]


def fit_beats(nov, bpm, phase, start=None, end=None, reach=0.07, half_window=8):
    """Beat times from a grid (bpm, phase) refined onto onsets: each grid beat takes the
    strongest onset peak within +-reach s (if one stands out), then a local linear fit
    of those times against the beat number over +-half_window beats smooths the result
    (a tempo that may drift; beats without an onset are placed by the fit)."""
    period = 60.0 / bpm
    duration = len(nov) / FPS
    start = phase if start is None else start
    end = duration if end is None else end
    grid = np.arange(start, end - 0.02, period)
    med = np.median(nov)
    times, found = [], []
    for b in grid:
        lo, hi = int(max(0, (b - reach) * FPS)), int(min(len(nov) - 1, (b + reach) * FPS))
        seg = nov[lo:hi + 1]
        j = int(np.argmax(seg))
        if seg[j] > 2.0 * med + 0.5:
            times.append((lo + j) / FPS)
            found.append(True)
        else:
            times.append(b)
            found.append(False)
    times, found = np.array(times), np.array(found)
    k = np.arange(len(grid))
    out = np.empty(len(grid))
    for i in range(len(grid)):
        sel = (np.abs(k - i) <= half_window) & found
        if sel.sum() >= 4:
            w = 1.0 / (1.0 + (np.abs(k[sel] - i) / half_window) ** 2)
            A = np.stack([np.ones(sel.sum()), k[sel] - i], axis=1)
            coef = np.linalg.lstsq(A * w[:, None], times[sel] * w, rcond=None)[0]
            # robust step: drop the worst residual once
            res = np.abs(A @ coef - times[sel])
            if len(res) > 5:
                keep = res < max(0.02, 2.5 * np.median(res))
                coef = np.linalg.lstsq(A[keep] * w[keep, None], times[sel][keep] * w[keep], rcond=None)[0]
            out[i] = coef[0]
        else:
            out[i] = grid[i]
    return out, found


def inspect(path, png, bpm=None, phase=None, beats=None, seconds_per_row=5.0, rows=None, tail=False):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x, rate = load(path)
    bands = band_novelty(x, rate)
    nov = novelty(bands)
    cands, ac = tempo_candidates(nov)
    if bpm is None:
        bpm = cands[0][0]
    if phase is None:
        phase = grid_phase(nov, bpm)
    duration = len(nov) / FPS
    rows = rows or int(np.ceil(min(duration, 30.0) / seconds_per_row))
    fig, axes = plt.subplots(rows + 1, 1, figsize=(14, 1.6 * (rows + 1)))
    bpms = 60.0 * FPS / np.arange(1, len(ac))
    sel = (bpms > 45) & (bpms < 240)
    axes[0].plot(bpms[sel], ac[1:][sel], lw=0.8)
    for c, a in cands:
        axes[0].annotate(f"{c:.1f}", (c, a), fontsize=7)
    axes[0].set_xscale("log")
    axes[0].set_title(f"{os.path.basename(path)}: autocorrelation vs BPM; grid {bpm:.2f} BPM phase {phase:.3f}", fontsize=9)
    t = np.arange(len(nov)) / FPS
    grid = np.arange(phase, duration, 60.0 / bpm) if beats is None else np.asarray(beats)
    colours = ("tab:red", "tab:green", "tab:blue")
    starts = [r * seconds_per_row for r in range(rows)]
    if tail:  # half the rows from the end: drift shows there
        half = rows // 2
        starts = starts[:rows - half] + [duration - (half - r) * seconds_per_row for r in range(half)]
    for r in range(rows):
        ax = axes[r + 1]
        lo = starts[r]
        hi = lo + seconds_per_row
        m = (t >= lo) & (t < hi)
        for b in range(3):
            ax.plot(t[m], bands[b][m] + 4 * (2 - b), lw=0.6, color=colours[b])
        for g in grid[(grid >= lo) & (grid < hi)]:
            ax.axvline(g, color="k", lw=0.6, alpha=0.6)
        ax.set_xlim(lo, hi)
        ax.set_yticks([])
        ax.tick_params(labelsize=7)
    fig.tight_layout()
    fig.savefig(png, dpi=70)
    print(f"{os.path.basename(path)}: candidates " + ", ".join(f"{c:.1f} ({a:.2f})" for c, a in cands))


def fit_all():
    with open(os.path.join(HERE, "decisions.json")) as f:
        decisions = json.load(f)
    for name, d in decisions.items():
        if d.get("beats") is False:
            continue
        path = os.path.join(DATA, d["folder"], name + ".flac")
        x, rate = load(path)
        nov = novelty(band_novelty(x, rate))
        bpm, phase = refine_grid(nov, d["bpm"])
        if "phase" in d:  # a phase decided by eye (s), e.g. the other half of the beat
            phase = float(d["phase"]) % (60.0 / bpm)
        beats, found = fit_beats(nov, bpm, phase, d.get("start"), d.get("end"))
        out = os.path.join(HERE, name + ".beats")
        with open(out, "w") as f:
            f.write(f"# {name}: {len(beats)} beats, {bpm:.2f} BPM grid, {found.mean():.2f} snapped to an onset; "
                    f"{d.get('note', '')}\n")
            for b in beats:
                f.write(f"{b:.3f}\n")
        print(f"{name}: {len(beats)} beats, {found.mean():.2f} on an onset")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__)
    sub = p.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("inspect")
    a.add_argument("file")
    a.add_argument("--png", required=True)
    a.add_argument("--bpm", type=float)
    a.add_argument("--phase", type=float)
    a.add_argument("--beats", help="a .beats file to overlay instead of a grid")
    a.add_argument("--rows", type=int)
    a.add_argument("--tail", action="store_true", help="show the last rows from the end of the file")
    sub.add_parser("fit")
    args = p.parse_args(argv)
    if args.cmd == "inspect":
        beats = None
        if args.beats:
            beats = np.loadtxt(args.beats, comments="#")
        inspect(args.file, args.png, args.bpm, args.phase, beats, rows=args.rows, tail=args.tail)
    else:
        fit_all()
    return 0


if __name__ == "__main__":
    sys.exit(main())
