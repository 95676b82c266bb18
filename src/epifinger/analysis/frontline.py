"""The front line h(x) of the sheet's body, and the picture it is measured on.

Step 3 of the front pipeline: per pixel column, the top edge of the highest body pixel;
averaged over 1 l0 bins; bins within ``wall_margin`` (5 l0) of a side wall are left out (not
when periodic).  :func:`front_picture` is the Voronoi picture the pipeline measures (the rows
the sheet can occupy), :func:`sheet_front` steps 1-3 for the sheet alone; :class:`FrontGrid`
is the picture's rows and columns as the finger search reads them.  (The roughness std(h)
outside the fingers is :func:`~epifinger.analysis.front.front_roughness`.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .body import body_mask
from .frame import Frame
from .sheet import sheet_mask
from .voronoi import VoronoiImage, voronoi

__all__ = ["FrontProfile", "FrontGrid", "front_profile", "front_picture", "sheet_front",
           "CROP_MARGIN"]

#: the rows :func:`~epifinger.analysis.front.analyze_front` keeps above the highest pixel a
#: cell can reach [l0] (plus twice ``open_radius``): far more than the body's closing and
#: opening can reach
CROP_MARGIN = 2.0


@dataclass
class FrontProfile:
    """h(x) of the sheet body.

    ``x``, ``h``: bin centres and heights [l0] (``nan`` where the bin holds no body); ``valid``:
    bins used for statistics (outside the wall margins, finite h). ``col_top``: per pixel column.
    """

    x: np.ndarray
    h: np.ndarray
    valid: np.ndarray
    col_x: np.ndarray
    col_top: np.ndarray
    bin_width: float


def front_profile(
    body: np.ndarray,
    vimg: VoronoiImage,
    *,
    bin_width: float = 1.0,
    wall_margin: float = 5.0,
) -> FrontProfile:
    """Front height h(x): top edge of the highest body pixel per column, averaged per bin."""
    ny, nx = body.shape
    has = body.any(axis=0)
    top_row = ny - 1 - np.argmax(body[::-1, :], axis=0)
    col_top = np.where(has, vimg.y0 + (top_row + 1) * vimg.dy, np.nan)
    col_x = vimg.x_centres()
    Lx = nx * vimg.dx
    nb = max(1, int(round(Lx / bin_width)))
    bw = Lx / nb
    b = np.minimum((col_x / bw).astype(np.int64), nb - 1)
    s = np.bincount(b, weights=np.where(has, col_top, 0.0), minlength=nb)
    c = np.bincount(b, weights=has.astype(float), minlength=nb)
    with np.errstate(invalid="ignore", divide="ignore"):
        h = np.where(c > 0, s / np.maximum(c, 1), np.nan)
    x = (np.arange(nb) + 0.5) * bw
    valid = np.isfinite(h)
    if not vimg.periodic_x:
        valid &= (x > wall_margin) & (x < Lx - wall_margin)
    return FrontProfile(x, h, valid, col_x, col_top, bw)



def _first_row_above(yrow_c: np.ndarray, y: float) -> int:
    """The first row whose centre lies above ``y`` (``yrow_c`` ascending)."""
    return int(np.searchsorted(yrow_c, y, side="right"))


@dataclass(frozen=True)
class FrontGrid:
    """The picture's columns and rows as the finger search reads them [l0]: ``col_x``,
    ``col_top`` (the front's, per pixel column), ``yrow_c`` and ``yrow_top`` (each row's centre
    and top edge), the pixel size ``dx``, ``dy``, the image's ``nx``, ``ny``, its bottom ``y0``
    and width ``Lx``."""

    nx: int
    ny: int
    dx: float
    dy: float
    y0: float
    Lx: float
    periodic_x: bool
    col_x: np.ndarray
    col_top: np.ndarray
    yrow_c: np.ndarray
    yrow_top: np.ndarray

    @classmethod
    def of(cls, body: np.ndarray, vimg: VoronoiImage, front: FrontProfile) -> FrontGrid:
        ny, nx = body.shape
        dx, dy = vimg.dx, vimg.dy
        return cls(nx=nx, ny=ny, dx=dx, dy=dy, y0=vimg.y0, Lx=nx * dx,
                   periodic_x=vimg.periodic_x, col_x=front.col_x, col_top=front.col_top,
                   yrow_c=vimg.y0 + (np.arange(ny) + 0.5) * dy,
                   yrow_top=vimg.y0 + (np.arange(ny) + 1) * dy)

    @property
    def front_cols(self) -> int:
        """The columns that hold body (at least 1)."""
        return max(1, int(np.isfinite(self.col_top).sum()))

    def first_row_above(self, y: float) -> int:
        """The first row whose centre lies above ``y``."""
        return _first_row_above(self.yrow_c, y)

    def edge_x(self, a: int, b: int) -> tuple[float, float]:
        """The outer edges [l0] of the columns ``a`` and ``b``."""
        return float(self.col_x[a] - 0.5 * self.dx), float(self.col_x[b] + 0.5 * self.dx)


def front_picture(
    frame: Frame, *, resolution: float = 0.1, d_max: float = 0.75, open_radius: float = 0.75
) -> VoronoiImage:
    """The Voronoi picture :func:`analyze_front` measures: only the rows the sheet can occupy,
    with room for the body's closing and opening above its top (the rows left out are empty:
    the same results, fewer pixels)."""
    return voronoi(frame, resolution=resolution, d_max=d_max,
                   top_margin=CROP_MARGIN + 2.0 * open_radius)


def sheet_front(
    frame: Frame,
    *,
    vimg: VoronoiImage | None = None,
    resolution: float = 0.1,
    d_max: float = 0.75,
    open_radius: float = 0.75,
    bin_width: float = 1.0,
    wall_margin: float = 5.0,
) -> tuple[VoronoiImage, np.ndarray, FrontProfile]:
    """Steps 1-3 of :func:`analyze_front` for the sheet alone: (picture, body, front h(x)),
    the same as its ``vimg``, ``body`` and ``front``, without the detached components, the
    fingers or the protrusions (for the measures that need only h(x): the division depths)."""
    if vimg is None:
        vimg = front_picture(frame, resolution=resolution, d_max=d_max, open_radius=open_radius)
    body = body_mask(sheet_mask(vimg), vimg.dx, open_radius, vimg.periodic_x)
    return vimg, body, front_profile(body, vimg, bin_width=bin_width, wall_margin=wall_margin)
