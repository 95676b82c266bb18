"""Spatial correlation of the cells' velocity fluctuations, and its correlation length.

The velocity of a cell is that of :mod:`.window`: its centre's displacement over the window
(10 t0 by default) divided by the time, as PIV measures it (:func:`velocity_correlation_at` on a
run; :func:`velocity_correlation` on a frame takes the frame's ``cell_velocity`` as it is, the
windowed one for a :func:`~epifinger.analysis.window.windowed_frame`). Cells without a finite
velocity (born inside the window) are left out. With ``dv_i = v_i - <v>`` the fluctuation about
the mean velocity of the cells measured (the sheet's mean motion),

    C(r) = < dv_i . dv_j >_{pairs i != j with |r_i - r_j| in the bin of r} / < |dv|^2 >

so that C(0) = 1 (the first row, r = 0, is the cells themselves); C is dimensionless. The bins
are (k dr, (k + 1) dr] for k = 0, 1, ... up to ``r_max`` [l0], ``r`` their centres
(k + 1/2) dr; distances are between cell centres, by the minimum image across a periodic seam
in x. A bin without a pair has C = nan, and so has every bin when the cells have no
fluctuation (rms below 1e-6 of their rms velocity: a uniform motion, to float rounding).

The correlation length xi_v [l0] is where C first falls below 1/e, by linear interpolation
between that bin and the row before it (the r = 0 row included; bins without pairs skipped);
``nan`` when C stays above 1/e up to ``r_max``.

The pair sums are weighted pair counts of a k-d tree (``scipy.spatial.cKDTree.count_neighbors``
with the fluctuations as weights): no list of pairs is kept (a paper-scale frame of 7600 cells
to r_max = 20 l0 takes about a second).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["VelocityCorrelation", "velocity_correlation", "velocity_correlation_at",
           "correlation_length", "DR_DEFAULT", "R_MAX_DEFAULT"]

DR_DEFAULT = 0.5  # l0
R_MAX_DEFAULT = 20.0  # l0


@dataclass
class VelocityCorrelation:
    """C(r) of one frame: ``r`` [l0] (0 first, then the bin centres), ``C`` (dimensionless),
    ``n_pairs`` (unordered pairs per bin; the cells for r = 0), ``xi`` [l0] (where C first
    falls below 1/e), and what it was measured on: ``n_cells``, ``mean_velocity`` (2,)
    [l0/t0] (subtracted when ``subtract_mean``), ``dr`` and ``r_max`` [l0], ``time`` and
    ``window`` [t0] (None when the frame was given as it is)."""

    r: np.ndarray
    C: np.ndarray
    n_pairs: np.ndarray
    xi: float
    n_cells: int
    mean_velocity: np.ndarray
    dr: float
    r_max: float
    subtract_mean: bool
    time: float
    window: float | None = None

    def to_dataframe(self):
        """``r`` [l0], ``C``, ``n_pairs``: one row per bin (the first r = 0)."""
        import pandas as pd

        return pd.DataFrame({"r": self.r, "C": self.C, "n_pairs": self.n_pairs})


def correlation_length(r, C, level: float = float(np.exp(-1.0))) -> float:
    """The first r [l0] where C falls below ``level`` (1/e), interpolated linearly between that
    row and the one before it; rows with C = nan are skipped; nan when C never falls below."""
    r = np.asarray(r, np.float64)
    C = np.asarray(C, np.float64)
    ok = np.isfinite(C) & np.isfinite(r)
    r, C = r[ok], C[ok]
    below = np.flatnonzero(C < level)
    if below.size == 0:
        return float("nan")
    k = int(below[0])
    if k == 0:
        return float(r[0])
    r0, r1, c0, c1 = r[k - 1], r[k], C[k - 1], C[k]
    return float(r0 + (c0 - level) / (c0 - c1) * (r1 - r0))


def _check(dr: float, r_max: float) -> tuple[float, float]:
    dr, r_max = float(dr), float(r_max)
    if not (np.isfinite(dr) and dr > 0):
        raise ValueError(f"dr = {dr}: must be a bin width in l0 > 0")
    if not (np.isfinite(r_max) and r_max >= dr):
        raise ValueError(f"r_max = {r_max}: must be a distance in l0 >= dr ({dr:g})")
    return dr, r_max


def _tree(pos: np.ndarray, Lx: float, periodic: bool, r_max: float):
    from scipy.spatial import cKDTree

    if not periodic:
        return cKDTree(pos)
    p = pos.copy()
    p[:, 0] = np.mod(p[:, 0], Lx)
    p[p[:, 0] >= Lx, 0] = 0.0
    y0 = p[:, 1].min() if len(p) else 0.0
    p[:, 1] -= y0
    # y is not periodic: a period longer than twice the extent and r_max never wraps a pair
    span = 2.0 * (float(p[:, 1].max()) if len(p) else 0.0) + 2.0 * r_max + 1.0
    return cKDTree(p, boxsize=[Lx, span])


def velocity_correlation(frame, *, dr: float = DR_DEFAULT, r_max: float = R_MAX_DEFAULT,
                         cells=None, subtract_mean: bool = True) -> VelocityCorrelation:
    """C(r) of the velocity fluctuations of ``frame``'s cells, and xi_v (module docstring).

    Parameters
    ----------
    frame : Frame
        Its ``cell_velocity`` is used as it is: give a
        :func:`~epifinger.analysis.window.windowed_frame` for the velocities PIV measures.
    dr, r_max : float
        Bin width and the largest distance [l0] (defaults 0.5 and 20 l0).
    cells : array of int or bool, optional
        The cells measured (rows of the frame, or a bool mask per cell; e.g. a finger's
        ``cells``); default every cell with a finite velocity.
    subtract_mean : bool
        Correlate ``v - <v>`` (default) or ``v`` itself (then a uniform motion gives C = 1).
    """
    dr, r_max = _check(dr, r_max)
    v = np.asarray(frame.cell_velocity, np.float64).reshape(-1, 2)
    keep = np.isfinite(v).all(axis=1)
    if cells is not None:
        m = np.asarray(cells)
        sel = m.astype(bool) if m.dtype == bool else np.isin(np.arange(len(v)), m)
        keep &= sel
    pos = np.asarray(frame.cell_centre, np.float64)[keep]
    v = v[keep]
    n = len(v)
    nb = int(np.ceil(r_max / dr - 1e-9))
    edges = dr * np.arange(nb + 1)
    centres = np.r_[0.0, 0.5 * (edges[:-1] + edges[1:])]
    mean = v.mean(axis=0) if n else np.full(2, np.nan)
    dv = v - mean if subtract_mean else v
    var = float((dv ** 2).sum(axis=1).mean()) if n else float("nan")
    if n and var <= 1e-12 * float((v ** 2).sum(axis=1).mean()):
        var = 0.0  # no fluctuation beyond float rounding (a uniform motion): C is undefined
    C = np.full(nb + 1, np.nan)
    npairs = np.zeros(nb + 1, np.int64)
    npairs[0] = n
    if n and var > 0:
        C[0] = 1.0
    if n >= 2:
        tree = _tree(pos, float(frame.Lx), bool(frame.periodic_x), r_max)
        # ordered pairs (both i, j and j, i, and i, i at d = 0) per bin (edges[k-1], edges[k]]
        cnt = tree.count_neighbors(tree, edges, cumulative=False).astype(np.float64)
        dot = np.zeros(nb + 1)
        for a in (0, 1):
            w = dv[:, a]
            dot += tree.count_neighbors(tree, edges, weights=(w, w), cumulative=False)
        # entry 0 (d <= 0) holds the cells themselves and any two cells at one place: the
        # latter go into the first bin
        cnt[1] += cnt[0] - n
        dot[1] += dot[0] - float((dv ** 2).sum())
        pairs = cnt[1:]
        npairs[1:] = np.round(pairs / 2).astype(np.int64)
        if var > 0:
            with np.errstate(invalid="ignore", divide="ignore"):
                C[1:] = np.where(pairs > 0, dot[1:] / (pairs * var), np.nan)
    return VelocityCorrelation(r=centres, C=C, n_pairs=npairs, xi=correlation_length(centres, C),
                               n_cells=n, mean_velocity=mean, dr=dr, r_max=r_max,
                               subtract_mean=bool(subtract_mean), time=float(frame.time))


def velocity_correlation_at(traj, time: float | None = None, *, window: float | None = None,
                            **kw) -> VelocityCorrelation:
    """C(r) and xi_v of a run at ``time`` (default: the last frame), with the velocities of the
    cells' displacements over ``window`` t0 (default 10 t0; 0: the stored velocities);
    ``**kw`` as :func:`velocity_correlation`."""
    from .window import DEFAULT_WINDOW, windowed_frame

    w = DEFAULT_WINDOW if window is None else float(window)
    k = traj.index_at(time)
    res = velocity_correlation(windowed_frame(traj, k, w), **kw)
    res.window = w
    return res
