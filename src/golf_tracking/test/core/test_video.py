"""Video quirks: letterbox / pillarbox detection and the map back to original-frame pixels."""

from __future__ import annotations

import numpy as np
import pytest

from golf_tracking.core.video import FrameMap, LetterboxDetector, detect_letterbox


def frames(n: int = 4, h: int = 120, w: int = 160, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.integers(30, 255, (h, w, 3), dtype=np.uint8) for _ in range(n)]


def barred(imgs: list[np.ndarray], top: int, bottom: int, left: int, right: int,
           seed: int = 1) -> list[np.ndarray]:
    """Black bars with compression-like noise (levels 0..12)."""
    rng = np.random.default_rng(seed)
    out = []
    for img in imgs:
        f = img.copy()
        h, w = f.shape[:2]
        bar = np.zeros((h, w), bool)
        bar[:top], bar[h - bottom:], bar[:, :left], bar[:, w - right:] = True, True, True, True
        f[bar] = rng.integers(0, 13, (int(bar.sum()), 3), dtype=np.uint8)
        out.append(f)
    return out


def test_letterbox_and_pillarbox() -> None:
    assert detect_letterbox(barred(frames(), 15, 15, 0, 0)) == (0, 15, 160, 90)
    assert detect_letterbox(barred(frames(), 0, 0, 20, 22)) == (20, 0, 118, 120)
    assert detect_letterbox(barred(frames(), 10, 11, 12, 12)) == (12, 10, 136, 99)
    assert detect_letterbox(frames()) == (0, 0, 160, 120)


def test_what_is_not_a_bar() -> None:
    # one-sided dark region: picture (a dark wall), not a bar
    assert detect_letterbox(barred(frames(), 30, 0, 0, 0)) == (0, 0, 160, 120)
    # thinner than 2 % of the side: a dark edge row
    assert detect_letterbox(barred(frames(), 2, 2, 0, 0)) == (0, 0, 160, 120)
    # a whole dark video: nothing is cropped
    assert detect_letterbox([np.full((120, 160), 5, np.uint8)] * 3) == (0, 0, 160, 120)
    # bars in most frames but picture in one: not bars (every frame must agree)
    imgs = barred(frames(), 15, 15, 0, 0)
    imgs[2] = frames(1, seed=9)[0]
    assert detect_letterbox(imgs) == (0, 0, 160, 120)
    # mono frames work too
    assert detect_letterbox([f[:, :, 1] for f in barred(frames(), 15, 15, 0, 0)]) == (0, 15, 160, 90)


def test_detector_errors() -> None:
    with pytest.raises(ValueError, match="at least|no frame"):
        detect_letterbox([])
    det = LetterboxDetector()
    det.add(frames(1)[0])
    with pytest.raises(ValueError, match="differs in size"):
        det.add(np.zeros((10, 10, 3), np.uint8))


def test_frame_map_round_trip() -> None:
    fm = FrameMap(1080, 1920, (0, 240, 1080, 1440), scale=0.5)
    assert fm.size == (540, 720)
    # pixel centres: processed (0, 0) covers original (0..1, 240..241), centre (0.5, 240.5)
    np.testing.assert_allclose(fm.to_original(np.array([0.0, 0.0])), [0.5, 240.5])
    uv = np.array([[10.0, 20.0], [539.0, 719.0]])
    np.testing.assert_allclose(fm.to_processed(fm.to_original(uv)), uv)
    assert FrameMap.from_json(fm.to_json()) == fm
    ident = FrameMap.identity(64, 48)
    np.testing.assert_allclose(ident.to_original(uv), uv)
    with pytest.raises(ValueError, match="malformed"):
        FrameMap.from_json({"crop": [1, 2, 3], "original_width": 4, "original_height": 5})
    with pytest.raises(ValueError, match="malformed"):
        FrameMap.from_json({"crop": [0, 0, 4, 5]})
