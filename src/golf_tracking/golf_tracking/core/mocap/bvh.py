"""BVH (Biovision hierarchy) reader.

Reads the hierarchy (joint names, parents, offsets, channel lists, End Sites) and the motion block
(one row of channel values per frame) of a BVH file, accepting CRLF or LF line endings and any
indentation. Values are returned exactly as stored (file units, degrees); mapping a rig onto the
canonical skeleton (units, axes, rest pose) is :mod:`golf_tracking.core.mocap.skeleton`'s job.

Rotation convention: a joint with rotation channels ``Zrotation Xrotation Yrotation`` has the local
rotation ``R = Rz(z) @ Rx(x) @ Ry(y)`` (intrinsic axes in channel order), and maps child offsets from
the child's frame into the parent's: ``p_child = p_joint + W_joint @ offset_child``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.mocap.errors import MocapError

__all__ = ["BvhError", "BvhJoint", "BvhMotion", "parse_bvh", "read_bvh"]

_ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
_POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")


@dataclass
class _Pending:
    name: str
    parent: int
    end: bool
    offset: list[float] | None = None
    channels: tuple[str, ...] = ()


class BvhError(MocapError):
    """A BVH file is malformed; the message names the file, line and what was wrong."""


@dataclass(frozen=True)
class BvhJoint:
    """One node of the hierarchy.

    name: joint name (End Sites are named ``<parent>_end``).
    parent: index of the parent joint, -1 for the root.
    offset: (3,) float64, file units, in the parent's frame.
    channels: channel names in file order (empty for End Sites).
    is_end_site: True for End Site leaves.
    """

    name: str
    parent: int
    offset: FloatArray
    channels: tuple[str, ...]
    is_end_site: bool = False


@dataclass(frozen=True)
class BvhMotion:
    """A parsed BVH file.

    joints: hierarchy in file (depth-first) order; parents precede children.
    frame_time: seconds per frame.
    values: (F, C) float64 channel values, file units / degrees, channels in hierarchy order.
    channel_start: (J,) int, column of each joint's first channel in ``values`` (-1 if none).
    source: file path or a label.
    """

    joints: tuple[BvhJoint, ...]
    frame_time: float
    values: FloatArray
    channel_start: NDArray[np.int64]
    source: str = ""

    @property
    def num_frames(self) -> int:
        return int(self.values.shape[0])

    @property
    def frame_rate(self) -> float:
        """Frames per second."""
        return 1.0 / self.frame_time

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    def index(self, name: str) -> int:
        """Index of a joint by name; raises KeyError naming the joint and the file."""
        for i, j in enumerate(self.joints):
            if j.name == name:
                return i
        raise KeyError(f"joint {name!r} not in BVH {self.source!r}")

    def channel_values(self, joint: int) -> dict[str, FloatArray]:
        """Channel name -> (F,) values of one joint."""
        j = self.joints[joint]
        start = int(self.channel_start[joint])
        return {c: self.values[:, start + k] for k, c in enumerate(j.channels)}

    def local_rotations(self) -> FloatArray:
        """(F, J, 3, 3) float64 local rotation matrices in the file's axes (identity without channels)."""
        f = self.num_frames
        out = np.tile(np.eye(3), (f, len(self.joints), 1, 1))
        for i, j in enumerate(self.joints):
            rot = [c for c in j.channels if c in _ROTATION_CHANNELS]
            if not rot:
                continue
            start = int(self.channel_start[i])
            cols = [start + j.channels.index(c) for c in rot]
            seq = "".join(c[0] for c in rot)  # upper case = intrinsic, matches BVH semantics
            out[:, i] = Rotation.from_euler(seq, self.values[:, cols], degrees=True).as_matrix()
        return out

    def root_positions(self) -> FloatArray:
        """(F, 3) float64 root translation channels, file units (root offset added)."""
        root = self.joints[0]
        ch = self.channel_values(0)
        pos = np.tile(root.offset, (self.num_frames, 1))
        for axis, c in enumerate(_POSITION_CHANNELS):
            if c in ch:
                pos[:, axis] += ch[c]
        return pos


def read_bvh(path: str | Path) -> BvhMotion:
    """Read a BVH file from disk (CRLF or LF); raises BvhError / FileNotFoundError."""
    p = Path(path)
    text = p.read_text(encoding="ascii", errors="replace")
    return parse_bvh(text, source=str(p))


def parse_bvh(text: str, source: str = "<string>") -> BvhMotion:
    """Parse BVH text. See :class:`BvhMotion`; raises BvhError naming ``source`` and the line."""
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    hierarchy, i = _read_hierarchy(lines, source)
    frame_time, values = _read_motion(lines, i, source, hierarchy.n_channels)
    return BvhMotion(
        joints=tuple(hierarchy.joints),
        frame_time=frame_time,
        values=values,
        channel_start=np.asarray(hierarchy.starts, dtype=np.int64),
        source=source,
    )


class _Hierarchy:
    """The joints of a BVH HIERARCHY block read so far, one line at a time."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.joints: list[BvhJoint] = []
        self.starts: list[int] = []  # first channel of each joint, -1 without channels
        self.n_channels = 0
        self.stack: list[int] = []  # open joints
        self.pending: _Pending | None = None  # joint whose block is being read
        self.line = 0  # index of the line being read

    def err(self, msg: str) -> BvhError:
        return BvhError(f"{self.source}:{self.line + 1}: {msg}")

    def flush(self) -> None:
        """Append the pending joint (its OFFSET and CHANNELS read) and open it."""
        pending = self.pending
        if pending is None:
            return
        if pending.offset is None:
            raise self.err(f"joint {pending.name!r} has no OFFSET")
        chans = pending.channels
        self.joints.append(
            BvhJoint(
                name=pending.name,
                parent=pending.parent,
                offset=np.asarray(pending.offset, dtype=np.float64),
                channels=chans,
                is_end_site=pending.end,
            )
        )
        self.starts.append(self.n_channels if chans else -1)
        self.n_channels += len(chans)
        self.stack.append(len(self.joints) - 1)
        self.pending = None

    def read(self, tok: list[str]) -> bool:
        """Take one non-empty line split into tokens; True at ``MOTION`` (the hierarchy is closed)."""
        key = tok[0]
        if key in ("ROOT", "JOINT"):
            if key == "ROOT" and (self.joints or self.stack or self.pending):
                raise self.err("more than one ROOT")
            if len(tok) < 2:
                raise self.err(f"{key} without a name")
            self.flush()
            parent = self.stack[-1] if self.stack else -1
            self.pending = _Pending(" ".join(tok[1:]), parent, False)
        elif key == "End":
            self.flush()
            if not self.stack:
                raise self.err("End Site outside a joint")
            parent = self.stack[-1]
            self.pending = _Pending(self.joints[parent].name + "_end", parent, True)
        elif key == "{":
            if self.pending is None:
                raise self.err("'{' without a joint")
        elif key == "}":
            self.flush()
            if not self.stack:
                raise self.err("unbalanced '}'")
            self.stack.pop()
        elif key == "OFFSET":
            self._offset(tok)
        elif key == "CHANNELS":
            self._channels(tok)
        elif key == "MOTION":
            if self.stack or self.pending is not None:
                raise self.err("MOTION before the hierarchy was closed")
            return True
        else:
            raise self.err(f"unexpected {key!r} in HIERARCHY")
        return False

    def _offset(self, tok: list[str]) -> None:
        if self.pending is None or len(tok) != 4:
            raise self.err("OFFSET needs 3 numbers inside a joint")
        try:
            self.pending.offset = [float(v) for v in tok[1:]]
        except ValueError:
            raise self.err(f"bad OFFSET {' '.join(tok[1:])!r}") from None

    def _channels(self, tok: list[str]) -> None:
        if self.pending is None or self.pending.end:
            raise self.err("CHANNELS outside a joint")
        try:
            n = int(tok[1])
        except (IndexError, ValueError):
            raise self.err("CHANNELS needs a count") from None
        chans = tok[2:]
        if len(chans) != n:
            raise self.err(f"CHANNELS says {n} but lists {len(chans)}")
        for c in chans:
            if c not in _ROTATION_CHANNELS + _POSITION_CHANNELS:
                raise self.err(f"unknown channel {c!r}")
        self.pending.channels = tuple(chans)


def _read_hierarchy(lines: list[str], source: str) -> tuple[_Hierarchy, int]:
    """The hierarchy of a BVH file's ``lines`` and the index of its ``MOTION`` line."""
    h = _Hierarchy(source)
    i = 0
    while i < len(lines) and not lines[i].strip():
        i += 1
    h.line = i
    if i >= len(lines) or lines[i].strip() != "HIERARCHY":
        raise h.err("expected 'HIERARCHY'")
    i += 1
    while i < len(lines):
        h.line = i
        tok = lines[i].split()
        if tok and h.read(tok):
            break
        i += 1
    else:
        h.line = i
        raise h.err("no MOTION section")
    if not h.joints:
        raise h.err("empty hierarchy")
    return h, i


def _read_motion(lines: list[str], i: int, source: str, n_channels: int) -> tuple[float, FloatArray]:
    """Frame time (s) and the (F, n_channels) values of the motion block after the ``MOTION`` line
    ``lines[i]``."""

    def err(msg: str) -> BvhError:
        return BvhError(f"{source}:{i + 1}: {msg}")

    i += 1
    frames_line = lines[i].split() if i < len(lines) else []
    if len(frames_line) != 2 or frames_line[0] != "Frames:":
        raise err("expected 'Frames: N'")
    n_frames = int(frames_line[1])
    i += 1
    ft = lines[i].split() if i < len(lines) else []
    if len(ft) != 3 or ft[:2] != ["Frame", "Time:"]:
        raise err("expected 'Frame Time: T'")
    frame_time = float(ft[2])
    if not frame_time > 0:
        raise err(f"frame time must be > 0, got {frame_time}")
    i += 1
    rows = [ln for ln in lines[i:] if ln.strip()]
    if len(rows) != n_frames:
        raise BvhError(f"{source}: header says {n_frames} frames but {len(rows)} motion lines follow")
    try:
        values = np.array([r.split() for r in rows], dtype=np.float64)
    except ValueError as e:
        raise BvhError(f"{source}: motion data is not a rectangular table of numbers ({e})") from None
    if n_frames == 0:
        values = np.zeros((0, n_channels))
    if values.ndim != 2 or values.shape[1] != n_channels:
        raise BvhError(f"{source}: motion rows have {values.shape[-1]} values, hierarchy has "
                       f"{n_channels} channels")
    return frame_time, values
