"""A contact sheet of rendered frames: every Nth frame, cropped around the middle, in rows.

    .venv/bin/python scripts/frames_sheet.py FRAMES_DIR OUT.png [--every 16] [--per-row 12]
        [--crop 381] [--tile-height 255] [--first 1] [--last N]

FRAMES_DIR holds `frame_0001.png`... as `render_headless.py --frames-dir` writes them (the
following camera keeps the dancer in the middle). Each tile is a centred crop CROP pixels
wide, the frame's full height, scaled to TILE_HEIGHT, with its frame number in the corner.
`assets/models/generator_demo.png` is this on the demo song's render."""

import argparse
import os
import re
import sys

from PIL import Image, ImageDraw

FRAME_NAME = re.compile(r"frame_(\d+)\.png$")


def frame_files(folder):
    """{frame number: path} of the frame PNGs in folder."""
    found = {}
    for name in os.listdir(folder):
        m = FRAME_NAME.match(name)
        if m:
            found[int(m.group(1))] = os.path.join(folder, name)
    return found


def tile(path, number, crop, tile_height):
    with Image.open(path) as im:
        im = im.convert("RGB")
        w, h = im.size
        width = min(crop, w)
        left = (w - width) // 2
        im = im.crop((left, 0, left + width, h))
        im = im.resize((max(1, round(width * tile_height / h)), tile_height), Image.LANCZOS)
    ImageDraw.Draw(im).text((4, 2), str(number), fill=(220, 0, 0))
    return im


def build_sheet(folder, every, per_row, crop, tile_height, first=1, last=None):
    frames = frame_files(folder)
    if not frames:
        raise SystemExit(f"error: no frame_NNNN.png in {folder}: render with render_headless.py --frames-dir")
    last = max(frames) if last is None else last
    picked = [n for n in range(first, last + 1, every) if n in frames]
    if not picked:
        raise SystemExit(f"error: no frames {first}-{last} every {every} in {folder}")
    tiles = [tile(frames[n], n, crop, tile_height) for n in picked]
    tw = tiles[0].size[0]
    rows = (len(tiles) + per_row - 1) // per_row
    sheet = Image.new("RGB", (tw * min(per_row, len(tiles)), tile_height * rows), (255, 255, 255))
    for i, t in enumerate(tiles):
        sheet.paste(t, ((i % per_row) * tw, (i // per_row) * tile_height))
    return sheet, picked


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("frames_dir")
    ap.add_argument("out")
    ap.add_argument("--every", type=int, default=16)
    ap.add_argument("--per-row", type=int, default=12)
    ap.add_argument("--crop", type=int, default=381, help="width in pixels of the centred crop (default 381)")
    ap.add_argument("--tile-height", type=int, default=255)
    ap.add_argument("--first", type=int, default=1)
    ap.add_argument("--last", type=int, default=None)
    args = ap.parse_args(argv)
    if not os.path.isdir(args.frames_dir):
        raise SystemExit(f"error: {args.frames_dir} is not a folder of rendered frames")
    if min(args.every, args.per_row, args.crop, args.tile_height) < 1:
        raise SystemExit("error: --every, --per-row, --crop and --tile-height must be at least 1")
    sheet, picked = build_sheet(args.frames_dir, args.every, args.per_row, args.crop, args.tile_height,
                                args.first, args.last)
    sheet.save(args.out)
    print(f"wrote {args.out}: {len(picked)} frames ({picked[0]}-{picked[-1]} every {args.every})")


if __name__ == "__main__":
    sys.exit(main())
