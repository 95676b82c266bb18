"""Coarse velocity and traction fields on a grid, as PIV and traction microscopy report them.

The particle velocities and tractions of one frame are binned onto square boxes of side ``grid``
[l0] over the box: the **velocity** of a box is the mean velocity of the elements in it (with
:func:`epifinger.analysis.window.windowed_frame`, the displacement of their cells over the
window, as PIV measures it), the **traction** of a box is the traction force of its elements per
unit area, ``sum(T) / grid^2`` [F0/l0^2] (a traction stress, as traction force microscopy gives
it; T = xi v - m is the force the cell exerts on the substrate's friction, docs/MODEL.md), time
averaged over the same window.  Boxes without elements are ``nan`` (and ``count`` 0).

The **cell shape** on the same boxes (:func:`epifinger.analysis.shape.shape_grid`): each cell
counts in the box holding its centre; ``length`` is the mean cell length [l0], ``S`` the nematic
order parameter ``|<exp(2 i theta)>|`` of the cells' orientations theta (dimensionless) and
``director`` their mean axis ``arg(<exp(2 i theta)>) / 2`` in (-pi/2, pi/2] [rad]; ``cells``
counts them (boxes without a cell: ``nan``, ``cells`` 0).

:func:`coarse_fields` computes them; :meth:`Fields.to_dataset` gives an ``xarray.Dataset`` with
units on every variable, :meth:`Fields.write` a NetCDF and a CSV file
(``epifinger fields RUN``).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .frames import Frame
from .shape import shape_grid

__all__ = ["Fields", "coarse_fields", "UNITS"]

UNITS = {
    "x": "l0", "y": "l0", "vx": "l0/t0", "vy": "l0/t0", "speed": "l0/t0",
    "Tx": "F0/l0^2", "Ty": "F0/l0^2", "traction": "F0/l0^2", "count": "1",
    "length": "l0", "S": "1", "director": "rad", "cells": "1",
    "sxx": "F0/l0", "sxy": "F0/l0", "syy": "F0/l0", "s_mean": "F0/l0", "s1": "F0/l0",
    "s2": "F0/l0", "s_angle": "rad",
}
_LONG = {
    "x": "box centre, x", "y": "box centre, y",
    "vx": "velocity, x (mean over the box's elements)",
    "vy": "velocity, y (mean over the box's elements)",
    "speed": "|velocity| of the box's mean velocity",
    "Tx": "traction stress, x (sum of T = xi v - m per box area)",
    "Ty": "traction stress, y (sum of T = xi v - m per box area)",
    "traction": "|traction stress|",
    "count": "elements in the box (with a velocity)",
    "length": "mean cell length (distance of its two elements) of the cells centred in the box",
    "S": "nematic order parameter |<exp(2i theta)>| of the cells centred in the box",
    "director": "mean cell axis arg(<exp(2i theta)>)/2 in (-pi/2, pi/2], from +x",
    "cells": "cells whose centre is in the box",
    "sxx": "intercellular stress, xx (pair virials split over the boxes by length, per box "
           "area; tension positive)",
    "sxy": "intercellular stress, xy (pair virials split over the boxes by length, per box "
           "area; tension positive)",
    "syy": "intercellular stress, yy (pair virials split over the boxes by length, per box "
           "area; tension positive)",
    "s_mean": "mean normal stress (sxx + syy)/2 (tension positive)",
    "s1": "larger principal stress",
    "s2": "smaller principal stress",
    "s_angle": "axis of the larger principal stress s1, from +x, in (-pi/2, pi/2]",
}
_INTEGER = ("count", "cells")


@dataclass
class Fields:
    """Fields of one frame on a grid; 2-D arrays are (ny, nx), ``nan`` in empty boxes."""

    time: float
    grid: float
    window: float
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    Tx: np.ndarray
    Ty: np.ndarray
    count: np.ndarray
    length: np.ndarray | None = None
    S: np.ndarray | None = None
    director: np.ndarray | None = None
    cells: np.ndarray | None = None
    sxx: np.ndarray | None = None
    sxy: np.ndarray | None = None
    syy: np.ndarray | None = None
    kernel: str = "box"
    width: float | None = None

    @property
    def speed(self) -> np.ndarray:
        return np.hypot(self.vx, self.vy)

    @property
    def traction(self) -> np.ndarray:
        return np.hypot(self.Tx, self.Ty)

    def principal(self):
        """``(s_mean, s1, s2, s_angle)`` of the stress (:func:`.stress.principal_stress`)."""
        from .stress import principal_stress

        return principal_stress(self.sxx, self.sxy, self.syy)

    def variables(self) -> dict[str, np.ndarray]:
        out = {"vx": self.vx, "vy": self.vy, "speed": self.speed, "Tx": self.Tx, "Ty": self.Ty,
               "traction": self.traction, "count": self.count}
        for k in ("length", "S", "director", "cells"):  # the cell shape (None: not measured)
            if getattr(self, k) is not None:
                out[k] = getattr(self, k)
        if self.sxx is not None:  # the intercellular stress (None: not measured)
            out.update(sxx=self.sxx, sxy=self.sxy, syy=self.syy)
            out.update(zip(("s_mean", "s1", "s2", "s_angle"), self.principal()))
        return out

    def to_dataset(self):
        """An ``xarray.Dataset`` with dimensions (y, x), units and descriptions as attributes."""
        import xarray as xr

        data = {}
        for k, v in self.variables().items():
            arr = v.astype(np.int32) if k in _INTEGER else v  # NetCDF3 (scipy) has no int64
            data[k] = (("y", "x"), arr, {"units": UNITS[k], "long_name": _LONG[k]})
        ds = xr.Dataset(
            data,
            coords={"x": ("x", self.x, {"units": "l0", "long_name": _LONG["x"]}),
                    "y": ("y", self.y, {"units": "l0", "long_name": _LONG["y"]})},
            attrs={"time": self.time, "time_units": "t0 since the release",
                   "grid": self.grid, "grid_units": "l0", "window": self.window,
                   "window_units": "t0 (0: the frame's instantaneous velocity and traction)",
                   "kernel": self.kernel,
                   "kernel_width": float("nan") if self.width is None else self.width,
                   "kernel_width_units": "l0 (the Gaussian's standard deviation; nan: boxes)",
                   "source": "epifinger fields"})
        return ds

    def write(self, stem: str | Path) -> list[Path]:
        """``STEM.nc`` (NetCDF, xarray) and ``STEM.csv`` (one row per non-empty box: holding
        an element with a velocity or a cell's centre); the suffixes are added to the whole
        name (``fields_t60.5`` gives ``fields_t60.5.nc``)."""
        stem = Path(stem)
        stem.parent.mkdir(parents=True, exist_ok=True)
        nc = stem.with_name(stem.name + ".nc")
        self.to_dataset().to_netcdf(nc)
        out = stem.with_name(stem.name + ".csv")
        names = ["x", "y", *self.variables()]
        X, Y = np.meshgrid(self.x, self.y)
        cols = [X, Y, *self.variables().values()]
        keep = self.count > 0
        if self.cells is not None:
            keep = keep | (self.cells > 0)
        with open(out, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow([f"{n} [{UNITS[n]}]" for n in names])
            for row in zip(*(c[keep] for c in cols)):
                w.writerow([int(v) if n in _INTEGER else f"{v:.6g}" for n, v in zip(names, row)])
        return [nc, out]


def coarse_fields(frame: Frame, grid: float = 2.0, *, window: float = 0.0,
                  extent: tuple[float, float, float, float] | None = None,
                  forces=None, stress_frames=None, kernel: str = "box",
                  width: float | None = None) -> Fields:
    """The velocity, traction and cell-shape fields of ``frame`` on boxes of side ``grid`` [l0].

    Parameters
    ----------
    frame : Frame
        Usually a :func:`~epifinger.analysis.window.windowed_frame`; elements whose velocity is
        not finite (cells born inside the window) are left out of the velocity and traction
        (not of the cell shape, which reads positions only).
    grid : float
        Box side [l0], > 0.
    window : float
        Recorded in the result (the window the frame's fields were averaged over) [t0].
    extent : (x0, x1, y0, y1), optional
        Region [l0]; default the whole box.
    forces : ForceModel, optional
        The run's force parameters (:class:`~epifinger.analysis.stress.ForceModel`): with them
        the intercellular stress ``sxx, sxy, syy`` [F0/l0] of ``frame`` is added
        (:func:`~epifinger.analysis.stress.stress_grid`; ``nan`` in boxes that hold no element
        and that no pair crosses).
    stress_frames : list of Frame, optional
        With ``forces``: the stress is the mean over these frames' stresses (the frames of the
        window, like the traction) instead of that of ``frame`` alone.
    kernel : "box" or "gaussian"
        The coarse-graining of the traction and the stress (the velocity, count and cell shape
        are box values either way).  "box": sums per box area, the stress split over the boxes
        by length.  "gaussian": the smooth fields at the box centres with the normalised
        Gaussian of standard deviation ``width`` [l0] (default 3),
        ``Tx, Ty = sum_i T_i phi(X - x_i)`` and the stress of
        :func:`~epifinger.analysis.stress.stress_kernel`, whose divergence is the smoothed
        pair-force density exactly (docs/ANALYSIS.md); the same boxes are ``nan``.
    """
    grid = float(grid)
    if not np.isfinite(grid) or grid <= 0:
        raise ValueError(f"grid = {grid}: must be a box side in l0 > 0")
    if kernel not in ("box", "gaussian"):
        raise ValueError(f"kernel = {kernel!r}: 'box' or 'gaussian'")
    if kernel == "gaussian":
        width = 3.0 if width is None else float(width)
        if not (np.isfinite(width) and width > 0):
            raise ValueError(f"width = {width}: the Gaussian's standard deviation in l0, > 0")
    else:
        width = None
    x0, x1, y0, y1 = extent if extent is not None else (0.0, frame.Lx, 0.0, frame.Ly)
    nx = max(1, int(np.ceil((x1 - x0) / grid - 1e-9)))
    ny = max(1, int(np.ceil((y1 - y0) / grid - 1e-9)))
    p, v, T = frame.pos, frame.vel, frame.traction
    i = np.floor((p[:, 0] - x0) / grid).astype(np.int64)
    j = np.floor((p[:, 1] - y0) / grid).astype(np.int64)
    ok = (i >= 0) & (i < nx) & (j >= 0) & (j < ny) & np.isfinite(v).all(axis=1) \
        & np.isfinite(T).all(axis=1)
    k = j[ok] * nx + i[ok]

    def total(w):
        return np.bincount(k, weights=w[ok], minlength=nx * ny).reshape(ny, nx)

    cnt = np.bincount(k, minlength=nx * ny).reshape(ny, nx).astype(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        empty = np.where(cnt > 0, 1.0, np.nan)
        vx = total(v[:, 0]) / cnt
        vy = total(v[:, 1]) / cnt
        Tx = total(T[:, 0]) / grid**2 * empty
        Ty = total(T[:, 1]) / grid**2 * empty
    if kernel == "gaussian":
        from .stress import points_kernel

        keep = np.isfinite(v).all(axis=1) & np.isfinite(T).all(axis=1)
        Tx, Ty = points_kernel(frame, p[keep], T[keep], x0, y0, grid, nx, ny, width) * empty
    shape = shape_grid(frame, x0, y0, grid, nx, ny)
    if forces is not None:
        from .stress import stress_grid, stress_kernel

        acc = np.zeros((3, ny, nx))
        cover = np.zeros((ny, nx))
        frames = [frame] if not stress_frames else list(stress_frames)
        for fr in frames:
            *s, cov = stress_grid(fr, forces, x0, y0, grid, nx, ny)
            if kernel == "gaussian":
                s = stress_kernel(fr, forces, x0, y0, grid, nx, ny, width)
            acc += np.array(s)
            cover += cov
        acc /= len(frames)
        gone = (cnt == 0) & (cover == 0)
        acc[:, gone] = np.nan
        shape.update(sxx=acc[0], sxy=acc[1], syy=acc[2])
    return Fields(time=float(frame.time), grid=grid, window=float(window),
                  x=x0 + (np.arange(nx) + 0.5) * grid, y=y0 + (np.arange(ny) + 0.5) * grid,
                  vx=vx, vy=vy, Tx=Tx, Ty=Ty, count=cnt, kernel=kernel, width=width, **shape)
