"""Reading an armature into the pure-numpy rig description core.lift.retarget uses."""

import numpy as np

from ..core.errors import DanceError
from ..core.lift import retarget
from .bone_maps import load_bone_maps


def describe_armature(obj, user_map_folder=""):
    """(RestRig with roles, bone map name) for an armature object."""
    if obj is None or obj.type != "ARMATURE":
        raise DanceError("the target is not an armature: select an armature or use the built-in avatar")
    bones = list(obj.data.bones)
    names = [b.name for b in bones]
    bone_map, roles = retarget.detect_bone_map(load_bone_maps(user_map_folder), names, f"armature '{obj.name}'")
    index = {n: i for i, n in enumerate(names)}
    parents = [index[b.parent.name] if b.parent else -1 for b in bones]
    rest = np.array([np.array(b.matrix_local) for b in bones], dtype=np.float64)
    tails = np.array([tuple(b.tail_local) for b in bones], dtype=np.float64)
    rig = retarget.rest_rig_from_bones(names, parents, rest, tails, roles)
    return rig, bone_map["name"]
