"""The finger search: which parts of the body are fingers, and the baseline they stand on.

:func:`find_fingers` runs it in named steps, under the settings of a :class:`FingerSearch`:

1. :meth:`Leaders.find`: the cells that are or were leaders, and which of their elements lie
   within ``leader_reach`` of the body (the opening strips the one-cell chain a tip's leader
   may sit at the end of);
2. :func:`~.baseline.iterate_baseline`: the baseline y_b and the fingers' cores and base
   windows (:mod:`.baseline`);
3. :func:`finger_candidates`: each core's mask, the part of the body above y_b connected to
   it, limited (below the cores' level) to the columns more than half the threshold above y_b
   within its window (:func:`finger_mask`), and its footprint on the front;
4. :func:`measure_finger`: its geometry (:mod:`.fingergeom`), unless its tip lies in a wall
   margin (the cells that climb a side wall);
5. :func:`claim_cells`: its cells, elements and leaders; a finger must hold a leader (current,
   or a cell id that has been a leader) unless ``require_leader=False``.  It is attached by
   construction (it is part of the sheet).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage

from .baseline import Baseline, _windows_for_cores, iterate_baseline
from .fingergeom import Finger, finger_axis, finger_pixels, mid_width, tip_point
from .fingersettings import FingerSearch
from .frame import TYPE_LEADER, Frame
from .frontline import FrontGrid, FrontProfile
from .sheet import _FOUR
from .voronoi import VoronoiImage

__all__ = ["FingerSearch", "Leaders", "FingerCandidate", "find_fingers", "finger_candidates",
           "finger_mask", "measure_finger", "claim_cells"]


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



@dataclass
class Leaders:
    """The leaders as the finger search sees them.

    ``now``, ``ever``: per cell, a leader now; a leader now or by id (``leader_ids``); None
    without a frame.  ``rows``, ``cols``, ``row_y``: the pixels of the elements of the cells
    in ``ever`` and the centres of their rows [l0]; ``near``: whether each lies within
    ``leader_reach`` of the body (both None unless leaders are required).  ``el_rows``,
    ``el_cols``: every element's pixel.
    """

    required: bool
    now: np.ndarray | None = None
    ever: np.ndarray | None = None
    rows: np.ndarray | None = None
    cols: np.ndarray | None = None
    row_y: np.ndarray | None = None
    near: np.ndarray | None = None
    el_rows: np.ndarray | None = None
    el_cols: np.ndarray | None = None

    @classmethod
    def find(cls, frame: Frame | None, leader_ids, body: np.ndarray, vimg: VoronoiImage,
             search: FingerSearch) -> Leaders:
        out = cls(search.require_leader)
        if frame is None:
            return out
        ids = set() if leader_ids is None else set(np.asarray(list(leader_ids)).tolist())
        now = frame.cell_type == TYPE_LEADER
        cid = frame.cell_id[0::2]
        out.now = now
        out.ever = now | np.isin(cid, np.fromiter(ids, np.int64, len(ids))) if ids else now
        out.el_rows, out.el_cols = vimg.pixel_of(frame.pos)
        if not search.require_leader:
            return out
        # pixels of the elements of cells that are or were leaders: a core without one is not
        # a finger, and only fingers are left out of the baseline (CLAIMS: median h outside
        # fingers)
        out.rows, out.cols = vimg.pixel_of(frame.pos[np.repeat(out.ever, 2)])
        out.row_y = vimg.y0 + (out.rows + 0.5) * vimg.dy  # (as FrontGrid.yrow_c[rows])
        # the opening that made the body strips one-cell chains, so a leader at the end of a
        # short chain at the tip lies just outside the body: test against the body grown by
        # a cell
        if out.rows.size:
            grow = int(np.ceil(search.leader_reach / min(vimg.dx, vimg.dy)))
            out.near = _near_set(body, out.rows, out.cols, grow)
        return out

    def in_window(self, a: int, b: int, yb: float) -> bool:
        """Whether a leader lies in the columns ``a``..``b`` above ``yb``, within reach of the
        body (always, when leaders are not required)."""
        if not self.required:
            return True
        if self.rows is None or self.rows.size == 0:
            return False
        sel = (self.cols >= a) & (self.cols <= b) & (self.row_y > yb)
        return bool(self.near[sel].any())


@dataclass
class FingerCandidate:
    """A core's finger before it is measured: its ``mask``, its base ``window`` and its
    ``footprint`` on the front (first, last column)."""

    mask: np.ndarray
    window: tuple
    footprint: tuple


def finger_mask(body: np.ndarray, core: np.ndarray, rows: tuple[int, int],
                cols: tuple[int, int]) -> np.ndarray:
    """The mask of the finger of ``core``: the core and the body above row ``rows[0]`` (y_b)
    connected to it, limited in the rows below ``rows[1]`` (the cores' level) to the columns
    ``cols[0]``..``cols[1]``."""
    (j_b, j_core), (c0, c1) = rows, cols
    colmask = np.zeros(body.shape[1], bool)
    colmask[c0 : c1 + 1] = True
    # the body above y_b, in the window's columns below the cores' level, all above it
    region = body[j_b:] & colmask[None, :]
    region[j_core - j_b :] = body[j_core:]
    rl, _ = ndimage.label(region, structure=_FOUR)
    ids_here = np.unique(rl[core[j_b:] & region])
    ids_here = ids_here[ids_here > 0]
    mask = core.copy()
    mask[j_b:] |= np.isin(rl, ids_here)
    return mask


def finger_candidates(body: np.ndarray, grid: FrontGrid, base: Baseline, search: FingerSearch):
    """The :class:`FingerCandidate` of each core of ``base``, in the cores' order.

    The windows say which bins belong to a finger for the baseline.  The finger's own mask
    and base use the columns clearly above the baseline (half the threshold), so that a low
    plateau next to a finger does not join its mask and drag its base (and axis) sideways;
    with the leader requirement the two are the same windows.  Its footprint on the front
    (``x_window``, left out of the roughness) is every column above y_b around it: the skirt
    of a finger is part of its shape, not roughness of the front."""
    yb = base.y_b
    j_b = grid.first_row_above(yb)  # the rows above y_b: j_b on
    j_core = max(grid.first_row_above(yb + search.threshold), j_b)
    core_cols = [(c[1], c[2]) for c in base.cores]
    mask_windows = _windows_for_cores(grid.col_top, yb, core_cols, search.mask_tol(grid.dy))
    footprints = (_windows_for_cores(grid.col_top, yb, core_cols, 0.5 * grid.dy)
                  if search.require_leader else base.windows)
    for (k, _, _), (a, b), (ma, mb), foot in zip(base.cores, base.windows, mask_windows,
                                                  footprints):
        mask = finger_mask(body, base.core_lab == k, (j_b, j_core), (max(a, ma), min(b, mb)))
        yield FingerCandidate(mask, (a, b), foot)


def measure_finger(cand: FingerCandidate, grid: FrontGrid, yb: float,
                   search: FingerSearch) -> Finger | None:
    """The :class:`~.fingergeom.Finger` of a candidate (its geometry, no cells yet), or None
    when its tip leans into a wall margin (the cells climbing that wall)."""
    pix = finger_pixels(cand.mask, grid, yb)
    length = pix.y_tip - yb
    tip = tip_point(pix, search.tip_depth, grid.dy)
    if not grid.periodic_x and (tip[0] < search.wall_margin
                                or tip[0] > grid.Lx - search.wall_margin):
        return None
    base, tip, ax = finger_axis(pix, tip, yb, grid.dy, search.axis)
    normal = np.array([ax[1], -ax[0]])
    return Finger(
        length=float(length),
        width=mid_width(cand.mask, grid, base, ax, yb, length),
        tip=tip,
        base=base,
        axis=ax,
        normal=normal,
        baseline=yb,
        mask=cand.mask,
        x_window=grid.edge_x(*cand.footprint),
    )


def claim_cells(f: Finger, window: tuple, yb: float, vimg: VoronoiImage,
                leaders: Leaders) -> bool:
    """Give the finger its cells, elements, leaders and ``had_leader`` (with a frame); whether
    it is a finger: it holds a leader now or by id, or one lies in its base ``window`` (always,
    when leaders are not required)."""
    if leaders.now is None:  # no frame: no cells, and no leader to hold
        return not leaders.required
    f.elements = np.flatnonzero(f.mask[leaders.el_rows, leaders.el_cols])
    lab_in = vimg.labels[f.mask]
    f.cells = np.unique(lab_in[lab_in >= 0])
    f.leaders = f.cells[leaders.now[f.cells]]
    f.had_leader = bool(leaders.ever[f.cells].any()) or leaders.in_window(*window, yb)
    return f.had_leader or not leaders.required


def find_fingers(
    body: np.ndarray,
    vimg: VoronoiImage,
    front: FrontProfile,
    frame: Frame | None = None,
    *,
    leader_ids: set | np.ndarray | None = None,
    settings: FingerSearch | None = None,
    **options,
) -> tuple[list[Finger], float]:
    """Fingers of the body and the baseline y_b.

    Parameters
    ----------
    body, vimg, front
        The sheet's body, its picture and its front h(x) (:func:`~.body.body_mask`,
        :func:`~.frontline.front_profile`).
    frame : Frame, optional
        For the leaders and the fingers' cells (without it: no cells, and no finger when
        leaders are required).
    leader_ids : set or array of int, optional
        Cell ids that have been leaders (with ``require_leader``, their cells count as
        leaders).
    settings : FingerSearch, optional
        The search's settings (default: ``FingerSearch()``).
    **options
        Any field of :class:`FingerSearch` by name (``threshold``, ``wall_margin``,
        ``require_leader``, ``tip_depth``, ``max_iter``, ``leader_reach``,
        ``max_window_frac``, ``min_outside_frac``, ``axis``), over ``settings``.

    Returns
    -------
    fingers : list of Finger, sorted by x
    y_b : float
        The baseline (median h over valid bins outside the fingers' windows).
    """
    search = FingerSearch(**options) if settings is None else replace(settings, **options)
    if not front.valid.any():
        return [], float("nan")
    grid = FrontGrid.of(body, vimg, front)
    leaders = Leaders.find(frame, leader_ids, body, vimg, search)
    base = iterate_baseline(body, front, grid, search, leaders.in_window)
    fingers = []
    for cand in finger_candidates(body, grid, base, search):
        f = measure_finger(cand, grid, base.y_b, search)
        if f is not None and claim_cells(f, cand.window, base.y_b, vimg, leaders):
            fingers.append(f)
    fingers.sort(key=lambda f: f.tip[0])
    return fingers, base.y_b
