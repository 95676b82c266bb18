"""The baseline y_b and the cores of the fingers it is measured outside.

A **core** is a connected part of the body above ``y_b + threshold`` (3 l0), except where it
reaches into a wall margin (the cells that climb a side wall; with ``require_leader`` a core
held by a leader outside the margin is kept, its part outside the margin). A core's **base
window** is the contiguous run of pixel columns around it whose top exceeds ``y_b`` by half
the threshold (with ``require_leader``; without it, by half a pixel), split between
neighbouring cores at the lowest column; a core whose window spans more than half the front
(``max_window_frac``) is no finger, nor is one that holds no leader when leaders are required.
The **baseline** ``y_b`` is the median of h over the valid bins outside the windows, iterated
to a fixed point from the median of all h (:func:`iterate_baseline`); each step is
:func:`cores_and_windows` at the current ``y_b``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy import ndimage

from .fingersettings import FingerSearch
from .frontline import FrontGrid, FrontProfile
from .sheet import _FOUR

__all__ = ["Baseline", "cores_at_level", "cores_and_windows", "outside_windows",
           "iterate_baseline"]

#: ``has_leader(a, b, y_b)``: whether a leader lies in the columns a..b above y_b (always
#: True when leaders are not required)
HasLeader = Callable[[int, int, float], bool]


@dataclass
class Baseline:
    """The fixed point of the baseline iteration: ``y_b`` [l0], the fingers' ``cores`` (label
    in ``core_lab``, first and last column), their base ``windows`` (first, last column), and
    ``core_lab`` (the labels of the body above ``y_b + threshold`` the cores refer to; None
    when the iteration ran no step)."""

    y_b: float
    cores: list
    windows: list
    core_lab: np.ndarray | None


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



def _label_from_row(mask: np.ndarray, j0: int):
    """``ndimage.label`` (4-connected) of ``mask`` with its rows below ``j0`` left out: the rows
    from ``j0`` on are labelled alone (the same labels, in the same order, as the whole image
    with those rows cleared)."""
    lab = np.zeros(mask.shape, np.int32)
    sub, n = ndimage.label(mask[j0:], structure=_FOUR)
    lab[j0:] = sub
    return lab, n



def cores_at_level(body: np.ndarray, grid: FrontGrid, yb: float, search: FingerSearch,
                   has_leader: HasLeader):
    """(cores, labels): the connected parts of the body above ``yb + threshold``, each as
    (label, first column, last column), and the labels; a core reaching into a wall margin is
    left out, unless a leader holds its part outside the margin (then that part is the core)."""
    j0 = grid.first_row_above(yb + search.threshold)
    core_lab, ncore = _label_from_row(body, j0)
    col_x, margin = grid.col_x, search.wall_margin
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
        if not grid.periodic_x:
            out = cols[(col_x[cols] >= margin) & (col_x[cols] <= grid.Lx - margin)]
            if out.size < cols.size:
                if not (search.require_leader and out.size
                        and has_leader(out.min(), out.max(), yb)):
                    continue
                cols = out
        cores.append((k, int(cols.min()), int(cols.max())))
    return cores, core_lab


def cores_and_windows(body: np.ndarray, grid: FrontGrid, yb: float, search: FingerSearch,
                      has_leader: HasLeader):
    """(cores, windows, labels) at the baseline ``yb``: the cores (:func:`cores_at_level`) that
    hold a leader (if required) and whose base window spans at most ``max_window_frac`` of the
    front, and their windows."""
    cores, core_lab = cores_at_level(body, grid, yb, search, has_leader)
    tol = search.window_tol(grid.dy)
    windows = _windows_for_cores(grid.col_top, yb, [(c[1], c[2]) for c in cores], tol)
    # a finger holds a leader (if required) and is a local protrusion: a core whose base
    # spans more than max_window_frac of the front is the sheet itself, raised
    keep = [i for i, (a, b) in enumerate(windows)
            if has_leader(a, b, yb) and (b - a + 1) <= search.max_window_frac * grid.front_cols]
    if len(keep) < len(cores):
        cores = [cores[i] for i in keep]
        windows = _windows_for_cores(grid.col_top, yb, [(c[1], c[2]) for c in cores], tol)
    return cores, windows, core_lab


def outside_windows(front: FrontProfile, grid: FrontGrid, windows) -> np.ndarray:
    """The valid front bins outside the windows."""
    out = front.valid.copy()
    col_x, dx = grid.col_x, grid.dx
    for a, b in windows:
        out &= ~((front.x >= col_x[a] - 0.5 * dx) & (front.x <= col_x[b] + 0.5 * dx))
    return out


def iterate_baseline(body: np.ndarray, front: FrontProfile, grid: FrontGrid,
                     search: FingerSearch, has_leader: HasLeader) -> Baseline:
    """The baseline's fixed point: from the median of all valid h, the median outside the
    windows of the cores found under the last baseline, until it stays (within 1e-9 l0), for
    at most ``max_iter`` steps.  Without the leader requirement, a step whose windows leave
    less than ``min_outside_frac`` of the valid front outside them is not taken (the last
    baseline that left enough is kept, or the first).  A baseline that comes back (a core at
    the ``max_window_frac`` limit is a finger under one baseline and not under the next) ends
    it on the cycle's state with the fewest cores, with the baseline their windows give."""
    yb = float(np.median(front.h[front.valid]))
    cores, windows, core_lab = [], [], None
    prev = None
    history = []  # (y_b, cores, windows, core_lab) of each step
    for _ in range(search.max_iter):
        cores, windows, core_lab = cores_and_windows(body, grid, yb, search, has_leader)
        outside = outside_windows(front, grid, windows)
        if (not search.require_leader
                and outside.sum() < search.min_outside_frac * front.valid.sum()):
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
            # the baseline came back: of the cycle's states keep the one with the fewest
            # cores, with the baseline their windows give (the median outside)
            _, cores, windows, core_lab = min(history[back[0]:], key=lambda st: len(st[1]))
            yb = float(np.median(front.h[outside_windows(front, grid, windows)]))
            break
        yb = new
    # (max_iter ran out: y_b is the median outside the last cores' windows, as defined)
    return Baseline(yb, cores, windows, core_lab)
