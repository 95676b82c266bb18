"""The cells of a region as their two elements joined by a segment, coloured by the cell's length.

:func:`draw_cell_shapes` draws them into an Axes: one segment per cell (a
``matplotlib.collections.LineCollection``, coloured by the length l [l0] on a colour bar), the
elements as dots, and every collapsed cell (l < 0.1 l0, :data:`COLLAPSED_LENGTH
<epifinger.analysis.shape.COLLAPSED_LENGTH>`) ringed in red, so that they are seen at a glance.
The region is a rectangle, a set of cells, or both (:func:`shape_region` picks the longest
finger's, the panel ``cell_shapes`` of ``epifinger figures``).
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from ..analysis.shape import COLLAPSED_LENGTH, cell_length, cell_orientation  # noqa: E402
from .movie import time_label  # noqa: E402

__all__ = ["draw_cell_shapes", "shape_region", "shape_cells", "shape_table", "LENGTH_LABEL"]

LENGTH_LABEL = "cell length l [l0] (distance of its two elements)"
_COLLAPSED_C = "red"


def shape_cells(frame, cells=None, extent=None) -> np.ndarray:
    """Rows of the cells drawn: ``cells`` (rows or a bool mask; default all) whose centre lies
    in ``extent`` = (x0, x1, y0, y1) [l0] (default: anywhere)."""
    n = frame.n_cells
    keep = np.ones(n, bool)
    if cells is not None:
        m = np.asarray(cells)
        keep = m.astype(bool).copy() if m.dtype == bool else np.isin(np.arange(n), m)
    if extent is not None:
        x0, x1, y0, y1 = (float(v) for v in extent)
        c = frame.cell_centre
        keep &= (c[:, 0] >= x0) & (c[:, 0] <= x1) & (c[:, 1] >= y0) & (c[:, 1] <= y1)
    return np.flatnonzero(keep)


def _segments(frame, rows: np.ndarray) -> np.ndarray:
    """(n, 2, 2) the two elements of each cell, placed about its centre (in the box when
    periodic), so a cell across the seam is drawn whole at one side."""
    d = frame.p1[rows] - frame.p2[rows]  # p2 is unwrapped next to p1
    c = frame.cell_centre[rows]
    return np.stack([c + 0.5 * d, c - 0.5 * d], axis=1)


def draw_cell_shapes(ax, frame, *, cells=None, extent=None, vmax: float | None = None,
                     collapsed: float = COLLAPSED_LENGTH, cmap: str = "viridis",
                     colorbar: bool = True, legend: bool = True, title: str | None = None,
                     lw: float = 1.6):
    """Draw the cells of a region as two elements joined by a segment coloured by length.

    Parameters
    ----------
    ax : matplotlib Axes or None
        Where to draw (None: a new figure).
    frame : Frame
    cells : array of int or bool, optional
        The cells (rows of the frame, or a bool mask per cell); default every cell.
    extent : (x0, x1, y0, y1), optional
        The rectangle [l0]: only cells whose centre lies in it are drawn, and the axes show it
        (default: the drawn cells' bounding box and 1 l0 around it).
    vmax : float, optional
        The top of the colour scale [l0] (default: the longest cell drawn, at least 1 l0);
        the scale starts at 0.
    collapsed : float
        Cells shorter than this [l0] are ringed in red (default 0.1 l0).
    colorbar, legend : bool
        Add the colour bar (with the collapse threshold marked) and the legend.

    Returns
    -------
    matplotlib Axes
        The segments are its ``LineCollection`` (gid ``"cell_shapes"``), one per cell drawn in
        the order of :func:`shape_cells`; the collapsed cells' rings the scatter of gid
        ``"collapsed"``.
    """
    rows = shape_cells(frame, cells, extent)
    if ax is None:
        if extent is not None:
            w, h = extent[1] - extent[0], extent[3] - extent[2]
        else:
            w, h = frame.Lx, frame.Ly
        aspect = float(np.clip(h / w if w > 0 else 1.0, 0.25, 2.0))
        _, ax = plt.subplots(figsize=(7.5, 7.5 * aspect + 1.2), layout="constrained")
    length = cell_length(frame)[rows]
    seg = _segments(frame, rows)
    top = vmax if vmax is not None else max(1.0, float(length.max()) if length.size else 1.0)
    norm = Normalize(0.0, top)
    lc = LineCollection(seg, array=length, cmap=cmap, norm=norm, linewidths=lw, zorder=2,
                        gid="cell_shapes", capstyle="round")
    ax.add_collection(lc)
    ends = seg.reshape(-1, 2)
    ax.scatter(ends[:, 0], ends[:, 1], s=3, c="k", lw=0, zorder=3, gid="elements")
    bad = length < collapsed
    cen = frame.cell_centre[rows][bad]
    ax.scatter(cen[:, 0], cen[:, 1], s=40, facecolors="none", edgecolors=_COLLAPSED_C,
               linewidths=1.0, zorder=4, gid="collapsed")
    if extent is None:
        if len(rows):
            lo, hi = ends.min(axis=0) - 1.0, ends.max(axis=0) + 1.0
            extent = (lo[0], hi[0], lo[1], hi[1])
        else:
            extent = (0.0, frame.Lx, 0.0, frame.Ly)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x [l0]")
    ax.set_ylabel("y [l0]")
    if colorbar:
        cb = plt.colorbar(lc, ax=ax, label=LENGTH_LABEL, shrink=0.8)
        if collapsed <= top:
            cb.ax.axhline(collapsed, color=_COLLAPSED_C, lw=1.0)
    if legend:
        handles = [
            Line2D([], [], color=plt.get_cmap(cmap)(0.6), lw=lw,
                   label=f"cell: its two elements, coloured by l ({len(rows)} cells)"),
            Line2D([], [], ls="", marker="o", ms=5, mfc="none", mec=_COLLAPSED_C,
                   label=f"collapsed, l < {collapsed:g} l0 ({int(bad.sum())} cells)"),
        ]
        from matplotlib.transforms import ScaledTranslation

        # under the axes, a fixed 34 points below them (past the x label), as the figures'
        below = ax.transAxes + ScaledTranslation(0, -34 / 72, ax.figure.dpi_scale_trans)
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0),
                  bbox_transform=below, borderaxespad=0.0, fontsize=7, frameon=False, ncol=2)
    what = title if title is not None else "cell shapes"
    ax.set_title(f"{time_label(frame.time)}: {what}", fontsize=9)
    return ax


def shape_region(fa, pad: float = 3.0) -> tuple[tuple[float, float, float, float], str]:
    """The region of the ``cell_shapes`` panel for a front analysis ``fa``, and its name.

    With fingers, the longest one: its footprint on the front and ``pad`` l0 beside it, from
    half its length below the baseline to ``pad`` above its tip. Without, the sheet's edge: the
    whole width, from 10 l0 below the baseline (or the bottom wall) to 1 l0 above the highest
    element.
    """
    fr = fa.frame
    if fa.fingers:
        i = int(np.argmax([f.length for f in fa.fingers]))
        f = fa.fingers[i]
        x0, x1 = f.x_window[0] - pad, f.x_window[1] + pad
        y1 = float(f.tip[1]) + pad
        y0 = max(0.0, f.baseline - 0.5 * (y1 - f.baseline))
        return (max(0.0, x0), min(fr.Lx, x1), y0, y1), (
            f"the cells of the longest finger's region (finger {i}, L_f = {f.length:.1f} l0)")
    top = float(fr.pos[:, 1].max()) + 1.0 if fr.n_elements else fr.Ly
    base = fa.baseline if np.isfinite(fa.baseline) else top - 11.0
    y0 = max(0.0, base - 10.0)
    return (0.0, fr.Lx, y0, min(fr.Ly, top)), "the cells of the sheet's edge (no finger)"


def shape_table(frame, rows: np.ndarray) -> dict:
    """The CSV columns of the panel: one row per cell drawn."""
    c = frame.cell_centre[rows]
    length = cell_length(frame)[rows]
    return {"cell": rows, "tag": frame.cell_tag[rows], "x": c[:, 0], "y": c[:, 1],
            "length": length, "orientation": cell_orientation(frame)[rows],
            "collapsed": (length < COLLAPSED_LENGTH).astype(int)}
