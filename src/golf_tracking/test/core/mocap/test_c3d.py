"""C3D reader on the shipped GEARS captures, and the GEARS capture turned into a swing by IK."""

from __future__ import annotations

import warnings
from pathlib import Path

import c3d
import numpy as np
import pytest

from golf_tracking.core.mocap.c3d import Y_UP_TO_Z_UP, read_c3d
from golf_tracking.core.mocap.errors import MocapError
from golf_tracking.core.paths import data_path

DRIVER = data_path("gears", "C3D_TA_Driver.c3d")


def _flagged_gaps(path: Path) -> np.ndarray:
    """(F, M) bool: samples stored with a negative residual, read straight from the file with the c3d
    package (independently of read_c3d)."""
    with path.open("rb") as fh, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "No analog data found in file."
        flags = [pts[:, 3] < 0 for _, pts, _ in c3d.Reader(fh).read_frames()]
    return np.asarray(flags)


def test_read_driver_markers() -> None:
    m = read_c3d(DRIVER)
    assert m.num_frames == 654 and m.frame_rate == pytest.approx(360.0)
    assert len(m.labels) == 38 and m.labels[1] == "WaistLeft" and m.labels[-1] == "Uname*38"
    # gaps are NaN: exactly the samples the file flags with a negative residual (data/SOURCE.md)
    flagged = _flagged_gaps(DRIVER)
    for label in ("RShoulderTop", "Marker_2:2:1"):
        nan = np.isnan(m.marker(label)[:, 0])
        np.testing.assert_array_equal(nan, flagged[:, m.index(label)], err_msg=label)
    # the counts of the shipped file (sha256 545405cc... in data/SOURCE.md), from those residuals
    assert int(flagged[:, m.index("RShoulderTop")].sum()) == 526
    assert int(flagged[:, m.index("Marker_2:2:1")].sum()) == 36
    # z up, metres: head at ~1.6 m, toes a few cm above the floor
    assert 1.5 < np.nanmedian(m.marker("HeadTop")[:, 2]) < 1.8
    assert 0.0 < np.nanmedian(m.marker("LToeOut")[:, 2]) < 0.08
    with pytest.raises(KeyError, match="Nope"):
        m.marker("Nope")


def test_explicit_up_axis_matches_auto() -> None:
    auto = read_c3d(DRIVER)
    raw = read_c3d(DRIVER, up="z")  # no conversion: the file's own (Y-up) axes
    np.testing.assert_allclose(auto.positions[5], raw.positions[5] @ Y_UP_TO_Z_UP.T)
    with pytest.raises(MocapError, match="up must be"):
        read_c3d(DRIVER, up="x")


def test_bad_files(tmp_path: Path) -> None:
    bad = tmp_path / "bad.c3d"
    bad.write_bytes(b"\x00" * 1024)
    with pytest.raises(MocapError, match="C3D"):
        read_c3d(bad)
    with pytest.raises(FileNotFoundError):
        read_c3d(tmp_path / "missing.c3d")


def test_gears_capture_becomes_a_swing() -> None:
    from golf_tracking.core.mocap.swings import load_swing

    s = load_swing(DRIVER)  # IK result from the shipped cache
    assert s.kind == "full_swing" and s.clip.frame_rate == pytest.approx(120.0)
    assert s.clip.fit_residual_mm is not None and s.clip.fit_residual_mm < 12.0
    k = s.keys
    # club head near the floor at impact, hands high at the top
    club = s.clip.club
    assert club is not None, "the GEARS capture has club markers"
    assert abs(float(club[k.impact, 1, 2])) < 0.08
    grip_head = np.linalg.norm(club[:, 1] - club[:, 0], axis=-1)
    assert 1.0 < np.nanmedian(grip_head) < 1.2  # a driver
    pos = s.clip.positions()
    assert pos[k.top, -1, 2] > pos[k.address, -1, 2] + 0.4
