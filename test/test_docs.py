"""The docs list every contract topic and the two set-up commands."""

from __future__ import annotations

from pathlib import Path

from golf_msgs_py import contract

ROOT = Path(__file__).resolve().parents[1]


def test_architecture_lists_every_topic() -> None:
    text = (ROOT / "docs/ARCHITECTURE.md").read_text()
    for t in contract.ALL_TOPICS:
        assert f"| `{t.name}` | `{t.msgtype}` | {t.qos.value} |" in text, t.name


def test_readme_setup_commands() -> None:
    text = (ROOT / "README.md").read_text()
    for s in ("make demo", "make test", "colcon build", "ros2 run golf_tracking",
              "ros2 launch golf_tracking golf_pipeline.launch.py", "docs/ARCHITECTURE.md"):
        assert s in text, s
