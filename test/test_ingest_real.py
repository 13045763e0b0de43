"""golf-swing ingest on real-footage quirks: black bars cropped, the frame map recorded, options."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from golf_msgs_py import contract
from golf_msgs_py.convert import msg_to_intrinsics
from golf_msgs_py.image import image_to_array
from golf_tracking.bagio import BagReader
from golf_tracking.cli import main
from golf_tracking.commands.ingest import FRAME_MAP_FILE, IngestError, focal_guess, ingest
from golf_tracking.core.video import FrameMap


def letterboxed_video(path: Path, n: int = 6, w: int = 96, h: int = 80, bar: int = 12) -> list[np.ndarray]:
    """MJPG video of a moving bright square on a grey picture between black top / bottom bars."""
    out = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 25.0, (w, h))
    assert out.isOpened()
    frames = []
    for i in range(n):
        img = np.zeros((h, w, 3), np.uint8)
        img[bar:h - bar] = (90, 110, 130)
        img[30:40, 10 + 8 * i:20 + 8 * i] = (250, 250, 250)
        out.write(img)
        frames.append(img)
    out.release()
    return frames


def test_bars_are_cropped_and_mapped(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    frames = letterboxed_video(tmp_path / "v.avi")
    plate = frames[0].copy()
    plate[30:40] = (90, 110, 130)
    cv2.imwrite(str(tmp_path / "bg.png"), plate)
    assert main(["ingest", str(tmp_path / "v.avi"), "--out", str(tmp_path / "bag"), "--background",
                 str(tmp_path / "bg.png"), "--golfer-height", "1.8"]) == 0
    assert "black bars cropped: picture at x 0 y 12, 96x56" in capsys.readouterr().out
    with BagReader(tmp_path / "bag") as r:
        images = r.read(contract.IMAGE.name)
        cam = msg_to_intrinsics(r.read(contract.CAMERA_INFO.name)[0][1])
        bg = image_to_array(r.read(contract.BACKGROUND.name)[0][1])
    got = np.asarray(image_to_array(images[3][1]), dtype=np.uint8)
    assert got.shape == (56, 96, 3) and bg.shape == (56, 96, 3)
    assert np.abs(got.astype(int) - frames[3][12:68]).mean() < 4  # MJPG loss
    assert (cam.width, cam.height) == (96, 56) and cam.fx == pytest.approx(focal_guess(96))
    side = json.loads((tmp_path / "bag" / FRAME_MAP_FILE).read_text())
    fmap = FrameMap.from_json(side["frame_map"])
    assert fmap == FrameMap(96, 80, (0, 12, 96, 56), 1.0, 0)
    assert side["golfer_height_m"] == 1.8 and side["focal_given"] is False
    # the white square's centre in the bag maps back to where it is in the original frame
    ys, xs = np.nonzero(got[:, :, 0] > 200)
    np.testing.assert_allclose(fmap.to_original(np.array([xs.mean(), ys.mean()])), [38.5, 34.5], atol=0.6)


def test_letterbox_off_and_scale(tmp_path: Path) -> None:
    letterboxed_video(tmp_path / "v.avi")
    info = ingest(tmp_path / "v.avi", tmp_path / "full", letterbox="off", focal=50.0)
    assert (info["width"], info["height"], info["crop_y"]) == (96, 80, 0)
    side = json.loads((tmp_path / "full" / FRAME_MAP_FILE).read_text())
    assert side["focal_given"] is True and side["golfer_height_m"] is None
    info = ingest(tmp_path / "v.avi", tmp_path / "half", scale=0.5, max_frames=3)
    assert (info["frames"], info["width"], info["height"]) == (3, 48, 28)
    fmap = FrameMap.from_json(json.loads((tmp_path / "half" / FRAME_MAP_FILE).read_text())["frame_map"])
    # the picture's top-left corner (pixel centres at integers: the corner is at -0.5)
    np.testing.assert_allclose(fmap.to_original(np.array([[-0.5, -0.5]])), [[-0.5, 11.5]])


def test_bad_real_video_options(tmp_path: Path) -> None:
    letterboxed_video(tmp_path / "v.avi")
    with pytest.raises(IngestError, match="golfer-height"):
        ingest(tmp_path / "v.avi", tmp_path / "b", golfer_height=4.0)
    with pytest.raises(IngestError, match="letterbox"):
        ingest(tmp_path / "v.avi", tmp_path / "b", letterbox="maybe")
    assert not (tmp_path / "b").exists()
