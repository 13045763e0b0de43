"""`colcon build` of src/ (colcon-core + colcon-ros from PyPI) gives the layout `ros2 run` uses."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from golf_tracking.graph import console_scripts

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow


def _console_scripts() -> list[str]:
    return [entry.split(" = ")[0] for entry in console_scripts()]


def test_colcon_build(tmp_path: Path) -> None:
    colcon = shutil.which("colcon", path=str(Path(sys.executable).parent))
    assert colcon is not None, "colcon is installed by requirements-dev.txt"
    out = subprocess.run(
        [colcon, "--log-base", str(tmp_path / "log"), "--log-level", "info", "build",
         "--base-paths", str(ROOT / "src"), "--build-base", str(tmp_path / "build"),
         "--install-base", str(tmp_path / "install"), "--metas", str(ROOT / "colcon.meta"),
         "--event-handlers", "console_direct-"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300)
    log = out.stdout + out.stderr
    assert out.returncode == 0, log[-3000:]
    assert f"Using configuration from '{ROOT / 'colcon.meta'}'" in log  # colcon read colcon.meta
    assert "Finished <<< golf_msgs_py" in log and "Finished <<< golf_tracking" in log
    assert log.index("Finished <<< golf_msgs_py") < log.index("Starting >>> golf_tracking")
    lib = tmp_path / "install/golf_tracking/lib/golf_tracking"
    for exe in _console_scripts():
        assert (lib / exe).is_file(), f"{exe} missing from {lib}"
    share = tmp_path / "install/golf_tracking/share"
    assert (share / "golf_tracking/package.xml").is_file()
    assert (share / "golf_tracking/launch/golf_pipeline.launch.py").is_file()
    assert (share / "ament_index/resource_index/packages/golf_tracking").is_file()
    assert (tmp_path / "install/golf_msgs_py/share/golf_msgs_py/package.xml").is_file()
    assert not (ROOT / "src/golf_tracking/build").exists()  # nothing written into the sources
