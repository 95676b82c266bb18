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



@njit(cache=True)
def window(cx, cy, radius, P, nbx, nby):
    """Bins to visit for a disk of ``radius`` around (cx, cy).

    Returns (y0, y1, x0, x1, wrap): rows y0..y1 and columns x0..x1 (inclusive); with ``wrap``
    (periodic x) a column index is taken modulo nbx, and x1 - x0 < nbx so no bin is visited twice.
    """
    sx = P.width / nbx
    sy = P.height / nby
    r = radius + 0.5 * P.skin
    bx = min(max(int(cx / sx), 0), nbx - 1)
    by = min(max(int(cy / sy), 0), nby - 1)
    rx = int(math.ceil(r / sx))
    ry = int(math.ceil(r / sy))
    y0 = max(by - ry, 0)
    y1 = min(by + ry, nby - 1)
    wrap = P.periodic_x > 0.5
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


@njit(cache=True)
def disk(cx, cy, radius, own, x, P, bin_start, bin_elems, nbx, nby, js, dxs, dys):
    """The elements within ``radius`` of (cx, cy), except those of cell ``own`` (-1: none).

    Writes their indices and offsets x_j - (cx, cy) (nearest periodic image) into ``js``,
    ``dxs``, ``dys`` and returns their number; at most ``len(js)`` are written (the callers
    size the scratch so that no physical packing fills it).  A row of the window is one or two
    contiguous runs of ``bin_elems``: the bins of a row are consecutive.
    """
    y0, y1, x0, x1, wrap = window(cx, cy, radius, P, nbx, nby)
    lx = P.width
    r2 = radius * radius
    cap = len(js)
    m = 0
    for by in range(y0, y1 + 1):
        row = by * nbx
        for part in range(2):
            if part == 0:
                a, b = max(x0, 0), min(x1, nbx - 1)
            elif wrap and x0 < 0:
                a, b = x0 + nbx, nbx - 1
            elif wrap and x1 >= nbx:
                a, b = 0, x1 - nbx
            else:
                break
            for k in range(bin_start[row + a], bin_start[row + b + 1]):
                j = bin_elems[k]
                if (j >> 1) == own:
                    continue
                dx = min_image(x[j, 0] - cx, lx, wrap)
                dy = x[j, 1] - cy
                if dx * dx + dy * dy < r2 and m < cap:
                    js[m] = j
                    dxs[m] = dx
                    dys[m] = dy
                    m += 1
    return m
