"""Fill joints OpenPose missed (confidence 0) as the original method does:
1. where the joint's mirrored sibling (e.g. the other ankle) was detected in that frame,
   take its position: a 2D joint is most often lost because its sibling occludes it;
2. otherwise make the joint follow its parent: keep the parent-to-joint offset it had
   in the nearest frame where both were known (parents are filled first, root to tips);
3. a joint never seen with its parent sits on its parent; the root (neck) is held from
   its nearest detected frame.
Frames where OpenPose found nobody at all must be dropped or cut out before this."""

import numpy as np

from ..errors import DanceError
from ..skeleton import MIRROR, NUM_JOINTS, PARENTS


def _topological_order():
    order, done = [], set()
    while len(order) < NUM_JOINTS:
        for j in range(NUM_JOINTS):
            if j not in done and (PARENTS[j] < 0 or PARENTS[j] in done):
                order.append(j)
                done.add(j)
    return order


ORDER = tuple(_topological_order())


def _nearest_index(good):
    """For each frame, the index of the nearest frame where `good` is true (ties go to
    the earlier frame); -1 everywhere when `good` is all false."""
    frames = np.arange(len(good))
    idx = np.nonzero(good)[0]
    if idx.size == 0:
        return np.full(len(good), -1)
    pos = np.clip(np.searchsorted(idx, frames), 1, len(idx) - 1) if len(idx) > 1 else np.zeros(len(good), int)
    if len(idx) == 1:
        return np.full(len(good), idx[0])
    before, after = idx[pos - 1], idx[pos]
    return np.where(np.abs(frames - before) <= np.abs(after - frames), before, after)


def fill_missing(keypoints, threshold=0.0):
    """(T, 25, 3) keypoints (x, y, confidence) -> (poses (T, 25, 2), filled (T, 25) bool
    marking which entries were filled). A joint counts as missing when its confidence is
    <= threshold."""
    kp = np.asarray(keypoints, dtype=np.float64)
    if kp.ndim != 3 or kp.shape[1:] != (NUM_JOINTS, 3):
        raise DanceError(f"keypoints: expected (frames, 25, 3) x/y/confidence, got shape {kp.shape}")
    poses = kp[..., :2].copy()
    known = kp[..., 2] > threshold
    if not known.any(axis=1).all():
        empty = int(np.sum(~known.any(axis=1)))
        raise DanceError(f"{empty} frames have no detected joint at all; cut them out of the clip first")
    original = known.copy()
    # 1. the mirrored sibling, where it was detected in the same frame
    for j in range(NUM_JOINTS):
        m = MIRROR[j]
        if m == j:
            continue
        use = ~original[:, j] & original[:, m]
        poses[use, j] = kp[use, m, :2]
        known[use, j] = True
    # 2./3. follow the parent from the nearest frame where both were known
    for j in ORDER:
        missing = ~known[:, j]
        if not missing.any():
            continue
        p = PARENTS[j]
        if p < 0:
            near = _nearest_index(known[:, j])
            poses[missing, j] = poses[near[missing], j]
        else:
            both = known[:, j] & known[:, p]
            near = _nearest_index(both)
            if near[0] < 0:
                poses[missing, j] = poses[missing, p]
            else:
                offset = poses[near, j] - poses[near, p]
                poses[missing, j] = poses[missing, p] + offset[missing]
        known[:, j] = True
    return poses, ~original
