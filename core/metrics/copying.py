"""Copy check: are generated clips closer to the training set than unseen real clips are?

A generator that memorised its training windows scores well on every distribution metric
(its FID can even drop below the real-vs-real value). The check: for each generated
window, the distance to its nearest training window; the same for each held-out real
window (real dancing the model never saw). Generated clips pass when they are no closer
to the training set than the held-out ones: median and 5th percentile of the nearest
distances both at least the held-out values.

Distance: root-mean-square over all frames, joints and axes of two windows in body units,
each shifted so its first frame's mid-hip is the origin (so travel direction counts, but
not where the window started)."""

import numpy as np

from ..skeleton import MID_HIP


def _flat(windows):
    w = np.asarray(windows, dtype=np.float64)
    w = w - w[:, :1, MID_HIP:MID_HIP + 1]
    return w.reshape(len(w), -1)


def nearest_distances(queries, references, chunk=512):
    """RMS distance of each query window (M, T, 25, 2) to its nearest reference window."""
    q, r = _flat(queries), _flat(references)
    r_sq = (r ** 2).sum(axis=1)
    out = np.empty(len(q))
    for start in range(0, len(q), chunk):
        block = q[start:start + chunk]
        d2 = (block ** 2).sum(axis=1)[:, None] + r_sq[None] - 2.0 * block @ r.T
        out[start:start + chunk] = np.sqrt(np.maximum(d2.min(axis=1), 0.0) / q.shape[1])
    return out


def copy_check(generated, heldout, training):
    """Summary dict of the nearest-neighbour distances of generated and held-out real
    windows to the training windows, and whether the generated ones pass."""
    g = nearest_distances(generated, training)
    h = nearest_distances(heldout, training)
    summary = {"generated_median": float(np.median(g)), "heldout_median": float(np.median(h)),
               "generated_p5": float(np.percentile(g, 5)), "heldout_p5": float(np.percentile(h, 5)),
               "generated_windows": int(len(g)), "heldout_windows": int(len(h))}
    summary["passes"] = bool(summary["generated_median"] >= summary["heldout_median"]
                             and summary["generated_p5"] >= summary["heldout_p5"])
    return summary


def replica_share(generated, training, training_groups, percentile=1.0):
    """Memorisation, measured against how alike two different real performances ever are:
    the threshold is the `percentile`-th percentile of each training window's distance to
    its nearest window from another trial (group); returns the share of generated windows
    closer than that to some training window (real windows: about percentile / 100 by
    construction) and the threshold."""
    training = np.asarray(training)
    groups = np.asarray(training_groups).astype(str)
    across = np.empty(len(training))
    for g in np.unique(groups):
        mine = groups == g
        if mine.all():
            return {"share": None, "threshold": None}
        across[mine] = nearest_distances(training[mine], training[~mine])
    threshold = float(np.percentile(across, percentile))
    share = float(np.mean(nearest_distances(generated, training) < threshold))
    return {"share": share, "threshold": threshold, "percentile": percentile}
