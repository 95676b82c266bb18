"""Model and run parameters: frozen, validated dataclasses built from TOML, dicts or presets.

Every parameter carries its meaning, unit and allowed range as field metadata; validation, the
error messages, ``epifinger config`` (commented TOML) and the docstrings all read that one source.
Units are simulation units: length l0, time t0, force F0 (the unit of the propulsion m); see
``docs/MODEL.md``.  Defaults are the values of Table S1 of the paper unless a docstring says
otherwise.

Only this module and :mod:`epifinger.io.config` know about files; the engine receives a built
:class:`Config`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "ConfigError",
    "Config",
    "check_preparation",
    "RunParams",
    "BoxParams",
    "WallParams",
    "CellParams",
    "AdhesionParams",
    "LeaderParams",
    "GradedParams",
    "BoundaryParams",
    "CableParams",
    "PrepareParams",
    "OutputParams",
    "EngineParams",
    "AnalysisParams",
    "EventParams",
]


class ConfigError(ValueError):
    """A configuration value, key or file is invalid.  The message is one line for the user."""


def param(default, doc: str, unit: str = "", lo=None, hi=None, lo_open=False, hi_open=False,
          choices=None, paper: str = ""):
    """A dataclass field with its documentation and allowed range.

    Parameters
    ----------
    default : the default value; its Python type is the parameter's type.
    doc : meaning of the parameter.
    unit : unit in simulation units (``l0``, ``t0``, ``F0``), empty if dimensionless.
    lo, hi : bounds of the allowed range (None: unbounded); ``lo_open``/``hi_open`` exclude them.
    choices : allowed values for a string parameter.
    paper : the symbol of the parameter in the paper (Table S1), if any.
    """
    meta = dict(doc=doc, unit=unit, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open,
                choices=choices, paper=paper, type=type(default))
    return field(default=default, metadata=meta)


def _range_text(meta) -> str:
    if meta["choices"]:
        return "one of " + ", ".join(repr(c) for c in meta["choices"])
    t = meta["type"]
    if t is bool:
        return "true or false"
    lo, hi = meta["lo"], meta["hi"]
    kind = {int: "an integer", float: "a number"}.get(t, t.__name__)
    if lo is None and hi is None:
        return kind
    parts = []
    if lo is not None:
        parts.append(f"{'>' if meta['lo_open'] else '>='} {lo}")
    if hi is not None:
        parts.append(f"{'<' if meta['hi_open'] else '<='} {hi}")
    return f"{kind} {' and '.join(parts)}"


def _check_value(section: str, name: str, value, meta):
    key = f"{section}.{name}"
    t = meta["type"]
    if t is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key} = {value!r}: must be true or false")
        return value
    if t is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise ConfigError(f"{key} = {value!r}: must be {_range_text(meta)}")
    elif t is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key} = {value!r}: must be {_range_text(meta)}")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{key} = {value!r}: must be a finite number")
    elif t is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key} = {value!r}: must be {_range_text(meta)}")
        if meta["choices"] and value not in meta["choices"]:
            raise ConfigError(f"{key} = {value!r}: must be {_range_text(meta)}")
        return value
    lo, hi = meta["lo"], meta["hi"]
    bad = (lo is not None and (value < lo or (meta["lo_open"] and value == lo))) or (
        hi is not None and (value > hi or (meta["hi_open"] and value == hi)))
    if bad:
        raise ConfigError(f"{key} = {value!r} is out of range: must be {_range_text(meta)}")
    return value


class _Section:
    """Base of every parameter section: validates its fields when built."""

    _name = ""

    def __post_init__(self):
        for f in dataclasses.fields(self):
            v = _check_value(self._name, f.name, getattr(self, f.name), f.metadata)
            object.__setattr__(self, f.name, v)
        self._check()

    def _check(self):
        """Cross-field checks of a section; override."""

    @classmethod
    def from_dict(cls, d: dict[str, Any]):
        if not isinstance(d, dict):
            raise ConfigError(f"[{cls._name}] must be a table of keys")
        names = {f.name for f in dataclasses.fields(cls)}
        for k in d:
            if k not in names:
                raise ConfigError(
                    f"unknown key {cls._name}.{k}; allowed keys in [{cls._name}]: "
                    + ", ".join(sorted(names)))
        return cls(**d)

    def to_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def _document(cls):
    """Write the numpydoc ``Attributes`` section of a parameter class from its metadata."""
    lines = [(cls.__doc__ or "").rstrip(), "", "Attributes", "----------"]
    for f in dataclasses.fields(cls):
        m = f.metadata
        unit = f" [{m['unit']}]" if m["unit"] else ""
        sym = f" (paper: {m['paper']})" if m["paper"] else ""
        lines.append(f"{f.name} : {m['type'].__name__}, default {f.default!r}")
        lines.append(f"    {m['doc']}{unit}{sym}. Allowed: {_range_text(m)}.")
    cls.__doc__ = "\n".join(lines)
    return cls


def section(name):
    def wrap(cls):
        cls = dataclass(frozen=True)(cls)
        cls._name = name
        return _document(cls)
    return wrap


@section("run")
class RunParams(_Section):
    """What to run: seed, time step, end time."""

    seed: int = param(1, "seed of the run's numpy.random.Generator", lo=0)
    dt: float = param(0.005, "time step of the explicit Euler scheme (docs/TIMESTEP.md)", "t0",
                      lo=0.0, lo_open=True, hi=0.1)
    until: float = param(100.0, "end time of the run, counted from the release of the upper wall",
                         "t0", lo=0.0, lo_open=True)


@section("box")
class BoxParams(_Section):
    """The simulation box: x in [0, width], y in [0, height]; the strip lies on the bottom wall."""

    width: float = param(40.0, "box width (x)", "l0", lo=4.2)
    height: float = param(60.0, "box height (y); the region above the strip is open space for "
                          "fingers after release", "l0", lo=4.2)
    strip_height: float = param(15.0, "position of the upper wall before release (the strip's "
                                "height)", "l0", lo=1.0)
    periodic_x: bool = param(False, "periodic side boundaries instead of side walls")

    def _check(self):
        if self.strip_height >= self.height:
            raise ConfigError(f"box.strip_height = {self.strip_height} must be < box.height = "
                              f"{self.height}")


@section("wall")
class WallParams(_Section):
    """Soft repulsive walls: F = stiffness * (range - d) for an element at distance d < range."""

    stiffness: float = param(10.0, "wall stiffness", "F0/l0", lo=0.0, lo_open=True)
    range: float = param(0.5, "range of the wall force", "l0", lo=0.0, lo_open=True, hi=1.0)


@section("cell")
class CellParams(_Section):
    """Regular cells: propulsion, intracellular force, friction, motility switching, division."""

    m_front_motile: float = param(1.5, "propulsion of the front element of a motile cell", "F0",
                                  lo=0.0, paper="m_f (motile)")
    m_front_nonmotile: float = param(1.3, "propulsion of the front element of a non-motile cell",
                                     "F0", lo=0.0, paper="m_f (non-motile)")
    m_rear: float = param(1.3, "propulsion of the rear element", "F0", lo=0.0, paper="m_r")
    f_exp: float = param(0.02, "intracellular expansion coefficient", "F0 l0", lo=0.0,
                         paper="f_exp")
    f_contr: float = param(0.9, "intracellular contraction coefficient of a regular cell", "F0",
                           lo=0.0, paper="f_contr^0")
    R_contr: float = param(2.5, "maximum length of the intracellular contraction (the force "
                           "diverges there)", "l0", lo=0.0, lo_open=True, paper="R_contr")
    contraction_cap: float = param(0.98, "the intracellular force is evaluated at "
                                   "min(l, contraction_cap * R_contr); a cell reaching R_contr "
                                   "stops the run", lo=0.5, hi=1.0, hi_open=True)
    xi: float = param(3.0, "substrate friction of a regular element", "F0 t0/l0", lo=0.0,
                      lo_open=True, paper="xi")
    k_plus: float = param(0.1, "rate of switching from non-motile to motile", "1/t0", lo=0.0,
                          paper="k_+")
    k_minus0: float = param(0.1, "rate of switching from motile to non-motile at zero velocity "
                            "memory", "1/t0", lo=0.0, paper="k_-^0")
    c_trans: float = param(5.0, "alignment factor of the motile-to-non-motile rate, "
                           "k_- = k_-^0 exp(-c_trans v_m.r)", lo=0.0, paper="c_trans")
    t_relax: float = param(50.0, "time constant of the velocity memory v_m", "t0", lo=0.0,
                           lo_open=True, paper="t_relax")
    R_div: float = param(0.9, "length above which a regular cell may divide", "l0", lo=0.0,
                         lo_open=True, paper="R_div^0")
    k_div: float = param(0.002, "division rate of a cell longer than its threshold", "1/t0",
                         lo=0.0, paper="k_div")
    division_radius: float = param(0.5, "outer radius of the annulus around each old element in "
                                   "which its new partner is placed at division", "l0", lo=0.0,
                                   lo_open=True, hi=0.5)
    division_min_radius: float = param(0.45, "inner radius of that annulus (a daughter born with "
                                       "l ~ 0 would be thrown apart by f_exp / l; at least "
                                       "l_core with the core on)", "l0", lo=0.0)
    core: str = param("linear", "hard core of a cell's two elements: none (the SI's intracellular "
                      "force alone, whose f_exp / l lets crowded cells collapse to ~0.01 l0), or "
                      "linear, k_core (l_c - l) added below the core length l_c (rules/core.py; "
                      "docs/MODEL.md, the hard core)",
                      choices=("none", "linear"))
    l_core: float = param(0.45, "length below which the linear core pushes the two elements "
                          "apart", "l0", lo=0.0, lo_open=True)
    core_scale: str = param("division", "the core length of a cell: fixed (l_core for every cell) "
                            "or division (l_core times the cell's division threshold over "
                            "R_div^0: a graded follower's 1 + R_div_ext g / R_div^0 times a "
                            "regular cell's, a leader's twice unless cell.l_core_leader "
                            "gives it one of its own)",
                            choices=("fixed", "division"))
    k_core: float = param(100.0, "stiffness of the linear core (300 blew up the demo at run.dt = "
                          "0.0025)", "F0/l0", lo=0.0, lo_open=True)
    l_core_leader: float = param(1.1, "a leader's core length (the larger cell): 0 (as "
                                 "cell.core_scale gives it: l_core, or 2 l_core with "
                                 "division) or a length of its own",
                                 "l0", lo=0.0)

    def _check(self):
        r_max = type(self).__dataclass_fields__["division_radius"].metadata["hi"]
        if self.core == "linear" and self.l_core >= r_max:
            raise ConfigError(
                f"cell.l_core = {self.l_core} must be < {r_max:g} with cell.core = 'linear': "
                f"daughters are born between cell.division_min_radius >= l_core and "
                f"cell.division_radius <= {r_max:g}")
        if self.division_min_radius >= self.division_radius:
            raise ConfigError(f"cell.division_min_radius = {self.division_min_radius} must be < "
                              f"cell.division_radius = {self.division_radius}")
        if self.core == "linear" and self.division_min_radius < self.l_core:
            raise ConfigError(
                f"cell.division_min_radius = {self.division_min_radius} must be >= cell.l_core = "
                f"{self.l_core} with cell.core = 'linear': a daughter born inside the core is "
                f"thrown apart in one step (e.g. set cell.division_min_radius = {self.l_core} "
                f"and cell.division_radius = {min(0.5, self.l_core + 0.1):g})")


@section("adhesion")
class AdhesionParams(_Section):
    """Intercellular adhesion/repulsion F(r) = -A(B-r) + C(B-r)^3 for r < R_cc (B = R_cc)."""

    f_adh_rr: float = param(0.7, "maximum adhesion between two regular cells", "F0", lo=0.0,
                            paper="f_adh^max(00)")
    f_adh_rb: float = param(4.2, "maximum adhesion between a regular and a boundary cell", "F0",
                            lo=0.0, paper="f_adh^max(0b)")
    f_adh_bb: float = param(4.8, "maximum adhesion between two boundary cells", "F0", lo=0.0,
                            paper="f_adh^max(bb)")
    f_adh_leader: float = param(5.6, "maximum adhesion between a leader and any other cell", "F0",
                                lo=0.0, paper="f_adh^max(lx)")
    R_cc_factor: float = param(1.3, "R_cc = R_cc_factor * l (l: length of the longer cell), "
                               "also the contact-inhibition range R_inh", lo=0.0, lo_open=True,
                               paper="R_cc = 1.3 l")
    R_cc_min: float = param(0.7, "minimum interaction range (short cells)", "l0", lo=0.0,
                            lo_open=True, paper="R_cc^min")
    R_cc_max: float = param(1.1, "maximum interaction range (long cells)", "l0", lo=0.0,
                            lo_open=True, hi=3.0, paper="R_cc^max")
    R_rep_factor: float = param(0.75, "R_rep = R_rep_factor * R_cc, the zero of the force", lo=0.0,
                                lo_open=True, hi=1.0, hi_open=True, paper="R_rep = 0.75 R_cc")

    def _check(self):
        if self.R_cc_min > self.R_cc_max:
            raise ConfigError(f"adhesion.R_cc_min = {self.R_cc_min} must be <= adhesion.R_cc_max "
                              f"= {self.R_cc_max}")


@section("leader")
class LeaderParams(_Section):
    """Leader cells: selection at the front after release, eligibility every step, their values.

    A leader keeps g = 0 on its own elements: its friction, contraction and division threshold
    are the values below (Table S1), and its adhesion with any cell is adhesion.f_adh_leader.
    """

    enabled: bool = param(False, "select leader cells at the front after the release")
    m_max: float = param(3.5, "extra propulsion of both elements of a leader (contact-inhibited "
                         "like the rest of m); also the maximum of the graded pull", "F0",
                         lo=0.0, paper="m_max")
    f_contr: float = param(3.1, "intracellular contraction coefficient of a leader", "F0", lo=0.0,
                           paper="f_contr^l")
    xi: float = param(30.0, "substrate friction of a leader element", "F0 t0/l0", lo=0.0,
                      lo_open=True, paper="xi^l")
    R_div: float = param(1.8, "division threshold length of a leader", "l0", lo=0.0, lo_open=True,
                         paper="R_div^l")
    selection_rate: float = param(0.05, "rate at which one new leader is selected among the "
                                  "candidates while fewer than max_leaders exist", "1/t0",
                                  lo=0.0)
    max_leaders: int = param(3, "most leaders at one time (0: no limit but the exclusion "
                             "radius)", lo=0)
    exclusion_radius: float = param(40.0, "no new leader within this distance of a leader's "
                                    "centre", "l0", lo=0.0)
    side_margin: float = param(15.0, "no leader selected within this distance of a side wall "
                               "(cells climb the walls; ignored with periodic sides)", "l0",
                               lo=0.0)
    start_time: float = param(0.0, "selection starts this long after the release", "t0", lo=0.0)
    R_nei: float = param(2.0, "radius of the half-disks in which the eligibility counts other "
                         "cells' elements (around the leader's centre)", "l0", lo=0.0,
                         lo_open=True, hi=5.0, paper="R_nei")
    min_behind: int = param(6, "a leader with fewer other-cell elements behind it is detached "
                            "and demoted", lo=0, paper="6")
    max_front: int = param(6, "a leader with more other-cell elements in front of it is no "
                           "longer leading and demoted", lo=0, paper="6")
    candidate_max_front: int = param(1, "a candidate (a front cell facing open space) has at "
                                     "most this many other-cell elements in the upper "
                                     "half-disk, and passes the eligibility test", lo=0)
    direction: str = param("normal", "what 'in front' means for the eligibility: normal (+y, the "
                           "front's normal), velocity (the leader's velocity memory, +y while "
                           "it is zero) or polarity (rear to front element)",
                           choices=("normal", "velocity", "polarity"))


@section("graded")
class GradedParams(_Section):
    """Graded (follower) behaviour around a leader: g(d) from 1 at the leader to 0 at R_LC.

    g(d) = (exp(-D d / R_LC) - exp(-D)) / (1 - exp(-D)) for d < R_LC, with d the distance of an
    element to the nearest leader's centre (largest g over several leaders).  Friction uses the
    element's g, contraction and division threshold the mean g of the cell's two elements,
    adhesion the mean g of the pair (not for a pair with a leader: f_adh_leader).
    """

    enabled: bool = param(False, "graded followers around every leader")
    D: float = param(4.0, "decay rate of the graded profile", lo=0.0, lo_open=True, paper="D")
    R_LC: float = param(20.0, "range of the leader's effect", "l0", lo=0.0, lo_open=True,
                        hi=60.0, paper="R_LC")
    f_contr_ext: float = param(2.2, "additional contraction coefficient at g = 1", "F0", lo=0.0,
                               paper="f_contr^ext")
    f_adh_ext: float = param(4.2, "additional maximum adhesion at g = 1 (pair: mean of g)", "F0",
                             lo=0.0, paper="f_adh^max(ext)")
    R_div_ext: float = param(0.9, "additional division threshold at g = 1", "l0", lo=0.0,
                             paper="R_div^ext")
    xi_ext: float = param(27.0, "additional friction at g = 1", "F0 t0/l0", lo=0.0,
                          paper="xi^ext")
    relax_time: float = param(1.0, "g of an element relaxes toward g(d) with this time constant "
                              "(0: at once, the literal reading); a demoted or removed leader "
                              "starts from g = 1 (its own friction, contraction and division "
                              "threshold) and relaxes too, so its and its followers' friction "
                              "does not drop tenfold in one step (an unstable step otherwise)",
                              "t0", lo=0.0)
    pull: str = param("cell", "the extra propulsion m_max g toward the leader: cell (a force per "
                      "cell, split over its two elements: m_max g / 2 each) or element (the "
                      "literal reading: m_max g on every element)", choices=("cell", "element"))
    rule: str = param("added", "how g raises a follower's contraction and pair adhesion: added "
                      "(the SI's increments f_contr_ext g and f_adh_ext mean(g) on top of the "
                      "cell's own base value, boundary cells included: a boundary pair reaches "
                      "4.8 + 4.2 = 9.0) or interpolate (from the cell's own base value to the "
                      "value of a regular follower at g = 1, f_contr + f_contr_ext and "
                      "f_adh_rr + f_adh_ext, so no follower exceeds it)",
                      choices=("added", "interpolate"))
    leader_daughter_g: str = param("copy", "the g a leader's regular daughter starts from: copy "
                                   "(the leader's table value g = 0, as every daughter copies "
                                   "its mother's: its friction starts at xi and rises with "
                                   "relax_time toward the graded value) or one (g = 1, as a "
                                   "demoted leader starts, then relaxes toward the graded "
                                   "value)", choices=("copy", "one"))


@section("boundary")
class BoundaryParams(_Section):
    """Boundary cells: detected from the quadrant counts of their elements' neighbours.

    An element counts the other cells' elements within R_nei in the quadrants NE, SE, SW, NW.
    Its cell becomes a boundary cell if one quadrant holds at least entry_one fewer than the
    mean of the other three, or two adjacent quadrants at least entry_two fewer than the other
    two, and each deficient quadrant holds at most max_deficient (the guard against creep into
    the bulk; -1: the literal rule).  How a boundary cell reverts is ``exit_rule``: entry_lost
    (default) as soon as none of its elements passes the entry test; balanced (the SI's rule)
    only when one of its elements is balanced (every quadrant within exit_balance of the mean
    of the others), so in between it keeps its state.  The open side (max_deficient_open >= 0):
    where the ring from R_nei to 2 R_nei beyond two adjacent deficient quadrants holds at most
    open_ratio of the other two's ring, open_entry_factor x entry_two is deficit enough, with
    at most max_deficient_open elements in the two quadrants together (a sparse front, or loose
    cells over it; never within 2 R_nei of a shut wall).
    """

    enabled: bool = param(False, "detect boundary cells after the release (also on when "
                          "cable.enabled)")
    f_contr: float = param(2.2, "intracellular contraction coefficient of a boundary cell", "F0",
                           lo=0.0, paper="f_contr^b")
    R_nei: float = param(2.0, "neighbour range of the quadrant count", "l0", lo=0.0,
                         lo_open=True, hi=5.0, paper="R_nei")
    xi: float = param(3.0, "substrate friction of a boundary element (the SI gives none: the "
                      "regular cell's by default)", "F0 t0/l0", lo=0.0, lo_open=True)
    entry_one: float = param(5.0, "deficit of one quadrant against the mean of the other three "
                             "that makes a boundary cell", lo=0.0, paper="5")
    entry_two: float = param(8.0, "deficit of two adjacent quadrants against the other two that "
                             "makes a boundary cell", lo=0.0, paper="8")
    exit_balance: float = param(2.0, "a boundary cell reverts when every quadrant of one of its "
                                "elements is within this of the mean of the other three", lo=0.0,
                                paper="2")
    max_deficient: int = param(1, "a deficient quadrant may hold at most this many elements "
                               "(-1: no guard, the literal rule, which creeps into the bulk)",
                               lo=-1)
    max_deficient_open: int = param(3, "the open side (-1: off): where the ring from R_nei to "
                                    "2 R_nei beyond two adjacent deficient quadrants is open, "
                                    "open_entry_factor x entry_two is deficit enough, with at "
                                    "most this many elements in the two quadrants together "
                                    "(loose cells over the front)", lo=-1)
    open_ratio: float = param(0.5, "the ring beyond two adjacent quadrants is open if it holds "
                              "at most this fraction of the other two quadrants' ring",
                              lo=0.0, hi=1.0)
    open_entry_factor: float = param(0.5, "on an open side, this fraction of entry_two is "
                                     "deficit enough (a sparse front's lower half-disk holds "
                                     "fewer than entry_two)", lo=0.0, lo_open=True, hi=1.0)
    exit_rule: str = param("entry_lost", "when a boundary cell reverts: entry_lost (none of its "
                           "elements passes the entry test any more) or balanced (the SI: one "
                           "element is balanced; in a packed sheet that is rare, so boundary "
                           "status sticks and spreads into the bulk)",
                           choices=("entry_lost", "balanced"))
    walls_open: bool = param(False, "count a wall as open space (the literal rule: cells along "
                             "the walls become boundary cells); false: an element within R_nei "
                             "of a wall never becomes boundary")
    interval: float = param(0.1, "time between boundary detections (and cable rebuilds)", "t0",
                            lo=0.0, lo_open=True)


@section("cable")
class CableParams(_Section):
    """The supracellular cable: links between boundary cells' elements and their unhidden nearest
    neighbours among other boundary cells' elements (never the leader or the tip).

    Each boundary element walks the candidates within link_max by distance and keeps k if the
    angle j-i-k exceeds 90 degrees for every j already kept (so at most three); a link is made
    when both ends kept each other.  Rebuilt every boundary.interval.
    """

    enabled: bool = param(False, "link boundary cells by the cable (boundary cells are then "
                          "detected too, whatever boundary.enabled says)")
    f_contr: float = param(5.0, "cable contraction coefficient", "F0", lo=0.0,
                           paper="f_cabcontr^0")
    f_exp: float = param(0.12, "cable expansion coefficient", "F0 l0", lo=0.0, paper="f_cabexp")
    R: float = param(3.5, "maximum length of a cable link (the force diverges there)", "l0",
                     lo=0.0, lo_open=True, paper="R_cabcontr")
    form: str = param("contraction", "force law of a link of length r: contraction, "
                      "-f_contr r / (R - r) + f_exp / r (like the intracellular force, as the "
                      "text says), or printed, -f_contr / (R - r) + f_exp / r (the SI's formula, "
                      "whose r cancels)", choices=("contraction", "printed"))
    link_max: float = param(2.0, "longest link formed (far from the divergence at R)", "l0",
                            lo=0.0, lo_open=True)
    break_length: float = param(3.0, "a link stretched beyond this gives no force until the next "
                                "rebuild (must be < R)", "l0", lo=0.0, lo_open=True)
    tip_radius: float = param(3.0, "elements within this distance of a leader's centre (the "
                              "tip) are not linked", "l0", lo=0.0)

    def _check(self):
        if self.link_max >= self.break_length or self.break_length >= self.R:
            raise ConfigError(f"cable.link_max = {self.link_max} < cable.break_length = "
                              f"{self.break_length} < cable.R = {self.R} is required")


@section("prepare")
class PrepareParams(_Section):
    """How the walled strip is prepared before release (docs/PROTOCOLS.md)."""

    protocol: str = param("fill", "fill: fill the whole strip below the steady density, grow it "
                          "walled with faster divisions, then run it at the model's rates "
                          "until the cell count is steady; proliferate (the paper's): seed "
                          "cells in the centre and let them divide until the cell count is "
                          "steady",
                          choices=("fill", "proliferate"))
    density: float = param(0.80, "fill: cells per unit area where the boosted growth stops (the "
                           "run at the model's rates that follows ends near the steady density "
                           "of the paper's protocol, 0.86, docs/PROTOCOLS.md)", "1/l0^2",
                           lo=0.05, hi=3.0)
    start_density: float = param(0.6, "fill: cells per unit area placed at the start (at most "
                                 "density; equal: no growth phase)", "1/l0^2", lo=0.05, hi=3.0)
    growth_boost: float = param(10.0, "fill: factor on cell.k_div while the strip grows to "
                                "density", lo=1.0, hi=1000.0)
    cell_length: float = param(0.63, "fill: mean initial cell length", "l0", lo=0.05, hi=2.0)
    length_spread: float = param(0.15, "fill: spread of the initial lengths (uniform: half-width; "
                                 "normal: standard deviation)", "l0", lo=0.0, hi=1.0)
    length_shape: str = param("uniform", "fill: distribution of the initial lengths (normal is "
                              "truncated to cell_length +- 2.5 length_spread)",
                              choices=("uniform", "normal"))
    relax_time: float = param(1000.0, "fill: walled relaxation at the model's rates (divisions "
                              "included) after the growth, before the steady windows start "
                              "(the boosted growth used up the long cells, so the count first "
                              "stalls for about 1 / k_div, which is not the steady state)", "t0",
                              lo=0.0)
    fill_until_steady: bool = param(True, "fill: after relax_time, go on until the cell count "
                                    "is steady by the proliferate criterion (steady_window, "
                                    "steady_windows, steady_tol); false: release right after "
                                    "relax_time")
    seed_width: float = param(4.0, "proliferate: width of the seeded block in the box centre",
                              "l0", lo=0.5)
    seed_height: float = param(4.0, "proliferate: height of the seeded block", "l0", lo=0.5)
    seed_density: float = param(0.85, "proliferate: cells per unit area of the seeded block",
                                "1/l0^2", lo=0.05, hi=3.0)
    steady_window: float = param(500.0, "the count is steady when it grew by less "
                                 "than steady_tol per window, on average over the last "
                                 "steady_windows windows", "t0", lo=0.1)
    steady_windows: int = param(3, "windows the growth is averaged over (more: a "
                                "steadier decision, stopped later)", lo=1, hi=100)
    steady_tol: float = param(0.02, "relative growth of the cell count per window "
                              "that counts as steady", lo=0.0, hi=1.0)
    max_time: float = param(20000.0, "give up (error) when not grown (fill) or not steady "
                            "after this long (fill: plus relax_time)", "t0", lo=0.1)
    output_interval: float = param(50.0, "time between frames of the preparation trajectory",
                                   "t0", lo=0.0, lo_open=True)
    dt: float = param(0.0, "time step of the preparation (0: run.dt); lets presets that run with "
                      "a smaller step share one strip", "t0", lo=0.0, hi=0.1)


@section("output")
class OutputParams(_Section):
    """What is written and how often."""

    interval: float = param(1.0, "time between trajectory frames", "t0", lo=0.0, lo_open=True)
    checkpoint_interval: float = param(50.0, "time between checkpoints", "t0", lo=0.0,
                                       lo_open=True)


@section("engine")
class EngineParams(_Section):
    """Numerical settings of the engine that do not change the model (``step_limit``, 0.02 l0
    by default, changes the rare moves it shortens: docs/TIMESTEP.md)."""

    skin: float = param(0.2, "Verlet skin: the neighbour list holds pairs within their R_cc + "
                        "range_grow + skin and is rebuilt when an element moved more than "
                        "skin / 2", "l0", lo=0.01, hi=2.0)
    range_grow: float = param(0.1, "growth of a cell's R_cc allowed before the neighbour list "
                              "is rebuilt", "l0", lo=0.0, hi=1.0)
    max_displacement: float = param(0.1, "largest displacement of an element in one step; more "
                                    "stops the run (reduce run.dt), unless step_limit "
                                    "shortens the move first", "l0", lo=0.0, lo_open=True,
                                    hi=0.5)
    step_limit: float = param(0.02, "0 (off) or the longest move of an element in one step: "
                              "a longer one is shortened to it along its velocity (as "
                              "LAMMPS's fix nve/limit), so that a deep overlap whose forces "
                              "explicit Euler cannot follow at this dt opens over a few "
                              "steps instead of stopping the run; a move it shortens is not "
                              "the model's, and an unstable step then oscillates at the "
                              "limit instead of stopping: counted (summary.json "
                              "limited_steps) and noted at the run's end; must be below "
                              "max_displacement", "l0", lo=0.0,
                              hi=0.5)
    max_divisions_per_step: int = param(256, "division slots reserved per step", lo=1)
    sort_interval: int = param(1000, "steps between spatial sorts of the cells (memory "
                               "locality; the row order of frames changes, cell tags do not)",
                               lo=1)
    pair_list: str = param("full", "how the adhesion term walks the pairs: full (every element "
                           "sums its own pairs over a full neighbour list; the validated "
                           "trajectories) or half (each pair once, over a half list, then "
                           "gathered in a fixed order: bitwise independent of the thread "
                           "count, but summed in another order, so the trajectories differ in "
                           "the last bits from the first step: docs/PERFORMANCE.md)",
                           choices=("full", "half"))

    def _check(self):
        if self.step_limit > 0.0 and self.step_limit >= self.max_displacement:
            raise ConfigError(f"engine.step_limit = {self.step_limit} must be 0 (off) or below "
                              f"engine.max_displacement = {self.max_displacement}")


@section("analysis")
class AnalysisParams(_Section):
    """Parameters of the pictures drawn from a run."""

    D_max: float = param(0.75, "maximum separation of the generalized Voronoi construction "
                         "(the tissue of analyze, figures and movie of this run; detachments: "
                         "elements within 2 D_max are one cluster)", "l0",
                         lo=0.0, lo_open=True, paper="D_max")


EVENT_ACTIONS = ("remove_leaders", "remove_cable", "remove_boundary", "forbid_leaders",
                 "stop_leaders")


@section("events")
class EventParams(_Section):
    """One event of a run (a ``[[events]]`` table), applied at the step of time ``at``.

    ``at`` must not be after ``run.until`` (:class:`Config` refuses it: it would never act); an
    event at ``run.until`` acts after the last frame, on the final state only (the checkpoint
    a ``resume --until`` or ``branch`` goes on from).

    Actions: ``remove_leaders`` demotes every leader (and, with ``forbid_radius`` > 0, forbids new
    leaders within that distance of where each one was); ``remove_cable`` deletes the cable's
    links and builds none after; ``remove_boundary`` makes every boundary cell regular and
    detects none after (the cable goes with them); ``forbid_leaders`` forbids new leaders
    within ``radius`` of (``x``, ``y``); ``stop_leaders`` stops the selection of new leaders.
    """

    at: float = param(610.0, "time of the event, counted from the release (at most run.until)",
                      "t0", lo=0.0)
    action: str = param("remove_leaders", "what happens", choices=EVENT_ACTIONS)
    forbid_radius: float = param(0.0, "remove_leaders: no new leader within this distance of a "
                                 "removed leader's centre (0: none forbidden)", "l0", lo=0.0)
    x: float = param(0.0, "forbid_leaders: centre of the forbidden disk", "l0")
    y: float = param(0.0, "forbid_leaders: centre of the forbidden disk", "l0")
    radius: float = param(0.0, "forbid_leaders: radius of the forbidden disk", "l0", lo=0.0)

    def _check(self):
        if self.action == "forbid_leaders" and self.radius <= 0.0:
            raise ConfigError("events: forbid_leaders needs radius > 0")


SECTIONS = {
    "run": RunParams, "box": BoxParams, "wall": WallParams, "cell": CellParams,
    "adhesion": AdhesionParams, "leader": LeaderParams, "graded": GradedParams,
    "boundary": BoundaryParams, "cable": CableParams, "prepare": PrepareParams,
    "output": OutputParams, "engine": EngineParams, "analysis": AnalysisParams,
}


def check_values(d: dict[str, Any]) -> None:
    """Check every key and value of nested config dicts on its own (no cross-field checks).

    Used on a config file before command-line overrides replace some of its values, so that a
    bad value in a file is reported even when an option overrides it.
    """
    if not isinstance(d, dict):
        raise ConfigError("a configuration must be a table of sections")
    for sec, kv in d.items():
        if sec == "events":
            if not isinstance(kv, (list, tuple)):
                raise ConfigError("events must be a list of tables ([[events]])")
            for e in kv:
                EventParams.from_dict(e)
            continue
        if sec not in SECTIONS:
            raise ConfigError(f"unknown section [{sec}]; allowed: " + ", ".join(SECTIONS)
                              + ", [[events]]")
        cls = SECTIONS[sec]
        if not isinstance(kv, dict):
            raise ConfigError(f"[{sec}] must be a table of keys")
        fields = {f.name: f for f in dataclasses.fields(cls)}
        for k, v in kv.items():
            if k not in fields:
                raise ConfigError(f"unknown key {sec}.{k}; allowed keys in [{sec}]: "
                                  + ", ".join(sorted(fields)))
            _check_value(sec, k, v, fields[k].metadata)


@dataclass(frozen=True)
class Config:
    """The fully resolved configuration of a run: one frozen section per TOML table."""

    run: RunParams = field(default_factory=RunParams)
    box: BoxParams = field(default_factory=BoxParams)
    wall: WallParams = field(default_factory=WallParams)
    cell: CellParams = field(default_factory=CellParams)
    adhesion: AdhesionParams = field(default_factory=AdhesionParams)
    leader: LeaderParams = field(default_factory=LeaderParams)
    graded: GradedParams = field(default_factory=GradedParams)
    boundary: BoundaryParams = field(default_factory=BoundaryParams)
    cable: CableParams = field(default_factory=CableParams)
    prepare: PrepareParams = field(default_factory=PrepareParams)
    output: OutputParams = field(default_factory=OutputParams)
    engine: EngineParams = field(default_factory=EngineParams)
    analysis: AnalysisParams = field(default_factory=AnalysisParams)
    events: tuple = ()  # EventParams, in the order of the [[events]] tables

    def __post_init__(self):
        b = self.box
        lc = self.adhesion.R_cc_max + self.engine.skin
        if b.periodic_x and b.width < 3 * lc:
            raise ConfigError(f"box.width = {b.width} must be >= 3 (R_cc_max + skin) = {3 * lc} "
                              "with periodic sides")
        # (the prepare.* keys are checked together where a strip is prepared:
        # check_preparation; a run from a prepared strip keeps them, though they cannot act)
        until = self.run.until
        for k, e in enumerate(self.events):
            # an event at run.until acts after the last frame: the trajectory does not show
            # it, but the final state (checkpoint), summary.json's events_applied and a
            # `resume --until` or `branch` that goes on from there do; one after it never acts
            if isinstance(e, EventParams) and e.at > until:
                raise ConfigError(
                    f"events[{k}].at = {e.at:g} ({e.action}) is after run.until = {until:g}, so "
                    f"it would never act: give events[{k}].at from 0 to {until:g} (at "
                    f"{until:g} it acts after the last frame, on the final state only), or "
                    f"run.until >= {e.at:g}")

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Config:
        """Build from nested dicts ``{"run": {"seed": 1}, ...}``; missing keys take defaults."""
        if not isinstance(d, dict):
            raise ConfigError("a configuration must be a table of sections")
        for k in d:
            if k not in SECTIONS and k != "events":
                raise ConfigError(f"unknown section [{k}]; allowed: " + ", ".join(SECTIONS)
                                  + ", [[events]]")
        kw = {k: SECTIONS[k].from_dict(v) for k, v in d.items() if k != "events"}
        ev = d.get("events", [])
        if not isinstance(ev, (list, tuple)):
            raise ConfigError("events must be a list of tables ([[events]])")
        kw["events"] = tuple(e if isinstance(e, EventParams) else EventParams.from_dict(e)
                             for e in ev)
        return cls(**kw)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {k: getattr(self, k).to_dict() for k in SECTIONS}
        d["events"] = [e.to_dict() for e in self.events]
        return d

    def replace(self, **sections: dict[str, Any]) -> Config:
        """A copy with some keys changed: ``cfg.replace(run={"seed": 2})``."""
        d = self.to_dict()
        for s, kv in sections.items():
            if s == "events":
                d["events"] = list(kv)
                continue
            if s not in SECTIONS:
                raise ConfigError(f"unknown section [{s}]; allowed: " + ", ".join(SECTIONS))
            d[s].update(kv)
        return Config.from_dict(d)


def check_preparation(cfg: Config) -> None:
    """The ``prepare.*`` keys checked together, before a strip is prepared with them.

    Not part of :class:`Config` itself: a run from a strip prepared already (``run --from``,
    ``branch``) keeps the keys of its config in its config.toml, but they cannot act there, so
    they are not refused there (the run notes them instead).
    """
    p = cfg.prepare
    if p.protocol == "fill" and p.start_density > p.density:
        raise ConfigError(f"prepare.start_density = {p.start_density} must be <= "
                          f"prepare.density = {p.density}")
