"""The quick demo: prepare a small strip, release it, run, and draw what came out."""

from __future__ import annotations

from pathlib import Path

from .io.config import load
from .runner import run

__all__ = ["demo", "snapshot"]


def snapshot(run_dir: str | Path, path: str | Path | None = None, frame: int = -1) -> Path:
    """A PNG of one trajectory frame: elements coloured by cell type, motile fronts ringed,
    the leaders on top, cropped to the tissue, with a legend under it and the time as
    ``t = 60 t0`` (:func:`epifinger.render.figures.plot_snapshot`)."""
    from .analysis.frames import open_trajectory
    from .render.figures import plot_snapshot  # (first: it selects the Agg backend)

    import matplotlib.pyplot as plt  # noqa: I001

    run_dir = Path(run_dir)
    path = Path(path) if path else run_dir / "snapshot.png"
    with open_trajectory(run_dir / "trajectory.gsd") as t:
        fr = t[frame]
    ax = plot_snapshot(fr)  # sized for the tissue's window, the legend under it
    ax.figure.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(ax.figure)
    return path


def demo(out: str | Path = "demo_out", force: bool = False, quiet: bool = False,
         threads: int | None = None) -> int:
    """Prepare, release and run the ``demo`` preset in ``out``, then draw its pictures.

    Parameters
    ----------
    out : str or path
        The run folder to create (``epifinger demo -o``).
    force : bool
        Overwrite ``out`` if it exists.
    quiet : bool
        No progress bar.
    threads : int, optional
        Threads of the compiled step (default ``NUMBA_NUM_THREADS``); the result does not
        depend on it.  Checked before ``out`` is created.

    Returns
    -------
    int
        The exit code: 0 done, 130 interrupted (the run checkpointed; ``epifinger resume``).
    """
    out = Path(out)
    res = run(load("demo"), out, force=force, quiet=quiet, threads=threads)
    if res.exit_reason != "completed":
        import shlex
        import sys
        print(f"{out}: {res.exit_reason} after {res.steps} steps; `epifinger resume "
              f"{shlex.quote(str(out))}` goes on (then `epifinger figures` and `epifinger "
              "movie` draw it)", file=sys.stderr)
        return 130
    from .render import write_demo_outputs
    written = [out / "trajectory.gsd", snapshot(out), *write_demo_outputs(out)]
    print("demo outputs:")
    for p in written:
        print(f"  {p}")
    return 0
