"""Self-contained HTML: figures embedded as base64 PNG, inline CSS, no network, no server.

The page carries a small inline script that records script errors and, once loaded, writes on
``<body>`` how many images it has (``data-images``), how many decoded (``data-images-loaded``: complete
with a natural width > 0) and how many errors were raised (``data-errors``), so a headless browser can
check the page from its DOM alone.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Iterable, Sequence

from golf_tracking.core.metrics.swing import METRIC_INFO

_CSS = """
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 1200px; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }
img { max-width: 100%; height: auto; display: block; margin: 0.5em 0; }
table { border-collapse: collapse; font-size: 0.9em; } td, th { padding: 2px 10px; text-align: left; }
tr:nth-child(even) { background: #f3f3f3; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
.note { color: #555; font-size: 0.9em; } video { max-width: 100%; }
"""

_STATUS_SCRIPT = """
window.reportErrors = [];
window.addEventListener('error', function (e) { window.reportErrors.push(String(e.message)); });
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  document.body.setAttribute('data-images', imgs.length);
  document.body.setAttribute('data-images-loaded',
    imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length);
  document.body.setAttribute('data-errors', window.reportErrors.length);
});
"""


def esc(text: object) -> str:
    return html.escape(str(text), quote=True)


def img(png: bytes, alt: str) -> str:
    """An <img> with the PNG inline (data URI)."""
    return f'<img alt="{esc(alt)}" src="data:image/png;base64,{base64.b64encode(png).decode("ascii")}">'


def table(headers: Sequence[str], rows: Iterable[Sequence[str]], numeric: Sequence[int] = ()) -> str:
    """An HTML table; cells are escaped, the columns in ``numeric`` right-aligned."""
    head = "".join(f"<th>{esc(h)}</th>" for h in headers)
    body = "".join(
        "<tr>" + "".join(f'<td class="num">{esc(c)}</td>' if k in numeric else f"<td>{esc(c)}</td>"
                         for k, c in enumerate(r)) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def fmt(value: float | None, unit: str = "") -> str:
    """A metric value for people: '-' when unknown, 0-3 decimals by unit."""
    if value is None or not math.isfinite(value):
        return "-"
    digits = {"deg": 1, "deg/s": 0, "m": 3, "m/s": 2, "s": 3, "frame": 0}.get(unit, 2)
    text = f"{value:.{digits}f}"
    return text.lstrip("-") if float(text) == 0.0 else text  # no "-0.000"


def metric_rows(metrics: dict[str, float]) -> list[list[str]]:
    """[name, value, unit, meaning] for every known metric (and any other name the run has)."""
    names = list(METRIC_INFO) + [n for n in metrics if n not in METRIC_INFO]
    rows = []
    for n in names:
        unit, meaning = METRIC_INFO.get(n, ("", ""))
        rows.append([n, fmt(metrics.get(n), unit), unit, meaning])
    return rows


def section(title: str, *parts: str) -> str:
    return f"<h2>{esc(title)}</h2>\n" + "\n".join(parts)


def note(text: str) -> str:
    return f'<p class="note">{esc(text)}</p>'


def page(title: str, subtitle: str, sections: Iterable[str]) -> str:
    """The whole document."""
    body = "\n".join(sections)
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>{esc(title)}</title><style>{_CSS}</style><script>{_STATUS_SCRIPT}</script></head>\n"
            f"<body><h1>{esc(title)}</h1>\n{note(subtitle)}\n{body}\n</body></html>\n")
