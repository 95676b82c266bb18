"""One trajectory frame as plain arrays in simulation coordinates, and its table.

The floor of the analysis layer: every analysis (Voronoi picture, front, profiles, series) takes
a :class:`Frame`; :mod:`.frames` reads them from a trajectory (:class:`~.frames.Trajectory`).
This module reads and writes one GSD frame of the engine's schema (docs/OUTPUT.md) and imports
nothing else of the package (the cells' orientation of the per-cell table is computed here, by
the functions that :mod:`.shape` offers and documents).

Positions in the file follow the HOOMD convention (box centred at the origin); here they are
shifted to simulation coordinates ``x_sim = x + Lx/2``, ``y_sim = y + Ly/2``: the bottom wall is
``y = 0`` and the sheet grows toward ``+y``.

Elements ``2c`` and ``2c + 1`` form one cell. Cell arrays (``p1``, ``p2``, ...) are indexed by the
row pair, not by ``log/particles/cell`` (the cell id), which is kept in :attr:`Frame.cell_id` for
tracking cells across frames.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

TYPE_REGULAR = 0
TYPE_BOUNDARY = 1
TYPE_LEADER = 2
TYPE_NAMES = ("regular", "boundary", "leader")

__all__ = [
    "Frame",
    "TYPE_REGULAR",
    "TYPE_BOUNDARY",
    "TYPE_LEADER",
    "TYPE_NAMES",
    "frame_dataframe",
    "frame_from_arrays",
    "write_trajectory",
]


@dataclass
class Frame:
    """One trajectory frame as plain arrays in simulation coordinates.

    Attributes
    ----------
    time : float
        Time since release [t0] (negative before).
    step : int
        Engine step.
    Lx, Ly : float
        Box size [l0]; simulation coordinates span ``[0, Lx] x [0, Ly]``.
    periodic_x : bool
        Periodic side boundaries.
    pos : (N, 2) float64
        Element positions [l0].
    vel : (N, 2) float64
        Element velocities [l0/t0].
    typeid : (N,) int
        0 regular, 1 boundary, 2 leader.
    cell_id : (N,) int
        ``log/particles/cell``; equal for the two elements of a cell.
    front_element : (N,) bool
        ``log/particles/front``: the front element of a motile cell (a flag per element; the
        front of the sheet, h(x), is :attr:`FrontAnalysis.front
        <epifinger.analysis.front.FrontAnalysis>`).
    motile : (N,) bool
        Both elements of a motile cell.
    traction : (N, 2) float64
        T = xi v - m [F0].
    g : (N,) float64
        The graded value g(d) in [0, 1] (dimensionless): 1 for a leader's elements (g at
        d = 0), decaying with the distance d from a leader, 0 out of every leader's reach
        (trajectories written before version 0.1.0 hold 0 for a leader).
    divisions : (K, 2) float64
        Centres of the divisions since the previous frame [l0].
    bonds : (M, 2) int
        Element index pairs of cable bonds (empty when none).
    parent : (N,) int
        ``log/particles/parent``: the tag of the cell's mother, equal for its two elements; -1
        for a cell of the initial tissue, or a file that does not record it.
    division_mother, division_daughter : (K,) int
        Per row of ``divisions``: the tag of the dividing cell (which keeps its tag) and of the
        new daughter; -1 where the file does not record them.
    """

    time: float
    step: int
    Lx: float
    Ly: float
    periodic_x: bool
    pos: np.ndarray
    vel: np.ndarray
    typeid: np.ndarray
    cell_id: np.ndarray
    front_element: np.ndarray
    motile: np.ndarray
    traction: np.ndarray
    g: np.ndarray
    divisions: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    bonds: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    parent: np.ndarray | None = None
    division_mother: np.ndarray | None = None
    division_daughter: np.ndarray | None = None

    def __post_init__(self):
        if self.parent is None:
            self.parent = np.full(self.pos.shape[0], -1, np.int64)
        k = len(self.divisions)
        if self.division_mother is None:
            self.division_mother = np.full(k, -1, np.int64)
        if self.division_daughter is None:
            self.division_daughter = np.full(k, -1, np.int64)

    @property
    def front(self) -> np.ndarray:
        """The old name of :attr:`front_element` (kept for older scripts)."""
        return self.front_element

    @property
    def n_elements(self) -> int:
        return int(self.pos.shape[0])

    @property
    def n_cells(self) -> int:
        return int(self.pos.shape[0] // 2)

    @property
    def p1(self) -> np.ndarray:
        """(C, 2) first element of each cell."""
        return self.pos[0::2]

    @property
    def p2(self) -> np.ndarray:
        """(C, 2) second element of each cell, unwrapped next to ``p1`` when periodic in x."""
        p2 = self.pos[1::2].copy()
        if self.periodic_x:
            dx = p2[:, 0] - self.pos[0::2, 0]
            p2[:, 0] -= self.Lx * np.round(dx / self.Lx)
        return p2

    @property
    def cell_type(self) -> np.ndarray:
        """(C,) type of each cell (the larger typeid of its two elements)."""
        return np.maximum(self.typeid[0::2], self.typeid[1::2])

    @property
    def cell_centre(self) -> np.ndarray:
        """(C, 2) cell centres (midpoint of the elements, wrapped into the box if periodic)."""
        c = 0.5 * (self.p1 + self.p2)
        if self.periodic_x:
            c[:, 0] %= self.Lx
        return c

    @property
    def cell_velocity(self) -> np.ndarray:
        """(C, 2) mean velocity of the two elements."""
        return 0.5 * (self.vel[0::2] + self.vel[1::2])

    @property
    def cell_g(self) -> np.ndarray:
        """(C,) mean graded value g of the two elements (1 for a leader)."""
        return 0.5 * (self.g[0::2] + self.g[1::2])

    @property
    def leader_cells(self) -> np.ndarray:
        """Row indices (cell index c) of leader cells."""
        return np.flatnonzero(self.cell_type == TYPE_LEADER)

    @property
    def cell_tag(self) -> np.ndarray:
        """(C,) tag of each cell (``log/particles/cell``), constant across frames."""
        return self.cell_id[0::2]

    @property
    def cell_parent(self) -> np.ndarray:
        """(C,) the tag of each cell's mother (-1: none, or not recorded)."""
        return self.parent[0::2]

    def to_dataframe(self, per: str = "cell"):
        """This frame as a pandas DataFrame: one row per cell by default (as
        :meth:`Trajectory.to_dataframe <epifinger.analysis.frames.Trajectory.to_dataframe>`),
        per element with "element".

        Parameters
        ----------
        per : {"cell", "element"}
            One row per cell (the default: centre, mean velocity, summed traction, mean g,
            length, orientation, nematic angle) or per element (``tag, parent, type, x, y, vx,
            vy, Tx, Ty, g, front_element, motile``, ...).

        Returns
        -------
        pandas.DataFrame
            See :func:`frame_dataframe` (the columns and units are listed in
            :mod:`epifinger.analysis.series`).
        """
        return frame_dataframe(self, per)


# ------------------------------------------------------------------------------ the table

_PER = ("element", "cell")


def _check_per(per: str) -> None:
    if per not in _PER:
        raise ValueError(f"per={per!r}: expected 'element' or 'cell'")


def _types(typeid: np.ndarray):
    import pandas as pd

    return pd.Categorical.from_codes(np.asarray(typeid, np.int64), categories=list(TYPE_NAMES))


def frame_dataframe(frame: Frame, per: str = "cell"):
    """One frame as a table: one row per cell (the default) or per element.

    Parameters
    ----------
    frame : Frame
        A frame of a trajectory.
    per : {"cell", "element"}
        One row per cell, or per element (``2 n_cells`` rows, in the frame's row order).

    Returns
    -------
    pandas.DataFrame
        Per element: ``time, step, element, cell, tag, parent, type, typeid, x, y, vx, vy, Tx,
        Ty, g, front_element, motile``. Per cell: ``time, step, cell, tag, parent, type,
        typeid, x, y, vx, vy, Tx, Ty, g, motile, length, orientation, nematic_angle`` (the
        meaning and units are in the docstring of :mod:`epifinger.analysis.series`; the
        shape's in :mod:`epifinger.analysis.shape`).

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
            "parent": frame.parent.astype(np.int64),
            "type": _types(frame.typeid),
            "typeid": frame.typeid.astype(np.int64),
            "x": frame.pos[:, 0],
            "y": frame.pos[:, 1],
            "vx": frame.vel[:, 0],
            "vy": frame.vel[:, 1],
            "Tx": frame.traction[:, 0],
            "Ty": frame.traction[:, 1],
            "g": frame.g,
            "front_element": frame.front_element.astype(bool),
            "motile": frame.motile.astype(bool),
        }
        return pd.DataFrame(data)
    c = frame.n_cells
    centre = frame.cell_centre
    vel = frame.cell_velocity
    trac = frame.traction[0::2] + frame.traction[1::2]
    d = frame.p1 - frame.p2
    ct = frame.cell_type
    theta = _orientation(_front_minus_rear(frame))
    data = {
        "time": np.full(c, frame.time),
        "step": np.full(c, frame.step, np.int64),
        "cell": np.arange(c, dtype=np.int64),
        "tag": frame.cell_id[0::2].astype(np.int64),
        "parent": frame.cell_parent.astype(np.int64),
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
        "orientation": theta,
        "nematic_angle": _nematic(theta),
    }
    return pd.DataFrame(data)


# ------------------------------------------------------------------------------ shape
# (the definitions of analysis/shape.py, which offers them; here for the per-cell table)

def _front_minus_rear(frame: Frame) -> np.ndarray:
    """(C, 2) front minus rear element of each cell [l0], the minimum image when periodic in
    x; the front is the flagged element (``front_element``), without a flag the first."""
    pos = np.asarray(frame.pos, np.float64)
    d = pos[0::2] - pos[1::2]
    if frame.periodic_x:
        d[:, 0] -= frame.Lx * np.round(d[:, 0] / frame.Lx)
    fe = np.asarray(frame.front_element, bool)
    d[fe[1::2] & ~fe[0::2]] *= -1.0
    return d


def _wrap(theta) -> np.ndarray:
    """Angles [rad] into (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(theta, np.float64), 2 * np.pi)


def _nematic(theta) -> np.ndarray:
    """Angles [rad] modulo pi, into (-pi/2, pi/2]."""
    return 0.5 * np.pi - np.mod(0.5 * np.pi - np.asarray(theta, np.float64), np.pi)


def _orientation(d: np.ndarray) -> np.ndarray:
    """The angle of each vector of ``d`` (C, 2) from +x, in (-pi, pi]; nan for (0, 0)."""
    th = _wrap(np.arctan2(d[:, 1], d[:, 0]))
    th[(d[:, 0] == 0) & (d[:, 1] == 0)] = np.nan
    return th


# ------------------------------------------------------------------------------ reading

def _log(snap, key, default):
    v = snap.log.get(key)
    if v is None:
        return default
    return np.asarray(v)


def _frame_from_snapshot(snap) -> Frame:
    box = snap.configuration.box
    Lx, Ly = float(box[0]), float(box[1])
    n = int(snap.particles.N)
    pos = np.asarray(snap.particles.position, dtype=np.float64).reshape(n, 3)[:, :2].copy()
    pos[:, 0] += 0.5 * Lx
    pos[:, 1] += 0.5 * Ly
    vel = snap.particles.velocity
    vel = (
        np.zeros((n, 2))
        if vel is None
        else np.asarray(vel, dtype=np.float64).reshape(n, 3)[:, :2].copy()
    )
    typeid = np.asarray(snap.particles.typeid, dtype=np.int64).reshape(n)
    cell_id = _log(snap, "particles/cell", np.arange(n) // 2).astype(np.int64).reshape(n)
    parent = _log(snap, "particles/parent", np.full(n, -1)).astype(np.int64).reshape(n)
    front = _log(snap, "particles/front", np.zeros(n)).astype(bool).reshape(n)
    motile = _log(snap, "particles/motile", np.zeros(n)).astype(bool).reshape(n)
    traction = _log(snap, "particles/traction", np.zeros((n, 2))).astype(np.float64).reshape(n, 2)
    g = _log(snap, "particles/g", np.zeros(n)).astype(np.float64).reshape(n)
    t = _log(snap, "time", None)
    time = float(t.reshape(-1)[0]) if t is not None else float(snap.configuration.step)
    div = _log(snap, "divisions", np.zeros((0, 2))).astype(np.float64).reshape(-1, 2)
    k = len(div)
    mother = _log(snap, "divisions/mother", np.full(k, -1)).astype(np.int64).reshape(-1)
    daughter = _log(snap, "divisions/daughter", np.full(k, -1)).astype(np.int64).reshape(-1)
    per = _log(snap, "periodic_x", np.zeros(1))
    periodic = bool(per.reshape(-1)[0]) if per.size else False
    bonds = np.zeros((0, 2), dtype=np.int64)
    nb = int(snap.bonds.N or 0)
    if nb > 0 and snap.bonds.group is not None:
        group = np.asarray(snap.bonds.group, dtype=np.int64).reshape(nb, 2)
        types = list(snap.bonds.types or [])
        if "cable" in types and snap.bonds.typeid is not None:
            tid = np.asarray(snap.bonds.typeid).reshape(nb)
            group = group[tid == types.index("cable")]
        bonds = group
    if n % 2:
        raise ValueError(
            f"frame at step {snap.configuration.step} has an odd number of elements ({n})"
        )
    return Frame(
        time=time,
        step=int(snap.configuration.step),
        Lx=Lx,
        Ly=Ly,
        periodic_x=periodic,
        pos=pos,
        vel=vel,
        typeid=typeid,
        cell_id=cell_id,
        front_element=front,
        motile=motile,
        traction=traction,
        g=g,
        divisions=div,
        bonds=bonds,
        parent=parent,
        division_mother=mother if mother.size == k else np.full(k, -1, np.int64),
        division_daughter=daughter if daughter.size == k else np.full(k, -1, np.int64),
    )


def _file_frame_divisions(f, k: int):
    """(centres (K, 2), mothers (K,), daughters (K,)) of file frame ``k`` of an open
    ``gsd.fl`` file, read from its three log chunks only (a chunk absent from frame k takes
    frame 0's, as the HOOMD schema says and :func:`_frame_from_snapshot` reads it)."""

    def chunk(name):
        for j in (k, 0):
            if f.chunk_exists(j, name):
                return np.asarray(f.read_chunk(j, name))
        return None

    div = chunk("log/divisions")
    div = np.zeros((0, 2)) if div is None else div.astype(np.float64).reshape(-1, 2)
    n = len(div)
    out = [div]
    for name in ("log/divisions/mother", "log/divisions/daughter"):
        v = chunk(name)
        v = np.full(n, -1, np.int64) if v is None else v.astype(np.int64).reshape(-1)
        out.append(v if v.size == n else np.full(n, -1, np.int64))
    return tuple(out)


def _chunks_per_frame(path: str | os.PathLike, names: tuple[str, ...], frames=None):
    """Yield, per frame of a GSD file (``frames``: of those file frames only, in order),
    ``{name: array or None}`` of a few chunks only.

    HOOMD schema: a chunk absent from frame k takes its value from frame 0 (None: in neither).
    """
    import gsd.fl

    with gsd.fl.open(str(path), "r") as f:
        first = {n: (np.asarray(f.read_chunk(0, n)) if f.chunk_exists(0, n) else None)
                 for n in names}
        for k in (range(f.nframes) if frames is None else (int(j) for j in frames)):
            yield {n: (np.asarray(f.read_chunk(k, n)) if f.chunk_exists(k, n) else first[n])
                   for n in names}


def _typeid_cells(traj):
    """Yield (time, cell ids, is-leader per cell) per frame, reading only three chunks.

    ``traj`` is a :class:`~epifinger.analysis.frames.Trajectory` (its ``path``, ``times`` and
    ``file_frames``).
    """
    names = ("particles/typeid", "log/particles/cell", "particles/N")
    rows = _chunks_per_frame(traj.path, names, traj.file_frames)
    for k, row in enumerate(rows):
        tid = row["particles/typeid"]
        if tid is None:  # all regular: the writer may leave the default out
            tid = np.zeros(int(np.asarray(row["particles/N"]).reshape(-1)[0]), np.int64)
        cid = row["log/particles/cell"]
        if cid is None:
            cid = np.arange(tid.size) // 2
        lead = np.maximum(tid[0::2], tid[1::2]) == TYPE_LEADER
        yield traj.times[k], np.asarray(cid[0::2], np.int64), lead


def _cell_parents(path: str | os.PathLike, frames=None):
    """Yield (cell tags, their parents' tags) per frame (``frames``: of those file frames
    only), per cell, reading three chunks.

    The parents are -1 where the file does not record them (``log/particles/parent``).
    """
    names = ("log/particles/cell", "log/particles/parent", "particles/N")
    for row in _chunks_per_frame(path, names, frames):
        cid = row["log/particles/cell"]
        if cid is None:
            n = row["particles/N"]
            cid = np.arange(0 if n is None else int(n.reshape(-1)[0])) // 2
        par = row["log/particles/parent"]
        par = np.full(cid.size, -1) if par is None or par.size != cid.size else par
        yield np.asarray(cid[0::2], np.int64), np.asarray(par[0::2], np.int64)


# ------------------------------------------------------------------------------ building

def frame_from_arrays(
    p1: np.ndarray,
    p2: np.ndarray,
    Lx: float,
    Ly: float,
    *,
    time: float = 0.0,
    step: int = 0,
    vel: np.ndarray | None = None,
    traction: np.ndarray | None = None,
    cell_type: np.ndarray | None = None,
    g: np.ndarray | None = None,
    cell_id: np.ndarray | None = None,
    periodic_x: bool = False,
    divisions: np.ndarray | None = None,
    bonds: np.ndarray | None = None,
    parent: np.ndarray | None = None,
) -> Frame:
    """Build a :class:`Frame` from cell arrays (``p1``, ``p2``: (C, 2) element positions).

    ``vel`` and ``traction`` are per element, (2C, 2); ``cell_type``, ``cell_id`` and ``parent``
    (the mother's tag, -1 for none) per cell.
    """
    p1 = np.asarray(p1, dtype=np.float64).reshape(-1, 2)
    p2 = np.asarray(p2, dtype=np.float64).reshape(-1, 2)
    c = p1.shape[0]
    pos = np.empty((2 * c, 2))
    pos[0::2] = p1
    pos[1::2] = p2
    n = 2 * c
    ct = np.zeros(c, dtype=np.int64) if cell_type is None else np.asarray(cell_type, np.int64)
    cid = np.arange(c) if cell_id is None else np.asarray(cell_id, np.int64)
    par = np.full(c, -1, np.int64) if parent is None else np.asarray(parent, np.int64)
    return Frame(
        time=float(time),
        step=int(step),
        Lx=float(Lx),
        Ly=float(Ly),
        periodic_x=bool(periodic_x),
        pos=pos,
        vel=np.zeros((n, 2)) if vel is None else np.asarray(vel, np.float64).reshape(n, 2),
        typeid=np.repeat(ct, 2),
        cell_id=np.repeat(cid, 2),
        front_element=np.tile([True, False], c),
        motile=np.zeros(n, bool),
        traction=(
            np.zeros((n, 2)) if traction is None else np.asarray(traction, np.float64).reshape(n, 2)
        ),
        g=np.zeros(n) if g is None else np.asarray(g, np.float64).reshape(n),
        divisions=(
            np.zeros((0, 2))
            if divisions is None
            else np.asarray(divisions, np.float64).reshape(-1, 2)
        ),
        bonds=(
            np.zeros((0, 2), np.int64)
            if bonds is None
            else np.asarray(bonds, np.int64).reshape(-1, 2)
        ),
        parent=np.repeat(par, 2),
    )


def write_trajectory(path: str | os.PathLike, frames: list[Frame]) -> Path:
    """Write frames to a GSD file following the engine's trajectory schema exactly.

    Used for test fixtures and synthetic examples; the engine writes its own files.
    """
    import gsd.hoomd

    path = Path(path)
    with gsd.hoomd.open(str(path), "w") as f:
        for fr in frames:
            s = gsd.hoomd.Frame()
            s.configuration.box = [fr.Lx, fr.Ly, 1, 0, 0, 0]
            s.configuration.dimensions = 2
            s.configuration.step = fr.step
            n = fr.n_elements
            s.particles.N = n
            p = np.zeros((n, 3), np.float32)
            p[:, 0] = fr.pos[:, 0] - 0.5 * fr.Lx
            p[:, 1] = fr.pos[:, 1] - 0.5 * fr.Ly
            if fr.periodic_x:
                p[:, 0] = (fr.pos[:, 0] % fr.Lx) - 0.5 * fr.Lx
            s.particles.position = p
            v = np.zeros((n, 3), np.float32)
            v[:, :2] = fr.vel
            s.particles.velocity = v
            s.particles.types = list(TYPE_NAMES)
            s.particles.typeid = fr.typeid.astype(np.uint32)
            s.log["particles/cell"] = fr.cell_id.astype(np.int32)
            s.log["particles/parent"] = fr.parent.astype(np.int32)
            s.log["particles/front"] = fr.front_element.astype(np.uint8)
            s.log["particles/motile"] = fr.motile.astype(np.uint8)
            s.log["particles/traction"] = fr.traction.astype(np.float32)
            s.log["particles/g"] = fr.g.astype(np.float32)
            s.log["time"] = np.array([fr.time], np.float64)
            s.log["divisions"] = fr.divisions.astype(np.float32).reshape(-1, 2)
            s.log["divisions/mother"] = fr.division_mother.astype(np.int32)
            s.log["divisions/daughter"] = fr.division_daughter.astype(np.int32)
            s.log["periodic_x"] = np.array([int(fr.periodic_x)], np.uint8)
            if fr.bonds.shape[0]:
                s.bonds.N = fr.bonds.shape[0]
                s.bonds.types = ["cable"]
                s.bonds.typeid = np.zeros(fr.bonds.shape[0], np.uint32)
                s.bonds.group = fr.bonds.astype(np.uint32)
            f.append(s)
    return path
