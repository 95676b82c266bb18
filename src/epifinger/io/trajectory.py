"""The trajectory file: GSD (HOOMD schema), readable by the gsd package, OVITO and freud.

One frame per ``output.interval``.  Positions follow the HOOMD convention (the box is centred
at the origin): simulation coordinates are ``position + box / 2``.  The schema (docs/OUTPUT.md):

- ``configuration/box`` = [Lx, Ly, 1, 0, 0, 0], ``configuration/dimensions`` = 2,
  ``configuration/step``;
- ``particles/N``, ``particles/position`` (z = 0), ``particles/velocity``,
  ``particles/types`` = ["regular", "boundary", "leader"], ``particles/typeid``;
- ``log/particles/cell`` int32 (cell tag, equal for the two elements of a cell),
  ``log/particles/parent`` int32 (the tag of the cell's mother, -1 for none),
  ``log/particles/front`` uint8, ``log/particles/motile`` uint8, ``log/particles/traction``
  float32 (N, 2) with T = xi v - m, ``log/particles/g`` float32 (1 for a leader's elements);
- ``log/time`` float64 (t0 since release, negative before), ``log/divisions`` float32 (K, 2),
  ``log/divisions/mother`` and ``log/divisions/daughter`` int32 (K), ``log/periodic_x`` uint8;
- ``log/walls/sides`` uint8 (4), ``log/walls/position`` float64 (4), ``log/walls/range``,
  ``log/walls/stiffness`` float64 (1), ``log/walls/pbc`` uint8 (3) (:func:`wall_log`): the walls
  of the frame, since ``configuration/box`` is periodic in every direction for every GSD reader
  (HOOMD's convention; OVITO's importer sets its cell periodic in x, y and z);
- ``bonds/N``, ``bonds/types`` = ["cable"], ``bonds/typeid``, ``bonds/group`` (M, 2) uint32:
  the cable's links as element index pairs (i < k), so OVITO draws them.
"""

from __future__ import annotations

import os
from pathlib import Path

import gsd.fl
import gsd.hoomd
import numpy as np

from ..params import ConfigError
from ..state import DL_WIDTH, LEADER, TYPE_NAMES, State

__all__ = ["make_frame", "TrajectoryWriter", "truncate_after", "frame_steps", "set_times",
           "wall_log", "read_walls", "WALL_SIDES"]

#: the order of the sides in ``log/walls/sides`` and ``log/walls/position``
WALL_SIDES = ("left", "right", "bottom", "top")


def wall_log(width: float, strip_height: float, periodic_x: bool, wall_top: bool,
             wall_range: float, wall_stiffness: float) -> dict[str, np.ndarray]:
    """The ``log/walls/*`` chunks of a frame (docs/OUTPUT.md), in simulation coordinates.

    Parameters
    ----------
    width, strip_height : float
        ``box.width`` and ``box.strip_height`` [l0].
    periodic_x : bool
        ``box.periodic_x``: no side walls.
    wall_top : bool
        The upper wall stands in this frame (the preparation; it is removed at the release).
    wall_range, wall_stiffness : float
        ``wall.range`` [l0] and ``wall.stiffness`` [F0/l0].

    Returns
    -------
    dict
        ``walls/sides`` uint8 (4): 1 where a wall stands, in the order :data:`WALL_SIDES`;
        ``walls/position`` float64 (4): x of the left and right walls, y of the bottom and upper
        walls [l0, simulation coordinates: subtract box/2 for the GSD positions], nan where no
        wall stands; ``walls/range`` and ``walls/stiffness`` float64 (1); ``walls/pbc`` uint8
        (3): the periodic flags of x, y, z the box really has (x with ``box.periodic_x``
        only; y never: the bottom is a wall and the run stops when an element leaves through
        the top; z is not a direction of the 2-D model).
    """
    side = 0.0 if periodic_x else 1.0
    sides = np.array([side, side, 1.0, 1.0 if wall_top else 0.0])
    pos = np.array([0.0, width, 0.0, strip_height], np.float64)
    pos[sides == 0] = np.nan
    return {
        "walls/sides": sides.astype(np.uint8),
        "walls/position": pos,
        "walls/range": np.array([wall_range], np.float64),
        "walls/stiffness": np.array([wall_stiffness], np.float64),
        "walls/pbc": np.array([1 if periodic_x else 0, 0, 0], np.uint8),
    }


def read_walls(frame: gsd.hoomd.Frame) -> dict | None:
    """The walls of a GSD frame as ``{"left": x or None, "right": ..., "bottom": y, "top": y
    or None, "range": ..., "stiffness": ..., "pbc": (bool, bool, bool)}`` (simulation
    coordinates [l0]); None for a file written before ``log/walls`` was."""
    if "walls/sides" not in frame.log:
        return None
    sides = np.asarray(frame.log["walls/sides"]).reshape(-1)
    pos = np.asarray(frame.log["walls/position"], np.float64).reshape(-1)
    out: dict = {k: (float(pos[i]) if sides[i] else None) for i, k in enumerate(WALL_SIDES)}
    out["range"] = float(np.asarray(frame.log["walls/range"]).reshape(-1)[0])
    out["stiffness"] = float(np.asarray(frame.log["walls/stiffness"]).reshape(-1)[0])
    out["pbc"] = tuple(bool(v) for v in np.asarray(frame.log["walls/pbc"]).reshape(-1))
    return out


def make_frame(state: State, box: tuple[float, float], time: float, divisions: np.ndarray,
               periodic_x: bool, walls: dict[str, np.ndarray] | None = None) -> gsd.hoomd.Frame:
    """A GSD frame of the live state.

    Parameters
    ----------
    state : State
        The live state.
    box : (float, float)
        Lx, Ly [l0].
    time : float
        t0 since the release (negative before).
    divisions : (K, 4) or (K, 2) array
        The divisions since the previous frame (:meth:`Simulation.pop_divisions
        <epifinger.engine.Simulation.pop_divisions>`): centre x, y [l0], mother's tag,
        daughter's tag; with two columns (centres only) the tags are written as -1.
    periodic_x : bool
        Periodic sides.
    walls : dict, optional
        The frame's ``log/walls/*`` chunks (:func:`wall_log`); the runner always passes them.

    Returns
    -------
    gsd.hoomd.Frame
        The frame of docs/OUTPUT.md.  ``particles/g`` is what a user means by the graded value
        g(d): 1 for a leader's elements (g(0) at the leader), whereas the state keeps 0 for a
        leader, whose values come from its own row of the type tables.
    """
    n = state.n_cells
    ne = 2 * n
    lx, ly = box
    f = gsd.hoomd.Frame()
    f.configuration.step = state.step
    f.configuration.box = [lx, ly, 1.0, 0.0, 0.0, 0.0]
    f.configuration.dimensions = 2
    pos = np.zeros((ne, 3), np.float32)
    pos[:, 0] = state.x[:ne, 0] - 0.5 * lx
    pos[:, 1] = state.x[:ne, 1] - 0.5 * ly
    vel = np.zeros((ne, 3), np.float32)
    vel[:, :2] = state.v[:ne]
    f.particles.N = ne
    f.particles.position = pos
    f.particles.velocity = vel
    f.particles.types = list(TYPE_NAMES)
    f.particles.typeid = np.repeat(state.ctype[:n], 2).astype(np.uint32)
    motile = state.motile[:n]
    front = np.zeros(ne, np.uint8)
    idx = 2 * np.arange(n) + state.front[:n]
    front[idx] = motile
    g = state.g[:ne].astype(np.float32)
    g[np.repeat(state.ctype[:n] == LEADER, 2)] = 1.0  # g(d = 0): the reported value
    div = np.asarray(divisions, np.float64)
    div = div.reshape(len(div), -1) if div.size else np.zeros((0, DL_WIDTH))
    tags = div[:, 2:4] if div.shape[1] >= 4 else np.full((len(div), 2), -1.0)
    f.log["particles/cell"] = np.repeat(state.tag[:n], 2).astype(np.int32)
    f.log["particles/parent"] = np.repeat(state.parent[:n], 2).astype(np.int32)
    f.log["particles/front"] = front
    f.log["particles/motile"] = np.repeat(motile, 2).astype(np.uint8)
    f.log["particles/traction"] = state.T[:ne].astype(np.float32)
    f.log["particles/g"] = g
    f.log["time"] = np.array([time], np.float64)
    f.log["divisions"] = div[:, :2].astype(np.float32).reshape(-1, 2)
    f.log["divisions/mother"] = tags[:, 0].astype(np.int32)
    f.log["divisions/daughter"] = tags[:, 1].astype(np.int32)
    f.log["periodic_x"] = np.array([1 if periodic_x else 0], np.uint8)
    for key, value in (walls or {}).items():
        f.log[key] = value
    bonds = cable_bonds(state)
    f.bonds.N = len(bonds)
    f.bonds.types = ["cable"]
    f.bonds.typeid = np.zeros(len(bonds), np.uint32)
    f.bonds.group = bonds
    return f


def cable_bonds(state: State) -> np.ndarray:
    """The cable's links as element pairs (i, k), i < k, shape (M, 2) uint32."""
    ne = state.n_elements
    lk = state.links[:ne]
    i = np.repeat(np.arange(ne), lk.shape[1]).reshape(ne, -1)
    keep = (lk >= 0) & (lk > i)
    return np.column_stack([i[keep], lk[keep]]).astype(np.uint32).reshape(-1, 2)


def frame_steps(path: str | Path) -> list[int]:
    """The step of every frame in a GSD file (cheap: reads one chunk per frame)."""
    if not Path(path).is_file():
        raise ConfigError(f"trajectory {str(path)!r} is missing")
    try:
        f = gsd.fl.open(str(path), "r")
    except (OSError, RuntimeError) as e:
        raise ConfigError(f"trajectory {str(path)!r} is unreadable: {e}") from None
    with f:
        out = []
        last = 0
        for i in range(f.nframes):
            if f.chunk_exists(frame=i, name="configuration/step"):
                last = int(f.read_chunk(frame=i, name="configuration/step")[0])
            out.append(last)
        return out


def truncate_after(path: str | Path, step: int) -> int:
    """Drop the frames written after ``step`` (after a resume from an older checkpoint).

    The kept frames are copied to a temporary file that replaces the original atomically, one
    frame and one flush at a time, as :class:`TrajectoryWriter` wrote them: gsd grows its index
    block (doubling it, at the end of the file) at the same frames, so the copy holds the same
    bytes as the original had after its frame ``keep - 1``, and a resumed run's file is
    byte-identical to one written in one go (copying without the flushes grows the index less
    often and leaves the file 8 KiB shorter, with the same frames).  Returns the number of
    frames kept.
    """
    path = Path(path)
    steps = frame_steps(path)
    keep = sum(1 for s in steps if s <= step)
    if keep == len(steps):
        return keep
    tmp = path.with_suffix(".gsd.tmp")
    with gsd.hoomd.open(str(path), "r") as src, gsd.hoomd.open(str(tmp), "w") as dst:
        for i in range(keep):
            dst.append(src[i])
            dst.flush()  # as the writer does: the same index growth, so the same bytes
    os.replace(tmp, path)
    return keep


class TrajectoryWriter:
    """Appends frames to a GSD file and flushes each one, so a killed run loses no frame."""

    def __init__(self, path: str | Path, append: bool = False):
        self.path = Path(path)
        self._f = gsd.hoomd.open(str(self.path), "a" if append else "w")

    def write(self, frame: gsd.hoomd.Frame) -> None:
        self._f.append(frame)
        self._f.flush()

    def close(self) -> None:
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def set_times(path: str | Path, origin_step: int, dt: float) -> None:
    """Set ``log/time`` of every frame to ``(step - origin_step) dt`` (idempotent).

    The preparation learns its release step only when it ends; its frames are then given their
    times before release.  The file is rewritten atomically, and only if a time differs.
    """
    path = Path(path)
    with gsd.hoomd.open(str(path), "r") as src:
        want = [(int(fr.configuration.step) - origin_step) * dt for fr in src]
        have = [float(fr.log["time"][0]) for fr in src]
        if want == have:
            return
        tmp = path.with_suffix(".gsd.tmp")
        with gsd.hoomd.open(str(tmp), "w") as dst:
            for fr, t in zip(src, want):
                fr.log["time"] = np.array([t], np.float64)
                dst.append(fr)
                dst.flush()  # as the writer does (truncate_after)
    os.replace(tmp, path)
