"""The extension package: Blender's own validator accepts the manifest and the build
is a zip with the add-on and without tests or dev files."""

import os
import subprocess
import sys
import zipfile

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _blender_ext():
    bpy_spec = __import__("importlib.util").util.find_spec("bpy")
    if bpy_spec is None:
        pytest.skip("bpy is not installed")
    root = os.path.dirname(bpy_spec.origin)
    for version in sorted(os.listdir(root), reverse=True):
        path = os.path.join(root, version, "scripts", "addons_core", "bl_pkg", "cli", "blender_ext.py")
        if os.path.isfile(path):
            return path
    pytest.skip("Blender's extension CLI (bl_pkg/cli/blender_ext.py) not found")


def _run(*args):
    return subprocess.run([sys.executable, _blender_ext(), *args], capture_output=True, text=True, timeout=120)


def test_manifest_validates():
    out = _run("validate", REPO)
    assert out.returncode == 0, out.stdout + out.stderr
    with open(os.path.join(REPO, "blender_manifest.toml"), encoding="utf-8") as f:
        text = f.read()
    for line in ('id = "music_to_dance"', 'name = "Music to Dance"', 'schema_version = "1.0.0"',
                 'blender_version_min = "4.5.0"', '"SPDX:GPL-3.0-or-later"', "[permissions]"):
        assert line in text


def test_build_makes_an_installable_zip_without_dev_files(tmp_path):
    out = _run("build", "--source-dir", REPO, "--output-dir", str(tmp_path))
    assert out.returncode == 0, out.stdout + out.stderr
    (zip_path,) = tmp_path.glob("music_to_dance-*.zip")
    names = zipfile.ZipFile(zip_path).namelist()
    assert "blender_manifest.toml" in names and "__init__.py" in names
    assert "dance_addon/operators.py" in names and "core/lifting.py" in names
    assert "dance_addon/bone_maps/mixamo.json" in names
    for dev in ("tests/", "scripts/", ".venv/", "runs/", "pytest.ini", "requirements.txt"):
        assert not any(n.startswith(dev) for n in names), dev
    assert not any(n.endswith(".pyc") for n in names)
