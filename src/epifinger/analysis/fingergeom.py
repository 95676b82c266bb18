"""A finger's geometry: its mask's pixels, base, tip, axis, length and width.

Given a finger's mask and the baseline ``y_b`` (:mod:`.fingersearch` finds both): ``L_f =
y_tip - y_b`` with ``y_tip`` the top of the mask; the axis e_f is the least-squares line
through the centroids of the mask's rows between L_f/3 and 3 L_f/4 above ``y_b`` (above a
skirt, below the tip's rounding: ``axis="midline"``; ``"base_tip"`` runs it from the centroid
of the finger's lowest 1 l0 to the tip; ``"principal"`` is the principal axis of the mask's
pixels), the base point where it crosses ``y_b``, the tip point the far end of the mask along
it; ``W_f`` is the chord at mid-height through the axis, times ``|e_f . y|`` (the perpendicular
width of a tilted strip).  Each step is a function: :func:`finger_pixels`, :func:`tip_point`,
:func:`finger_axis`, :func:`mid_width`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from .frontline import FrontGrid

__all__ = ["Finger", "FingerPixels", "AXES", "AXIS", "finger_pixels", "tip_point",
           "finger_axis", "mid_width"]

#: how :func:`~epifinger.analysis.front.find_fingers` draws a finger's axis unless told (its
#: ``axis``)
AXES = ("base_tip", "principal", "midline")
AXIS = "midline"


@dataclass
class Finger:
    """One attached finger.

    Attributes
    ----------
    length : float
        L_f = y_tip - y_b [l0].
    width : float
        W_f, perpendicular width at mid-height [l0].
    tip, base : (2,) float
        Tip and base points [l0]; ``axis`` (2,) unit vector base -> tip (e_f); ``normal`` (2,)
        the transverse unit vector e_t (e_f rotated by -90 degrees: +x for a vertical finger).
    baseline : float
        y_b [l0].
    mask : (ny, nx) bool
        Finger pixels (body above y_b connected to the core).
    cells, elements : int arrays
        Cells / elements whose pixel lies in the mask.
    leaders : int array
        Cells of the finger that are leaders now.
    x_window : (float, float)
        The finger's footprint on the front [l0]: the columns around it whose top lies above
        y_b (its skirt included); the roughness leaves them out.
    """

    length: float
    width: float
    tip: np.ndarray
    base: np.ndarray
    axis: np.ndarray
    normal: np.ndarray
    baseline: float
    mask: np.ndarray
    cells: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    elements: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    leaders: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    had_leader: bool = False
    x_window: tuple[float, float] = (0.0, 0.0)
    _runs: tuple | None = None

    @property
    def aspect(self) -> float:
        return self.length / self.width if self.width > 0 else float("inf")

    @property
    def y_tip(self) -> float:
        return float(self.tip[1])

def _principal_axis(px, py, guess, yb, dy):
    """(base, tip, axis) of a finger from its pixel centres: the principal axis of the pixels
    (through their centroid) nearest ``guess``, pointing up; the base where it crosses y_b and
    the tip at the far end of the pixels along it (half a pixel beyond the last centre)."""
    c = np.array([px.mean(), py.mean()])
    d = np.stack([px - c[0], py - c[1]])
    _, vecs = np.linalg.eigh(d @ d.T)
    ax = vecs[:, np.argmax(np.abs(vecs.T @ guess))]
    if ax[1] < 0:
        ax = -ax
    if abs(ax[1]) < 1e-6:  # a horizontal axis cannot cross y_b: keep the base-to-tip one
        ax = guess
    return _base_tip_along(c, ax, px, py, yb, dy)


def _base_tip_along(c, ax, px, py, yb, dy):
    """(base, tip, axis) for the line through ``c`` along ``ax``: the base where it crosses
    y_b, the tip half a pixel beyond the farthest pixel centre along it."""
    base = c + ax * (yb - c[1]) / ax[1]
    proj = (px - base[0]) * ax[0] + (py - base[1]) * ax[1]
    tip = base + ax * (proj.max() + 0.5 * dy)
    return base, tip, ax


def _midline_axis(px, py, guess, yb, y_tip, dy):
    """(base, tip, axis) of a finger from its pixel centres: the least-squares line x = a + b y
    through the centroids of the mask's rows between heights L/3 and 3L/4 above y_b, where
    neither a skirt at the base nor the rounding of the tip reaches (the tip's rows of a
    tilted finger are cut off on one side); the base where it crosses y_b, the tip at the far
    end of the pixels along it.  Too few rows (a finger of a few pixels): the ``guess`` axis."""
    length = y_tip - yb
    up = (py >= yb + length / 3.0) & (py <= yb + 0.75 * length)
    rows, inv = np.unique(py[up], return_inverse=True)
    if rows.size < 3:
        ax = guess
    else:
        xc = np.bincount(inv, weights=px[up]) / np.bincount(inv)
        b = np.polyfit(rows, xc, 1)[0]
        ax = np.array([b, 1.0]) / np.hypot(b, 1.0)
    c = np.array([px[up].mean(), py[up].mean()]) if up.any() else np.array([px.mean(), yb])
    return _base_tip_along(c, ax, px, py, yb, dy)


@dataclass(frozen=True)
class FingerPixels:
    """The pixel centres of a finger's mask [l0] (``px``, ``py``, in raster order), the top
    edge ``y_tip`` of its highest row and that row's centre ``y_top_c``, and its base point
    ``base``: the centroid of the columns of its lowest 1 l0, on y_b (of its lowest row's 1 l0
    when it has no pixel within 1 l0 of y_b)."""

    px: np.ndarray
    py: np.ndarray
    y_tip: float
    y_top_c: float
    base: np.ndarray


def finger_pixels(mask: np.ndarray, grid: FrontGrid, yb: float) -> FingerPixels:
    """The :class:`FingerPixels` of the finger's ``mask`` above the baseline ``yb``."""
    col_x, yrow_c = grid.col_x, grid.yrow_c
    rows = np.flatnonzero(mask.any(axis=1))
    jtop = rows.max()
    y_tip = float(grid.yrow_top[jtop])
    # (the pixels are looked up in the mask's own rows, j_lo..jtop: the same, in order)
    j_lo = int(rows.min())
    sub, yc = mask[j_lo : jtop + 1], yrow_c[j_lo : jtop + 1, None]
    base_sel = sub & (yc <= yb + 1.0)
    if not base_sel.any():
        base_sel = sub & (yc <= yrow_c[j_lo] + 1.0)
    _, ii = np.nonzero(base_sel)
    base = np.array([col_x[ii].mean(), yb])
    jj, ii = np.nonzero(sub)
    jj += j_lo
    return FingerPixels(col_x[ii], yrow_c[jj], y_tip, yrow_c[jtop], base)


def tip_point(pix: FingerPixels, tip_depth: float, dy: float) -> np.ndarray:
    """The tip point: from the centroid of the top ``tip_depth`` of the finger, moved to the
    far end along the current axis from the base (the centroid of the pixels within
    ``tip_depth`` of the largest projection) a few times; for a tilted finger this converges
    onto its axis."""
    px, py, base, y_tip = pix.px, pix.py, pix.base, pix.y_tip
    top = py >= pix.y_top_c - tip_depth
    tip = np.array([px[top].mean(), y_tip])
    for _ in range(8):
        ax = tip - base
        ax = ax / max(np.hypot(*ax), 1e-12)
        proj = (px - base[0]) * ax[0] + (py - base[1]) * ax[1]
        far = proj >= proj.max() - tip_depth
        c = np.array([px[far].mean(), py[far].mean()])
        new_tip = base + ax * (proj.max() + 0.5 * dy) + (c - base - ax * ((c - base) @ ax))
        if new_tip[1] < y_tip - tip_depth:
            break  # a side lobe further along a tilted axis: keep the tip at the top
        if np.hypot(*(new_tip - tip)) < 1e-6:
            break
        tip = new_tip
    return tip


def finger_axis(pix: FingerPixels, tip: np.ndarray, yb: float, dy: float, axis: str):
    """(base, tip, e_f) of the finger by the method ``axis`` (one of :data:`AXES`), from its
    pixels, its base-to-tip points (``pix.base``, ``tip``) and the baseline ``yb``."""
    base = pix.base
    ax = tip - base
    ax = ax / np.hypot(*ax) if np.hypot(*ax) > 0 else np.array([0.0, 1.0])
    if axis == "principal":
        base, tip, ax = _principal_axis(pix.px, pix.py, ax, yb, dy)
    elif axis == "midline":
        base, tip, ax = _midline_axis(pix.px, pix.py, ax, yb, pix.y_tip, dy)
    return base, tip, ax


def mid_width(mask: np.ndarray, grid: FrontGrid, base: np.ndarray, ax: np.ndarray, yb: float,
              length: float) -> float:
    """W_f: the run of the mask's row at mid-height (``yb + length / 2``) that the axis
    crosses (the longest run when it crosses none), times ``|e_f . y|``."""
    ymid = yb + 0.5 * length
    jm = int(np.clip(np.floor((ymid - grid.y0) / grid.dy), 0, grid.ny - 1))
    row = mask[jm]
    width = 0.0
    if row.any():
        rlab, nr = ndimage.label(row)
        xa = base[0] + (ymid - base[1]) * (ax[0] / ax[1] if ax[1] != 0 else 0.0)
        ia = int(np.clip(np.floor(xa / grid.dx), 0, grid.nx - 1))
        if rlab[ia] > 0:
            run = rlab[ia]
        else:
            run = int(np.argmax(np.bincount(rlab[rlab > 0]))) if nr else 0
        width = float((rlab == run).sum() * grid.dx * abs(ax[1]))
    return width
