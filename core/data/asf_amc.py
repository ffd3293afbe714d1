"""Acclaim ASF (skeleton) / AMC (motion) files, as in the CMU motion-capture database,
to joint positions over time by forward kinematics.

Each ASF bone has a rest `direction` and `length` in world axes and an `axis` (Euler
angles of its local frame C). Per frame a bone's world rotation is
    W = W_parent C M C^-1
with M the AMC rotation in the bone's dof order, and its tip sits at
    tip = tip_parent + length * W direction.
Points are named after the bone whose tip they are ('ltibia' is the ankle), plus 'root'.

Units: lengths and the root translation are in ASF length units; with `:units length L`
one unit is (1 / L) inches, so metres = value / L * 0.0254 (CMU: L = 0.45). AMC holds no
frame rate: the caller gives it (see core.data.cmu for the CMU trials)."""

import os

import numpy as np

from ..errors import DanceError
from .motion import JointMotion, euler_matrix

INCH = 0.0254


class AsfBone:
    def __init__(self, name):
        self.name = name
        self.direction = np.zeros(3)
        self.length = 0.0
        self.axis = np.zeros(3)
        self.axis_order = "xyz"
        self.dofs = []


class AsfSkeleton:
    """Parsed ASF: bones by name, parent of each bone, root settings and units."""

    def __init__(self):
        self.name = ""
        self.length_unit = 1.0
        self.angle_unit = "deg"
        self.root_order = ["tx", "ty", "tz", "rx", "ry", "rz"]
        self.root_axis_order = "xyz"
        self.root_position = np.zeros(3)
        self.root_orientation = np.zeros(3)
        self.bones = {}
        self.parent = {}
        self.order = []  # bones, parents before children
        self.path = ""

    @property
    def metres_per_unit(self):
        return INCH / self.length_unit


def _floats(tokens, path, line_no):
    try:
        return [float(t) for t in tokens]
    except ValueError:
        raise DanceError(f"{path}, line {line_no}: expected numbers, got '{' '.join(tokens)}'") from None


def parse_asf(path):
    """Read an .asf file into an AsfSkeleton (DanceError naming the file and line on
    anything it cannot read)."""
    path = os.fspath(path)
    try:
        with open(path, "r", encoding="latin-1") as handle:
            lines = handle.read().splitlines()
    except OSError as exc:
        raise DanceError(f"cannot read ASF skeleton {path}: {exc.strerror}") from None
    skel = AsfSkeleton()
    skel.path = path
    section, bone = None, None
    for line_no, raw in enumerate(lines, 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        tokens = line.split()
        key = tokens[0].lower()
        if key.startswith(":"):
            section = key
            if key == ":name" and len(tokens) > 1:
                skel.name = tokens[1]
            continue
        if section == ":units":
            if key == "length":
                skel.length_unit = _floats(tokens[1:2], path, line_no)[0]
            elif key == "angle":
                skel.angle_unit = tokens[1].lower()
        elif section == ":root":
            if key == "order":
                skel.root_order = [t.lower() for t in tokens[1:]]
            elif key == "axis":
                skel.root_axis_order = tokens[1].lower()
            elif key == "position":
                skel.root_position = np.array(_floats(tokens[1:4], path, line_no))
            elif key == "orientation":
                skel.root_orientation = np.array(_floats(tokens[1:4], path, line_no))
        elif section == ":bonedata":
            if key == "begin":
                bone = AsfBone("")
            elif key == "end":
                if bone is None or not bone.name:
                    raise DanceError(f"{path}, line {line_no}: bone without a name")
                skel.bones[bone.name] = bone
                bone = None
            elif bone is not None:
                if key == "name":
                    bone.name = tokens[1]
                elif key == "direction":
                    bone.direction = np.array(_floats(tokens[1:4], path, line_no))
                elif key == "length":
                    bone.length = _floats(tokens[1:2], path, line_no)[0]
                elif key == "axis":
                    bone.axis = np.array(_floats(tokens[1:4], path, line_no))
                    bone.axis_order = tokens[4].lower() if len(tokens) > 4 else "xyz"
                elif key == "dof":
                    bone.dofs = [t.lower() for t in tokens[1:]]
        elif section == ":hierarchy":
            if key in ("begin", "end"):
                continue
            for child in tokens[1:]:
                skel.parent[child] = tokens[0]
    if not skel.bones:
        raise DanceError(f"{path} has no :bonedata bones: is it an Acclaim .asf skeleton file?")
    missing = [b for b in skel.bones if b not in skel.parent]
    if missing:
        raise DanceError(f"{path}: bone '{missing[0]}' is not in the :hierarchy section")
    unknown = sorted({p for p in skel.parent.values() if p != "root" and p not in skel.bones})
    if unknown:
        raise DanceError(f"{path}: the :hierarchy names unknown bone '{unknown[0]}'")
    # parents before children
    done = {"root"}
    pending = list(skel.bones)
    while pending:
        progressed = [b for b in pending if skel.parent[b] in done]
        if not progressed:
            raise DanceError(f"{path}: the :hierarchy has a cycle around '{pending[0]}'")
        for b in progressed:
            skel.order.append(b)
            done.add(b)
        pending = [b for b in pending if b not in done]
    return skel


def parse_amc(path, skeleton):
    """Read an .amc file: dict name -> (T, n_dof) float64 values in file order, plus the
    frame count. Fast path when every frame lists the same bones in the same order
    (true for CMU files)."""
    path = os.fspath(path)
    try:
        with open(path, "r", encoding="latin-1") as handle:
            text = handle.read()
    except OSError as exc:
        raise DanceError(f"cannot read AMC motion {path}: {exc.strerror}") from None
    lines = [ln.strip() for ln in text.splitlines()]
    start = 0
    while start < len(lines) and not lines[start].isdigit():
        start += 1
    if start == len(lines):
        raise DanceError(f"{path} has no frames (no line holding just a frame number): is it an .amc file?")
    body = [ln for ln in lines[start:] if ln and not ln.startswith("#")]
    frame_rows = [i for i, ln in enumerate(body) if ln.isdigit()]
    frames = len(frame_rows)
    per_frame = frame_rows[1] - frame_rows[0] if frames > 1 else len(body)
    names = [ln.split(None, 1)[0] for ln in body[1:per_frame]]
    uniform = frames * per_frame == len(body) and all(
        body[i].isdigit() for i in range(0, len(body), per_frame)
    )
    if uniform:
        grid = np.array(body, dtype=object).reshape(frames, per_frame)
        uniform = all((np.char.partition(grid[:, k + 1].astype(str), " ")[:, 0] == name).all()
                      for k, name in enumerate(names))
    values = {}
    if uniform:
        for k, name in enumerate(names):
            column = grid[:, k + 1].astype(str)
            rest = np.char.partition(column, " ")[:, 2]
            try:
                values[name] = np.array(" ".join(rest).split(), dtype=np.float64).reshape(frames, -1)
            except ValueError:
                uniform = False
                break
    if not uniform:
        values = _parse_amc_slow(body, path)
    for name, arr in values.items():
        expected = len(skeleton.root_order) if name == "root" else len(skeleton.bones[name].dofs) \
            if name in skeleton.bones else None
        if expected is None:
            raise DanceError(f"{path} moves bone '{name}', which {skeleton.path} does not define: "
                             "use the .asf of the same subject")
        if arr.shape[1] != expected:
            raise DanceError(f"{path}: bone '{name}' has {arr.shape[1]} values per frame, "
                             f"{skeleton.path} gives it {expected} dofs: use the .asf of the same subject")
    if "root" not in values:
        raise DanceError(f"{path} has no 'root' lines")
    return values


def _parse_amc_slow(body, path):
    rows = {}
    frame = -1
    for ln in body:
        if ln.isdigit():
            frame += 1
            continue
        tokens = ln.split()
        rows.setdefault(tokens[0], {})[frame] = [float(t) for t in tokens[1:]]
    frames = frame + 1
    values = {}
    for name, per in rows.items():
        if len(per) != frames:
            raise DanceError(f"{path}: bone '{name}' is missing in {frames - len(per)} of {frames} frames")
        values[name] = np.array([per[f] for f in range(frames)], dtype=np.float64)
    return values


def _radians(values, skeleton):
    return np.radians(values) if skeleton.angle_unit.startswith("deg") else np.asarray(values, float)


def forward_kinematics(skeleton, motion, fps):
    """Joint positions (metres, ASF world axes: CMU is Y up, subject facing +Z, left +X)
    and world rotations for every frame of `motion` (from parse_amc)."""
    root = motion["root"]
    frames = root.shape[0]
    names = ("root",) + tuple(skeleton.order)
    index = {n: i for i, n in enumerate(names)}
    count = len(names)
    pos = np.zeros((frames, count, 3))
    rot = np.zeros((frames, count, 3, 3))
    rest = np.zeros((count, 3))
    parents = (-1,) + tuple(index[skeleton.parent[b]] for b in skeleton.order)
    # root: translation and rotation channels in the ASF's `order`
    trans = np.zeros((frames, 3))
    angles = np.zeros((frames, 3))
    for k, channel in enumerate(skeleton.root_order):
        axis = "xyz".index(channel[1])
        if channel[0] == "t":
            trans[:, axis] = root[:, k]
        else:
            angles[:, axis] = root[:, k]
    rot_order = "".join(c[1] for c in skeleton.root_order if c[0] == "r") or "xyz"
    c_root = euler_matrix(skeleton.root_axis_order, _radians(skeleton.root_orientation, skeleton))
    m_root = euler_matrix(rot_order, _radians(angles[:, ["xyz".index(a) for a in rot_order]], skeleton))
    rot[:, 0] = c_root @ m_root @ c_root.T
    pos[:, 0] = trans + skeleton.root_position
    rest[0] = skeleton.root_position
    for bone_name in skeleton.order:
        bone = skeleton.bones[bone_name]
        j, p = index[bone_name], index[skeleton.parent[bone_name]]
        c = euler_matrix(bone.axis_order, _radians(bone.axis, skeleton))
        if bone.dofs and bone_name in motion:
            local = np.zeros((frames, 3))
            for k, dof in enumerate(bone.dofs):
                if dof[0] == "r":
                    local[:, "xyz".index(dof[1])] = motion[bone_name][:, k]
            order = "".join(d[1] for d in bone.dofs if d[0] == "r") or "xyz"
            m = euler_matrix(order, _radians(local[:, ["xyz".index(a) for a in order]], skeleton))
            rot[:, j] = rot[:, p] @ (c @ m @ c.T)
        else:
            rot[:, j] = rot[:, p]
        offset = bone.length * bone.direction
        pos[:, j] = pos[:, p] + np.einsum("tij,j->ti", rot[:, j], offset)
        rest[j] = rest[p] + offset
    scale = skeleton.metres_per_unit
    return JointMotion(
        names=names, parents=parents, positions=pos * scale, rotations=rot, rest=rest * scale,
        fps=float(fps), up="y", kind="asf",
        meta={"asf": skeleton.path, "length_unit": skeleton.length_unit},
    )


def load_asf_amc(asf_path, amc_path, fps, skeleton=None):
    """Parse both files and run forward kinematics; `fps` is the capture rate of the
    trial (AMC files do not store it)."""
    if not fps or fps <= 0:
        raise DanceError(f"{amc_path}: give the capture frame rate (AMC files do not store it), got {fps}")
    skeleton = skeleton or parse_asf(asf_path)
    motion = forward_kinematics(skeleton, parse_amc(amc_path, skeleton), fps)
    motion.source = os.fspath(amc_path)
    return motion
