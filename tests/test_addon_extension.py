"""The extension package: Blender's own validator accepts the manifest and the build
is a zip with the add-on and without tests or dev files."""

import os
import subprocess
import sys
import zipfile

import pytest

from tests import addon_env

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _blender_ext():
    path = addon_env.blender_ext_cli()
    if path is None:
        pytest.skip("bpy with Blender's extension CLI (bl_pkg/cli/blender_ext.py) is not installed")
    return path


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
    assert "dance_addon/operators.py" in names and "core/lift/lifting.py" in names
    assert "dance_addon/bone_maps/mixamo.json" in names
    for dev in ("tests/", "scripts/", ".venv", "runs/", "data/", ".git", "pytest.ini", "requirements.txt"):
        assert not any(n.startswith(dev) for n in names), dev
    assert not any(n.endswith(".pyc") for n in names)
