"""Profiles of a finger: speed vs d, orientation, traction T_l(d) and T_t(s), fields, divisions.

Coordinates of an element in a finger (docs/CLAIMS.md):

- ``d`` in [0, 1], from the tip (0) to the base (1), along the axis e_f:
  ``d = 1 - (x - base) . e_f / |tip - base|`` (clipped).
- ``s`` in [-0.5, 0.5], transverse: the element's offset from the middle of the finger's chord at
  its height (the horizontal run of the finger mask holding it), divided by that chord's length.
  The local chord is used rather than the single W_f so that the edges sit at |s| = 0.5 from the
  tapered tip to the base (the paper: "-0.5 is the left boundary, 0.5 the right boundary").

Signs: ``T_l = -T . e_f`` (positive toward the base), ``T_t = T . e_t`` with e_t the finger's
transverse unit vector (+x for a vertical finger), ``T_in = -sign(s) T . e_t`` (positive inward).
Orientation: ``theta`` = signed angle from e_f to the velocity, in degrees (-180, 180]; elements
with zero velocity are left out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .frames import Frame
from .front import Finger
from .voronoi import VoronoiImage

__all__ = [
    "Profile",
    "Orientation",
    "finger_coordinates",
    "binned_profile",
    "speed_profile",
    "orientation",
    "traction_longitudinal",
    "traction_transverse",
    "traction_pattern",
    "velocity_field",
    "division_depths",
]


@dataclass
class Profile:
    """A binned profile: ``centres``, ``mean``, ``count``, ``sem`` per bin (nan where empty)."""

    centres: np.ndarray
    mean: np.ndarray
    count: np.ndarray
    sem: np.ndarray
    edges: np.ndarray
    name: str = ""
    coord: str = ""

    def as_table(self) -> dict:
        return {self.coord or "x": self.centres, self.name or "value": self.mean,
                "count": self.count, "sem": self.sem}


def binned_profile(coord, values, n_bins: int, lo: float, hi: float, name="", cname="") -> Profile:
    """Mean of ``values`` in ``n_bins`` equal bins of ``coord`` over [lo, hi] (ends included)."""
    coord = np.asarray(coord, np.float64)
    values = np.asarray(values, np.float64)
    edges = np.linspace(lo, hi, n_bins + 1)
    b = np.clip(np.searchsorted(edges, coord, side="right") - 1, 0, n_bins - 1)
    ok = (coord >= lo) & (coord <= hi) & np.isfinite(values)
    b, v = b[ok], values[ok]
    cnt = np.bincount(b, minlength=n_bins).astype(float)
    s = np.bincount(b, weights=v, minlength=n_bins)
    s2 = np.bincount(b, weights=v * v, minlength=n_bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(cnt > 0, s / cnt, np.nan)
        var = np.where(cnt > 1, (s2 - cnt * mean**2) / np.maximum(cnt - 1, 1), np.nan)
        sem = np.sqrt(np.maximum(var, 0.0) / cnt)
    return Profile(0.5 * (edges[1:] + edges[:-1]), mean, cnt, sem, edges, name, cname)


def finger_coordinates(frame: Frame, finger: Finger, vimg: VoronoiImage) -> dict:
    """d, s and the local frame for the finger's elements.

    Returns a dict with ``elements`` (indices), ``d``, ``s``, ``along`` (distance from the base
    along e_f [l0]) and ``across`` (offset from the local chord middle [l0]).
    """
    el = finger.elements
    x = frame.pos[el]
    span = float(np.hypot(*(finger.tip - finger.base)))
    along = (x - finger.base) @ finger.axis
    d = np.clip(1.0 - along / span, 0.0, 1.0) if span > 0 else np.zeros(len(el))
    if finger._runs is None:
        lab, left, right = _runs(finger.mask)
        finger._runs = (lab, left, right)
    lab, left, right = finger._runs
    r, c = vimg.pixel_of(x)
    run = lab[r, c]
    s = np.zeros(len(el))
    across = np.zeros(len(el))
    ok = run > 0
    xl = left[run[ok] - 1] * vimg.dx
    xr = (right[run[ok] - 1] + 1) * vimg.dx
    across[ok] = x[ok, 0] - 0.5 * (xl + xr)
    s[ok] = np.clip(across[ok] / (xr - xl), -0.5, 0.5)
    return {"elements": el, "d": d, "s": s, "along": along, "across": across}


def _runs(mask):
    lab, n = ndimage.label(mask, structure=np.array([[0, 0, 0], [1, 1, 1], [0, 0, 0]]))
    sl = ndimage.find_objects(lab)
    left = np.array([q[1].start for q in sl], np.int64)
    right = np.array([q[1].stop - 1 for q in sl], np.int64)
    return lab, left, right


def speed_profile(frame: Frame, finger: Finger, vimg: VoronoiImage, n_bins: int = 10) -> Profile:
    """Mean element speed |v| [l0/t0] against d (Fig 2D)."""
    fc = finger_coordinates(frame, finger, vimg)
    v = np.hypot(*frame.vel[fc["elements"]].T)
    return binned_profile(fc["d"], v, n_bins, 0.0, 1.0, "speed", "d")


@dataclass
class Orientation:
    """Velocity orientation statistics against the finger axis.

    ``theta`` (deg, signed, one per element with nonzero velocity), ``counts`` per bin of
    ``edges`` (deg), ``f30`` fraction with |theta| <= 30, ``sideways`` fraction with
    60 <= |theta| <= 120, ``n`` elements counted.
    """

    theta: np.ndarray
    edges: np.ndarray
    counts: np.ndarray
    f30: float
    sideways: float
    n: int

    @property
    def fraction(self) -> np.ndarray:
        return self.counts / max(self.n, 1)


def orientation_of(vel: np.ndarray, axis: np.ndarray, bin_deg: float = 15.0) -> Orientation:
    """Orientation statistics of velocities ``vel`` (K, 2) against unit vector ``axis``."""
    vel = np.asarray(vel, np.float64).reshape(-1, 2)
    sp = np.hypot(vel[:, 0], vel[:, 1])
    vel = vel[sp > 0]
    ax = np.asarray(axis, np.float64)
    cross = ax[0] * vel[:, 1] - ax[1] * vel[:, 0]
    dot = vel @ ax
    theta = np.degrees(np.arctan2(cross, dot))
    edges = np.arange(-180.0, 180.0 + 1e-9, bin_deg)
    counts = np.histogram(theta, bins=edges)[0]
    a = np.abs(theta)
    n = theta.size
    f30 = float(np.mean(a <= 30.0)) if n else float("nan")
    side = float(np.mean((a >= 60.0) & (a <= 120.0))) if n else float("nan")
    return Orientation(theta, edges, counts, f30, side, n)


def orientation(frame: Frame, finger: Finger, bin_deg: float = 15.0, elements=None) -> Orientation:
    """Velocity orientation of the finger's elements (or ``elements``) against e_f (Figs 2F, 4)."""
    el = finger.elements if elements is None else np.asarray(elements)
    return orientation_of(frame.vel[el], finger.axis, bin_deg)


def traction_longitudinal(
    frame: Frame, finger: Finger, vimg: VoronoiImage, n_bins: int = 10
) -> Profile:
    """T_l = -T . e_f [F0] against d (Fig 3B, Fig 5A); positive toward the base."""
    fc = finger_coordinates(frame, finger, vimg)
    tl = -(frame.traction[fc["elements"]] @ finger.axis)
    return binned_profile(fc["d"], tl, n_bins, 0.0, 1.0, "T_l", "d")


def traction_transverse(
    frame: Frame, finger: Finger, vimg: VoronoiImage, n_bins: int = 10
) -> tuple[Profile, Profile]:
    """(T_t(s), T_in(s)) [F0] (Fig 3C, Fig 5B): T_t = T . e_t, T_in = -sign(s) T . e_t."""
    fc = finger_coordinates(frame, finger, vimg)
    tt = frame.traction[fc["elements"]] @ finger.normal
    tin = -np.sign(fc["s"]) * tt
    return (
        binned_profile(fc["s"], tt, n_bins, -0.5, 0.5, "T_t", "s"),
        binned_profile(fc["s"], tin, n_bins, -0.5, 0.5, "T_in", "s"),
    )


def traction_pattern(frame: Frame, finger: Finger, vimg: VoronoiImage) -> dict:
    """Per-element traction in the finger (Fig 3A): positions, T, T_l, T_t, d, s."""
    fc = finger_coordinates(frame, finger, vimg)
    el = fc["elements"]
    T = frame.traction[el]
    return {
        "x": frame.pos[el, 0],
        "y": frame.pos[el, 1],
        "Tx": T[:, 0],
        "Ty": T[:, 1],
        "T_l": -(T @ finger.axis),
        "T_t": T @ finger.normal,
        "d": fc["d"],
        "s": fc["s"],
    }


def velocity_field(
    frame: Frame,
    bin_size: float = 1.0,
    elements: np.ndarray | None = None,
    extent: tuple[float, float, float, float] | None = None,
) -> dict:
    """Mean element velocity on a square grid (Fig 2C).

    Returns ``x``, ``y`` (bin centres, 1-D), ``vx``, ``vy`` (ny, nx; nan in empty bins), ``count``.
    ``extent`` = (x0, x1, y0, y1) [l0], default the box.
    """
    el = np.arange(frame.n_elements) if elements is None else np.asarray(elements)
    x0, x1, y0, y1 = extent if extent is not None else (0.0, frame.Lx, 0.0, frame.Ly)
    nx = max(1, int(np.ceil((x1 - x0) / bin_size)))
    ny = max(1, int(np.ceil((y1 - y0) / bin_size)))
    p = frame.pos[el]
    v = frame.vel[el]
    i = np.floor((p[:, 0] - x0) / bin_size).astype(np.int64)
    j = np.floor((p[:, 1] - y0) / bin_size).astype(np.int64)
    ok = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
    k = j[ok] * nx + i[ok]
    cnt = np.bincount(k, minlength=nx * ny).reshape(ny, nx).astype(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        vx = np.bincount(k, weights=v[ok, 0], minlength=nx * ny).reshape(ny, nx) / cnt
        vy = np.bincount(k, weights=v[ok, 1], minlength=nx * ny).reshape(ny, nx) / cnt
    return {
        "x": x0 + (np.arange(nx) + 0.5) * bin_size,
        "y": y0 + (np.arange(ny) + 0.5) * bin_size,
        "vx": vx,
        "vy": vy,
        "count": cnt,
    }


def division_depths(divisions: np.ndarray, col_x: np.ndarray, col_top: np.ndarray) -> np.ndarray:
    """Depth of each division below the front, ``h(x) - y`` [l0], with h the per-column top.

    ``nan`` where the column holds no sheet.
    """
    divisions = np.asarray(divisions, np.float64).reshape(-1, 2)
    if divisions.shape[0] == 0:
        return np.zeros(0)
    dx = col_x[1] - col_x[0] if col_x.size > 1 else 1.0
    i = np.clip(np.floor(divisions[:, 0] / dx).astype(np.int64), 0, col_x.size - 1)
    return col_top[i] - divisions[:, 1]
