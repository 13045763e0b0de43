"""``DIR/swing.json``: the stable, documented summary of a run, built from the result bag.

Schema (docs/ARCHITECTURE.md, "swing.json"); every key is always present::

    {"source": str,                      # input bag or video given to `golf-swing track`
     "frames": int,                      # number of input images
     "fps": float,                       # from the image stamps (0 if fewer than 2 frames)
     "handedness": "right"|"left"|null,  # /golf/stroke: the motion model's handedness
     "stroke": "swing"|"putt"|null,      # /golf/stroke: full swing or putt
     "choice": {"costs": {"<kind>/<handedness>": float},  # mean fitted cost of each model tried
                "hand_rise": float|null, # hands above address, shaft lengths (the stroke cue)
                "forced": bool} | null,  # true when set by --handedness / --stroke
     "phases": {"address"|"top"|"impact"|"finish": {"frame": int, "stamp_ns": int}},  # detected only
     "per_frame": [{"frame": int,        # 0-based index in the input
                    "stamp_ns": int,     # image header stamp
                    "hands_px": [u, v] | null,              # /golf/club 'hands'
                    "club_px": [[u, v], [u, v]] | null,     # /golf/club hands -> club_head
                    "joints_px": {name: [u, v]},            # /golf/joints_2d, observed joints only
                    "joints_3d": {name: [x, y, z]} | null}],  # /golf/joints_3d, camera_optical, m
     "metrics": {name: float | null},    # last /golf/swing_metrics message: the names of
                                         # core.metrics.swing.METRIC_NAMES, defined in docs/METRICS.md
     "camera": {"azimuth_deg": float,    # where the camera stood relative to the golfer (0 face-on,
                "height_m": float,       # 90 down the line), its height, the optical axis' pitch
                "tilt_deg": float,       # (positive = up) and horizontal distance: the median of
                "distance_m": float} | null}  # /golf/camera_placement over the fitted frames

Three more keys appear only when they apply (a clean, complete offline run has none)::

     "partial": str,                     # the run failed or was interrupted: why; frames missing
     "faults": {"repaired": [str],       # input repairs (stamps sorted, duplicates dropped)
                "skipped_frames": [{"frame": int, "stamp_ns": int, "reason": str}],
                "invalid_frames": {node: {"count": int, "frames": [int],    # frames a node answered
                                          "reasons": {reason: int}}}}       # marked invalid
     "dropped_frames": {node: int}       # live: frames each node dropped (nodes/live.py), if any

(each part of "faults" only when it is not empty; ``invalid_frames`` comes from the nodes' reports on
/diagnostics, Diagnostics.invalid; node names without the leading slash)

On the real-video path (body landmarks recorded) the rows also hold ``flags`` and the summary
``phase_source``; head, hands and phases may come from the landmarks (golf_tracking.swing_landmarks).

Pixel values are rounded to 1e-3 px and metres to 1e-5 m, so identical runs give identical files.
"""

from __future__ import annotations

import json
import math
import re
from bisect import bisect_left
from pathlib import Path
from typing import Any

from golf_msgs_py import contract
from golf_msgs_py.convert import (
    msg_to_keypoints,
    msg_to_phase,
    msg_to_points3d,
    msg_to_scalars,
    stamp_to_ns,
)
from golf_msgs_py.types import Keypoints
from golf_tracking.bagio import BagReader, cdr_header_stamp
from golf_tracking.core.geometry.camera import median_placement
from golf_tracking.core.mocap.skeleton import JOINT_NAMES
from golf_tracking.swing_landmarks import apply_landmarks

SCHEMA_KEYS = ("source", "frames", "fps", "handedness", "stroke", "choice", "phases", "per_frame", "metrics",
               "camera")
OPTIONAL_KEYS = ("partial", "faults", "dropped_frames")
PER_FRAME_KEYS = ("frame", "stamp_ns", "hands_px", "club_px", "joints_px", "joints_3d")
FRAME_TOPICS = (contract.IMAGE.name, contract.FOREGROUND_MASK.name, contract.CLUB.name,
                contract.JOINTS_2D_TOPIC.name, contract.JOINT_STATES.name, contract.JOINTS_3D.name)


def _px(v: float) -> float:
    return round(float(v), 3)


def _valid(kp: Keypoints, name: str) -> list[float] | None:
    if name not in kp.names:
        return None
    uv, conf = kp.get(name)
    if conf <= 0 or not (math.isfinite(uv[0]) and math.isfinite(uv[1])):
        return None
    return [_px(uv[0]), _px(uv[1])]


def _joint_names(n: int) -> list[str]:
    if len(JOINT_NAMES) == n:
        return list(JOINT_NAMES)
    return [f"joint_{i}" for i in range(n)]


def frame_stamps(reader: BagReader) -> list[int]:
    """Sorted image header stamps: the image topic if recorded, else the union of per-frame topics."""
    topics = reader.topics()
    for name in FRAME_TOPICS:
        if name in topics:
            stamps = {stamp_to_ns(m.header.stamp) for _, m in reader.read(name)}
            if name == contract.IMAGE.name or stamps:
                return sorted(stamps)
    return []


def nearest_frame(stamps: list[int], stamp_ns: int) -> int:
    """Index of the frame whose stamp is nearest ``stamp_ns`` (stamps sorted)."""
    if not stamps:
        raise ValueError("no frames to index")
    i = bisect_left(stamps, stamp_ns)
    if i == len(stamps):
        return i - 1
    if i > 0 and stamp_ns - stamps[i - 1] <= stamps[i] - stamp_ns:
        return i - 1
    return i


def _choice(msgs: list[Any]) -> dict[str, Any]:
    """swing.json's handedness, stroke and choice from the last /golf/stroke message (nulls without)."""
    if not msgs:
        return {"handedness": None, "stroke": None, "choice": None}
    v = msg_to_scalars(msgs[-1]).as_dict()

    def num(x: float) -> float | None:
        return round(x, 6) if math.isfinite(x) else None

    costs = {k.split("/", 1)[1]: num(x) for k, x in v.items() if k.startswith("cost/")}
    return {"handedness": "left" if v.get("left_handed", 0.0) > 0.5 else "right",
            "stroke": "putt" if v.get("putt", 0.0) > 0.5 else "swing",
            "choice": {"costs": costs, "hand_rise": num(v.get("hand_rise", math.nan)),
                       "forced": bool(v.get("forced", 0.0) > 0.5)}}


def _camera(placements: list[dict[str, float]]) -> dict[str, float] | None:
    """swing.json "camera": the median placement of the fitted frames (None when none was fitted)."""
    keys = ("azimuth_deg", "height_m", "tilt_deg", "distance_m")
    med = median_placement([[p.get(k, math.nan) for k in keys] for p in placements])
    return None if med is None else {k: round(v, 3) for k, v in zip(keys, med, strict=True)}


def build(result_bag: str | Path, source: str, stamps: list[int] | None = None) -> dict[str, Any]:
    """The swing.json dictionary for a result bag; ``stamps`` = input image stamps (else derived)."""
    with BagReader(result_bag) as r:
        topics = r.topics()
        if stamps is None:
            stamps = frame_stamps(r)
        stamps = sorted(stamps)
        index = {s: i for i, s in enumerate(stamps)}

        def per_topic(name: str) -> list[Any]:
            return [m for _, m in r.read(name)] if name in topics else []

        club = {kp.stamp_ns: kp for kp in map(msg_to_keypoints, per_topic(contract.CLUB.name))}
        j2d = {kp.stamp_ns: kp for kp in map(msg_to_keypoints,
                                             per_topic(contract.JOINTS_2D_TOPIC.name))}
        j3d = {p.stamp_ns: p for p in map(msg_to_points3d, per_topic(contract.JOINTS_3D.name))}
        landmarks = {kp.stamp_ns: kp for kp in map(msg_to_keypoints, per_topic(contract.BODY_LANDMARKS.name))}
        phases_raw = [msg_to_phase(m) for m in per_topic(contract.SWING_PHASE.name)]
        metrics_msgs = per_topic(contract.METRICS.name)
        diagnostics = per_topic(contract.DIAGNOSTICS.name)  # read once for both summaries
        invalid = invalid_frames(diagnostics, stamps)
        dropped = dropped_frames(diagnostics)
        stroke_msgs = per_topic(contract.STROKE.name)
        placements = [msg_to_scalars(m).as_dict() for m in per_topic(contract.CAMERA_PLACEMENT.name)]

    per_frame = []
    for i, s in enumerate(stamps):
        row: dict[str, Any] = {"frame": i, "stamp_ns": s, "hands_px": None, "club_px": None,
                               "joints_px": {}, "joints_3d": None}
        if s in club:
            hands, head = _valid(club[s], "hands"), _valid(club[s], "club_head")
            row["hands_px"] = hands
            row["club_px"] = [hands, head] if hands is not None and head is not None else None
        if s in j2d:
            kp = j2d[s]
            row["joints_px"] = {n: uv for n in kp.names if (uv := _valid(kp, n)) is not None}
        if s in j3d:
            pts = j3d[s].positions
            row["joints_3d"] = {n: [round(float(v), 5) for v in pts[k]]
                                for k, n in enumerate(_joint_names(len(pts)))}
        per_frame.append(row)

    phases: dict[str, dict[str, int]] = {}
    for ev in phases_raw:  # later detections of a phase refine earlier ones
        if ev.phase in contract.PHASES and stamps:
            f = index.get(ev.event_stamp_ns, nearest_frame(stamps, ev.event_stamp_ns))
            phases[ev.phase] = {"frame": f, "stamp_ns": stamps[f]}
    phases = {p: phases[p] for p in contract.PHASES if p in phases}

    metrics: dict[str, float | None] = {}
    if metrics_msgs:
        for k, v in msg_to_scalars(metrics_msgs[-1]).as_dict().items():
            metrics[k] = round(v, 6) if math.isfinite(v) else None

    fps = 0.0
    if len(stamps) >= 2 and stamps[-1] > stamps[0]:
        fps = round((len(stamps) - 1) * 1e9 / (stamps[-1] - stamps[0]), 3)
    data = {"source": source, "frames": len(stamps), "fps": fps, **_choice(stroke_msgs), "phases": phases,
            "per_frame": per_frame, "metrics": metrics, "camera": _camera(placements)}
    if invalid:
        data["faults"] = {"invalid_frames": invalid}
    if landmarks:  # the real-video path (golf_tracking.swing_landmarks)
        apply_landmarks(data, stamps, landmarks, club, j2d)
    if dropped:
        data["dropped_frames"] = dropped
    return data


_STAMP_PREFIX = re.compile(r"^image \d+: ")


def invalid_frames(diagnostics: list[Any], stamps: list[int]) -> dict[str, dict[str, Any]]:
    """The frames each node answered marked invalid, from its /diagnostics messages: every report of
    Diagnostics.invalid carries the frame's stamp (header, ns), the node's running ``invalid_frames``
    count and the reason (``last_invalid``); periodic reports repeating a count are not new frames.
    ``stamps``: the input image stamps, sorted (frame index = position). Returns {node name: {"count",
    "frames" (sorted indices), "reasons" ({reason: frames})}}, nodes in name order; {} when none."""
    seen: dict[str, set[int]] = {}
    out: dict[str, dict[str, Any]] = {}
    for msg in diagnostics:
        stamp = stamp_to_ns(msg.header.stamp)
        for st in msg.status:
            values = {kv.key: kv.value for kv in st.values}
            count, reason = values.get("invalid_frames"), values.get("last_invalid")
            if count is None or reason is None or not stamps:
                continue
            if count in seen.setdefault(st.name, set()):
                continue
            seen[st.name].add(count)  # (names as dropped_frames: without the leading slash)
            row = out.setdefault(st.name.lstrip("/"), {"count": 0, "frames": [], "reasons": {}})
            row["count"] += 1
            row["frames"].append(nearest_frame(stamps, stamp))
            reason = _STAMP_PREFIX.sub("", reason)  # one reason for many frames, not one per stamp
            row["reasons"][reason] = row["reasons"].get(reason, 0) + 1
    for row in out.values():
        row["frames"].sort()
    return {name: out[name] for name in sorted(out)}


def dropped_frames(diagnostics: list[Any]) -> dict[str, int]:
    """{node: frames dropped} from the last ``dropped_frames`` value each node put on /diagnostics
    (DiagnosticArray messages), nodes with none left out."""
    out: dict[str, int] = {}
    for msg in diagnostics:
        for st in msg.status:
            for kv in st.values:
                if kv.key == "dropped_frames":
                    out[st.name.lstrip("/")] = int(float(kv.value))
    return {k: v for k, v in sorted(out.items()) if v > 0}


def write(result_bag: str | Path, out_path: str | Path, source: str,
          stamps: list[int] | None = None, *, partial: str = "",
          faults: dict[str, Any] | None = None) -> dict[str, Any]:
    """Build and write swing.json (UTF-8, 1-space indent, keys in schema order); returns the dict.
    ``partial``: why the run is incomplete ("" = it is complete); ``faults``: input faults handled.
    The file is replaced in one step (written beside it, then renamed)."""
    data = build(result_bag, source, stamps)
    if partial:
        data["partial"] = partial
    if faults:
        data["faults"] = {**faults, **data.get("faults", {})}
    out = Path(out_path)
    tmp = out.with_name(f".{out.name}.tmp")
    tmp.write_text(json.dumps(data, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    tmp.replace(out)
    return data


def input_stamps(input_bag: str | Path, start_offset: float = 0.0) -> list[int]:
    """Header stamps of the input images (the frame index of swing.json)."""
    with BagReader(input_bag) as r:
        start = r.start_ns + int(start_offset * 1e9) if start_offset > 0 else None
        out = []
        for _, _, t, data in r.messages([contract.IMAGE.name], start_ns=start):
            hs = cdr_header_stamp(data)
            out.append(hs if hs is not None else t)
    return sorted(out)
