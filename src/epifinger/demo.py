"""The quick demo: prepare a small strip, release it, run, and draw what came out."""

from __future__ import annotations

from pathlib import Path

from .io.config import load
from .runner import run

__all__ = ["demo", "snapshot"]


def snapshot(run_dir: str | Path, path: str | Path | None = None, frame: int = -1) -> Path:
    """A PNG of one trajectory frame: elements coloured by cell type, motile fronts marked,
    with a legend and the time as ``t = 60 t0``."""
    import gsd.hoomd
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.lines import Line2D

    from .render.movie import time_label

    run_dir = Path(run_dir)
    path = Path(path) if path else run_dir / "snapshot.png"
    with gsd.hoomd.open(str(run_dir / "trajectory.gsd"), "r") as t:
        fr = t[frame]
    lx, ly = fr.configuration.box[:2]
    x = fr.particles.position[:, 0] + lx / 2
    y = fr.particles.position[:, 1] + ly / 2
    fig, ax = plt.subplots(figsize=(8, 8 * ly / lx))
    type_colours = ("tab:blue", "tab:green", "tab:red")
    colours = np.array(type_colours)[fr.particles.typeid]
    ax.plot(np.c_[x[0::2], x[1::2]].T, np.c_[y[0::2], y[1::2]].T, "-", color="0.6", lw=0.6)
    ax.scatter(x, y, s=4, c=colours)
    fronts = fr.log["particles/front"].astype(bool)
    ax.scatter(x[fronts], y[fronts], s=6, c="k")
    names = list(fr.particles.types) or ["regular", "boundary", "leader"]
    handles = [Line2D([], [], ls="", marker="o", ms=4, color=c, label=f"{n} cell element")
               for n, c in zip(names, type_colours)]
    handles += [Line2D([], [], ls="", marker="o", ms=4, color="k",
                       label="front element of a motile cell"),
                Line2D([], [], color="0.6", lw=0.8, label="cell (its two elements)")]
    ax.legend(handles=handles, loc="upper right", fontsize=7, framealpha=0.9)
    ax.set(xlim=(0, lx), ylim=(0, ly), aspect="equal", xlabel="x [l0]", ylabel="y [l0]",
           title=f"{time_label(float(fr.log['time'][0]))}, {fr.particles.N // 2} cells")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def demo(out: str | Path = "demo_out", force: bool = False, quiet: bool = False) -> int:
    out = Path(out)
    res = run(load("demo"), out, force=force, quiet=quiet)
    if res.exit_reason != "completed":
        return 130
    from .render import write_demo_outputs
    written = [out / "trajectory.gsd", snapshot(out), *write_demo_outputs(out)]
    print("demo outputs:")
    for p in written:
        print(f"  {p}")
    return 0
