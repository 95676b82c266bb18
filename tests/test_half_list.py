"""engine.pair_list = "half": each pair once over a half list (issue 32, part 3).

The half list sums the same pair forces in another order, so it agrees with the full list
(the default, whose trajectories the other tests keep byte-identical) to round-off, not
bitwise; its own results are bitwise independent of the thread count and of a restart.
"""

import numba
import numpy as np
import pytest

from epifinger.runner import resume, run
from epifinger.state import BOUNDARY, I_SORTED, LEADER

from helpers import config, reference_forces, tissue
from test_restart import assert_same_state, assert_same_trajectory, small_cfg

DENSE = {"box": {"width": 14.0, "height": 14.0, "strip_height": 10.0}}


def _pair(periodic=False, **sections):
    """The same dense random tissue (overlapping cells, motile and not) under each list."""
    out = []
    for pl in ("full", "half"):
        box = dict(DENSE["box"], periodic_x=periodic)
        # the step limit off: on this unrelaxed tissue it would shorten the fastest moves
        cfg = config(box=box, engine={"pair_list": pl, "step_limit": 0.0}, **sections)
        sim = tissue(cfg, 0.0, 0.0, 14.0, 10.0, seed=7)
        sim.sort_cells()
        s = sim.state
        s.motile[: sim.n_cells : 3] = 1
        s.front[: sim.n_cells : 2] = 1
        out.append((cfg, sim))
    assert out[1][1].kernels.half and not out[0][1].kernels.half
    return out


@pytest.mark.parametrize("periodic", [False, True])
def test_half_list_forces_match_the_full_list_and_the_reference(periodic):
    (cfg, full), (_, half) = _pair(periodic)
    F, m, v = reference_forces(cfg, half)
    for sim in (full, half):
        sim.advance(1)
    n = half.state.n_elements
    for key in ("T", "m", "v"):
        a, b = getattr(full.state, key)[:n], getattr(half.state, key)[:n]
        scale = np.abs(a).max()
        assert np.abs(a - b).max() <= 1e-12 * scale, key
    np.testing.assert_allclose(half.state.T[:n], F, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(half.state.m[:n], m, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(half.state.v[:n], v, rtol=1e-9, atol=1e-10)


def test_half_list_matches_the_full_list_with_every_cell_type_and_graded_adhesion():
    """Leaders, boundary cells and graded g (the f_adh and f_adh_g tables of the pair law)."""
    (_, full), (_, half) = _pair(graded={"enabled": True}, leader={"enabled": True},
                                 boundary={"enabled": True}, run={"dt": 0.0005})
    for sim in (full, half):
        s, nc = sim.state, sim.n_cells
        r = np.random.default_rng(2)
        s.ctype[:nc] = r.choice([0, BOUNDARY, LEADER], nc, p=[0.6, 0.3, 0.1])
        g = r.uniform(0, 1, 2 * nc)
        g[np.repeat(s.ctype[:nc] == LEADER, 2)] = 0.0
        s.g[: 2 * nc] = g
        sim.advance(1)
    n = half.state.n_elements
    for key in ("T", "m", "v"):
        a, b = getattr(full.state, key)[:n], getattr(half.state, key)[:n]
        assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max(), key


def test_half_list_spilled_pairs_and_a_shuffled_order():
    """Cells in random order (as after many divisions): most pairs reach beyond the next chunk
    and go through the spill rows, which start too small (the engine enlarges them)."""
    cfg = config(box={"width": 60.0, "height": 22.0, "strip_height": 21.0},
                 engine={"pair_list": "half"})
    sim = tissue(cfg, 0.0, 0.0, 60.0, 20.0, seed=5)
    assert sim.state.n_elements > 2048  # several chunks
    sim.state.permute_cells(np.random.default_rng(0).permutation(sim.n_cells))
    sim.state.ints[I_SORTED] = sim.step  # the sort due at this step counts as done
    sim.state.motile[: sim.n_cells : 2] = 1
    sim._pair_scratch(len(sim.state.x), spill=1)
    F, m, v = reference_forces(cfg, sim)
    sim.advance(1)
    assert sim.pover.shape[1] > 1  # the spill rows were enlarged
    n = sim.state.n_elements
    np.testing.assert_allclose(sim.state.T[:n], F, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(sim.state.m[:n], m, rtol=1e-9, atol=1e-12)
    assert not sim.pacc.any()  # the sums are cleared for the next pass


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
def test_half_list_one_thread_equals_two_threads_bitwise_with_every_phenotype_rule():
    from epifinger.engine import SERIAL_BELOW
    cfg = config(box={"width": 60.0, "height": 90.0, "strip_height": 89.0},
                 cell={"k_div": 0.1, "k_plus": 1.0, "R_div": 0.6},
                 leader={"enabled": True, "selection_rate": 50.0, "side_margin": 3.0,
                         "exclusion_radius": 10.0, "max_leaders": 0},
                 graded={"enabled": True}, boundary={"enabled": True, "interval": 0.05},
                 cable={"enabled": True}, run={"dt": 0.002}, engine={"pair_list": "half"})
    sims = [tissue(cfg, 0.0, 0.0, 60.0, 60.0, seed=4, threads=t, wall_top=False) for t in (1, 2)]
    assert sims[0].state.n_elements > SERIAL_BELOW
    assert sims[1].kernels.parallel and sims[1].kernels.half
    for s in sims:
        s.advance(300)
    a, b = sims[0].state.to_arrays(), sims[1].state.to_arrays()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_half_list_run_resumed_from_its_checkpoint_is_bitwise_the_whole_run(tmp_path):
    cfg = small_cfg("engine.pair_list=half")
    whole = run(cfg, tmp_path / "whole", quiet=True)
    assert whole.exit_reason == "completed" and whole.cells_end > whole.cells_start
    part = run(cfg.replace(run={"until": 3.0}), tmp_path / "part", quiet=True)
    assert part.exit_reason == "completed"
    assert resume(tmp_path / "part", until=6.0, quiet=True).exit_reason == "completed"
    assert_same_state(tmp_path / "whole", tmp_path / "part")
    assert_same_trajectory(tmp_path / "whole" / "trajectory.gsd",
                           tmp_path / "part" / "trajectory.gsd")
