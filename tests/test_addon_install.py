"""The BUILT extension: Blender's `blender_ext.py build` makes the zip, Blender's
`extensions.package_install_files` installs it into an empty user configuration, and
the installed copy (not this checkout) loads music, adds the avatar and generates with
the weights shipped inside it, in a Python without torch, scipy or soundfile."""

import json
import os
import shutil
import subprocess
import sys
import zipfile

import pytest

from core.motion.runtime import KIND, SUPPORTED_VERSIONS
from core.weights import load_weights
from tests import addon_env

REPO = addon_env.REPO
# what a checkout may hold next to the extension that must never ship
_DEV_ONLY = {".venv45/lib/site.py": "x", "runs/gan/checkpoint.pt": "x", "data/cmu/05_01.amc": "x",
             "out/render.mp4": "x", ".pytest_cache/README.md": "x"}


def _copy_checkout(stage):
    """The checkout's files (tests, scripts and all) plus the dev-only clutter above,
    so the manifest's build excludes are what keeps them out of the zip."""
    top = {".git", ".venv", ".venv45", "runs", "out", "build", "data", ".pytest_cache"}  # only at the root

    def ignore(folder, names):
        at_root = os.path.samefile(folder, REPO)
        return [n for n in names if (at_root and n in top) or n == "__pycache__" or n.endswith(".pyc")]

    shutil.copytree(REPO, stage, ignore=ignore)
    for rel, text in _DEV_ONLY.items():
        os.makedirs(os.path.dirname(os.path.join(stage, rel)), exist_ok=True)
        with open(os.path.join(stage, rel), "w") as f:
            f.write(text)
    weights = os.path.join(stage, "assets", "weights", "generator.npz")
    if not os.path.isfile(weights):  # no trained weights in the checkout yet: ship random ones
        os.makedirs(os.path.dirname(weights), exist_ok=True)
        shutil.copy(addon_env.generator_weights(), weights)
    return load_weights(weights, KIND, SUPPORTED_VERSIONS)[1]["style_names"]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    cli = addon_env.blender_ext_cli()
    if cli is None:
        pytest.skip("bpy with Blender's extension CLI is not installed")
    root = tmp_path_factory.mktemp("install")
    stage, dist = root / "music_to_dance", root / "dist"
    dist.mkdir()
    styles = _copy_checkout(str(stage))
    out = subprocess.run([sys.executable, cli, "build", "--source-dir", str(stage), "--output-dir", str(dist)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    (zip_path,) = dist.glob("music_to_dance-*.zip")
    return root, stage, zip_path, styles


def test_zip_ships_the_runtime_and_no_dev_files(built):
    root, stage, zip_path, _ = built
    names = set(zipfile.ZipFile(zip_path).namelist())
    runtime = {os.path.relpath(os.path.join(d, f), stage).replace(os.sep, "/")
               for top in ("core", "dance_addon") for d, _, files in os.walk(stage / top)
               for f in files if f.endswith((".py", ".json"))}
    assert runtime - names == set()  # every core module and bone map
    assert {"__init__.py", "blender_manifest.toml", "LICENSE", "assets/weights/generator.npz"} <= names
    dev = [n for n in names if n.split("/")[0] in
           ("tests", "scripts", ".venv", ".venv45", "runs", "data", "out", ".git", ".pytest_cache")]
    assert dev == []
    assert not names & {"pytest.ini", "requirements.txt", ".gitignore"}
    assert not any(n.endswith((".pyc", ".pt", ".ckpt")) for n in names)


def test_installed_zip_generates_a_dance_without_torch_or_scipy(built):
    root, stage, zip_path, styles = built
    home = root / "home"
    home.mkdir()
    song = addon_env.write_song(str(root / "installed song.wav"), seconds=3.0, seed=2)
    report = root / "report.json"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(HOME=str(home), OMP_NUM_THREADS="1", OMP_WAIT_POLICY="PASSIVE")
    out = subprocess.run([sys.executable, os.path.join(REPO, "tests", "run_installed_addon.py"),
                          str(zip_path), song, styles[0], str(report)],
                         cwd=str(root), env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    r = json.loads(report.read_text())
    installed = os.path.realpath(os.path.join(r["user_extensions"], "music_to_dance"))
    assert r["install"] == ["FINISHED"] and r["enabled"]
    assert os.path.realpath(r["user_extensions"]).startswith(os.path.realpath(str(home)))
    assert r["project_modules"] and all(os.path.realpath(d).startswith(installed) for d in r["project_modules"])
    assert r["blocked_loaded"] == []
    assert r["load_music"] == r["add_avatar"] == r["generate"] == ["FINISHED"]
    assert r["action"] == "installed song seed 4"
    frames = r["scene_range"][1] - r["scene_range"][0] + 1
    assert frames == 72  # 3 s at 24 fps
    assert r["frame_range"] == r["scene_range"] and r["keys"] == [frames]
    assert r["fcurves"] >= 4 * 21 + 3
    a, b = r["forearm_tails"]
    assert max(abs(x - y) for x, y in zip(a, b)) > 1e-3  # the installed copy really animates
