"""Virtual camera projection, fps resampling and the two normalisations."""

import numpy as np
import pytest

from core.data.camera import Camera, camera_rig, mirror_2d, project
from core.data.normalise import denormalise, normalise, to_body_units
from core.data.resample import output_length, resample
from core.errors import DanceError
from core.skeleton import JOINT_INDEX as J, MIRROR


def test_known_point_lands_where_the_pinhole_model_says():
    cam = Camera(yaw=0.0, elevation=0.0, distance=4.0, target=(0.0, 0.0, 1.0), focal=2.0)
    np.testing.assert_allclose(cam.position, [0, -4, 1])
    # 1 m to the right (+X) and 0.5 m up at the target's depth: focal * offset / depth
    pts = np.array([[[1.0, 0.0, 1.5], [0.0, 0.0, 1.0], [1.0, 4.0, 1.0]]])
    img = project(pts, cam)
    np.testing.assert_allclose(img[0, 0], [2.0 * 1.0 / 4.0, 2.0 * 0.5 / 4.0])
    np.testing.assert_allclose(img[0, 1], [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(img[0, 2], [2.0 / 8.0, 0.0], atol=1e-12)  # twice as deep, half as far out


def test_yaw_and_elevation_geometry():
    # camera on the dancer's left (+X side) looking towards -X: the dancer's front (-Y)
    # is on the viewer's left
    cam = Camera(yaw=np.pi / 2, distance=5.0, target=(0.0, 0.0, 0.0))
    np.testing.assert_allclose(cam.position, [5, 0, 0], atol=1e-12)
    img = project(np.array([[[0.0, -1.0, 0.0]]]), cam)
    np.testing.assert_allclose(img[0, 0], [-1.0, 0.0], atol=1e-12)
    # raised 30 degrees and looking down at the target: the target stays centred,
    # a point on the floor in front of the target appears below it
    cam = Camera(elevation=np.radians(30), distance=5.0, target=(0.0, 0.0, 1.0))
    np.testing.assert_allclose(cam.position, [0, -5 * np.cos(np.radians(30)), 1 + 2.5], atol=1e-12)
    img = project(np.array([[[0.0, 0.0, 1.0], [0.0, -1.0, 1.0]]]), cam)
    np.testing.assert_allclose(img[0, 0], [0, 0], atol=1e-12)
    assert img[0, 1, 1] < -0.1


def test_mirror_is_an_involution_and_swaps_labels():
    rng = np.random.default_rng(0)
    poses = rng.normal(size=(3, 25, 2))
    np.testing.assert_allclose(mirror_2d(mirror_2d(poses)), poses)
    m = mirror_2d(poses)
    np.testing.assert_allclose(m[:, J["LWrist"]], poses[:, J["RWrist"]] * [-1, 1])
    assert MIRROR[J["Nose"]] == J["Nose"]


def test_camera_too_close_is_a_clear_error():
    with pytest.raises(DanceError, match="larger camera distance"):
        project(np.array([[[0.0, -2.0, 1.0]]]), Camera(distance=1.5, target=(0, 0, 1)))


def test_camera_rig_is_seeded():
    a = camera_rig((0, 0), 0.3, (0, 90), np.random.default_rng(5))
    b = camera_rig((0, 0), 0.3, (0, 90), np.random.default_rng(5))
    assert a == b
    assert a[1].yaw == pytest.approx(0.3 + np.pi / 2)
    assert 4.0 <= a[0].distance <= 6.5


@pytest.mark.parametrize("use_scipy", [True, False])
@pytest.mark.parametrize("fps_in,fps_out", [(120, 24), (60, 24), (15, 24), (30, 24)])
def test_resample_keeps_slow_motion_and_times(fps_in, fps_out, use_scipy):
    t_in = np.arange(int(4 * fps_in)) / fps_in
    # a 1.5 Hz sway on a travelling root (linear trend), two channels
    x = np.stack([np.sin(2 * np.pi * 1.5 * t_in), 0.8 * t_in], axis=1)
    y = resample(x, fps_in, fps_out, use_scipy=use_scipy)
    assert len(y) == output_length(len(x), fps_in, fps_out)
    t_out = np.arange(len(y)) / fps_out
    assert t_out[-1] <= t_in[-1] + 1e-9
    expected = np.stack([np.sin(2 * np.pi * 1.5 * t_out), 0.8 * t_out], axis=1)
    inner = slice(3, -3)
    assert np.abs(y[inner] - expected[inner]).max() < 0.03
    assert np.abs(y - expected).max() < 0.08  # edges too (no droop to zero)


@pytest.mark.parametrize("use_scipy", [True, False])
def test_resample_removes_frequencies_above_the_new_nyquist(use_scipy):
    fps_in, fps_out = 120, 24
    t = np.arange(600) / fps_in
    fast = np.sin(2 * np.pi * 30.0 * t)  # 30 Hz: would alias to 6 Hz at 24 fps
    y = resample(fast, fps_in, fps_out, use_scipy=use_scipy)
    assert np.abs(y[5:-5]).max() < 0.1
    # a plain decimation keeps all of it
    assert np.abs(fast[::5]).max() > 0.5 or np.abs(fast[2::5]).max() > 0.5


def _poses(frames=20, seed=0):
    rng = np.random.default_rng(seed)
    base = rng.normal(size=(25, 2)) * 0.3
    base[J["Neck"]] = (0.0, 1.0)
    base[J["MidHip"]] = (0.0, 0.0)
    drift = np.cumsum(rng.normal(scale=0.05, size=(frames, 1, 2)), axis=0)
    return 300.0 + 150.0 * (base + drift + rng.normal(scale=0.02, size=(frames, 25, 2)))


@pytest.mark.parametrize("method", ["bbox", "root_window"])
def test_normalisations_invert_exactly(method):
    poses = np.stack([_poses(seed=s) for s in range(4)])  # (4 windows, 20, 25, 2)
    norm, params = normalise(poses, method)
    np.testing.assert_allclose(denormalise(norm, params, method), poses, rtol=0, atol=1e-9)
    one, one_params = normalise(poses[1], method)
    np.testing.assert_allclose(one, norm[1], atol=1e-12)
    np.testing.assert_allclose(denormalise(one, one_params, method), poses[1], atol=1e-9)


def test_bbox_normalisation_is_the_papers():
    poses = _poses()
    norm, _ = normalise(poses, "bbox")
    lo, hi = norm.min(axis=1), norm.max(axis=1)
    np.testing.assert_allclose(0.5 * (lo + hi), 0.5, atol=1e-12)  # box centred on 0.5
    np.testing.assert_allclose(np.linalg.norm(hi - lo, axis=-1), 1.0, atol=1e-12)  # unit diagonal
    # travel is erased: the box centre never moves
    assert np.ptp(norm[:, J["MidHip"]], axis=0).max() < np.ptp(poses[:, J["MidHip"]] / 150.0, axis=0).max()


def test_root_window_keeps_travel_and_is_body_units():
    poses = _poses()
    poses[:, :, 0] += np.linspace(0, 300, len(poses))[:, None]  # travels 2 torso lengths right
    norm, params = normalise(poses, "root_window")
    np.testing.assert_allclose(norm[0, J["MidHip"]], 0.0, atol=1e-12)
    torso = np.linalg.norm(norm[:, J["Neck"]] - norm[:, J["MidHip"]], axis=-1)
    assert np.median(torso) == pytest.approx(1.0)
    assert norm[-1, J["MidHip"], 0] > 1.5
    np.testing.assert_allclose(to_body_units(norm, "root_window"), norm)
    body = to_body_units(normalise(poses, "bbox")[0], "bbox")
    np.testing.assert_allclose(body[0, J["MidHip"]], 0.0, atol=1e-12)
    assert np.median(np.linalg.norm(body[:, J["Neck"]] - body[:, J["MidHip"]], axis=-1)) == pytest.approx(1.0)
    assert abs(body[-1, J["MidHip"], 0]) < 0.5  # bbox lost the travel


def test_normalise_rejects_bad_input():
    with pytest.raises(DanceError, match="unknown normalisation"):
        normalise(_poses(), "minmax")
    with pytest.raises(DanceError, match=r"\(\.\.\., frames, 25, 2\)"):
        normalise(np.zeros((10, 18, 2)), "bbox")
    with pytest.raises(DanceError, match="torso length 0"):
        normalise(np.zeros((10, 25, 2)), "root_window")
