"""Planted feet in the 2D dance itself: find the frames where a foot is on the ground,
hold it still there, and move the knee with it so the leg still reaches it.

Contact (the same ground line as core.metrics.feet): the ground is a running low
percentile of the lower foot's height (y up); a foot is in contact while its heel and big
toe is within CONTACT_HEIGHT of the ground (flat, or on the toes) and it moves slower than CONTACT_SPEED
(a fast sweep low over the floor is a step, not a plant), or whenever it is flat on the floor
(heel and toe both down: a foot cannot slide like that). Contacts shorter than
MIN_CONTACT_FRAMES are dropped, gaps of up to GAP_FRAMES are closed, and a contact takes in
the frames around it while the foot stays on the floor (a foot that touches down still
sliding is planted from its first frame down).

Lock: during a contact every foot joint (ankle, heel, toes) stays at its mean position
over the contact (a plant drifting more than MAX_DRIFT is cut in two, with a step
between; a lock the leg cannot reach is pulled just within reach); over BLEND_FRAMES
before and after, the foot eases from its generated
path to the lock and back (smoothstep), so nothing jumps. The knee then moves with the
hip-to-ankle line: the generated leg's triangle (hip, knee, ankle) is turned and scaled so
its ankle lands on the lock, which keeps the knee's bend and changes thigh and shin by the
same small factor (as a leg a little more or less foreshortened looks). Placing the knee
where bones of fixed length meet instead bent frontal legs sideways and flipped the knee
from side to side when the leg was near straight: knee accelerations 3 standard deviations
above real salsa's. numpy only (runs in Blender)."""

import numpy as np

from ..skeleton import JOINT_INDEX, MID_HIP, NECK

CONTACT_HEIGHT = 0.1  # torso lengths above the ground line (the skating metric counts 0.05 above its own ground line)
CONTACT_SPEED = 0.06  # torso lengths per frame at 24 fps, scaled with the frame rate
MIN_CONTACT_FRAMES = 3  # at 24 fps
GAP_FRAMES = 2
SPLIT_STEP_FRAMES = 8  # at 24 fps: the step cut between two halves of a drifting plant
# at 24 fps; 6 measured jerk 1.24 / 1.30 / 1.20 x real (ballet / pop / salsa) against 1.27 / 1.34 / 1.26,
# but salsa 2D skating 0.027 against 0.018
BLEND_FRAMES = 4
STEP_CLEARANCE = 0.08  # torso lengths (the skating metric counts a foot within 0.05 of its ground as down)
LAND_FRAMES = 2  # at 24 fps: the foot is already still sideways this long before a plant (and after)
SLIDE_SPEED = 0.02  # torso lengths per frame at 24 fps: a free foot this fast along the floor is lifted
RAMP_FRAMES = 2  # at 24 fps: the lift eases in and out over this many frames either side
LIFT_PASSES = 2  # lifting feet raises the running ground line they are measured from: lift again from it
REACH = 0.98  # of thigh + shin: a lock further from the hip than this is out of reach
MAX_DRIFT = 0.4  # torso lengths: a "plant" that slides further becomes two plants with a step between
SHORT_PLANT_FRAMES = 6  # a touch this short is held whole however far it slid: a landing, not two steps
GROUND_WINDOW_SECONDS = 2.0
GROUND_PERCENTILE = 5.0
REFERENCE_FPS = 24.0

LEGS = {  # hip, knee, ankle, foot joints that move with the ankle (heel, big toe, small toe)
    "left": ("LHip", "LKnee", "LAnkle", ("LHeel", "LBigToe", "LSmallToe")),
    "right": ("RHip", "RKnee", "RAnkle", ("RHeel", "RBigToe", "RSmallToe")),
}


def _idx(name):
    return JOINT_INDEX[name]


def running_percentile(values, window, q):
    """Percentile q over a centred window; the ends are extended by reflection (vectorised:
    a 3-minute song takes milliseconds)."""
    values = np.asarray(values, dtype=np.float64)
    half = min(max(int(window) // 2, 0), len(values) - 1)
    if half <= 0:
        return values.copy()
    padded = np.pad(values, half, mode="reflect")
    view = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1)
    return np.percentile(view, q, axis=1)


def _leg(side):
    """Joint indices of a LEGS side: hip, knee, ankle, and the joints that move with the
    ankle (ankle, heel, big toe, small toe)."""
    hip_name, knee_name, ankle_name, foot_names = LEGS[side]
    ankle = _idx(ankle_name)
    return _idx(hip_name), _idx(knee_name), ankle, [ankle] + [_idx(n) for n in foot_names]


def _runs(mask):
    """(start, end) pairs, end exclusive, of the True runs of a boolean array."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]))


def _frames_at(frames_at_24, fps, least=1):
    """A frame count given at 24 fps, at `fps` (at least `least`)."""
    return max(least, int(round(frames_at_24 * fps / REFERENCE_FPS)))


SOLES = {side: [_idx(f"{side[0].upper()}Heel"), _idx(f"{side[0].upper()}BigToe")] for side in LEGS}


def ground_line(poses, fps):
    """(ground height (T,), torso length): a running low percentile of the lower foot's
    heel and big toe height, and the median neck to mid-hip length."""
    scale = max(float(np.median(np.linalg.norm(poses[:, NECK] - poses[:, MID_HIP], axis=-1))), 1e-6)
    lowest = np.minimum(*(poses[:, SOLES[side], 1].min(axis=1) for side in LEGS))
    return running_percentile(lowest, max(3, int(round(GROUND_WINDOW_SECONDS * fps))), GROUND_PERCENTILE), scale


def contact_frames(poses, fps, height=CONTACT_HEIGHT, speed=CONTACT_SPEED, line=None):
    """{'left': bool (T,), 'right': bool (T,)} foot contacts of (T, 25, 2) body-unit poses.
    `line`: ground_line(poses, fps), when the caller has it already."""
    poses = np.asarray(poses, dtype=np.float64)
    t = len(poses)
    ground, scale = ground_line(poses, fps) if line is None else line
    per_frame = REFERENCE_FPS / float(fps)
    min_frames = _frames_at(MIN_CONTACT_FRAMES, fps, least=2)
    gap = _frames_at(GAP_FRAMES, fps)
    out = {}
    for side, points in SOLES.items():
        above = poses[:, points, 1] - ground[:, None]
        near = np.any(above <= height * scale, axis=1)  # flat, or on the toes
        flat = np.all(above <= height * scale, axis=1)
        x = poses[:, points, 0].mean(axis=1)
        step = np.zeros(t)
        if t > 1:
            step[1:] = np.abs(np.diff(x))
            step[0] = step[1]
        slow = step <= speed * scale / per_frame
        contact = (near & slow) | flat  # a foot flat on the floor is planted, however fast it slides
        for a, b in _runs(~contact):  # close short gaps inside a plant
            if a > 0 and b < t and b - a <= gap:
                contact[a:b] = True
        for a, b in _runs(contact):
            if b - a < min_frames:
                contact[a:b] = False
        _grow_while_near(contact, near)
        _split_drifting_plants(contact, x, MAX_DRIFT * scale, _frames_at(SPLIT_STEP_FRAMES, fps, least=2),
                               _frames_at(SHORT_PLANT_FRAMES, fps))
        for a, b in _runs(contact):
            if b - a < min_frames:
                contact[a:b] = False
        out[side] = contact
    return out


def _split_drifting_plants(contact, x, max_drift, step_frames, short_frames=0):
    """In place: a contact whose foot drifts more than `max_drift` from where the plant
    began ends there, and the next plant starts `step_frames` later (the foot steps over)."""
    for a, b in _runs(contact):
        if b - a <= short_frames:
            continue
        start = a
        i = a
        while i < b:
            if abs(x[i] - x[start]) > max_drift:
                contact[i:min(b, i + step_frames)] = False
                start = i + step_frames
                i = start
                continue
            i += 1


def _split_unreachable_plants(contact, hip, ankle, reach, step_frames, min_frames, short_frames=0, rounds=8):
    """In place: where the hip moves so far that the leg cannot reach the plant's lock (the
    ankle's mean position over the plant), the plant ends and the foot steps
    (`step_frames` unplanted) to a new one. Returns whether anything changed."""
    changed = False
    for _ in range(rounds):
        again = False
        for a, b in _runs(contact):
            if b - a <= short_frames:
                continue
            lock = ankle[a:b].mean(axis=0)
            out_of_reach = np.nonzero(np.linalg.norm(hip[a:b] - lock, axis=-1) > reach[a:b])[0]
            if not len(out_of_reach):
                continue
            cut = a + int(out_of_reach[0])
            if cut - a < min_frames:  # unreachable from the start: no plant here
                contact[a:min(b, a + max(min_frames, 1))] = False
            else:
                contact[cut:min(b, cut + step_frames)] = False
            again = changed = True
        for a, b in _runs(contact):
            if b - a < min_frames:
                contact[a:b] = False
        if not again:
            break
    return changed


def _grow_while_near(contact, near):
    """In place: a plant also takes the frames next to it while the foot stays down, so a
    foot that touches down still sliding is planted from its first frame on the floor
    (it eases into place in the air before, over the blend frames)."""
    for a, b in _runs(contact):
        while a > 0 and near[a - 1] and not contact[a - 1]:
            a -= 1
            contact[a] = True
        while b < len(contact) and near[b] and not contact[b]:
            contact[b] = True
            b += 1


def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def lock_weights(contact, blend, lead=0):
    """Per frame, how much the foot follows its lock (1 in a contact and `lead` frames
    either side of it, easing to 0 over the next `blend` frames), and the index of the
    contact run each frame follows (the nearest; -1 for none)."""
    t = len(contact)
    weight = np.zeros(t)
    nearest = np.full(t, np.inf)
    owner = np.full(t, -1)
    runs = _runs(contact)
    for k, (a, b) in enumerate(runs):
        frames = np.arange(max(0, a - blend - lead), min(t, b + blend + lead))
        dist = np.where(frames < a, a - frames, np.where(frames >= b, frames - b + 1, 0))
        w = _smoothstep(1.0 - np.maximum(dist - lead, 0) / float(blend + 1))
        better = (w > weight[frames]) | ((w == weight[frames]) & (dist < nearest[frames]))
        weight[frames[better]] = w[better]
        nearest[frames[better]] = dist[better]
        owner[frames[better]] = k
    return weight, owner, runs


def carry_knee(hip, knee, ankle_before, ankle_after):
    """Knee positions (T, 2): the triangle (hip, knee, ankle_before) turned and scaled
    about the hip so its ankle lands on `ankle_after` (a similarity, done with complex
    numbers). A leg whose ankle sits on its hip keeps its knee where it was."""
    def z(v):
        return v[:, 0] + 1j * v[:, 1]

    before, after = z(ankle_before - hip), z(ankle_after - hip)
    safe = np.abs(before) > 1e-9
    ratio = np.where(safe, after / np.where(safe, before, 1.0), 1.0)
    moved = z(knee - hip) * ratio
    return hip + np.stack([moved.real, moved.imag], axis=-1)


def lock_feet(poses, fps, blend=BLEND_FRAMES, contacts_from=None):
    """(T, 25, 2) body-unit poses with planted feet held still and the knees carried along;
    returns (poses float32, contacts {'left', 'right': bool (T,)}). `contacts_from`: (T, 25, 2)
    poses whose contacts to use instead (the same dance before a step that moved the whole
    body, feet included, e.g. the equaliser's hip-path curve)."""
    out = np.asarray(poses, dtype=np.float64).copy()
    ground, scale = ground_line(out, fps)
    if contacts_from is None:
        contacts = contact_frames(out, fps, line=(ground, scale))
    else:
        contacts = contact_frames(np.asarray(contacts_from, dtype=np.float64), fps)
    blend = _frames_at(blend, fps)
    lead = _frames_at(LAND_FRAMES, fps)
    held = {side: np.zeros(len(out)) for side in LEGS}  # how much each foot follows a lock (sideways lead)
    for side in LEGS:
        weight, owner, runs = lock_weights(contacts[side], blend)
        if not runs:
            continue
        hip, knee, ankle, moving = _leg(side)
        thigh = np.linalg.norm(out[:, knee] - out[:, hip], axis=-1)
        shin = np.linalg.norm(out[:, ankle] - out[:, knee], axis=-1)
        # the leg's reach in the image: its least foreshortened length over the dance (a standing
        # leg is straight, so a frame's own thigh + shin leaves no room at all)
        leg = np.full(len(out), np.percentile(thigh + shin, 95))
        if _split_unreachable_plants(contacts[side], out[:, hip], out[:, ankle], REACH * leg,
                                     _frames_at(SPLIT_STEP_FRAMES, fps, least=2),
                                     _frames_at(MIN_CONTACT_FRAMES, fps, least=2), _frames_at(SHORT_PLANT_FRAMES, fps)):
            weight, owner, runs = lock_weights(contacts[side], blend)
            if not runs:
                continue
        ankle_before = out[:, ankle].copy()
        anchors = np.stack([out[a:b, moving].mean(axis=0) for a, b in runs])  # (runs, joints, 2)
        # the foot stops moving sideways LAND_FRAMES before it comes down and after it lifts
        # off: easing both ways at once slid a low foot into its plant
        across, across_owner, _ = lock_weights(contacts[side], blend, lead)
        held[side] = across
        frames = np.nonzero(across > 0)[0]
        rows = frames[:, None]
        for axis, (w, who) in enumerate(((across, across_owner), (weight, owner))):  # x early, y on time
            w_f = w[frames][:, None]
            who_f = np.where(who[frames] >= 0, who[frames], across_owner[frames])
            out[rows, moving, axis] = (1.0 - w_f) * out[rows, moving, axis] + w_f * anchors[who_f][..., axis]
        # a foot moving sideways in the ease does it in the air, at least STEP_CLEARANCE above
        # the ground mid-ease: sliding low into a plant is what skating is
        easing = (across > 0) & (across < 1)
        if easing.any():
            rows_e = np.nonzero(easing)[0]
            clearance = STEP_CLEARANCE * scale * np.sin(np.pi * across[rows_e])
            sole = out[rows_e][:, SOLES[side], 1].min(axis=1)
            out[rows_e[:, None], moving, 1] += np.maximum(ground[rows_e] + clearance - sole, 0.0)[:, None]
        # a lock the leg cannot reach from where the hip is now: the foot comes just close enough
        reach = out[frames, ankle] - out[frames, hip]
        dist = np.linalg.norm(reach, axis=-1)
        longest = 0.999 * np.maximum(leg[frames], thigh[frames] + shin[frames])
        pull = np.where(dist > longest, (dist - longest) / np.maximum(dist, 1e-9), 0.0)[:, None] * reach
        out[frames[:, None], moving] -= pull[:, None, :]
        out[frames, knee] = carry_knee(out[frames, hip], out[frames, knee], ankle_before[frames], out[frames, ankle])
    for _ in range(LIFT_PASSES):
        ground = ground_line(out, fps)[0]  # the floor the planted (and lifted) feet now stand on
        for side in LEGS:
            _lift_sliding_feet(out, side, held[side], ground, scale, fps)
    return out.astype(np.float32), contacts


def _lift_sliding_feet(out, side, locked, ground, scale, fps):
    """In place: where a foot not fully held (`locked` below 1) slides along the floor (its
    sole within STEP_CLEARANCE of the ground, moving sideways faster than SLIDE_SPEED), it
    steps instead: lifted to STEP_CLEARANCE over the slide, easing up and down over
    RAMP_FRAMES either side, the knee carried along; in a lock's ease the lift is scaled by
    how free the foot is. These are the touches contact_frames does not plant (a foot low
    and fast between plants, or sliding into one)."""
    hip, knee, ankle, moving = _leg(side)
    sole = out[:, SOLES[side], 1].max(axis=1) - ground
    x = out[:, SOLES[side], 0].mean(axis=1)
    step = np.zeros(len(out))
    step[1:] = np.abs(np.diff(x))
    step[:-1] = np.maximum(step[:-1], step[1:])  # a frame moves if it leaves or arrives fast
    sliding = (locked < 1) & (sole < STEP_CLEARANCE * scale) & (step > SLIDE_SPEED * scale * REFERENCE_FPS / fps)
    ramp = _frames_at(RAMP_FRAMES, fps)
    lift = np.zeros(len(out))
    for a, b in _runs(sliding):
        frames = np.arange(max(0, a - ramp), min(len(out), b + ramp))
        up = _smoothstep(np.minimum(frames - (a - ramp) + 1, (b + ramp) - frames) / float(ramp + 1))
        lift[frames] = np.maximum(lift[frames], up * np.maximum(STEP_CLEARANCE * scale - sole[frames], 0.0))
    lift *= 1.0 - np.clip(locked, 0.0, 1.0)  # a held foot follows its lock, an easing one partly
    if not lift.any():
        return
    ankle_before = out[:, ankle].copy()
    out[:, moving, 1] += lift[:, None]
    rows = np.nonzero(lift)[0]
    out[rows, knee] = carry_knee(out[rows, hip], out[rows, knee], ankle_before[rows], out[rows, ankle])
