"""BODY_25 mapping of a humanoid BVH rig, and the training-set builder on a tiny
synthetic BVH tree (written here, never the shared data)."""

import numpy as np
import pytest

from core.data.body25 import facing_yaw, to_body25
from core.data.bvh import load_bvh
from core.data.camera import Camera, project
from core.data.dataset import build_motion_windows, detect_source
from core.data.normalise import denormalise
from core.errors import DanceError
from core.skeleton import JOINT_INDEX as J

# name, parent, offset (cm, Y up, facing +Z, left = +X), rotation channels?
RIG = [
    ("Hips", None, (0, 95, 0)),
    ("LeftUpLeg", "Hips", (9, 0, 0)), ("LeftLeg", "LeftUpLeg", (0, -45, 0)),
    ("LeftFoot", "LeftLeg", (0, -42, 0)), ("LeftToeBase", "LeftFoot", (0, -6, 12)),
    ("RightUpLeg", "Hips", (-9, 0, 0)), ("RightLeg", "RightUpLeg", (0, -45, 0)),
    ("RightFoot", "RightLeg", (0, -42, 0)), ("RightToeBase", "RightFoot", (0, -6, 12)),
    ("Spine", "Hips", (0, 10, 0)), ("Neck", "Spine", (0, 40, 0)), ("Head", "Neck", (0, 10, 0)),
    ("LeftShoulder", "Spine", (4, 36, 0)), ("LeftArm", "LeftShoulder", (14, 0, 0)),
    ("LeftForeArm", "LeftArm", (28, 0, 0)), ("LeftHand", "LeftForeArm", (25, 0, 0)),
    ("RightShoulder", "Spine", (-4, 36, 0)), ("RightArm", "RightShoulder", (-14, 0, 0)),
    ("RightForeArm", "RightArm", (-28, 0, 0)), ("RightHand", "RightForeArm", (-25, 0, 0)),
]
END_SITES = {"LeftToeBase": (0, 0, 5), "RightToeBase": (0, 0, 5), "Head": (0, 15, 0),
             "LeftHand": (8, 0, 0), "RightHand": (-8, 0, 0)}


def write_bvh(path, frames, fps=30.0, motion=None):
    """A humanoid BVH; `motion(t) -> {joint: (z, x, y) degrees, 'root': (x, y, z) cm}`."""
    children = {}
    for name, parent, _ in RIG:
        children.setdefault(parent, []).append(name)
    offsets = {name: off for name, _, off in RIG}
    lines = ["HIERARCHY"]

    def emit(name, depth):
        pad = "  " * depth
        lines.append(f"{pad}{'ROOT' if depth == 0 else 'JOINT'} {name}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET {' '.join(str(v) for v in offsets[name])}")
        chans = "6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" if depth == 0 else \
            "3 Zrotation Xrotation Yrotation"
        lines.append(f"{pad}  CHANNELS {chans}")
        for child in children.get(name, []):
            emit(child, depth + 1)
        if name in END_SITES:
            lines.extend([f"{pad}  End Site", pad + "  {", f"{pad}    OFFSET {' '.join(map(str, END_SITES[name]))}",
                          pad + "  }"])
        lines.append(pad + "}")

    emit("Hips", 0)
    order = []

    def walk(name):
        order.append(name)
        for child in children.get(name, []):
            walk(child)

    walk("Hips")
    lines += ["MOTION", f"Frames: {frames}", f"Frame Time: {1.0 / fps:.8f}"]
    for t in range(frames):
        pose = motion(t / fps) if motion else {}
        row = list(pose.get("root", (0.0, 95.0, 0.0)))
        for name in order:
            row += list(pose.get(name, (0.0, 0.0, 0.0)))
        lines.append(" ".join(f"{v:.5f}" for v in row))
    path.write_text("\n".join(lines) + "\n")
    return path


def dance(speed=1.0, travel=30.0):
    def motion(t):
        w = 2 * np.pi * speed * t
        return {
            "root": (travel * np.sin(0.5 * w), 95.0 + 3.0 * np.sin(2 * w), 0.0),
            "LeftArm": (40 * np.sin(w), 0.0, 0.0), "RightArm": (-40 * np.sin(w), 0.0, 0.0),
            "LeftUpLeg": (0.0, 25 * np.sin(w), 0.0), "RightUpLeg": (0.0, -25 * np.sin(w), 0.0),
            "Hips": (0.0, 0.0, 20 * np.sin(0.3 * w)),
        }
    return motion


def test_body25_mapping_of_a_rest_pose(tmp_path):
    motion = load_bvh(write_bvh(tmp_path / "rest.bvh", 2))
    assert motion.up == "y" and motion.meta["scale"] == 0.01
    b = to_body25(motion)[0]
    assert b.shape == (25, 3)
    # Z up: head above hips above ankles; the rest pose faces -Y, its left is +X
    assert b[J["Nose"], 2] > b[J["Neck"], 2] > b[J["MidHip"], 2] > b[J["LKnee"], 2] > b[J["LAnkle"], 2]
    assert b[J["Nose"], 1] < b[J["Neck"], 1] - 0.05
    assert b[J["LShoulder"], 0] > 0.1 and b[J["RShoulder"], 0] < -0.1
    assert b[J["LEye"], 0] > b[J["Nose"], 0] > b[J["REye"], 0]
    np.testing.assert_allclose(b[J["LHip"]], [0.09, 0, 0.95], atol=1e-9)
    np.testing.assert_allclose(b[J["LKnee"]], [0.09, 0, 0.50], atol=1e-9)
    np.testing.assert_allclose(b[J["LShoulder"]], [0.18, 0, 1.41], atol=1e-9)
    np.testing.assert_allclose(b[J["LWrist"]], [0.71, 0, 1.41], atol=1e-9)
    np.testing.assert_allclose(b[J["Neck"]], 0.5 * (b[J["LShoulder"]] + b[J["RShoulder"]]))
    np.testing.assert_allclose(b[J["MidHip"]], [0, 0, 0.95], atol=1e-9)
    # feet: heel behind the ankle near the floor, toes in front on the floor, small toe outside
    for side, out in (("L", 1), ("R", -1)):
        ankle, heel = b[J[side + "Ankle"]], b[J[side + "Heel"]]
        big, small = b[J[side + "BigToe"]], b[J[side + "SmallToe"]]
        assert heel[1] > ankle[1] + 0.03 and heel[2] < 0.03
        assert big[1] < ankle[1] - 0.12 and abs(big[2]) < 0.03
        assert out * (small[0] - big[0]) > 0.03
    assert facing_yaw(b[None])[0] == pytest.approx(0.0, abs=1e-9)


def test_face_and_feet_follow_head_and_foot_rotation(tmp_path):
    def motion(t):
        return {"Head": (0.0, 0.0, 90.0), "LeftFoot": (0.0, 30.0, 0.0)}  # head turns to its left
    rest = to_body25(load_bvh(write_bvh(tmp_path / "a.bvh", 1)))[0]
    b = to_body25(load_bvh(write_bvh(tmp_path / "b.bvh", 1, motion=motion)))[0]
    # turned 90 deg to its left (+X), the nose points +X instead of -Y
    nose = b[J["Nose"]] - b[J["Neck"]]
    assert nose[0] > 0.08 and abs(nose[1]) < 0.02
    # the body joints did not move
    np.testing.assert_allclose(b[J["LWrist"]], rest[J["LWrist"]], atol=1e-9)
    # left foot pitched 30 deg toes-down (Rx 30 about the source's x): toes drop below the ankle
    assert b[J["LBigToe"], 2] < rest[J["LBigToe"], 2] - 0.04
    np.testing.assert_allclose(b[J["RBigToe"]], rest[J["RBigToe"]], atol=1e-9)


def test_unknown_rig_is_a_clear_error(tmp_path):
    path = tmp_path / "odd.bvh"
    text = write_bvh(path, 1).read_text().replace("LeftForeArm", "Bone07")
    path.write_text(text)
    with pytest.raises(DanceError, match="L_elbow"):
        to_body25(load_bvh(path))


def _tree(tmp_path):
    root = tmp_path / "mocap"
    for style, speed in (("ballet", 0.5), ("salsa", 1.5)):
        (root / style).mkdir(parents=True)
        for k in range(3):
            write_bvh(root / style / f"{style}{k}.bvh", 90 + 20 * k, fps=30.0, motion=dance(speed + 0.1 * k))
    return root


def test_dataset_builder_on_a_bvh_tree(tmp_path):
    root = _tree(tmp_path)
    assert detect_source(root) == "bvh"
    kw = dict(fps=24, window=16, stride=8, scarce_stride=4, yaws=(0.0, 90.0), seed=3)
    data = build_motion_windows(root, split="all", cache_dir=tmp_path / "cache", **kw)
    assert data.windows.shape[1:] == (16, 25, 2) and data.windows.dtype == np.float32
    assert data.style_names == ("ballet", "salsa")
    assert set(data.counts()) == {"ballet", "salsa"} and min(data.counts().values()) > 0
    assert data.styles.dtype == np.int64
    # 2 yaws x (plain, mirrored) views of each clip
    assert set(data.views.tolist()) == {0, 1} and set(data.mirrored.tolist()) == {False, True}
    # root_window: each window starts at its mid-hip, median torso length 1
    np.testing.assert_allclose(data.windows[:, 0, J["MidHip"]], 0.0, atol=1e-5)
    torso = np.linalg.norm(data.windows[:, :, J["Neck"]] - data.windows[:, :, J["MidHip"]], axis=-1)
    np.testing.assert_allclose(np.median(torso, axis=1), 1.0, atol=1e-4)
    # the travelling root survives normalisation: mid-hip x moves within windows
    assert np.abs(data.windows[:, -1, J["MidHip"], 0]).max() > 0.1
    # split: whole clips, one held out per style here, train + val = all
    train = build_motion_windows(root, split="train", cache_dir=tmp_path / "cache", **kw)
    val = build_motion_windows(root, split="val", cache_dir=tmp_path / "cache", **kw)
    assert len(train) + len(val) == len(data)
    assert not set(train.clips()) & set(val.clips())
    assert {c.split("/")[0] for c in val.clips()} == {"ballet", "salsa"}
    # cached and seeded: same arrays again, without the cache too
    again = build_motion_windows(root, split="all", **kw)
    np.testing.assert_array_equal(again.windows, data.windows)
    other = build_motion_windows(root, split="all", **dict(kw, seed=4))
    assert not np.array_equal(other.windows, data.windows)  # other camera jitter


def test_dataset_windows_invert_to_the_camera_images(tmp_path):
    root = _tree(tmp_path)
    for method in ("bbox", "root_window"):
        data = build_motion_windows(root, split="all", fps=30, window=16, stride=16, yaws=(0.0, 90.0), mirror=False,
                                    normalisation=method)
        images = denormalise(data.windows, data.params, method)
        for i in (0, len(data) - 1):
            clip_id, view, start = data.clip_ids[i], int(data.views[i]), int(data.starts[i])
            yaw, elevation, distance, *target = data.info["cameras"][clip_id][0][view]
            clip = to_body25(load_bvh(root / clip_id))  # 30 fps source: no resampling
            expected = project(clip[start:start + 16], Camera(yaw, elevation, distance, tuple(target)))
            np.testing.assert_allclose(images[i], expected, atol=1e-5)
        # yaw 0 looks at the dancer's front: head above hips, the dancer's left on the viewer's right
        front = np.nonzero((data.views == 0) & (data.starts == 0))[0][0]
        assert images[front][0, J["Nose"], 1] > images[front][0, J["MidHip"], 1]
        assert images[front][0, J["LHip"], 0] > images[front][0, J["RHip"], 0]


def test_dataset_errors(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(DanceError, match="matches none of the supported data layouts"):
        build_motion_windows(tmp_path / "empty")
    root = _tree(tmp_path)
    with pytest.raises(DanceError, match="style 'hiphop' is not in"):
        build_motion_windows(root, styles=["hiphop"], window=16)
    with pytest.raises(DanceError, match="unknown normalisation"):
        build_motion_windows(root, normalisation="zscore")


def test_project_mirror_swaps_sides():
    b = np.zeros((1, 25, 3))
    b[0, :, 2] = 1.0
    b[0, J["LWrist"]] = (0.5, 0.0, 1.2)
    plain = project(b, Camera(distance=5.0, target=(0, 0, 1)))
    mirrored = project(b, Camera(distance=5.0, target=(0, 0, 1), mirror=True))
    assert plain[0, J["LWrist"], 0] == pytest.approx(0.5)
    assert mirrored[0, J["RWrist"], 0] == pytest.approx(-0.5)
    assert mirrored[0, J["LWrist"], 0] == pytest.approx(0.0)
