"""The report's camera line: the estimated placement in words."""

from __future__ import annotations

from golf_tracking.report.swing_report import camera_line


def test_report_camera_line_names_the_view() -> None:
    line = camera_line({"azimuth_deg": 47.0, "height_m": 1.6, "tilt_deg": -9.4, "distance_m": 3.5})
    assert line == ("camera: azimuth 47 deg (between face-on and down the line), 1.60 m high, tilt -9.4 deg, "
                    "3.5 m away")
    assert "(from behind)" in camera_line({"azimuth_deg": 185.0, "height_m": 1.0, "tilt_deg": 0.0,
                                           "distance_m": 4.0})
    assert "(face-on)" in camera_line({"azimuth_deg": 352.0, "height_m": 1.0, "tilt_deg": 0.0,
                                       "distance_m": 4.0})
    assert camera_line(None) == ""
