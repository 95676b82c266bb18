"""Read trajectory frames into plain arrays in simulation coordinates.

The analysis layer reads ``OUT/trajectory.gsd`` (schema of the engine issue) and never imports the
engine. Positions in the file follow the HOOMD convention (box centred at the origin); here they are
shifted to simulation coordinates ``x_sim = x + Lx/2``, ``y_sim = y + Ly/2``: the bottom wall is
``y = 0`` and the sheet grows toward ``+y``.

Elements ``2c`` and ``2c + 1`` form one cell. Cell arrays (``p1``, ``p2``, ...) are indexed by the
row pair, not by ``log/particles/cell`` (the cell id), which is kept in :attr:`Frame.cell_id` for
tracking cells across frames.
"""

from __future__ import annotations

import math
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
    "Trajectory",
    "TYPE_REGULAR",
    "TYPE_BOUNDARY",
    "TYPE_LEADER",
    "TYPE_NAMES",
    "open_trajectory",
    "read_frame",
    "write_trajectory",
    "frame_from_arrays",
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
    front, motile : (N,) bool
    traction : (N, 2) float64
        T = xi v - m [F0].
    g : (N,) float64
        Graded follower value.
    divisions : (K, 2) float64
        Division positions since the previous frame.
    bonds : (M, 2) int
        Element index pairs of cable bonds (empty when none).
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
    front: np.ndarray
    motile: np.ndarray
    traction: np.ndarray
    g: np.ndarray
    divisions: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    bonds: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))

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
        return 0.5 * (self.g[0::2] + self.g[1::2])

    @property
    def leader_cells(self) -> np.ndarray:
        """Row indices (cell index c) of leader cells."""
        return np.flatnonzero(self.cell_type == TYPE_LEADER)

    @property
    def cell_tag(self) -> np.ndarray:
        """(C,) tag of each cell (``log/particles/cell``), constant across frames."""
        return self.cell_id[0::2]

    def to_dataframe(self, per: str = "element"):
        """This frame as a pandas DataFrame, one row per element or per cell.

        Parameters
        ----------
        per : {"element", "cell"}
            One row per element (``tag, type, x, y, vx, vy, Tx, Ty, g, front, motile``, ...)
            or per cell (centre, mean velocity, summed traction, mean g, length).

        Returns
        -------
        pandas.DataFrame
            See :func:`epifinger.analysis.series.frame_dataframe` for every column and unit.
        """
        from .series import frame_dataframe

        return frame_dataframe(self, per)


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
    front = _log(snap, "particles/front", np.zeros(n)).astype(bool).reshape(n)
    motile = _log(snap, "particles/motile", np.zeros(n)).astype(bool).reshape(n)
    traction = _log(snap, "particles/traction", np.zeros((n, 2))).astype(np.float64).reshape(n, 2)
    g = _log(snap, "particles/g", np.zeros(n)).astype(np.float64).reshape(n)
    t = _log(snap, "time", None)
    time = float(t.reshape(-1)[0]) if t is not None else float(snap.configuration.step)
    div = _log(snap, "divisions", np.zeros((0, 2))).astype(np.float64).reshape(-1, 2)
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
        front=front,
        motile=motile,
        traction=traction,
        g=g,
        divisions=div,
        bonds=bonds,
    )


class Trajectory:
    """A read-only view of ``trajectory.gsd`` returning :class:`Frame` objects.

    Use as a context manager or call :meth:`close`. ``times`` holds ``log/time`` of every frame.
    """

    def __init__(self, path: str | os.PathLike):
        import gsd.hoomd

        self.path = Path(path)
        self._f = gsd.hoomd.open(str(self.path), "r")
        self._times: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self._f)

    def __getitem__(self, i: int) -> Frame:
        n = len(self)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError(f"frame {i} out of range (trajectory has {n} frames)")
        return _frame_from_snapshot(self._f[i])

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]

    @property
    def times(self) -> np.ndarray:
        """(F,) ``log/time`` of every frame, read without the particle data."""
        if self._times is None:
            import gsd.fl

            with gsd.fl.open(str(self.path), "r") as f:
                nf = f.nframes
                t = np.empty(nf)
                for k in range(nf):
                    if f.chunk_exists(k, "log/time"):
                        t[k] = float(np.asarray(f.read_chunk(k, "log/time")).reshape(-1)[0])
                    elif f.chunk_exists(0, "log/time"):
                        t[k] = float(np.asarray(f.read_chunk(0, "log/time")).reshape(-1)[0])
                    else:
                        t[k] = float(k)
            self._times = t
        return self._times

    def index_at(self, time: float | None, tol: float | None = None) -> int:
        """Index of the frame nearest to ``time`` (the last frame when None).

        Raises ``ValueError`` when ``time`` lies outside the run by more than ``tol`` (default: half
        the median output interval, or 0.5 t0 for a single frame).
        """
        t = self.times
        if len(t) == 0:
            raise ValueError(f"{self.path} holds no frames")
        if time is None:
            return len(t) - 1
        if tol is None:
            tol = 0.5 * float(np.median(np.diff(t))) if len(t) > 1 else 0.5
        if not (t.min() - tol <= time <= t.max() + tol) or not math.isfinite(time):
            raise ValueError(f"time {time:g} is outside the run (t = {t.min():g} .. {t.max():g})")
        return int(np.argmin(np.abs(t - time)))

    def at(self, time: float | None) -> Frame:
        """The frame nearest to ``time`` [t0 since release] (the last when None)."""
        return self[self.index_at(time)]

    def to_dataframe(self, per: str = "cell", *, every: int = 1, frames=None):
        """Frames stacked in one pandas DataFrame, with a ``frame`` column.

        Parameters
        ----------
        per : {"cell", "element"}
            Rows per cell (default) or per element, as :meth:`Frame.to_dataframe`.
        every : int
            Use every ``every``-th frame (ignored when ``frames`` is given).
        frames : iterable of int, optional
            Frame indices to use.

        Returns
        -------
        pandas.DataFrame
            See :func:`epifinger.analysis.series.trajectory_dataframe`.
        """
        from .series import trajectory_dataframe

        return trajectory_dataframe(self, per, every=every, frames=frames)

    def series(self, *, every: int = 1, frames=None, **front_kw):
        """Time series of the front and fingers: one row per frame.

        Parameters
        ----------
        every : int
            Use every ``every``-th frame (ignored when ``frames`` is given).
        frames : iterable of int, optional
            Frame indices to use.
        **front_kw
            Passed to :func:`epifinger.analysis.front.analyze_front`.

        Returns
        -------
        pandas.DataFrame
            Indexed by ``frame``: ``time``, ``step``, ``n_cells``, ``leaders``,
            ``sheet_cells``, ``baseline``, ``front_std``, ``n_fingers``, ``finger_length``,
            ``finger_width``, ``detached_cells``, ``detached_small``, ``detached_clusters``,
            ``clusters_with_leader``, ``protrusions_per_100``
            (:func:`epifinger.analysis.series.front_series`).
        """
        from .series import front_series

        return front_series(self, every=every, frames=frames, **front_kw)

    def follow(self, tag: int, per: str = "cell", *, every: int = 1, frames=None):
        """One cell, found by its tag, through the frames.

        Parameters
        ----------
        tag : int
            The cell's tag (``Frame.cell_tag``, the ``tag`` column of the tables).
        per : {"cell", "element"}
            One row per frame, or one per element and frame.
        every : int
            Use every ``every``-th frame (ignored when ``frames`` is given).
        frames : iterable of int, optional
            Frame indices to use.

        Returns
        -------
        pandas.DataFrame
            The cell's rows in every frame where it exists
            (:func:`epifinger.analysis.series.follow_cell`).

        Raises
        ------
        KeyError
            No cell has this tag.
        """
        from .series import follow_cell

        return follow_cell(self, tag, per, every=every, frames=frames)

    def close(self) -> None:
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def find_trajectory(path: str | os.PathLike) -> Path:
    """``path`` itself if it is a GSD file, else ``path/trajectory.gsd``; clear errors otherwise."""
    p = Path(path)
    if p.is_file():
        return p
    if not p.exists():
        raise FileNotFoundError(f"no such folder: {p}")
    t = p / "trajectory.gsd"
    if not t.is_file():
        raise FileNotFoundError(f"no trajectory in {p} (expected {t})")
    return t


def open_trajectory(path: str | os.PathLike) -> Trajectory:
    """Open a run folder (``OUT``) or a ``.gsd`` file."""
    return Trajectory(find_trajectory(path))


def read_frame(path: str | os.PathLike, time: float | None = None) -> Frame:
    """Read the frame nearest to ``time`` (default: the last) of a run folder or GSD file."""
    with open_trajectory(path) as traj:
        return traj.at(time)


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
) -> Frame:
    """Build a :class:`Frame` from cell arrays (``p1``, ``p2``: (C, 2) element positions).

    ``vel`` and ``traction`` are per element, (2C, 2); ``cell_type`` and ``cell_id`` per cell.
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
        front=np.tile([True, False], c),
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
            s.log["particles/front"] = fr.front.astype(np.uint8)
            s.log["particles/motile"] = fr.motile.astype(np.uint8)
            s.log["particles/traction"] = fr.traction.astype(np.float32)
            s.log["particles/g"] = fr.g.astype(np.float32)
            s.log["time"] = np.array([fr.time], np.float64)
            s.log["divisions"] = fr.divisions.astype(np.float32).reshape(-1, 2)
            s.log["periodic_x"] = np.array([int(fr.periodic_x)], np.uint8)
            if fr.bonds.shape[0]:
                s.bonds.N = fr.bonds.shape[0]
                s.bonds.types = ["cable"]
                s.bonds.typeid = np.zeros(fr.bonds.shape[0], np.uint32)
                s.bonds.group = fr.bonds.astype(np.uint32)
            f.append(s)
    return path
