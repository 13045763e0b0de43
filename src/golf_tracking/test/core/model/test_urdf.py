"""URDF: generated file up to date, joint names, FK through the URDF chain equals skeleton FK."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from golf_tracking.core.mocap.skeleton import ARTICULATED, JOINT_NAMES, Skeleton, forward_kinematics
from golf_tracking.core.model.errors import ModelError
from golf_tracking.core.model.urdf import (
    URDF_JOINT_NAMES,
    generate_urdf,
    joint_angles_to_rotations,
    rotations_to_joint_angles,
)

URDF_FILE = Path(__file__).resolve().parents[3] / "urdf" / "golfer.urdf"


def test_shipped_urdf_is_up_to_date() -> None:
    assert URDF_FILE.read_text() == generate_urdf(), (
        "run: python -c 'from golf_tracking.core.model.urdf import "
        "generate_urdf; open(\"src/golf_tracking/urdf/golfer.urdf\", \"w\").write(generate_urdf())'")


def test_joint_names_and_structure() -> None:
    root = ET.fromstring(generate_urdf())
    rev = [j.get("name") for j in root.findall("joint") if j.get("type") == "revolute"]
    assert tuple(rev) == URDF_JOINT_NAMES and len(rev) == 3 * len(ARTICULATED)
    links = {link.get("name") for link in root.findall("link")}
    assert set(JOINT_NAMES) <= links
    children = [j.find("child").get("link") for j in root.findall("joint")]  # type: ignore[union-attr]  # generate_urdf writes every element
    assert len(children) == len(set(children))  # a tree: every link has one parent
    assert "pelvis" not in children


def test_angles_roundtrip() -> None:
    rng = np.random.default_rng(1)
    ang = rng.uniform(-1.2, 1.2, size=(5, len(URDF_JOINT_NAMES)))
    rots = joint_angles_to_rotations(ang)
    assert rots.shape == (5, len(JOINT_NAMES), 3, 3)
    np.testing.assert_allclose(rotations_to_joint_angles(rots), ang, atol=1e-10)
    r = Rotation.random(len(JOINT_NAMES), random_state=2).as_matrix()
    back = joint_angles_to_rotations(rotations_to_joint_angles(r))
    np.testing.assert_allclose(back[1:3], r[1:3], atol=1e-10)
    with pytest.raises(ModelError, match="joint angles"):
        joint_angles_to_rotations(np.zeros(7))


def _urdf_fk(text: str, angles: dict[str, float]) -> dict[str, np.ndarray]:
    """World transforms of every link by walking the URDF (fixed-axis rpy, revolute about axis)."""
    root = ET.fromstring(text)
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}  # type: ignore[union-attr]  # generate_urdf writes every element
    cache: dict[str, np.ndarray] = {"pelvis": np.eye(4)}

    def tf(link: str) -> np.ndarray:
        if link in cache:
            return cache[link]
        j = by_child[link]
        parent = j.find("parent").get("link")  # type: ignore[union-attr]  # every URDF joint has a parent
        assert parent is not None
        o = j.find("origin")
        t = np.eye(4)
        t[:3, 3] = [float(v) for v in o.get("xyz").split()]  # type: ignore[union-attr]  # generate_urdf writes every element
        rpy = [float(v) for v in o.get("rpy").split()]  # type: ignore[union-attr]  # generate_urdf writes every element
        t[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
        if j.get("type") == "revolute":
            ax = np.array([float(v) for v in j.find("axis").get("xyz").split()])  # type: ignore[union-attr]  # generate_urdf writes every element
            m = np.eye(4)
            m[:3, :3] = Rotation.from_rotvec(ax * angles[j.get("name")]).as_matrix()  # type: ignore[index]  # generate_urdf writes every element
            t = t @ m
        cache[link] = tf(parent) @ t
        return cache[link]

    return {n: tf(n) for n in JOINT_NAMES}


def test_urdf_fk_equals_skeleton_fk() -> None:
    rng = np.random.default_rng(5)
    ang = rng.uniform(-0.8, 0.8, size=len(URDF_JOINT_NAMES))
    pos, frames = forward_kinematics(Skeleton(), np.zeros(3), np.eye(3), joint_angles_to_rotations(ang))
    tfs = _urdf_fk(generate_urdf(), dict(zip(URDF_JOINT_NAMES, ang)))
    for j, n in enumerate(JOINT_NAMES):
        np.testing.assert_allclose(tfs[n][:3, 3], pos[j], atol=1e-5, err_msg=n)  # file has 6 decimals
        np.testing.assert_allclose(tfs[n][:3, :3], frames[j], atol=1e-9, err_msg=n)
