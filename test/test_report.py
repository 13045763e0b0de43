"""golf-swing track -> report.html + overlay video, golf-swing report / compare, and both pages opened in
a real headless Chromium (every figure decoded, no script error, a non-blank screenshot)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest
from bagfixtures import face_on_bag

from golf_tracking.bagio import BagReader
from golf_tracking.cli import main
from golf_tracking.core.metrics.swing import METRIC_NAMES
from golf_tracking.report.compare import metric_differences
from golf_tracking.report.run import load_run

pytestmark = pytest.mark.slow
FIGURES = 6  # postures, 3-D swing, club shaft, mu_t, body curves, confidence


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(input bag, output directory) of one tracked swing."""
    tmp = tmp_path_factory.mktemp("report")
    bag = face_on_bag(tmp)
    assert main(["track", str(bag), "--out", str(tmp / "run"), "--no-progress"]) == 0
    return bag, tmp / "run"


def _chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    assert exe, "headless Chromium is needed for the browser test: `make setup` installs it"
    return exe


def _check_in_browser(page: Path, images: int, tmp: Path) -> None:
    """Open ``page`` in headless Chromium once: its DOM after load (the page's status attributes), its
    console output and a 1280x2400 screenshot."""
    shot = tmp / f"{page.stem}.png"
    cmd = [_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
           "--enable-logging=stderr", "--v=0", "--virtual-time-budget=2000", "--hide-scrollbars",
           "--window-size=1280,2400", f"--screenshot={shot}", "--dump-dom", page.as_uri()]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=True)
    body = re.search(r"<body([^>]*)>", done.stdout)
    assert body, done.stdout[:500]
    attrs = dict(re.findall(r'data-([a-z-]+)="(\d+)"', body.group(1)))
    assert attrs == {"images": str(images), "images-loaded": str(images), "errors": "0"}
    # the page's own console output (Chromium's internal pages log too, e.g. "Slow network" under load)
    console = [line for line in done.stderr.splitlines() if "CONSOLE" in line and page.as_uri() in line]
    assert console == []
    pixels = cv2.imread(str(shot))
    assert pixels is not None and pixels.shape == (2400, 1280, 3)
    # figures, not a blank page: many distinct colours and real contrast
    assert pixels.std() > 20 and len(np.unique(pixels.reshape(-1, 3), axis=0)) > 1000


def test_track_writes_report_and_overlay(run: tuple[Path, Path]) -> None:
    bag, out = run
    swing = json.loads((out / "swing.json").read_text())
    assert list(swing["metrics"]) == list(METRIC_NAMES)
    html = (out / "report.html").read_text()
    assert html.count('src="data:image/png;base64,') == FIGURES and "http" not in html.split("</style>")[0]
    for name in METRIC_NAMES:
        assert f"<td>{name}</td>" in html
    videos = [p for p in (out / "overlay.mp4", out / "overlay.webm") if p.is_file()]
    assert len(videos) == 1
    cap = cv2.VideoCapture(str(videos[0]))
    frames = []
    while True:
        ok, img = cap.read()
        if not ok:
            break
        frames.append(img)
    assert len(frames) == swing["frames"]
    assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(swing["fps"], rel=1e-3)
    with BagReader(bag) as r:
        first = next(m for _, m in r.read("/camera/image_raw"))
    assert frames[0].shape == (first.height, first.width, 3)
    assert f'src="{videos[0].name}"' in html
    # the estimated camera placement, one line (the face-on fixture: azimuth near 0)
    cam = swing["camera"]
    assert abs((cam["azimuth_deg"] + 180.0) % 360.0 - 180.0) < 15.0 and 0.5 < cam["height_m"] < 2.0
    assert f"camera: azimuth {cam['azimuth_deg']:.0f} deg (face-on)" in html


def test_report_and_compare_commands(run: tuple[Path, Path], tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    out = Path(shutil.copytree(run[1], tmp_path / "run"))
    assert main(["report", str(out), "--no-video"]) == 0
    assert "report:" in capsys.readouterr().out
    assert (out / "report.html").read_text().count("data:image/png") == FIGURES
    assert main(["compare", str(out), str(out), "--out", str(tmp_path / "cmp")]) == 0
    page = (tmp_path / "cmp" / "compare.html").read_text()
    assert page.count("data:image/png") == 3 and "aligned on address, top, impact, finish" in page
    view = load_run(out)
    diffs = {r[0]: r[3] for r in metric_differences(view.metrics, view.metrics)}
    known = [n for n in METRIC_NAMES if np.isfinite(view.metrics[n])]
    assert len(known) >= 30 and all(float(diffs[n]) == 0.0 for n in known)
    assert main(["report", str(tmp_path / "nothing")]) == 1
    assert "holds no swing.json" in capsys.readouterr().err


def test_pages_render_in_chromium(run: tuple[Path, Path], tmp_path: Path) -> None:
    _, out = run
    _check_in_browser(out / "report.html", FIGURES, tmp_path)
    assert main(["compare", str(out), str(out), "--out", str(tmp_path / "cmp")]) == 0
    _check_in_browser(tmp_path / "cmp" / "compare.html", 3, tmp_path)
