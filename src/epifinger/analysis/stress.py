"""Intercellular stress, as monolayer stress microscopy reports it (Tambe et al. 2011).

Every force between two elements of the model is a central pair force: the adhesion and
repulsion between elements of two cells (``step.laws.pair_force_scaled``, with the adhesion of
the type pair and the graded increment, R_cc of the longer cell: ``rules/adhesion.py``), the
intracellular force between a cell's two elements (``step.laws.intracellular_force``, plus the
hard core ``step.laws.core_force`` when ``cell.core = "linear"``) and the cable links
(``step.laws.cable_force``, none on a link longer than ``cable.break_length``).  For a pair
(i, j) with r_ij = x_i - x_j (the minimum image when periodic in x) the force on i is
f_ij = f (r_ij / r), f > 0 repulsive, and -f_ij acts on j.  The walls are external forces and
the propulsion m (with a leader's graded pull) acts on the substrate, so away from the walls the
traction of an element, T_i = xi v_i - m_i, is the sum of the pair forces on it.

**Sign: tension positive.**  The virial of a pair is ``W_ij = -f_ij (x) r_ij = -(f / r) r_ij
(x) r_ij`` [F0 l0]: a repulsive pair (f > 0) is compressive (negative), an adhesive one
tensile.

**Per cell** (:func:`cell_stress`): the virial of a cell is half the virial of every pair
between one of its elements and another cell's (adhesion and cable), plus the whole virial of
its own intracellular pair [F0 l0] (a virial, not divided by an area: the sum over the cells is
the sheet's total virial; divide by the cell's area, for example that of its Voronoi cell, for
a stress).

**Coarse-grained** (:func:`stress_grid`, ``sxx``, ``sxy``, ``syy`` of
:func:`~epifinger.analysis.fields.coarse_fields`): the Irving-Kirkwood/Hardy stress averaged
over each box of side h, ``sigma_box = sum over pairs of W_ij lambda_ij(box) / h^2`` [F0/l0],
with lambda_ij(box) the fraction of the segment i-j inside the box (a pair crossing boxes is
split among them by length).  With this bond function the integral of div sigma over a region
equals the sum of the pair forces on the elements inside it (the flux of sigma through its
edges is carried by the bonds that cross them), so ``div sigma = T / area`` away from the walls:
the divergence of the coarse stress balances the traction field of the same boxes
(:func:`force_balance` measures it).

The forces are recomputed from the frame's positions, types and g with the package's own laws
(``step/laws.py``) and type tables (``engine.build_parameters``), so a change to a law or a
table changes the stress.  GSD positions and g are float32, and the traction stored in a frame
is that of the force pass of the frame's last step (before that step's move of about
v dt): recomputed forces match the stored traction to about 1e-3 F0, not bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit
from scipy import ndimage

from ..step.laws import (KA, cable_force, core_force, core_length, intracellular_force_inv,
                         pair_force_scaled, rcc_of_length)
from ..step.layout import LEADER
from .frame import Frame

__all__ = ["ForceModel", "Pairs", "interaction_pairs", "interaction_forces", "cell_stress",
           "stress_grid", "stress_kernel", "points_kernel", "KERNEL_CUT", "principal_stress",
           "divergence", "box_mean3", "force_balance",
           "PAIR_ADHESION", "PAIR_INTRACELLULAR", "PAIR_CABLE"]

PAIR_ADHESION, PAIR_INTRACELLULAR, PAIR_CABLE = 0, 1, 2


@dataclass(frozen=True)
class ForceModel:
    """The parameters of the forces between elements (and of the walls, for the balance test),
    from a run's Config (:meth:`from_config`, :meth:`from_run`)."""

    R_cc_factor: float
    R_cc_min: float
    R_cc_max: float
    R_rep_factor: float
    f_adh: np.ndarray        # (3, 3) by cell type [F0]
    f_adh_g: np.ndarray      # (3, 3) graded increment per unit of g_i + g_j [F0]
    f_contr: np.ndarray      # (3,) intracellular contraction by cell type [F0]
    f_contr_ext: np.ndarray  # (3,) graded increment per unit of the cell's mean g [F0]
    R_contr: float
    f_exp: float
    l_cap: float
    core_on: bool
    l_core: float
    k_core: float
    core_scaled: bool        # cell.core_scale = "division"
    l_core_leader: float     # cell.l_core_leader (0: as the scale gives it)
    R_div: np.ndarray        # (3,) division threshold by cell type [l0]
    R_div_ext: float         # graded increment of R_div per unit of the cell's mean g [l0]
    cable_on: bool
    cable_f_contr: float
    cable_f_exp: float
    cable_R: float
    cable_form: int
    cable_cap: float
    cable_break: float
    width: float
    periodic_x: bool
    strip_height: float
    wall_range: float

    @classmethod
    def from_config(cls, cfg) -> ForceModel:
        """From an ``epifinger.params.Config`` (the tables exactly as the engine builds them)."""
        from ..engine import build_parameters
        from ..rules.cable import parameters as cable_parameters
        from ..rules.core import parameters as core_parameters

        P, tab = build_parameters(cfg)
        cp = cable_parameters(cfg)
        co = core_parameters(cfg)
        return cls(
            R_cc_factor=P.R_cc_factor, R_cc_min=P.R_cc_min, R_cc_max=P.R_cc_max,
            R_rep_factor=P.R_rep_factor, f_adh=np.array(tab.f_adh, float),
            f_adh_g=np.array(tab.f_adh_g, float), f_contr=np.array(tab.f_contr, float),
            f_contr_ext=np.array(tab.f_contr_ext, float), R_contr=P.R_contr, f_exp=P.f_exp,
            l_cap=P.l_cap, core_on=co.on > 0.5, l_core=co.l_core, k_core=co.k_core,
            core_scaled=co.scaled > 0.5, l_core_leader=co.l_leader,
            R_div=np.array(tab.R_div, float), R_div_ext=P.R_div_ext,
            cable_on=cp.enabled > 0.5, cable_f_contr=cp.f_contr, cable_f_exp=cp.f_exp,
            cable_R=cp.R, cable_form=int(cp.form), cable_cap=cp.contraction_cap,
            cable_break=cp.break_length, width=P.width, periodic_x=P.periodic_x > 0.5,
            strip_height=cfg.box.strip_height, wall_range=P.wall_range)

    @classmethod
    def from_run(cls, path) -> ForceModel:
        """From the ``config.toml`` of a run folder (or next to its GSD file); a
        :class:`epifinger.params.ConfigError` (or OSError) when there is none."""
        from ..io.config import load

        p = Path(path)
        cfg = (p if p.is_dir() else p.parent) / "config.toml"
        if not cfg.is_file():
            raise FileNotFoundError(f"{cfg}: no config.toml, so no force parameters")
        return cls.from_config(load(cfg, warn=False, prepared=True))


@dataclass
class Pairs:
    """Every interacting pair of a frame, once: elements ``i``, ``j``, ``d`` = x_i - x_j
    (minimum image) [l0], ``r`` = |d| [l0], ``f`` the force magnitude on i along d/r [F0]
    (> 0 repulsive), ``kind`` (:data:`PAIR_ADHESION`, :data:`PAIR_INTRACELLULAR`,
    :data:`PAIR_CABLE`)."""

    i: np.ndarray
    j: np.ndarray
    d: np.ndarray
    r: np.ndarray
    f: np.ndarray
    kind: np.ndarray

    def force_on_i(self) -> np.ndarray:
        """(M, 2) f_ij, the force on element i [F0] (-f_ij on j)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.r[:, None] > 0, self.f[:, None] * self.d / self.r[:, None], 0.0)

    def virial(self) -> np.ndarray:
        """(M, 3) the pair's virial -f_ij (x) r_ij as (xx, xy, yy) [F0 l0] (tension positive)."""
        fi = self.force_on_i()
        return -np.column_stack([fi[:, 0] * self.d[:, 0], fi[:, 0] * self.d[:, 1],
                                 fi[:, 1] * self.d[:, 1]])


# ------------------------------------------------------------------ the laws, per pair (numba)

@njit(cache=True)
def _adhesion_magnitudes(r, rc, fa, rrep_f):
    kw = 1.0 / ((1.0 - rrep_f) * (1.0 - rrep_f))
    ka = KA / (1.0 - rrep_f)
    out = np.empty(r.size)
    for k in range(r.size):
        rr = max(r[k], 1e-12)
        out[k] = pair_force_scaled(rc[k] - rr, 1.0 / rc[k], ka, kw, fa[k])
    return out


@njit(cache=True)
def _intracellular_magnitudes(l, fc, r_contr, f_exp, l_cap, core_on, l_core, k_core, scaled,
                              r_div, r_div0, leader, l_leader):
    out = np.empty(l.size)
    for k in range(l.size):
        le = max(l[k], 1e-12)
        f = intracellular_force_inv(le, 1.0 / le, fc[k], r_contr, f_exp, l_cap)
        if core_on:
            f += core_force(le, core_length(l_core, scaled, r_div[k], r_div0, leader[k],
                                            l_leader), k_core)
        out[k] = f
    return out


@njit(cache=True)
def _cable_magnitudes(r, f_contr, f_exp, R, form, cap, rb):
    out = np.empty(r.size)
    for k in range(r.size):
        rr = max(r[k], 1e-12)
        out[k] = 0.0 if rr > rb else cable_force(rr, f_contr, f_exp, R, form, cap)
    return out


@njit(cache=True)
def _rcc(l, f, rmin, rmax):
    out = np.empty(l.size)
    for k in range(l.size):
        out[k] = rcc_of_length(l[k], f, rmin, rmax)
    return out


def _min_image(d: np.ndarray, frame: Frame) -> np.ndarray:
    if frame.periodic_x:
        d[:, 0] -= frame.Lx * np.rint(d[:, 0] / frame.Lx)
    return d


def interaction_pairs(frame: Frame, model: ForceModel) -> Pairs:
    """Every pair of elements of ``frame`` that exerts a force, with its force (see
    :class:`Pairs`): the adhesion pairs within R_cc of the longer cell, one intracellular pair
    per cell, and the frame's cable bonds when the cable is enabled."""
    from scipy.spatial import cKDTree

    pos = np.asarray(frame.pos, np.float64)
    n = pos.shape[0]
    ct = frame.cell_type.astype(np.int64)
    g = np.asarray(frame.g, np.float64)
    # the intracellular pairs: (2c, 2c + 1)
    ia = np.arange(0, n, 2)
    ib = ia + 1
    dc = _min_image(pos[ia] - pos[ib], frame)
    lc = np.hypot(dc[:, 0], dc[:, 1])
    gc = 0.5 * (g[ia] + g[ib])
    fc = model.f_contr[ct] + model.f_contr_ext[ct] * gc
    fin = _intracellular_magnitudes(lc, fc, model.R_contr, model.f_exp, model.l_cap,
                                    model.core_on, model.l_core, model.k_core,
                                    model.core_scaled, model.R_div[ct] + model.R_div_ext * gc,
                                    float(model.R_div[0]), ct == LEADER,
                                    model.l_core_leader)
    # the adhesion pairs, R_cc of the longer cell
    rcc = _rcc(lc, model.R_cc_factor, model.R_cc_min, model.R_cc_max)
    rmax = float(rcc.max()) if rcc.size else 0.0
    if n and rmax > 0:
        if frame.periodic_x:
            q = pos.copy()
            q[:, 0] %= frame.Lx
            q[:, 1] -= q[:, 1].min()
            tree = cKDTree(q, boxsize=[frame.Lx, q[:, 1].max() + 2 * rmax + 1.0])
        else:
            tree = cKDTree(pos)
        pr = tree.query_pairs(rmax, output_type="ndarray").astype(np.int64).reshape(-1, 2)
    else:
        pr = np.zeros((0, 2), np.int64)
    pr = pr[pr[:, 0] // 2 != pr[:, 1] // 2]
    ai, aj = pr[:, 0], pr[:, 1]
    da = _min_image(pos[ai] - pos[aj], frame)
    ra = np.hypot(da[:, 0], da[:, 1])
    rc = np.maximum(rcc[ai // 2], rcc[aj // 2])
    keep = ra * ra < rc * rc  # as the engine tests it (r^2 < R_cc^2)
    ai, aj, da, ra, rc = ai[keep], aj[keep], da[keep], ra[keep], rc[keep]
    ti, tj = ct[ai // 2], ct[aj // 2]
    fa = model.f_adh[ti, tj] + model.f_adh_g[ti, tj] * (g[ai] + g[aj])
    fadh = _adhesion_magnitudes(ra, rc, fa, model.R_rep_factor)
    parts = [(ai, aj, da, ra, fadh, PAIR_ADHESION), (ia, ib, dc, lc, fin, PAIR_INTRACELLULAR)]
    b = np.asarray(frame.bonds, np.int64).reshape(-1, 2)
    if model.cable_on and b.shape[0]:
        db = _min_image(pos[b[:, 0]] - pos[b[:, 1]], frame)
        rb = np.hypot(db[:, 0], db[:, 1])
        fb = _cable_magnitudes(rb, model.cable_f_contr, model.cable_f_exp, model.cable_R,
                               model.cable_form, model.cable_cap, model.cable_break)
        parts.append((b[:, 0], b[:, 1], db, rb, fb, PAIR_CABLE))
    return Pairs(i=np.concatenate([p[0] for p in parts]), j=np.concatenate([p[1] for p in parts]),
                 d=np.concatenate([p[2] for p in parts]), r=np.concatenate([p[3] for p in parts]),
                 f=np.concatenate([p[4] for p in parts]),
                 kind=np.concatenate([np.full(len(p[0]), p[5], np.int64) for p in parts]))


def interaction_forces(frame: Frame, model: ForceModel, pairs: Pairs | None = None
                       ) -> np.ndarray:
    """(N, 2) the sum of the pair forces on each element [F0]: its traction T = xi v - m less
    the walls' force."""
    pairs = interaction_pairs(frame, model) if pairs is None else pairs
    fi = pairs.force_on_i()
    n = frame.n_elements
    out = np.zeros((n, 2))
    for a in (0, 1):
        out[:, a] = (np.bincount(pairs.i, fi[:, a], minlength=n)
                     - np.bincount(pairs.j, fi[:, a], minlength=n))
    return out


def cell_stress(frame: Frame, model: ForceModel, pairs: Pairs | None = None) -> np.ndarray:
    """(C, 3) each cell's virial stress (xx, xy, yy) [F0 l0], tension positive.

    Half the virial -f_ij (x) r_ij of every pair between one of the cell's elements and another
    cell's (adhesion, cable), plus the whole virial of its own intracellular pair.  The sum over
    the cells is the sheet's total virial (the box-integrated coarse stress).
    """
    pairs = interaction_pairs(frame, model) if pairs is None else pairs
    w = pairs.virial()
    c = frame.n_cells
    ci, cj = pairs.i // 2, pairs.j // 2
    same = ci == cj
    out = np.zeros((c, 3))
    for a in range(3):
        out[:, a] = (np.bincount(ci, np.where(same, w[:, a], 0.5 * w[:, a]), minlength=c)
                     + np.bincount(cj[~same], 0.5 * w[~same, a], minlength=c))
    return out


# ------------------------------------------------------------------ the coarse stress

@njit(cache=True)
def _split_segments(ax, ay, bx, by, wxx, wxy, wyy, fr, x0, y0, h, nx, ny, out, cover):
    """Add each segment a-b's virial (wxx, wxy, wyy) to the boxes it crosses, by the fraction
    of its length in each (boxes outside the grid get nothing); ``fr``: the piece's fraction of
    its pair's segment, added to ``cover`` by the same split."""
    ts = np.empty(64)
    for k in range(ax.size):
        dx = bx[k] - ax[k]
        dy = by[k] - ay[k]
        need = 4 + int(abs(dx) / h) + int(abs(dy) / h) + 2
        if need > ts.size:
            ts = np.empty(need)
        m = 0
        ts[m] = 0.0
        m += 1
        ts[m] = 1.0
        m += 1
        if dx != 0.0:
            lo = min(ax[k], bx[k])
            hi = max(ax[k], bx[k])
            q = math.floor((lo - x0) / h) + 1
            while x0 + q * h < hi:
                ts[m] = (x0 + q * h - ax[k]) / dx
                m += 1
                q += 1
        if dy != 0.0:
            lo = min(ay[k], by[k])
            hi = max(ay[k], by[k])
            q = math.floor((lo - y0) / h) + 1
            while y0 + q * h < hi:
                ts[m] = (y0 + q * h - ay[k]) / dy
                m += 1
                q += 1
        t = np.sort(ts[:m])
        for s in range(m - 1):
            w = t[s + 1] - t[s]
            if w <= 0.0:
                continue
            tm = 0.5 * (t[s] + t[s + 1])
            ix = math.floor((ax[k] + tm * dx - x0) / h)
            iy = math.floor((ay[k] + tm * dy - y0) / h)
            if ix < 0 or ix >= nx or iy < 0 or iy >= ny:
                continue
            out[0, iy, ix] += w * wxx[k]
            out[1, iy, ix] += w * wxy[k]
            out[2, iy, ix] += w * wyy[k]
            cover[iy, ix] += w * fr[k]


def stress_grid(frame: Frame, model: ForceModel, x0: float, y0: float, grid: float, nx: int,
                ny: int, pairs: Pairs | None = None):
    """The coarse stress on ``ny`` x ``nx`` boxes of side ``grid`` from (x0, y0).

    Returns ``(sxx, sxy, syy, cover)``: (ny, nx) arrays [F0/l0] (the pairs' virials split by
    length over the boxes, per box area) and the summed length fractions of the segments in
    each box (0: no pair crosses it).  Periodic in x: a segment crossing x = 0 or Lx is
    continued on the other side.
    """
    pairs = interaction_pairs(frame, model) if pairs is None else pairs
    w = pairs.virial()
    a = np.asarray(frame.pos, np.float64)[pairs.j].copy()
    if frame.periodic_x:
        a[:, 0] %= frame.Lx
    b = a + pairs.d  # x_i, unwrapped next to x_j
    rows = np.arange(len(a))
    frac = np.ones(len(a))
    if frame.periodic_x:  # the part beyond x = 0 or Lx again from the other side
        L = frame.Lx
        ps, qs, rs, fs = [], [], [], []
        for side, xe, shift in ((b[:, 0] > L, L, -L), (b[:, 0] < 0, 0.0, L)):
            aa, bb = a[side], b[side]
            t = (xe - aa[:, 0]) / (bb[:, 0] - aa[:, 0])
            cut = aa + t[:, None] * (bb - aa)
            ps += [aa, cut + [shift, 0.0]]
            qs += [cut, bb + [shift, 0.0]]
            rs += [rows[side], rows[side]]
            fs += [t, 1.0 - t]
        whole = (b[:, 0] >= 0) & (b[:, 0] <= L)
        a = np.concatenate([a[whole], *ps])
        b = np.concatenate([b[whole], *qs])
        rows = np.concatenate([rows[whole], *rs])
        frac = np.concatenate([frac[whole], *fs])
    ww = w[rows] * frac[:, None]
    out = np.zeros((3, ny, nx))
    cover = np.zeros((ny, nx))
    _split_segments(a[:, 0], a[:, 1], b[:, 0], b[:, 1], ww[:, 0], ww[:, 1], ww[:, 2], frac,
                    float(x0), float(y0), float(grid), int(nx), int(ny), out, cover)
    out /= grid * grid
    return out[0], out[1], out[2], cover



# ------------------------------------------------------------------ the smooth (Gaussian) kernel

KERNEL_CUT = 6.0  # the Gaussian is cut at KERNEL_CUT widths (its tail there: exp(-18) ~ 1.5e-8)


@njit(cache=True)
def _gauss_bonds(ax, ay, dx, dy, wxx, wxy, wyy, x0, y0, h, nx, ny, w, cut, out):
    """Add to the grid points (x0 + (i + 1/2) h, y0 + (j + 1/2) h) each segment's virial times
    the bond integral of the Gaussian of width ``w``, int_0^1 phi(X - a - s d) ds, exact (erf)."""
    c0 = 1.0 / (2.0 * math.pi * w * w)
    r2w = 1.0 / (math.sqrt(2.0) * w)
    cl = w * math.sqrt(0.5 * math.pi)
    reach = cut * w
    for k in range(ax.size):
        L = math.sqrt(dx[k] * dx[k] + dy[k] * dy[k])
        bx0 = min(ax[k], ax[k] + dx[k]) - reach
        bx1 = max(ax[k], ax[k] + dx[k]) + reach
        by0 = min(ay[k], ay[k] + dy[k]) - reach
        by1 = max(ay[k], ay[k] + dy[k]) + reach
        i0 = max(0, int(math.ceil((bx0 - x0) / h - 0.5)))
        i1 = min(nx - 1, int(math.floor((bx1 - x0) / h - 0.5)))
        j0 = max(0, int(math.ceil((by0 - y0) / h - 0.5)))
        j1 = min(ny - 1, int(math.floor((by1 - y0) / h - 0.5)))
        if L > 1e-9 * w:
            ex = dx[k] / L
            ey = dy[k] / L
        else:
            ex = 1.0
            ey = 0.0
        for j in range(j0, j1 + 1):
            py = y0 + (j + 0.5) * h - ay[k]
            for i in range(i0, i1 + 1):
                px = x0 + (i + 0.5) * h - ax[k]
                if L > 1e-9 * w:
                    u = px * ex + py * ey
                    v = px * ey - py * ex
                    b = c0 * math.exp(-v * v / (2.0 * w * w)) * cl / L * (
                        math.erf(u * r2w) - math.erf((u - L) * r2w))
                else:
                    b = c0 * math.exp(-(px * px + py * py) / (2.0 * w * w))
                out[0, j, i] += b * wxx[k]
                out[1, j, i] += b * wxy[k]
                out[2, j, i] += b * wyy[k]


@njit(cache=True)
def _gauss_points(px, py, vals, x0, y0, h, nx, ny, w, cut, out):
    """Add to the grid points each point's values (vals[:, k]) times phi(X - p)."""
    c0 = 1.0 / (2.0 * math.pi * w * w)
    reach = cut * w
    nv = vals.shape[0]
    for k in range(px.size):
        i0 = max(0, int(math.ceil((px[k] - reach - x0) / h - 0.5)))
        i1 = min(nx - 1, int(math.floor((px[k] + reach - x0) / h - 0.5)))
        j0 = max(0, int(math.ceil((py[k] - reach - y0) / h - 0.5)))
        j1 = min(ny - 1, int(math.floor((py[k] + reach - y0) / h - 0.5)))
        for j in range(j0, j1 + 1):
            ry = y0 + (j + 0.5) * h - py[k]
            for i in range(i0, i1 + 1):
                rx = x0 + (i + 0.5) * h - px[k]
                b = c0 * math.exp(-(rx * rx + ry * ry) / (2.0 * w * w))
                for a in range(nv):
                    out[a, j, i] += b * vals[a, k]


def _check_width(width) -> float:
    w = float(width)
    if not (np.isfinite(w) and w > 0):
        raise ValueError(f"width = {width}: the Gaussian's standard deviation in l0, > 0")
    return w


def _periodic_images(frame: Frame, x: np.ndarray, reach: float):
    """The rows of ``x`` (points or segment starts, x wrapped into [0, Lx)) and their copies
    shifted by -Lx / +Lx for those within ``reach`` of the far side: ``(rows, shift)``."""
    rows = [np.arange(len(x))]
    shift = [np.zeros(len(x))]
    if frame.periodic_x:
        L = frame.Lx
        for s, near in ((L, x[:, 0] > L - reach), (-L, x[:, 0] < reach)):
            rows.append(np.flatnonzero(near))
            shift.append(np.full(int(near.sum()), -s))
    return np.concatenate(rows), np.concatenate(shift)


def stress_kernel(frame: Frame, model: ForceModel, x0: float, y0: float, grid: float, nx: int,
                  ny: int, width: float, pairs: Pairs | None = None, cut: float = KERNEL_CUT):
    """The smooth coarse stress at the grid points ``(x0 + (i + 1/2) grid, y0 + (j + 1/2)
    grid)``: ``sigma(X) = sum over pairs of W_ij int_0^1 phi(X - x_j - s r_ij) ds`` [F0/l0]
    with phi the normalised Gaussian of standard deviation ``width`` [l0] (Goldhirsch 2010;
    the bond integral exact, by erf; phi cut at ``cut`` widths).  Its divergence is the
    smoothed force density ``sum_i F_i phi(X - x_i)`` exactly (F_i the pair forces on i;
    docs/ANALYSIS.md).  Returns ``(sxx, sxy, syy)``, (ny, nx) arrays."""
    w = _check_width(width)
    pairs = interaction_pairs(frame, model) if pairs is None else pairs
    W = pairs.virial()
    a = np.asarray(frame.pos, np.float64)[pairs.j].copy()
    if frame.periodic_x:
        a[:, 0] %= frame.Lx
    d = pairs.d
    reach = cut * w + (float(np.abs(d[:, 0]).max()) if len(d) else 0.0)
    rows, shift = _periodic_images(frame, a, reach)
    out = np.zeros((3, ny, nx))
    _gauss_bonds(a[rows, 0] + shift, a[rows, 1], d[rows, 0], d[rows, 1], W[rows, 0], W[rows, 1],
                 W[rows, 2], float(x0), float(y0), float(grid), int(nx), int(ny), w,
                 float(cut), out)
    return out[0], out[1], out[2]


def points_kernel(frame: Frame, points: np.ndarray, values: np.ndarray, x0: float, y0: float,
                  grid: float, nx: int, ny: int, width: float, cut: float = KERNEL_CUT):
    """``sum_k values_k phi(X - points_k)`` at the grid points (as :func:`stress_kernel`):
    ``values`` (N,) or (N, m); returns (ny, nx) or (m, ny, nx) [values per l0^2]."""
    w = _check_width(width)
    p = np.asarray(points, np.float64).copy()
    v = np.asarray(values, np.float64)
    one = v.ndim == 1
    v = v.reshape(len(p), -1)
    if frame.periodic_x:
        p[:, 0] %= frame.Lx
    rows, shift = _periodic_images(frame, p, cut * w)
    out = np.zeros((v.shape[1], ny, nx))
    _gauss_points(p[rows, 0] + shift, p[rows, 1], np.ascontiguousarray(v[rows].T), float(x0),
                  float(y0), float(grid), int(nx), int(ny), w, float(cut), out)
    return out[0] if one else out


def principal_stress(sxx, sxy, syy):
    """The mean normal stress ``(sxx + syy) / 2``, the principal stresses s1 >= s2 and the
    angle of the s1 axis from +x in (-pi/2, pi/2] [rad]: ``(s_mean, s1, s2, s_angle)``."""
    sxx, sxy, syy = (np.asarray(a, np.float64) for a in (sxx, sxy, syy))
    mean = 0.5 * (sxx + syy)
    rad = np.hypot(0.5 * (sxx - syy), sxy)
    ang = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    ang = np.where(ang <= -0.5 * np.pi, ang + np.pi, ang)
    return mean, mean + rad, mean - rad, ang


def _check_order(order) -> int:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order not in (2, 4):
        raise ValueError(f"order = {order!r}: the central differences are of order 2 or 4")
    return int(order)


def divergence(sxx, sxy, syy, grid: float, order: int = 2):
    """(div_x, div_y) = (d sxx/dx + d sxy/dy, d sxy/dx + d syy/dy) by central differences on
    boxes of side ``grid`` [F0/l0^2]; ``nan`` on the outer boxes (and next to ``nan``).

    ``order = 2``: the three-point difference (a(i+1) - a(i-1)) / 2h, exact for a quadratic
    field; on a Fourier mode of wave number k it gives sin(kh)/(kh) of the derivative.
    ``order = 4``: the five-point difference (-a(i+2) + 8 a(i+1) - 8 a(i-1) + a(i-2)) / 12h,
    exact for a quartic field, (8 sin(kh) - sin(2kh)) / (6kh) on a mode (0.97 at kh = 1,
    against 0.84); the two outer boxes of each side are ``nan``.
    """
    order = _check_order(order)

    def d(a, axis):
        a = np.moveaxis(np.asarray(a, np.float64), axis, 0)
        out = np.full(a.shape, np.nan)
        if order == 2:
            out[1:-1] = (a[2:] - a[:-2]) / (2.0 * grid)
        elif a.shape[0] >= 5:
            out[2:-2] = (8.0 * (a[3:-1] - a[1:-3]) - (a[4:] - a[:-4])) / (12.0 * grid)
        return np.moveaxis(out, 0, axis)

    return d(sxx, 1) + d(sxy, 0), d(sxy, 1) + d(syy, 0)


def box_mean3(a):
    """The mean of each box and its 8 neighbours; ``nan`` on the outer boxes and wherever one
    of the nine is ``nan``."""
    a = np.asarray(a, np.float64)
    out = np.full(a.shape, np.nan)
    ny, nx = a.shape
    if ny < 3 or nx < 3:
        return out
    acc = np.zeros((ny - 2, nx - 2))
    for u in range(3):
        for v in range(3):
            acc = acc + a[u:ny - 2 + u, v:nx - 2 + v]
    out[1:-1, 1:-1] = acc / 9.0
    return out


def force_balance(frame: Frame, model: ForceModel, grid: float = 2.0, *, subgrid: int = 1,
                  margin: float = 3.0, kernel: str = "box", width: float | None = None,
                  traction: str = "frame", order: int = 2, reach: int | None = None) -> dict:
    """How well the divergence of the coarse stress balances the traction field of ``frame``.

    On the boxes of side ``grid`` [l0] from (0, 0) (those of ``coarse_fields``; the traction
    field is its ``Tx, Ty``, the sum of the elements' T per box area)
    whose every point is at least ``margin`` [l0] from the walls (bottom; the sides unless
    periodic; the top wall before the release) and whose neighbourhood is full (every box of
    the square of half-width ``reach`` around it holds elements; by default the square that
    holds all the boxes the central differences and the 3 x 3 mean reach, ``order // 2 + 1``:
    5 x 5 for ``order`` 2, 7 x 7 for 4): ``div sigma`` (central differences of ``order`` 2 or
    4, :func:`divergence`) against the traction ``(Tx, Ty)``, both smoothed by the same 3 x 3
    box mean.  A larger ``reach`` compares two orders on the same boxes.

    ``subgrid = 1``: the central differences of the coarse stress of the ``grid`` boxes
    themselves (the fields' ``sxx, sxy, syy``).  ``subgrid = m > 1``: the stress on boxes of
    side ``grid / m``, its central differences there, averaged over each ``grid`` box (it tends
    to the box's exact balance as m grows; docs/ANALYSIS.md).

    ``kernel = "gaussian"``, ``width`` w [l0]: the smooth coarse-graining instead of the boxes
    (:func:`stress_kernel` and the traction ``sum_i T_i phi(X - x_i)``, :func:`points_kernel`,
    both at the box centres), central differences on the ``grid`` (``subgrid`` 1 only).

    ``order = 4``: the five-point central differences, whose error on a mode of wave number k
    is (kh)^2 / 5 of the three-point one's (0.03 against 0.16 at kh = 1; :func:`divergence`);
    with the Gaussian of width 1.5 l0 on the 2 l0 grid it is what balances the frame's
    traction (docs/ANALYSIS.md, "The force balance").

    ``traction = "pairs"``: a diagnosis, not the test: the pair forces on the elements
    (:func:`interaction_forces`, the traction less the walls' force) instead of the frame's
    traction T.

    Returns ``{"boxes": n, "x": {"corr": r, "slope": s, "slope0": s0}, "y": {...}}`` per
    component: the Pearson correlation, the least-squares slope of the divergence on the
    traction (with an intercept) and that of the fit through the origin.
    """
    order = _check_order(order)
    r = order // 2 + 1 if reach is None else reach
    if not isinstance(r, (int, np.integer)) or r < order // 2 + 1:
        raise ValueError(f"reach = {reach!r}: an integer >= {order // 2 + 1} (the boxes "
                         f"order {order} and the 3 x 3 mean reach)")
    h = float(grid)
    nx = max(1, int(np.ceil(frame.Lx / h - 1e-9)))
    ny = max(1, int(np.ceil(frame.Ly / h - 1e-9)))
    # the traction field and the counts as coarse_fields makes them (sum of T per box area)
    if traction not in ("frame", "pairs"):
        raise ValueError(f"traction = {traction!r}: 'frame' or 'pairs'")
    p = frame.pos
    T = frame.traction if traction == "frame" else interaction_forces(frame, model)
    ix = np.floor(p[:, 0] / h).astype(np.int64)
    iy = np.floor(p[:, 1] / h).astype(np.int64)
    inside = ((ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny) & np.isfinite(frame.vel).all(axis=1)
              & np.isfinite(T).all(axis=1))
    kb = iy[inside] * nx + ix[inside]
    count = np.bincount(kb, minlength=nx * ny).reshape(ny, nx)
    with np.errstate(invalid="ignore"):
        Tx, Ty = (np.where(count > 0, np.bincount(kb, T[inside, a], minlength=nx * ny)
                           .reshape(ny, nx) / h**2, np.nan) for a in (0, 1))
    if kernel == "gaussian":
        if width is None:
            raise ValueError("kernel = 'gaussian' needs a width [l0]")
        if subgrid != 1:
            raise ValueError("subgrid applies to the box kernel only")
        sxx, sxy, syy = stress_kernel(frame, model, 0.0, 0.0, h, nx, ny, width)
        dvx, dvy = divergence(sxx, sxy, syy, h, order)
        good = inside & np.isfinite(frame.vel).all(axis=1)
        Tx, Ty = points_kernel(frame, p[good], T[good], 0.0, 0.0, h, nx, ny, width)
        Tx, Ty = (np.where(count > 0, a, np.nan) for a in (Tx, Ty))
    elif kernel != "box":
        raise ValueError(f"kernel = {kernel!r}: 'box' or 'gaussian'")
    elif subgrid == 1:
        sxx, sxy, syy, _ = stress_grid(frame, model, 0.0, 0.0, h, nx, ny)
        dvx, dvy = divergence(sxx, sxy, syy, h, order)
    else:
        m = int(subgrid)
        if m < 1:
            raise ValueError(f"subgrid = {subgrid}: must be an integer >= 1")
        sxx, sxy, syy, _ = stress_grid(frame, model, 0.0, 0.0, h / m, nx * m, ny * m)
        dx, dy = divergence(sxx, sxy, syy, h / m, order)
        with np.errstate(invalid="ignore"):
            dvx, dvy = (a.reshape(ny, m, nx, m).mean(axis=(1, 3)) for a in (dx, dy))
    ok = count > 0
    sx, sy = box_mean3(dvx), box_mean3(dvy)
    tx, ty = box_mean3(Tx), box_mean3(Ty)
    X, Y = np.meshgrid((np.arange(nx) + 0.5) * h, (np.arange(ny) + 0.5) * h)
    far = Y - 0.5 * h >= margin
    if not model.periodic_x:
        far &= (X - 0.5 * h >= margin) & (X + 0.5 * h <= model.width - margin)
    if frame.time < 0:
        far &= Y + 0.5 * h <= model.strip_height - margin
    # every box of the square of half-width r around it occupied (outside the grid: empty)
    full = ndimage.binary_erosion(ok, np.ones((2 * r + 1, 2 * r + 1), bool), border_value=0)
    sel = far & full & np.isfinite(sx) & np.isfinite(sy) & np.isfinite(tx) & np.isfinite(ty)
    out = {"boxes": int(sel.sum())}
    for name, d, t in (("x", sx, tx), ("y", sy, ty)):
        a, b = d[sel], t[sel]
        if a.size < 3 or np.std(a) == 0 or np.std(b) == 0:
            out[name] = {"corr": float("nan"), "slope": float("nan"), "slope0": float("nan")}
            continue
        out[name] = {"corr": float(np.corrcoef(a, b)[0, 1]),
                     "slope": float(np.cov(a, b)[0, 1] / np.var(b, ddof=1)),
                     "slope0": float(np.dot(a, b) / np.dot(b, b))}
    return out
