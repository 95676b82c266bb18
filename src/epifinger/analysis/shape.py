"""Cell shape: each cell's length and orientation, and their coarse fields on a grid.

Every cell is two elements (rows ``2c`` and ``2c + 1`` of a frame). Its shape is the vector
from its rear element to its front element:

- **length** l [l0]: the distance between the two elements, by the minimum image across the
  seam when the box is periodic in x (a cell of length below 0.1 l0 has collapsed);
- **orientation** theta [rad], in (-pi, pi]: the angle of front minus rear from +x
  (counter-clockwise). The front element is the one the trajectory flags
  (``log/particles/front``, :attr:`Frame.front_element <epifinger.analysis.frame.Frame>`);
  only motile cells carry the flag, so for a cell without one the first element (row ``2c``)
  is taken as its front: its theta is then a polarity the file does not record, and only
  its axis means something;
- **nematic angle** [rad], in (-pi/2, pi/2]: the axis of the cell, theta modulo pi (the same
  for theta and theta + pi, so it does not depend on which element is the front).

A cell of length exactly 0 has no orientation (``nan``).

On a grid (:func:`shape_grid`, the ``length``, ``S``, ``director`` and ``cells`` variables of
:func:`epifinger.analysis.fields.coarse_fields`), each cell counts in the box holding its
centre: ``length`` is the mean length of those cells [l0], ``S = |<exp(2 i theta)>|`` their
nematic order parameter (1: all parallel, 0: no common axis; 1 for a single cell) and
``director`` = arg(<exp(2 i theta)>) / 2 in (-pi/2, pi/2] their mean axis [rad].

The arithmetic lives in :mod:`.frame` (the floor of the analysis layer, which puts
``orientation`` and ``nematic_angle`` in the per-cell table of ``Frame.to_dataframe("cell")``);
this module offers it and the fields.
"""

from __future__ import annotations

import numpy as np

from .criteria import CELL_SIZE_LIMITS
from .frame import _front_minus_rear, _nematic, _orientation, _wrap

__all__ = ["cell_vectors", "cell_length", "cell_orientation", "nematic_angle", "wrap_angle",
           "shape_grid", "COLLAPSED_LENGTH", "CELL_SIZE_LIMITS", "cell_sizes", "cell_size_parts"]

#: a cell shorter than this [l0] has collapsed (its two elements on top of each other)
COLLAPSED_LENGTH = 0.1


def cell_vectors(frame) -> np.ndarray:
    """(C, 2) front minus rear element of each cell [l0], the minimum image when periodic in x.

    The front is the flagged element (``front_element``); without a flag, the first (row 2c).
    """
    return _front_minus_rear(frame)


def cell_length(frame) -> np.ndarray:
    """(C,) distance between the two elements of each cell [l0] (minimum image if periodic)."""
    d = cell_vectors(frame)
    return np.hypot(d[:, 0], d[:, 1])


def wrap_angle(theta) -> np.ndarray:
    """Angles [rad] into (-pi, pi]."""
    return _wrap(theta)


def nematic_angle(theta) -> np.ndarray:
    """The axis of an orientation theta [rad]: theta modulo pi, in (-pi/2, pi/2]."""
    return _nematic(theta)


def cell_orientation(frame) -> np.ndarray:
    """(C,) angle of front minus rear from +x [rad], in (-pi, pi]; ``nan`` for length 0."""
    return _orientation(cell_vectors(frame))


def shape_grid(frame, x0: float, y0: float, grid: float, nx: int, ny: int
               ) -> dict[str, np.ndarray]:
    """The cell-shape fields on ``ny x nx`` boxes of side ``grid`` from (x0, y0) [l0].

    Each cell counts in the box that holds its centre (``frame.cell_centre``). Returns (ny, nx)
    arrays: ``length`` (mean length [l0]), ``S`` (nematic order, dimensionless), ``director``
    (mean axis [rad], in (-pi/2, pi/2]) and ``cells`` (the number of cells); ``nan`` in boxes
    without a cell (``S`` and ``director`` also where no cell there has an orientation).
    """
    c = np.asarray(frame.cell_centre, np.float64).reshape(-1, 2)
    i = np.floor((c[:, 0] - x0) / grid).astype(np.int64)
    j = np.floor((c[:, 1] - y0) / grid).astype(np.int64)
    ok = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
    k = j[ok] * nx + i[ok]
    m = nx * ny
    length = cell_length(frame)[ok]
    theta = cell_orientation(frame)[ok]
    has = np.isfinite(theta)
    cnt = np.bincount(k, minlength=m).astype(float)
    n_th = np.bincount(k[has], minlength=m).astype(float)
    cos2 = np.bincount(k[has], weights=np.cos(2 * theta[has]), minlength=m)
    sin2 = np.bincount(k[has], weights=np.sin(2 * theta[has]), minlength=m)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_l = np.bincount(k, weights=length, minlength=m) / cnt
        qc, qs = cos2 / n_th, sin2 / n_th
    S = np.hypot(qc, qs)
    director = nematic_angle(0.5 * np.arctan2(qs, qc))
    director[~(n_th > 0)] = np.nan
    return {"length": mean_l.reshape(ny, nx), "S": S.reshape(ny, nx),
            "director": director.reshape(ny, nx), "cells": cnt.reshape(ny, nx)}


# ------------------------------------------------------------------ the cell-size invariant
# the cell-size invariant's limits, CELL_SIZE_LIMITS (docs/CLAIMS.md, "Invariants"), are
# those of .criteria: at most ``collapsed_fraction`` of the cells collapsed, no leader shorter
# than ``leader_min`` [l0], the leaders' median at least ``leader_median`` [l0], and the graded
# followers' median length at least ``graded_over_bulk`` times the bulk's
#: a bulk cell has a mean g below this; a graded follower above ``GRADED_G`` (leaders excluded)
BULK_G = 0.05
GRADED_G = 0.5


def cell_sizes(frame) -> dict:
    """The cell-size readings of one frame (issue 31's, the invariant's inputs).

    Returns ``cells``; ``frac_below_0.1`` and ``frac_below_0.3`` (fractions of all cells
    shorter than 0.1 and 0.3 l0); ``bulk_median`` (regular and boundary cells with mean g <
    ``BULK_G``), ``graded_median`` (non-leaders with mean g > ``GRADED_G``) and their ratio
    ``graded_over_bulk``; ``leaders``, ``leader_min`` and ``leader_median`` [l0]. Medians of
    an empty group are ``nan``.
    """
    from .frame import TYPE_LEADER

    length = cell_length(frame)
    lead = np.asarray(frame.cell_type) == TYPE_LEADER
    gc = np.asarray(frame.cell_g, np.float64)
    bulk, graded, leaders = length[(gc < BULK_G) & ~lead], length[(gc > GRADED_G) & ~lead], \
        length[lead]

    def med(a):
        return float(np.median(a)) if a.size else float("nan")

    ratio = med(graded) / med(bulk) if bulk.size and graded.size and med(bulk) > 0 \
        else float("nan")
    n = max(1, length.size)
    return {"cells": int(length.size),
            "frac_below_0.1": float(np.count_nonzero(length < COLLAPSED_LENGTH) / n),
            "frac_below_0.3": float(np.count_nonzero(length < 0.3) / n),
            "bulk_median": med(bulk), "graded_median": med(graded),
            "graded_cells": int(graded.size), "graded_over_bulk": float(ratio),
            "leaders": int(leaders.size),
            "leader_min": float(leaders.min()) if leaders.size else float("nan"),
            "leader_median": med(leaders)}


def cell_size_parts(readings: dict) -> dict:
    """Each part of the cell-size invariant on :func:`cell_sizes`'s readings (True: holds).

    A group that is absent (no leader, no graded follower) does not fail its part: a sheet
    without leaders is judged on its collapsed fraction alone.
    """
    lim = CELL_SIZE_LIMITS
    r = readings
    lead = r["leaders"] > 0
    return {"collapsed": r["frac_below_0.1"] <= lim["collapsed_fraction"],
            "leader_min": (not lead) or r["leader_min"] >= lim["leader_min"],
            "leader_median": (not lead) or r["leader_median"] >= lim["leader_median"],
            "graded": not np.isfinite(r["graded_over_bulk"])
            or r["graded_over_bulk"] >= lim["graded_over_bulk"]}
