"""BVH reader: synthetic files (CRLF/LF, End Sites, bad input) and the shipped CMU files of both rigs."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from golf_tracking.core.mocap.bvh import BvhError, parse_bvh, read_bvh
from golf_tracking.core.mocap.errors import MocapError
from golf_tracking.core.paths import data_path

TINY = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT Arm
  {
    OFFSET 1.0 2.0 0.0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -3 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.01
1 2 3 0 0 0 0 0 0
0 0 0 90 0 0 10 20 30
"""


@pytest.mark.parametrize("eol", ["\n", "\r\n"])
def test_parse_tiny(eol: str) -> None:
    m = parse_bvh(TINY.replace("\n", eol))
    assert m.names == ("Hips", "Arm", "Arm_end")
    assert [j.parent for j in m.joints] == [-1, 0, 1]
    assert m.joints[2].is_end_site and m.joints[2].channels == ()
    np.testing.assert_allclose(m.joints[1].offset, [1.0, 2.0, 0.0])
    assert m.num_frames == 2 and m.frame_rate == pytest.approx(100.0)
    np.testing.assert_allclose(m.root_positions()[0], [1, 2, 3])
    rot = m.local_rotations()
    np.testing.assert_allclose(rot[0], np.tile(np.eye(3), (3, 1, 1)), atol=1e-12)
    # Zrotation 90 deg about the root
    np.testing.assert_allclose(rot[1, 0], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    # Arm: Z-X-Y order, R = Rz(10) Rx(20) Ry(30)
    expect = (Rotation.from_euler("z", 10, degrees=True) * Rotation.from_euler("x", 20, degrees=True)
              * Rotation.from_euler("y", 30, degrees=True)).as_matrix()
    np.testing.assert_allclose(rot[1, 1], expect, atol=1e-12)


@pytest.mark.parametrize(
    "bad, msg",
    [
        (TINY.replace("Frames: 2", "Frames: 3"), "3 frames"),
        (TINY.replace("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 2 Zrotation Xrotation Yrotation"),
         "CHANNELS says 2"),
        (TINY.replace("Yrotation\n", "Wrotation\n", 1), "unknown channel"),
        (TINY.split("MOTION")[0], "no MOTION"),
        (TINY.replace("HIERARCHY", "HIERARCHX"), "HIERARCHY"),
        (TINY.replace("0 0 0 90 0 0 10 20 30", "0 0 0 90 0 0 10 20"), "rectangular"),
    ],
)
def test_bad_input(bad: str, msg: str) -> None:
    with pytest.raises(BvhError, match=msg) as info:
        parse_bvh(bad, source="x.bvh")
    assert isinstance(info.value, MocapError)  # callers catch the package's error (and ValueError)


def test_shipped_files_both_rigs() -> None:
    cg = read_bvh(data_path("cmu_golf", "64_08.bvh"))
    va = read_bvh(data_path("cmu_golf", "variant_rig", "64_04.bvh"))
    assert (cg.num_frames, va.num_frames) == (365, 412)
    assert len(cg.joints) == len(va.joints) == 38
    assert cg.values.shape == (365, 96) and va.values.shape == (412, 96)
    assert cg.joints[cg.index("LeftArm")].channels == ("Zrotation", "Yrotation", "Xrotation")
    assert va.joints[va.index("LeftShoulder")].channels == ("Zrotation", "Xrotation", "Yrotation")
    np.testing.assert_allclose(va.joints[va.index("LeftElbow")].offset, [0, -4.95663, 0])
    with pytest.raises(KeyError, match="Nope"):
        cg.index("Nope")
