"""Binary erosion, dilation, opening and closing by a disk, row by row (numba).

The disk of radius r pixels is B = {(dx, dy) : dx^2 + dy^2 <= r^2} (``front._disk``).  Row dy
of B spans |dx| <= w(dy) = floor(sqrt(r^2 - dy^2)), so

- a pixel survives the erosion when, in every row y + dy (|dy| <= r), the run of set pixels
  through x reaches w(dy) to both sides (outside the image counts as unset, as in
  ``scipy.ndimage``);
- a pixel is set by the dilation when, in some row y + dy, a set pixel lies within w(dy) of x.

Both need per row only the distance to the nearest unset (erosion) or set (dilation) pixel,
the nearer side's, so a pass costs (2 r + 1) look-ups per pixel instead of |B| (177 pixels for
0.75 l0 at 0.1 l0) shifted passes over the image.  The results are those of
``ndimage.binary_erosion`` / ``binary_dilation`` with that structure, exactly (tested).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["disk_erosion", "disk_dilation", "disk_opening", "disk_closing"]


def _half_widths(radius_px: float) -> np.ndarray:
    """w(dy) for dy = -R..R, R = floor(r): the half-width of each row of the disk."""
    r2 = radius_px * radius_px + 1e-9
    R = int(math.floor(radius_px))
    dy = np.arange(-R, R + 1)
    # (clipped to R: _disk's array spans -R..R, so r = 2.9999999999999996 is a 5 x 5 square)
    w = np.floor(np.sqrt(np.maximum(r2 - dy * dy, 0.0))).astype(np.int64)
    return np.minimum(w, R)


@njit(cache=True)
def _run_to_unset(m, reach):
    """reach[y, x]: the set pixels from x to the nearer unset pixel of its row, x included (0
    if x is unset): the smaller of the runs to the left and to the right."""
    ny, nx = m.shape
    for y in range(ny):
        c = 0
        for x in range(nx):
            c = c + 1 if m[y, x] else 0
            reach[y, x] = c
        c = 0
        for x in range(nx - 1, -1, -1):
            c = c + 1 if m[y, x] else 0
            if c < reach[y, x]:
                reach[y, x] = c


@njit(cache=True)
def _erode(m, w, out):
    ny, nx = m.shape
    reach = np.empty((ny, nx), np.int32)
    _run_to_unset(m, reach)
    R = (len(w) - 1) // 2
    # row by row, each row of the disk over the whole image row (no early exit: the loop over
    # x vectorises); a row whose disk leaves the image is unset (outside counts as unset)
    for y in range(ny):
        if y < R or y + R >= ny:
            for x in range(nx):
                out[y, x] = False
            continue
        for x in range(nx):
            out[y, x] = m[y, x]
        for k in range(len(w)):
            yy = y + k - R
            wk = np.int32(w[k])
            for x in range(nx):
                out[y, x] = out[y, x] & (reach[yy, x] > wk)


@njit(cache=True)
def _dilate(m, w, out):
    ny, nx = m.shape
    big = 1 << 30  # "no set pixel in this row" (beyond any half-width)
    near = np.empty((ny, nx), np.int32)  # distance to the nearest set pixel of the row
    for y in range(ny):
        d = big
        for x in range(nx):
            d = 0 if m[y, x] else min(d + 1, big)
            near[y, x] = d
        d = big
        for x in range(nx - 1, -1, -1):
            d = 0 if m[y, x] else min(d + 1, big)
            if d < near[y, x]:
                near[y, x] = d
    R = (len(w) - 1) // 2
    for y in range(ny):
        for x in range(nx):
            out[y, x] = False
        for k in range(len(w)):
            yy = y + k - R
            if yy < 0 or yy >= ny:
                continue
            wk = np.int32(w[k])
            for x in range(nx):
                out[y, x] = out[y, x] | (near[yy, x] <= wk)


def disk_erosion(mask: np.ndarray, radius_px: float) -> np.ndarray:
    """``ndimage.binary_erosion(mask, structure=_disk(radius_px))``."""
    m = np.ascontiguousarray(mask, dtype=np.bool_)
    out = np.empty_like(m)
    _erode(m, _half_widths(radius_px), out)
    return out


def disk_dilation(mask: np.ndarray, radius_px: float) -> np.ndarray:
    """``ndimage.binary_dilation(mask, structure=_disk(radius_px))``."""
    m = np.ascontiguousarray(mask, dtype=np.bool_)
    out = np.empty_like(m)
    _dilate(m, _half_widths(radius_px), out)
    return out


def disk_opening(mask: np.ndarray, radius_px: float) -> np.ndarray:
    """``ndimage.binary_opening(mask, structure=_disk(radius_px))``: erosion, then dilation."""
    return disk_dilation(disk_erosion(mask, radius_px), radius_px)


def disk_closing(mask: np.ndarray, radius_px: float) -> np.ndarray:
    """``ndimage.binary_closing(mask, structure=_disk(radius_px))``: dilation, then erosion."""
    return disk_erosion(disk_dilation(mask, radius_px), radius_px)
