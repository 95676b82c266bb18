"""The paper's figure panels for one run (Figs 2-5 and Movie S7's division map).

Every plotting function takes ``ax=None`` (a new figure when None) and returns the Axes.
:func:`make_figures` writes each panel as PNG and PDF in ``OUT/figures/`` with a CSV of what it
plots, named ``NAME_tT`` (the frame's time), so the panels of two times never overwrite each other;
:func:`render_figures` also says which panels were skipped and why.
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

from ..analysis import claims  # noqa: E402
from ..analysis.frames import Frame, open_trajectory  # noqa: E402
from ..analysis.front import FrontAnalysis, analyze_front  # noqa: E402
from ..analysis.profiles import (  # noqa: E402
    Orientation,
    Profile,
    division_depths,
    orientation,
    speed_profile,
    traction_longitudinal,
    traction_pattern,
    traction_transverse,
    velocity_field,
)
from ..analysis.voronoi import VoronoiImage, voronoi  # noqa: E402
from .movie import time_label, voronoi_rgb  # noqa: E402

__all__ = [
    "plot_voronoi",
    "plot_front",
    "plot_velocity_field",
    "plot_profile",
    "plot_orientation",
    "plot_traction_pattern",
    "plot_division_map",
    "make_figures",
    "render_figures",
    "FiguresReport",
    "FINGER_PANELS",
    "time_tag",
]

FINGER_PANELS = ("voronoi_finger", "velocity_field", "speed_profile", "orientation",
                 "traction_pattern", "traction_longitudinal", "traction_transverse")


def _ax(ax, figsize=(5, 4)):
    if ax is None:
        _, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax


def plot_voronoi(
    frame: Frame,
    vimg: VoronoiImage | None = None,
    *,
    color: str = "type",
    ax=None,
    extent: tuple[float, float, float, float] | None = None,
):
    """The generalized Voronoi picture (Fig 2A). ``extent`` = (x0, x1, y0, y1) to zoom."""
    ax = _ax(ax, (7, 4))
    vimg = vimg if vimg is not None else voronoi(frame)
    img = voronoi_rgb(frame, vimg, color)
    ny, nx = vimg.shape
    ax.imshow(img, origin="lower", interpolation="nearest",
              extent=(0, nx * vimg.dx, vimg.y0, vimg.y0 + ny * vimg.dy))
    if extent is not None:
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x [l0]")
    ax.set_ylabel("y [l0]")
    ax.set_title(time_label(frame.time))
    return ax


def plot_front(fa: FrontAnalysis, ax=None):
    """Voronoi picture with h(x), the baseline y_b and each finger's mask, tip and axis."""
    ax = plot_voronoi(fa.frame, fa.vimg, ax=ax)
    fr = fa.front
    ax.plot(fr.x[fr.valid], fr.h[fr.valid], "k-", lw=1.0, label="h(x)")
    if np.isfinite(fa.baseline):
        ax.axhline(fa.baseline, color="0.3", ls="--", lw=0.8, label="$y_b$")
    for f in fa.fingers:
        ny, nx = f.mask.shape
        ax.contour(fa.vimg.x_centres(), fa.vimg.y_centres(), f.mask.astype(float), [0.5],
                   colors="tab:red", linewidths=0.8)
        ax.annotate("", xy=f.tip, xytext=f.base,
                    arrowprops=dict(arrowstyle="->", color="tab:red", lw=1.2))
    ytop = np.nanmax(fr.h) + 8 if np.isfinite(fr.h).any() else fa.frame.Ly
    ax.set_ylim(0, min(fa.frame.Ly, ytop))
    ax.legend(loc="lower right", fontsize=7)
    return ax


def plot_velocity_field(field: dict, ax=None, scale=None, background=None):
    """Quiver of a gridded velocity field (Fig 2C); ``background`` = (frame, vimg) draws cells."""
    ax = _ax(ax, (5, 5))
    if background is not None:
        plot_voronoi(*background, ax=ax)
    X, Y = np.meshgrid(field["x"], field["y"])
    ok = field["count"] > 0
    sp = np.hypot(field["vx"], field["vy"])
    q = ax.quiver(X[ok], Y[ok], field["vx"][ok], field["vy"][ok], sp[ok], cmap="viridis",
                  scale=scale, angles="xy")
    plt.colorbar(q, ax=ax, label="speed [l0/t0]", shrink=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x [l0]")
    ax.set_ylabel("y [l0]")
    return ax


def plot_profile(profile: Profile, ax=None, label=None, xlabel=None, ylabel=None, **kw):
    """A binned profile with its standard error."""
    new = ax is None
    ax = _ax(ax)
    ok = profile.count > 0
    ax.errorbar(profile.centres[ok], profile.mean[ok], yerr=profile.sem[ok], marker="o", ms=3,
                capsize=2, label=label, **kw)
    if new or xlabel:
        ax.set_xlabel(xlabel or profile.coord)
    if new or ylabel:
        ax.set_ylabel(ylabel or profile.name)
    return ax


def plot_orientation(o: Orientation, ax=None, title=None):
    """Histogram of velocity directions against the finger axis (Figs 2F, 4)."""
    ax = _ax(ax)
    w = np.diff(o.edges)
    ax.bar(o.edges[:-1], o.fraction, width=w, align="edge", color="tab:blue", edgecolor="k",
           lw=0.3)
    ax.set_xlim(-180, 180)
    ax.set_xticks([-180, -90, -30, 0, 30, 90, 180])
    ax.set_xlabel("angle to finger axis [deg]")
    ax.set_ylabel("fraction of elements")
    ax.set_title(title or f"f30 = {o.f30:.2f} (n = {o.n})", fontsize=9)
    return ax


def plot_traction_pattern(pattern: dict, ax=None, scale=None):
    """Traction vectors of the finger's elements coloured by T_l (Fig 3A)."""
    ax = _ax(ax, (5, 5))
    if len(pattern["x"]):
        lim = float(np.percentile(np.abs(pattern["T_l"]), 98)) or 1.0
        q = ax.quiver(pattern["x"], pattern["y"], pattern["Tx"], pattern["Ty"], pattern["T_l"],
                      cmap="coolwarm", clim=(-lim, lim), scale=scale, angles="xy")
        plt.colorbar(q, ax=ax, label="$T_l$ [F0] (+: toward base)", shrink=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x [l0]")
    ax.set_ylabel("y [l0]")
    return ax


def plot_division_map(hist: dict, ax=None):
    """Where divisions happened over the run (Movie S7), with the last front drawn on top."""
    ax = _ax(ax, (7, 4))
    H = hist["counts"]
    ex = hist["extent"]
    im = ax.imshow(H, origin="lower", extent=ex, cmap="Greys", aspect="equal",
                   interpolation="nearest")
    plt.colorbar(im, ax=ax, label="divisions per bin", shrink=0.8)
    if "front_x" in hist:
        ax.plot(hist["front_x"], hist["front_h"], "r-", lw=1, label="front (last frame)")
        ax.legend(loc="upper right", fontsize=7)
    ax.set_xlabel("x [l0]")
    ax.set_ylabel("y [l0]")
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


def division_histogram(traj, bin_size: float = 2.0) -> dict:
    """All divisions of a run binned in 2-D, with their positions and times."""
    pts, ts = [], []
    for k in range(len(traj)):
        fr = traj[k]
        if fr.divisions.shape[0]:
            pts.append(fr.divisions)
            ts.append(np.full(fr.divisions.shape[0], fr.time))
    fr = traj[len(traj) - 1]
    P = np.vstack(pts) if pts else np.zeros((0, 2))
    T = np.concatenate(ts) if ts else np.zeros(0)
    ytop = max(float(fr.pos[:, 1].max()) + 2 if fr.n_elements else fr.Ly, 1.0)
    nx = max(1, int(np.ceil(fr.Lx / bin_size)))
    ny = max(1, int(np.ceil(min(fr.Ly, ytop) / bin_size)))
    H, _, _ = np.histogram2d(P[:, 1], P[:, 0], bins=(ny, nx),
                             range=((0, ny * bin_size), (0, nx * bin_size)))
    return {"counts": H, "extent": (0, nx * bin_size, 0, ny * bin_size), "x": P[:, 0],
            "y": P[:, 1], "t": T}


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
    (Movie S7), and for ablation runs (leader removed at ``t_removal``, detected from the
    trajectory when None) ``orientation_ablation`` at t_r + 50 and t_r + 100 (Fig 4). Finger
    panels are skipped when the frame has no finger (:func:`render_figures` says why).
    Returns the paths written.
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
    from ..analysis.cli import no_finger_reason, run_d_max

    with open_trajectory(run) as traj:
        folder = Path(out) if out is not None else traj.path.parent / "figures"
        folder.mkdir(parents=True, exist_ok=True)
        k = traj.index_at(time)
        if d_max is None:
            d_max = run_d_max(traj.path)
        hist = claims.leader_history(traj, k)
        fr = traj[k]
        fa = analyze_front(fr, leader_ids=hist, d_max=d_max)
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
        if fingers:
            x0 = min(f.x_window[0] for f in fingers) - 3
            x1 = max(f.x_window[1] for f in fingers) + 3
            y1 = max(f.tip[1] for f in fingers) + 3
            y0 = max(0.0, fa.baseline - 0.5 * (y1 - fa.baseline))
            ext = (max(0.0, x0), min(fr.Lx, x1), y0, y1)
            ax = plot_voronoi(fr, vimg, extent=ext)
            cells = np.unique(np.concatenate([f.cells for f in fingers]))
            cc = fr.cell_centre[cells]
            save(ax, "voronoi_finger", {
                "cell": cells, "x": cc[:, 0], "y": cc[:, 1], "type": fr.cell_type[cells]})

            el = np.unique(np.concatenate([f.elements for f in fingers]))
            field = velocity_field(fr, 1.0, el, ext)
            ax = plot_velocity_field(field)
            X, Y = np.meshgrid(field["x"], field["y"])
            ok = field["count"] > 0
            save(ax, "velocity_field", {
                "x": X[ok], "y": Y[ok], "vx": field["vx"][ok], "vy": field["vy"][ok],
                "count": field["count"][ok]})

            profs = [speed_profile(fr, f, vimg, n_bins) for f in fingers]
            ax = None
            for i, p in enumerate(profs):
                ax = plot_profile(p, ax, label=f"finger {i}", xlabel="d (0 tip, 1 base)",
                                  ylabel="speed [l0/t0]")
            ax.legend(fontsize=7)
            save(ax, "speed_profile", _profile_rows(profs))

            orients = [orientation(fr, f) for f in fingers]
            ax = plot_orientation(orients[0]) if len(orients) == 1 else None
            if ax is None:
                allo = Orientation(np.concatenate([o.theta for o in orients]), orients[0].edges,
                                   sum(o.counts for o in orients), np.nan, np.nan,
                                   sum(o.n for o in orients))
                th = np.abs(allo.theta)
                allo.f30 = float(np.mean(th <= 30)) if th.size else float("nan")
                allo.sideways = float(np.mean((th >= 60) & (th <= 120))) if th.size else np.nan
                ax = plot_orientation(allo)
            save(ax, "orientation", _concat([
                {"finger": np.full(o.counts.size, i), "theta_lo": o.edges[:-1],
                 "theta_hi": o.edges[1:], "count": o.counts, "fraction": o.fraction,
                 "f30": np.full(o.counts.size, o.f30)} for i, o in enumerate(orients)]))

            pats = [traction_pattern(fr, f, vimg) for f in fingers]
            allp = _concat(pats)
            ax = plot_traction_pattern(allp)
            ax.set_xlim(ext[0], ext[1])
            ax.set_ylim(ext[2], ext[3])
            save(ax, "traction_pattern", _concat([
                dict(finger=np.full(p["x"].size, i), **p) for i, p in enumerate(pats)]))

            tls = [traction_longitudinal(fr, f, vimg, n_bins) for f in fingers]
            ax = None
            for i, p in enumerate(tls):
                ax = plot_profile(p, ax, label=f"finger {i}", xlabel="d (0 tip, 1 base)",
                                  ylabel="$T_l$ [F0]")
            if len(tls) > 1:
                ax.plot(tls[0].centres, np.nanmean([p.mean for p in tls], axis=0), "b-", lw=2.5,
                        label="mean")
            ax.axhline(0, color="0.5", lw=0.5)
            ax.legend(fontsize=7)
            save(ax, "traction_longitudinal", _profile_rows(tls))

            tts = [traction_transverse(fr, f, vimg, n_bins) for f in fingers]
            ax = None
            for i, (pt, pin) in enumerate(tts):
                ax = plot_profile(pt, ax, label=f"$T_t$ finger {i}",
                                  xlabel="s (-0.5 left, 0.5 right)", ylabel="traction [F0]")
                ax = plot_profile(pin, ax, label=f"$T_{{in}}$ finger {i}", ls="--")
            ax.axhline(0, color="0.5", lw=0.5)
            ax.legend(fontsize=7)
            rows = _profile_rows([pt for pt, _ in tts])
            rows["T_in"] = np.concatenate([pin.mean for _, pin in tts])
            save(ax, "traction_transverse", rows)

        dh = division_histogram(traj)
        dh["front_x"], dh["front_h"] = fa.front.x, fa.front.h
        ax = plot_division_map(dh)
        depth = division_depths(np.c_[dh["x"], dh["y"]], fa.front.col_x, fa.front.col_top)
        save(ax, "divisions", {"t": dh["t"], "x": dh["x"], "y": dh["y"],
                               "depth_below_last_front": depth})

        if not fingers:
            why = no_finger_reason(traj, k, fa, hist)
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
                        f"finger {r['finger']}, t_r + {r['delay']:.0f} t0: f30 = {r['f30']:.2f}"))
                save(axes[0][0], "orientation_ablation", _concat([
                    {"finger": np.full(r["orientation"].counts.size, r["finger"]),
                     "delay": np.full(r["orientation"].counts.size, r["delay"]),
                     "theta_lo": r["orientation"].edges[:-1],
                     "theta_hi": r["orientation"].edges[1:],
                     "count": r["orientation"].counts,
                     "fraction": r["orientation"].fraction} for r in res]))
    return rep
