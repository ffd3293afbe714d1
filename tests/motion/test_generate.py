import numpy as np
import pytest

from core.errors import DanceError
from core.motion.generate import generate_dance
from core.motion.runtime import SUPPORTED_VERSIONS, GeneratorRuntime
from core.music.timeline import Segment, single_style
from core.train.export import random_generator_weights


@pytest.fixture(scope="module")
def runtime(tmp_path_factory):
    path = random_generator_weights(tmp_path_factory.mktemp("w") / "g.npz", seed=4)
    return GeneratorRuntime.load(path)


@pytest.mark.parametrize("duration,fps", [(0.5, 24), (2.7, 24), (5.0, 30), (3.3, 60)])
def test_any_duration_and_fps(runtime, duration, fps):
    dance = generate_dance(runtime, duration, seed=1, segments=single_style(duration, "pop"), fps=fps)
    assert dance.poses.shape == (round(duration * fps), 25, 2)
    assert dance.styles.shape == (len(dance.poses),)
    assert np.isfinite(dance.poses).all()


def test_same_seed_same_dance_different_seed_different_dance(runtime):
    seg = single_style(6.0, "salsa")
    a = generate_dance(runtime, 6.0, 5, seg)
    b = generate_dance(runtime, 6.0, 5, seg)
    c = generate_dance(runtime, 6.0, 6, seg)
    assert np.array_equal(a.poses, b.poses)
    assert np.abs(a.poses - c.poses).mean() > 1e-3


def test_style_timeline_reaches_the_frames(runtime):
    segs = [Segment(0.0, 4.0, "ballet"), Segment(4.0, 8.0, "pop")]
    dance = generate_dance(runtime, 8.0, 0, segs)
    assert (dance.styles[:96] == 0).all() and (dance.styles[96:] == 2).all()
    ballet_only = generate_dance(runtime, 8.0, 0, single_style(8.0, "ballet"))
    first = np.abs(dance.poses[:80] - ballet_only.poses[:80]).max()
    second = np.abs(dance.poses[110:] - ballet_only.poses[110:]).max()
    assert second > 10 * max(first, 1e-6)


def test_too_short(runtime):
    with pytest.raises(DanceError, match="at least 0.5 s"):
        generate_dance(runtime, 0.2, 0, single_style(0.2, "pop"))


def test_bbox_trained_weights_are_mapped_back_to_body_units(tmp_path):
    from core.weights import load_weights, save_weights

    path = random_generator_weights(tmp_path / "g.npz", seed=4, width=0.5)
    arrays, meta = load_weights(path, "generator", SUPPORTED_VERSIONS)
    meta["normalisation"] = {"method": "bbox"}
    save_weights(tmp_path / "bbox.npz", arrays, meta)
    rt = GeneratorRuntime.load(tmp_path / "bbox.npz")
    dance = generate_dance(rt, 2.0, 0, single_style(2.0, "ballet"), smooth=False)
    np.testing.assert_allclose(dance.poses[0, 8], 0.0, atol=1e-5)  # first mid-hip at the origin
    torso = np.linalg.norm(dance.poses[:, 1] - dance.poses[:, 8], axis=-1)
    assert abs(np.median(torso) - 1.0) < 0.05  # one unit = the median torso length
