"""Shared setup for the bpy tests: the real bpy module with Music to Dance enabled the
way Blender enables an extension (a local extension repository + addon_utils), HOME
in a temporary folder so no user configuration leaks in, and seeded random generator
weights made by the project's export function."""

import os
import subprocess
import sys
import tempfile

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REPO_MODULE = "m2d_tests"
ADDON = f"bl_ext.{REPO_MODULE}.music_to_dance"
STYLES = ("ballet", "salsa", "pop")
_state = {}
_weights = {}


def _random_weights(path):
    code = ("import sys; from core.train.export import random_generator_weights; "
            f"random_generator_weights(sys.argv[1], style_names={STYLES!r}, seed=0, fps=24.0)")
    env = dict(os.environ, OMP_NUM_THREADS="1", OMP_WAIT_POLICY="PASSIVE", PYTHONPATH=REPO)
    subprocess.run([sys.executable, "-c", code, path], check=True, cwd=REPO, env=env, timeout=300)


def blender_ext_cli():
    """Blender's own extension command line (bl_pkg/cli/blender_ext.py) of the bpy
    module installed here, or None."""
    import importlib.util

    spec = importlib.util.find_spec("bpy")
    if spec is None:
        return None
    root = os.path.dirname(spec.origin)
    for version in sorted(os.listdir(root), reverse=True):
        path = os.path.join(root, version, "scripts", "addons_core", "bl_pkg", "cli", "blender_ext.py")
        if os.path.isfile(path):
            return path
    return None


def generator_weights():
    """Path of seeded random generator weights (styles STYLES), made once per process:
    exporting them imports torch, which is the slowest part of the set-up."""
    if "weights" not in _weights:
        path = os.path.join(tempfile.mkdtemp(prefix="m2d_weights_"), "generator.npz")
        _random_weights(path)
        _weights["weights"] = path
    return _weights["weights"]


def blender():
    """(bpy, state dict) with the extension enabled; set up once per process."""
    if _state:
        import bpy
        return bpy, _state
    root = tempfile.mkdtemp(prefix="m2d_bpy_")
    os.environ["HOME"] = os.path.join(root, "home")
    os.makedirs(os.environ["HOME"])
    weights = generator_weights()
    repo_dir = os.path.join(root, "extensions")
    os.makedirs(repo_dir)
    os.symlink(REPO, os.path.join(repo_dir, "music_to_dance"))

    import bpy  # first: addon_utils is importable only once bpy is
    import addon_utils  # noqa: I001

    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.context.preferences.extensions.repos.new(
        name="Music to Dance tests", module=REPO_MODULE, custom_directory=repo_dir, source="USER")
    addon_utils.enable(ADDON, default_set=True, handle_error=_raise)
    _state.update(root=root, weights=weights)
    return bpy, _state


def _raise(exc):
    raise exc


def fresh_scene(bpy, weights=None, fps=24):
    """An empty factory scene (factory startup file; read_factory_settings would also
    reset the preferences and so disable the extension), with the add-on's
    preferences pointing at `weights`."""
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    prefs = bpy.context.preferences.addons[ADDON].preferences
    prefs.generator_weights = weights if weights is not None else _state["weights"]
    prefs.classifier_weights = ""
    bpy.context.scene.render.fps = fps
    bpy.context.scene.render.fps_base = 1.0
    return bpy.context.scene


def write_song(path, seconds=6.0, rate=22050, seed=0):
    """A real wav: a pulsing chord with a beat, written with soundfile."""
    import soundfile

    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * rate)) / rate
    chord = sum(np.sin(2 * np.pi * f * t) for f in (220.0, 277.2, 329.6)) / 3
    beat = (np.sin(2 * np.pi * 2.0 * t) > 0.9).astype(np.float64) * rng.normal(0, 1, t.size)
    audio = 0.3 * chord * (0.6 + 0.4 * np.sin(2 * np.pi * 2.0 * t)) + 0.2 * beat
    soundfile.write(path, np.stack([audio, audio], 1).astype(np.float32), rate)
    return path
