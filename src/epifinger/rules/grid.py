"""Disk queries on the bin grid of the last neighbour-list build.

The bins (``bin_start``, ``bin_elems``) sort the elements by their position at the last build;
since then no element moved more than skin/2 (the cell pass asks for a rebuild before that), so
every element now within ``r`` of a point lies in a bin that the window of radius
``r + skin/2`` around it touches.  The callers test the current positions.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..kernels import P_LX, P_LY, P_PERIODIC, P_SKIN


@njit(cache=True)
def window(cx, cy, radius, P, nbx, nby):
    """Bins to visit for a disk of ``radius`` around (cx, cy).

    Returns (y0, y1, x0, x1, wrap): rows y0..y1 and columns x0..x1 (inclusive); with ``wrap``
    (periodic x) a column index is taken modulo nbx, and x1 - x0 < nbx so no bin is visited twice.
    """
    sx = P[P_LX] / nbx
    sy = P[P_LY] / nby
    r = radius + 0.5 * P[P_SKIN]
    bx = min(max(int(cx / sx), 0), nbx - 1)
    by = min(max(int(cy / sy), 0), nby - 1)
    rx = int(math.ceil(r / sx))
    ry = int(math.ceil(r / sy))
    y0 = max(by - ry, 0)
    y1 = min(by + ry, nby - 1)
    wrap = P[P_PERIODIC] > 0.5
    if wrap:
        if 2 * rx + 1 >= nbx:
            return y0, y1, 0, nbx - 1, True
        return y0, y1, bx - rx, bx + rx, True
    return y0, y1, max(bx - rx, 0), min(bx + rx, nbx - 1), False


@njit(cache=True, inline="always")
def min_image(dx, lx, periodic):
    """dx wrapped to the nearest image with periodic x."""
    if periodic:
        dx -= lx * np.rint(dx / lx)
    return dx
