#!/usr/bin/env bash
# Blender 4.5 LTS check: build .venv45 from scratch (bpy 4.5.x instead of 5.0, the rest as
# in requirements.txt) and run the add-on tests in it.
#
#   scripts/test_blender45.sh            # rebuild .venv45, then test
#   KEEP_VENV=1 scripts/test_blender45.sh  # reuse an existing .venv45
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3.11}
BPY45=${BPY45:-4.5.17}  # newest 4.5 LTS wheel for Python 3.11 on PyPI
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=PASSIVE

if [[ "${KEEP_VENV:-0}" != 1 || ! -x .venv45/bin/python ]]; then
  rm -rf .venv45
  "$PYTHON" -m venv .venv45
  .venv45/bin/python -m pip install --quiet --upgrade pip
  # every pin of requirements.txt except bpy, which is replaced by the 4.5 release
  grep -v '^bpy==' requirements.txt > .venv45/requirements45.txt
  echo "bpy==$BPY45" >> .venv45/requirements45.txt
  .venv45/bin/python -m pip install --quiet -r .venv45/requirements45.txt
fi
.venv45/bin/python -c "import bpy; print('Blender', bpy.app.version_string)"
exec .venv45/bin/python -m pytest -q tests/test_addon_extension.py tests/test_addon_generate.py \
  tests/test_addon_rigs.py tests/test_addon_install.py tests/test_addon_modal.py tests/test_addon_workflow.py \
  tests/test_addon_avatar.py tests/test_render_headless.py tests/lift/test_lifting.py "$@"
