"""Both ways of preparing a strip give the same density and cell-length distribution."""

import numpy as np
import pytest
from scipy.stats import ks_2samp

from epifinger.io.checkpoint import load_state
from epifinger.io.config import load
from epifinger.runner import prepare

# divisions 25x faster than the paper's so that proliferation finishes in seconds; both
# protocols share every parameter and the steady-state criterion
FAST = ["box.width=24.0", "box.height=16.0", "box.strip_height=12.0", "cell.k_div=0.05",
        "run.dt=0.01", "prepare.steady_window=200.0", "prepare.steady_tol=0.01",
        "prepare.relax_time=200.0", "prepare.output_interval=50.0"]


def _strip(tmp_path, protocol, *extra):
    cfg = load("demo", FAST + [f'prepare.protocol="{protocol}"', *extra])
    res = prepare(cfg, tmp_path / protocol, quiet=True)
    assert res.exit_reason == "completed"
    s, meta = load_state(tmp_path / protocol / "strip.npz")
    n = s.n_cells
    area = cfg.box.width * cfg.box.strip_height
    return n / area, s.clen[:n].copy(), meta


def test_fill_and_proliferate_give_the_same_strip(tmp_path):
    rho_f, l_f, m_f = _strip(tmp_path, "fill")
    rho_p, l_p, m_p = _strip(tmp_path, "proliferate", "prepare.seed_width=4.0",
                             "prepare.seed_height=4.0")
    assert m_p["counts"][0] < 0.1 * m_p["counts"][-1]  # proliferation really grew the strip
    assert rho_p == pytest.approx(rho_f, rel=0.08)
    assert np.mean(l_p) == pytest.approx(np.mean(l_f), rel=0.05)
    assert ks_2samp(l_f, l_p).pvalue > 0.01


def test_steady_criterion_stops_when_growth_stalls(tmp_path):
    rho, _, meta = _strip(tmp_path, "fill")
    counts = meta["counts"]
    assert (counts[-1] - counts[-2]) <= 0.01 * counts[-2]
    assert all((b - a) > 0.01 * a for a, b in zip(counts[:-2], counts[1:-1])) or len(counts) == 3
