"""ASF/AMC and BVH parsing: tiny files written here, joint positions after forward
kinematics checked against hand-computed values."""

import os

import numpy as np
import pytest

from core.data.asf_amc import load_asf_amc, parse_asf
from core.data.bvh import load_bvh
from core.errors import DanceError

UNIT = 0.0254 / 0.45  # metres per ASF unit with `length 0.45`

ASF = """# tiny test skeleton
:version 1.10
:name TEST
:units
  mass 1.0
  length 0.45
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name thigh
     direction 0 -1 0
     length 10
     axis 0 0 0 XYZ
    dof rx ry rz
  end
  begin
     id 2
     name shin
     direction 0 -1 0
     length 5
     axis 0 0 0 XYZ
    dof rx
  end
  begin
     id 3
     name arm
     direction 1 0 0
     length 4
     axis 0 0 90 XYZ
    dof rx
  end
:hierarchy
  begin
    root thigh arm
    thigh shin
  end
"""


def _amc(frames):
    lines = [":FULLY-SPECIFIED", ":DEGREES"]
    for i, (root, thigh, shin, arm) in enumerate(frames, 1):
        lines += [str(i), "root " + " ".join(map(str, root)), "thigh " + " ".join(map(str, thigh)),
                  "shin " + str(shin), "arm " + str(arm)]
    return "\n".join(lines) + "\n"


@pytest.fixture
def asf_amc(tmp_path):
    asf = tmp_path / "01.asf"
    asf.write_text(ASF)
    amc = tmp_path / "01_01.amc"
    amc.write_text(_amc([
        ((0, 0, 0, 0, 0, 0), (0, 0, 0), 0, 0),           # rest
        ((1, 2, 3, 0, 0, 0), (90, 0, 0), 0, 0),           # translate, thigh forward-up
        ((0, 0, 0, 0, 0, 0), (90, 90, 0), 90, 0),         # dof order: x first, then y
        ((0, 0, 0, 0, 0, 0), (0, 0, 0), 0, 90),           # local x of the arm is world y
        ((0, 0, 0, 0, 90, 0), (0, 0, 0), 0, 0),           # root yaw
    ]))
    return asf, amc


def _at(motion, frame, name):
    return motion.positions[frame, motion.index(name)] / UNIT


def test_asf_units_and_hierarchy(asf_amc):
    skel = parse_asf(asf_amc[0])
    assert skel.length_unit == 0.45
    assert skel.parent == {"thigh": "root", "arm": "root", "shin": "thigh"}
    assert skel.bones["thigh"].dofs == ["rx", "ry", "rz"]
    assert skel.metres_per_unit == pytest.approx(UNIT)


def test_amc_forward_kinematics_known_positions(asf_amc):
    motion = load_asf_amc(*asf_amc, fps=120)
    assert motion.positions.shape == (5, 4, 3)
    assert motion.fps == 120
    # rest: thigh tip 10 units down, shin tip 15 down, arm tip 4 along +x
    np.testing.assert_allclose(_at(motion, 0, "thigh"), [0, -10, 0], atol=1e-9)
    np.testing.assert_allclose(_at(motion, 0, "shin"), [0, -15, 0], atol=1e-9)
    np.testing.assert_allclose(_at(motion, 0, "arm"), [4, 0, 0], atol=1e-9)
    # root translation is in the same units; thigh rx 90 turns (0,-1,0) into (0,0,-1)
    np.testing.assert_allclose(_at(motion, 1, "root"), [1, 2, 3], atol=1e-9)
    np.testing.assert_allclose(_at(motion, 1, "thigh"), [1, 2, 3 - 10], atol=1e-9)
    np.testing.assert_allclose(_at(motion, 1, "shin"), [1, 2, 3 - 15], atol=1e-9)
    # rx 90 then ry 90: (0,-1,0) -> (0,0,-1) -> (-1,0,0); the shin adds its own rx 90
    np.testing.assert_allclose(_at(motion, 2, "thigh"), [-10, 0, 0], atol=1e-9)
    np.testing.assert_allclose(_at(motion, 2, "shin"), [-10, 5, 0], atol=1e-9)
    # arm axis (0 0 90): its local x is world y, so rx 90 is a turn about world y
    np.testing.assert_allclose(_at(motion, 3, "arm"), [0, 0, -4], atol=1e-9)
    # root ry 90 turns the whole body; the arm's +x goes to -z
    np.testing.assert_allclose(_at(motion, 4, "arm"), [0, 0, -4], atol=1e-9)
    np.testing.assert_allclose(_at(motion, 4, "shin"), [0, -15, 0], atol=1e-9)


def test_amc_with_wrong_skeleton_is_a_clear_error(tmp_path, asf_amc):
    bad = tmp_path / "bad.amc"
    bad.write_text(":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\nthigh 0 0\n")
    with pytest.raises(DanceError, match="thigh.*2 values.*3 dofs"):
        load_asf_amc(asf_amc[0], bad, fps=120)
    with pytest.raises(DanceError, match="frame rate"):
        load_asf_amc(*asf_amc, fps=0)
    with pytest.raises(DanceError, match="cannot read ASF"):
        load_asf_amc(tmp_path / "missing.asf", asf_amc[1], fps=120)


BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 5 0
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 0 0 0 0 0 0 0 0
1 2 3 90 0 0 0 0 0
0 0 0 0 0 0 90 90 0
"""


def test_bvh_forward_kinematics_known_positions(tmp_path):
    path = tmp_path / "tiny.bvh"
    path.write_text(BVH)
    motion = load_bvh(path, scale=1.0, up="y")
    assert motion.names == ("Hips", "Spine", "Spine_end")
    assert motion.fps == pytest.approx(30.0, rel=1e-5)
    pos = motion.positions
    np.testing.assert_allclose(pos[0], [[0, 0, 0], [0, 10, 0], [0, 15, 0]], atol=1e-9)
    # root: position channels, then Rz 90 turns +y into -x
    np.testing.assert_allclose(pos[1], [[1, 2, 3], [-9, 2, 3], [-14, 2, 3]], atol=1e-9)
    # Spine 'Zrotation Xrotation Yrotation' = Rz Rx Ry: (0,5,0) -> Rx -> (0,0,5) -> Rz -> (0,0,5)
    np.testing.assert_allclose(pos[2, 2], [0, 10, 5], atol=1e-9)


def test_bvh_units_are_guessed_from_body_height(tmp_path):
    text = BVH.replace("OFFSET 0 10 0", "OFFSET 0 100 0").replace("OFFSET 0 5 0", "OFFSET 0 70 0")
    path = tmp_path / "cm.bvh"
    path.write_text(text)
    motion = load_bvh(path)
    assert motion.meta["scale"] == 0.01  # 170 units tall -> centimetres
    np.testing.assert_allclose(motion.positions[0, 2], [0, 1.7, 0], atol=1e-9)


def test_bvh_errors_name_the_file(tmp_path):
    path = tmp_path / "broken.bvh"
    path.write_text(BVH.replace("Frames: 3", "Frames: 9"))
    with pytest.raises(DanceError, match=f"{os.path.basename(path)}.*Frames: 9"):
        load_bvh(path)
    path.write_text("hello")
    with pytest.raises(DanceError, match="not a BVH file"):
        load_bvh(path)
