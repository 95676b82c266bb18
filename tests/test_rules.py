"""Rules as terms: a rule of one's own plugs in by registration, each force law is the one the
step evaluates, and the package's import graph keeps step/ below rules/."""

import ast
import copy
import dataclasses
from pathlib import Path

import numpy as np
import pytest
from numba import njit

from epifinger.engine import Simulation
from epifinger.rules import adhesion, cable, core, intracellular, walls
from epifinger.step import laws, terms
from epifinger.state import BOUNDARY

import drift_rule
from helpers import config, tissue

SRC = Path(__file__).parent.parent / "src" / "epifinger"


def _box():
    return config(box={"width": 12.0, "height": 12.0, "strip_height": 8.0})


def _pair(cfg, rules=None, links=False, squeeze=False):
    """A tissue touching the walls, and a Simulation of the same state with ``rules``; with
    ``squeeze``, every third cell pressed to 0.1-0.3 l0 (inside the hard core)."""
    a = tissue(cfg, 0.0, 0.0, 12.0, 8.0, seed=3)
    a.state.motile[: a.n_cells : 3] = 1
    if squeeze:
        s = a.state
        half = 0.5 * np.random.default_rng(2).uniform(0.1, 0.3, s.n_cells)
        for c in range(0, s.n_cells, 3):
            mid = 0.5 * (s.x[2 * c] + s.x[2 * c + 1])
            u = (s.x[2 * c + 1] - s.x[2 * c]) / np.hypot(*(s.x[2 * c + 1] - s.x[2 * c]))
            s.x[2 * c], s.x[2 * c + 1] = mid - half[c] * u, mid + half[c] * u
        a.refresh()
    if links:  # element 1 linked to its nearest element of another cell (both boundary)
        s = a.state
        x = s.x[: s.n_elements]
        d = np.hypot(*(x - x[1]).T)
        d[:2] = np.inf
        k = int(np.argmin(d))
        s.ctype[[0, k // 2]] = BOUNDARY
        s.links[1, 0], s.links[k, 0] = k, 1
    b = Simulation(cfg, copy.deepcopy(a.state), copy.deepcopy(a.rng), threads=1, rules=rules)
    for s in (a, b):
        s.update_phenotypes(boundary=False, cable=False)  # the neighbour list
    return a, b


def _forces(sim, late=False):
    st = sim.state.arrays()
    n = sim.state.n_elements
    sim._serial.force_pass(sim.P, sim.tables, sim.R, st, sim.scratch(), n)
    if late:
        sim._serial.late_pass(sim.P, sim.tables, sim.R, st, n)
    s = sim.state
    return s.T[:n].copy(), s.m[:n].copy(), s.v[:n].copy()


# --------------------------------------------------------------------------- a rule of one's own
@pytest.fixture
def drift():
    terms.register(drift_rule.RULE)
    yield drift_rule.RULE
    terms.unregister("drift")


def test_a_registered_rule_adds_its_term_to_the_step(drift):
    cfg = _box()
    base = tuple(r for r in terms.registered() if r.name != "drift")
    a, b = _pair(cfg, rules=base)  # a: the registered rules (with the drift), b: without
    assert [r.name for r in a.rules][-1] == "drift" and "drift" not in a.rules[:-1]
    Ta, ma, va = _forces(a)
    Tb, mb, vb = _forces(b)
    # the drift is added last into F, bit for bit; the propulsion is untouched
    np.testing.assert_array_equal(Ta[:, 0], Tb[:, 0] + 0.25)
    np.testing.assert_array_equal(Ta[:, 1], Tb[:, 1] + (-0.125))
    np.testing.assert_array_equal(ma, mb)
    xi = cfg.cell.xi
    np.testing.assert_allclose(va - vb, np.broadcast_to(np.array([0.25, -0.125]) / xi, va.shape),
                               rtol=1e-9, atol=1e-12)
    # its parameters are the Simulation's, by name
    a.rule_params["drift"] = drift_rule.DriftParams(0.0, 0.0)
    T0, _, _ = _forces(a)
    np.testing.assert_array_equal(T0, Tb)
    # and it moves the tissue in whole steps
    a.rule_params["drift"] = drift_rule.parameters(cfg)
    n = a.state.n_elements
    x0 = a.state.x[:n].copy()
    a.advance(3)
    b.advance(3)
    assert not np.array_equal(a.state.x[:n], b.state.x[:n])
    assert (a.state.x[:n, 0] - x0[:, 0]).mean() > (b.state.x[:n, 0] - x0[:, 0]).mean()


def test_adding_a_rule_needs_no_edit_of_the_step_the_engine_or_the_runner():
    """The rule is one file outside the package; nothing of the package names it."""
    for p in SRC.rglob("*.py"):
        assert "drift" not in p.read_text(), p


def test_a_term_that_allocates_does_not_compile():
    """The term loops run without reference counting: a term that allocates is refused."""
    @njit(inline="always")
    def alloc_term(i, P, tab, st, own, sc, acc):
        return (acc[0] + np.zeros(1)[0], acc[1], acc[2], acc[3], acc[4], acc[5], acc[6],
                acc[7])

    rule = terms.Rule("alloc", force_terms=(alloc_term,), cacheable=False)
    cfg = _box()
    a, b = _pair(cfg, rules=(*terms.registered(), rule))
    with pytest.raises(Exception, match="Only accept returning of array passed"):
        _forces(b)
    _forces(a)  # the registered rules compile


# --------------------------------------------------------------------------- the laws
def _double(fn, nargs):
    if nargs == 3:
        return njit(inline="always")(lambda a, b, c: 2.0 * fn(a, b, c))
    if nargs == 5:
        return njit(inline="always")(lambda a, b, c, d, e: 2.0 * fn(a, b, c, d, e))
    return njit(inline="always")(lambda a, b, c, d, e, f: 2.0 * fn(a, b, c, d, e, f))


LAWS = {  # law: (rule, its term, the law's name in the term's module, arguments, late)
    "pair": ("adhesion", adhesion.pair_term, "pair_force_scaled", laws.pair_force_scaled, 5,
             False),
    "intracellular": ("intracellular", intracellular.intracellular_term,
                      "intracellular_force_inv", laws.intracellular_force_inv, 6, False),
    "wall": ("walls", walls.wall_term, "wall_force", laws.wall_force, 3, False),
    "cable": ("cable", cable.cable_term, "cable_force", laws.cable_force, 6, True),
    "core": ("core", core.core_term, "core_force", laws.core_force, 3, False),
    "core_length": ("core", core.core_term, "core_length", laws.core_length, 6, False),
}


@pytest.mark.parametrize("law", sorted(LAWS))
def test_changing_a_force_law_changes_the_step_forces(law):
    """A scaled copy of the law's function, given to its rule's term, scales what the step
    computes from it: the law in step/laws.py is the one the step evaluates."""
    name, term, glb, fn, nargs, late = LAWS[law]
    new = terms.rebind(term, **{glb: _double(fn, nargs)})
    field = "late_terms" if late else "force_terms"
    rules = tuple(dataclasses.replace(r, cacheable=False, **{field: (new,)})
                  if r.name == name else r for r in terms.registered())
    cfg = config(box={"width": 12.0, "height": 12.0, "strip_height": 8.0},
                 cable={"enabled": True})
    a, b = _pair(cfg, rules=rules, links=late, squeeze=law == "core")
    Ta, _, va = _forces(a, late)
    Tb, _, vb = _forces(b, late)
    changed = np.flatnonzero(np.any(Ta != Tb, axis=1))
    assert len(changed) > 0
    assert not np.array_equal(va, vb)
    if law == "wall":  # only the elements within the walls' range, and all those pushed
        x = a.state.x[: a.state.n_elements]
        r = cfg.wall.range
        near = (x[:, 0] < r) | (x[:, 0] > 12.0 - r) | (x[:, 1] < r) | (x[:, 1] > 8.0 - r)
        assert set(changed) <= set(np.flatnonzero(near))
    if law == "cable":  # the two linked elements, by the law's value once more
        ends = [1, int(a.state.links[1, 0])]
        assert set(changed) == set(ends)
        Tf, _, _ = _forces(a)  # the force pass alone: no cable
        np.testing.assert_allclose((Tb - Ta)[ends], (Ta - Tf)[ends], rtol=1e-9, atol=1e-12)
        assert np.abs(Ta - Tf)[ends].min() > 0
    if law == "core":  # only the squeezed cells' elements (the others are longer than l_core)
        short = np.flatnonzero(a.state.clen[: a.n_cells] < cfg.cell.l_core)
        assert set(changed) <= set(np.concatenate([2 * short, 2 * short + 1]))


# --------------------------------------------------------------------------- the import graph
def _imports(path: Path):
    tree = ast.parse(path.read_text())
    pkg = path.relative_to(SRC.parent).with_suffix("").parts[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[: len(pkg) - node.level + 1]
                yield ".".join(base + ((node.module,) if node.module else ()))
            else:
                yield node.module or ""
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield a.name


def test_step_imports_nothing_of_rules_and_rules_nothing_above_step():
    for p in (SRC / "step").glob("*.py"):
        for m in _imports(p):
            assert not m.startswith("epifinger.rules"), (p, m)
            assert not m.startswith("epifinger.engine"), (p, m)
    for p in (SRC / "rules").glob("*.py"):
        for m in _imports(p):
            if m.startswith("epifinger."):
                assert m.startswith(("epifinger.step", "epifinger.rules")), (p, m)
