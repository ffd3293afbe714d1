"""scripts/frames_sheet.py: which frames a contact sheet of a render shows, and where."""

import os
import subprocess
import sys

import numpy as np
from PIL import Image

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
import frames_sheet  # noqa: E402


def _frames(folder, count, size=(96, 54)):
    """Frames whose middle column is grey level 10 * frame number, the rest black."""
    folder.mkdir()
    for n in range(1, count + 1):
        a = np.zeros((size[1], size[0], 3), np.uint8)
        a[:, size[0] // 2 - 4: size[0] // 2 + 4] = 10 * n
        Image.fromarray(a).save(folder / f"frame_{n:04d}.png")


def test_the_sheet_shows_every_nth_frame_in_rows_cropped_to_the_middle(tmp_path):
    _frames(tmp_path / "frames", 20)
    sheet, picked = frames_sheet.build_sheet(str(tmp_path / "frames"), every=4, per_row=3, crop=20, tile_height=27)
    assert picked == [1, 5, 9, 13, 17]
    # tiles 10 px wide (a 20 x 54 crop at half size), 3 per row, 2 rows
    assert sheet.size == (30, 54)
    px = np.asarray(sheet)
    for i, n in enumerate(picked):
        x, y = (i % 3) * 10 + 5, (i // 3) * 27 + 20  # the middle of each tile, below the label
        assert abs(int(px[y, x, 1]) - 10 * n) <= 2, (n, px[y, x])
    assert (px[30:, 20:] == 255).all()  # the sixth place is left blank


def test_it_names_the_folder_when_there_is_nothing_to_show(tmp_path):
    (tmp_path / "empty").mkdir()
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "frames_sheet.py"), str(tmp_path / "empty"),
                        str(tmp_path / "out.png")], capture_output=True, text=True)
    assert r.returncode != 0
    assert "empty" in r.stderr and "frame_NNNN.png" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "out.png").exists()
