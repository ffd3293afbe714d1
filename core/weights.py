"""Weights files: `.npz` (never pickles) holding named float arrays plus one JSON
metadata entry. Every model kind (generator, classifier, ...) uses this format."""

import json
import os

import numpy as np

from .atomic import write_atomically
from .errors import DanceError

META_KEY = "__meta__"


def save_weights(path, arrays, meta):
    """Write `arrays` (name -> ndarray) and `meta` (JSON-serialisable dict, must have
    'kind' and 'architecture_version') atomically to `path`."""
    for key in ("kind", "architecture_version"):
        if key not in meta:
            raise ValueError(f"weights metadata needs '{key}'")
    payload = {name: np.ascontiguousarray(np.asarray(value)) for name, value in arrays.items()}
    if META_KEY in payload:
        raise ValueError(f"'{META_KEY}' is reserved")
    payload[META_KEY] = np.array(json.dumps(meta, sort_keys=True))
    write_atomically(path, lambda tmp: np.savez(tmp, **payload))


def load_weights(path, kind, supported_versions):
    """Return (arrays, meta). Clear DanceError for a missing file, a file that is not a
    weights file, another kind of model, or an architecture version we cannot run."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise DanceError(f"weights file not found: {path}")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except (OSError, ValueError, EOFError) as exc:
        raise DanceError(f"{path} is not a readable .npz weights file ({exc})") from None
    if META_KEY not in arrays:
        raise DanceError(f"{path} has no '{META_KEY}' metadata entry: export it with `python -m core export`")
    try:
        meta = json.loads(str(arrays.pop(META_KEY)))
    except json.JSONDecodeError as exc:
        raise DanceError(f"{path}: metadata is not valid JSON ({exc})") from None
    if meta.get("kind") != kind:
        raise DanceError(f"{path} holds '{meta.get('kind')}' weights, expected '{kind}' weights")
    version = meta.get("architecture_version")
    if version not in supported_versions:
        raise DanceError(
            f"{path} has architecture version {version}; this version of Music to Dance runs "
            f"{', '.join(str(v) for v in supported_versions)}. Re-export the weights or update the add-on."
        )
    return arrays, meta


def check_shapes(path, arrays, expected_shapes):
    """Compare the file's arrays with the shapes the architecture needs."""
    missing = sorted(set(expected_shapes) - set(arrays))
    if missing:
        raise DanceError(f"{path} is missing {len(missing)} arrays, e.g. '{missing[0]}': it does not match its metadata")
    for name, shape in expected_shapes.items():
        if tuple(arrays[name].shape) != tuple(shape):
            raise DanceError(
                f"{path}: array '{name}' has shape {tuple(arrays[name].shape)}, expected {tuple(shape)}"
            )
