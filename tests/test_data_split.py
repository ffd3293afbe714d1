"""Which whole clips the GAN holds out: the matched rule picks trials that move like the
rest of their style (not the stillest or the fastest), on a tiny synthetic BVH tree."""

import numpy as np
import pytest

from core.data.dataset import _matched_split, _split_groups, build_motion_windows
from core.errors import DanceError

from test_data_humanoid import dance, write_bvh

SPEEDS = {"still": 0.15, "steady": 1.0, "brisk": 1.2, "wild": 3.5}  # cycles per second


def test_matched_split_holds_out_the_typical_groups_within_the_share():
    rng = np.random.default_rng(0)
    typical = {f"t{k}": list(rng.normal(0.05, 0.004, 6)) for k in range(6)}
    speeds = {"ballet": {**typical, "still": [0.004] * 6, "fast": [0.15] * 6}}
    frames = {"ballet": {g: 600 for g in speeds["ballet"]}}  # 8 groups: 15 % is one group or two
    val = _matched_split(frames, speeds, 0.15)
    held = sorted(g for g, v in val.items() if v)
    assert held and not {"still", "fast"} & set(held)
    assert 0.75 * 0.15 * 4800 <= 600 * len(held) <= 1.5 * 0.15 * 4800
    assert val == _matched_split(frames, speeds, 0.15)  # no seed: the data decides
    # a two-group style keeps one on each side; no held-out share keeps all
    two = _matched_split({"pop": {"a": 100, "b": 900}}, {"pop": {"a": [0.02], "b": [0.03] * 9}}, 0.15)
    assert sorted(two.values()) == [False, True]
    assert not any(_matched_split(frames, speeds, 0.0).values())


def test_matched_split_on_many_groups_is_greedy_and_still_typical():
    speeds = {f"g{k:02d}": [0.02 + 0.001 * k] * 3 for k in range(20)}
    speeds["frozen"] = [0.0005] * 3
    frames = {g: 300 for g in speeds}
    val = _matched_split({"salsa": frames}, {"salsa": speeds}, 0.15)
    held = [g for g, v in val.items() if v]
    assert "frozen" not in held and 3 <= len(held) <= 4


def _tree(root):
    for style, scale in (("ballet", 1.0), ("salsa", 1.6)):
        (root / style).mkdir(parents=True)
        for name, speed in SPEEDS.items():
            write_bvh(root / style / f"{name}.bvh", 80, fps=24.0, motion=dance(scale * speed, travel=5.0))
    return root


def test_trainer_split_holds_out_a_clip_that_moves_like_the_rest(tmp_path):
    root = _tree(tmp_path / "mocap")
    kw = dict(fps=24, window=16, stride=8, scarce_stride=8, yaws=(0.0,), mirror=False, val_fraction=0.25)
    matched = build_motion_windows(root, split="val", **kw)
    assert matched.info["settings"]["split_rule"] == "matched"
    held = {c.split("/")[1].split(".")[0] for c in matched.clips()}
    assert len(matched.clips()) == 2 and held <= {"steady", "brisk"}  # one clip per style, never an extreme
    train = build_motion_windows(root, split="train", **kw)
    assert not set(train.clips()) & set(matched.clips()) and len(train.clips()) == 6
    # the random rule is still there (runs trained before the matched rule resume on it)
    random_val = build_motion_windows(root, split="val", split_rule="random", **kw)
    frames = {s: {f"{s}/{n}.bvh": 80 for n in SPEEDS} for s in ("ballet", "salsa")}
    expected = sorted(g for g, v in _split_groups(frames, 0.25, 0).items() if v)
    assert random_val.clips() == expected
    with pytest.raises(DanceError, match="unknown split rule 'speedy'"):
        build_motion_windows(root, split_rule="speedy", **kw)
