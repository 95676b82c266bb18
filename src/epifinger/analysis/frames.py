"""Read a run's trajectory: its frames, their tables, time series and cell tracks.

:class:`Trajectory` is the analysis layer's view of ``OUT/trajectory.gsd`` (docs/OUTPUT.md); it
never imports the engine. Each frame is a :class:`~epifinger.analysis.frame.Frame` in simulation
coordinates (the bottom wall at ``y = 0``; :mod:`.frame`, which this module re-exports). Its
methods ``to_dataframe``, ``series``, ``follow`` and ``lineage`` are those of
:mod:`.series` and ``msd`` that of :mod:`.msd`: this module sits above the analyses it offers
(the velocity correlations of a run, which need :mod:`.window` above this module, are
:func:`epifinger.analysis.velcorr.velocity_correlation_at`).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from .frame import (
    TYPE_BOUNDARY,
    TYPE_LEADER,
    TYPE_NAMES,
    TYPE_REGULAR,
    Frame,
    _file_frame_divisions,
    _frame_from_snapshot,
    frame_from_arrays,
    write_trajectory,
)
from .series import _frame_indices, follow_cell, front_series, lineage_table, trajectory_dataframe

__all__ = [
    "Frame",
    "Trajectory",
    "TYPE_REGULAR",
    "TYPE_BOUNDARY",
    "TYPE_LEADER",
    "TYPE_NAMES",
    "open_trajectory",
    "read_frame",
    "write_trajectory",
    "frame_from_arrays",
]


class Trajectory:
    """A read-only view of ``trajectory.gsd`` returning :class:`Frame` objects.

    Use as a context manager or call :meth:`close`. ``times`` holds ``log/time`` of every frame.

    ``interval`` [t0]: a view of the frames at multiples of ``interval`` only (None: all). A run
    with a frame every t0 seen with ``interval = 5`` is, frame for frame, the same run written
    every 5 t0 (the output does not act on the dynamics), so a measure that depends on the
    frame cadence (the window's traction, the leaders' history) gives that run's numbers. The
    indices of the view count its own frames; :attr:`file_frames` maps them to the file's.
    """

    def __init__(self, path: str | os.PathLike, *, interval: float | None = None):
        import gsd.hoomd

        self.path = Path(path)
        self._f = gsd.hoomd.open(str(self.path), "r")
        self._times: np.ndarray | None = None
        self.file_frames: np.ndarray | None = None  # None: every frame of the file
        if interval is not None:
            iv = float(interval)
            if not (math.isfinite(iv) and iv > 0):
                self._f.close()
                raise ValueError(f"interval = {interval}: must be a number of t0 > 0")
            t = self._file_times()
            q = t / iv
            self.file_frames = np.flatnonzero(np.abs(q - np.round(q)) <= 1e-6 * np.maximum(1.0, q))
            self._times = t[self.file_frames]

    def __len__(self) -> int:
        return len(self._f) if self.file_frames is None else len(self.file_frames)

    def __getitem__(self, i: int) -> Frame:
        n = len(self)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError(f"frame {i} out of range (trajectory has {n} frames)")
        k = i if self.file_frames is None else int(self.file_frames[i])
        fr = _frame_from_snapshot(self._f[k])
        if self.file_frames is not None and i > 0 and int(self.file_frames[i - 1]) + 1 < k:
            # a view's frame lists every division since the view's previous frame, not only
            # those since the file's previous frame
            lo = int(self.file_frames[i - 1]) + 1
            parts = [_file_frame_divisions(self._f.file, j) for j in range(lo, k)]
            parts.append((fr.divisions, fr.division_mother, fr.division_daughter))
            fr.divisions = np.concatenate([d for d, _, _ in parts]).reshape(-1, 2)
            fr.division_mother = np.concatenate([m for _, m, _ in parts])
            fr.division_daughter = np.concatenate([d for _, _, d in parts])
        return fr

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]

    def _file_times(self) -> np.ndarray:
        """(F,) ``log/time`` of every frame of the file, read without the particle data."""
        import gsd.fl

        with gsd.fl.open(str(self.path), "r") as f:
            nf = f.nframes
            t = np.empty(nf)
            for k in range(nf):
                if f.chunk_exists(k, "log/time"):
                    t[k] = float(np.asarray(f.read_chunk(k, "log/time")).reshape(-1)[0])
                elif f.chunk_exists(0, "log/time"):
                    t[k] = float(np.asarray(f.read_chunk(0, "log/time")).reshape(-1)[0])
                else:
                    t[k] = float(k)
        return t

    @property
    def times(self) -> np.ndarray:
        """(F,) ``log/time`` of every frame (of the view), read without the particle data."""
        if self._times is None:  # (a view has its times from the start)
            self._times = self._file_times()
        return self._times

    def index_at(self, time: float | None, tol: float | None = None) -> int:
        """Index of the frame nearest to ``time`` (the last frame when None).

        Raises ``ValueError`` when ``time`` lies outside the run by more than ``tol`` (default: half
        the median output interval, or 0.5 t0 for a single frame).
        """
        t = self.times
        if len(t) == 0:
            raise ValueError(f"{self.path} holds no frames")
        if time is None:
            return len(t) - 1
        if tol is None:
            tol = 0.5 * float(np.median(np.diff(t))) if len(t) > 1 else 0.5
        if not (t.min() - tol <= time <= t.max() + tol) or not math.isfinite(time):
            raise ValueError(f"time {time:g} is outside the run (t = {t.min():g} .. {t.max():g})")
        return int(np.argmin(np.abs(t - time)))

    def at(self, time: float | None) -> Frame:
        """The frame nearest to ``time`` [t0 since release] (the last when None)."""
        return self[self.index_at(time)]

    def to_dataframe(self, per: str = "cell", *, every: int = 1, frames=None):
        """The frames stacked in one DataFrame: one row per cell and frame by default.

        Parameters
        ----------
        per : {"cell", "element"}
            Rows per cell (the default, unlike :meth:`Frame.to_dataframe
            <epifinger.analysis.frame.Frame.to_dataframe>`, whose default is per element) or
            per element.
        every : int
            Use every ``every``-th frame (ignored when ``frames`` is given).
        frames : iterable of int, optional
            Frame indices to use.

        Returns
        -------
        pandas.DataFrame
            The columns of :meth:`Frame.to_dataframe` (``tag``, ``parent``, ...) with a
            ``frame`` column in front (:func:`epifinger.analysis.series.trajectory_dataframe`).
        """
        return trajectory_dataframe(self, per, every=every, frames=frames)

    def series(self, *, every: int = 1, frames=None, **front_kw):
        """Time series of the front and fingers: one row per frame.

        Parameters
        ----------
        every : int
            Use every ``every``-th frame (ignored when ``frames`` is given).
        frames : iterable of int, optional
            Frame indices to use.
        **front_kw
            Passed to :func:`epifinger.analysis.front.analyze_front`.

        Returns
        -------
        pandas.DataFrame
            Indexed by ``frame``: ``time``, ``step``, ``n_cells``, ``leaders``,
            ``sheet_cells``, ``baseline``, ``front_std``, ``n_fingers``, ``finger_length``,
            ``finger_width``, ``detached_cells``, ``detached_small``, ``detached_clusters``,
            ``clusters_with_leader``, ``protrusions_per_100``
            (:func:`epifinger.analysis.series.front_series`).
        """
        return front_series(self, every=every, frames=frames, **front_kw)

    def follow(self, tag: int, per: str = "cell", *, every: int = 1, frames=None,
               lineage: bool = False):
        """One cell, found by its tag, through the frames (and through its divisions).

        Parameters
        ----------
        tag : int
            The cell's tag (``Frame.cell_tag``, the ``tag`` column of the tables).
        per : {"cell", "element"}
            One row per frame, or one per element and frame.
        every : int
            Use every ``every``-th frame (ignored when ``frames`` is given).
        frames : iterable of int, optional
            Frame indices to use.
        lineage : bool
            Also the cell's line: its ancestors' track before it was born and the tracks of
            all its descendants, with a ``generation`` column (-1 its mother, 0 the cell, 1
            its daughters, ...).

        Returns
        -------
        pandas.DataFrame
            The rows in every frame where they exist, with ``frame``, ``born``, ``divided``
            and ``daughters`` columns (:func:`epifinger.analysis.series.follow_cell`). The tag
            stays with the daughter holding the mother's first element, so the centre jumps
            by about half the mother's length on a ``divided`` row: leave those rows out of
            displacements.

        Raises
        ------
        KeyError
            No cell has this tag.
        """
        return follow_cell(self, tag, per, every=every, frames=frames, lineage=lineage)

    def lineage(self):
        """Every cell of the trajectory with its mother: the family tree as a table.

        Returns
        -------
        pandas.DataFrame
            One row per tag: ``tag``, ``parent``, ``first_frame``, ``first_time``, ``born``,
            ``daughters`` (their tags), ``n_daughters``
            (:func:`epifinger.analysis.series.lineage_table`).
        """
        return lineage_table(self)

    def msd(self, cells=None, *, subtract_mean: bool | str = False,
            max_lag: float | None = None, every: int = 1, frames=None):
        """Mean squared displacement of the cell centres against the lag, over all origins.

        Parameters
        ----------
        cells : iterable of int, or callable, optional
            The cells measured: their tags, or a function of a frame giving a bool mask of its
            cells, evaluated at each origin (default: every cell).
        subtract_mean : bool or "selected"
            Subtract the sheet's mean displacement over each pair of frames (True: of every
            cell in both; ``"selected"``: of the selected cells). Default: no.
        max_lag : float, optional
            The longest lag [t0].
        every : int
            Use every ``every``-th frame (ignored when ``frames`` is given).
        frames : iterable of int, optional
            Frame indices to use, in time order.

        Returns
        -------
        pandas.DataFrame
            ``lag`` [t0], ``msd`` [l0^2], ``alpha`` (d log MSD / d log lag), ``n_pairs``
            (cell, origin pairs), ``n_origins``
            (:func:`epifinger.analysis.msd.mean_squared_displacement`).
        """
        from .msd import mean_squared_displacement

        idx = _frame_indices(self, every, frames)
        return mean_squared_displacement((self[k] for k in idx), cells,
                                         subtract_mean=subtract_mean, max_lag=max_lag)

    def height_spectrum(self, *, every: int = 1, frames=None, **front_kw):
        """The front's height spectrum <|h_q|^2> frame by frame (for a leaderless front).

        Parameters
        ----------
        every : int
            Use every ``every``-th frame (ignored when ``frames`` is given).
        frames : iterable of int, optional
            Frame indices to use.
        **front_kw
            Passed to :func:`epifinger.analysis.front.sheet_front`.

        Returns
        -------
        pandas.DataFrame
            One row per frame and mode: ``time`` [t0], ``n`` (mode number), ``q`` [1/l0],
            ``power`` [l0^2] (the modes' powers of a frame sum to the variance of its h(x);
            :func:`epifinger.analysis.spectrum.front_spectrum`). A frame without a front gives
            no rows.
        """
        import pandas as pd

        from .spectrum import front_spectrum

        rows = []
        for k in _frame_indices(self, every, frames):
            fr = self[k]
            try:
                rows += front_spectrum(fr, **front_kw).as_rows(fr.time)
            except ValueError:  # no front in this frame
                continue
        return pd.DataFrame(rows, columns=["time", "n", "q", "power"])

    def close(self) -> None:
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def find_trajectory(path: str | os.PathLike) -> Path:
    """``path`` itself if it is a GSD file, else ``path/trajectory.gsd``; clear errors otherwise."""
    p = Path(path)
    if p.is_file():
        return p
    if not p.exists():
        raise FileNotFoundError(f"no such folder: {p}")
    t = p / "trajectory.gsd"
    if not t.is_file():
        raise FileNotFoundError(f"no trajectory in {p} (expected {t})")
    return t


def open_trajectory(path: str | os.PathLike, *, interval: float | None = None) -> Trajectory:
    """Open a run folder (``OUT``) or a ``.gsd`` file (``interval``: its frames at multiples
    of ``interval`` t0 only, :class:`Trajectory`)."""
    return Trajectory(find_trajectory(path), interval=interval)


def read_frame(path: str | os.PathLike, time: float | None = None) -> Frame:
    """Read the frame nearest to ``time`` (default: the last) of a run folder or GSD file."""
    with open_trajectory(path) as traj:
        return traj.at(time)
