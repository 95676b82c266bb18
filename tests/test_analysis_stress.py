"""The intercellular stress (analysis/stress.py): pair forces against the engine's traction,
per-cell virials and the coarse stress against hand computations, the principal stresses, the
fields' files, and the force balance div sigma = T."""

import math

import numpy as np
import pytest

from epifinger.analysis.fields import UNITS, coarse_fields
from epifinger.analysis.frame import frame_from_arrays
from epifinger.analysis.stress import (
    ForceModel, cell_stress, divergence, force_balance, interaction_forces, interaction_pairs,
    points_kernel, principal_stress, stress_grid, stress_kernel)

from helpers import config, tissue

CFG = config(box={"width": 12.0, "height": 12.0, "strip_height": 8.0}, run={"dt": 0.0005})
MODEL = ForceModel.from_config(CFG)


def pair_law(r, rcc, fadh, rrep_f=0.75):
    """F(r) = -A (B - r) + C (B - r)^3 (paper SI), typed out again: positive is repulsive."""
    w = (1 - rrep_f) * rcc
    A = fadh * 3 ** 1.5 / (2 * w)
    return -A * (rcc - r) + A / w ** 2 * (rcc - r) ** 3


def intra_law(l, f_contr=0.9, R=2.5, f_exp=0.02):
    return -f_contr * l / (R - l) + f_exp / l


def outer(d):
    return np.array([d[0] * d[0], d[0] * d[1], d[1] * d[1]])


def two_cells():
    # cell 0 along x (l = 0.6, R_cc = 1.3 * 0.6 = 0.78), cell 1 the same 0.4 above it
    p1 = np.array([[5.0, 5.0], [5.0, 5.4]])
    p2 = np.array([[5.6, 5.0], [5.6, 5.4]])
    return frame_from_arrays(p1, p2, 12.0, 12.0, time=1.0)


def test_two_cells_by_hand():
    fr = two_cells()
    rcc, fadh = 0.78, CFG.adhesion.f_adh_rr
    fv = pair_law(0.4, rcc, fadh)            # the two vertical pairs, r = 0.4
    fd = pair_law(math.hypot(0.6, 0.4), rcc, fadh)  # the two diagonal ones, r = 0.72
    fi = intra_law(0.6)
    # the virial -f (d (x) d) / r of each pair, tension positive
    wv = -fv / 0.4 * outer((0.0, -0.4))
    wd1 = -fd / 0.72111 * outer((-0.6, -0.4))
    wd = -fd / math.hypot(0.6, 0.4) * outer((-0.6, -0.4))
    assert wd1 == pytest.approx(wd, rel=1e-4)
    wd2 = -fd / math.hypot(0.6, 0.4) * outer((0.6, -0.4))
    wi = -fi / 0.6 * outer((0.6, 0.0))
    expect = wi + 0.5 * (2 * wv + wd + wd2)
    W = cell_stress(fr, MODEL)
    np.testing.assert_allclose(W[0], expect, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(W[1], expect, rtol=1e-12, atol=1e-14)
    assert W[0, 1] == pytest.approx(0.0, abs=1e-14)  # the two diagonals' xy cancel
    # the forces on element 0 (5, 5): from (5, 5.4), (5.6, 5.4) and its partner (5.6, 5)
    F = interaction_forces(fr, MODEL)
    f0 = (fv * np.array([0.0, -1.0]) + fd * np.array([-0.6, -0.4]) / math.hypot(0.6, 0.4)
          + fi * np.array([-1.0, 0.0]))
    np.testing.assert_allclose(F[0], f0, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(F.sum(0), 0.0, atol=1e-13)
    kinds = np.bincount(interaction_pairs(fr, MODEL).kind, minlength=3)
    assert kinds.tolist() == [4, 2, 0]


def test_a_pair_is_split_over_the_boxes_it_crosses():
    # one cell, l = 1, across the line x = 2 of the 2 l0 grid: half its virial in each box
    fr = frame_from_arrays([[2.5, 1.0]], [[1.5, 1.0]], 12.0, 12.0)
    w = -intra_law(1.0) * 1.0  # -f (d (x) d) / r, xx
    sxx, sxy, syy, cover = stress_grid(fr, MODEL, 0.0, 0.0, 2.0, 6, 6)
    np.testing.assert_allclose(sxx[0, :2], [0.5 * w / 4, 0.5 * w / 4], rtol=1e-12)
    assert np.count_nonzero(sxx) == 2 and not sxy.any() and not syy.any()
    np.testing.assert_allclose(cover[0, :2], [0.5, 0.5])
    # a diagonal one from (1.5, 1.5) to (2.5, 2.1): t = 0.5 at x = 2, t = 5/6 at y = 2
    fr = frame_from_arrays([[2.5, 2.1]], [[1.5, 1.5]], 12.0, 12.0)
    d = np.array([1.0, 0.6])
    w = -intra_law(np.hypot(*d)) / np.hypot(*d) * outer(d)
    sxx, sxy, syy, cover = stress_grid(fr, MODEL, 0.0, 0.0, 2.0, 6, 6)
    for (j, i), frac in {(0, 0): 0.5, (0, 1): 1 / 3, (1, 1): 1 / 6}.items():
        np.testing.assert_allclose([sxx[j, i], sxy[j, i], syy[j, i]], frac * w / 4, rtol=1e-12)
        assert cover[j, i] == pytest.approx(frac)
    assert cover.sum() == pytest.approx(1.0)


def test_periodic_pair_across_the_side_is_continued():
    fr = frame_from_arrays([[11.5, 1.0]], [[0.3, 1.0]], 12.0, 12.0, periodic_x=True)
    d = -0.8  # x_0 - x_1 by the minimum image
    w = -intra_law(0.8) * abs(d)
    sxx, _, _, cover = stress_grid(fr, MODEL, 0.0, 0.0, 2.0, 6, 6)
    np.testing.assert_allclose(sxx[0, 0] * 4, 0.3 / 0.8 * w, rtol=1e-12)
    np.testing.assert_allclose(sxx[0, 5] * 4, 0.5 / 0.8 * w, rtol=1e-12)
    assert cover.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(cell_stress(fr, MODEL)[0, 0], w, rtol=1e-12)


def test_principal_stress():
    m, s1, s2, a = principal_stress(np.array([1.0, 0.0, 2.0]), np.array([0.0, 1.0, 0.0]),
                                    np.array([-1.0, 0.0, 3.0]))
    np.testing.assert_allclose(m, [0.0, 0.0, 2.5])
    np.testing.assert_allclose(s1, [1.0, 1.0, 3.0])
    np.testing.assert_allclose(s2, [-1.0, -1.0, 2.0])
    np.testing.assert_allclose(a, [0.0, np.pi / 4, np.pi / 2])


def test_central_differences_of_both_orders_by_hand():
    """On polynomial fields sampled at box centres: the three-point difference is exact for a
    quadratic and gives 3x^2 + h^2 on x^3; the five-point one is exact up to a quartic."""
    h = 0.5
    y, x = np.meshgrid(np.arange(9) * h + 0.25, np.arange(11) * h + 0.25, indexing="ij")
    zero = np.zeros_like(x)
    # order 2: sxx = x^3, syy = y^2 -> div = (3x^2 + h^2, 2y)
    dx, dy = divergence(x**3, zero, y**2, h)
    i = (slice(1, -1), slice(1, -1))
    np.testing.assert_allclose(dx[i], (3 * x**2 + h**2)[i], rtol=1e-9)
    np.testing.assert_allclose(dy[i], (2 * y)[i], rtol=1e-9)
    assert np.isnan(dx[:, 0]).all() and np.isnan(dy[0, :]).all()
    # order 4: sxx = x^4, sxy = x y^3, syy = y^4 -> div = (4x^3 + 3x y^2, y^3 + 4y^3)
    dx, dy = divergence(x**4, x * y**3, y**4, h, order=4)
    i = (slice(2, -2), slice(2, -2))
    np.testing.assert_allclose(dx[i], (4 * x**3 + 3 * x * y**2)[i], rtol=1e-9)
    np.testing.assert_allclose(dy[i], (y**3 + 4 * y**3)[i], rtol=1e-9)
    assert np.isnan(dx[:, :2]).all() and np.isnan(dx[:2, :]).all()
    # and not exact for a quintic: its error is -h^4 f^(5) / 30
    dx, _ = divergence(x**5, zero, zero, h, order=4)
    np.testing.assert_allclose(dx[i], (5 * x**4 - 4 * h**4)[i], rtol=1e-9)
    with pytest.raises(ValueError, match="order"):
        divergence(x, x, x, h, order=3)


@pytest.fixture(scope="module")
def engine_frame():
    """A tissue the engine stepped once, with boundary and leader cells and graded g set by
    hand; the frame holds the positions its force pass saw and that pass's traction."""
    sim = tissue(CFG, 0.0, 0.0, 12.0, 8.0, seed=3)
    sim.sort_cells()
    s = sim.state
    n = s.n_cells
    rng = np.random.default_rng(1)
    s.ctype[:n:5] = 1  # boundary
    s.ctype[3:n:17] = 2  # leader
    s.g[: 2 * n] = rng.uniform(0, 1, 2 * n)
    x = s.x[: 2 * n].copy()
    g = s.g[: 2 * n].copy()
    sim.advance(1)
    return frame_from_arrays(x[0::2], x[1::2], 12.0, 12.0, traction=s.T[: 2 * n].copy(),
                             cell_type=s.ctype[:n].copy(), g=g, time=-1.0), sim


def walls(x, cfg, top=True):
    k, r = cfg.wall.stiffness, cfg.wall.range
    W = np.zeros_like(x)
    W[:, 1] += np.where(x[:, 1] < r, k * (r - x[:, 1]), 0.0)
    if top:
        yt = cfg.box.strip_height
        W[:, 1] -= np.where(yt - x[:, 1] < r, k * (r - (yt - x[:, 1])), 0.0)
    W[:, 0] += np.where(x[:, 0] < r, k * (r - x[:, 0]), 0.0)
    lx = cfg.box.width
    W[:, 0] -= np.where(lx - x[:, 0] < r, k * (r - (lx - x[:, 0])), 0.0)
    return W


def test_pair_forces_are_the_engines_traction_less_the_walls(engine_frame):
    fr, _ = engine_frame
    F = interaction_forces(fr, MODEL)
    np.testing.assert_allclose(F + walls(fr.pos, CFG), fr.traction, rtol=1e-9, atol=1e-10)


def test_coarse_stress_holds_the_whole_virial(engine_frame):
    fr, _ = engine_frame
    W = cell_stress(fr, MODEL).sum(0)
    pairs = interaction_pairs(fr, MODEL)
    np.testing.assert_allclose(W, pairs.virial().sum(0), rtol=1e-12)
    for h in (0.5, 2.0, 3.0):
        f = coarse_fields(fr, h, forces=MODEL)
        tot = np.array([np.nansum(f.sxx), np.nansum(f.sxy), np.nansum(f.syy)]) * h * h
        np.testing.assert_allclose(tot, W, rtol=1e-10)


def test_fields_carry_the_stress(engine_frame, tmp_path):
    fr, _ = engine_frame
    f = coarse_fields(fr, 2.0, forces=MODEL)
    names = ("sxx", "sxy", "syy", "s_mean", "s1", "s2", "s_angle")
    assert all(k in f.variables() for k in names)
    assert all(k not in coarse_fields(fr, 2.0).variables() for k in names)
    nc, csv = f.write(tmp_path / "f")
    import xarray as xr

    with xr.open_dataset(nc) as ds:
        assert ds["sxx"].attrs["units"] == UNITS["sxx"] == "F0/l0"
        np.testing.assert_allclose(ds["s_mean"].values, 0.5 * (f.sxx + f.syy))
    head = csv.read_text().splitlines()[0]
    assert "sxx [F0/l0]" in head and "s_angle [rad]" in head


def test_balance_of_a_tissue_box_by_box(engine_frame):
    """The box-integrated balance: on a fine sub-grid the divergence of the stress, summed
    over each 2 l0 box, is its traction (less the walls: boxes 3 l0 from them)."""
    fr, _ = engine_frame
    b = force_balance(fr, MODEL, 2.0, subgrid=16, margin=0.0)
    assert b["boxes"] == 0  # a 12 x 8 tissue has no box with a full 5 x 5 neighbourhood
    # so measure it on the boxes directly: one 1 l0 grid, margin 1.5 l0
    b = force_balance(fr, MODEL, 1.0, subgrid=16, margin=1.5)
    assert b["boxes"] >= 6
    for c in "xy":
        assert b[c]["corr"] > 0.9, b


def test_the_neighbourhood_of_each_order(engine_frame):
    """Order 4 reads boxes 3 away (its stencil and the 3 x 3 mean): it takes the boxes whose
    7 x 7 square is occupied, as order 2 does with reach = 3; order 2 alone takes 5 x 5."""
    fr, _ = engine_frame
    kw = dict(margin=0.0, kernel="gaussian", width=1.0)
    n2 = force_balance(fr, MODEL, 1.0, **kw)["boxes"]
    n2r3 = force_balance(fr, MODEL, 1.0, reach=3, **kw)["boxes"]
    n4 = force_balance(fr, MODEL, 1.0, order=4, **kw)["boxes"]
    # the 12 x 8 tissue fills the boxes of rows 0-7: 5 x 5 squares fit (12 - 4) x (8 - 4),
    # 7 x 7 ones (12 - 6) x (8 - 6), if every box is occupied
    assert n4 == n2r3 and 0 < n4 < n2
    assert n2 <= 8 * 4 and n4 <= 6 * 2
    for bad in (dict(order=4, reach=2), dict(order=3), dict(order=4.0)):
        with pytest.raises(ValueError):
            force_balance(fr, MODEL, 1.0, **kw, **bad)


@pytest.mark.validate
def test_balance_on_a_demo_run(tmp_path):
    """The demo (a small S1) to t = 100: on its 2 l0 boxes 3 l0 from the walls, the stress's
    divergence (a 1/16 l0 sub-grid, averaged over the boxes) against the traction, both 3 x 3
    box means, correlates at >= 0.9 with a slope in 0.9-1.1 (docs/ANALYSIS.md; the central
    differences on the 2 l0 boxes themselves, subgrid = 1, fall short: measured, not held).
    The Gaussian stress of width 1.5 l0 on the 2 l0 grid with five-point central differences
    meets the same numbers against the frame's traction (three-point ones fall short)."""
    import epifinger
    from epifinger.analysis import open_trajectory

    epifinger.run("demo", tmp_path / "run", until=100.0, quiet=True, threads=1)
    model = ForceModel.from_run(tmp_path / "run")
    with open_trajectory(tmp_path / "run" / "trajectory.gsd") as tr:
        fr = tr[len(tr) - 1]
    b = force_balance(fr, model, 2.0, subgrid=16)
    assert b["boxes"] >= 100
    for c in "xy":
        assert b[c]["corr"] >= 0.9 and 0.9 <= b[c]["slope"] <= 1.1, b
    # the Gaussian coarse-graining (w = 3 l0), central differences on the 2 l0 grid itself,
    # against the smoothed pair forces (the traction less the walls' force, which the kernel
    # carries 3 l0 and more into the tissue: against the frame's traction it falls short,
    # slope 0.70-0.82 here, measured, not held; docs/ANALYSIS.md)
    b = force_balance(fr, model, 2.0, kernel="gaussian", width=3.0, traction="pairs")
    for c in "xy":
        assert b[c]["corr"] >= 0.9 and 0.9 <= b[c]["slope"] <= 1.1, b
    # the frame's own traction, walls and all: the Gaussian of width 1.5 l0 and the five-point
    # central differences on the 2 l0 grid (the three-point ones give slopes 0.71-0.92)
    b = force_balance(fr, model, 2.0, kernel="gaussian", width=1.5, order=4)
    assert b["boxes"] >= 100
    for c in "xy":
        assert b[c]["corr"] >= 0.9 and 0.9 <= b[c]["slope"] <= 1.1, b


def a_few_cells(periodic=False):
    """Six cells by hand, a cluster of overlapping ones (periodic: two across the seam)."""
    p1 = np.array([[5.0, 5.0], [5.0, 5.5], [5.6, 5.1], [6.1, 5.6], [11.7, 5.2], [0.2, 5.5]])
    p2 = np.array([[5.6, 5.0], [5.5, 5.9], [6.2, 5.4], [6.3, 6.3], [11.1, 5.3], [0.7, 5.1]])
    return frame_from_arrays(p1, p2, 12.0, 12.0, time=1.0, periodic_x=periodic)


@pytest.mark.parametrize("periodic", [False, True])
def test_smooth_stress_divergence_is_the_smoothed_force(periodic):
    """The continuous identity of the Gaussian coarse-graining: div sigma(X) =
    sum_i F_i phi(X - x_i), by central differences of step 1e-3 l0 around points X."""
    fr = a_few_cells(periodic)
    F = interaction_forces(fr, MODEL)
    w, e = 0.8, 1e-3
    scale = np.abs(points_kernel(fr, fr.pos, F, 0.0, 0.0, 0.25, 48, 48, w)).max()
    pts = [(5.3, 5.2), (5.9, 5.7), (4.6, 6.1), (6.6, 5.0), (11.9, 5.3), (0.05, 5.4)]
    for X, Y in pts:
        x0, y0 = X - 1.5 * e, Y - 1.5 * e
        sxx, sxy, syy = stress_kernel(fr, MODEL, x0, y0, e, 3, 3, w)
        div = np.array([(sxx[1, 2] - sxx[1, 0] + sxy[2, 1] - sxy[0, 1]) / (2 * e),
                        (sxy[1, 2] - sxy[1, 0] + syy[2, 1] - syy[0, 1]) / (2 * e)])
        f = points_kernel(fr, fr.pos, F, x0, y0, e, 3, 3, w)[:, 1, 1]
        np.testing.assert_allclose(div, f, atol=1e-6 * scale, rtol=0)
    # the Gaussian stress integrates to the whole virial (a grid wide enough for its tails)
    sxx, sxy, syy = stress_kernel(fr, MODEL, -6.0 if not periodic else 0.0, -1.0, 0.1,
                                  240 if not periodic else 120, 140, w)
    tot = np.array([sxx.sum(), sxy.sum(), syy.sum()]) * 0.01
    np.testing.assert_allclose(tot, interaction_pairs(fr, MODEL).virial().sum(0), rtol=1e-6)


def test_smooth_balance_on_a_tissue(engine_frame):
    """The Gaussian coarse-graining, central differences on a 1 l0 grid: against the smoothed
    pair forces (no walls in them) the balance holds within the finite-difference error."""
    fr, _ = engine_frame
    b = force_balance(fr, MODEL, 1.0, margin=1.5, kernel="gaussian", width=1.5,
                      traction="pairs")
    assert b["boxes"] >= 6
    for c in "xy":
        assert b[c]["corr"] > 0.95 and 0.85 < b[c]["slope"] < 1.1, b
    with pytest.raises(ValueError):
        force_balance(fr, MODEL, 1.0, kernel="gaussian")


def test_fields_with_the_gaussian_kernel(engine_frame, tmp_path):
    fr, _ = engine_frame
    f = coarse_fields(fr, 1.0, forces=MODEL, kernel="gaussian", width=1.5)
    assert f.kernel == "gaussian" and f.width == 1.5
    ok = f.count > 0
    T = points_kernel(fr, fr.pos, fr.traction, 0.0, 0.0, 1.0, 12, 12, 1.5)
    np.testing.assert_allclose(f.Tx[ok], T[0][ok], rtol=1e-12)
    np.testing.assert_allclose(f.Ty[ok], T[1][ok], rtol=1e-12)
    s = stress_kernel(fr, MODEL, 0.0, 0.0, 1.0, 12, 12, 1.5)
    np.testing.assert_allclose(f.syy[ok], s[2][ok], rtol=1e-12)
    assert np.isnan(f.Tx[~ok]).all()
    box = coarse_fields(fr, 1.0, forces=MODEL)
    assert box.kernel == "box" and box.width is None
    np.testing.assert_array_equal(box.vx, f.vx)  # the velocity stays a box mean
    import xarray as xr

    nc, _ = f.write(tmp_path / "g")
    with xr.open_dataset(nc) as ds:
        assert ds.attrs["kernel"] == "gaussian" and ds.attrs["kernel_width"] == 1.5
    from epifinger.render.cli import fields_name

    assert fields_name(100.0, 2.0, 0.0, "gaussian", 3.0).endswith("_window0_gauss3")
    assert fields_name(100.0, 2.0, 0.0) == fields_name(100.0, 2.0, 0.0, "box")
    with pytest.raises(ValueError):
        coarse_fields(fr, 1.0, kernel="tophat")
