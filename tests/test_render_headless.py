"""The main job end to end: scripts/render_headless.py on the shipped demo song with real
bpy, read back with Blender's own movie and audio readers; and the bad inputs a user
can give it."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = os.path.join(REPO, "scripts", "render_headless.py")
SONG = os.path.join(REPO, "assets", "demo", "demo_song.ogg")
ENV = dict(os.environ, OMP_NUM_THREADS="1", OMP_WAIT_POLICY="PASSIVE", PYTHONPATH=REPO)
FPS, START, SECONDS, SIZE = 24, 11.0, 2.0, (96, 64)
FIRST = 1 + int(START * FPS)  # scene frame of the first rendered frame (the song starts at frame 1)

# Reads the results back in a separate Blender (keeps this process free of bpy state).
INSPECT = r"""
import json, os, sys, tempfile
os.environ["HOME"] = tempfile.mkdtemp()
import bpy, aud, numpy as np
movie, blend, song, start, frames = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4]), sys.argv[5]
clip = bpy.data.movieclips.load(movie)
out = {"frames": clip.frame_duration, "size": list(clip.size)}
sound = aud.Sound(movie)
rate = 16000
audio = np.asarray(sound.resample(rate, False).data()).mean(axis=1)
ref = np.asarray(aud.Sound(song).resample(rate, False).data()).mean(axis=1)
out["audio_seconds"] = len(audio) / rate
out["audio_rms"] = float(np.sqrt(np.mean(audio ** 2)))
# the movie's sound is the song from --start: compare 20 ms loudness envelopes
def env(x):
    n = len(x) // 320
    return np.sqrt((x[: n * 320].reshape(n, 320) ** 2).mean(axis=1))
a = env(audio)[5:-5]
lags = range(-5 * 50, 5 * 50 + 1, 5)  # the song 5 s either side of --start
scores = []
for lag in lags:
    i = int(start * 50) + lag + 5
    b = env(ref)[max(0, i): max(0, i) + len(a)]
    scores.append(np.corrcoef(a, b)[0, 1] if len(b) == len(a) and i >= 0 else -1.0)
out["best_lag_s"] = lags[int(np.argmax(scores))] / 50.0
out["best_corr"] = float(max(scores))
out["pngs"], previous, out["changes"], out["avatar_px"], out["avatar_on_border"] = [], None, [], [], []
for name in sorted(os.listdir(frames)):
    image = bpy.data.images.load(os.path.join(frames, name))
    w, h = image.size
    px = np.empty(w * h * 4, dtype=np.float32)
    image.pixels.foreach_get(px)
    px = px.reshape(h, w, 4)[..., :3]
    bpy.data.images.remove(image)
    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    avatar = (r - b > 0.2) & (r - g > 0.1)  # the orange body; floor and sky are grey
    out["pngs"].append([name, w, h])
    out["avatar_px"].append(int(avatar.sum()))
    out["avatar_on_border"].append(int(avatar[0].sum() + avatar[-1].sum() + avatar[:, 0].sum() + avatar[:, -1].sum()))
    if previous is not None:
        out["changes"].append(float(np.abs(px - previous).mean()))
    previous = px
bpy.ops.wm.open_mainfile(filepath=blend)
scene = bpy.context.scene
out["blend"] = {
    "range": [scene.frame_start, scene.frame_end],
    "output": bpy.path.abspath(scene.render.filepath),
    "format": scene.render.image_settings.file_format,
    "codec": scene.render.ffmpeg.codec, "audio": scene.render.ffmpeg.audio_codec,
    "camera_keyed": scene.camera is not None and scene.camera.animation_data is not None,
    "dancer_action": bpy.data.objects["Dancer"].animation_data.action.name,
    "sounds": [s.type for s in scene.sequence_editor.strips_all],
    "packed": [s.sound.packed_file is not None for s in scene.sequence_editor.strips_all],
}
print("RESULT " + json.dumps(out))
"""

# Opens a saved scene in a fresh Blender: its song, output and range.
OPEN_BLEND = r"""
import json, os, sys, tempfile
os.environ["HOME"] = tempfile.mkdtemp()
import bpy
bpy.ops.wm.open_mainfile(filepath=sys.argv[1])
scene = bpy.context.scene
sound = next(s for s in scene.sequence_editor.strips_all if s.type == "SOUND").sound
packed = sound.packed_file
print("RESULT " + json.dumps({
    "packed_bytes": None if packed is None else bytes(packed.data).hex(),
    "filepath": sound.filepath, "range": [scene.frame_start, scene.frame_end],
    "output": bpy.path.abspath(scene.render.filepath), "format": scene.render.image_settings.file_format}))
"""


def _run(args, timeout=240):
    return subprocess.run([sys.executable, SCRIPT, *args], cwd=REPO, env=ENV, capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    """The shipped generator: an untrained one makes poses no dancer takes (lifted, it lies on the
    floor in some frames), which says nothing about framing a dance."""
    shipped = os.path.join(REPO, "assets", "weights", "generator.npz")
    if os.path.isfile(shipped):
        return shipped
    path = str(tmp_path_factory.mktemp("weights") / "generator.npz")
    code = ("import sys; from core.train.export import random_generator_weights; "
            "random_generator_weights(sys.argv[1], seed=0, width=0.5)")
    subprocess.run([sys.executable, "-c", code, path], cwd=REPO, env=ENV, check=True, timeout=300)
    return path


@pytest.fixture(scope="module")
def rendered(weights, tmp_path_factory):
    folder = tmp_path_factory.mktemp("render")
    out, blend, frames = folder / "dance.mp4", folder / "dance.blend", folder / "frames"
    proc = _run(["--audio", SONG, "--out", str(out), "--start", str(START), "--seconds", str(SECONDS),
                 "--resolution", f"{SIZE[0]}x{SIZE[1]}", "--engine", "workbench", "--style", "salsa",
                 "--seed", "5", "--weights", weights, "--frames-dir", str(frames), "--blend", str(blend)])
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    inspect = subprocess.run([sys.executable, "-c", INSPECT, str(out), str(blend), SONG, str(START), str(frames)],
                             cwd=REPO, env=ENV, capture_output=True, text=True, timeout=120)
    line = next((l for l in inspect.stdout.splitlines() if l.startswith("RESULT ")), None)
    assert line, inspect.stdout[-2000:] + inspect.stderr[-2000:]
    return proc, folder, json.loads(line[len("RESULT "):])


def test_mp4_has_every_frame_and_the_song_from_start(rendered):
    proc, folder, info = rendered
    n = int(SECONDS * FPS)
    assert info["frames"] == n and info["size"] == list(SIZE)
    assert abs(info["audio_seconds"] - SECONDS) < 0.1  # an AAC stream as long as the video
    assert info["audio_rms"] > 0.01
    assert abs(info["best_lag_s"]) <= 0.1 and info["best_corr"] > 0.8  # in sync with the song at --start
    assert sorted(os.listdir(folder)) == ["dance.blend", "dance.mp4", "frames"]  # no partial files left
    assert f"{n}/{n} frames" in proc.stdout and "left" in proc.stdout  # progress on the terminal


def test_avatar_moves_and_stays_inside_the_frame(rendered):
    _, folder, info = rendered
    n = int(SECONDS * FPS)
    assert info["pngs"] == [[f"frame_{FIRST + i:04d}.png", *SIZE] for i in range(n)]
    assert np.mean(np.array(info["changes"]) > 1e-4) > 0.5  # most frames differ from the one before
    assert min(info["avatar_px"]) > 30, info["avatar_px"]  # the dancer is in view on every frame, not a speck
    assert max(info["avatar_on_border"]) == 0  # ... and never touches the image border


def test_blend_opens_as_the_render_scene(rendered):
    _, folder, info = rendered
    scene = info["blend"]
    assert scene["range"] == [FIRST, FIRST + int(SECONDS * FPS) - 1]
    assert scene["output"] == str(folder / "dance.mp4")
    assert (scene["format"], scene["codec"], scene["audio"]) == ("FFMPEG", "H264", "AAC")
    assert scene["camera_keyed"] and scene["dancer_action"] == "demo_song seed 5"
    assert scene["sounds"] == ["SOUND"]  # the song; the encode scene is gone
    assert scene["packed"] == [True]  # inside the file: a farm node needs no copy of the song


@pytest.mark.parametrize("change, setting", [
    ({"--audio": "missing_song.ogg"}, "--audio"),
    ({"--out": "no_such_folder/dance.mp4"}, "--out"),
    ({"--engine": "povray"}, "--engine"),
    ({"--seconds": "0"}, "--seconds"),
    ({"--resolution": "97x64"}, "--resolution"),
    ({"--seed": "-1"}, "--seed"),
    ({"--seed": "99999999999999999999999"}, "--seed"),
    ({"--style": "auto", "--classifier": "missing_classifier.npz"}, "--classifier"),
    ({"--frames": "14-10", "--frames-dir": "chunk"}, "--frames"),
    ({"--frames": "10-14"}, "--frames-dir"),
    ({"--no-pack": None}, "--no-pack"),
    ({"--out": None}, "nothing to write"),
])
def test_bad_input_one_line_nonzero_and_no_file(tmp_path, weights, change, setting):
    args = {"--audio": SONG, "--out": str(tmp_path / "dance.mp4"), "--seconds": "1", "--style": "salsa",
            "--engine": "WORKBENCH", "--resolution": "96x64", "--weights": weights}
    paths = ("--audio", "--out", "--classifier", "--frames-dir")
    args.update({k: str(tmp_path / v) if k in paths and v else v for k, v in change.items()})
    if change.get("--out", "") is None:
        del args["--out"]
    proc = _run([x for kv in args.items() for x in kv if x is not None], timeout=60)
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and setting in lines[0], proc.stderr
    assert os.listdir(tmp_path) == []


def _open_blend(path):
    proc = subprocess.run([sys.executable, "-c", OPEN_BLEND, str(path)], cwd=REPO, env=ENV, capture_output=True,
                          text=True, timeout=120)
    line = next((l for l in proc.stdout.splitlines() if l.startswith("RESULT ")), None)
    assert line, proc.stdout[-2000:] + proc.stderr[-2000:]
    return json.loads(line[len("RESULT "):])


def test_a_chunk_of_frames_is_the_same_pngs_and_the_blend_carries_the_song(rendered, weights, tmp_path):
    _, folder, _ = rendered
    song = tmp_path / "song.ogg"
    song.write_bytes(open(SONG, "rb").read())
    chunk, blend, out = tmp_path / "chunk", tmp_path / "scene.blend", tmp_path / "dance.mp4"
    first = FIRST + 10
    proc = _run(["--audio", str(song), "--out", str(out), "--start", str(START), "--seconds", str(SECONDS),
                 "--resolution", f"{SIZE[0]}x{SIZE[1]}", "--engine", "workbench", "--style", "salsa",
                 "--seed", "5", "--weights", weights, "--frames", f"{first}-{first + 4}", "--frames-dir", str(chunk),
                 "--blend", str(blend)])
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    names = [f"frame_{first + i:04d}.png" for i in range(5)]
    assert sorted(os.listdir(chunk)) == names  # exactly the five frames asked for
    assert not out.exists() and "is not written" in proc.stdout  # no MP4 from a chunk
    for name in names:  # the chunk's camera is the whole render's: the same pixels
        assert (chunk / name).read_bytes() == (folder / "frames" / name).read_bytes(), name
    song.unlink()  # a farm node without the song
    saved = _open_blend(blend)
    assert bytes.fromhex(saved["packed_bytes"]) == open(SONG, "rb").read()
    assert saved["range"] == [FIRST, FIRST + int(SECONDS * FPS) - 1]  # the whole scene, not the chunk
    assert saved["format"] == "PNG" and saved["output"] == str(chunk / "frame_")


def test_blend_alone_sets_up_without_rendering_and_no_pack_keeps_an_absolute_path(weights, tmp_path):
    blend = tmp_path / "scene.blend"
    proc = _run(["--audio", SONG, "--blend", str(blend), "--no-pack", "--seconds", "1", "--style", "pop",
                 "--resolution", f"{SIZE[0]}x{SIZE[1]}", "--weights", weights])
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert sorted(os.listdir(tmp_path)) == ["scene.blend"]  # nothing rendered
    saved = _open_blend(blend)
    assert saved["packed_bytes"] is None and saved["filepath"] == SONG
    assert saved["range"] == [1, FPS] and saved["format"] == "PNG"
    assert saved["output"] == str(tmp_path / "frames" / "frame_")  # frames/ beside the .blend


def test_frames_outside_the_scene_are_refused_with_its_range(weights, tmp_path):
    proc = _run(["--audio", SONG, "--frames", "20-30", "--frames-dir", str(tmp_path / "chunk"), "--seconds", "1",
                 "--style", "salsa", "--resolution", f"{SIZE[0]}x{SIZE[1]}", "--weights", weights], timeout=120)
    assert proc.returncode == 2
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("error: --frames 20-30") and "frames 1-24" in last and "Traceback" not in proc.stderr
    assert os.listdir(tmp_path / "chunk") == []


def test_unreadable_song_is_refused_after_blender_starts(tmp_path, weights):
    bad = tmp_path / "noise.wav"
    bad.write_bytes(b"RIFF\x00\x00garbage" * 50)
    proc = _run(["--audio", str(bad), "--out", str(tmp_path / "dance.mp4"), "--style", "salsa",
                 "--weights", weights, "--engine", "WORKBENCH", "--resolution", "96x64"], timeout=120)
    assert proc.returncode == 2
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("error: ") and "noise.wav" in last and "Traceback" not in proc.stderr
    assert sorted(os.listdir(tmp_path)) == ["noise.wav"]


def test_camera_fit_keeps_a_travelling_body_inside_the_frame_and_tight():
    from scripts._framing import fit_camera, half_tangents, project

    rng = np.random.default_rng(0)
    n = 200
    t = np.arange(n) / 24.0
    centre = np.column_stack([1.5 * np.sin(t), 0.8 * t, np.zeros(n)])  # sways sideways, walks away
    body = rng.uniform([-0.3, -0.2, 0.0], [0.3, 0.2, 1.8], size=(n, 60, 3))
    body[:, 0, 2] = -0.2  # a foot through the floor: hidden, must not lower the framing
    points = centre[:, None, :] + body
    tan_x, tan_y = half_tangents(35.0, 36.0, 640, 360)
    track = fit_camera(points, tan_x, tan_y, fps=24, margin=0.1)
    visible = points.copy()
    visible[..., 2] = np.maximum(visible[..., 2], 0.0)
    uv = project(visible, track.locations, tan_x, tan_y)
    assert np.abs(uv).max() <= 0.9 + 1e-9  # inside the frame with the margin, every frame
    assert np.abs(uv).max() > 0.85  # and not framed needlessly far away
    assert np.ptp(track.locations[:, 1]) > 5  # it follows the dancer away from the camera
    assert np.abs(np.diff(track.locations[:, 0], 2)).max() < 0.01  # smoothly
