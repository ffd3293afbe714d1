"""BVH motion files to joint positions over time by forward kinematics.

Each joint's local rotation is the product of its rotation channels in file order
(`CHANNELS 3 Zrotation Xrotation Yrotation` gives R = Rz Rx Ry), its world rotation
W = W_parent R, and its position p = p_parent + W_parent t, where t is the joint's
OFFSET, or its position channels when it has them (exporters such as Blender write the
root's absolute location there). `End Site`s become points named '<joint>_end'. The
frame rate is 1 / `Frame Time`, snapped to a whole number when it is within rounding of
one (0.0333333 s is 30 fps).

Units are not stored: `scale` (metres per file unit) may be given, else it is chosen
from the rest pose so the skeleton is about 1.7 m tall (m, cm, inches, CMU's 1/0.45
inch). The up axis is found from the rest pose (head above feet) unless given."""

import os

import numpy as np

from ..errors import DanceError
from .motion import JointMotion, axis_rotation

UNIT_CANDIDATES = (1.0, 0.01, 0.0254, 0.0254 / 0.45, 0.001)
HEIGHT_GUESS = 1.7


class _Joint:
    def __init__(self, name, parent):
        self.name = name
        self.parent = parent
        self.offset = np.zeros(3)
        self.channels = []


def _tokens(text):
    return text.replace("{", " { ").replace("}", " } ").split()


def parse_bvh(path):
    """(joints, channel_values (T, C), frame_time)."""
    path = os.fspath(path)
    try:
        with open(path, "r", encoding="latin-1") as handle:
            text = handle.read()
    except OSError as exc:
        raise DanceError(f"cannot read BVH file {path}: {exc.strerror}") from None
    head, sep, motion = text.partition("MOTION")
    if not sep or "HIERARCHY" not in head:
        raise DanceError(f"{path} is not a BVH file (it needs a HIERARCHY and a MOTION section)")
    tokens = _tokens(head.split("HIERARCHY", 1)[1])
    joints, stack, i = [], [], 0
    pending = None
    try:
        while i < len(tokens):
            tok = tokens[i]
            if tok in ("ROOT", "JOINT"):
                parent = stack[-1] if stack else -1
                pending = _Joint(tokens[i + 1], parent)
                i += 2
            elif tok == "End":  # End Site
                parent = stack[-1]
                pending = _Joint(joints[parent].name + "_end", parent)
                i += 2
            elif tok == "{":
                joints.append(pending)
                stack.append(len(joints) - 1)
                i += 1
            elif tok == "}":
                stack.pop()
                i += 1
            elif tok == "OFFSET":
                joints[stack[-1]].offset = np.array([float(v) for v in tokens[i + 1:i + 4]])
                i += 4
            elif tok == "CHANNELS":
                n = int(tokens[i + 1])
                joints[stack[-1]].channels = [c.lower() for c in tokens[i + 2:i + 2 + n]]
                i += 2 + n
            else:
                raise DanceError(f"{path}: unexpected word '{tok}' in the HIERARCHY section")
    except (IndexError, ValueError):
        raise DanceError(f"{path}: the HIERARCHY section is cut short or has a malformed number") from None
    if not joints:
        raise DanceError(f"{path}: the HIERARCHY section defines no joints")
    lines = motion.strip().splitlines()
    try:
        frames = int(lines[0].split(":", 1)[1])
        frame_time = float(lines[1].split(":", 1)[1])
    except (IndexError, ValueError):
        raise DanceError(f"{path}: the MOTION section must start with 'Frames: N' and 'Frame Time: seconds'") from None
    if frame_time <= 0:
        raise DanceError(f"{path}: 'Frame Time' must be positive, got {frame_time}")
    n_channels = sum(len(j.channels) for j in joints)
    try:
        values = np.array(" ".join(lines[2:]).split(), dtype=np.float64)
    except ValueError:
        raise DanceError(f"{path}: the MOTION section has a value that is not a number") from None
    if frames <= 0 or values.size < frames * n_channels:
        raise DanceError(f"{path}: 'Frames: {frames}' needs {frames * n_channels} values, the file has {values.size}")
    return joints, values[:frames * n_channels].reshape(frames, n_channels), frame_time


def _up_axis(rest, names):
    low = [i for i, n in enumerate(names) if "foot" in n.lower() or "toe" in n.lower() or "ankle" in n.lower()]
    high = [i for i, n in enumerate(names) if "head" in n.lower()]
    if low and high:
        d = rest[high].mean(axis=0) - rest[low].mean(axis=0)
    else:
        d = rest.max(axis=0) - rest.min(axis=0)
    k = int(np.argmax(np.abs(d)))
    return ("-" if d[k] < 0 else "") + "xyz"[k]


def load_bvh(path, scale=None, up=None):
    """Parse a BVH file and run forward kinematics -> JointMotion (positions in metres)."""
    path = os.fspath(path)
    joints, values, frame_time = parse_bvh(path)
    frames, count = values.shape[0], len(joints)
    pos = np.zeros((frames, count, 3))
    rot = np.zeros((frames, count, 3, 3))
    rest = np.zeros((count, 3))
    col = 0
    for j, joint in enumerate(joints):
        local = np.broadcast_to(np.eye(3), (frames, 3, 3)).copy()
        trans = np.broadcast_to(joint.offset, (frames, 3)).copy()
        has_position = any(c.endswith("position") for c in joint.channels)
        for channel in joint.channels:
            axis = channel[0]
            if axis not in "xyz" or channel[1:] not in ("rotation", "position"):
                raise DanceError(f"{path}: joint '{joint.name}' has unknown channel '{channel}'")
            v = values[:, col]
            col += 1
            if channel.endswith("rotation"):
                local = local @ axis_rotation(axis, np.radians(v))
            else:
                trans[:, "xyz".index(axis)] = v
        if has_position:  # position channels replace the offset for that axis set
            for a in "xyz":
                if f"{a}position" not in joint.channels:
                    trans[:, "xyz".index(a)] = joint.offset["xyz".index(a)]
        if joint.parent < 0:
            rot[:, j] = local
            pos[:, j] = trans
            rest[j] = joint.offset
        else:
            p = joint.parent
            rot[:, j] = rot[:, p] @ local
            pos[:, j] = pos[:, p] + np.einsum("tij,tj->ti", rot[:, p], trans)
            rest[j] = rest[p] + joint.offset
    names = tuple(j.name for j in joints)
    if scale is None:
        height = float(np.max(np.ptp(rest, axis=0)))
        if height <= 0:
            raise DanceError(f"{path}: the rest pose has zero size; pass the unit scale explicitly")
        scale = min(UNIT_CANDIDATES, key=lambda s: abs(np.log(s * height / HEIGHT_GUESS)))
    up = up or _up_axis(rest, names)
    fps = 1.0 / frame_time
    if abs(fps - round(fps)) < 0.005 * fps / 30.0:  # 'Frame Time: 0.0333333' means 30 fps
        fps = float(round(fps))
    return JointMotion(
        names=names, parents=tuple(j.parent for j in joints), positions=pos * scale, rotations=rot,
        rest=rest * scale, fps=fps, up=up, source=path, kind="bvh",
        meta={"scale": scale, "frame_time": frame_time},
    )
