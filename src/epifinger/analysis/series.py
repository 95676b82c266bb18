"""Frames and trajectories as pandas DataFrames: per element, per cell, over time, per tag.

The methods :meth:`epifinger.analysis.frame.Frame.to_dataframe`,
:meth:`epifinger.analysis.frames.Trajectory.to_dataframe`,
:meth:`epifinger.analysis.frames.Trajectory.series`,
:meth:`epifinger.analysis.frames.Trajectory.follow` and
:meth:`epifinger.analysis.frames.Trajectory.lineage` call the functions here (the table of one
frame, :func:`frame_dataframe`, lives with the frame in :mod:`.frame` and is re-exported here).

Columns, in simulation units (l0, t0, F0) and simulation coordinates (the bottom wall at y = 0):

- ``time``: t0 since the release (negative in ``prepare.gsd``); ``step``: the engine step.
- ``frame``: the frame index in the trajectory (tables of several frames only).
- ``element``: the row of the element in its frame (per element).
- ``cell``: the row of the cell in its frame, ``element // 2``; rows change between frames.
- ``tag``: the cell's tag (``log/particles/cell``). It stays with a cell across frames; a
  dividing cell keeps it and the new daughter gets a new one.
- ``parent``: the tag of the cell's mother (``log/particles/parent``): for a daughter, the cell
  it divided from; -1 for a cell of the initial tissue (or a trajectory written before the
  lineage was recorded). A cell keeps its parent when it divides itself.
- ``type``: ``regular``, ``boundary`` or ``leader`` (a pandas categorical); ``typeid``: 0, 1, 2.
- ``x``, ``y``: the element's position, or the cell's centre (the midpoint of its elements) [l0].
- ``vx``, ``vy``: the element's velocity, or the mean of the cell's two [l0/t0].
- ``Tx``, ``Ty``: the traction T = xi v - m (the force on the substrate) of the element, or the
  sum over the cell's two elements [F0].
- ``g``: the graded value g(d) of the element, or the mean of the two (dimensionless, in
  [0, 1]): 1 for a leader, decaying away from it, 0 out of every leader's reach.
- ``front_element``: (per element) the front element of a motile cell (``log/particles/front``;
  not the front h(x) of the sheet, which is ``FrontAnalysis.front``); ``motile``: the cell is
  motile.
- ``length``: (per cell) l, the distance between the two elements (the minimum image across a
  periodic seam) [l0]; below 0.1 l0 the cell has collapsed.
- ``orientation``: (per cell) the angle of front minus rear element from +x, in (-pi, pi]
  [rad] (the front is the flagged element of a motile cell; a cell without the flag takes its
  first element, so its polarity is not recorded); ``nan`` for a cell of length 0.
- ``nematic_angle``: (per cell) the cell's axis, ``orientation`` modulo pi, in (-pi/2, pi/2]
  [rad] (:mod:`epifinger.analysis.shape`).

:func:`follow_cell` adds, per row:

- ``born``: the cell was born (by the division of ``parent``) since the previous frame used
  (for the first frame used, since the frame before it);
- ``divided``: the cell divided over the same interval (a bool). The tag stays with the daughter
  that holds the mother's first element, whose centre is then about half the mother's length
  from the mother's: the track's step into a ``divided`` row is that jump, not a motion;
- ``daughters``: the tags of the daughters born to the cell over that interval (a tuple, in
  birth order; empty where ``divided`` is False; more than one only if the interval is long);
- ``generation`` (with ``lineage=True``): divisions between this cell and the one followed: 0
  the cell, 1 its daughters, 2 their daughters, ..., -1 its mother, -2 her mother, ...

pandas is imported inside the functions.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Iterable

import numpy as np

from .frame import _cell_parents, _check_per, _typeid_cells, frame_dataframe, frame_from_arrays
from .front import analyze_front

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["frame_dataframe", "trajectory_dataframe", "front_series", "follow_cell",
           "lineage_table", "SERIES_COLUMNS"]

#: Columns of :func:`front_series`, after ``time`` and ``step``.
SERIES_COLUMNS = (
    "n_cells", "leaders", "sheet_cells", "baseline", "front_std", "n_fingers",
    "finger_length", "finger_width", "detached_cells", "detached_small", "detached_clusters",
    "clusters_with_leader", "protrusions_per_100",
)


def _frame_indices(traj, every: int, frames: Iterable[int] | None) -> list[int]:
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


def trajectory_dataframe(traj, per: str = "cell", *, every: int = 1,
                         frames: Iterable[int] | None = None) -> pd.DataFrame:
    """Several frames in one long table, with a ``frame`` column in front.

    Parameters
    ----------
    traj : Trajectory
        An open trajectory (:class:`epifinger.analysis.frames.Trajectory`).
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
    return frame_from_arrays(np.zeros((0, 2)), np.zeros((0, 2)), 1.0, 1.0)


def _leaders_so_far(traj) -> list[set]:
    """Tags that were leaders in any frame up to each frame (inclusive)."""
    seen: set = set()
    out = []
    for _, cid, lead in _typeid_cells(traj):
        seen = seen | set(cid[lead].tolist())
        out.append(seen)
    return out


def front_series(traj, *, every: int = 1, frames: Iterable[int] | None = None,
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


def lineage_table(traj) -> pd.DataFrame:
    """Every cell seen in a trajectory with its mother: the family tree as a table.

    Reads three chunks per frame (the count, the tags and the parents), not the particles.

    Parameters
    ----------
    traj : Trajectory
        An open trajectory (:class:`epifinger.analysis.frames.Trajectory`).

    Returns
    -------
    pandas.DataFrame
        One row per tag, in tag order (a mother's tag is below her daughters'): ``tag``;
        ``parent``, the mother's tag (-1: a cell of the initial tissue, or a trajectory that
        does not record it); ``first_frame`` and ``first_time`` [t0], the first frame holding
        the cell; ``born``, True when it appeared after the first frame (it was born by the
        division of ``parent`` between frames ``first_frame - 1`` and ``first_frame``);
        ``daughters``, the tags of the daughters born to it in the trajectory (a tuple, in
        birth order), and ``n_daughters``, how many.
    """
    import pandas as pd

    seen = np.zeros(0, np.int64)
    tags, parents, firsts = [], [], []
    for k, (tag, par) in enumerate(_cell_parents(traj.path, traj.file_frames)):
        new = ~np.isin(tag, seen)
        if new.any():
            tags.append(tag[new])
            parents.append(par[new])
            firsts.append(np.full(int(new.sum()), k, np.int64))
            seen = np.union1d(seen, tag[new])
    tag = np.concatenate(tags) if tags else np.zeros(0, np.int64)
    par = np.concatenate(parents) if parents else np.zeros(0, np.int64)
    first = np.concatenate(firsts) if firsts else np.zeros(0, np.int64)
    order = np.argsort(tag, kind="stable")
    times = np.asarray(traj.times)
    df = pd.DataFrame({
        "tag": tag[order],
        "parent": par[order],
        "first_frame": first[order],
        "first_time": times[first[order]] if first.size else np.zeros(0),
        "born": first[order] > 0,
    })
    kids: dict = {}
    born = df[df.born].sort_values(["first_frame", "tag"], kind="stable")
    for t, p in zip(born.tag.tolist(), born.parent.tolist()):
        kids.setdefault(p, []).append(t)
    df["daughters"] = [tuple(kids.get(t, ())) for t in df.tag.tolist()]
    df["n_daughters"] = np.array([len(d) for d in df.daughters], np.int64)
    return df


def follow_cell(traj, tag: int, per: str = "cell", *, every: int = 1,
                frames: Iterable[int] | None = None, lineage: bool = False) -> pd.DataFrame:
    """Follow one cell by its tag through the frames, and with ``lineage`` through its line.

    The row order of cells changes between frames (spatial sorting); the tag
    (``log/particles/cell``) does not. A cell that divides keeps its tag with the daughter that
    holds its first element; the other daughter gets a new tag and the cell's tag as its
    ``parent``. So the track of a tag goes on through its divisions, following that daughter:
    the row after each one says so (``divided`` True, ``daughters`` the new daughters' tags),
    and the new daughter's own track starts there (``born``).

    At a division the followed centre jumps: the mother's centre is the midpoint of her two
    elements, the daughter's the midpoint of her first element and a new element placed near
    it, about half the mother's length l away (so the jump is about l / 2, up to half a cell).
    The jump is in the track, marked, not smoothed away: leave the ``divided`` rows out of a
    displacement, e.g. ``df.x.diff().where(~df.divided)``, or split the track there.

    With ``lineage=True`` the table holds the whole line through the cell, as one follows a
    cell through a movie: the track of its mother up to the cell's birth, of her mother up to
    hers, and so on back to the first frame (``generation`` -1, -2, ...), the cell's own track
    (0), and the tracks of all its descendants, daughters (1), their daughters (2), and so on
    to the last frame. Its sisters (the mother's track after the birth, and her other
    daughters) are not in it. ``df[df.tag == t]`` is one branch; ``parent`` draws the tree.

    Parameters
    ----------
    traj : Trajectory
        An open trajectory (:class:`epifinger.analysis.frames.Trajectory`).
    tag : int
        The cell's tag (the ``tag`` column of :func:`frame_dataframe`).
    per : {"cell", "element"}
        One row per frame and cell, or two (its elements).
    every : int
        Use every ``every``-th frame (ignored when ``frames`` is given).
    frames : iterable of int, optional
        The frame indices to use.
    lineage : bool
        The cell's line (above) instead of the cell alone.

    Returns
    -------
    pandas.DataFrame
        The rows of :func:`frame_dataframe` of the cell (or its line) in every frame where it
        exists, with a ``frame`` column in front, in frame order (within a frame by
        generation, then tag), and the columns ``born`` (the cell was born since the previous
        frame used), ``divided`` (it divided since the previous frame used: its centre jumped,
        above), ``daughters`` (the tags of the daughters born since then, a tuple) and, with
        ``lineage``, ``generation``.  For the first frame used, "since the previous frame"
        means since the frame before it in the trajectory.

    Raises
    ------
    KeyError
        No cell has this tag in the frames used.
    """
    import pandas as pd

    _check_per(per)
    tag = int(tag)
    tree = lineage_table(traj)
    first = dict(zip(tree.tag.tolist(), tree.first_frame.tolist()))
    parent = dict(zip(tree.tag.tolist(), tree.parent.tolist()))
    # tag -> (generation, the frame before which its rows belong to the line; None: all)
    members: dict = {tag: (0, None)}
    if lineage and tag in first:
        child, gen = tag, 0
        while parent.get(child, -1) in first and first[child] > 0:
            gen -= 1
            members[parent[child]] = (gen, first[child])
            child = parent[child]
        for t, p in zip(tree.tag.tolist(), tree.parent.tolist()):  # mothers come first
            if p in members and members[p][0] >= 0 and t not in members:
                members[t] = (members[p][0] + 1, None)
    births = tree.loc[tree.born, ["tag", "parent", "first_frame"]].sort_values(
        ["first_frame", "tag"], kind="stable")  # in birth order
    born_at = pd.Series(tree.first_frame.where(tree.born, -1).to_numpy(), index=tree.tag)
    idx = _frame_indices(traj, every, frames)
    used = sorted(set(idx))
    before = {k: (used[i - 1] if i else k - 1) for i, k in enumerate(used)}
    parts = []
    for k in idx:
        want = [t for t, (_, upto) in members.items() if upto is None or k < upto]
        fr = traj[k]
        rows = np.flatnonzero(np.isin(fr.cell_id, want))
        if rows.size == 0:
            continue
        df = frame_dataframe(fr, per)
        df = df.iloc[rows if per == "element" else np.unique(rows // 2)].copy()
        lo = before[k]
        b = df.tag.map(born_at).fillna(-1).to_numpy()
        df["born"] = (b > lo) & (b <= k)
        new = births[(births.first_frame > lo) & (births.first_frame <= k)]
        kids: dict = {}
        for t, p in zip(new.tag.tolist(), new.parent.tolist()):
            kids.setdefault(p, []).append(t)
        daughters = [tuple(kids.get(t, ())) for t in df.tag.tolist()]
        df["divided"] = np.array([len(d) > 0 for d in daughters], bool)
        df["daughters"] = daughters
        if lineage:
            df["generation"] = df.tag.map({t: g for t, (g, _) in members.items()}).astype(
                np.int64)
            df = df.sort_values(["generation", "tag"], kind="stable")
        df.insert(0, "frame", np.full(len(df), k, np.int64))
        parts.append(df)
    if not parts:
        raise KeyError(f"no cell with tag {tag} in the frames of {traj.path}")
    return pd.concat(parts, ignore_index=True)
