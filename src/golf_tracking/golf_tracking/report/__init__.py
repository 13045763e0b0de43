"""What a coach sees: the swing report page, the overlay video and the two-run comparison.

Outside ``core`` (it uses matplotlib and OpenCV's video writer); reads a finished run's swing.json and
result bag. Entry points: :func:`write_report` (``DIR/report.html`` + ``DIR/overlay.*``),
:func:`write_compare` (``DIR/compare.html``), :func:`load_run` (a run as per-frame arrays).
"""

from golf_tracking.report.compare import write_compare
from golf_tracking.report.run import ReportError, RunView, load_run
from golf_tracking.report.swing_report import ReportFiles, write_report

__all__ = ["ReportError", "ReportFiles", "RunView", "load_run", "write_compare", "write_report"]
