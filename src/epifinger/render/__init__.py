"""Figures and movies of a run (reads trajectories only; matplotlib with the Agg backend)."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["make_figures", "render_movie", "write_demo_outputs"]


def __getattr__(name):
    if name == "make_figures":
        from .figures import make_figures

        return make_figures
    if name == "render_movie":
        from .movie import render_movie

        return render_movie
    raise AttributeError(name)


def write_demo_outputs(out_dir: str | os.PathLike, *, fps: int = 15, every: int = 3
                       ) -> list[Path]:
    """The movie (``OUT/movie_type.mp4``, every ``every``-th frame) and the figures
    (``OUT/figures/``) of a run folder.

    Called at the end of ``make demo`` (every third frame: the demo's 6 t0 per movie frame
    keep ``make demo`` within its 3 minutes). Returns the paths written.
    """
    from .figures import make_figures
    from .movie import render_movie

    paths = [render_movie(out_dir, color="type", fps=fps, cable=True, progress=False,
                          every=every)]
    paths += make_figures(out_dir)
    return paths
