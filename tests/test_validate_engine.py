"""Slow validation of the regular-cell engine against the paper and our protocol claims.

Run with `make validate` (pytest -m validate); each test takes minutes on 2 cores.
"""

import numpy as np
import pytest
from scipy.stats import ks_2samp

from epifinger.analysis.criteria import C1_ASPECT, C1_LENGTH
from epifinger.analysis.frames import open_trajectory
from epifinger.analysis.front import analyze_front
from epifinger.io.checkpoint import load_state
from epifinger.io.config import load
from epifinger.runner import prepare, run

pytestmark = pytest.mark.validate


def test_protocols_agree_at_the_papers_rates(tmp_path):
    """40 x 15 strip (docs/MODEL.md), Table S1 rates, dt = 0.005, three seeds of each protocol:
    the same density and cell-length distribution within the paper protocol's own spread."""
    base = ["box.width=40.0", "box.height=20.0", "box.strip_height=15.0",
            "prepare.output_interval=100.0", "output.checkpoint_interval=1000.0"]
    rho = {"fill": [], "proliferate": []}
    lengths = {"fill": [], "proliferate": []}
    for proto in rho:
        for seed in (1, 2, 3):
            cfg = load("paper", base + [f'prepare.protocol="{proto}"', f"run.seed={seed}"])
            d = tmp_path / f"{proto}{seed}"
            assert prepare(cfg, d, quiet=True).exit_reason == "completed"
            s, _ = load_state(d / "strip.npz")
            rho[proto].append(s.n_cells / (40.0 * 15.0))
            lengths[proto].append(s.clen[: s.n_cells].copy())
    # the paper's protocol itself varies from seed to seed (it stops on a noisy growth rate,
    # docs/PROTOCOLS.md): compare seed averages, and each fill strip with the pooled strips
    per_seed = {k: ([np.mean(x) for x in v], [np.std(x) for x in v]) for k, v in lengths.items()}
    pooled = np.concatenate(lengths["proliferate"])
    ks = [ks_2samp(x, pooled).pvalue for x in lengths["fill"]]
    print(f"\nprotocols: density {rho}, mean length and sd {per_seed}, KS p {ks}")
    assert np.mean(rho["proliferate"]) == pytest.approx(np.mean(rho["fill"]), rel=0.05), rho
    assert (np.median(per_seed["proliferate"][0])
            == pytest.approx(np.median(per_seed["fill"][0]), rel=0.03)), per_seed
    assert (np.median(per_seed["proliferate"][1])
            == pytest.approx(np.median(per_seed["fill"][1]), rel=0.2)), per_seed
    assert all(p > 0.01 for p in ks), ks


def test_C2_no_leader_gives_a_flat_front(tmp_path):
    """CLAIMS C2 over 5 seeds: no finger-sized protrusion at t = 610 and std(h) <= 3 l0."""
    strip = tmp_path / "strip"
    prepare(load("periodic"), strip, quiet=True)
    stds = []
    for seed in range(1, 6):
        d = tmp_path / f"s{seed}"
        cfg = load("periodic", [f"run.seed={seed}", "output.interval=61.0"])
        assert run(cfg, d, from_dir=strip, quiet=True).exit_reason == "completed"
        traj = open_trajectory(d)
        fr = traj.at(610.0)
        front = analyze_front(fr, require_leader=False)
        big = [f for f in front.fingers
               if f.length >= C1_LENGTH and f.length >= C1_ASPECT * f.width]
        print(f"\nC2 seed {seed}: std(h) {front.front_std:.2f}, longest bump "
              f"{max((f.length for f in front.fingers), default=0.0):.1f} l0")
        assert not big, [(f.length, f.width) for f in big]
        stds.append(front.front_std)
    assert np.median(stds) <= 3.0, stds
