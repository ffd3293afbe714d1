"""The main job: a song in, a video of the avatar dancing to it out. No Blender window.

    .venv/bin/python scripts/render_headless.py --audio SONG --out OUT.mp4 [options]
    blender -b -P scripts/render_headless.py -- --audio SONG --out OUT.mp4 [options]

It enables Music to Dance the way Blender does (a local extension repository; the user's
Blender configuration is not touched), loads the song, adds the built-in avatar and
generates the dance with the add-on's own operators, then adds a following camera, a
floor and a sun and renders an H.264 MP4 with the song as AAC audio. The MP4 only appears
under its name once it is complete.

For a render farm: `--blend SCENE.blend` alone sets the scene up and saves it (song
packed inside, output PNG frames) without rendering; each node then renders a chunk,
`blender -b SCENE.blend -s A -e B -a`, or this script with `--frames A-B --frames-dir DIR`
(the same scene, the same camera, only frames A..B as PNGs, no MP4)."""

import argparse
import os
import re
import shutil
import signal
import sys
import tempfile
import time

import numpy as np  # Blender ships numpy

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, REPO)

from core.errors import DanceError  # noqa: E402  (pure Python, no bpy)
from core.motion.generate import MAX_SEED, check_seed  # noqa: E402

EXTENSION_ID = "music_to_dance"
REPO_MODULE = "m2d_headless"
ADDON = f"bl_ext.{REPO_MODULE}.{EXTENSION_ID}"
ENGINE_NAMES = ("WORKBENCH", "EEVEE", "CYCLES")
DEFAULT_WEIGHTS = os.path.join(REPO, "assets", "weights", "generator.npz")
DEFAULT_CLASSIFIER = os.path.join(REPO, "assets", "weights", "classifier.npz")


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--audio", required=True, help="song: wav, flac, ogg or mp3")
    p.add_argument("--out", default=None, help="video to write (.mp4, H.264 + AAC)")
    p.add_argument("--seconds", type=float, default=None, help="render only this many seconds (default: to the end)")
    p.add_argument("--start", type=float, default=0.0, help="start this many seconds into the song (default 0)")
    p.add_argument("--resolution", default="960x540", help="WIDTHxHEIGHT in pixels, both even (default 960x540)")
    p.add_argument("--engine", default="WORKBENCH",
                   help="WORKBENCH (default: fast, flat shading), EEVEE (shadows; seconds a frame without a GPU) "
                        "or CYCLES (path traced, slowest)")
    p.add_argument("--seed", type=int, default=0,
                   help=f"random seed, 0 to {MAX_SEED} (others are refused): same seed and song, same dance (default 0)")
    p.add_argument("--style", default="auto", help="'auto' follows the music, or a style name of the model")
    p.add_argument("--fps", type=int, default=24, help="frames per second (default 24)")
    p.add_argument("--beat-sync", choices=("on", "off"), default="on",
                   help="time-warp the dance so its accents land on the music's beats (default on)")
    p.add_argument("--weights", default=DEFAULT_WEIGHTS, help="generator weights .npz (default assets/weights/generator.npz)")
    p.add_argument("--classifier", default="", help="style classifier .npz for --style auto (default assets/weights/classifier.npz)")
    p.add_argument("--frames-dir", default=None, help="also keep the rendered PNG frames in this folder")
    p.add_argument("--frames", default=None, metavar="A-B",
                   help="render only scene frames A to B (the song starts at frame 1) as PNGs into --frames-dir, "
                        "no MP4: one chunk of a render split over processes or machines")
    p.add_argument("--blend", default=None,
                   help="also save the scene as this .blend file, the song packed inside; alone (no --out, "
                        "no --frames) it only sets the scene up and saves it, to render later or on a farm")
    p.add_argument("--no-pack", action="store_true",
                   help="with --blend: refer to the song by its absolute path instead of packing it")
    return p.parse_args(argv)


def _writable_file(path, what, suffix):
    path = os.path.abspath(path)
    if not path.lower().endswith(suffix):
        raise DanceError(f"{what} {path} must end in {suffix}")
    folder = os.path.dirname(path)
    if not os.path.isdir(folder):
        raise DanceError(f"{what} {path}: the folder {folder} does not exist; create it or choose another path")
    if not os.access(folder, os.W_OK) or (os.path.exists(path) and not os.access(path, os.W_OK)):
        raise DanceError(f"{what} {path} cannot be written (no permission): choose another path")
    return path


def check_args(args):
    """Refuse bad input before Blender starts; normalises paths in place."""
    args.audio = os.path.abspath(args.audio)
    if not os.path.isfile(args.audio):
        raise DanceError(f"--audio {args.audio}: no such file; give a wav, flac, ogg or mp3 song")
    if not (args.out or args.frames or args.blend):
        raise DanceError("nothing to write: give --out OUT.mp4, --frames A-B with --frames-dir DIR, "
                         "or --blend SCENE.blend")
    if args.frames:
        match = re.fullmatch(r"\s*(\d+)\s*-\s*(\d+)\s*", args.frames)
        if not match or not 1 <= int(match.group(1)) <= int(match.group(2)):
            raise DanceError(f"--frames {args.frames}: write it as A-B, scene frames from A to B, 1 <= A <= B "
                             "(the song starts at frame 1), e.g. --frames 1-240")
        args.frame_range = (int(match.group(1)), int(match.group(2)))
        if not args.frames_dir:
            raise DanceError(f"--frames {args.frames} writes PNG frames: give --frames-dir DIR for them")
        if args.out:
            say(f"--frames {args.frames}: rendering PNG frames only; --out {args.out} is not written")
        args.out = None
    else:
        args.frame_range = None
    if args.out:
        args.out = _writable_file(args.out, "--out", ".mp4")
    if args.blend:
        args.blend = _writable_file(args.blend, "--blend", ".blend")
    elif args.no_pack:
        raise DanceError("--no-pack is about the song inside a saved scene: use it with --blend SCENE.blend")
    engine = args.engine.strip().upper()
    if engine not in ENGINE_NAMES:
        raise DanceError(f"--engine {args.engine}: unknown render engine; use one of {', '.join(ENGINE_NAMES)}")
    args.engine = engine
    if args.seconds is not None and not args.seconds > 0:
        raise DanceError(f"--seconds {args.seconds:g}: must be more than 0 (leave it out to render the whole song)")
    if not args.start >= 0:
        raise DanceError(f"--start {args.start:g}: must be 0 or more seconds")
    if not 1 <= args.fps <= 240:
        raise DanceError(f"--fps {args.fps}: use 1 to 240 frames per second")
    try:
        check_seed(args.seed)
    except DanceError as exc:
        raise DanceError(f"--seed: {exc}") from None
    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", args.resolution)
    if not match:
        raise DanceError(f"--resolution {args.resolution}: write it as WIDTHxHEIGHT, e.g. 1280x720")
    width, height = int(match.group(1)), int(match.group(2))
    if not (16 <= width <= 8192 and 16 <= height <= 8192) or width % 2 or height % 2:
        raise DanceError(f"--resolution {args.resolution}: width and height must be even numbers "
                         "from 16 to 8192 (H.264 needs even sizes)")
    args.size = (width, height)
    args.weights = os.path.abspath(args.weights)
    if not os.path.isfile(args.weights):
        raise DanceError(f"--weights {args.weights}: no such file; train and export a generator "
                         "(python -m core export RUN --out assets/weights/generator.npz) or pass --weights")
    args.classifier = os.path.abspath(args.classifier or DEFAULT_CLASSIFIER)
    if args.style.strip().lower() == "auto" and not os.path.isfile(args.classifier):
        raise DanceError(f"--style auto needs the music style classifier, and {args.classifier} does not exist: "
                         "pass --classifier FILE.npz (python -m core train classifier), or --style with one "
                         "of the model's styles")
    if args.frames_dir:
        args.frames_dir = os.path.abspath(args.frames_dir)
        try:
            os.makedirs(args.frames_dir, exist_ok=True)
        except OSError as exc:
            raise DanceError(f"--frames-dir {args.frames_dir}: cannot create it ({exc.strerror})") from None
        if not os.access(args.frames_dir, os.W_OK):
            raise DanceError(f"--frames-dir {args.frames_dir} cannot be written (no permission)")


class Progress:
    """'render  12/48 frames  3.1 s elapsed, about 9 s left' lines, at most one a second.
    The estimate leaves out the first frame, which also compiles shaders (EEVEE)."""

    def __init__(self, total, label, stream):
        self.total, self.label, self.stream = total, label, stream
        self.done, self.start, self.last, self.first = 0, time.perf_counter(), -1.0, None

    def step(self, *_):
        self.done += 1
        now = time.perf_counter()
        if self.done == 1:
            self.first = now
        if now - self.last < 1.0 and self.done not in (1, self.total):
            return
        self.last = now
        elapsed = now - self.start
        per_frame = (now - self.first) / (self.done - 1) if self.done > 1 else elapsed
        self.stream.write(f"{self.label} {self.done:5d}/{self.total} frames  {elapsed:6.1f} s elapsed, "
                          f"about {per_frame * (self.total - self.done):.0f} s left\n")
        self.stream.flush()

    def summary(self):
        """'48 frames in 5.1 s (first frame 1.2 s, then 9.10 frames/s)'."""
        first = self.first - self.start
        rest = time.perf_counter() - self.first
        rate = f", then {(self.done - 1) / rest:.2f} frames/s" if self.done > 1 and rest > 0 else ""
        return f"{self.done} frames in {time.perf_counter() - self.start:.1f} s (first frame {first:.1f} s{rate})"


class QuietStdout:
    """Send what Blender's C code prints to stdout ('Saved: ...', 'Time: ...' per frame) to
    /dev/null while rendering; `stream` still reaches the real terminal."""

    def __enter__(self):
        sys.stdout.flush()
        self._saved = os.dup(1)
        self.stream = os.fdopen(os.dup(self._saved), "w")
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.close(devnull)
        return self.stream

    def __exit__(self, *exc):
        sys.stdout.flush()
        self.stream.flush()
        os.dup2(self._saved, 1)
        os.close(self._saved)
        self.stream.close()
        return False


def say(message):
    print(message, flush=True)


def start_blender(tmp):
    """bpy with the extension enabled from a local extension repository in `tmp`."""
    if "bpy" not in sys.modules:  # bpy as a module: isolate the user config before it loads
        os.environ["HOME"] = os.path.join(tmp, "home")
        os.environ["BLENDER_USER_RESOURCES"] = os.path.join(tmp, "blender")
        os.makedirs(os.environ["HOME"], exist_ok=True)
    import bpy
    import addon_utils  # importable once bpy is

    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.context.preferences.use_preferences_save = False  # never write the user's preferences
    repo_dir = os.path.join(tmp, "extensions")
    os.makedirs(repo_dir, exist_ok=True)
    os.symlink(REPO, os.path.join(repo_dir, EXTENSION_ID))
    bpy.context.preferences.extensions.repos.new(
        name="Music to Dance (headless)", module=REPO_MODULE, custom_directory=repo_dir, source="USER")

    def fail(exc):
        raise DanceError(f"could not enable the Music to Dance extension from {REPO}: {exc}")

    addon_utils.enable(ADDON, default_set=True, handle_error=fail)
    return bpy


def _op(call, **kwargs):
    """Run an add-on operator; its error report becomes a DanceError."""
    try:
        result = call(**kwargs)
    except RuntimeError as exc:
        message = str(exc).strip()
        raise DanceError(message[len("Error: "):] if message.startswith("Error: ") else message) from None
    if "FINISHED" not in result:
        raise DanceError(f"{call.idname_py()} did not finish")


def build_scene(bpy, args):
    """Song, avatar, dance, then the render set-up. Returns (scene, music strip)."""
    import _render_scene as rs

    scene = bpy.context.scene
    prefs = bpy.context.preferences.addons[ADDON].preferences
    prefs.generator_weights, prefs.classifier_weights = args.weights, args.classifier
    rs.set_resolution(scene, *args.size, args.fps)
    scene.frame_start = 1
    _op(bpy.ops.dance.load_music, filepath=args.audio)
    editor = scene.sequence_editor
    strip = (editor.strips_all if hasattr(editor, "strips_all") else editor.sequences_all)[scene.dance.music_strip]
    song_end = scene.frame_end
    song_seconds = (song_end - strip.frame_start + 1) / args.fps
    _op(bpy.ops.dance.add_avatar)
    style = "AUTO" if args.style.strip().lower() == "auto" else args.style.strip()
    t0 = time.perf_counter()
    _op(bpy.ops.dance.generate, seed=args.seed, style=style, target="AVATAR", beat_sync=args.beat_sync == "on")
    rig = bpy.data.objects["Dancer"]
    info = rig.animation_data.action.get("music_to_dance", {})
    say(f"dance: {song_seconds:.1f} s song, seed {args.seed}, styles {info.get('styles', '?')}, "
        f"beat sync {args.beat_sync} ({time.perf_counter() - t0:.1f} s)")

    first = int(strip.frame_start + round(args.start * args.fps))
    if first > song_end:
        raise DanceError(f"--start {args.start:g}: the song is only {song_seconds:.1f} s long")
    last = song_end if args.seconds is None else min(song_end, first + max(1, round(args.seconds * args.fps)) - 1)
    if args.frame_range and not first <= args.frame_range[0] <= args.frame_range[1] <= last:
        raise DanceError(f"--frames {args.frames}: the scene has frames {first}-{last} "
                         f"({song_seconds:.1f} s song at {args.fps} fps, frame 1 = its start)")
    scene.frame_start, scene.frame_end = first, last

    body = next(c for c in rig.children if c.type == "MESH")
    rs.paint_avatar(body)
    try:
        rs.set_engine(scene, args.engine)
    except ValueError as exc:
        raise DanceError(f"--engine {args.engine}: {exc}; use WORKBENCH or EEVEE") from None
    points = rs.body_points(scene, body, range(first, last + 1))
    _, track = rs.add_camera(scene, points, first)
    travel = np.abs(points[..., :2] - points[:1, :, :2].mean(axis=1, keepdims=True)).max()
    rs.add_floor(scene, points[..., :2].reshape(-1, 2).mean(axis=0), track.distance * 4 + travel + 10.0)
    rs.add_light(scene)
    rs.add_world(scene)
    scene.frame_set(first)
    return scene, strip


def run(bpy, args, tmp):
    """Set the scene up, then render the movie or the --frames chunk, then save --blend."""
    started = time.perf_counter()
    scene, strip = build_scene(bpy, args)
    if args.frame_range:
        render_frames(bpy, scene, args)
    elif args.out:
        render_movie(bpy, scene, strip, args, tmp, started)
    if args.blend:
        save_blend(bpy, scene, strip, args)


def _render_pngs(bpy, scene, args, frames_dir, first, last):
    """PNG frames first..last of `scene` into `frames_dir`; returns (file paths, summary)."""
    import _render_scene as rs

    full_range = scene.frame_start, scene.frame_end
    os.makedirs(frames_dir, exist_ok=True)
    rs.png_output(scene, os.path.join(frames_dir, "frame_"))
    frame_files = [scene.render.frame_path(frame=f) for f in range(first, last + 1)]
    total = last - first + 1
    scene.frame_start, scene.frame_end = first, last
    try:
        with QuietStdout() as terminal:
            progress = Progress(total, "render", terminal)
            bpy.app.handlers.render_write.append(progress.step)
            try:
                result = bpy.ops.render.render(animation=True, scene=scene.name)
            finally:
                bpy.app.handlers.render_write.remove(progress.step)
    finally:
        scene.frame_start, scene.frame_end = full_range
    missing = [p for p in frame_files if not os.path.isfile(p)]
    if "FINISHED" not in result or missing:
        raise DanceError(f"rendering stopped: {len(missing)} of {total} frames were not written "
                         f"(engine {args.engine}); see Blender's messages above")
    return frame_files, progress.summary()


def render_frames(bpy, scene, args):
    """One chunk: frames A..B as PNGs, with the camera fitted to the whole scene, so
    chunks rendered anywhere join into the same video."""
    first, last = args.frame_range
    say(f"rendering frames {first}-{last} of {scene.frame_start}-{scene.frame_end} at "
        f"{args.size[0]}x{args.size[1]} with {args.engine}")
    _, rendered = _render_pngs(bpy, scene, args, args.frames_dir, first, last)
    say(f"render: {rendered}")
    say(f"frames: {args.frames_dir}/frame_{first:04d}.png to frame_{last:04d}.png")


def render_movie(bpy, scene, strip, args, tmp, started):
    import _render_scene as rs

    total = scene.frame_end - scene.frame_start + 1
    frames_dir = args.frames_dir or os.path.join(tmp, "frames")
    say(f"rendering {total} frames at {args.size[0]}x{args.size[1]} with {args.engine} "
        f"(song {args.start:g} s to {args.start + total / args.fps:.2f} s)")
    out_dir, out_name = os.path.split(args.out)
    partial = os.path.join(out_dir, f".{os.path.splitext(out_name)[0]}.rendering-{os.getpid()}.mp4")
    try:
        frame_files, rendered = _render_pngs(bpy, scene, args, frames_dir, scene.frame_start, scene.frame_end)
        with QuietStdout() as terminal:
            t0 = time.perf_counter()
            sound_path = bpy.path.abspath(strip.sound.filepath)
            try:
                rs.encode_movie(scene, frame_files, sound_path, strip.frame_start, partial)
            except (RuntimeError, ValueError) as exc:
                raise DanceError(f"encoding {args.out} failed: {exc}") from None
            terminal.write(f"encode  H.264 + AAC in {time.perf_counter() - t0:.1f} s\n")
        os.replace(partial, args.out)
    finally:
        if os.path.exists(partial):
            os.remove(partial)
    say(f"render: {rendered}")
    say(f"wrote {args.out}: {total} frames, {total / args.fps:.2f} s of video, "
        f"{time.perf_counter() - started:.1f} s in all")
    if args.frames_dir:
        say(f"frames: {frames_dir}/frame_####.png")


def save_blend(bpy, scene, strip, args):
    """The scene as an artist or a farm gets it: Render Animation writes the same MP4
    (when --out was rendered), else PNG frames (into --frames-dir, or frames/ beside the
    .blend). The song is packed into the file unless --no-pack (then its absolute path)."""
    import _render_scene as rs

    if args.out:
        rs.movie_output(scene, args.out)
    else:
        rs.png_output(scene, os.path.join(args.frames_dir, "frame_") if args.frames_dir else "//frames/frame_")
    sound = strip.sound
    if args.no_pack:
        sound.filepath = bpy.path.abspath(sound.filepath, library=sound.library)
    elif sound.packed_file is None:
        sound.pack()
    folder, name = os.path.split(args.blend)
    partial = os.path.join(folder, f".{os.path.splitext(name)[0]}.saving-{os.getpid()}.blend")
    try:
        # relative_remap off: saving under a temporary name must not rewrite the song's path
        bpy.ops.wm.save_as_mainfile(filepath=partial, copy=True, compress=True, relative_remap=False)
        os.replace(partial, args.blend)
    finally:
        if os.path.exists(partial):
            os.remove(partial)
    song = "packed inside" if sound.packed_file is not None else f"at {sound.filepath}"
    say(f"scene: {args.blend} (frames {scene.frame_start}-{scene.frame_end}, song {song}, "
        f"renders to {scene.render.filepath})")


def main(argv=None):
    if argv is None:
        argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    args = parse_args(argv)
    # a killed render (SIGTERM) still removes its partial movie and temporary folder
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    tmp = None
    try:
        check_args(args)
        tmp = tempfile.mkdtemp(prefix="m2d_render_")
        bpy = start_blender(tmp)
        run(bpy, args, tmp)
    except DanceError as exc:
        print(f"error: {exc}", file=sys.stderr, flush=True)
        return 2
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())  # under blender -b -P this is Blender's exit status too
