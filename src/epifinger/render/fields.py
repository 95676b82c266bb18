"""The figure of ``epifinger fields``: the coarse velocity over the Voronoi picture (Fig 2C) and the
traction stress as a colour map with its arrows (Fig 2T-A)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..analysis.fields import UNITS, Fields  # noqa: E402
from ..analysis.frames import Frame  # noqa: E402
from ..analysis.voronoi import voronoi  # noqa: E402
from .figures import _legend_outside, _nice, resolve_extent  # noqa: E402
from .movie import type_handles, voronoi_rgb  # noqa: E402

__all__ = ["plot_fields"]


def _arrows(ax, f: Fields, u, v, unit: str, color: str):
    X, Y = np.meshgrid(f.x, f.y)
    ok = np.isfinite(u) & np.isfinite(v) & (f.count > 0)
    mag = np.hypot(u[ok], v[ok])
    ref = float(np.percentile(mag, 90)) if mag.size else 1.0
    # the 90th percentile arrow spans about one box
    q = ax.quiver(X[ok], Y[ok], u[ok], v[ok], color=color, angles="xy", scale_units="xy",
                  scale=(ref / (0.9 * f.grid)) if ref > 0 else 1.0, width=0.004, zorder=3)
    key = _nice(ref)
    ax.quiverkey(q, 0.95, 1.04, key, f"key: {key:g} {unit}", labelpos="W", coordinates="axes",
                 fontproperties={"size": 8})
    return q


def plot_fields(frame: Frame, f: Fields, extent=None, *, d_max: float = 0.75):
    """Two panels: velocity arrows over the Voronoi picture, traction stress |T| as a colour map
    with its arrows.  ``extent`` (x0, x1, y0, y1) [l0] zooms both (default: the tissue and 2 l0
    around it, :func:`~epifinger.render.figures.tissue_extent`; ``"box"``: the whole box).  The
    cell types' legend is under the first panel, outside the picture, so it hides no cell.
    Returns the Figure."""
    x0, x1, y0, y1 = extent = resolve_extent(frame, extent)
    aspect = (y1 - y0) / max(x1 - x0, 1e-9)
    fig, axes = plt.subplots(2, 1, figsize=(7.5, 2 * 7.5 * aspect * 0.75 + 1.6),
                             constrained_layout=True)
    wlabel = (f"displacements over {f.window:g} t0" if f.window > 0 else "instantaneous")
    # (a) velocity over the Voronoi picture
    ax = axes[0]
    vimg = voronoi(frame, d_max=d_max)
    ax.imshow(voronoi_rgb(frame, vimg), origin="lower", extent=(0, frame.Lx, 0, frame.Ly),
              interpolation="nearest")
    _arrows(ax, f, f.vx, f.vy, UNITS["vx"], "k")
    ax.set_title(f"t = {f.time:g} t0: velocity ({wlabel}), {f.grid:g} l0 boxes", fontsize=9,
                 loc="left")
    # under the axes: over the tissue it would hide the fingers' tips
    _legend_outside(ax, type_handles())
    # (b) traction stress
    ax = axes[1]
    mesh = ax.pcolormesh(f.x, f.y, np.where(f.count > 0, f.traction, np.nan), cmap="magma_r",
                         shading="nearest")
    _arrows(ax, f, f.Tx, f.Ty, UNITS["Tx"], "tab:cyan")
    cb = fig.colorbar(mesh, ax=ax, shrink=0.9)
    cb.set_label(f"|traction stress| [{UNITS['traction']}]")
    over = f"mean over {f.window:g} t0" if f.window > 0 else "one frame"
    ax.set_title(f"t = {f.time:g} t0: traction stress (T per box area, {over})", fontsize=9,
                 loc="left")
    for ax in axes:
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal")
        ax.set_xlabel("x [l0]")
        ax.set_ylabel("y [l0]")
    return fig
