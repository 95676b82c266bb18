"""``epifinger compare A B``: are two trajectories the same, frame by frame, bit for bit?

Two runs of one configuration, seed and strip give the same trajectory whether they ran in one
go, were resumed after a ``kill -9`` or were branched (docs/OUTPUT.md).  :func:`compare` reads
both GSD files chunk by chunk (``gsd.fl``, no interpretation) and compares, in every frame,
every chunk the writer stores: ``configuration/step``, ``box``, ``dimensions``,
``particles/N``, ``position``, ``velocity``, ``types``, ``typeid``, ``bonds/*`` (the cable's
links), and every ``log/*`` chunk (time, cell tags, parents, traction, g, divisions, ...).  A
chunk absent from a frame has the value of frame 0 (the HOOMD rule, as ``gsd.hoomd`` reads
it), so two files that say the same thing in different ways (one writes a chunk equal to
frame 0's, the other leaves it out) compare equal; the values are compared as bytes, with their
dtype and shape, so -0.0 and 0.0 differ and NaN equals NaN.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

__all__ = ["Difference", "compare", "trajectory_path"]


@dataclass
class Difference:
    """The first difference of two trajectories (None of :func:`compare` when they are equal).

    ``frame`` (index), ``time`` and ``step`` (of A's frame; None if unknown), ``field`` (the
    chunk's name, or ``frames`` when the files hold different numbers of frames), ``what`` (in
    words), ``n_differ`` (rows that differ: particles, bonds, divisions; None when the shapes
    differ), ``n_rows`` (rows in A), ``max_abs`` (largest absolute difference of a numeric chunk
    of equal shapes; None otherwise).
    """

    frame: int
    time: float | None
    step: int | None
    field: str
    what: str
    n_differ: int | None = None
    n_rows: int | None = None
    max_abs: float | None = None

    def line(self) -> str:
        """One line for the user."""
        when = []
        if self.time is not None:
            when.append(f"t = {self.time:g} t0")
        if self.step is not None:
            when.append(f"step {self.step}")
        at = f"frame {self.frame}" + (f" ({', '.join(when)})" if when else "")
        out = f"{at}: {self.field}: {self.what}"
        if self.n_differ is not None:
            out += f"; {self.n_differ} of {self.n_rows} rows differ"
        if self.max_abs is not None:
            out += f", max |difference| {self.max_abs:.6g}"
        return out


def trajectory_path(path: str | os.PathLike) -> Path:
    """``path`` itself if it is a file, else ``path/trajectory.gsd`` (FileNotFoundError if
    neither exists)."""
    p = Path(path)
    if p.is_file():
        return p
    if not p.exists():
        raise FileNotFoundError(f"no such file or folder: {p}")
    t = p / "trajectory.gsd"
    if not t.is_file():
        hint = f"; its frames are in {p / 'prepare.gsd'}" if (p / "prepare.gsd").is_file() else ""
        raise FileNotFoundError(f"no trajectory in {p} (expected {t}){hint}")
    return t


class _Chunks:
    """The chunks of one GSD file, with the HOOMD rule for absent ones."""

    def __init__(self, path: Path):
        import gsd.fl

        self.f = gsd.fl.open(str(path), "r")
        self.names = sorted(self.f.find_matching_chunk_names(""))
        self.nframes = self.f.nframes

    def get(self, frame: int, name: str):
        for k in (frame, 0):
            if self.f.chunk_exists(frame=k, name=name):
                return np.asarray(self.f.read_chunk(frame=k, name=name))
        return None

    def scalar(self, frame: int, name: str):
        v = self.get(frame, name)
        return None if v is None or v.size == 0 else v.reshape(-1)[0].item()

    def close(self):
        self.f.close()


def _differ(name: str, a, b) -> tuple[str, int | None, int | None, float | None] | None:
    """How chunk values ``a`` and ``b`` differ, or None when they are the same bytes."""
    if a is None and b is None:
        return None
    if a is None or b is None:
        which = "A" if a is None else "B"
        return (f"absent from {which}", None, None, None)
    if a.dtype != b.dtype:
        return (f"dtype {a.dtype} in A, {b.dtype} in B", None, None, None)
    if a.shape != b.shape:
        return (f"shape {a.shape} in A, {b.shape} in B", None, None, None)
    if a.tobytes() == b.tobytes():
        return None
    rows = a.reshape(len(a), -1) if a.ndim else a.reshape(1, -1)
    rows_b = b.reshape(len(b), -1) if b.ndim else b.reshape(1, -1)
    if a.dtype.kind in "biuf" and rows.size:
        ra = rows.view(np.uint8).reshape(len(rows), -1)
        rb = rows_b.view(np.uint8).reshape(len(rows_b), -1)
        n = int(np.any(ra != rb, axis=1).sum())
        with np.errstate(invalid="ignore", over="ignore"):
            d = np.abs(rows.astype(np.float64) - rows_b.astype(np.float64))
        m = float(np.nanmax(d)) if np.isfinite(d).any() else float("nan")
        return ("values differ", n, len(rows), m)
    return ("values differ", None, None, None)


def _decoded_types(ch: _Chunks, frame: int, name: str):
    v = ch.get(frame, name)
    if v is None:
        return None
    return [bytes(r).rstrip(b"\0").decode(errors="replace") for r in v.reshape(len(v), -1)]


def compare(a: str | os.PathLike, b: str | os.PathLike) -> Difference | None:
    """The first difference between the trajectories ``a`` and ``b`` (run folders or GSD
    files), or None when every frame holds the same chunks with the same bytes.

    Frames are compared in order; within a frame the chunks in the order of their names
    (``bonds/...``, ``configuration/...``, ``log/...``, ``particles/...``), ``particles/types``
    and ``bonds/types`` shown as names.  When one file has more frames, the difference is at the
    first frame the other lacks (``field`` = ``frames``).
    """
    pa, pb = trajectory_path(a), trajectory_path(b)
    A, B = _Chunks(pa), _Chunks(pb)
    try:
        names = sorted(set(A.names) | set(B.names))
        for k in range(min(A.nframes, B.nframes)):
            t = A.scalar(k, "log/time")
            s = A.scalar(k, "configuration/step")
            s = int(s) if s is not None else None
            for name in names:
                va, vb = A.get(k, name), B.get(k, name)
                d = _differ(name, va, vb)
                if d is None:
                    continue
                what, n, rows, m = d
                if name.endswith("/types") and va is not None and vb is not None:
                    what = (f"{_decoded_types(A, k, name)} in A, {_decoded_types(B, k, name)} "
                            "in B")
                    n = rows = m = None
                return Difference(k, t, s, name, what, n, rows, m)
        if A.nframes != B.nframes:
            k = min(A.nframes, B.nframes)
            longer = A if A.nframes > B.nframes else B
            t = longer.scalar(k, "log/time")
            s = longer.scalar(k, "configuration/step")
            return Difference(k, t, int(s) if s is not None else None, "frames",
                              f"A has {A.nframes} frames, B {B.nframes}; the first {k} are "
                              "equal")
        return None
    finally:
        A.close()
        B.close()


def compare_json(a, b, diff: Difference | None, nframes: int) -> str:
    """The JSON line of ``epifinger compare --json``."""
    return json.dumps({"a": str(a), "b": str(b), "equal": diff is None, "frames": nframes,
                       "difference": None if diff is None else asdict(diff)})


def frame_count(path) -> int:
    import gsd.fl

    with gsd.fl.open(str(trajectory_path(path)), "r") as f:
        return int(f.nframes)
