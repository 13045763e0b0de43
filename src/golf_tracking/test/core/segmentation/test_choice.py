"""The per-run choice of mask source: frame-based, plate first, learned when no plate comes."""

from __future__ import annotations

import pytest

from golf_tracking.core.segmentation.choice import MASK_MODES, choose_mode


def test_auto_prefers_a_known_or_learned_background() -> None:
    assert choose_mode("auto", True, False, 1, 2) == "plate"
    assert choose_mode("auto", False, True, 1, 2) == "plate"


def test_auto_waits_a_bounded_number_of_frames_then_learns() -> None:
    assert [choose_mode("auto", False, False, n, 2) for n in (1, 2, 3)] == [None, None, "learned"]
    assert choose_mode("auto", False, False, 1, 0) == "learned"


def test_explicit_modes_are_kept() -> None:
    for mode in MASK_MODES[1:]:
        assert choose_mode(mode, False, False, 1, 2) == mode
    with pytest.raises(ValueError, match="mask mode"):
        choose_mode("magic", False, False, 1, 2)
