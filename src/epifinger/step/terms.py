"""Rules as terms: what a rule declares, the registry, and the composition of its terms.

A **rule** (one file in ``rules/``, or anywhere for a rule of one's own) is an instance of
:class:`Rule`: its name, its parameters (``parameters(cfg)``, a named tuple of float64 made
from the Config, by the names of params.py), its **terms** and, for the phenotype rules, its
**stages**.

- A *force term* ``term(i, P, tab, st, own, sc, acc) -> acc`` adds element ``i``'s part of
  one contribution into the accumulator ``acc = (fx, fy, mx, my, rx, ry, n, ncap)`` of the
  force pass: the force F (fx, fy), the propulsion m (mx, my), the contact-inhibition vector R
  and count n, the number of capped intracellular forces.  ``P`` is the step's
  :class:`~.layout.StepParams`, ``tab`` the :class:`~.layout.Tables`, ``st`` the
  :class:`~.layout.StepState`, ``own`` the rule's own parameters, ``sc`` the chunk's scratch
  ``(hit_j row, hit_d row flat, x flat)`` (the pair term's).  The force pass
  (``step/forces.py``) starts every element from
  ``acc = (-0.0, -0.0, -0.0, -0.0, -0.0, -0.0, 0, 0)`` (``-0.0 + x`` is ``x``, bit for bit),
  runs the terms in the order they were registered, and integrates once:
  v = (F + m) / xi, T = F (= xi v - m), m kept.
- A *late term* ``term(i, P, tab, st, own, acc) -> acc`` with ``acc = (fx, fy, count,
  touched)`` acts after the phenotype stages of the same step (it sees the g and the cable
  links they left; the cable force is one): for every element a term touched (``touched`` =
  1), the late pass adds the force into F (the traction T) and F / xi into v, with the same
  friction function as the force pass (``forces.inverse_friction``); ``count`` is summed.
- A *stage* is a pass that the step's order (``step/order.py``) calls by name at its place
  (``leaders``, ``boundary``, ``links``); a rule supplies it as a plain (not compiled)
  function, compiled serial and parallel by ``order.Kernels``.

Terms are composed at build time (:func:`compose`): each link of the chain is one template
function bound to its two parts and to the index of its rule's parameters, compiled with
``inline="always"``, so the compiled force pass is one loop with every term inlined, in order
(no call through a pointer, no allocation).  The bound copies are cached on disk under a name
that carries a hash of the rules' names, terms and the source files that define them
(:func:`rules_key`); a term made by :func:`rebind` (a law swapped, for tests) is compiled
without the cache.

This module imports nothing of the package but the layout: ``rules/`` import it, downward.
"""

from __future__ import annotations

import hashlib
import inspect
import types
from dataclasses import dataclass, field
from typing import Callable, NamedTuple

from numba import njit

#: accumulator of the force pass at the start of every element
ACC0 = (-0.0, -0.0, -0.0, -0.0, -0.0, -0.0, 0, 0)
#: accumulator of the late pass
LATE0 = (-0.0, -0.0, 0, 0)


class NoParams(NamedTuple):
    """The parameters of a rule that has none of its own (one unused field: the step's flat
    tuple of parameters gives every rule at least one place)."""
    unused: float = 0.0


NO_PARAMS = NoParams()


def _no_parameters(cfg):
    return NO_PARAMS


@dataclass(frozen=True)
class Rule:
    """One rule of the model: its parameters, terms and stages (see the module docstring)."""

    name: str
    parameters: Callable = _no_parameters    # cfg -> an instance of params
    force_terms: tuple = ()                  # compiled force terms, in order
    late_terms: tuple = ()                   # compiled late terms, in order
    stages: dict = field(default_factory=dict)  # stage name -> plain pass function
    cacheable: bool = True                   # False for terms made by rebind()
    params: type = NoParams                  # the NamedTuple class parameters() returns


_REGISTRY: list[Rule] = []


def register(rule: Rule) -> Rule:
    """Add ``rule`` at the end of the step's rules (its terms run after those already there).

    A rule of the same name is replaced in place.  Simulations made afterwards use it."""
    for k, r in enumerate(_REGISTRY):
        if r.name == rule.name:
            _REGISTRY[k] = rule
            return rule
    _REGISTRY.append(rule)
    return rule


def unregister(name: str) -> None:
    """Remove the rule named ``name`` (no error if absent)."""
    _REGISTRY[:] = [r for r in _REGISTRY if r.name != name]


def registered() -> tuple[Rule, ...]:
    """The registered rules, in order."""
    return tuple(_REGISTRY)


def _source_hash(fn) -> str:
    try:
        return hashlib.sha256(inspect.getsource(inspect.getmodule(fn)).encode()).hexdigest()[:16]
    except (OSError, TypeError):
        return "?"


def _py(fn):
    return getattr(fn, "py_func", fn)


def rules_key(rules) -> str:
    """Hash of the rules' names, their terms' and stages' names and the sources defining them."""
    h = hashlib.sha256()
    for r in rules:
        h.update(r.name.encode())
        for kind, fns in (("f", r.force_terms), ("l", r.late_terms),
                          ("s", tuple(r.stages[k] for k in sorted(r.stages)))):
            for fn in fns:
                p = _py(fn)
                h.update(f"{kind}:{p.__module__}.{p.__qualname__}:{_source_hash(p)}".encode())
                if not r.cacheable:  # made at run time: only this process knows it
                    h.update(str(id(fn)).encode())
    return h.hexdigest()[:12]


def bind(fn, name: str, **glb):
    """A copy of the plain function ``fn`` named ``name`` whose globals are ``fn``'s updated
    with ``glb`` (numba reads globals at compile time: this binds the parts of a template)."""
    g = dict(fn.__globals__)
    g.update(glb)
    f = types.FunctionType(fn.__code__, g, name, fn.__defaults__)
    f.__qualname__ = name
    f.__module__ = fn.__module__
    f.__doc__ = fn.__doc__
    return f


def rebind(term, **laws):
    """A copy of the compiled term ``term`` calling other functions (e.g. a scaled copy of a
    force law) in place of the globals named in ``laws``; not cached on disk."""
    p = _py(term)
    return njit(inline="always")(bind(p, p.__qualname__ + "_rebound", **laws))


# ---------------------------------------------------------------------------- parameters
def flatten(rules, params) -> tuple:
    """The rules' parameters as the step takes them: one flat tuple of every rule's fields, in
    the rules' order (``params``: each rule's named tuple, by rule name).

    Flat, because numba's parallel loops split a tuple argument into its members once only: a
    tuple of named tuples does not reach a ``prange`` body.  :func:`own` gives each rule its
    named tuple back inside the step."""
    out = []
    for r in rules:
        p = params[r.name]
        if not isinstance(p, r.params):
            raise TypeError(f"the parameters of rule {r.name!r} must be a {r.params.__name__}, "
                            f"not {type(p).__name__}")
        out.extend(p)
    return tuple(out)


def _own(R):
    return PARAMS(*R[START:STOP])  # noqa: F821 (bound by own())


def own(rules, name: str):
    """The inlined function ``R -> the named tuple of rule name`` on the flat tuple ``R``."""
    start = 0
    for r in rules:
        stop = start + len(r.params._fields)
        if r.name == name:
            return njit(inline="always")(bind(_own, f"own_{name}", PARAMS=r.params, START=start,
                                              STOP=stop))
        start = stop
    raise KeyError(name)


# ---------------------------------------------------------------------------- composition
def _nothing(i, P, tab, st, R, sc, acc):
    return acc


def _first(i, P, tab, st, R, sc, acc):
    return TERM(i, P, tab, st, OWN(R), sc, acc)  # noqa: F821


def _then(i, P, tab, st, R, sc, acc):
    return TERM(i, P, tab, st, OWN(R), sc, BEFORE(i, P, tab, st, R, sc, acc))  # noqa: F821


def _late_nothing(i, P, tab, st, R, acc):
    return acc


def _late_first(i, P, tab, st, R, acc):
    return TERM(i, P, tab, st, OWN(R), acc)  # noqa: F821


def _late_then(i, P, tab, st, R, acc):
    return TERM(i, P, tab, st, OWN(R), BEFORE(i, P, tab, st, R, acc))  # noqa: F821


def compose(rules, late: bool = False):
    """One inlined function ``(i, P, tab, st, R, [sc,] acc) -> acc`` running every force
    term (``late``: every late term) of ``rules`` in order; ``R`` is the flat tuple of the
    rules' parameters (:func:`flatten`), each term getting its rule's (:func:`own`)."""
    key = rules_key(rules)
    cache = all(r.cacheable for r in rules)
    tag = "late" if late else "force"
    nothing, first, then = ((_late_nothing, _late_first, _late_then) if late
                            else (_nothing, _first, _then))
    chain = None
    n = 0
    for r in rules:
        for term in (r.late_terms if late else r.force_terms):
            tmpl = first if chain is None else then
            fn = bind(tmpl, f"{tag}_terms_{key}_{n}", TERM=term, OWN=own(rules, r.name),
                      BEFORE=chain)
            chain = njit(cache=cache, inline="always")(fn)
            n += 1
    if chain is None:
        chain = njit(cache=cache, inline="always")(bind(nothing, f"{tag}_terms_{key}_none"))
    return chain, n


def stage(rules, name: str):
    """The plain function of the stage ``name`` (the last rule that supplies it), or None."""
    fn = None
    for r in rules:
        fn = r.stages.get(name, fn)
    return fn


def index(rules, name: str) -> int:
    """Position of the rule ``name`` in ``rules``; -1: none."""
    for k, r in enumerate(rules):
        if r.name == name:
            return k
    return -1
