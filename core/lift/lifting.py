"""2D BODY_25 poses (body units) -> 3D joints on a target skeleton (numpy only).

Canonical 3D frame ("avatar frame"): the avatar stands at the origin facing -Y, Z up,
so its left side is +X. The camera of the 2D poses looks from -Y toward +Y, which makes
the viewer's right (+x in body units) the avatar's left (+X) and image up (+y) +Z.

Two ways to get each bone's 3D direction (LiftOptions.method):
- "learned" (the default): the temporal network of core.lift.learned, trained on CMU
  motion capture seen by virtual cameras (assets/models/lifter.md), predicts the
  root-relative 3D joints; each bone keeps the 2D pose's image-plane part and takes its
  depth from the prediction (its length from neither).
- "heuristic" (the fallback, no weights needed): per bone the image-plane components
  come from the 2D pose, normalised by the bone's length in the 2D data; the missing
  depth component has magnitude sqrt(1 - r^2) and a sign chosen per limb group by a
  Viterbi pass over time (body priors as unary costs, change of the 3D direction between
  frames as transition cost, so a sign can switch only where the bone passes through the
  image plane).
Either way the view's downward look is taken out of the bones (core.lift.perspective: the
generator's 2D is seen from above), the pelvis is kept within a human twist of the shoulders (core.lift.twist),
the joints are rebuilt from the mid-hip with the target skeleton's bone lengths (constant
over time), knees bent backwards are turned forwards (core.lift.knees), and the joints are
put on the floor, carried in depth while a foot is planted, planted feet are locked
with two-bone IK, and a low foot swinging fast between plants is raised to step over the
floor rather than slide along it.
"""

from dataclasses import dataclass

import numpy as np

from ..errors import DanceError
from ..paths import DEFAULT_LIFTER
from ..skeleton import EDGES, MID_HIP, MIRROR, NUM_JOINTS
from ..skeleton import JOINT_INDEX as J
from .knees import fold_knees_forward
from .learned import load_lifter
from .perspective import camera_named, untilt
from .twist import KNEE_DEG, LIMIT_DEG, limit_pelvis_twist
from .twist import SMOOTHING_S as TWIST_SMOOTHING_S

METHODS = ("learned", "heuristic")

NUM_BONES = len(EDGES)
BONE_OF = {}  # (a, b) in either order -> edge index
for _e, (_p, _c) in enumerate(EDGES):
    BONE_OF[(_p, _c)] = BONE_OF[(_c, _p)] = _e


def _hip_rooted_order():
    """(edge, from_joint, to_joint) in breadth-first order from the mid-hip."""
    adj = {j: [] for j in range(NUM_JOINTS)}
    for p, c in EDGES:
        adj[p].append(c)
        adj[c].append(p)
    order, seen, frontier = [], {MID_HIP}, [MID_HIP]
    while frontier:
        nxt = []
        for a in frontier:
            for b in sorted(adj[a]):
                if b not in seen:
                    seen.add(b)
                    order.append((BONE_OF[(a, b)], a, b))
                    nxt.append(b)
        frontier = nxt
    return tuple(order)


ORDER = _hip_rooted_order()
FROM = np.array([a for _, a, _ in sorted(ORDER)])  # per edge index: hip-side joint
TO = np.array([b for _, _, b in sorted(ORDER)])  # per edge index: far joint


def _bone(a, b):
    return BONE_OF[(J[a], J[b])]


# A standing human in the avatar frame, metres (1.75 m tall). Used for the joints a rig
# has no bones for (face, heels, small toes) and as a length prior.
DEFAULT_REST_JOINTS = np.zeros((NUM_JOINTS, 3))
for _name, _xyz in {
    "MidHip": (0.0, 0.0, 0.95), "Neck": (0.0, 0.0, 1.45), "Nose": (0.0, -0.10, 1.60),
    "REye": (-0.035, -0.08, 1.64), "LEye": (0.035, -0.08, 1.64),
    "REar": (-0.075, 0.0, 1.62), "LEar": (0.075, 0.0, 1.62),
    "RShoulder": (-0.19, 0.0, 1.43), "RElbow": (-0.21, 0.02, 1.14), "RWrist": (-0.22, 0.0, 0.88),
    "LShoulder": (0.19, 0.0, 1.43), "LElbow": (0.21, 0.02, 1.14), "LWrist": (0.22, 0.0, 0.88),
    "RHip": (-0.10, 0.0, 0.93), "RKnee": (-0.11, -0.01, 0.50), "RAnkle": (-0.12, 0.02, 0.08),
    "LHip": (0.10, 0.0, 0.93), "LKnee": (0.11, -0.01, 0.50), "LAnkle": (0.12, 0.02, 0.08),
    "RBigToe": (-0.10, -0.16, 0.01), "RSmallToe": (-0.16, -0.14, 0.01), "RHeel": (-0.12, 0.06, 0.01),
    "LBigToe": (0.10, -0.16, 0.01), "LSmallToe": (0.16, -0.14, 0.01), "LHeel": (0.12, 0.06, 0.01),
}.items():
    DEFAULT_REST_JOINTS[J[_name]] = _xyz

FORESHORTENED_BONES = np.array(sorted(
    e for e, a, b in ORDER if b in (J["Nose"], J["REye"], J["LEye"], J["REar"], J["LEar"],
                                    J["LBigToe"], J["LSmallToe"], J["LHeel"],
                                    J["RBigToe"], J["RSmallToe"], J["RHeel"])))
FOOT_JOINTS = {"left": (J["LAnkle"], J["LBigToe"], J["LSmallToe"], J["LHeel"]),
               "right": (J["RAnkle"], J["RBigToe"], J["RSmallToe"], J["RHeel"])}
LEG_CHAINS = {"left": (J["LHip"], J["LKnee"], J["LAnkle"]), "right": (J["RHip"], J["RKnee"], J["RAnkle"])}


HIP_BONES = (_bone("MidHip", "RHip"), _bone("MidHip", "LHip"))
SHOULDER_BONES = (_bone("Neck", "RShoulder"), _bone("Neck", "LShoulder"))


def bone_lengths(joints):
    """(..., 25, 3 or 2) joints -> (..., 24) length of each EDGES bone."""
    joints = np.asarray(joints, dtype=np.float64)
    return np.linalg.norm(joints[..., TO, :] - joints[..., FROM, :], axis=-1)


def torso_length(joints):
    joints = np.asarray(joints, dtype=np.float64)
    return np.linalg.norm(joints[..., J["Neck"], :] - joints[..., MID_HIP, :], axis=-1)


@dataclass
class LiftOptions:
    method: str = "learned"  # or "heuristic" (see the module docstring)
    weights: str = None  # the learned lifter's .npz; None: the shipped assets/weights/lifter.npz
    network_plane: bool = False  # learned: take the bones' image-plane part from the network, not the 2D
    smoothness: float = 1.0  # heuristic: weight of the direction change between frames
    prior: float = 1.0  # heuristic: weight of the body priors (per second of motion)
    length_percentile: float = 95.0  # heuristic: of projected lengths, estimates a bone's true 2D length
    # a foot is planted while its lowest point is this near the floor (torso lengths; None: the
    # method's own, CONTACT_HEIGHT) and it moves slower than contact_speed (torso lengths per second)
    contact_height: float = None
    contact_speed: float = 1.2
    # a foot near the floor while the other is clearly up (over SUPPORT_HEIGHTS[1] torso lengths) is the
    # dancer's only support and is planted up to this speed (torso lengths per second; None or 0: only
    # contact_speed): generated 2D carries a standing foot along the floor with the body (ballet most)
    support_speed: float = 2.0
    # seconds (Gaussian sigma) on how far each frame is moved to put its lowest foot on the floor
    # (None or 0: not smoothed, the lowest foot on the floor in every frame); a foot the smoothing
    # leaves under the floor is raised onto it, one it leaves above stays (at most MAX_FLOOR_FLOAT)
    floor_smoothing_s: float = 1.0 / 16.0
    # Off by default: the lowest foot is on the floor in every frame. Generated 2D
    # poses bob up and down, and that is rarely a real jump.
    keep_jumps: bool = False
    jump_threshold: float = 0.15  # torso lengths above the running floor line = airborne
    max_jump: float = 0.8  # torso lengths: the highest a jump may lift the feet
    max_air_time: float = 0.8  # seconds: longer "flights" are noise and stay grounded
    # seconds (Gaussian sigma) on the 3D bone directions; None: the method's own
    # (DIRECTION_SMOOTHING: the heuristic's depth from foreshortening is noisy)
    direction_smoothing: float = None
    lock_feet: bool = True
    lock_blend_frames: int = 4
    # a foot not planted that moves faster than step_speed (torso lengths per second) with its lowest
    # point under step_clearance (torso lengths) steps over the floor instead of sliding along it, its
    # sole on an arc peaking at step_clearance, while the other foot can take the weight (step_swinging_feet)
    step_feet: bool = True
    step_clearance: float = 0.10
    step_speed: float = 0.6
    # Depth is invisible in the 2D root: while a foot is planted the body travels toward or
    # away from the camera so that foot stays put (the IK lock then corrects less), and the
    # travel leaks back to the start with this time constant, so a long song stays in place.
    travel_depth: bool = True
    depth_leak_s: float = 4.0
    # degrees: the pelvis's twist from the shoulders about the vertical is eased from
    # twist_knee towards twist_limit (core.lift.twist); None: as lifted
    twist_limit: float = LIMIT_DEG
    twist_knee: float = KNEE_DEG
    twist_smoothing: float = TWIST_SMOOTHING_S  # seconds (Gaussian sigma) on the limited twist
    fold_knees: bool = True  # a knee bent backwards is mirrored forwards about its hip-ankle line (core.lift.knees)
    # the camera the 2D was seen by (core.lift.perspective): "generator", the GAN rig's mean
    # camera, looking down at the feet, as generated dances are; "level": as the 2D shows
    camera: str = "generator"


@dataclass
class Lifted:
    joints: np.ndarray  # (N, 25, 3) avatar frame, the target skeleton's units
    contacts: np.ndarray  # (N, 2) bool, columns (left, right)
    signs: np.ndarray  # (N, 24) chosen depth sign of each bone (+1: far end away from the camera)

    @property
    def foot_height(self):
        """(N,) height of the lowest foot joint: 0 on the ground, > 0 in a jump."""
        return self.joints[:, list(FOOT_JOINTS["left"] + FOOT_JOINTS["right"]), 2].min(axis=1)


def estimate_data_lengths(poses, percentile=95.0):
    """True length of each bone in the 2D data's units: a high percentile of its
    projected length (limbs are seen unforeshortened at some point), shared by left
    and right, and never shorter than 60 % of the anthropometric prior. Face and foot
    bones point at the camera most of the time, so they take the prior's length."""
    proj = bone_lengths(poses)  # (N, 24)
    est = np.percentile(proj, percentile, axis=0)
    mirrored = np.array([BONE_OF[(MIRROR[a], MIRROR[b])] for a, b in zip(FROM, TO)])
    est = np.maximum(est, est[mirrored])
    torso = est[_bone("Neck", "MidHip")]
    prior = bone_lengths(DEFAULT_REST_JOINTS) / torso_length(DEFAULT_REST_JOINTS) * torso
    est = np.maximum(est, 0.6 * prior)
    est[FORESHORTENED_BONES] = np.maximum(est[FORESHORTENED_BONES], prior[FORESHORTENED_BONES])
    return est


SCALE_BONES = np.array(sorted(BONE_OF[(J[a], J[b])] for a, b in (
    ("Neck", "MidHip"), ("RShoulder", "RElbow"), ("LShoulder", "LElbow"), ("RElbow", "RWrist"),
    ("LElbow", "LWrist"), ("RHip", "RKnee"), ("LHip", "LKnee"), ("RKnee", "RAnkle"), ("LKnee", "LAnkle"))))


def _running_max(x, window):
    half = window // 2
    padded = np.pad(x, half, mode="edge")
    return np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1).max(axis=-1)


def frame_scales(poses, lengths, fps):
    """(N,) image size of the body in each frame relative to `lengths` (scaled
    orthographic camera): no bone can look longer than it is, and some major bone is
    nearly parallel to the image plane at any time, so the second-largest ratio of
    projected to true length, held over half a second and smoothed, tracks the body
    moving toward or away from the camera."""
    ratios = bone_lengths(poses)[:, SCALE_BONES] / lengths[SCALE_BONES][None, :]
    raw = np.sort(ratios, axis=1)[:, -2]
    held = _running_max(raw, max(1, int(round(0.5 * fps))) | 1)
    return np.maximum(gaussian_smooth(held, 0.25 * fps), 1e-6)


def normalise_scale(poses, fps, percentile, data_lengths=None):
    """Poses divided by their per-frame scale, and the data's bone lengths in those
    units (estimated unless given). Two rounds: prior proportions, then the data's."""
    if data_lengths is not None:
        scales = frame_scales(poses, data_lengths, fps)
        scales = scales / np.median(scales)
        return poses / scales[:, None, None], data_lengths
    torso = np.median(torso_length(poses))
    lengths = bone_lengths(DEFAULT_REST_JOINTS) / torso_length(DEFAULT_REST_JOINTS) * torso
    for _ in range(2):
        scales = frame_scales(poses, lengths, fps)
        scales = scales / np.median(scales)
        lengths = estimate_data_lengths(poses / scales[:, None, None], percentile)
    return poses / scales[:, None, None], lengths


def _candidates(poses, data_lengths):
    """Unit 3D direction of each hip-rooted bone for depth sign +1, and its |depth|:
    (N, 24, 3) with the depth in column 1 positive, and (N, 24)."""
    v2 = poses[:, TO, :] - poses[:, FROM, :]
    proj = np.linalg.norm(v2, axis=-1)
    scale = np.maximum(proj, data_lengths[None, :])
    planar = v2 / np.maximum(scale, 1e-9)[..., None]
    depth = np.sqrt(np.clip(1.0 - (planar ** 2).sum(-1), 0.0, 1.0))
    dirs = np.stack([planar[..., 0], depth, planar[..., 1]], axis=-1)
    return dirs, depth


def _states(num_bones):
    """(S, k) all sign combinations of k bones."""
    s = np.arange(2 ** num_bones)[:, None] >> np.arange(num_bones)[None, :] & 1
    return np.where(s == 1, 1.0, -1.0)


def viterbi(unary, trans):
    """Minimum-cost state path. unary (N, S), trans (N-1, S, S) cost of prev->next.
    Works on a batch too: unary (G, N, S), trans (G, N-1, S, S)."""
    single = unary.ndim == 2
    if single:
        unary, trans = unary[None], trans[None]
    g, n, s = unary.shape
    back = np.empty((g, n, s), dtype=np.int64)
    cost = unary[:, 0].copy()
    rows = np.arange(g)[:, None]
    for t in range(1, n):
        total = cost[:, :, None] + trans[:, t - 1]
        back[:, t] = total.argmin(axis=1)
        cost = total[rows, back[:, t], np.arange(s)[None, :]] + unary[:, t]
    path = np.empty((g, n), dtype=np.int64)
    path[:, -1] = cost.argmin(axis=1)
    for t in range(n - 1, 0, -1):
        path[:, t - 1] = back[np.arange(g), t, path[:, t]]
    return path[0] if single else path


def _group_dirs(dirs, bones):
    """Directions of a group's bones for every sign state: (N, S, k, 3)."""
    states = _states(len(bones))
    out = np.repeat(dirs[:, None, bones, :], len(states), axis=1)
    out[..., 1] *= states[None, :, :]
    return out, states


def _transition(gdirs, weight):
    """(N-1, S, S) sum over the group's bones of |u_t(s') - u_{t-1}(s)|^2."""
    diff = gdirs[:-1, :, None, :, :] - gdirs[1:, None, :, :, :]
    return weight * (diff ** 2).sum(axis=(-1, -2))


def _relu(x):
    return np.maximum(x, 0.0)


def _horizontal_forward(right):
    """Forward (the way the chest faces) from a right-pointing vector: Z x right."""
    f = np.stack([-right[..., 1], right[..., 0], np.zeros_like(right[..., 0])], axis=-1)
    return f / np.maximum(np.linalg.norm(f, axis=-1, keepdims=True), 1e-9)


def facing_cues(poses, lengths):
    """(N,) signed evidence, in [-1, 1], that the body faces toward +x (viewer's right)
    from the nose-to-ears and toes-to-heels offsets in the image."""
    head = poses[:, J["Nose"], 0] - 0.5 * (poses[:, J["LEar"], 0] + poses[:, J["REar"], 0])
    toes = 0.5 * ((poses[:, J["LBigToe"], 0] - poses[:, J["LHeel"], 0])
                  + (poses[:, J["RBigToe"], 0] - poses[:, J["RHeel"], 0]))
    head_len = lengths[_bone("Neck", "Nose")]
    foot_len = lengths[_bone("LAnkle", "LBigToe")] + lengths[_bone("LAnkle", "LHeel")]
    return np.clip(head / head_len, -1, 1) * 0.5 + np.clip(toes / foot_len, -1, 1) * 0.5


def _solve_core(dirs, lengths, w_prior, w_smooth, cues):
    """Torso, hip line and shoulder line: 8 states. Hips and shoulders are lines through
    the mid-hip / neck, so each side takes the opposite sign of the other."""
    b_torso, b_rh, b_lh = _bone("MidHip", "Neck"), _bone("MidHip", "RHip"), _bone("MidHip", "LHip")
    b_rs, b_ls = _bone("Neck", "RShoulder"), _bone("Neck", "LShoulder")
    states = _states(3)
    n = dirs.shape[0]
    g = np.empty((n, 8, 5, 3))
    for k, (bone, col, sign) in enumerate(((b_torso, 0, 1), (b_rh, 1, 1), (b_lh, 1, -1),
                                           (b_rs, 2, 1), (b_ls, 2, -1))):
        g[:, :, k] = dirs[:, None, bone]
        g[:, :, k, 1] *= sign * states[None, :, col]
    hip_right = lengths[b_rh] * g[:, :, 1] - lengths[b_lh] * g[:, :, 2]
    sh_right = lengths[b_rs] * g[:, :, 3] - lengths[b_ls] * g[:, :, 4]
    hip_r = hip_right / np.maximum(np.linalg.norm(hip_right, axis=-1, keepdims=True), 1e-9)
    sh_r = sh_right / np.maximum(np.linalg.norm(sh_right, axis=-1, keepdims=True), 1e-9)
    forward = _horizontal_forward(hip_r + sh_r)
    twist = ((hip_r - sh_r) ** 2).sum(-1)
    lean_back = _relu(-(g[:, :, 0] * forward).sum(-1))
    # Which way the body turns is invisible in the hip and shoulder lines alone, but
    # the nose sits in front of the ears and the toes in front of the heels: their
    # sideways offset in the image has the sign of the facing's x component.
    turn = _relu(-forward[..., 0] * cues[:, None])
    unary = w_prior * (1.0 * twist + 0.5 * lean_back + 3.0 * turn)
    path = viterbi(unary, _transition(g, w_smooth))
    signs = np.ones((n, NUM_BONES))
    chosen = states[path]
    signs[:, b_torso] = chosen[:, 0]
    signs[:, b_rh], signs[:, b_lh] = chosen[:, 1], -chosen[:, 1]
    signs[:, b_rs], signs[:, b_ls] = chosen[:, 2], -chosen[:, 2]
    return signs, forward[np.arange(n), path]


# Weights of the limb priors (costs per unit of violation); tuned on CMU trials with
# scripts/eval_lifting.py.

PRIOR_WEIGHTS = {
    "knee_back": 4.0,  # a knee bending backward
    "thigh_back": 0.5,  # a thigh swung more than ~17 degrees behind the body
    "elbow_forward": 1.0,  # an elbow pointing forward (elbows bend back / out)
    "hand_behind": 0.5,  # a hand behind the shoulder (hands mostly work in front)
    "upper_arm_back": 0.15,  # an upper arm pointing backward at all (relaxed arms hang slightly back)
    "upper_arm_far_back": 1.0,  # ... beyond ~45 degrees back
    "forearm_back": 2.0,  # a forearm pointing backward: rare in CMU dance (< 10 % of frames)
    "elbow_flexion": 0.6,  # reward: a hanging upper arm's forearm swings forward relative to it
}


HANGING = 0.8  # an upper arm "hangs" when its downward component exceeds this


def _limb_groups(weights=None):
    """(bones, prior function) for every group solved after the core. Each prior gets
    the group's directions (N, S, k, 3), the bone lengths, and forward (N, 1, 3)."""
    w = dict(PRIOR_WEIGHTS, **(weights or {}))
    groups = []

    def limb(upper, lower, kind):
        bones = [_bone(*upper), _bone(*lower)]

        def prior(g, lengths, fwd):
            la, lb = lengths[bones[0]], lengths[bones[1]]
            mid = la * g[:, :, 0]
            end = mid + lb * g[:, :, 1]
            end_u = end / np.maximum(np.linalg.norm(end, axis=-1, keepdims=True), 1e-9)
            bend = mid - (mid * end_u).sum(-1, keepdims=True) * end_u
            bend_f = (bend * fwd).sum(-1) / la
            if kind == "leg":
                return w["knee_back"] * _relu(-bend_f) + w["thigh_back"] * _relu(-(g[:, :, 0] * fwd).sum(-1) - 0.3)
            upper_back = -(g[:, :, 0] * fwd).sum(-1)
            # with the upper arm hanging, a flexed elbow brings the forearm forward
            flexion = ((g[:, :, 1] - g[:, :, 0]) * fwd).sum(-1) * _relu(-g[:, :, 0, 2] - HANGING) / (1 - HANGING)
            return (w["elbow_forward"] * _relu(bend_f) + w["hand_behind"] * _relu(-(end * fwd).sum(-1) / (la + lb))
                    + w["upper_arm_back"] * _relu(upper_back) + w["upper_arm_far_back"] * _relu(upper_back - 0.7)
                    + w["forearm_back"] * _relu(-(g[:, :, 1] * fwd).sum(-1)) - w["elbow_flexion"] * flexion)
        return bones, prior

    def facing(pairs_signs):
        bones = [_bone(*pair) for pair, _ in pairs_signs]
        wants = np.array([w for _, w in pairs_signs])

        def prior(g, lengths, fwd):  # +1: bone should point forward, -1: backward
            along = (g * fwd[:, :, None, :]).sum(-1)  # (N, S, k)
            return (_relu(-along * wants[None, None, :])).sum(-1)
        return bones, prior

    for side in "RL":
        groups.append(limb((f"{side}Hip", f"{side}Knee"), (f"{side}Knee", f"{side}Ankle"), "leg"))
        groups.append(limb((f"{side}Shoulder", f"{side}Elbow"), (f"{side}Elbow", f"{side}Wrist"), "arm"))
        groups.append(facing([((f"{side}Ankle", f"{side}BigToe"), 1), ((f"{side}Ankle", f"{side}Heel"), -1),
                              ((f"{side}BigToe", f"{side}SmallToe"), 0)]))
        groups.append(facing([((f"Nose", f"{side}Eye"), -1)]))
        groups.append(facing([((f"{side}Eye", f"{side}Ear"), -1)]))
    groups.append(facing([(("Neck", "Nose"), 1)]))
    return groups


LIMB_GROUPS = _limb_groups()


def choose_depth_signs(dirs, lengths, fps, options, cues):
    """(N, 24) sign per bone and (N, 3) the body's horizontal forward."""
    w_prior = options.prior * 15.0 / float(fps)
    signs, forward = _solve_core(dirs, lengths, w_prior, options.smoothness, cues)
    fwd = forward[:, None, :]
    n = dirs.shape[0]
    max_states = 8
    unary = np.full((len(LIMB_GROUPS), n, max_states), 1e9)
    trans = np.full((len(LIMB_GROUPS), max(n - 1, 0), max_states, max_states), 1e9)
    for i, (bones, prior) in enumerate(LIMB_GROUPS):
        g, states = _group_dirs(dirs, bones)
        s = len(states)
        unary[i, :, :s] = w_prior * prior(g, lengths, fwd)
        trans[i, :, :s, :s] = _transition(g, options.smoothness)
    paths = viterbi(unary, trans)
    for i, (bones, _) in enumerate(LIMB_GROUPS):
        states = _states(len(bones))
        signs[:, bones] = states[paths[i]]
    return signs, forward


def gaussian_smooth(x, sigma_frames, axis=0):
    """Gaussian filter along `axis` with edge padding (numpy only)."""
    if sigma_frames <= 0 or x.shape[axis] < 2:
        return x
    radius = int(np.ceil(3 * sigma_frames))
    k = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma_frames) ** 2)
    k /= k.sum()
    x = np.moveaxis(x, axis, 0)
    padded = np.concatenate([np.repeat(x[:1], radius, 0), x, np.repeat(x[-1:], radius, 0)])
    out = np.zeros_like(x)
    for i, w in enumerate(k):
        out += w * padded[i:i + len(x)]
    return np.moveaxis(out, 0, axis)


def signed_directions(dirs, signs, fps, smoothing_s):
    """Unit bone directions with their chosen depth signs, smoothed over time: depth
    from foreshortening is very sensitive to 2D noise when a bone is near the image
    plane."""
    u = dirs.copy()
    u[..., 1] *= signs
    u = gaussian_smooth(u, smoothing_s * fps)
    return u / np.maximum(np.linalg.norm(u, axis=-1, keepdims=True), 1e-9)


def build_joints(u, target_lengths, root):
    """Joints from the root outward along unit directions u (N, 24, 3): (N, 25, 3)."""
    n = u.shape[0]
    joints = np.zeros((n, NUM_JOINTS, 3))
    joints[:, MID_HIP] = root
    for e, a, b in ORDER:
        joints[:, b] = joints[:, a] + target_lengths[e] * u[:, e]
    return joints


def _running_percentile(x, window, q):
    half = window // 2
    padded = np.pad(x, half, mode="edge")
    view = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1)
    return np.percentile(view, q, axis=-1)


def _box_smooth(x, width):
    if width <= 1:
        return x
    kernel = np.ones(width) / width
    padded = np.pad(x, (width // 2, width - 1 - width // 2), mode="edge")
    return np.convolve(padded, kernel, mode="valid")


# torso lengths: the smoothed floor leaves the lowest foot at most this far above the floor, and at most
# this far under it (lift() raises it back onto it; a sink of 0.08 held the jerk down best, a float of 0.04
# keeps the feet on the floor at the cost of a little of it)
MAX_FLOOR_FLOAT = 0.04
MAX_FLOOR_SINK = 0.08


def place_on_floor(joints, fps, torso, options):
    """Shift each frame vertically so the lowest foot touches z = 0, except while the
    feet are clearly above the running floor line for a short time (a jump keeps its
    height, up to max_jump). With options.floor_smoothing_s the shift is Gaussian-smoothed
    and held within MAX_FLOOR_FLOAT above and MAX_FLOOR_SINK under the unsmoothed one (torso
    lengths): the lowest foot may end a little above the floor or under it (lift() raises it
    back onto it)."""
    return _shifted(joints, floor_shifts(joints, fps, torso, options)[1])


def _shifted(joints, shift):
    out = joints.copy()
    out[:, :, 2] += shift[:, None]
    return out


def floor_shifts(joints, fps, torso, options):
    """(per-frame shift, the shift place_on_floor applies): each (N,), how far each frame is
    moved up; the two are the same without options.floor_smoothing_s."""
    feet = list(FOOT_JOINTS["left"] + FOOT_JOINTS["right"])
    low = joints[:, feet, 2].min(axis=1)
    window = max(3, int(round(2.0 * fps)) | 1)
    floor = _running_percentile(low, window, 10.0)
    lift = np.minimum(np.maximum(0.0, low - floor - options.jump_threshold * torso), options.max_jump * torso)
    for a, b in _spans(lift > 0):
        if b - a > options.max_air_time * fps:
            lift[a:b] = 0.0
    if not options.keep_jumps:
        lift[:] = 0.0
    shift = lift - low  # lowest foot ends at `lift` (0 when grounded)
    if not options.floor_smoothing_s:
        return shift, shift
    # the per-frame shift follows the lifted feet's height noise and doubled the hip's vertical
    # jerk (held-out mocap: 191 against the capture's 79 torso lengths / s^3; smoothed 110)
    smooth = gaussian_smooth(shift, options.floor_smoothing_s * fps)
    return shift, np.clip(smooth, shift - MAX_FLOOR_SINK * torso, shift + MAX_FLOOR_FLOAT * torso)


def raise_feet_onto_floor(joints, target_lengths):
    """Each foot whose lowest point is under z = 0 is raised onto it (two-bone IK for the
    knee and ankle, the heel and toes moved with the ankle; bone lengths exact)."""
    out = joints.copy()
    for side in ("left", "right"):
        under = -np.minimum(out[:, list(FOOT_JOINTS[side]), 2].min(axis=1), 0.0)
        rows = np.nonzero(under > 0)[0]
        if len(rows):
            _raise_foot(out, out, rows, side, under[rows], target_lengths)
    return out


def _raise_foot(out, joints, rows, side, by, target_lengths):
    """In out: the `side` foot of `joints` raised by `by` (len(rows),) on `rows`, the knee and
    ankle by two-bone IK (bone lengths exact), the heel and toes moved with the ankle."""
    hip, knee, ankle = LEG_CHAINS[side]
    target = joints[rows, ankle].copy()
    target[:, 2] += by
    la, lb = target_lengths[BONE_OF[(hip, knee)]], target_lengths[BONE_OF[(knee, ankle)]]
    new_knee, new_ankle = two_bone_ik(joints[rows, hip], joints[rows, knee], joints[rows, ankle], target, la, lb)
    moved = new_ankle - joints[rows, ankle]
    for j in FOOT_JOINTS[side][1:]:  # before the ankle moves: out may be joints
        out[rows, j] = joints[rows, j] + moved
    out[rows, knee] = new_knee
    out[rows, ankle] = new_ankle


# Held-out mocap (assets/models/lifter.md, "Planted feet"): the learned lifter's feet stand within
# a centimetre or two of where they are, so a foot higher than that is lifted (pulling it down moved
# the leg and cost MPJPE); the heuristic's standing feet hover up to ~3 cm and need the wider band.
CONTACT_HEIGHT = {"learned": 0.03, "heuristic": 0.10}


def contact_height(options):
    if options.contact_height is None:
        return CONTACT_HEIGHT[options.method]
    return options.contact_height


# torso lengths: the other foot takes the weight fully below the first, not above the second (the
# swinging-feet step; over the second, a foot near the floor is the only support, see support_speed)
SUPPORT_HEIGHTS = (0.01, 0.04)


def detect_contacts(joints, fps, torso, options):
    """(N, 2) bool: a foot is planted when its lowest point is near the floor and it
    moves slowly (options.contact_speed), or not so slowly (options.support_speed) while the
    other foot is over SUPPORT_HEIGHTS[1], so this one is the only support; spans shorter than
    3 frames are dropped, gaps of 2 frames filled."""
    n = joints.shape[0]
    contacts = np.zeros((n, 2), dtype=bool)
    lowest = [joints[:, list(FOOT_JOINTS[side]), 2].min(axis=1) for side in ("left", "right")]
    for k, side in enumerate(("left", "right")):
        foot = list(FOOT_JOINTS[side])
        height = lowest[k]
        centre = joints[:, foot, :2].mean(axis=1)
        speed = np.zeros(n)
        if n > 1:  # slower of the steps into and out of the frame
            step = np.linalg.norm(np.diff(centre, axis=0), axis=-1) * fps
            speed = np.minimum(np.concatenate([step[:1], step]), np.concatenate([step, step[-1:]]))
        near = height < contact_height(options) * torso
        c = near & (speed < options.contact_speed * torso)
        if options.support_speed:
            alone = lowest[1 - k] > SUPPORT_HEIGHTS[1] * torso
            c |= near & alone & (speed < options.support_speed * torso)
        contacts[:, k] = _clean_spans(c, min_len=3, max_gap=2)
    return contacts


def _spans(mask):
    """[(start, end_exclusive)] of True runs."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]))


def _clean_spans(mask, min_len, max_gap):
    mask = mask.copy()
    for a, b in _spans(~mask):
        if a > 0 and b < len(mask) and b - a <= max_gap:
            mask[a:b] = True
    for a, b in _spans(mask):
        if b - a < min_len:
            mask[a:b] = False
    return mask


def two_bone_ik(root, mid, end, target, len_a, len_b):
    """New (mid, end) positions for a chain root-mid-end reaching toward `target`,
    keeping both lengths and the old bend plane. All (N, 3)."""
    to = target - root
    dist = np.linalg.norm(to, axis=-1)
    dist_c = np.clip(dist, abs(len_a - len_b) + 1e-6, len_a + len_b - 1e-6)
    axis = to / np.maximum(dist, 1e-9)[:, None]
    pole = mid - root
    pole = pole - (pole * axis).sum(-1, keepdims=True) * axis
    pole_n = np.linalg.norm(pole, axis=-1, keepdims=True)
    fallback = np.cross(axis, np.array([1.0, 0.0, 0.0]))
    pole = np.where(pole_n > 1e-9, pole / np.maximum(pole_n, 1e-12), fallback)
    along = (len_a ** 2 - len_b ** 2 + dist_c ** 2) / (2.0 * dist_c)
    height = np.sqrt(np.maximum(len_a ** 2 - along ** 2, 0.0))
    new_mid = root + along[:, None] * axis + height[:, None] * pole
    new_end = root + dist_c[:, None] * axis
    return new_mid, new_end


def travel_in_depth(joints, contacts, fps, leak_s):
    """Move every frame along Y (depth) by the opposite of the planted ankles' mean depth
    step, integrated with a leak of time constant `leak_s` seconds."""
    n = len(joints)
    if n < 2:
        return joints
    ankles = joints[:, [FOOT_JOINTS["left"][0], FOOT_JOINTS["right"][0]], 1]
    planted = contacts[1:] & contacts[:-1]
    count = planted.sum(axis=1)
    step = -(np.diff(ankles, axis=0) * planted).sum(axis=1) / np.maximum(count, 1)
    keep = 1.0 - 1.0 / max(leak_s * fps, 1.0)
    travel = np.zeros(n)
    for t in range(1, n):
        travel[t] = keep * travel[t - 1] + step[t - 1]
    out = joints.copy()
    out[..., 1] += travel[:, None]
    return out


def lock_feet(joints, contacts, target_lengths, options):
    """Keep each planted foot at one spot (horizontal) and on the floor while it is
    planted, easing the correction in over a few frames before the contact and out after
    it; the leg is re-solved with two-bone IK so bone lengths stay exact. The spot is
    the ankle's mean over the contact, which moves the leg least (held-out mocap: MPJPE
    53.0 -> 52.1 mm against the spot where the contact began; assets/models/lifter.md)."""
    out = joints.copy()
    n = joints.shape[0]
    blend = max(1, options.lock_blend_frames)
    ease = 1.0 - np.arange(1, blend + 1) / (blend + 1.0)
    for k, side in enumerate(("left", "right")):
        foot = list(FOOT_JOINTS[side])
        hip, knee, ankle = LEG_CHAINS[side]
        offset = np.zeros((n, 3))
        # between contacts: the eases out of the last one and into the next, summed
        # (and normalised where a short gap makes their weights add up to over 1)
        eased, weights = np.zeros((n, 3)), np.zeros(n)
        for a, b in _spans(contacts[:, k]):
            anchor = joints[a:b, ankle, :2].mean(axis=0)
            offset[a:b, :2] = anchor - joints[a:b, ankle, :2]
            offset[a:b, 2] = -joints[a:b, foot, 2].min(axis=1)
            for i, weight in enumerate(ease, start=1):
                for t, held in ((b + i - 1, offset[b - 1]), (a - i, offset[a])):
                    if 0 <= t < n and not contacts[t, k]:
                        eased[t] += weight * held
                        weights[t] += weight
        free = ~contacts[:, k]
        offset[free] = eased[free] / np.maximum(weights[free], 1.0)[:, None]
        if not offset.any():
            continue
        target = joints[:, ankle] + offset
        la, lb = target_lengths[BONE_OF[(hip, knee)]], target_lengths[BONE_OF[(knee, ankle)]]
        new_knee, new_ankle = two_bone_ik(joints[:, hip], joints[:, knee], joints[:, ankle], target, la, lb)
        moved = new_ankle - joints[:, ankle]
        out[:, knee] = new_knee
        out[:, ankle] = new_ankle
        for j in foot[1:]:
            out[:, j] = joints[:, j] + moved
    return out


# Held-out mocap seen by rig-like cameras (assets/models/lifter.md, "Swinging feet"): of the lifted feet that
# slid along the floor, three in four were off it in the capture (sole median 0.085 torso lengths up, moving
# at 3.5 x the skating speed): the floor, which puts the lowest foot on it in every frame, had pulled a
# swinging foot down.
STEP_RAMP_S = 1.0 / 6.0  # the arc starts and ends this long before and after the swing
STEP_SMOOTHING_S = 1.0 / 16.0  # Gaussian sigma on the raise


def step_swinging_feet(joints, contacts, target_lengths, fps, options):
    """Feet that swing fast low over the floor step over it instead. A foot is swinging
    where it is not planted, its lowest point is under options.step_clearance torso lengths
    and it moves faster than options.step_speed along the floor (the faster of its steps into
    and out of the frame). Over each swing and STEP_RAMP_S either side its lowest point is
    raised (never lowered) to an arc peaking at step_clearance, by as much as the other foot
    can take the weight (fully while that one is within SUPPORT_HEIGHTS[0] of the floor, not at
    all above SUPPORT_HEIGHTS[1]: a foot that is the dance's only support stays on the floor).
    The ankle is reached by two-bone IK (bone lengths exact), the heel and toes move with it,
    planted frames do not move. The body stays where it is: where the swinging foot was the
    lowest, the dancer is off the floor by at most the other foot's height (a light step)."""
    out = joints.copy()
    n = len(joints)
    if n < 2:
        return out
    torso = target_lengths[_bone("Neck", "MidHip")]
    clearance = options.step_clearance * torso
    ramp = max(1, int(round(STEP_RAMP_S * fps)))
    full, none = (h * torso for h in SUPPORT_HEIGHTS)
    sides = ("left", "right")
    for k, side in enumerate(sides):
        foot = list(FOOT_JOINTS[side])
        low = joints[:, foot, 2].min(axis=1)
        step = np.linalg.norm(np.diff(joints[:, foot, :2].mean(axis=1), axis=0), axis=-1) * fps
        speed = np.maximum(np.concatenate([step[:1], step]), np.concatenate([step, step[-1:]]))
        swinging = ~contacts[:, k] & (low < clearance) & (speed > options.step_speed * torso)
        raise_by = np.zeros(n)
        for a, b in _spans(swinging):
            frames = np.arange(max(0, a - ramp), min(n, b + ramp))
            arc = clearance * np.sin(np.pi * (frames - (a - ramp) + 1) / float(b - a + 2 * ramp + 1)) ** 2
            raise_by[frames] = np.maximum(raise_by[frames], arc - low[frames])
        other_low = joints[:, list(FOOT_JOINTS[sides[1 - k]]), 2].min(axis=1)
        support = _smoothstep((none - other_low) / (none - full))
        raise_by = gaussian_smooth(raise_by, STEP_SMOOTHING_S * fps) * gaussian_smooth(support, STEP_SMOOTHING_S * fps)
        raise_by[contacts[:, k]] = 0.0
        rows = np.nonzero(raise_by > 0)[0]
        if len(rows):
            _raise_foot(out, joints, rows, side, raise_by[rows], target_lengths)
    return out


def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


DIRECTION_SMOOTHING = {"heuristic": 0.08, "learned": 0.04}


def _smoothing(options):
    if options.direction_smoothing is None:
        return DIRECTION_SMOOTHING[options.method]
    return options.direction_smoothing


def heuristic_directions(poses, fps, options, data_lengths=None):
    """Unit bone directions (N, 24, 3) of the heuristic lifter, its depth signs (N, 24)
    and the size of one body unit in torso lengths."""
    shape_poses, data_lengths = normalise_scale(poses, fps, options.length_percentile, data_lengths)
    dirs, _ = _candidates(shape_poses, data_lengths)
    signs, _ = choose_depth_signs(dirs, data_lengths, fps, options, facing_cues(shape_poses, data_lengths))
    u = signed_directions(dirs, signs, fps, _smoothing(options))
    return u, signs, 1.0 / data_lengths[_bone("Neck", "MidHip")]


def learned_directions(poses, fps, options):
    """Unit bone directions (N, 24, 3) from the learned lifter, their depth signs (N, 24)
    and the size of one body unit in torso lengths (the least-squares scale between the
    prediction's image-plane part and the 2D poses). With options.network_plane off (the
    default) each bone's image-plane part is the 2D pose's own, in that scale, and only
    its depth comes from the network: the avatar then does exactly what the 2D shows
    (measured on held-out mocap, assets/models/lifter.md: MPJPE 53.0 vs 60.0 mm, PA-MPJPE
    38.8 vs 46.2 mm)."""
    lifter = load_lifter(options.weights or DEFAULT_LIFTER)
    pred = lifter.predict(poses, fps)  # root-relative, 3D torso lengths
    image = poses - poses[:, MID_HIP:MID_HIP + 1]
    plane = pred[..., [0, 2]]
    body_units_per_torso = max(float((image * plane).sum() / max((plane * plane).sum(), 1e-12)), 1e-6)
    u = pred[:, TO] - pred[:, FROM]
    if not options.network_plane:
        seen = (poses[:, TO] - poses[:, FROM]) / body_units_per_torso
        u = np.stack([seen[..., 0], u[..., 1], seen[..., 1]], axis=-1)
    u = u / np.maximum(np.linalg.norm(u, axis=-1, keepdims=True), 1e-9)
    u = gaussian_smooth(u, _smoothing(options) * fps)
    u /= np.maximum(np.linalg.norm(u, axis=-1, keepdims=True), 1e-9)
    signs = np.where(u[..., 1] < 0, -1.0, 1.0)
    return u, signs, 1.0 / body_units_per_torso


def lift(poses, target_lengths, fps, options=None, data_lengths=None):
    """Lift (N, 25, 2) body-unit poses to (N, 25, 3) joints in the avatar frame.

    target_lengths: (24,) bone lengths of the target skeleton (its units, e.g. metres),
    in EDGES order. data_lengths: (24,) true bone lengths in the 2D data's units, if
    known (the heuristic method only; estimated from the poses otherwise)."""
    options = options or LiftOptions()
    if options.method not in METHODS:
        raise DanceError(f"unknown lifting method '{options.method}': use one of {', '.join(METHODS)}")
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim != 3 or poses.shape[1:] != (NUM_JOINTS, 2) or len(poses) == 0:
        raise DanceError(f"poses must have shape (frames, 25, 2), got {poses.shape}")
    if not np.isfinite(poses).all():
        raise DanceError("poses contain NaN or infinite values: regenerate the dance")
    target_lengths = np.asarray(target_lengths, dtype=np.float64)
    if target_lengths.shape != (NUM_BONES,) or not (target_lengths > 0).all():
        raise DanceError("target skeleton bone lengths must be 24 positive numbers")
    if not (np.isfinite(fps) and fps > 0):
        raise DanceError(f"fps must be a positive number, got {fps}")
    if options.method == "learned":
        u, signs, torso_per_unit = learned_directions(poses, fps, options)
    else:
        if data_lengths is not None:
            data_lengths = np.asarray(data_lengths, dtype=np.float64)
        u, signs, torso_per_unit = heuristic_directions(poses, fps, options, data_lengths)
    torso_t = target_lengths[_bone("Neck", "MidHip")]
    scale = torso_t * torso_per_unit  # target units per body unit
    root = np.zeros((len(poses), 3))
    root[:, 0] = poses[:, MID_HIP, 0] * scale
    root[:, 2] = poses[:, MID_HIP, 1] * scale
    camera = camera_named(options.camera)
    if camera is not None:
        standing = place_on_floor(build_joints(u, target_lengths, root), fps, torso_t, options)
        heights = 0.5 * (standing[:, FROM, 2] + standing[:, TO, 2]) / torso_t
        u = untilt(u, heights, camera)
    if options.twist_limit is not None:
        u, _ = limit_pelvis_twist(u, HIP_BONES, SHOULDER_BONES, options.twist_knee, options.twist_limit,
                                  options.twist_smoothing * fps)
    joints = build_joints(u, target_lengths, root)
    if options.fold_knees:
        joints = fold_knees_forward(joints)
    # contacts are found with the lowest foot on the floor in every frame; the body then takes
    # the smoothed floor, which the lock puts the planted feet back onto
    per_frame, shift = floor_shifts(joints, fps, torso_t, options)
    contacts = detect_contacts(_shifted(joints, per_frame), fps, torso_t, options)
    joints = _shifted(joints, shift)
    if options.lock_feet:
        if options.travel_depth:
            joints = travel_in_depth(joints, contacts, fps, options.depth_leak_s)
        joints = lock_feet(joints, contacts, target_lengths, options)
    if options.step_feet:
        joints = step_swinging_feet(joints, contacts, target_lengths, fps, options)
    if options.floor_smoothing_s:
        joints = raise_feet_onto_floor(joints, target_lengths)
    if options.fold_knees and (options.lock_feet or options.step_feet or options.floor_smoothing_s):
        # the IK bends a near-straight knee from its old side, a hair behind at times
        joints = fold_knees_forward(joints)
    return Lifted(joints=joints, contacts=contacts, signs=signs)


def project(joints3d, torso=None):
    """The camera model of the body-unit space: orthographic view from -Y, x = X,
    y = Z, scaled so the median torso is 1 and the first mid-hip is the origin."""
    joints3d = np.asarray(joints3d, dtype=np.float64)
    p = joints3d[..., [0, 2]]
    if torso is None:
        torso = np.median(np.linalg.norm(p[:, J["Neck"]] - p[:, MID_HIP], axis=-1))
    return (p - p[0, MID_HIP]) / torso


def foot_skating(joints, contacts, fps):
    """Mean horizontal speed (units per second) of the feet while in contact."""
    speeds = []
    for k, side in enumerate(("left", "right")):
        ankle = FOOT_JOINTS[side][0]
        v = np.linalg.norm(np.diff(joints[:, ankle, :2], axis=0), axis=-1) * fps
        both = contacts[1:, k] & contacts[:-1, k]
        speeds.append(v[both])
    allv = np.concatenate(speeds)
    return float(allv.mean()) if len(allv) else 0.0
