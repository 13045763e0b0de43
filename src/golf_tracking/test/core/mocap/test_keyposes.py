"""Key postures: values checked by eye on plots of hand height/speed (PNG, 120 Hz) and synthetic data."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline

from golf_tracking.core.mocap.errors import MocapError
from golf_tracking.core.mocap.keyposes import (
    KeyPostures,
    find_key_postures,
    find_key_postures_from_points,
    hands_midpoint,
)
from golf_tracking.core.mocap.swings import load_swing
from golf_tracking.core.paths import LIBRARY, data_path

# Read off hand-height / hand-speed plots (frames after the T-pose frame is dropped): address = takeaway
# onset (speed leaves zero), top = highest hands, impact = lowest hands right after the fastest hands,
# finish = follow-through at rest (speed minimum after the hands have risen).
BY_EYE = {
    "64_08.bvh": (69, 177, 239, 309),
    "variant_rig/64_04.bvh": (109, 212, 265, 324),
    "variant_rig/64_07.bvh": (91, 190, 254, 323),
    "64_13.bvh": (72, 182, 252, 320),
}


@pytest.mark.parametrize("name", sorted(BY_EYE))
def test_key_postures_match_eye(name: str) -> None:
    s = load_swing(data_path("cmu_golf", *name.split("/")))
    np.testing.assert_allclose(s.keys.as_array(), BY_EYE[name], atol=2)


@pytest.mark.parametrize("name", [f for kind in ("full_swing", "putt") for f in LIBRARY[kind]])
def test_every_swing_has_ordered_postures(name: str) -> None:
    s = load_swing(data_path(*name.split("/")))
    k = s.keys.as_array()
    gaps = np.diff(k) / s.clip.frame_rate
    assert np.all(gaps > 0.1) and gaps.sum() < 3.5
    assert s.kind == ("putt" if name in LIBRARY["putt"] else "full_swing")
    if s.kind == "full_swing":  # hands: low at address and impact, high at the top and finish
        z = hands_midpoint(s.clip.positions()[k])[:, 2]
        assert z[0] < 1.1 and z[2] < 1.2 and z[1] > z[0] + 0.4 and z[3] > z[2] + 0.3


def synthetic(fr: float = 120.0) -> tuple[np.ndarray, tuple[int, ...]]:
    """Smooth hands (cubic Hermite): still at 0.9 m until 0.5 s (address), up to 1.6 m at 1.3 s (top),
    down to 0.9 m at 1.6 s passing fast toward the target (impact), up to 1.7 m at 2.2 s (finish), rest."""
    t = np.arange(int(3.0 * fr)) / fr
    knots = [0.0, 0.5, 1.3, 1.6, 2.2, 3.0]
    z = CubicHermiteSpline(knots, [0.9, 0.9, 1.6, 0.9, 1.7, 1.7], np.zeros(6))(t)
    x = CubicHermiteSpline(knots, [0.0, 0.0, -0.3, 0.0, 0.4, 0.4], [0, 0, 0, 5.0, 0, 0])(t)
    hands = np.stack([x, np.zeros_like(x), z], axis=1)
    return hands, tuple(int(round(k * fr)) for k in knots[1:5])


def test_synthetic_full_swing() -> None:
    hands, truth = synthetic()
    k = find_key_postures_from_points(hands, 120.0, kind="auto").as_array()
    np.testing.assert_allclose(k, truth, atol=4)


def test_bad_input() -> None:
    hands, _ = synthetic()
    hands[10, 2] = np.nan
    with pytest.raises(MocapError, match="NaN"):
        find_key_postures_from_points(hands, 120.0)
    with pytest.raises(MocapError, match="F>=8"):
        find_key_postures_from_points(np.zeros((3, 3)), 120.0)
    with pytest.raises(MocapError, match="kind"):
        find_key_postures_from_points(synthetic()[0], 120.0, kind="chip")
    with pytest.raises(MocapError, match="increasing"):
        KeyPostures(5, 4, 6, 7)


def test_clip_api_matches_points_api() -> None:
    s = load_swing(data_path("cmu_golf", "variant_rig", "64_05.bvh"))
    assert find_key_postures(s.clip) == s.keys
