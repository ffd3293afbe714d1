"""Dance on the beat: a smooth, monotone time warp of a generated dance that moves its
motion beats (core.metrics.beats.motion_beat_frames: the dips of the mean joint speed)
onto the music's beats.

1. Per style segment (the style timeline's boundaries, the song's start and end are
   fixed points of the warp), choose the accent grid: every beat, or every second beat
   (4/4 and faster music, when the segment's own motion accents are slow enough; see
   choose_level), and assign motion beats to grid beats by dynamic programming: each
   assigned motion beat is a knot (output time: the frame of its music beat or the frame
   next to it, both within the +-1 frame of "on the beat"; source time); the secant playback rate
   between knots stays within ASSIGN_RATE, changes little from one knot interval to the
   next, and assigning as many (deep) motion beats as possible comes first, warping as
   little as possible second. A motion beat that cannot be moved far enough stays where
   the warp takes it.
2. The warp is a monotone map through the knots whose playback rate is continuous and
   flat at each knot (PCHIP's slope there; see _hermite), so a moved motion beat keeps
   its shape; the rate is checked on a fine grid against RATE_BOUNDS and MAX_RATE_STEP
   (the most it may change within one beat), and a knot next to a violation is dropped
   until none is left.
3. The poses are sampled along the warp with Catmull-Rom interpolation: every output frame
   comes from its own, strictly increasing source time (no frame is dropped or repeated).

Same inputs, same warp (no random choice). numpy only: the add-on runs this in Blender."""

import math
from dataclasses import dataclass, field

import numpy as np

from ..metrics.beats import motion_beat_frames

RATE_BOUNDS = (0.8, 1.25)  # local playback rate, source seconds per output second
ASSIGN_RATE = (0.85, 1.18)  # secant rates between knots: headroom for the rate's bump inside an interval
MAX_RATE_STEP = 0.2  # most the rate may change within any one beat
MAX_KNOT_RATE_STEP = 0.25  # most the secant rate may change from one knot interval to the next
MAX_SHIFT = 0.6  # s: farthest grid beat a motion beat may be moved to
PREDECESSOR_SECONDS = 8.0  # an assigned motion beat follows one at most this long before it (or the start)
PIN_MARGIN = 0.08  # s: motion beats this close to a fixed point are left alone
UNASSIGNED_COST = 1.0  # per motion beat left off the grid (times 0.5 + its dip depth)
WARP_COST = 4.0  # x seconds x log(rate)^2
RATE_CHANGE_COST = 4.0  # x (log rate - log previous rate)^2
SNAP_COST = 0.2  # per output frame between a motion beat's landing frame and its music beat
MIN_BEATS = 2
FAST_BEAT = 0.4  # s (150 BPM): faster beats may be accented every second one


@dataclass
class Warp:
    """Monotone map from output time t to source time s through knots (see _hermite)."""
    t: np.ndarray  # knot output times (s), strictly increasing, first 0, last the duration
    s: np.ndarray  # knot source times (s), strictly increasing
    slopes: np.ndarray  # ds/dt at the knots

    def source_time(self, times):
        return _hermite(self.t, self.s, self.slopes, times)[0]

    def rate(self, times):
        return _hermite(self.t, self.s, self.slopes, times)[1]


@dataclass
class SyncReport:
    """What the sync did: for the CLI's message, the npz and the tests."""
    applied: bool = False
    motion_beats: int = 0  # in the generated motion
    assigned: int = 0  # moved onto a music beat
    levels: list = field(default_factory=list)  # per segment: 1 (every beat), 2 (every second), 0 (none)
    rate_range: tuple = (1.0, 1.0)
    max_rate_step: float = 0.0  # largest change of the rate within one beat
    warnings: list = field(default_factory=list)


def pchip_slopes(x, y):
    """Fritsch-Carlson / Fritsch-Butland slopes of the monotone cubic through (x, y), as
    scipy's PchipInterpolator (three-point ends, sign-corrected; equal to 1e-15)."""
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    h = np.diff(x)
    delta = np.diff(y) / h
    n = len(x)
    d = np.zeros(n)
    if n == 2:
        d[:] = delta[0]
        return d
    w1 = 2.0 * h[1:] + h[:-1]
    w2 = h[1:] + 2.0 * h[:-1]
    same = (delta[:-1] * delta[1:]) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        inner = (w1 + w2) / (w1 / delta[:-1] + w2 / delta[1:])
    d[1:-1] = np.where(same, inner, 0.0)
    for end, (h0, h1, d0, d1) in ((0, (h[0], h[1], delta[0], delta[1])), (n - 1, (h[-1], h[-2], delta[-1], delta[-2]))):
        slope = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1)
        if np.sign(slope) != np.sign(d0):
            slope = 0.0
        elif np.sign(d0) != np.sign(d1) and abs(slope) > abs(3.0 * d0):
            slope = 3.0 * d0
        d[end] = slope
    return d


def _hermite(x, y, d, times):
    """Value and derivative of the map through (x, y) whose rate is d at the knots, flat
    there (zero second derivative, so a motion beat on a knot keeps its shape), and
    rate(u) = d0 + (d1 - d0) smoothstep(u) + c bump(u) inside, with the bump 30 u^2 (1-u)^2
    sized so the interval's mean rate is its secant."""
    times = np.asarray(times, dtype=np.float64)
    i = np.clip(np.searchsorted(x, times, side="right") - 1, 0, len(x) - 2)
    h = x[i + 1] - x[i]
    u = (times - x[i]) / h
    d0, d1 = d[i], d[i + 1]
    c = (y[i + 1] - y[i]) / h - 0.5 * (d0 + d1)
    u2, u3 = u * u, u * u * u
    slope = d0 + (d1 - d0) * (3 * u2 - 2 * u3) + c * 30.0 * u2 * (1 - u) ** 2
    # integral over [0, u] of the rate, times h
    value = y[i] + h * (d0 * u + (d1 - d0) * (u3 - 0.5 * u2 * u2) + c * (10 * u3 - 15 * u2 * u2 + 6 * u2 * u3))
    return value, slope


def identity_warp(duration):
    return Warp(np.array([0.0, duration]), np.array([0.0, duration]), np.ones(2))


# ---------------------------------------------------------------- assignment

def frame_targets(grid, fps_out, t0, t1):
    """(times, costs): the output frames a motion beat may land on for each grid beat:
    the frame nearest the beat, and the frames next to it that are still within one frame
    of it (a small cost per frame away: they give the warp room where the nearest frame
    would need too fast or too slow a rate)."""
    step = 1.0 / fps_out
    times, costs = [], []
    for b in grid:
        f = np.arange(math.floor(b * fps_out) - 1, math.ceil(b * fps_out) + 2) * step
        near = f[(np.abs(f - b) <= step + 1e-9) & (f > t0) & (f < t1)]
        times += near.tolist()
        costs += (SNAP_COST * np.abs(near - b) * fps_out).tolist()
    order = np.argsort(times, kind="stable")
    return np.asarray(times)[order], np.asarray(costs)[order]


def _transition(pt, ps, pk, pc, plr, t, s, before, rate):
    """Costs (candidates, predecessors) of going from predecessor nodes to (t, s) pairs,
    inf where the secant rate or its change is out of bounds; and the log rates."""
    lo, hi = rate
    dt, ds = t[:, None] - pt[None, :], s[:, None] - ps[None, :]
    ok = (dt > 1e-6) & (ds > 1e-6)
    r = np.where(ok, ds / np.where(ok, dt, 1.0), 1.0)
    lr = np.log(r)
    first = pk[None, :] < 0
    ok &= (r >= lo) & (r <= hi) & (first | (np.abs(r - np.exp(plr)[None, :]) <= MAX_KNOT_RATE_STEP))
    total = (pc[None, :] + before + WARP_COST * dt * lr ** 2
             + np.where(first, 0.0, RATE_CHANGE_COST * (lr - plr[None, :]) ** 2))
    return np.where(ok, total, np.inf), lr


def assign(motion, dips, grid, t0, t1, fps_out, rate=ASSIGN_RATE):
    """Dynamic programming: which motion beats (source times, sorted) go onto which grid
    beats (output times, sorted; each onto an output frame within one frame of it) between
    the fixed points t0 and t1. Returns (cost, knots) with knots a list of (output time,
    source time)."""
    targets, snap = frame_targets(grid, fps_out, t0, t1)
    motion = np.asarray(motion, dtype=np.float64)
    size = 1 + len(motion) * max(1, int(np.ceil(2 * MAX_SHIFT * fps_out)) + 3)
    nt, ns, nk = np.zeros(size), np.zeros(size), np.zeros(size, dtype=np.int64)
    nc, nlr, back = np.zeros(size), np.zeros(size), np.zeros(size, dtype=np.int64)
    nt[0], ns[0], nk[0], back[0] = t0, t0, -1, -1
    count = 1
    penalty = UNASSIGNED_COST * (0.5 + np.asarray(dips, dtype=np.float64))
    skipped_before = np.concatenate([[0.0], np.cumsum(penalty)])  # cost of leaving beats 0..k-1 out
    for k, m in enumerate(motion):
        near = np.abs(targets - m) <= MAX_SHIFT
        if not near.any():
            continue
        # predecessors: the start pin and the nodes of the last PREDECESSOR_SECONDS
        first = int(np.searchsorted(ns[1:count], m - PREDECESSOR_SECONDS)) + 1
        idx = np.concatenate([[0], np.arange(first, count)])
        gap = skipped_before[k] - skipped_before[nk[idx] + 1]  # motion beats left out in between
        total, lr = _transition(nt[idx], ns[idx], nk[idx], nc[idx], nlr[idx], targets[near],
                                np.full(near.sum(), m), gap[None, :] + snap[near][:, None], rate)
        j = np.argmin(total, axis=1)
        rows = np.arange(len(j))
        best = total[rows, j]
        keep = np.isfinite(best)
        n = int(keep.sum())
        nt[count:count + n], ns[count:count + n], nk[count:count + n] = targets[near][keep], m, k
        nc[count:count + n], nlr[count:count + n] = best[keep], lr[rows, j][keep]
        back[count:count + n] = idx[j[keep]]
        count += n
    tail = skipped_before[-1] - skipped_before[nk[:count] + 1]
    total, _ = _transition(nt[:count], ns[:count], nk[:count], nc[:count], nlr[:count], np.array([t1]),
                           np.array([t1]), tail[None, :], rate)
    j = int(np.argmin(total[0]))
    if not np.isfinite(total[0, j]):  # the start pin always reaches the end at rate 1
        return float(skipped_before[-1]), []
    cost, knots = float(total[0, j]), []
    while j > 0:
        knots.append((float(nt[j]), float(ns[j])))
        j = int(back[j])
    return cost, knots[::-1]


def accent_grids(beats, level, downbeats=None):
    """The grid(s) a segment may accent: every beat (level 1), or every second beat
    (level 2; the half that holds the downbeats when they are known, else both, and the
    assignment picks)."""
    beats = np.asarray(beats, dtype=np.float64)
    if level == 1:
        return [beats]
    if downbeats is not None and len(downbeats):
        first = int(np.argmin(np.abs(beats - downbeats[0])))
        return [beats[first % 2::2]]
    return [beats[0::2], beats[1::2]]


def choose_level(motion, grid_beats, meter):
    """Accent every second beat when the music is fast (a beat under FAST_BEAT s), in an
    even meter, and the segment's own motion accents come at least two beats apart (a
    slow style on fast music); otherwise every beat, which also moves the motion least."""
    if meter % 2 or len(motion) < 3 or len(grid_beats) < 4:
        return 1
    interval = float(np.median(np.diff(motion)))
    period = float(np.median(np.diff(grid_beats)))
    return 2 if period <= FAST_BEAT and 2.0 * period <= interval else 1


# ---------------------------------------------------------------- the warp

def _rate_problems(warp, period, fps_check=100.0):
    """(worst interval index or None, min rate, max rate, max change within one beat)."""
    n = max(2, int(math.ceil(warp.t[-1] * fps_check)) + 1)
    grid = np.linspace(warp.t[0], warp.t[-1], n)
    rate = warp.rate(grid)
    lo, hi = RATE_BOUNDS
    window = max(1, int(round(period * fps_check)))
    if len(rate) > window:
        stack = np.lib.stride_tricks.sliding_window_view(rate, window + 1)
        step = stack.max(axis=1) - stack.min(axis=1)
        where_step = np.argmax(step)
        max_step = float(step[where_step])
    else:
        max_step, where_step = float(rate.max() - rate.min()), 0
    bad = None
    if rate.min() < lo - 1e-9 or rate.max() > hi + 1e-9:
        worst = int(np.argmax(np.maximum(lo - rate, rate - hi)))
        bad = grid[worst]
    elif max_step > MAX_RATE_STEP + 1e-9:
        bad = grid[where_step + window // 2]
    interval = None if bad is None else int(np.clip(np.searchsorted(warp.t, bad, side="right") - 1, 0, len(warp.t) - 2))
    return interval, float(rate.min()), float(rate.max()), max_step


def build_warp(knots, pins, period):
    """The warp through pins + knots (rates at the knots: PCHIP slopes); knots next to a
    rate violation are dropped until the rate keeps RATE_BOUNDS and MAX_RATE_STEP. knots: list of (t, s, dip); pins: sorted
    fixed points (0 ... duration). Returns (warp, kept knots, (min, max rate, max step))."""
    knots = sorted(knots)
    pin_set = set(pins)
    while True:
        pts = sorted([(p, p, np.inf) for p in pins] + list(knots))
        t = np.array([p[0] for p in pts])
        s = np.array([p[1] for p in pts])
        warp = Warp(t, s, pchip_slopes(t, s))
        interval, lo, hi, step = _rate_problems(warp, period)
        if interval is None or not knots:
            return warp, knots, (lo, hi, step)
        # drop the shallower removable knot at the ends of the worst interval
        ends = [pts[i] for i in (interval, interval + 1) if pts[i][0] not in pin_set or np.isfinite(pts[i][2])]
        ends = [p for p in ends if np.isfinite(p[2])] or [min(knots, key=lambda p: abs(p[0] - t[interval]))]
        knots.remove(min(ends, key=lambda p: p[2]))


def plan_warp(poses, fps, duration, beat_times, fps_out, boundaries=(), meter=4, downbeats=None,
              segment_levels=None):
    """(Warp or None, SyncReport) for source poses (frames at `fps`) of a dance
    `duration` seconds long. boundaries: style segment boundaries (s), kept fixed.
    segment_levels: force 1 or 2 per segment (the benchmark's ablations), else chosen.
    None when there is nothing to do (no beats): the dance stays as generated."""
    report = SyncReport()
    beats = np.sort(np.asarray(beat_times if beat_times is not None else [], dtype=np.float64).ravel())
    beats = beats[np.isfinite(beats) & (beats >= 0) & (beats <= duration)]
    frames, dips = motion_beat_frames(poses, fps) if len(poses) >= 3 else (np.zeros(0, np.int64), np.zeros(0))
    motion = frames / float(fps)
    keep = motion <= duration
    motion, dips = motion[keep], dips[keep]
    report.motion_beats = int(len(motion))
    if len(beats) < MIN_BEATS:
        report.warnings.append("no music beats found (silence or no steady pulse): the dance is left as generated")
        return None, report
    if len(motion) == 0:
        report.warnings.append("the generated motion has no clear accents to move onto the beat: left as generated")
        return None, report
    pins = sorted({0.0, float(duration)} | {float(b) for b in boundaries if 0.0 < b < duration})
    period = float(np.median(np.diff(beats)))
    knots = []
    for n, (t0, t1) in enumerate(zip(pins[:-1], pins[1:])):
        inside = (motion > t0 + PIN_MARGIN) & (motion < t1 - PIN_MARGIN)
        m, w = motion[inside], dips[inside]
        seg_beats = beats[(beats > t0) & (beats < t1)]
        if len(m) == 0 or len(seg_beats) == 0:
            report.levels.append(0)
            continue
        level = segment_levels[n] if segment_levels is not None else choose_level(m, seg_beats, meter)
        if level == 2 and segment_levels is None and (downbeats is None or len(downbeats) == 0):
            level = 1  # which half of the beats is strong is unknown: the wrong half would be off the beat
        best = None
        for grid in accent_grids(seg_beats, level, downbeats):
            cost, chosen = assign(m, w, grid, t0, t1, fps_out)
            if best is None or cost < best[0]:
                best = (cost, chosen)
        report.levels.append(int(level))
        depth = dict(zip(m.tolist(), w.tolist()))
        knots += [(bt, bs, depth[bs]) for bt, bs in best[1]]
    warp, kept, (lo, hi, step) = build_warp(knots, pins, period)
    report.assigned = len(kept)
    report.rate_range = (lo, hi)
    report.max_rate_step = step
    report.applied = bool(kept)
    if not kept:
        report.warnings.append("no motion beat could be moved onto a beat within the rate bounds: left as generated")
        return None, report
    return warp, report


def sample_poses(poses, fps, source_times):
    """Poses at the given source times (s), Catmull-Rom interpolation between frames at
    `fps` (exact at whole frames; ends held)."""
    poses = np.asarray(poses)
    n = len(poses)
    x = np.clip(np.asarray(source_times, dtype=np.float64) * fps, 0.0, n - 1)
    i = np.minimum(np.floor(x).astype(np.int64), n - 1)
    f = (x - i)[:, None, None]
    p0, p1 = poses[np.maximum(i - 1, 0)], poses[i]
    p2, p3 = poses[np.minimum(i + 1, n - 1)], poses[np.minimum(i + 2, n - 1)]
    f2, f3 = f * f, f * f * f
    out = (p1 + 0.5 * f * (p2 - p0) + f2 * (p0 - 2.5 * p1 + 2.0 * p2 - 0.5 * p3)
           + f3 * (1.5 * (p1 - p2) + 0.5 * (p3 - p0)))
    return out.astype(poses.dtype)


def sync_times(poses, fps, num_frames, fps_out, duration, beat_times, boundaries=(), meter=4, downbeats=None,
               segment_levels=None):
    """(the source time (s) of each of `num_frames` output frames at fps_out, or None when
    nothing was done, SyncReport): the warp planned on `poses`, to sample them (or any
    sequence frame-aligned with them) with sample_poses."""
    warp, report = plan_warp(poses, fps, duration, beat_times, fps_out, boundaries, meter, downbeats, segment_levels)
    if warp is None:
        return None, report
    return warp.source_time(np.arange(num_frames) / float(fps_out)), report


def sync_poses(poses, fps, num_frames, fps_out, duration, beat_times, boundaries=(), meter=4, downbeats=None,
               segment_levels=None):
    """(poses at fps_out (num_frames, 25, 2) or None when nothing was done, SyncReport)."""
    times, report = sync_times(poses, fps, num_frames, fps_out, duration, beat_times, boundaries, meter, downbeats,
                               segment_levels)
    return (None if times is None else sample_poses(poses, fps, times)), report
