"""The paper's figure panels for one run (Figs 2-5 and Movie S7's division map).

Every plotting function takes ``ax=None`` (a new figure when None) and returns the Axes. Each
panel explains itself: the frame's time in its title, a legend for every colour and marker,
units on every axis and colour bar (lengths l0, time t0, forces F0, speeds l0/t0), an
arrow-scale key on the vector fields, and error bars and bands that say what they are (the
SEM over the elements of one frame; the interquartile range over fingers or seeds, for
:func:`plot_profiles`).
:func:`make_figures` writes each panel as PNG and PDF in ``OUT/figures/`` with a CSV of what it
plots, named ``NAME_tT`` (the frame's time), so the panels of two times never overwrite each other;
:func:`render_figures` also says which panels were skipped and why.

The Voronoi pictures are drawn on a grid fine enough for the panel (:func:`picture_resolution`),
not on the analysis' own 0.1 l0 grid, so cell outlines stay smooth in a zoom; what is measured
(the front, the finger masks drawn on top) still comes from the analysis grid.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.cm import ScalarMappable  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from ..analysis import claims  # noqa: E402
from ..analysis.frames import TYPE_BOUNDARY, TYPE_LEADER, Frame, open_trajectory  # noqa: E402
from ..analysis.front import FrontAnalysis  # noqa: E402
from ..analysis.profiles import (  # noqa: E402
    Orientation,
    Profile,
    division_depths,
    traction_pattern,
    velocity_field,
)
from ..analysis.measure import FrameMeasures  # noqa: E402
from ..analysis.runinfo import run_d_max  # noqa: E402
from ..outdir import folder_kind, mark_folder  # noqa: E402
from ..analysis.voronoi import (  # noqa: E402
    D_MAX_DEFAULT,
    RESOLUTION_DEFAULT,
    VoronoiImage,
    voronoi_arrays,
)
from .shapes import draw_cell_shapes, shape_cells, shape_region, shape_table  # noqa: E402
from .movie import (  # noqa: E402
    _CMAPS,
    BOUNDARY_RGB,
    COLOR_LABELS,
    LEADER_RGB,
    cell_values,
    time_label,
    type_handles,
    voronoi_rgb,
)

__all__ = [
    "plot_voronoi",
    "plot_voronoi_finger",
    "plot_front",
    "plot_snapshot",
    "plot_velocity_field",
    "plot_profile",
    "plot_profiles",
    "pool_profiles",
    "PooledProfile",
    "plot_orientation",
    "plot_traction_pattern",
    "plot_division_map",
    "division_histogram",
    "picture_resolution",
    "tissue_extent",
    "resolve_extent",
    "finger_window",
    "make_figures",
    "render_figures",
    "FiguresReport",
    "FINGER_PANELS",
    "time_tag",
]

FINGER_PANELS = ("voronoi_finger", "velocity_field", "speed_profile", "orientation",
                 "traction_pattern", "traction_longitudinal", "traction_transverse")

#: pixels of a Voronoi picture across the longer side of its window: about the panel's own
#: pixels at 150 dpi, so one picture pixel is no larger than one pixel of the PNG
PICTURE_PX = 1500
#: the finest picture grid [l0] (bounds the cost of a very small zoom window)
PICTURE_DX_MIN = 0.01

# colours of the measurement drawn over the pictures: none of them is a cell type's colour
# (the leader is red, the boundary blue), so a line is never taken for a cell
_FRONT_C = "k"
_BASELINE_C = "0.2"
_MASK_C = "tab:orange"
_AXIS_C = "k"
_LF_C = "tab:green"
_WF_C = "tab:purple"
_MARGIN_STYLE = dict(facecolor="0.75", edgecolor="0.45", hatch="///", lw=0.0, alpha=0.3)
_LABEL_BOX = dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.75)

D_LABEL = "d, along the finger axis [-] (0 tip, 1 base)"
S_LABEL = "s, across the finger [-] (-0.5 left edge, 0.5 right edge)"
_COORD_LABELS = {"d": D_LABEL, "s": S_LABEL}
_VALUE_LABELS = {"speed": "speed |v| [l0/t0]", "T_l": "$T_l$ [F0] (+: toward the base)",
                 "T_t": "$T_t$ [F0] (+: along $e_t$)", "T_in": "$T_{in}$ [F0] (+: inward)"}
#: what the error bars of :func:`plot_profile` are (the legend's title says it)
SEM_NOTE = "error bars: SEM over the elements\nin each bin (one frame)"


def _ax(ax, figsize=(5, 4)):
    if ax is None:
        _, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax


def value_text(v: float) -> str:
    """A measured value as titles and labels print it: the value used, to 4 significant
    digits (f30 = 0.9955, not 1.00; 0.5, not 0.50)."""
    return f"{float(v):.4g}"


def _tval(t: float) -> str:
    """``600`` of ``t = 600 t0`` (the one time format, :func:`time_label`)."""
    return time_label(t)[len("t = "):-len(" t0")]


def _title(ax, what: str | None, time: float | None, **kw) -> None:
    parts = [p for p in (None if time is None else time_label(time), what) if p]
    if parts:
        ax.set_title(": ".join(parts), fontsize=9, **kw)


def _legend_outside(ax, handles, ncol: int = 3, **kw):
    """The legend under the axes: a picture fills its axes, a legend inside would hide cells.

    Anchored a fixed 34 points under the axes (below the tick labels and the x label, whatever
    the axes' size); constrained layout makes room for it.
    """
    from matplotlib.transforms import ScaledTranslation

    below = ax.transAxes + ScaledTranslation(0, -34 / 72, ax.figure.dpi_scale_trans)
    return ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0),
                     bbox_transform=below, borderaxespad=0.0, fontsize=7, frameon=False,
                     ncol=ncol, handlelength=1.6, columnspacing=1.2, **kw)


def _nice(v: float) -> float:
    """The 1, 2 or 5 x 10^k nearest to ``v`` (on a log scale): the length of a scale key."""
    if not np.isfinite(v) or v <= 0:
        return 1.0
    e = np.floor(np.log10(v))
    cands = np.array([1.0, 2.0, 5.0, 10.0]) * 10**e
    return float(cands[np.argmin(np.abs(np.log(cands / v)))])


def _quiverkey(ax, q, magnitudes, unit: str, key: float | None = None):
    """An arrow-scale key above the axes' top right corner: an arrow of a round length, labelled.

    ``key`` [unit] defaults to the round value nearest to the 90th percentile of
    ``magnitudes``, so the key arrow is about as long as the longer arrows of the field.
    """
    mag = np.asarray(magnitudes, float)
    mag = mag[np.isfinite(mag) & (mag > 0)]
    if key is None:
        key = _nice(np.percentile(mag, 90)) if mag.size else 1.0
    return ax.quiverkey(q, 0.93, 1.035, key, f"key: {key:g} {unit}", labelpos="W",
                        coordinates="axes", fontproperties={"size": 7})


def _wall_margins(ax, Lx: float, margin: float, periodic: bool):
    """Shade the strips next to the side walls that the front analysis leaves out.

    Returns the legend handle, or None (periodic in x, or no margin): drawn the same way on the
    front and the division map, so the two read alike.
    """
    if periodic or not margin > 0:
        return None
    for a, b in ((0.0, margin), (Lx - margin, Lx)):
        ax.axvspan(a, b, zorder=1.5, **_MARGIN_STYLE)
    return Patch(label=f"wall margin ({margin:g} l0): not measured", **_MARGIN_STYLE)


# --------------------------------------------------------------------------------------------
# the window of a picture

#: l0 of empty space the pictures keep around the tissue (:func:`tissue_extent`)
TISSUE_MARGIN = 2.0


def tissue_extent(frame: Frame, margin: float = TISSUE_MARGIN) -> tuple[float, float, float, float]:
    """The window (x0, x1, y0, y1) [l0] of the tissue: its elements' extent plus ``margin``.

    Clipped to the box; the box itself for a frame without elements. The box is much taller
    than the tissue (the open space the fingers grow into), so a picture of the whole box is
    mostly empty: the pictures show this window unless told ``extent="box"``.
    """
    if not frame.n_elements:
        return (0.0, float(frame.Lx), 0.0, float(frame.Ly))
    lo = np.nanmin(frame.pos, axis=0) - margin
    hi = np.nanmax(frame.pos, axis=0) + margin
    if frame.periodic_x:
        lo[0], hi[0] = 0.0, frame.Lx
    return (float(max(0.0, lo[0])), float(min(frame.Lx, hi[0])),
            float(max(0.0, lo[1])), float(min(frame.Ly, hi[1])))


def resolve_extent(frame: Frame, extent) -> tuple[float, float, float, float]:
    """A picture's window: ``None`` the tissue (:func:`tissue_extent`), ``"box"`` the whole
    box, else ``extent`` (x0, x1, y0, y1) [l0] as it is."""
    if extent is None:
        return tissue_extent(frame)
    if isinstance(extent, str):
        if extent != "box":
            raise ValueError(f"extent={extent!r}: None (the tissue), 'box' or (x0, x1, y0, y1)")
        return (0.0, float(frame.Lx), 0.0, float(frame.Ly))
    x0, x1, y0, y1 = (float(v) for v in extent)
    return (x0, x1, y0, y1)


def _figsize(extent, width: float = 7.0, extra: float = 1.2) -> tuple[float, float]:
    """A figure ``width`` inches wide for a picture of ``extent`` at equal aspect: the picture
    about ``width`` less 0.8 inches (the y label) wide, ``extra`` inches for the title, the x
    label and a legend of one or two rows under it."""
    w, h = extent[1] - extent[0], extent[3] - extent[2]
    aspect = float(np.clip(h / w if w > 0 else 1.0, 0.2, 2.0))
    return (width, (width - 0.8) * aspect + extra)


# --------------------------------------------------------------------------------------------
# Voronoi pictures


def picture_resolution(width: float, height: float, px: int = PICTURE_PX) -> float:
    """Pixel size [l0] of a Voronoi picture of a ``width`` x ``height`` l0 window.

    ``px`` pixels across the longer side, but never coarser than the analysis grid (0.1 l0) nor
    finer than :data:`PICTURE_DX_MIN`.
    """
    return float(np.clip(max(width, height) / px, PICTURE_DX_MIN, RESOLUTION_DEFAULT))


def _picture(frame: Frame, extent, dx: float, d_max: float) -> VoronoiImage:
    """The Voronoi label image of the window ``extent`` (x0, x1, y0, y1) at pixel size ``dx``.

    Column 0 of the result starts at x0 (the image is computed in window coordinates); its
    labels and elements index the frame's cells and elements as :func:`voronoi` does. Cells
    are copied one box width to either side when the box is periodic, so a cell across the seam
    owns its pixels on both sides of a window that reaches the seam.
    """
    x0, x1, y0, y1 = (float(v) for v in extent)
    p1, p2 = frame.p1, frame.p2
    shifts = (-frame.Lx, 0.0, frame.Lx) if frame.periodic_x else (0.0,)
    P1 = np.vstack([p1 + (s - x0, 0.0) for s in shifts])
    P2 = np.vstack([p2 + (s - x0, 0.0) for s in shifts])
    img = voronoi_arrays(P1, P2, x1 - x0, frame.Ly, resolution=dx, d_max=d_max,
                         y_range=(y0, y1))
    C = frame.n_cells
    if len(shifts) > 1 and C:
        inside = img.labels >= 0
        img.labels[inside] %= C
        img.element[inside] %= 2 * C
    return img


def _draw_voronoi(ax, frame: Frame, vimg, color, extent, d_max, resolution):
    """Draw the picture into ``ax`` over ``extent``; returns the legend handles of its colours."""
    if extent is None:
        y0, y1 = (0.0, frame.Ly) if vimg is None else (vimg.y0, vimg.y0 + vimg.shape[0] * vimg.dy)
        extent = (0.0, frame.Lx, y0, y1)
    x0, x1, y0, y1 = (float(v) for v in extent)
    dx = resolution if resolution is not None else picture_resolution(x1 - x0, y1 - y0)
    if vimg is not None and vimg.dx <= dx * 1.001 and \
            vimg.y0 <= y0 and y1 <= vimg.y0 + vimg.shape[0] * vimg.dy:
        # the analysis image is already as fine as the panel needs: draw it as it is
        pic = vimg
        ext = (0.0, vimg.shape[1] * vimg.dx, vimg.y0, vimg.y0 + vimg.shape[0] * vimg.dy)
    else:
        pic, ext = _picture(frame, (x0, x1, y0, y1), dx, d_max), (x0, x1, y0, y1)
    # borders about 0.03 l0 wide, so that they stay seen (one pixel of a fine grid is not)
    edge = max(1, int(round(0.03 / pic.dx)))
    ax.imshow(voronoi_rgb(frame, pic, color, edge_width=edge), origin="lower",
              interpolation="nearest", extent=ext)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [l0]")
    ax.set_ylabel("y [l0]")
    if color == "type":
        return type_handles()
    # the scale voronoi_rgb used (vmax=None): 99th percentile of the frame's values, 1 for g
    vals = cell_values(frame, color)
    top = 1.0 if color == "g" else float(np.percentile(vals, 99) or 1.0) if vals.size else 1.0
    sm = ScalarMappable(norm=Normalize(0.0, top), cmap=_CMAPS[color])
    plt.colorbar(sm, ax=ax, label=COLOR_LABELS[color], shrink=0.8)
    return []


def plot_voronoi(
    frame: Frame,
    vimg: VoronoiImage | None = None,
    *,
    color: str = "type",
    ax=None,
    extent: tuple[float, float, float, float] | None = None,
    d_max: float = D_MAX_DEFAULT,
    resolution: float | None = None,
):
    """The generalized Voronoi picture (Fig 2A), with the legend of its colours.

    Parameters
    ----------
    frame : Frame
    vimg : VoronoiImage, optional
        The analysis image of the frame; drawn as it is when it is as fine as the panel needs,
        else the picture is computed afresh for the window.
    color : {"type", "speed", "traction", "g"}
        As :func:`~epifinger.render.movie.voronoi_rgb`; ``type`` gets a legend, the others a
        colour bar with their unit.
    extent : (x0, x1, y0, y1) or "box", optional
        The window [l0] (default: the tissue and 2 l0 around it, :func:`tissue_extent`;
        ``"box"``: the whole box).
    d_max : float
        D_max [l0] of the picture (the run's ``analysis.D_max``).
    resolution : float, optional
        Pixel size [l0] of the picture (default: :func:`picture_resolution` of the window).
    """
    extent = resolve_extent(frame, extent)
    ax = _ax(ax, _figsize(extent))
    handles = _draw_voronoi(ax, frame, vimg, color, extent, d_max, resolution)
    if handles:
        _legend_outside(ax, handles)
    _title(ax, None, frame.time)
    return ax


def finger_window(fa: FrontAnalysis, pad: float = 3.0) -> tuple[float, float, float, float]:
    """The zoom window (x0, x1, y0, y1) [l0] around the fingers of ``fa``.

    ``pad`` l0 beside the fingers' footprints and above their highest tip; below the baseline
    half the fingers' height, so the sheet they grow from is in the picture.
    """
    fr = fa.frame
    x0 = min(f.x_window[0] for f in fa.fingers) - pad
    x1 = max(f.x_window[1] for f in fa.fingers) + pad
    y1 = max(f.tip[1] for f in fa.fingers) + pad
    y0 = max(0.0, fa.baseline - 0.5 * (y1 - fa.baseline))
    return (max(0.0, x0), min(fr.Lx, x1), y0, y1)


def _mid_chord(fa: FrontAnalysis, f) -> tuple[float, float, float] | None:
    """(x_left, x_right, y) of the chord of finger ``f`` at mid-height, as W_f measures it.

    The run of the finger's mask on the row at y_b + L_f / 2 that the axis crosses (else the
    longest run); W_f is its length times |e_f . y|.
    """
    from scipy import ndimage

    v = fa.vimg
    ny, nx = f.mask.shape
    ymid = f.baseline + 0.5 * f.length
    jm = int(np.clip(np.floor((ymid - v.y0) / v.dy), 0, ny - 1))
    row = f.mask[jm]
    if not row.any():
        return None
    rlab, nr = ndimage.label(row)
    ax_ = f.axis
    xa = f.base[0] + (ymid - f.base[1]) * (ax_[0] / ax_[1] if ax_[1] != 0 else 0.0)
    ia = int(np.clip(np.floor(xa / v.dx), 0, nx - 1))
    run = rlab[ia] if rlab[ia] > 0 else int(np.argmax(np.bincount(rlab[rlab > 0])))
    cols = np.flatnonzero(rlab == run)
    return cols.min() * v.dx, (cols.max() + 1) * v.dx, ymid


def _draw_front(ax, fa: FrontAnalysis, window=None) -> list:
    """h(x), y_b, the wall margins and every finger's construction; returns the legend handles.

    ``window`` (x0, x1, ...): the panel's x range, to leave out of the legend the wall margins
    it does not show.

    A finger: its mask (outline), its axis e_f from the base point to the tip point, L_f = y_tip
    - y_b (a vertical bar beside it, up to the top of its mask) and W_f (its chord at mid-height).
    """
    handles = []
    fr = fa.front
    frame = fa.frame
    if fr.valid.any():
        # only the bins the statistics use (no line through the wall margins or empty bins)
        ax.plot(fr.x, np.where(fr.valid, fr.h, np.nan), "-", color=_FRONT_C, lw=1.0, zorder=3)
        handles.append(Line2D([], [], color=_FRONT_C, lw=1.0,
                              label=f"front h(x) ({fr.bin_width:g} l0 bins)"))
    if np.isfinite(fa.baseline):
        ax.axhline(fa.baseline, color=_BASELINE_C, ls="--", lw=0.8, zorder=3)
        handles.append(Line2D([], [], color=_BASELINE_C, ls="--", lw=0.8,
                              label=f"baseline $y_b$ = {fa.baseline:.1f} l0"))
    wm = float(fa.params.get("wall_margin", 5.0))
    margin = _wall_margins(ax, frame.Lx, wm, frame.periodic_x)
    if margin is not None and (window is None or window[0] < wm or window[1] > frame.Lx - wm):
        handles.append(margin)
    v = fa.vimg
    for f in fa.fingers:
        ax.contour(v.x_centres(), v.y_centres(), f.mask.astype(float), [0.5], colors=_MASK_C,
                   linewidths=1.2, zorder=4)
        ax.annotate("", xy=f.tip, xytext=f.base, zorder=5,
                    arrowprops=dict(arrowstyle="-|>", color=_AXIS_C, lw=1.2, shrinkA=0,
                                    shrinkB=0))
        ax.plot(*f.base, "o", ms=3.5, color=_AXIS_C, zorder=5)
        cols = np.flatnonzero(f.mask.any(axis=0))
        x_bar = (cols.max() + 1) * v.dx + 0.8
        y_top = f.baseline + f.length
        ax.plot([f.tip[0], x_bar], [y_top, y_top], ":", color=_LF_C, lw=0.8, zorder=5)
        ax.annotate("", xy=(x_bar, y_top), xytext=(x_bar, f.baseline), zorder=5,
                    arrowprops=dict(arrowstyle="<->", color=_LF_C, lw=1.2, shrinkA=0,
                                    shrinkB=0))
        ax.text(x_bar + 0.25, f.baseline + 0.5 * f.length, f"$L_f$ = {f.length:.1f} l0",
                color=_LF_C, fontsize=7, va="center", ha="left", rotation=90, zorder=6,
                bbox=_LABEL_BOX, clip_on=True)
        chord = _mid_chord(fa, f)
        if chord is not None:
            xl, xr, ym = chord
            ax.annotate("", xy=(xr, ym), xytext=(xl, ym), zorder=5,
                        arrowprops=dict(arrowstyle="<->", color=_WF_C, lw=1.2, shrinkA=0,
                                        shrinkB=0))
            ax.text(0.5 * (xl + xr), ym + 0.3, f"$W_f$ = {f.width:.1f} l0", color=_WF_C,
                    fontsize=7, va="bottom", ha="center", zorder=6, bbox=_LABEL_BOX,
                    clip_on=True)
    if fa.fingers:
        handles += [
            Line2D([], [], color=_MASK_C, lw=1.2, label="finger mask (body above $y_b$)"),
            Line2D([], [], color=_AXIS_C, lw=1.2, marker="o", ms=3.5,
                   label="finger axis $e_f$ (base to tip)"),
            Line2D([], [], color=_LF_C, lw=1.2, label="length $L_f$ = $y_{tip}$ - $y_b$"),
            Line2D([], [], color=_WF_C, lw=1.2,
                   label="width $W_f$: chord at mid-height x |$e_f \\cdot \\hat y$|"),
        ]
    return handles


def plot_front(fa: FrontAnalysis, ax=None, *, resolution: float | None = None):
    """The Voronoi picture with h(x), y_b, the wall margins and each finger's L_f / W_f.

    The picture covers the box width from the bottom wall to 8 l0 above the highest front bin;
    see :func:`plot_voronoi` for ``resolution``.
    """
    ax = _ax(ax, (7, 4))
    frame, fr = fa.frame, fa.front
    ytop = np.nanmax(fr.h) + 8 if np.isfinite(fr.h).any() else frame.Ly
    ext = (0.0, frame.Lx, 0.0, float(min(frame.Ly, ytop)))
    handles = _draw_voronoi(ax, frame, fa.vimg, "type", ext, fa.params.get("d_max", D_MAX_DEFAULT),
                            resolution)
    handles += _draw_front(ax, fa)
    _legend_outside(ax, handles)
    _title(ax, "the front and its fingers", frame.time)
    return ax


def plot_voronoi_finger(fa: FrontAnalysis, extent=None, ax=None, *,
                        resolution: float | None = None):
    """The Voronoi picture zoomed to the fingers (Fig 2A), with their L_f / W_f construction.

    ``extent`` = (x0, x1, y0, y1) [l0] (default :func:`finger_window`); the picture is computed
    on a grid fine for the window (:func:`picture_resolution`), so cell outlines stay smooth.
    """
    ax = _ax(ax, (7, 4))
    if extent is None:
        extent = finger_window(fa) if fa.fingers else None
    handles = _draw_voronoi(ax, fa.frame, fa.vimg, "type", extent,
                            fa.params.get("d_max", D_MAX_DEFAULT), resolution)
    handles += _draw_front(ax, fa, extent)
    # the construction's lines may reach outside the window: keep the window
    if extent is not None:
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
    _legend_outside(ax, handles)
    _title(ax, "the finger" if len(fa.fingers) == 1 else "the fingers", fa.frame.time)
    return ax


# colours of the snapshot: the Voronoi picture's boundary and leader, a darker tan for the
# regular cells (the picture's pale colours vanish as dots on white)
_SNAP_REGULAR = "#a8895c"
_SNAP_FRONT = "k"
#: the motile fronts' marks on the snapshot: thin open rings, a little larger than an element's
#: dot, so the element under a ring keeps its colour (half the elements of a moving sheet are
#: fronts: filled dots would hide the sheet)
SNAP_FRONT_SIZE = 7.0
SNAP_FRONT_LW = 0.3


def plot_snapshot(frame: Frame, ax=None, *, extent=None):
    """Every element coloured by its cell's type, each cell's link drawn, motile fronts ringed.

    A motile cell's front element gets a thin open ring (:data:`SNAP_FRONT_SIZE`,
    :data:`SNAP_FRONT_LW`) around its dot, which keeps its colour. The leaders' elements are
    drawn last and larger (zorder above the front rings), so a leader is seen even where its
    element is a motile front. ``extent`` (x0, x1, y0, y1) [l0]: the window (default: the
    tissue and 2 l0 around it, :func:`tissue_extent`; ``"box"``: the whole box); the legend
    sits under the axes. Used for ``snapshot.png``.
    """
    from matplotlib.collections import LineCollection

    extent = resolve_extent(frame, extent)
    ax = _ax(ax, _figsize(extent, 8.0, 1.3))
    p1, p2 = frame.p1, frame.p2
    ax.add_collection(LineCollection(np.stack([p1, p2], axis=1), colors="0.7", lw=0.6,
                                     zorder=1))
    x, y = frame.pos.T
    t = frame.typeid
    regular = (t != TYPE_BOUNDARY) & (t != TYPE_LEADER)
    ax.scatter(x[regular], y[regular], s=4, c=_SNAP_REGULAR, lw=0, zorder=2, gid="regular")
    bnd = t == TYPE_BOUNDARY
    ax.scatter(x[bnd], y[bnd], s=6, c=[BOUNDARY_RGB / 255.0], lw=0, zorder=2, gid="boundary")
    front = np.asarray(frame.front_element, bool)
    ax.scatter(x[front], y[front], s=SNAP_FRONT_SIZE, facecolors="none", edgecolors=_SNAP_FRONT,
               linewidths=SNAP_FRONT_LW, zorder=3, gid="front")
    lead = t == TYPE_LEADER
    ax.scatter(x[lead], y[lead], s=22, c=[LEADER_RGB / 255.0], edgecolors="k", linewidths=0.5,
               zorder=4, gid="leader")
    handles = [
        Line2D([], [], ls="", marker="o", ms=3, color=_SNAP_REGULAR, label="regular cell element"),
        Line2D([], [], ls="", marker="o", ms=3.5, color=BOUNDARY_RGB / 255.0,
               label="boundary cell element"),
        Line2D([], [], ls="", marker="o", ms=5, mfc=LEADER_RGB / 255.0, mec="k", mew=0.5,
               label="leader cell element (drawn on top)"),
        Line2D([], [], ls="", marker="o", ms=4, mfc="none", mec=_SNAP_FRONT, mew=0.6,
               label="front element of a motile cell (ring)"),
        Line2D([], [], color="0.7", lw=0.8, label="cell (its two elements)"),
    ]
    _legend_outside(ax, handles)
    ax.set(xlim=extent[:2], ylim=extent[2:], aspect="equal", xlabel="x [l0]", ylabel="y [l0]")
    ax.set_title(f"{time_label(frame.time)}, {frame.n_cells} cells")
    return ax


# --------------------------------------------------------------------------------------------
# fields and profiles


def plot_velocity_field(field: dict, ax=None, scale=None, background=None, *,
                        time: float | None = None, key: float | None = None):
    """Quiver of a gridded velocity field (Fig 2C), coloured by speed, with an arrow-scale key.

    ``background`` = (frame, vimg) draws the cells under it; ``key``: the key arrow's speed
    [l0/t0] (default a round value near the 90th percentile of the speeds).
    """
    ax = _ax(ax, (5, 5))
    if background is not None:
        _draw_voronoi(ax, background[0], background[1], "type", None, D_MAX_DEFAULT, None)
    X, Y = np.meshgrid(field["x"], field["y"])
    ok = field["count"] > 0
    sp = np.hypot(field["vx"], field["vy"])
    q = ax.quiver(X[ok], Y[ok], field["vx"][ok], field["vy"][ok], sp[ok], cmap="viridis",
                  scale=scale, angles="xy")
    plt.colorbar(q, ax=ax, label="speed |v| [l0/t0]", shrink=0.8)
    _quiverkey(ax, q, sp[ok], "l0/t0", key)
    ax.set_aspect("equal")
    ax.set_xlabel("x [l0]")
    ax.set_ylabel("y [l0]")
    b = float(np.diff(field["x"][:2])[0]) if len(field["x"]) > 1 else None
    _title(ax, "velocity" + (f", {b:g} l0 bins" if b else ""), time, loc="left")
    return ax


def plot_profile(profile: Profile, ax=None, label=None, xlabel=None, ylabel=None, *,
                 time: float | None = None, **kw):
    """A binned profile (one frame, one finger): the mean per bin and its standard error.

    The legend's title says what the error bars are (:data:`SEM_NOTE`); axis labels default to
    the coordinate's and the quantity's name with their units.
    """
    new = ax is None
    ax = _ax(ax)
    ok = profile.count > 0
    ax.errorbar(profile.centres[ok], profile.mean[ok], yerr=profile.sem[ok], marker="o", ms=3,
                capsize=2, label=label or "mean per bin", **kw)
    if new or xlabel:
        ax.set_xlabel(xlabel or _COORD_LABELS.get(profile.coord, profile.coord))
    if new or ylabel:
        ax.set_ylabel(ylabel or _VALUE_LABELS.get(profile.name, profile.name))
    if time is not None:
        _title(ax, None, time)
    _profile_legend(ax)
    return ax


@dataclass
class PooledProfile:
    """Profiles of several fingers or seeds pooled per bin: median and quartiles of their means.

    ``n`` is the number of profiles with data in each bin; ``n_profiles`` how many were pooled.
    """

    centres: np.ndarray
    median: np.ndarray
    q25: np.ndarray
    q75: np.ndarray
    n: np.ndarray
    edges: np.ndarray
    n_profiles: int
    name: str = ""
    coord: str = ""


def pool_profiles(profiles: list[Profile]) -> PooledProfile:
    """Median and interquartile range, per bin, of the means of ``profiles`` (same bins).

    A profile counts in a bin where it holds elements. Raises ``ValueError`` for no profiles or
    profiles on different bins.
    """
    profiles = list(profiles)
    if not profiles:
        raise ValueError("no profiles to pool")
    edges = profiles[0].edges
    if any(p.edges.shape != edges.shape or not np.allclose(p.edges, edges) for p in profiles):
        raise ValueError("the profiles to pool must share their bins (the same edges)")
    M = np.vstack([np.where(p.count > 0, p.mean, np.nan) for p in profiles])
    nb = edges.size - 1
    med, q25, q75 = (np.full(nb, np.nan) for _ in range(3))
    n = np.isfinite(M).sum(axis=0)
    for b in np.flatnonzero(n):  # (np.nanpercentile warns on an empty bin)
        q25[b], med[b], q75[b] = np.percentile(M[np.isfinite(M[:, b]), b], [25, 50, 75])
    p0 = profiles[0]
    return PooledProfile(p0.centres, med, q25, q75, n, edges, len(profiles), p0.name, p0.coord)


def plot_profiles(profiles: list[Profile], ax=None, label=None, xlabel=None, ylabel=None, *,
                  what: str = "profiles", color=None, time: float | None = None,
                  band_label: str | None = None):
    """Several profiles (fingers, seeds) pooled: the median per bin and the IQR as a band.

    Parameters
    ----------
    profiles : list of Profile
        On the same bins (e.g. one per finger of every seed, :func:`pool_profiles`).
    label : str, optional
        Of the median line (default ``median of N <what>``); the band is labelled as the
        interquartile range over the same ``what``.
    what : str
        What the profiles are, for the legend (``"fingers"``, ``"seeds"``, ...).
    band_label : str, optional
        Of the band (default ``interquartile range over the N <what>``): two pooled curves on
        one axes say whose band is whose.
    """
    new = ax is None
    ax = _ax(ax)
    pp = pool_profiles(profiles)
    ok = pp.n > 0
    n = pp.n_profiles
    (line,) = ax.plot(pp.centres[ok], pp.median[ok], "-", lw=2.2, color=color,
                      label=label or f"median of {n} {what}")
    ax.fill_between(pp.centres[ok], pp.q25[ok], pp.q75[ok], color=line.get_color(), alpha=0.25,
                    lw=0, label=band_label or f"interquartile range over the {n} {what}")
    if new or xlabel:
        ax.set_xlabel(xlabel or _COORD_LABELS.get(pp.coord, pp.coord))
    if new or ylabel:
        ax.set_ylabel(ylabel or _VALUE_LABELS.get(pp.name, pp.name))
    if time is not None:
        _title(ax, None, time)
    _profile_legend(ax)
    return ax


def _profile_legend(ax):
    """(Re)draw the legend of a profile panel; its title says what the error bars are."""
    from matplotlib.container import ErrorbarContainer

    bars = any(isinstance(c, ErrorbarContainer) for c in ax.containers)
    return ax.legend(fontsize=7, title=SEM_NOTE if bars else None, title_fontsize=7)


def plot_orientation(o: Orientation, ax=None, title=None, *, time: float | None = None):
    """Histogram of velocity directions against the finger axis (Figs 2F, 4).

    The band |theta| <= 30 deg is shaded: the fraction of elements in it is f30.
    """
    ax = _ax(ax)
    w = np.diff(o.edges)
    ax.axvspan(-30, 30, color="tab:green", alpha=0.15, lw=0,
               label=f"|angle| <= 30 deg: f30 = {value_text(o.f30)}")
    bins = f"fraction per {float(w[0]):g} deg bin (n = {o.n} elements)" if w.size else None
    ax.bar(o.edges[:-1], o.fraction, width=w, align="edge", color="tab:blue", edgecolor="k",
           lw=0.3, label=bins)
    ax.set_xlim(-180, 180)
    ax.set_xticks([-180, -90, -30, 0, 30, 90, 180])
    ax.set_xlabel("angle of v from $e_f$ [deg] (+: ccw)")
    ax.set_ylabel("fraction of the elements [-]")
    ax.legend(fontsize=7, loc="upper right")
    if title is None:
        title = f"f30 = {value_text(o.f30)} (n = {o.n})"
        if time is not None:
            title = f"{time_label(time)}: {title}"
    ax.set_title(title, fontsize=9)
    return ax


def plot_traction_pattern(pattern: dict, ax=None, scale=None, *, time: float | None = None,
                          key: float | None = None):
    """Traction vectors of the finger's elements coloured by T_l (Fig 3A), with a scale key.

    ``key``: the key arrow's |T| [F0] (default a round value near the 90th percentile).
    """
    ax = _ax(ax, (5, 5))
    if len(pattern["x"]):
        lim = float(np.percentile(np.abs(pattern["T_l"]), 98)) or 1.0
        q = ax.quiver(pattern["x"], pattern["y"], pattern["Tx"], pattern["Ty"], pattern["T_l"],
                      cmap="coolwarm", clim=(-lim, lim), scale=scale, angles="xy")
        plt.colorbar(q, ax=ax, label="$T_l$ [F0] (+: toward the base)", shrink=0.8)
        _quiverkey(ax, q, np.hypot(pattern["Tx"], pattern["Ty"]), "F0", key)
    ax.set_aspect("equal")
    ax.set_xlabel("x [l0]")
    ax.set_ylabel("y [l0]")
    _title(ax, "traction of each element", time, loc="left")
    return ax


def plot_division_map(hist: dict, ax=None):
    """Where divisions happened (Movie S7), with the front at the window's end drawn on top.

    ``hist`` from :func:`division_histogram`; with ``front_x``, ``front_h`` (and optionally
    ``front_valid``, ``front_time``, ``front_label`` (whose front, e.g. ``seed 7``),
    ``wall_margin``) the front and the wall margins are drawn
    as on the front panel. The colour bar is discrete: one colour per count.
    """
    from matplotlib.colors import BoundaryNorm
    from matplotlib.ticker import MaxNLocator

    ax = _ax(ax, (7, 4))
    H = hist["counts"]
    ex = hist["extent"]
    top = int(max(1, np.max(H) if H.size else 1))
    cmap = plt.get_cmap("Greys", top + 1)  # one grey per count, 0 white
    norm = BoundaryNorm(np.arange(-0.5, top + 1.0), cmap.N)
    im = ax.imshow(H, origin="lower", extent=ex, cmap=cmap, norm=norm, aspect="equal",
                   interpolation="nearest")
    ticks = (np.arange(top + 1) if top <= 10
             else MaxNLocator(nbins=10, integer=True).tick_values(0, top))
    b = hist.get("bin_size")
    per = f"per {b:g} l0 x {b:g} l0 bin" if b else "per bin"
    cb = plt.colorbar(im, ax=ax, ticks=ticks[(ticks >= 0) & (ticks <= top)], shrink=0.8,
                      label=f"divisions {per} [count]")
    cb.minorticks_off()
    handles = []
    if "front_x" in hist:
        valid = hist.get("front_valid")
        h = np.asarray(hist["front_h"], float)
        if valid is not None:
            h = np.where(np.asarray(valid, bool), h, np.nan)
        ax.plot(hist["front_x"], h, "-", color="tab:red", lw=1)
        ft = hist.get("front_time")
        whose = f" of {hist['front_label']}" if hist.get("front_label") else ""
        handles.append(Line2D([], [], color="tab:red", lw=1, label=f"front h(x){whose}" + (
            f" at {time_label(ft)}" if ft is not None else "")))
    if "Lx" in hist:
        m = _wall_margins(ax, hist["Lx"], float(hist.get("wall_margin", 5.0)),
                          bool(hist.get("periodic_x", False)))
        if m is not None:
            handles.append(m)
    if handles:
        _legend_outside(ax, handles)
    ax.set_xlim(ex[0], ex[1])
    ax.set_ylim(ex[2], ex[3])
    ax.set_xlabel("x [l0]")
    ax.set_ylabel("y [l0]")
    n = int(np.asarray(hist.get("t", H)).size if "t" in hist else H.sum())
    tr = hist.get("t_range")
    when = f" from t = {_tval(tr[0])} to {_tval(tr[1])} t0" if tr is not None else ""
    ax.set_title(f"divisions{when} ({n} in all)", fontsize=9)
    return ax


# --------------------------------------------------------------------------------------------
# make_figures


def _write_csv(path: Path, columns: dict) -> Path:
    keys = list(columns)
    cols = [np.atleast_1d(np.asarray(columns[k])) for k in keys]
    n = max((c.size for c in cols), default=0)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(keys)
        for i in range(n):
            w.writerow([_fmt(c[i]) if i < c.size else "" for c in cols])
    return path


def _fmt(v):
    if isinstance(v, (float, np.floating)):
        return "" if not np.isfinite(v) else f"{float(v):.6g}"
    return str(v)


def _save(ax, folder: Path, name: str, columns: dict) -> list[Path]:
    fig = ax.figure
    paths = []
    for ext in ("png", "pdf"):
        p = folder / f"{name}.{ext}"
        fig.savefig(p, dpi=150)
        paths.append(p)
    plt.close(fig)
    paths.append(_write_csv(folder / f"{name}.csv", columns))
    return paths


def _concat(rows: list[dict]) -> dict:
    if not rows:
        return {}
    return {k: np.concatenate([np.atleast_1d(r[k]) for r in rows]) for k in rows[0]}


def _profile_rows(profiles: list[Profile]) -> dict:
    return _concat([
        {"finger": np.full(p.centres.size, i), p.coord: p.centres, p.name: p.mean,
         "count": p.count, "sem": p.sem}
        for i, p in enumerate(profiles)
    ])


def _finger_profiles(profs: list[Profile], time: float, what: str):
    """One profile per finger (mean and SEM); with several, their median and IQR on top."""
    ax = None
    for i, p in enumerate(profs):
        ax = plot_profile(p, ax, label=f"finger {i}")
    if len(profs) > 1:
        plot_profiles(profs, ax, what="fingers", color="k")
    _title(ax, what, time)
    return ax


def division_histogram(traj, bin_size: float = 2.0, upto: int | None = None) -> dict:
    """The divisions of a run binned in 2-D, with their positions and times.

    Parameters
    ----------
    traj : Trajectory
    bin_size : float
        Side of the square bins [l0].
    upto : int, optional
        The last frame counted (default: the run's last); a panel at time T counts the
        divisions up to T, not those after it.

    Returns
    -------
    dict
        ``counts`` (ny, nx), ``extent`` (x0, x1, y0, y1) [l0], ``x``, ``y``, ``t`` of each
        division, ``t_range`` (times [t0] of the first and last frames counted), ``bin_size``,
        ``Lx`` and ``periodic_x`` of the box. The height covers up to 2 l0 above the highest
        element of the last frame counted.
    """
    last = len(traj) - 1 if upto is None else int(upto) % len(traj)
    pts, ts = [], []
    for k in range(last + 1):
        fr = traj[k]
        if fr.divisions.shape[0]:
            pts.append(fr.divisions)
            ts.append(np.full(fr.divisions.shape[0], fr.time))
    fr = traj[last]
    P = np.vstack(pts) if pts else np.zeros((0, 2))
    T = np.concatenate(ts) if ts else np.zeros(0)
    ytop = max(float(fr.pos[:, 1].max()) + 2 if fr.n_elements else fr.Ly, 1.0)
    nx = max(1, int(np.ceil(fr.Lx / bin_size)))
    ny = max(1, int(np.ceil(min(fr.Ly, ytop) / bin_size)))
    H, _, _ = np.histogram2d(P[:, 1], P[:, 0], bins=(ny, nx),
                             range=((0, ny * bin_size), (0, nx * bin_size)))
    times = traj.times
    return {"counts": H, "extent": (0, nx * bin_size, 0, ny * bin_size), "x": P[:, 0],
            "y": P[:, 1], "t": T, "t_range": (float(times[0]), float(times[last])),
            "bin_size": float(bin_size), "Lx": float(fr.Lx), "periodic_x": bool(fr.periodic_x)}


def time_tag(t: float) -> str:
    """The time part of a panel's file name: ``t610``, ``t60.5``, ``t-5``."""
    return "t" + time_label(t)[len("t = "):-len(" t0")]


@dataclass
class FiguresReport:
    """What :func:`render_figures` did: panels written (name -> files), skipped (name -> why)."""

    folder: Path
    time: float
    written: dict[str, list[Path]] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)

    @property
    def paths(self) -> list[Path]:
        return [p for ps in self.written.values() for p in ps]


def make_figures(
    run: str | os.PathLike,
    time: float | None = None,
    *,
    out: str | os.PathLike | None = None,
    t_removal: float | None = None,
    n_bins: int = 10,
    d_max: float | None = None,
) -> list[Path]:
    """Write the figure panels of a run at ``time`` (default: the last frame) to ``OUT/figures``.

    Panels (each ``NAME_tT.png``, ``.pdf`` and ``.csv``, T the frame's time): ``front``
    (Voronoi picture, h(x), y_b, fingers), ``voronoi_finger`` (Fig 2A), ``velocity_field`` (2C),
    ``speed_profile`` (2D), ``orientation`` (2F), ``traction_pattern`` (3A),
    ``traction_longitudinal`` (3B / 5A), ``traction_transverse`` (3C / 5B), ``divisions``
    (Movie S7), ``cell_shapes`` (each cell of the longest finger's region, or of the sheet's
    edge, as a segment coloured by its length, collapsed cells ringed:
    :func:`epifinger.render.shapes.draw_cell_shapes`), and for ablation runs (leader removed
    at ``t_removal``, detected from the trajectory when None) ``orientation_ablation`` at
    t_r + 50 and t_r + 100 (Fig 4). Finger panels are skipped when the frame has no finger
    (:func:`render_figures` says why). Returns the paths written.
    """
    return render_figures(run, time, out=out, t_removal=t_removal, n_bins=n_bins,
                          d_max=d_max).paths


def render_figures(
    run: str | os.PathLike,
    time: float | None = None,
    *,
    out: str | os.PathLike | None = None,
    t_removal: float | None = None,
    n_bins: int = 10,
    d_max: float | None = None,
) -> FiguresReport:
    """:func:`make_figures`, returning which panels were written and which skipped, and why.

    ``d_max``: D_max of the Voronoi picture (default: ``analysis.D_max`` of the run's
    config.toml, else 0.75).
    """
    with open_trajectory(run) as traj:
        folder = Path(out) if out is not None else traj.path.parent / "figures"
        folder.mkdir(parents=True, exist_ok=True)
        if folder_kind(folder) is None:  # a folder of epifinger's (epifinger.outdir)
            mark_folder(folder, "figures")
        k = traj.index_at(time)
        if d_max is None:
            d_max = run_d_max(traj.path)
        # velocities as cell displacements over 10 t0, tractions averaged over those frames,
        # the fingers with the run's leader history: the panels show what the claims measure
        m = FrameMeasures(traj, k, d_max=d_max, n_bins=n_bins)
        fr, fa = m.frame, m.front
        vimg = fa.vimg
        rep = FiguresReport(folder, fr.time)
        tag = time_tag(fr.time)

        def save(ax, name: str, columns: dict) -> None:
            rep.written[name] = _save(ax, folder, f"{name}_{tag}", columns)

        ax = plot_front(fa)
        save(ax, "front", {
            "x": fa.front.x, "h": fa.front.h, "valid": fa.front.valid.astype(int),
            "baseline": np.full(fa.front.x.size, fa.baseline)})

        fingers = fa.fingers
        t = fr.time
        if fingers:
            ext = finger_window(fa)
            ax = plot_voronoi_finger(fa, ext)
            cells = np.unique(np.concatenate([f.cells for f in fingers]))
            cc = fr.cell_centre[cells]
            save(ax, "voronoi_finger", {
                "cell": cells, "x": cc[:, 0], "y": cc[:, 1], "type": fr.cell_type[cells]})

            el = np.unique(np.concatenate([f.elements for f in fingers]))
            field = velocity_field(fr, 1.0, el, ext)
            ax = plot_velocity_field(field, time=t)
            X, Y = np.meshgrid(field["x"], field["y"])
            ok = field["count"] > 0
            save(ax, "velocity_field", {
                "x": X[ok], "y": Y[ok], "vx": field["vx"][ok], "vy": field["vy"][ok],
                "count": field["count"][ok]})

            profs = m.speed_profiles
            ax = _finger_profiles(profs, t, "speed of the finger's elements along it")
            save(ax, "speed_profile", _profile_rows(profs))

            orients = m.orientations
            ax = plot_orientation(orients[0], time=t) if len(orients) == 1 else None
            if ax is None:
                allo = Orientation(np.concatenate([o.theta for o in orients]), orients[0].edges,
                                   sum(o.counts for o in orients), np.nan, np.nan,
                                   sum(o.n for o in orients))
                th = np.abs(allo.theta)
                allo.f30 = float(np.mean(th <= 30)) if th.size else float("nan")
                allo.sideways = float(np.mean((th >= 60) & (th <= 120))) if th.size else np.nan
                ax = plot_orientation(allo, title=(
                    f"{time_label(t)}: the {len(orients)} fingers' elements, "
                    f"f30 = {value_text(allo.f30)} (n = {allo.n})"))
            save(ax, "orientation", _concat([
                {"finger": np.full(o.counts.size, i), "theta_lo": o.edges[:-1],
                 "theta_hi": o.edges[1:], "count": o.counts, "fraction": o.fraction,
                 "f30": np.full(o.counts.size, o.f30)} for i, o in enumerate(orients)]))

            pats = [traction_pattern(fr, f, vimg) for f in fingers]
            allp = _concat(pats)
            ax = plot_traction_pattern(allp, time=t)
            ax.set_xlim(ext[0], ext[1])
            ax.set_ylim(ext[2], ext[3])
            save(ax, "traction_pattern", _concat([
                dict(finger=np.full(p["x"].size, i), **p) for i, p in enumerate(pats)]))

            tls = m.T_l_profiles
            ax = _finger_profiles(tls, t, "longitudinal traction along the finger")
            ax.axhline(0, color="0.5", lw=0.5)
            save(ax, "traction_longitudinal", _profile_rows(tls))

            tts = m.transverse_profiles
            ax = None
            for i, (pt, pin) in enumerate(tts):
                ax = plot_profile(pt, ax, ylabel="traction [F0]",
                                  label=f"$T_t$ (+: along $e_t$, +x if upright), finger {i}")
                ax = plot_profile(pin, ax, label=f"$T_{{in}}$ (+: inward), finger {i}", ls="--")
            if len(tts) > 1:
                plot_profiles([pt for pt, _ in tts], ax, label="$T_t$: median of the fingers",
                              what="fingers", color="tab:blue")
                plot_profiles([pin for _, pin in tts], ax,
                              label="$T_{in}$: median of the fingers", what="fingers",
                              color="tab:orange")
            ax.axhline(0, color="0.5", lw=0.5)
            _title(ax, "transverse traction across the finger", t)
            rows = _profile_rows([pt for pt, _ in tts])
            rows["T_in"] = np.concatenate([pin.mean for _, pin in tts])
            save(ax, "traction_transverse", rows)

        dh = division_histogram(traj, upto=k)
        dh.update(front_x=fa.front.x, front_h=fa.front.h, front_valid=fa.front.valid,
                  front_time=fr.time, wall_margin=fa.params["wall_margin"])
        ax = plot_division_map(dh)
        depth = division_depths(np.c_[dh["x"], dh["y"]], fa.front.col_x, fa.front.col_top)
        save(ax, "divisions", {"t": dh["t"], "x": dh["x"], "y": dh["y"],
                               "depth_below_last_front": depth})

        region, what = shape_region(fa)
        ax = draw_cell_shapes(None, fr, extent=region, title=what)
        save(ax, "cell_shapes", shape_table(fr, shape_cells(fr, extent=region)))

        if not fingers:
            why = m.no_finger
            rep.skipped.update({name: why for name in FINGER_PANELS})

        t_r = t_removal if t_removal is not None else claims.removal_time(traj)
        if t_r is None:
            rep.skipped["orientation_ablation"] = (
                "not an ablation run (its leaders are not removed; --t-removal TR names t_r)")
        else:
            res = claims.ablation_orientations(traj, t_r, d_max=d_max)
            if not res:
                rep.skipped["orientation_ablation"] = (
                    f"no finger in the last frame before t_r = {t_r:g} t0, or the run ends "
                    f"before t_r + 50 t0")
            else:
                fig, axes = plt.subplots(1, len(res), figsize=(4 * len(res), 3.5),
                                         layout="constrained", squeeze=False)
                for a, r in zip(axes[0], res):
                    plot_orientation(r["orientation"], a, title=(
                        f"finger {r['finger']}, {time_label(r['time'])} (t_r + "
                        f"{r['delay']:.0f} t0): f30 = {value_text(r['f30'])}"))
                save(axes[0][0], "orientation_ablation", _concat([
                    {"finger": np.full(r["orientation"].counts.size, r["finger"]),
                     "delay": np.full(r["orientation"].counts.size, r["delay"]),
                     "theta_lo": r["orientation"].edges[:-1],
                     "theta_hi": r["orientation"].edges[1:],
                     "count": r["orientation"].counts,
                     "fraction": r["orientation"].fraction} for r in res]))
    return rep
