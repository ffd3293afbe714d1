"""OpenPose JSON / .npy loading, gap filling, and the original dataset's layout."""

import json

import numpy as np
import pytest

from core.data.dataset import build_motion_windows, detect_source
from core.data.gapfill import fill_missing
from core.data.openpose import find_original_clips, load_npy_folder, load_openpose_folder
from core.errors import DanceError
from core.skeleton import JOINT_INDEX as J, PARENTS


def _pose(t, dx=0.0):
    """A plausible upright BODY_25 pose in pixels (y down), swaying with t."""
    p = np.zeros((25, 2))
    p[J["Neck"]] = (200, 100)
    p[J["MidHip"]] = (200, 200)
    for side, s in (("L", 1), ("R", -1)):
        p[J[side + "Shoulder"]] = (200 + 30 * s, 100)
        p[J[side + "Elbow"]] = (200 + 45 * s, 150 + 5 * np.sin(t))
        p[J[side + "Wrist"]] = (200 + 50 * s, 195 + 10 * np.sin(t))
        p[J[side + "Hip"]] = (200 + 15 * s, 200)
        p[J[side + "Knee"]] = (200 + 18 * s, 260)
        p[J[side + "Ankle"]] = (200 + 20 * s, 320)
        p[J[side + "BigToe"]] = (200 + 25 * s, 330)
        p[J[side + "SmallToe"]] = (200 + 30 * s, 330)
        p[J[side + "Heel"]] = (200 + 18 * s, 328)
        p[J[side + "Eye"]] = (200 + 6 * s, 60)
        p[J[side + "Ear"]] = (200 + 12 * s, 65)
    p[J["Nose"]] = (200, 65)
    p[:, 0] += dx + 10 * np.sin(0.5 * t)
    return p


def _write_json(folder, frames, missing=(), extra_person=False, empty_frames=()):
    folder.mkdir(parents=True, exist_ok=True)
    for t in range(frames):
        people = []
        if t not in empty_frames:
            kp = np.concatenate([_pose(t * 0.4), np.full((25, 1), 0.9)], axis=1)
            for frame, joint in missing:
                if frame == t:
                    kp[joint] = 0.0
            people.append({"person_id": [-1], "pose_keypoints_2d": kp.ravel().tolist()})
            if extra_person:  # a small, far bystander
                other = np.concatenate([_pose(0) * 0.3 + 500, np.full((25, 1), 0.5)], axis=1)
                people.insert(0, {"person_id": [-1], "pose_keypoints_2d": other.ravel().tolist()})
        (folder / f"clip_{t:012d}_keypoints.json").write_text(json.dumps({"version": 1.3, "people": people}))


def test_openpose_json_folder_loads_in_frame_order_with_y_up(tmp_path):
    _write_json(tmp_path / "json", 12, extra_person=True)
    kp = load_openpose_folder(tmp_path / "json")
    assert kp.shape == (12, 25, 3)
    np.testing.assert_allclose(kp[:, :, 2], 0.9)  # the dancer, not the bystander
    for t in (0, 7, 11):
        np.testing.assert_allclose(kp[t, :, 0], _pose(t * 0.4)[:, 0])
    assert kp[0, J["Nose"], 1] > kp[0, J["MidHip"], 1]  # y points up


def test_openpose_errors(tmp_path):
    (tmp_path / "none").mkdir()
    with pytest.raises(DanceError, match="no OpenPose .json files"):
        load_openpose_folder(tmp_path / "none")
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "0.json").write_text(json.dumps({"people": [{"pose_keypoints_2d": [1.0] * 54}]}))
    with pytest.raises(DanceError, match="54 keypoint numbers.*BODY_25"):
        load_openpose_folder(bad)


def test_npy_frames_mark_zero_joints_missing(tmp_path):
    folder = tmp_path / "data"
    folder.mkdir()
    for t in range(5):
        p = _pose(t)
        if t == 2:
            p[J["LWrist"]] = 0.0
        np.save(folder / f"{t}.npy", p)
    kp = load_npy_folder(folder)
    assert kp.shape == (5, 25, 3)
    assert kp[2, J["LWrist"], 2] == 0 and kp[1, J["LWrist"], 2] == 1
    np.testing.assert_allclose(kp[3, :, :2], _pose(3) * [1, -1])


def test_gapfill_uses_the_mirrored_sibling_then_follows_the_parent():
    poses = np.stack([_pose(t * 0.4) for t in range(10)])
    poses[:, :, 0] += np.arange(10)[:, None] * 4.0  # the body travels right
    kp = np.concatenate([poses, np.ones((10, 25, 1))], axis=-1)
    kp[3, J["LEar"], 2] = 0  # sibling REar is visible in frame 3
    kp[2:6, [J["LWrist"], J["RWrist"]], 2] = 0  # both wrists lost for 4 frames
    filled, was_missing = fill_missing(kp)
    assert was_missing.sum() == 9
    np.testing.assert_allclose(filled[3, J["LEar"]], poses[3, J["REar"]])
    # wrists: parent (elbow) position now + the elbow-to-wrist offset of the nearest good frame
    for t, near in ((2, 1), (3, 1), (4, 6), (5, 6)):
        for w, e in ((J["LWrist"], J["LElbow"]), (J["RWrist"], J["RElbow"])):
            np.testing.assert_allclose(filled[t, w], poses[t, e] + poses[near, w] - poses[near, e])
    untouched = ~was_missing
    np.testing.assert_allclose(filled[untouched], poses[untouched])


def test_gapfill_joint_never_seen_sits_on_its_parent_and_empty_frames_fail():
    kp = np.concatenate([np.stack([_pose(t) for t in range(4)]), np.ones((4, 25, 1))], axis=-1)
    kp[:, [J["LSmallToe"], J["RSmallToe"]], 2] = 0
    filled, _ = fill_missing(kp)
    p = PARENTS[J["LSmallToe"]]
    np.testing.assert_allclose(filled[:, J["LSmallToe"]], kp[:, p, :2])
    kp[1, :, 2] = 0
    with pytest.raises(DanceError, match="1 frames have no detected joint"):
        fill_missing(kp)


def test_original_dataset_layout_builds_windows(tmp_path):
    root = tmp_path / "dataset"
    _write_json(root / "ballet" / "b1" / "openpose" / "json", 40, missing=[(5, J["RAnkle"]), (6, J["Nose"])])
    _write_json(root / "ballet" / "b2" / "openpose" / "json", 40, empty_frames=range(18, 20))
    npy = root / "salsa" / "s1" / "data"
    npy.mkdir(parents=True)
    for t in range(40):
        np.save(npy / f"{t:05d}.npy", _pose(t * 0.7))
    assert detect_source(root) == "original"
    assert [c[:3] for c in find_original_clips(root)] == [("ballet", "b1", "json"), ("ballet", "b2", "json"),
                                                          ("salsa", "s1", "npy")]
    data = build_motion_windows(root, split="all", fps=24, window=32, stride=8, scarce_stride=8, val_fraction=0.0)
    assert data.style_names == ("ballet", "salsa")
    assert set(data.views.tolist()) == {-1} and not data.mirrored.any()  # no camera augmentation
    # b2 has 2 empty frames: its pieces (18 and 20 frames at 15 fps) are each shorter than 32 frames at 24 fps
    assert "ballet/b2" not in data.clips()
    assert any("ballet/b2" in n for n in data.info["notes"])
    assert np.isfinite(data.windows).all()
    # 40 frames at 15 fps -> 63 frames at 24 fps -> windows at 0, 8, 16, 24
    assert data.counts() == {"ballet": 4, "salsa": 4}
