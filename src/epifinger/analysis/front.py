"""Sheet, front height, baseline, fingers, roughness, one-cell protrusions and detachments.

All geometry is measured on the generalized Voronoi mask (:mod:`.voronoi`), never on the highest
element of a column: the edge of this tissue is a thinning gradient with loose cells in it.

Pipeline for one frame (:func:`analyze_front`):

1. **Components** of the tissue mask (4-connected; joined across the seam when periodic in x).
   The **sheet** is the largest one; every other component is *detached* and is classified as
   ``"small"`` (fewer than ``cluster_min`` cells: loose cells and chains) or ``"cluster"``.
2. **Body**: the sheet after a morphological opening with a disk of radius ``open_radius``
   (default 0.75 l0), which removes every structure narrower than 1.5 l0 (one-cell chains). The
   removed, attached pieces are the **one-cell protrusions** (width <= 1.5 l0; counted when at
   least ``min_length`` = 3 l0 long, measured as their largest distance from the body).
3. **Front** h(x): per pixel column, the top edge of the highest body pixel; averaged over 1 l0
   bins; bins within ``wall_margin`` (5 l0) of a side wall are left out (not when periodic).
4. **Fingers**: connected parts ("cores") of the body above ``y_b + threshold`` (3 l0), except
   where the core reaches into a wall margin or the finger's tip lies in one (the cells that
   climb a side wall); the baseline ``y_b`` is the median of h over valid bins outside the
   fingers' base windows, iterated to a fixed point (with ``require_leader``, a core holding no
   leader is no finger and stays in the median). A base window is the contiguous run of pixel
   columns around the core whose top exceeds ``y_b`` by half the threshold (with
   ``require_leader``; without it, by half a pixel), split between neighbouring cores at the
   lowest column; a core whose window spans more than half the front is no finger. A finger's
   mask is the part of the body above ``y_b`` connected to its core, limited (below the core)
   to the columns more than half the threshold above ``y_b`` within its window. A
   finger must hold a leader (current, or a cell id that has been a leader) unless
   ``require_leader=False``; it is attached by construction (it is part of the sheet). ``L_f =
   y_tip - y_b`` with ``y_tip`` the top of the finger's mask; the axis e_f is the least-squares
   line through the centroids of the mask's rows between L_f/3 and 3 L_f/4 above ``y_b`` (above
   a skirt, below the tip's rounding: ``axis="midline"``; ``"base_tip"`` runs it from the
   centroid of the finger's lowest 1 l0 to the tip), the base point where it crosses ``y_b``,
   the tip point the far end of the mask along it; ``W_f`` is the chord at mid-height through
   the axis, times ``|e_f . y|`` (the perpendicular width of a tilted strip).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from .frame import TYPE_LEADER, Frame
from .morphology import disk_closing, disk_opening
from .voronoi import VoronoiImage, voronoi

__all__ = [
    "TissueParts",
    "Component",
    "FrontProfile",
    "Finger",
    "FrontAnalysis",
    "tissue_parts",
    "sheet_mask",
    "front_picture",
    "sheet_front",
    "body_mask",
    "front_profile",
    "find_fingers",
    "protrusions",
    "analyze_front",
    "detachment_series",
    "front_roughness",
]

_FOUR = ndimage.generate_binary_structure(2, 1)
_EIGHT = ndimage.generate_binary_structure(2, 2)


@dataclass
class Component:
    """A detached component of the tissue mask."""

    cells: np.ndarray
    area: float
    centroid: tuple[float, float]
    kind: str  # "small" or "cluster"
    has_leader: bool

    @property
    def n_cells(self) -> int:
        return int(self.cells.size)


@dataclass
class TissueParts:
    """The tissue mask split into the sheet and detached components.

    ``cell_component[c]`` is 0 for sheet cells, k >= 1 for the k-th detached component, -1 for a
    cell that owns no pixel.
    """

    sheet: np.ndarray
    components: list[Component]
    cell_component: np.ndarray
    sheet_cells: np.ndarray

    @property
    def n_detached_cells(self) -> int:
        return int(sum(c.n_cells for c in self.components))

    def count(self, kind: str) -> int:
        return sum(1 for c in self.components if c.kind == kind)


def _label_components(mask: np.ndarray, periodic_x: bool, structure=_FOUR):
    lab, n = ndimage.label(mask, structure=structure)
    if periodic_x and n > 1:
        # union components that touch across the x seam
        parent = np.arange(n + 1)

        def find(a):
            while parent[a] != a:
                parent[a] = parent[parent[a]]
                a = parent[a]
            return a

        left, right = lab[:, 0], lab[:, -1]
        for a, b in zip(left[(left > 0) & (right > 0)], right[(left > 0) & (right > 0)]):
            ra, rb = find(a), find(b)
            if ra != rb:
                parent[max(ra, rb)] = min(ra, rb)
        roots = np.array([find(a) for a in range(n + 1)])
        uniq, new = np.unique(roots, return_inverse=True)
        lab = new[lab].astype(np.int32)
        n = len(uniq) - 1
    return lab, n


def _centres_of_components(lab: np.ndarray, n: int, skip: int) -> np.ndarray:
    """(n, 2) (row, col) pixel centroids of the components 1..n of ``lab``, those of ``skip``
    (the sheet, most of the image) left as NaN: ``ndimage.center_of_mass`` of the others, the
    same sums (each component's pixels in raster order) over their pixels only."""
    rows, cols = np.nonzero((lab > 0) & (lab != skip))
    k = lab[rows, cols]
    cnt = np.bincount(k, minlength=n + 1)[1:].astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        cy = np.bincount(k, weights=rows.astype(np.float64), minlength=n + 1)[1:] / cnt
        cx = np.bincount(k, weights=cols.astype(np.float64), minlength=n + 1)[1:] / cnt
    return np.stack([cy, cx], axis=1)


def _largest(areas: np.ndarray) -> int:
    """The label of the largest component (the first of equals) from the areas of 1..n."""
    return int(np.argmax(areas)) + 1


def sheet_mask(vimg: VoronoiImage) -> np.ndarray:
    """The sheet alone: the largest component of the tissue mask, as :func:`tissue_parts`
    finds it, without the census of the detached components."""
    lab, n = _label_components(vimg.mask, vimg.periodic_x)
    if n == 0:
        return np.zeros_like(vimg.mask)
    return lab == _largest(np.bincount(lab.ravel(), minlength=n + 1)[1:])


def _largest_share(cells: np.ndarray, comps: np.ndarray, ncell: int, n: int,
                   table: bool | None = None):
    """(the cells that own a pixel, each cell's component) from the pixels' cell and component
    labels: the component holding most of the cell's pixels, the lowest label on a tie (0 for
    cells owning none).  The (cell, component) pairs are counted in a table of ncell x (n + 1)
    while it is small against the pixels (``table`` None), else as sorted unique keys; both
    give the keys in ascending order, so the same result."""
    key = cells * (n + 1) + comps
    if table is None:
        table = ncell * (n + 1) <= 4 * key.size + 1024
    if table:
        counts = np.bincount(key, minlength=ncell * (n + 1))
        uk = np.flatnonzero(counts)
        cnt = counts[uk]
    else:
        uk, cnt = np.unique(key, return_counts=True)
    kc, kk = uk // (n + 1), uk % (n + 1)
    best = np.lexsort((-cnt, kc))  # per cell, largest count first
    kc_s, kk_s = kc[best], kk[best]
    first = np.ones(kc_s.size, bool)
    first[1:] = kc_s[1:] != kc_s[:-1]
    cell_label = np.zeros(ncell, np.int64)
    cell_label[kc_s[first]] = kk_s[first]
    return kc_s[first], cell_label


def tissue_parts(
    frame: Frame, vimg: VoronoiImage, *, cluster_min: int = 10
) -> TissueParts:
    """Split the mask into the sheet (largest component) and detached components."""
    lab, n = _label_components(vimg.mask, vimg.periodic_x)
    ncell = frame.n_cells
    cell_comp = np.full(ncell, -1, np.int64)
    if n == 0:
        return TissueParts(np.zeros_like(vimg.mask), [], cell_comp, np.zeros(0, np.int64))
    areas = np.bincount(lab.ravel(), minlength=n + 1)[1:]
    sheet_label = _largest(areas)
    # each cell -> the component holding most of its pixels (the lowest label on a tie)
    owned = vimg.labels >= 0
    cl = vimg.labels[owned].astype(np.int64)
    co = lab[owned]
    cells_owning, cell_label = _largest_share(cl, co, ncell, n)
    # cells owning no pixel: the component at their centre
    none = np.ones(ncell, bool)
    none[cells_owning] = False
    if none.any():
        r, c = vimg.pixel_of(frame.cell_centre[none])
        cell_label[none] = lab[r, c]
    # renumber: sheet -> 0, others -> 1.. in label order, no pixel -> -1
    comps: list[Component] = []
    ctype = frame.cell_type
    remap = {sheet_label: 0}
    com = _centres_of_components(lab, n, sheet_label)
    for k in range(1, n + 1):
        if k == sheet_label:
            continue
        cells = np.flatnonzero(cell_label == k)
        if cells.size == 0:
            continue
        remap[k] = len(comps) + 1
        cy, cx = com[k - 1]
        comps.append(
            Component(
                cells=cells,
                area=float(areas[k - 1] * vimg.dx * vimg.dy),
                centroid=(float((cx + 0.5) * vimg.dx), float(vimg.y0 + (cy + 0.5) * vimg.dy)),
                kind="cluster" if cells.size >= cluster_min else "small",
                has_leader=bool((ctype[cells] == TYPE_LEADER).any()),
            )
        )
    remap_arr = np.full(n + 1, -1, np.int64)
    for k, v in remap.items():
        remap_arr[k] = v
    cell_comp = np.where(cell_label > 0, remap_arr[cell_label], -1)
    sheet = lab == sheet_label
    return TissueParts(sheet, comps, cell_comp, np.flatnonzero(cell_comp == 0))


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


def _windows_for_cores(col_top, yb, core_cols, tol=0.0):
    """Base window (first, last column) of each core; shared windows split at the lowest column."""
    above = np.isfinite(col_top) & (col_top > yb + tol)
    nx = col_top.size
    out = []
    for lo, hi in core_cols:
        a = lo
        while a > 0 and above[a - 1]:
            a -= 1
        b = hi
        while b < nx - 1 and above[b + 1]:
            b += 1
        out.append([a, b])
    order = np.argsort([c[0] for c in core_cols])
    for i, j in zip(order[:-1], order[1:]):
        if out[j][0] <= core_cols[i][1] or out[i][1] >= core_cols[j][0]:
            lo, hi = core_cols[i][1], core_cols[j][0]
            if hi > lo:
                seg = np.where(np.isfinite(col_top[lo : hi + 1]), col_top[lo : hi + 1], -np.inf)
                lowest = np.flatnonzero(seg == seg.min())
                cut = lo + int(lowest[lowest.size // 2])  # middle of a flat saddle
            else:
                cut = lo
            # (clamped to the image: a cut at its last column leaves an empty window, a > b)
            out[i][1] = max(min(out[i][1], cut - 1), 0)
            out[j][0] = min(max(out[j][0], cut + 1), nx - 1)
    return out


#: the rows :func:`analyze_front` keeps above the highest pixel a cell can reach [l0] (plus
#: twice ``open_radius``): far more than the body's closing and opening can reach
CROP_MARGIN = 2.0

#: how :func:`find_fingers` draws a finger's axis unless told (its ``axis``)
AXES = ("base_tip", "principal", "midline")
AXIS = "midline"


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


def _first_row_above(yrow_c: np.ndarray, y: float) -> int:
    """The first row whose centre lies above ``y`` (``yrow_c`` ascending)."""
    return int(np.searchsorted(yrow_c, y, side="right"))


def _label_from_row(mask: np.ndarray, j0: int):
    """``ndimage.label`` (4-connected) of ``mask`` with its rows below ``j0`` left out: the rows
    from ``j0`` on are labelled alone (the same labels, in the same order, as the whole image
    with those rows cleared)."""
    lab = np.zeros(mask.shape, np.int32)
    sub, n = ndimage.label(mask[j0:], structure=_FOUR)
    lab[j0:] = sub
    return lab, n


def _near_set(mask: np.ndarray, rows: np.ndarray, cols: np.ndarray, reach: int) -> np.ndarray:
    """For each pixel (rows[i], cols[i]): whether a set pixel of ``mask`` lies within ``reach``
    4-connected steps (|dr| + |dc| <= reach), i.e. ``ndimage.binary_dilation(mask, _FOUR,
    iterations=reach)`` at those pixels, looked up in a window around each instead of dilating
    the whole image."""
    ny, nx = mask.shape
    d = np.abs(np.arange(-reach, reach + 1))
    diamond = (d[:, None] + d[None, :]) <= reach
    out = np.zeros(rows.size, bool)
    for i, (r, c) in enumerate(zip(rows.tolist(), cols.tolist())):
        r0, r1 = max(r - reach, 0), min(r + reach + 1, ny)
        c0, c1 = max(c - reach, 0), min(c + reach + 1, nx)
        win = diamond[r0 - r + reach : r1 - r + reach, c0 - c + reach : c1 - c + reach]
        out[i] = bool((mask[r0:r1, c0:c1] & win).any())
    return out


def find_fingers(
    body: np.ndarray,
    vimg: VoronoiImage,
    front: FrontProfile,
    frame: Frame | None = None,
    *,
    threshold: float = 3.0,
    wall_margin: float = 5.0,
    require_leader: bool = True,
    leader_ids: set | np.ndarray | None = None,
    tip_depth: float = 1.0,
    max_iter: int = 10,
    leader_reach: float = 2.5,
    max_window_frac: float = 0.5,
    min_outside_frac: float = 0.5,
    axis: str | None = None,
) -> tuple[list[Finger], float]:
    """Fingers of the body and the baseline y_b.

    Parameters
    ----------
    require_leader : bool
        Keep only regions holding a leader now, or a cell whose id is in ``leader_ids`` (cells
        that have been leaders: "containing, or having contained, a leader").
    max_window_frac : float
        A region whose base window spans more than this fraction of the front's columns is a
        raised part of the sheet, not a finger.
    min_outside_frac : float
        Without the leader requirement: the baseline is the sheet's front level, and the
        iteration keeps its last baseline whose fingers' windows left at least this fraction
        of the valid front outside them.  On a rough leaderless front, leaving the bumps out
        lowers the median, which raises more bumps, until only the troughs are left and the
        bumps are measured from them.  (With leaders, only fingers are left out.)
    leader_reach : float
        A leader counts as in a region when it lies within this distance [l0] of the body
        (4-connected pixel steps; >= 0): the opening strips the one-cell chain a tip's
        leader may sit at the end of.
    axis : {"base_tip", "principal", "midline"} or None
        How the finger's axis e_f is drawn (None: :data:`AXIS`, ``"midline"``).
        ``"midline"``: the least-squares line through the centroids of the mask's rows from
        L/3 to 3L/4 above y_b, which neither a skirt at the base nor the tip's rounding
        reaches.  ``"base_tip"`` (the default before ``ANALYSIS_VERSION`` 4): from the base
        point (centroid of the mask's lowest 1 l0) to the tip point, so a skirt on one side of
        the base tilts it.  ``"principal"``: the principal axis of the mask's pixels (through
        their centroid) nearest to the base-to-tip direction (a one-sided skirt tilts it nearly
        as much).  With the first and the last, the base point is where the axis crosses y_b.
        L_f is y_tip - y_b whatever the axis.
    Returns
    -------
    fingers : list of Finger, sorted by x
    y_b : float
        The baseline (median h over valid bins outside the fingers' windows).
    """
    axis = AXIS if axis is None else axis
    if axis not in AXES:
        raise ValueError(f"axis = {axis!r}: must be one of {', '.join(AXES)}")
    if not leader_reach >= 0.0:
        raise ValueError(f"leader_reach = {leader_reach!r}: must be >= 0 [l0]")
    ny, nx = body.shape
    dx, dy = vimg.dx, vimg.dy
    Lx = nx * dx
    col_top = front.col_top
    col_x = front.col_x
    yrow_top = vimg.y0 + (np.arange(ny) + 1) * dy  # top edge of each row
    yrow_c = vimg.y0 + (np.arange(ny) + 0.5) * dy
    if not front.valid.any():
        return [], float("nan")
    leader_cells = None
    if frame is not None:
        ids = set() if leader_ids is None else set(np.asarray(list(leader_ids)).tolist())
        ctype = frame.cell_type
        cid = frame.cell_id[0::2]
        now = ctype == TYPE_LEADER
        ever = now | np.isin(cid, np.fromiter(ids, np.int64, len(ids))) if ids else now
        leader_cells = (now, ever)
    # pixels of the elements of cells that are or were leaders: a core without one is not a
    # finger, and only fingers are left out of the baseline (CLAIMS: median h outside fingers)
    lead_r = lead_c = None
    if require_leader and leader_cells is not None:
        ever_el = np.repeat(leader_cells[1], 2)
        lead_r, lead_c = vimg.pixel_of(frame.pos[ever_el])

    # the opening that made the body strips one-cell chains, so a leader at the end of a short
    # chain at the tip lies just outside the body: test against the body grown by a cell
    lead_near = None
    if lead_r is not None and lead_r.size:
        grow = int(np.ceil(leader_reach / min(dx, dy)))
        lead_near = _near_set(body, lead_r, lead_c, grow)

    def leader_in(a, b):
        if not require_leader:
            return True
        if lead_r is None or lead_r.size == 0:
            return False
        sel = (lead_c >= a) & (lead_c <= b) & (yrow_c[lead_r] > yb)
        return bool(lead_near[sel].any())

    def outside_of(windows):
        """Valid front bins outside the windows."""
        out = front.valid.copy()
        for a, b in windows:
            out &= ~((front.x >= col_x[a] - 0.5 * dx) & (front.x <= col_x[b] + 0.5 * dx))
        return out

    # A finger's base window: the run of columns around its core that lie above y_b.  With the
    # leader requirement, "above" means clearly above, by half the threshold (the columns a
    # fraction of l0 above y_b are the sheet's front, and they stay in the median); without
    # it, by half a pixel (there the windows are what tells a broad wave from a finger).
    mask_tol = max(0.5 * threshold, 0.5 * dy)
    win_tol = mask_tol if require_leader else 0.5 * dy
    yb = float(np.median(front.h[front.valid]))
    cores, windows = [], []
    front_cols = max(1, int(np.isfinite(col_top).sum()))
    prev = None
    history = []  # (y_b, cores, windows, core_lab) of each step
    for _ in range(max_iter):
        j0 = _first_row_above(yrow_c, yb + threshold)
        core_lab, ncore = _label_from_row(body, j0)
        cores = []
        # (the cores' boxes in the rows from j0 on: their columns are the whole image's)
        boxes = ndimage.find_objects(core_lab[j0:], max_label=ncore) if ncore else []
        for k, sl in enumerate(boxes, start=1):
            if sl is None:
                continue
            cols = np.flatnonzero((core_lab[j0:][sl] == k).any(axis=0)) + sl[1].start
            # a core reaching into a wall margin is the cells climbing that wall, not a finger,
            # unless a leader holds it outside the margin: then it is a finger beside the wall,
            # and its part outside the margin is its core
            if not vimg.periodic_x:
                out = cols[(col_x[cols] >= wall_margin) & (col_x[cols] <= Lx - wall_margin)]
                if out.size < cols.size:
                    if not (require_leader and out.size and leader_in(out.min(), out.max())):
                        continue
                    cols = out
            cores.append((k, int(cols.min()), int(cols.max())))
        windows = _windows_for_cores(col_top, yb, [(c[1], c[2]) for c in cores], win_tol)
        # a finger holds a leader (if required) and is a local protrusion: a core whose base
        # spans more than max_window_frac of the front is the sheet itself, raised
        keep = [i for i, (a, b) in enumerate(windows)
                if leader_in(a, b) and (b - a + 1) <= max_window_frac * front_cols]
        if len(keep) < len(cores):
            cores = [cores[i] for i in keep]
            windows = _windows_for_cores(col_top, yb, [(c[1], c[2]) for c in cores], win_tol)
        outside = outside_of(windows)
        if not require_leader and outside.sum() < min_outside_frac * front.valid.sum():
            # the windows took most of the front (a rough leaderless front): keep the last
            # baseline that left enough of it outside (or the first, the median of all h)
            if prev is not None:
                yb, cores, windows, core_lab = prev  # the labels the cores refer to
            break
        prev = (yb, cores, windows, core_lab)
        new = float(np.median(front.h[outside]))
        if abs(new - yb) < 1e-9:
            break
        back = [i for i, state in enumerate(history) if abs(state[0] - new) < 1e-9]
        history.append(prev)
        if back:
            # the baseline came back (a core at the max_window_frac limit is a finger under
            # one baseline and not under the next): of the cycle's states keep the one with
            # the fewest cores, with the baseline their windows give (the median outside)
            _, cores, windows, core_lab = min(history[back[0]:], key=lambda st: len(st[1]))
            yb = float(np.median(front.h[outside_of(windows)]))
            break
        yb = new
    # (max_iter ran out: y_b is the median outside the last cores' windows, as defined)
    fingers = []
    j_b = _first_row_above(yrow_c, yb)  # the rows above y_b: j_b on
    j_core = max(_first_row_above(yrow_c, yb + threshold), j_b)
    el_r = el_c = None
    if frame is not None:
        el_r, el_c = vimg.pixel_of(frame.pos)
    # The windows say which bins belong to a finger for the baseline.  The finger's own mask
    # and base use the columns clearly above the baseline (half the threshold), so that a low
    # plateau next to a finger does not join its mask and drag its base (and axis) sideways;
    # with the leader requirement the two are the same windows.  Its footprint on the front
    # (``x_window``, left out of the roughness) is every column above y_b around it: the skirt
    # of a finger is part of its shape, not roughness of the front.
    core_cols = [(c[1], c[2]) for c in cores]
    mask_windows = _windows_for_cores(col_top, yb, core_cols, mask_tol)
    footprints = (_windows_for_cores(col_top, yb, core_cols, 0.5 * dy) if require_leader
                  else windows)
    for (k, lo, hi), (a, b), (ma, mb), (pa, pb) in zip(cores, windows, mask_windows,
                                                       footprints):
        core = core_lab == k
        colmask = np.zeros(nx, bool)
        colmask[max(a, ma) : min(b, mb) + 1] = True
        # the body above y_b, in the window's columns below the cores' level, all above it
        region = body[j_b:] & colmask[None, :]
        region[j_core - j_b :] = body[j_core:]
        rl, _ = ndimage.label(region, structure=_FOUR)
        ids_here = np.unique(rl[core[j_b:] & region])
        ids_here = ids_here[ids_here > 0]
        mask = core.copy()
        mask[j_b:] |= np.isin(rl, ids_here)
        rows = np.flatnonzero(mask.any(axis=1))
        jtop = rows.max()
        y_tip = float(yrow_top[jtop])
        length = y_tip - yb
        # (the pixels are looked up in the mask's own rows, j_lo..jtop: the same, in order)
        j_lo = int(rows.min())
        sub, yc = mask[j_lo : jtop + 1], yrow_c[j_lo : jtop + 1, None]
        base_sel = sub & (yc <= yb + 1.0)
        if not base_sel.any():
            base_sel = sub & (yc <= yrow_c[j_lo] + 1.0)
        _, ii = np.nonzero(base_sel)
        base = np.array([col_x[ii].mean(), yb])
        # the tip: start from the centroid of the top tip_depth of the finger, then move it to
        # the far end along the current axis (centroid of the pixels within tip_depth of the
        # largest projection) a few times; for a tilted finger this converges onto its axis
        jj, ii = np.nonzero(sub)
        jj += j_lo
        px, py = col_x[ii], yrow_c[jj]
        top = py >= yrow_c[jtop] - tip_depth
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
        if not vimg.periodic_x and (tip[0] < wall_margin or tip[0] > Lx - wall_margin):
            continue  # its tip leans into a wall margin: the cells climbing that wall
        ax = tip - base
        ax = ax / np.hypot(*ax) if np.hypot(*ax) > 0 else np.array([0.0, 1.0])
        if axis == "principal":
            base, tip, ax = _principal_axis(px, py, ax, yb, dy)
        elif axis == "midline":
            base, tip, ax = _midline_axis(px, py, ax, yb, y_tip, dy)
        normal = np.array([ax[1], -ax[0]])
        # width at mid-height
        ymid = yb + 0.5 * length
        jm = int(np.clip(np.floor((ymid - vimg.y0) / dy), 0, ny - 1))
        row = mask[jm]
        width = 0.0
        if row.any():
            rlab, nr = ndimage.label(row)
            xa = base[0] + (ymid - base[1]) * (ax[0] / ax[1] if ax[1] != 0 else 0.0)
            ia = int(np.clip(np.floor(xa / dx), 0, nx - 1))
            if rlab[ia] > 0:
                run = rlab[ia]
            else:
                run = int(np.argmax(np.bincount(rlab[rlab > 0]))) if nr else 0
            width = float((rlab == run).sum() * dx * abs(ax[1]))
        f = Finger(
            length=float(length),
            width=width,
            tip=tip,
            base=base,
            axis=ax,
            normal=normal,
            baseline=yb,
            mask=mask,
            x_window=(float(col_x[pa] - 0.5 * dx), float(col_x[pb] + 0.5 * dx)),
        )
        if frame is not None:
            inside = mask[el_r, el_c]
            f.elements = np.flatnonzero(inside)
            lab_in = vimg.labels[mask]
            f.cells = np.unique(lab_in[lab_in >= 0])
            now, ever = leader_cells
            f.leaders = f.cells[now[f.cells]]
            f.had_leader = bool(ever[f.cells].any()) or leader_in(a, b)
            if require_leader and not f.had_leader:
                continue
        elif require_leader:
            continue
        fingers.append(f)
    fingers.sort(key=lambda f: f.tip[0])
    return fingers, yb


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


def front_roughness(front: FrontProfile, fingers: list[Finger] | None = None) -> float:
    """std(h) [l0] over valid bins outside the fingers' base windows."""
    sel = front.valid.copy()
    for f in fingers or []:
        a, b = f.x_window
        sel &= ~((front.x >= a) & (front.x <= b))
    return float(np.std(front.h[sel])) if sel.any() else float("nan")


@dataclass
class FrontAnalysis:
    """Everything :func:`analyze_front` measures on one frame (``parts``: None when it was
    asked for no census of the detached components)."""

    frame: Frame
    vimg: VoronoiImage
    parts: TissueParts | None
    body: np.ndarray
    front: FrontProfile
    baseline: float
    fingers: list[Finger]
    protrusions: list[dict]
    params: dict

    @property
    def front_std(self) -> float:
        return front_roughness(self.front, self.fingers)

    @property
    def front_width(self) -> float:
        """Width of the front used for statistics [l0] (valid bins)."""
        return float(self.front.valid.sum() * self.front.bin_width)

    def protrusions_per_100(self) -> float:
        w = self.front_width
        return 100.0 * len(self.protrusions) / w if w > 0 else float("nan")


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


def analyze_front(
    frame: Frame,
    *,
    vimg: VoronoiImage | None = None,
    resolution: float = 0.1,
    d_max: float = 0.75,
    open_radius: float = 0.75,
    bin_width: float = 1.0,
    wall_margin: float = 5.0,
    threshold: float = 3.0,
    require_leader: bool = True,
    leader_ids=None,
    cluster_min: int = 10,
    protrusion_min_length: float = 3.0,
    protrusion_max_width: float = 1.5,
    with_protrusions: bool = True,
    with_components: bool = True,
    axis: str | None = None,
) -> FrontAnalysis:
    """Run the whole front pipeline on one frame (defaults: the docs/CLAIMS.md definitions).

    ``with_protrusions=False`` skips the one-cell protrusions (their list is then empty), and
    ``with_components=False`` the census of the detached components (``parts`` is then None):
    for the time series that need only the front and the fingers, which are the same.
    ``axis``: how each finger's axis is drawn (:func:`find_fingers`; None: :data:`AXIS`).
    """
    axis = AXIS if axis is None else axis
    if vimg is None:
        vimg = front_picture(frame, resolution=resolution, d_max=d_max, open_radius=open_radius)
    if with_components:
        parts = tissue_parts(frame, vimg, cluster_min=cluster_min)
        sheet = parts.sheet
    else:
        parts, sheet = None, sheet_mask(vimg)
    body = body_mask(sheet, vimg.dx, open_radius, vimg.periodic_x)
    front = front_profile(body, vimg, bin_width=bin_width, wall_margin=wall_margin)
    fingers, yb = find_fingers(
        body,
        vimg,
        front,
        frame,
        threshold=threshold,
        wall_margin=wall_margin,
        require_leader=require_leader,
        leader_ids=leader_ids,
        axis=axis,
    )
    prot = protrusions(
        sheet,
        body,
        vimg,
        max_width=protrusion_max_width,
        min_length=protrusion_min_length,
        wall_margin=wall_margin,
    ) if with_protrusions else []
    params = dict(
        resolution=resolution,
        d_max=d_max,
        open_radius=open_radius,
        bin_width=bin_width,
        wall_margin=wall_margin,
        threshold=threshold,
        require_leader=require_leader,
        axis=axis,
    )
    return FrontAnalysis(frame, vimg, parts, body, front, yb, fingers, prot, params)


def detachment_series(traj, *, every: int = 1, cluster_min: int = 10, **kw) -> dict:
    """Detached material over time.

    Returns a dict of arrays over the frames visited: ``time``, ``n_small`` (loose cells and
    chains), ``n_clusters`` (components of >= ``cluster_min`` cells), ``cells_detached``,
    ``clusters_with_leader``, ``fraction_detached`` (of all cells).
    """
    out = {k: [] for k in ("time", "n_small", "n_clusters", "cells_detached",
                           "clusters_with_leader", "fraction_detached")}
    for i in range(0, len(traj), every):
        fr = traj[i]
        vimg = voronoi(fr, **{k: v for k, v in kw.items() if k in ("resolution", "d_max")})
        parts = tissue_parts(fr, vimg, cluster_min=cluster_min)
        out["time"].append(fr.time)
        out["n_small"].append(parts.count("small"))
        out["n_clusters"].append(parts.count("cluster"))
        out["cells_detached"].append(parts.n_detached_cells)
        out["clusters_with_leader"].append(
            sum(1 for c in parts.components if c.kind == "cluster" and c.has_leader)
        )
        out["fraction_detached"].append(parts.n_detached_cells / max(fr.n_cells, 1))
    return {k: np.asarray(v) for k, v in out.items()}
