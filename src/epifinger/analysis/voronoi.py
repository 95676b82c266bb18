"""Generalized Voronoi picture of the tissue (paper, "Generalized Voronoi construction").

A point x belongs to cell i when ``D_i(x) = d_i1(x) + d_i2(x) - S_i`` (distances to the two
elements minus their separation) is the smallest over all cells and below ``D_max``; otherwise it
lies outside the tissue. ``D_i < D_max`` is an ellipse with foci at the elements and semi-major axis
``(S_i + D_max) / 2``, so each cell can only own pixels inside that ellipse's bounding box. The
kernel visits, for each cell, only those pixels (a bounded search: cost ~ cells x pixels per cell,
independent of the number of cells per pixel) and keeps the smallest D per pixel. Ties go to the
lowest cell index, exactly as ``argmin`` over all cells does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from .frame import Frame

__all__ = ["VoronoiImage", "voronoi", "voronoi_arrays", "voronoi_bruteforce", "grid_shape"]

D_MAX_DEFAULT = 0.75
RESOLUTION_DEFAULT = 0.1


@dataclass
class VoronoiImage:
    """A label image over the box.

    Attributes
    ----------
    labels : (ny, nx) int32
        Cell index (row pair index c) owning each pixel, -1 outside the tissue. Row 0 is the bottom
        (y = 0): ``labels[j, i]`` is the pixel centred at ``((i + 0.5) dx, y0 + (j + 0.5) dy)``.
    element : (ny, nx) int32
        Element (2c or 2c + 1) of the owning cell nearer to the pixel, -1 outside.
    dmin : (ny, nx) float32
        The smallest D at the pixel (``inf`` where no cell is within ``D_max``).
    dx, dy : float
        Pixel size [l0].
    y0 : float
        Bottom of the image [l0] (0 unless cropped).
    periodic_x : bool
    """

    labels: np.ndarray
    element: np.ndarray
    dmin: np.ndarray
    dx: float
    dy: float
    y0: float = 0.0
    periodic_x: bool = False

    @property
    def mask(self) -> np.ndarray:
        return self.labels >= 0

    @property
    def shape(self) -> tuple[int, int]:
        return self.labels.shape

    def x_centres(self) -> np.ndarray:
        return (np.arange(self.labels.shape[1]) + 0.5) * self.dx

    def y_centres(self) -> np.ndarray:
        return self.y0 + (np.arange(self.labels.shape[0]) + 0.5) * self.dy

    def pixel_of(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(row, col) pixel indices of points (clipped into the image)."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        ny, nx = self.labels.shape
        x = xy[:, 0] % (nx * self.dx) if self.periodic_x else xy[:, 0]
        col = np.clip(np.floor(x / self.dx).astype(np.int64), 0, nx - 1)
        row = np.clip(np.floor((xy[:, 1] - self.y0) / self.dy).astype(np.int64), 0, ny - 1)
        return row, col


def grid_shape(Lx: float, height: float, resolution: float) -> tuple[int, int, float, float]:
    """(ny, nx, dx, dy): pixels of size close to ``resolution`` that tile the box exactly."""
    nx = max(1, int(round(Lx / resolution)))
    ny = max(1, int(round(height / resolution)))
    return ny, nx, Lx / nx, height / ny


@numba.njit(cache=True)
def _scatter(p1, p2, d_max, nx, ny, dx, dy, y0, periodic, labels, element, dmin):
    n = p1.shape[0]
    for c in range(n):
        x1 = p1[c, 0]
        y1 = p1[c, 1]
        x2 = p2[c, 0]
        y2 = p2[c, 1]
        s = np.sqrt((x1 - x2) ** 2 + (y1 - y2) ** 2)
        a = 0.5 * (s + d_max)
        cx = 0.5 * (x1 + x2)
        cy = 0.5 * (y1 + y2)
        # pixel centre (i + 0.5) dx within [cx - a, cx + a]
        i0 = int(np.ceil((cx - a) / dx - 0.5))
        i1 = int(np.floor((cx + a) / dx - 0.5))
        j0 = int(np.ceil((cy - a - y0) / dy - 0.5))
        j1 = int(np.floor((cy + a - y0) / dy - 0.5))
        if j0 < 0:
            j0 = 0
        if j1 > ny - 1:
            j1 = ny - 1
        if not periodic:
            if i0 < 0:
                i0 = 0
            if i1 > nx - 1:
                i1 = nx - 1
        elif i1 - i0 >= nx:
            i1 = i0 + nx - 1
        for j in range(j0, j1 + 1):
            py = y0 + (j + 0.5) * dy
            ey1 = (py - y1) ** 2
            ey2 = (py - y2) ** 2
            for i in range(i0, i1 + 1):
                px = (i + 0.5) * dx
                d1 = np.sqrt((px - x1) ** 2 + ey1)
                d2 = np.sqrt((px - x2) ** 2 + ey2)
                d = d1 + d2 - s
                if d < d_max:
                    ii = i % nx if periodic else i
                    if d < dmin[j, ii] or (d == dmin[j, ii] and c < labels[j, ii]):
                        dmin[j, ii] = d
                        labels[j, ii] = c
                        element[j, ii] = 2 * c if d1 <= d2 else 2 * c + 1


def voronoi_arrays(
    p1: np.ndarray,
    p2: np.ndarray,
    Lx: float,
    Ly: float,
    *,
    resolution: float = RESOLUTION_DEFAULT,
    d_max: float = D_MAX_DEFAULT,
    periodic_x: bool = False,
    y_range: tuple[float, float] | None = None,
    top_margin: float | None = None,
) -> VoronoiImage:
    """Generalized Voronoi label image of cells given by their element positions.

    Parameters
    ----------
    p1, p2 : (C, 2) float
        The two elements of every cell [l0], simulation coordinates. With ``periodic_x``, ``p2``
        must be unwrapped next to ``p1`` (as :attr:`Frame.p2` is).
    Lx, Ly : float
        Box size [l0].
    resolution : float
        Pixel size [l0] (adjusted so that pixels tile the box exactly).
    d_max : float
        D_max [l0]; 0.75 in the paper (Table S1).
    y_range : (y_lo, y_hi), optional
        Cover only this band of the box (e.g. to crop a tall, mostly empty box).
    top_margin : float, optional
        Without ``y_range``: cover the box's pixel rows (the same pixels as the whole box's
        image) only up to ``top_margin`` [l0] above the highest pixel any cell can reach (its
        highest element + ``d_max``).  The rows left out are empty in the whole image, so
        every pixel kept is the same; the analysis of a sheet filling the lower part of a tall
        box then handles only the rows it occupies.
    """
    p1 = np.ascontiguousarray(p1, dtype=np.float64).reshape(-1, 2)
    p2 = np.ascontiguousarray(p2, dtype=np.float64).reshape(-1, 2)
    y_lo, y_hi = (0.0, float(Ly)) if y_range is None else (float(y_range[0]), float(y_range[1]))
    ny, nx, dx, dy = grid_shape(Lx, y_hi - y_lo, resolution)
    if top_margin is not None and y_range is None and len(p1):
        ymax = max(float(p1[:, 1].max()), float(p2[:, 1].max()))
        ny = min(ny, max(1, int(np.ceil((ymax + d_max + top_margin) / dy))))
    labels = np.full((ny, nx), -1, np.int32)
    element = np.full((ny, nx), -1, np.int32)
    dmin = np.full((ny, nx), np.inf, np.float64)
    _scatter(p1, p2, float(d_max), nx, ny, dx, dy, y_lo, bool(periodic_x), labels, element, dmin)
    return VoronoiImage(labels, element, dmin.astype(np.float32), dx, dy, y_lo, bool(periodic_x))


def voronoi(
    frame: Frame,
    *,
    resolution: float = RESOLUTION_DEFAULT,
    d_max: float = D_MAX_DEFAULT,
    y_range: tuple[float, float] | None = None,
    top_margin: float | None = None,
) -> VoronoiImage:
    """Generalized Voronoi image of a :class:`Frame` (see :func:`voronoi_arrays`)."""
    return voronoi_arrays(
        frame.p1,
        frame.p2,
        frame.Lx,
        frame.Ly,
        resolution=resolution,
        d_max=d_max,
        periodic_x=frame.periodic_x,
        y_range=y_range,
        top_margin=top_margin,
    )


def voronoi_bruteforce(
    p1, p2, Lx, Ly, *, resolution=RESOLUTION_DEFAULT, d_max=D_MAX_DEFAULT, periodic_x=False
) -> np.ndarray:
    """Reference labels: D of every cell at every pixel, argmin, -1 where min D >= D_max.

    Quadratic in memory; for tests on small inputs only.
    """
    p1 = np.asarray(p1, np.float64).reshape(-1, 2)
    p2 = np.asarray(p2, np.float64).reshape(-1, 2)
    ny, nx, dx, dy = grid_shape(Lx, Ly, resolution)
    px = (np.arange(nx) + 0.5) * dx
    py = (np.arange(ny) + 0.5) * dy
    X, Y = np.meshgrid(px, py)
    s = np.sqrt(((p1 - p2) ** 2).sum(1))
    best = np.full((ny, nx), np.inf)
    lab = np.full((ny, nx), -1, np.int64)
    shifts = (-Lx, 0.0, Lx) if periodic_x else (0.0,)
    for c in range(p1.shape[0]):
        d = np.full((ny, nx), np.inf)
        for sh in shifts:
            d1 = np.sqrt((X - p1[c, 0] - sh) ** 2 + (Y - p1[c, 1]) ** 2)
            d2 = np.sqrt((X - p2[c, 0] - sh) ** 2 + (Y - p2[c, 1]) ** 2)
            d = np.minimum(d, d1 + d2 - s[c])
        better = d < best
        best[better] = d[better]
        lab[better] = c
    lab[best >= d_max] = -1
    return lab
