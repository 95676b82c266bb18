"""Both ways of preparing a strip give the same density and cell-length distribution.

The paper preset on the 40 x 15 strip of MODEL_NOTES at the paper's division rate, with
dt = 0.01 (docs/TIMESTEP.md: within the errors of 0.005) so that proliferation takes about half
a minute.  `make validate` repeats the comparison over seeds at dt = 0.005.
"""

import numpy as np
import pytest
from scipy.stats import ks_2samp

from epifinger.io.checkpoint import load_state
from epifinger.io.config import load
from epifinger.protocols import cell_lengths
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


def test_proliferation_stops_when_its_averaged_growth_stalls(strips):
    cfg, _, meta = strips["proliferate"]
    p = cfg.prepare
    counts = meta["counts"]
    k = p.steady_windows
    assert counts[0] < 0.1 * counts[-1]  # it really grew from the seed
    grew = [counts[i] > counts[i - k] * (1 + p.steady_tol) ** k
            for i in range(k, len(counts))]
    assert grew[-1] is False and all(grew[:-1]), counts  # stopped at the first steady window
    assert meta["origin_step"] == (len(counts) - 1) * round(p.steady_window / cfg.run.dt)


def test_fill_grows_to_the_density_then_relaxes_for_relax_time(strips):
    cfg, s, meta = strips["fill"]
    p = cfg.prepare
    counts = meta["counts"]  # one per frame (prepare.output_interval < relax_time)
    every = round(p.output_interval / cfg.run.dt)
    target = round(p.density * AREA)
    assert counts[0] == round(p.start_density * AREA)
    grown = meta["grown_step"] // every  # the first frame that held the target
    assert counts[grown] >= target and all(c < target for c in counts[:grown])
    relax = round(p.relax_time / cfg.run.dt)
    assert meta["grown_step"] + relax <= meta["origin_step"] < meta["grown_step"] + relax + every
    # the growth ran growth_boost times faster than the model's rate would: in the relaxation
    # that follows, at the model's rate, the count hardly moves
    assert s.n_cells <= 1.03 * counts[grown]
    assert counts[grown] - counts[0] > 0.3 * counts[0]


def test_cell_lengths_follow_the_requested_distribution():
    rng = np.random.default_rng(3)
    l = cell_lengths(20000, 0.67, 0.14, "normal", rng)
    assert abs(l.mean() - 0.67) < 0.005
    assert 0.13 < l.std() < 0.14  # truncation at 2.5 sigma trims 1.2 % of the tails
    assert l.min() >= 0.67 - 2.5 * 0.14 and l.max() <= 0.67 + 2.5 * 0.14
    u = cell_lengths(20000, 0.63, 0.15, "uniform", rng)
    assert u.min() >= 0.48 and u.max() <= 0.78 and abs(u.std() - 0.15 / 3 ** 0.5) < 0.003
    assert np.all(cell_lengths(5, 0.6, 0.0, "normal", rng) == 0.6)
