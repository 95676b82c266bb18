"""Both ways of preparing a strip give the same density and cell-length distribution.

The paper preset on the 40 x 15 test strip of docs/MODEL.md at the paper's division rate, with
dt = 0.01 (docs/TIMESTEP.md: within the errors of 0.005) so that proliferation takes about half
a minute.  `make validate` repeats the comparison over seeds at dt = 0.005.
"""

import numpy as np
import pytest
from scipy.stats import ks_2samp

from epifinger.io.checkpoint import load_state
from epifinger.io.config import load
from epifinger.protocols import cell_lengths, initial_state
from epifinger.runner import prepare

STRIP = ["box.width=40.0", "box.height=20.0", "box.strip_height=15.0", "run.dt=0.01",
         "prepare.output_interval=100.0", "output.checkpoint_interval=1000.0"]
AREA = 40.0 * 15.0


@pytest.fixture(scope="module")
def strips(tmp_path_factory):
    """Prepared strips by both protocols: {protocol: (config, state, meta)}."""
    out = {}
    for proto in ("fill", "proliferate"):
        cfg = load("paper", STRIP + [f'prepare.protocol="{proto}"'])
        folder = tmp_path_factory.mktemp(proto) / "strip"
        res = prepare(cfg, folder, quiet=True)
        assert res.exit_reason == "completed"
        s, meta = load_state(folder / "strip.npz")
        out[proto] = (cfg, s, meta)
    return out


def _density_and_lengths(strip):
    _, s, _ = strip
    return s.n_cells / AREA, s.clen[: s.n_cells].copy()


def test_fill_and_proliferate_give_the_same_strip(strips):
    rho_f, l_f = _density_and_lengths(strips["fill"])
    rho_p, l_p = _density_and_lengths(strips["proliferate"])
    assert rho_p == pytest.approx(rho_f, rel=0.08)
    assert np.mean(l_p) == pytest.approx(np.mean(l_f), rel=0.05)
    assert np.std(l_p) == pytest.approx(np.std(l_f), rel=0.25)
    assert ks_2samp(l_f, l_p).pvalue > 0.01


def _stopped_at_the_first_steady_window(counts, p):
    """``counts``: the cell counts at the ends of the steady windows (the first where they
    start).  True if the averaged growth fell to ``steady_tol`` at the last and at no window
    end before it."""
    k = p.steady_windows
    steady = [counts[i] <= counts[i - k] * (1 + p.steady_tol) ** k
              for i in range(max(2, k), len(counts))]
    return bool(steady) and steady[-1] and not any(steady[:-1])


def test_proliferation_stops_when_its_averaged_growth_stalls(strips):
    cfg, s, meta = strips["proliferate"]
    p = cfg.prepare
    counts = meta["counts"]  # at 0, 1, 2, ... windows
    assert counts[0] < 0.1 * counts[-1]  # it really grew from the seed
    assert _stopped_at_the_first_steady_window(counts, p)
    assert meta["origin_step"] == (len(counts) - 1) * round(p.steady_window / cfg.run.dt)
    assert s.n_cells == counts[-1]


def test_fill_grows_relaxes_and_stops_when_steady(strips):
    cfg, s, meta = strips["fill"]
    p, dt = cfg.prepare, cfg.run.dt
    growth = meta["growth_counts"]  # one per frame until it held the target
    target = round(p.density * AREA)
    assert growth[0] == round(p.start_density * AREA)
    assert growth[-1] >= target and all(c < target for c in growth[:-1])
    assert growth[-1] - growth[0] > 0.25 * growth[0]  # the boosted growth
    assert meta["grown_step"] == (len(growth) - 1) * round(p.output_interval / dt)
    # the windows start relax_time after the growth, and it stopped at the first steady one
    counts = meta["counts"]
    assert _stopped_at_the_first_steady_window(counts, p)
    start = meta["grown_step"] + round(p.relax_time / dt)
    assert meta["origin_step"] == start + (len(counts) - 1) * round(p.steady_window / dt)
    assert s.n_cells == counts[-1]


def test_the_seed_block_does_not_depend_on_the_fills_target():
    def seed_block(*extra):
        cfg = load("paper", STRIP + ['prepare.protocol="proliferate"', *extra])
        p = cfg.prepare
        expect = round(p.seed_density * p.seed_width * p.seed_height)
        return initial_state(cfg, np.random.default_rng(1)).n_cells, expect

    n, expect = seed_block("prepare.density=0.5")
    assert n == expect and seed_block("prepare.density=0.9")[0] == n
    n, expect = seed_block("prepare.seed_density=0.5")
    assert n == expect < seed_block()[0]


def test_fill_without_the_steady_windows_stops_after_relax_time(tmp_path):
    cfg = load("paper", ["box.width=12.0", "box.height=14.0", "box.strip_height=8.0",
                         "run.dt=0.01", "cell.k_div=0.05", "prepare.relax_time=30.0",
                         "prepare.output_interval=10.0", "prepare.fill_until_steady=false",
                         'prepare.protocol="fill"'])
    prepare(cfg, tmp_path / "strip", quiet=True)
    _, meta = load_state(tmp_path / "strip" / "strip.npz")
    assert meta["grown_step"] > 0
    assert meta["origin_step"] == meta["grown_step"] + round(30.0 / 0.01)


def test_cell_lengths_follow_the_requested_distribution():
    rng = np.random.default_rng(3)
    l = cell_lengths(20000, 0.67, 0.14, "normal", rng)
    assert abs(l.mean() - 0.67) < 0.005
    assert 0.13 < l.std() < 0.14  # truncation at 2.5 sigma trims 1.2 % of the tails
    assert l.min() >= 0.67 - 2.5 * 0.14 and l.max() <= 0.67 + 2.5 * 0.14
    u = cell_lengths(20000, 0.63, 0.15, "uniform", rng)
    assert u.min() >= 0.48 and u.max() <= 0.78 and abs(u.std() - 0.15 / 3 ** 0.5) < 0.003
    assert np.all(cell_lengths(5, 0.6, 0.0, "normal", rng) == 0.6)
