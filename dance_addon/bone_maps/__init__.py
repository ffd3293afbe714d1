"""Bone maps: JSON files mapping the add-on's body roles to a rig's bone names.

Add a rig by dropping a JSON file shaped like the ones here into this folder or into the
folder set in the add-on preferences. Maps are tried in BUILT_IN order, then user files
by name; the first whose required bones are all present wins."""

import json
import os

from ...core.errors import DanceError

FOLDER = os.path.dirname(os.path.abspath(__file__))
BUILT_IN = ("avatar", "mixamo", "metarig", "rigify_control", "rigify_deform")


def _read(path):
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except (OSError, json.JSONDecodeError) as exc:
        raise DanceError(f"bone map {path} is not valid JSON ({exc}): fix or remove it") from None
    if not isinstance(data, dict) or not isinstance(data.get("bones"), dict):
        raise DanceError(f"bone map {path} needs a \"bones\" object mapping roles to bone names")
    data.setdefault("name", os.path.splitext(os.path.basename(path))[0])
    return data


def load_bone_maps(user_folder=""):
    paths = [os.path.join(FOLDER, f"{name}.json") for name in BUILT_IN]
    extra = sorted(f for f in os.listdir(FOLDER) if f.endswith(".json") and f[:-5] not in BUILT_IN)
    paths += [os.path.join(FOLDER, f) for f in extra]
    if user_folder and os.path.isdir(user_folder):
        paths += [os.path.join(user_folder, f) for f in sorted(os.listdir(user_folder)) if f.endswith(".json")]
    return [_read(p) for p in paths]
