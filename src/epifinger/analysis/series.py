"""Frames and trajectories as pandas DataFrames: per element, per cell, over time, per tag.

The methods :meth:`epifinger.analysis.frames.Frame.to_dataframe`,
:meth:`epifinger.analysis.frames.Trajectory.to_dataframe`,
:meth:`epifinger.analysis.frames.Trajectory.series` and
:meth:`epifinger.analysis.frames.Trajectory.follow` call the functions here.

Columns, in simulation units (l0, t0, F0) and simulation coordinates (the bottom wall at y = 0):

- ``time``: t0 since the release (negative in ``prepare.gsd``); ``step``: the engine step.
- ``frame``: the frame index in the trajectory (tables of several frames only).
- ``element``: the row of the element in its frame (per element).
- ``cell``: the row of the cell in its frame, ``element // 2``; rows change between frames.
- ``tag``: the cell's tag (``log/particles/cell``). It stays with a cell across frames; a
  dividing cell keeps it and the new daughter gets a new one.
- ``type``: ``regular``, ``boundary`` or ``leader`` (a pandas categorical); ``typeid``: 0, 1, 2.
- ``x``, ``y``: the element's position, or the cell's centre (the midpoint of its elements) [l0].
- ``vx``, ``vy``: the element's velocity, or the mean of the cell's two [l0/t0].
- ``Tx``, ``Ty``: the traction T = xi v - m (the force on the substrate) of the element, or the
  sum over the cell's two elements [F0].
- ``g``: the graded follower value of the element, or the mean of the two.
- ``front``: (per element) the front element of a motile cell; ``motile``: the cell is motile.
- ``length``: (per cell) l, the distance between the two elements [l0].

pandas is imported inside the functions.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Iterable

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

    from .frames import Frame, Trajectory

__all__ = ["frame_dataframe", "trajectory_dataframe", "front_series", "follow_cell",
           "SERIES_COLUMNS"]

#: Columns of :func:`front_series`, after ``time`` and ``step``.
SERIES_COLUMNS = (
    "n_cells", "leaders", "sheet_cells", "baseline", "front_std", "n_fingers",
    "finger_length", "finger_width", "detached_cells", "detached_small", "detached_clusters",
    "clusters_with_leader", "protrusions_per_100",
)

_PER = ("element", "cell")


def _check_per(per: str) -> None:
    if per not in _PER:
        raise ValueError(f"per={per!r}: expected 'element' or 'cell'")


def _types(typeid: np.ndarray):
    import pandas as pd

    from .frames import TYPE_NAMES

    return pd.Categorical.from_codes(np.asarray(typeid, np.int64), categories=list(TYPE_NAMES))


def frame_dataframe(frame: Frame, per: str = "element") -> pd.DataFrame:
    """One frame as a table: one row per element or per cell.

    Parameters
    ----------
    frame : Frame
        A frame of a trajectory (:class:`~epifinger.analysis.frames.Frame`).
    per : {"element", "cell"}
        One row per element (``2 n_cells`` rows, in the frame's row order) or per cell.

    Returns
    -------
    pandas.DataFrame
        Per element: ``time, step, element, cell, tag, type, typeid, x, y, vx, vy, Tx, Ty, g,
        front, motile``. Per cell: ``time, step, cell, tag, type, typeid, x, y, vx, vy, Tx,
        Ty, g, motile, length`` (see the module docstring for the meaning and units).

    Raises
    ------
    ValueError
        ``per`` is neither ``"element"`` nor ``"cell"``.
    """
    import pandas as pd

    _check_per(per)
    n = frame.n_elements
    if per == "element":
        data = {
            "time": np.full(n, frame.time),
            "step": np.full(n, frame.step, np.int64),
            "element": np.arange(n, dtype=np.int64),
            "cell": np.arange(n, dtype=np.int64) // 2,
            "tag": frame.cell_id.astype(np.int64),
            "type": _types(frame.typeid),
            "typeid": frame.typeid.astype(np.int64),
            "x": frame.pos[:, 0],
            "y": frame.pos[:, 1],
            "vx": frame.vel[:, 0],
            "vy": frame.vel[:, 1],
            "Tx": frame.traction[:, 0],
            "Ty": frame.traction[:, 1],
            "g": frame.g,
            "front": frame.front.astype(bool),
            "motile": frame.motile.astype(bool),
        }
        return pd.DataFrame(data)
    c = frame.n_cells
    centre = frame.cell_centre
    vel = frame.cell_velocity
    trac = frame.traction[0::2] + frame.traction[1::2]
    d = frame.p1 - frame.p2
    ct = frame.cell_type
    data = {
        "time": np.full(c, frame.time),
        "step": np.full(c, frame.step, np.int64),
        "cell": np.arange(c, dtype=np.int64),
        "tag": frame.cell_id[0::2].astype(np.int64),
        "type": _types(ct),
        "typeid": ct.astype(np.int64),
        "x": centre[:, 0],
        "y": centre[:, 1],
        "vx": vel[:, 0],
        "vy": vel[:, 1],
        "Tx": trac[:, 0],
        "Ty": trac[:, 1],
        "g": frame.cell_g,
        "motile": (frame.motile[0::2] | frame.motile[1::2]).astype(bool),
        "length": np.hypot(d[:, 0], d[:, 1]),
    }
    return pd.DataFrame(data)


def _frame_indices(traj: Trajectory, every: int, frames: Iterable[int] | None) -> list[int]:
    n = len(traj)
    if frames is not None:
        idx = [int(k) + n if int(k) < 0 else int(k) for k in frames]
        for k in idx:
            if not 0 <= k < n:
                raise IndexError(f"frame {k} out of range (trajectory has {n} frames)")
        return idx
    if int(every) < 1:
        raise ValueError(f"every={every!r}: must be a positive integer")
    return list(range(0, n, int(every)))


def trajectory_dataframe(traj: Trajectory, per: str = "cell", *, every: int = 1,
                         frames: Iterable[int] | None = None) -> pd.DataFrame:
    """Several frames in one long table, with a ``frame`` column in front.

    Parameters
    ----------
    traj : Trajectory
        An open trajectory.
    per : {"cell", "element"}
        Rows per cell (default) or per element, as :func:`frame_dataframe`.
    every : int
        Use every ``every``-th frame (ignored when ``frames`` is given).
    frames : iterable of int, optional
        The frame indices to use (negative counts from the end).

    Returns
    -------
    pandas.DataFrame
        The tables of :func:`frame_dataframe` of the frames, stacked, with ``frame`` first.
        Select a time with ``df[df.time == t]``, a cell with ``df[df.tag == k]``.
    """
    import pandas as pd

    _check_per(per)
    parts = []
    for k in _frame_indices(traj, every, frames):
        df = frame_dataframe(traj[k], per)
        df.insert(0, "frame", np.full(len(df), k, np.int64))
        parts.append(df)
    if not parts:
        return frame_dataframe(_empty_frame(), per).assign(frame=np.zeros(0, np.int64))
    return pd.concat(parts, ignore_index=True)


def _empty_frame():
    from .frames import frame_from_arrays

    return frame_from_arrays(np.zeros((0, 2)), np.zeros((0, 2)), 1.0, 1.0)


def _leaders_so_far(traj: Trajectory) -> list[set]:
    """Tags that were leaders in any frame up to each frame (inclusive)."""
    from .claims import _typeid_cells

    seen: set = set()
    out = []
    for _, cid, lead in _typeid_cells(traj):
        seen = seen | set(cid[lead].tolist())
        out.append(seen)
    return out


def front_series(traj: Trajectory, *, every: int = 1, frames: Iterable[int] | None = None,
                 **front_kw) -> pd.DataFrame:
    """The front and finger numbers of ``epifinger analyze`` at every frame, as a time series.

    Each frame goes through :func:`~epifinger.analysis.front.analyze_front` (the definitions of
    docs/CLAIMS.md, docs/ANALYSIS.md) with the leaders seen up to that frame, as
    ``epifinger analyze`` does, so a row equals ``epifinger.analyze(out, time=t)``.

    Parameters
    ----------
    traj : Trajectory
        An open trajectory.
    every : int
        Use every ``every``-th frame (ignored when ``frames`` is given). A frame of the demo
        takes about 0.2 s.
    frames : iterable of int, optional
        The frame indices to use.
    **front_kw
        Passed to :func:`~epifinger.analysis.front.analyze_front` (``resolution``,
        ``d_max``, ``wall_margin``, ``threshold``, ...).

    Returns
    -------
    pandas.DataFrame
        One row per frame used, indexed by the frame index (``frame``), with columns ``time``,
        ``step``, ``n_cells``, ``leaders`` (leaders now), ``sheet_cells``, ``baseline`` (y_b
        [l0]), ``front_std`` (std(h) outside fingers [l0]), ``n_fingers``, ``finger_length``
        and ``finger_width`` (L_f and W_f of the longest finger [l0]; NaN without one),
        ``detached_cells`` (cells outside the sheet), ``detached_small`` (loose cells and
        chains), ``detached_clusters``, ``clusters_with_leader``, ``protrusions_per_100``.
    """
    import pandas as pd

    from .front import analyze_front

    idx = _frame_indices(traj, every, frames)
    history = _leaders_so_far(traj) if idx else []
    rows = []
    for k in idx:
        fr = traj[k]
        fa = analyze_front(fr, leader_ids=history[k], **front_kw)
        longest = max(fa.fingers, key=lambda f: f.length, default=None)
        parts = fa.parts
        rows.append({
            "frame": k,
            "time": fr.time,
            "step": fr.step,
            "n_cells": fr.n_cells,
            "leaders": int(fr.leader_cells.size),
            "sheet_cells": int(parts.sheet_cells.size),
            "baseline": fa.baseline,
            "front_std": fa.front_std,
            "n_fingers": len(fa.fingers),
            "finger_length": float(longest.length) if longest is not None else np.nan,
            "finger_width": float(longest.width) if longest is not None else np.nan,
            "detached_cells": parts.n_detached_cells,
            "detached_small": parts.count("small"),
            "detached_clusters": parts.count("cluster"),
            "clusters_with_leader": sum(
                1 for c in parts.components if c.kind == "cluster" and c.has_leader),
            "protrusions_per_100": fa.protrusions_per_100(),
        })
    cols = ["frame", "time", "step", *SERIES_COLUMNS]
    df = pd.DataFrame(rows, columns=cols)
    return df.set_index("frame")


def follow_cell(traj: Trajectory, tag: int, per: str = "cell", *, every: int = 1,
                frames: Iterable[int] | None = None) -> pd.DataFrame:
    """Follow one cell by its tag through the frames.

    The row order of cells changes between frames (spatial sorting); the tag
    (``log/particles/cell``) does not. A cell that divides keeps its tag, so its track goes
    on through the division with one of the two daughters; the other gets a new tag.

    Parameters
    ----------
    traj : Trajectory
        An open trajectory.
    tag : int
        The cell's tag (the ``tag`` column of :func:`frame_dataframe`).
    per : {"cell", "element"}
        One row per frame (the cell), or two (its elements).
    every : int
        Use every ``every``-th frame (ignored when ``frames`` is given).
    frames : iterable of int, optional
        The frame indices to use.

    Returns
    -------
    pandas.DataFrame
        The cell's rows of :func:`frame_dataframe` in every frame where it exists, with a
        ``frame`` column in front, in frame order.

    Raises
    ------
    KeyError
        No cell has this tag in the frames used.
    """
    import pandas as pd

    _check_per(per)
    tag = int(tag)
    parts = []
    for k in _frame_indices(traj, every, frames):
        fr = traj[k]
        rows = np.flatnonzero(fr.cell_id == tag)
        if rows.size == 0:
            continue
        df = frame_dataframe(fr, per)
        df = df.iloc[rows if per == "element" else np.unique(rows // 2)]
        df.insert(0, "frame", np.full(len(df), k, np.int64))
        parts.append(df)
    if not parts:
        raise KeyError(f"no cell with tag {tag} in the frames of {traj.path}")
    return pd.concat(parts, ignore_index=True)
