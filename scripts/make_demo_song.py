"""Make the demo song assets/demo/demo_song.ogg: ~12 s of a Mozart string quartet played
by a small orchestra (ballet), then ~12 s of a salsa groove (salsa), with a 1 s crossfade,
so the style timeline changes partway. Our own arrangement and rendering, GPL-3.0-or-later (see
assets/demo/LICENSE.md).

    .venv/bin/python scripts/make_demo_song.py [--out assets/demo/demo_song.ogg]

Needs mma, fluidsynth and fluid-soundfont-gm (apt-get install mma fluidsynth
fluid-soundfont-gm) and music21 (pip install music21). Every MIDI render has a time limit.
Same command, same notes (the recipes below are fixed)."""

import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from core.errors import DanceError  # noqa: E402
from core.music import musicset  # noqa: E402

RATE = 44100
PART_SECONDS = 12.5
CROSSFADE = 1.0
SOUNDFONT = "fluidr3"

BALLET = {"style": "ballet", "group": "mozart/k458/movement1.mxl", "seed": 458, "clip_seconds": PART_SECONDS,
          "bpm": 132.0, "orchestration": 4, "transpose": 0, "vocal": False, "pad": False}
SALSA = {"style": "salsa", "group": "Salsa", "seed": 190, "clip_seconds": PART_SECONDS, "bpm": 190.0,
         "progression": 0, "transpose": 0, "vocal": False, "pad": True, "kit": True, "cowbell": True,
         "guiro": False}


def render_part(recipe, timeout):
    """Stereo float32 (n, 2) at RATE, PART_SECONDS long, starting at the first sound."""
    import soundfile

    with tempfile.TemporaryDirectory(prefix="demo_song_") as work:
        if recipe["style"] == "ballet":
            mid, skip = musicset.render_score(recipe, work)
        else:
            mid, skip = musicset.render_mma(recipe, work, timeout)
        wav = os.path.join(work, "part.wav")
        cmd = ["fluidsynth", "-ni", "-q", "-F", wav, "-r", str(RATE), "-g", "0.5",
               "-o", "synth.reverb.room-size=0.5", "-o", "synth.reverb.level=0.6",
               musicset.SOUNDFONTS[SOUNDFONT], mid]
        subprocess.run(cmd, capture_output=True, timeout=timeout, check=True)
        audio, rate = soundfile.read(wav, dtype="float32", always_2d=True)
    assert rate == RATE
    start = int(skip * RATE)
    loud = np.flatnonzero(np.abs(audio).max(axis=1) > 1e-3)
    start = max(start, int(loud[0])) if len(loud) else start
    part = audio[start:start + int(PART_SECONDS * RATE)]
    if len(part) < int(PART_SECONDS * RATE):
        raise DanceError(f"the {recipe['style']} part rendered only {len(part) / RATE:.1f} s")
    return part / max(1e-6, float(np.sqrt(np.mean(part ** 2))))  # equal loudness for both parts


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=os.path.join("assets", "demo", "demo_song.ogg"))
    parser.add_argument("--timeout", type=float, default=120.0, help="time limit per MIDI render, seconds")
    args = parser.parse_args(argv)
    import soundfile

    try:
        musicset.check_system([SOUNDFONT])
        ballet, salsa = render_part(BALLET, args.timeout), render_part(SALSA, args.timeout)
    except (DanceError, subprocess.SubprocessError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    fade = int(CROSSFADE * RATE)
    ramp = np.linspace(0.0, 1.0, fade, dtype=np.float32)[:, None]
    song = np.concatenate([ballet[:-fade], ballet[-fade:] * (1 - ramp) + salsa[:fade] * ramp, salsa[fade:]])
    song *= 0.9 / float(np.abs(song).max())
    tail = int(0.5 * RATE)
    song[-tail:] *= np.linspace(1.0, 0.0, tail, dtype=np.float32)[:, None]
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    soundfile.write(args.out, song, RATE, format="OGG", subtype="VORBIS", compression_level=0.8)
    switch = len(ballet) / RATE - CROSSFADE / 2
    print(f"wrote {args.out}: {len(song) / RATE:.1f} s, ballet 0-{switch:.1f} s, salsa {switch:.1f}-{len(song) / RATE:.1f} s, "
          f"{os.path.getsize(args.out) / 1024:.0f} KiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
