"""Synthetic frames with known geometry, for tests, examples and the docs.

Cells sit on a square lattice (spacing ``a``, default 1 l0, the steady density of about one cell
per l0^2) wherever the lattice point lies below a prescribed front ``h(x)``; each cell is two
elements ``0.6 a`` apart along x. Fields (velocity, traction) are given as functions of position.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .frames import TYPE_LEADER, Frame, frame_from_arrays

__all__ = ["gaussian_front", "lattice_sheet"]


def gaussian_front(y0: float, bumps: list[tuple[float, float, float]]) -> Callable:
    """h(x) = y0 + sum of A exp(-(x - x0)^2 / (2 sigma^2)) for (x0, A, sigma) in ``bumps``."""

    def h(x):
        x = np.asarray(x, np.float64)
        out = np.full_like(x, y0)
        for x0, A, sig in bumps:
            out = out + A * np.exp(-((x - x0) ** 2) / (2 * sig**2))
        return out

    return h


def lattice_sheet(
    Lx: float,
    Ly: float,
    h: Callable,
    *,
    a: float = 1.0,
    sep: float = 0.6,
    jitter: float = 0.0,
    rng: np.random.Generator | None = None,
    velocity: Callable | None = None,
    traction: Callable | None = None,
    leaders_at: list[tuple[float, float]] | None = None,
    time: float = 0.0,
    step: int = 0,
    extra_cells: np.ndarray | None = None,
) -> Frame:
    """A sheet of cells below ``h(x)`` on a lattice.

    ``velocity(p)`` and ``traction(p)`` map element positions (N, 2) to vectors (N, 2).
    ``leaders_at``: the cell nearest to each point becomes a leader. ``extra_cells``: (K, 2) cell
    centres added as is (e.g. loose cells).
    """
    xs = (np.arange(int(np.floor(Lx / a))) + 0.5) * a
    ys = (np.arange(int(np.floor(Ly / a))) + 0.5) * a
    X, Y = np.meshgrid(xs, ys)
    keep = Y < h(X)
    centres = np.c_[X[keep], Y[keep]]
    if extra_cells is not None:
        centres = np.vstack([centres, np.asarray(extra_cells, np.float64).reshape(-1, 2)])
    if jitter > 0:
        rng = rng or np.random.default_rng(0)
        centres = centres + rng.normal(0, jitter, centres.shape)
    off = np.array([0.5 * sep * a, 0.0])
    p1, p2 = centres - off, centres + off
    pos = np.empty((2 * len(centres), 2))
    pos[0::2], pos[1::2] = p1, p2
    vel = None if velocity is None else np.asarray(velocity(pos), np.float64)
    tra = None if traction is None else np.asarray(traction(pos), np.float64)
    ctype = np.zeros(len(centres), np.int64)
    for q in leaders_at or []:
        ctype[np.argmin(np.hypot(*(centres - np.asarray(q)).T))] = TYPE_LEADER
    return frame_from_arrays(
        p1, p2, Lx, Ly, time=time, step=step, vel=vel, traction=tra, cell_type=ctype
    )
