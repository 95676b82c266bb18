"""Velocities and tractions as experiments measure them: over a window of frames.

An element's velocity in a frame is that of one overdamped step, dominated by noise where the
friction is low (in the bulk of a paper-scale S1 sheet at t = 610 the elements' instantaneous
speed has a median of 0.03 l0/t0 while the cell centres move at 0.007 l0/t0 over 10 t0).  PIV
averages over its frame interval, and so do these functions (docs/CLAIMS.md, "Velocity"):

- the **velocity** of a cell is the displacement of its centre (the mean of its two elements,
  followed by its tag) from the frame nearest ``t - window`` to the frame at ``t``, divided by
  the time between them; both elements of the cell get it.  A cell born inside the window has
  no such velocity (``nan``): it is left out of speeds and orientations.
- the **traction** of an element is the mean of its traction over the frames of the same
  window (``t - window <= time <= t``), each element followed by its cell's tag and its slot.

:func:`windowed_frame` returns the frame at ``t`` with these two fields in place of the
instantaneous ones, so every profile of :mod:`.profiles` and every number of :mod:`.claims`
measures them without a change of its own.  ``window = 0`` returns the frame as stored.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .frames import Frame, Trajectory

__all__ = ["DEFAULT_WINDOW", "window_start", "displacement_velocity", "window_traction",
           "windowed_frame"]

DEFAULT_WINDOW = 10.0  # t0: the window of docs/CLAIMS.md
_TOL = 1e-6


def check_window(window: float) -> float:
    """``window`` as a float, or a ValueError naming it and its range (>= 0 t0)."""
    w = float(window)
    if not np.isfinite(w) or w < 0:
        raise ValueError(f"window = {window}: must be a finite number of t0 >= 0")
    return w


def window_start(times: np.ndarray, index: int, window: float) -> int | None:
    """Index of the frame nearest ``times[index] - window`` among the frames before ``index``.

    ``None`` when no frame precedes it.  The caller divides by the actual time between the two
    frames, so an output interval that does not divide the window only changes the span a bit.
    """
    if index <= 0:
        return None
    target = times[index] - window
    return int(np.argmin(np.abs(times[:index] - target)))


def _rows_by_tag(tags_now: np.ndarray, tags_then: np.ndarray) -> np.ndarray:
    """For each tag of ``tags_now``, its row in ``tags_then`` (-1 where absent)."""
    out = np.full(len(tags_now), -1, np.int64)
    if len(tags_then) == 0:
        return out
    order = np.argsort(tags_then, kind="stable")
    sorted_then = tags_then[order]
    pos = np.minimum(np.searchsorted(sorted_then, tags_now), len(sorted_then) - 1)
    hit = sorted_then[pos] == tags_now
    out[hit] = order[pos[hit]]
    return out


def displacement_velocity(traj: Trajectory, index: int, window: float = DEFAULT_WINDOW
                          ) -> np.ndarray:
    """(N, 2) velocity [l0/t0] of each element of frame ``index``: its cell centre's displacement
    over the window ending there, divided by the time between the two frames.

    ``nan`` for cells absent from the window's first frame (born since) and for every cell when
    no earlier frame exists.  Periodic x is unwrapped by the minimum image.
    """
    window = check_window(window)
    times = traj.times
    now = traj[index]
    k0 = window_start(times, index, window)
    vel = np.full((now.n_elements, 2), np.nan)
    if k0 is None:
        return vel
    then = traj[k0]
    span = float(times[index] - times[k0])
    rows = _rows_by_tag(now.cell_tag, then.cell_tag)
    ok = rows >= 0
    d = now.cell_centre[ok] - then.cell_centre[rows[ok]]
    if now.periodic_x:
        d[:, 0] -= now.Lx * np.round(d[:, 0] / now.Lx)
    cv = np.full((now.n_cells, 2), np.nan)
    cv[ok] = d / span
    vel[0::2] = cv
    vel[1::2] = cv
    return vel


def window_traction(traj: Trajectory, index: int, window: float = DEFAULT_WINDOW) -> np.ndarray:
    """(N, 2) mean traction [F0] of each element of frame ``index`` over the frames of the window
    ``times[index] - window <= time <= times[index]`` (each element followed by its cell's tag
    and slot; a cell born inside the window is averaged over the frames that hold it)."""
    window = check_window(window)
    times = traj.times
    now = traj[index]
    total = now.traction.copy()
    count = np.ones(now.n_elements)
    tags = now.cell_tag
    for k in range(index - 1, -1, -1):
        if times[k] < times[index] - window - _TOL:
            break
        fr = traj[k]
        rows = _rows_by_tag(tags, fr.cell_tag)
        for slot in (0, 1):
            ok = rows >= 0
            total[slot::2][ok] += fr.traction[2 * rows[ok] + slot]
            count[slot::2][ok] += 1
    return total / count[:, None]


def windowed_frame(traj: Trajectory, index: int, window: float = DEFAULT_WINDOW) -> Frame:
    """Frame ``index`` with the window's velocity and traction in ``vel`` and ``traction``.

    Positions, types and everything else are those of the frame itself, so a finger found on
    it is the finger of that time.  ``window = 0`` gives the stored (instantaneous) frame.
    """
    window = check_window(window)
    frame = traj[index]
    if window == 0:
        return frame
    return dataclasses.replace(frame, vel=displacement_velocity(traj, index, window),
                               traction=window_traction(traj, index, window))
