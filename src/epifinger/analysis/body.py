"""The sheet's body, and the one-cell protrusions it leaves out.

Step 2 of the front pipeline: the **body** is the sheet with its interstices filled (the
holes where three or four cells meet, then the gaps narrower than ``2 close_radius``), after a
morphological opening with a disk of radius ``open_radius`` (default 0.75 l0), which removes
every structure narrower than 1.5 l0 (one-cell chains).  The removed, attached pieces are the
**one-cell protrusions** (width <= 1.5 l0; counted when at least ``min_length`` = 3 l0 long,
measured as their largest distance from the body).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from .morphology import disk_closing, disk_opening
from .sheet import _EIGHT, _FOUR
from .voronoi import VoronoiImage

__all__ = ["body_mask", "protrusions"]


def _disk(radius_px: float) -> np.ndarray:
    r = int(np.floor(radius_px))
    y, x = np.mgrid[-r : r + 1, -r : r + 1]
    return (x * x + y * y) <= radius_px * radius_px + 1e-9


def _fill_holes(m: np.ndarray) -> np.ndarray:
    """``ndimage.binary_fill_holes(m)``: the unset pixels not 4-connected to the image's edge
    set; found by labelling the unset pixels once instead of dilating from the edge."""
    bg, n = ndimage.label(~m, structure=_FOUR)
    if n == 0:
        return m.copy()
    edge = np.zeros(n + 1, bool)
    edge[bg[0]] = edge[bg[-1]] = edge[bg[:, 0]] = edge[bg[:, -1]] = True
    edge[0] = True  # label 0: the set pixels
    return m | ~edge[bg]


def body_mask(
    sheet: np.ndarray,
    dx: float,
    open_radius: float = 0.75,
    periodic_x: bool = False,
    close_radius: float = 0.3,
):
    """The sheet body: interstices filled, then opened with a disk of radius ``open_radius`` [l0].

    The Voronoi mask of a confluent sheet has small holes where three or four cells meet (D
    exceeds D_max there); they are filled first (holes enclosed by the sheet, then gaps narrower
    than ``2 close_radius`` by a closing) so that the opening removes only structures narrower
    than ``2 open_radius``. ``open_radius = 0`` skips the opening.
    """
    pad = int(np.ceil(max(open_radius, close_radius) / dx)) + 2
    if periodic_x:
        m = np.pad(sheet, ((pad, pad), (pad, pad)), mode="wrap")
        m[:pad] = False
        m[-pad:] = False
    else:
        m = np.pad(sheet, pad, mode="constant")
    # (morphology.disk_*: the ndimage operations with the structure _disk, exactly, and
    # 6-24x faster; the holes: ndimage.binary_fill_holes, by labelling)
    if close_radius > 0:
        m = disk_closing(m, close_radius / dx)
    m = _fill_holes(m)
    if open_radius > 0:
        m = disk_opening(m, open_radius / dx)
    return m[pad:-pad, pad:-pad]


def protrusions(
    sheet: np.ndarray,
    body: np.ndarray,
    vimg: VoronoiImage,
    *,
    max_width: float = 1.5,
    min_length: float = 3.0,
    wall_margin: float = 5.0,
) -> list[dict]:
    """One-cell-wide protrusions: attached pieces of the sheet outside the body.

    Each is a dict with ``length`` (largest distance from the body [l0]), ``width`` (twice the
    largest distance to the outside of the sheet [l0]), ``x``, ``y`` (its farthest point). Only
    pieces with ``width <= max_width`` and ``length >= min_length`` away from the wall margins.
    """
    thin = sheet & ~body
    if not thin.any() or not body.any():
        return []
    lab, n = ndimage.label(thin, structure=_EIGHT)
    dist_body = ndimage.distance_transform_edt(~body, sampling=(vimg.dy, vimg.dx))
    dist_out = ndimage.distance_transform_edt(sheet, sampling=(vimg.dy, vimg.dx))
    touching = ndimage.binary_dilation(body, structure=_EIGHT)
    nx = sheet.shape[1]
    Lx = nx * vimg.dx
    out = []
    for k, sl in enumerate(ndimage.find_objects(lab), start=1):
        if sl is None:
            continue
        m = lab[sl] == k
        if not (touching[sl] & m).any():
            continue
        db = np.where(m, dist_body[sl], -1.0)
        length = float(db.max())
        width = float(2.0 * dist_out[sl][m].max())
        if length < min_length or width > max_width + 1e-9:
            continue
        j, i = np.unravel_index(np.argmax(db), m.shape)
        x = (i + sl[1].start + 0.5) * vimg.dx
        y = vimg.y0 + (j + sl[0].start + 0.5) * vimg.dy
        if not vimg.periodic_x and (x < wall_margin or x > Lx - wall_margin):
            continue
        out.append({"length": length, "width": width, "x": float(x), "y": float(y)})
    return out

