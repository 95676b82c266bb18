"""The order of one time step, and its kernels compiled serial and parallel.

:func:`_advance` runs the passes of this package, the rules' terms and the phenotype stages in
the order its docstring gives (the order is part of the model).  The rules are not imported
here: :class:`Kernels` is given them (``terms.registered()``, filled by ``epifinger.rules``)
and binds their composed terms and their stages into the passes.  Each pass exists twice, compiled
serial and with ``prange`` over 2+ threads (:class:`Kernels`); the serial one is faster on one
thread and gives bitwise the same results, since every per-element sum is a gather in a fixed
order and every random number sits at a fixed place of the buffer.
"""

from __future__ import annotations

from numba import njit

from . import cells, forces, neighbours, terms
from .division import _divide
from .layout import (I_BOUNDARY_OFF, I_CAB_BROKEN, I_CABLE_OFF, I_CURSOR, I_ERR_CELL,
                     I_ERR_CODE, I_NBR_NEED, I_NBUILDS, I_NCAP, I_NCELLS, I_NDIVLOG, I_NLIMIT,
                     I_NLINKS, I_PAIR_NEED, I_PHENO, I_PHENO_STEP, I_REBUILD, I_STEP, NEED_CAPACITY,
                     NEED_DIVLOG, NEED_NBR, NEED_PAIRS, NEED_RNG, OK)
from .neighbours import grid_shape

#: the rules whose stages the step's order calls by name (their parameters by their index)
STAGE_RULES = ("leaders", "boundary", "cable")


def _advance(P, tab, R, ints, nsteps, st, scr):
    """Advance up to ``nsteps`` steps; return a code (OK, NEED_*, ERR_*).

    ``P``: the step's parameters (``layout.StepParams``), ``tab``: the type tables, ``R``: the
    rules' parameters as one flat tuple (``terms.flatten``; the leader, boundary and cable
    rules' named tuples back by ``own_leaders`` etc., ``terms.own``), ``ints``: the kernel
    scalars, ``st``: the state's arrays (``layout.StepState``), ``scr``: the scratch
    (``layout.Scratch``).

    One step (the order is part of the model; docs/ARCHITECTURE.md):
      0. resources: free cell slots, random uniforms and division-log room for this step, else
         return NEED_* *before* touching the state (the caller grows and calls again);
      1. neighbour list, if flagged (after divisions, an element moved > skin/2, or a cell's
         R_cc grew by more than range_grow); a half list (j > i) when a rule has a ``pairs``
         stage (``engine.pair_list = "half"``);
      2. force pass (parallel over elements): with a half list, first the ``pairs`` stage
         (each pair once, scattered into both elements' sums, the even chunks then the odd
         ones; NEED_PAIRS, before any state is written, if the spilled pairs overflowed);
         then every rule's force terms in the rules' order
         (intracellular, the hard core, adhesion, walls, propulsion, the graded pull, any
         registered after them) summed into F and m; v = (F + m) / xi, T = F;
      3. phenotype stages, once released (``ints[I_PHENO]``; rules/): the leader stage
         (eligibility, selection, the graded field; serial, two uniforms), every
         boundary.interval the boundary stage and, right after, the cable's links stage
         (parallel), then the late pass (parallel): the late terms (the cable force) added
         to T and, divided by xi, to v;
      4. cell pass (parallel over cells): Euler update (a move longer than
         engine.step_limit shortened to it, when set), fault checks, lengths, R_cc, velocity
         memory, motility switching, division flags;
      5. a fault stops here with ERR_* (the state of this step is not to be saved);
      6. divisions (serial, in cell order);
      7. step counter.
    """
    lp = own_leaders(R)  # noqa: F821 (own_*, the passes: bound by Kernels)
    bp = own_boundary(R)  # noqa: F821
    cp = own_cable(R)  # noqa: F821
    x = st.x
    v = st.v
    ctype = st.ctype
    rng_buf = st.rng_buf
    divlog = st.divlog
    nbr = st.nbr
    maxdiv = int(P.max_divisions_per_step)
    nbx, nby = grid_shape(P)
    pheno = ints[I_PHENO] != 0
    bevery = max(1, int(bp.interval_steps))
    for _ in range(nsteps):
        n = ints[I_NCELLS]
        if len(ctype) - n < maxdiv:
            return NEED_CAPACITY
        if ints[I_CURSOR] + 2 * n + 2 * pheno + 4 * maxdiv > len(rng_buf):
            return NEED_RNG
        if ints[I_NDIVLOG] + maxdiv > len(divlog):
            return NEED_DIVLOG
        if ints[I_REBUILD]:
            most = build_neighbors(P, x, 2 * n, nbr, st.nn, scr.bin_start,  # noqa: F821
                                   scr.bin_fill, scr.bin_elems, scr.bin_of, st.rcc, st.rcc_ref,
                                   False)
            if most > nbr.shape[1]:
                ints[I_NBR_NEED] = most
                return NEED_NBR
            st.xref[: 2 * n] = x[: 2 * n]
            ints[I_REBUILD] = 0
            ints[I_NBUILDS] += 1
        ncap = force_pass(P, tab, R, st, scr, 2 * n)  # noqa: F821
        if ncap < 0:  # the half list's pairs stage had more spilled pairs than room
            ints[I_PAIR_NEED] = -ncap
            return NEED_PAIRS
        if ncap > 0:
            ints[I_NCAP] += 1
        if pheno:
            cur = ints[I_CURSOR]
            nlead = leader_pass(P, lp, ints, n, x, st.vm, ctype, st.motile,  # noqa: F821
                                st.front, st.g, st.mext, st.zones, scr.bin_start,
                                scr.bin_elems, nbx, nby, rng_buf[cur], rng_buf[cur + 1],
                                scr.lead, scr.cand, scr.gt, scr.gl, scr.sj, scr.sx, scr.sy)
            ints[I_CURSOR] += 2
            if (bp.enabled > 0.5 and ints[I_BOUNDARY_OFF] == 0
                    and (ints[I_STEP] - ints[I_PHENO_STEP]) % bevery == 0):
                boundary_pass(P, bp, n, x, ctype, scr.bin_start, scr.bin_elems,  # noqa: F821
                              nbx, nby, scr.bflags, scr.cj, scr.cx, scr.cy)
                if cp.enabled > 0.5 and ints[I_CABLE_OFF] == 0:
                    ints[I_NLINKS] = link_pass(  # noqa: F821
                        P, cp, n, x, ctype, scr.bin_start, scr.bin_elems, nbx, nby, scr.lead,
                        nlead, scr.sel, st.links, scr.cj, scr.cx, scr.cy, scr.cd)
            if NLATE > 0 and (ints[I_NLINKS] > 0 or NLATE > 1):  # noqa: F821
                ints[I_CAB_BROKEN] += late_pass(P, tab, R, st, 2 * n)  # noqa: F821
        nbad, ndiv, nfar, nlim = cell_pass(  # noqa: F821
            P, tab.R_div, n, x, v, st.xref, st.vm, ctype, st.motile, st.front, st.g, st.clen,
            st.rcc, st.invrcc, st.rcc_ref, st.status, st.divflag, rng_buf, ints[I_CURSOR])
        if nbad > 0:
            status = st.status
            for c in range(n):
                if status[c] != 0:
                    ints[I_ERR_CELL] = c
                    ints[I_ERR_CODE] = status[c]
                    return status[c]
        ints[I_CURSOR] += 2 * n
        if nlim > 0:
            ints[I_NLIMIT] += 1
        if ndiv > 0:
            _divide(P, ints, n, x, v, st.m, st.T, st.g, st.mext, st.links, st.vm, ctype,
                    st.motile, st.front, st.tag, st.parent, st.clen, st.rcc, st.invrcc,
                    st.divflag, rng_buf, divlog)
            ints[I_REBUILD] = 1
        if nfar > 0:
            ints[I_REBUILD] = 1
        ints[I_STEP] += 1
    return OK


class Kernels:
    """The step's kernels for one set of rules, compiled for one thread (serial) or several
    (``prange``): the force and late passes with the rules' terms composed
    (``terms.compose``), the stages the rules supply, and the step ``advance``."""

    def __init__(self, parallel: bool, rules):
        rules = tuple(rules)
        for name in STAGE_RULES:
            if terms.index(rules, name) < 0:
                raise ValueError(f"the step needs the rule {name!r} (rules: "
                                 f"{[r.name for r in rules]})")
        key = terms.rules_key(rules)
        cache = all(r.cacheable for r in rules)
        suffix = "_par" if parallel else "_ser"

        def variant(fn, name, **glb):
            return njit(parallel=parallel, cache=cache)(
                terms.bind(fn, name + suffix, **glb))

        self.parallel = parallel
        self.rules = rules
        pairs = terms.stage(rules, "pairs")
        #: a half pair list: a rule supplies the ``pairs`` stage (``engine.pair_list``)
        self.half = pairs is not None
        force_terms, _ = terms.compose(rules)
        late_terms, nlate = terms.compose(rules, late=True)
        # The per-element loops are compiled without reference counting (numba's ``_nrt``
        # off): every term gets the state's named tuple once per element, and counting its
        # two dozen arrays in and out of each inlined term was 50 atomic operations per
        # element and term (the pass ran 30x slower).  It also makes the compiler refuse a
        # term that allocates: the loops only borrow views of arrays the caller holds.
        self.force_range = njit(cache=cache, _nrt=False)(
            terms.bind(forces._force_range, f"force_range_{key}", TERMS=force_terms))
        self.late_range = njit(cache=cache, _nrt=False)(
            terms.bind(forces._late_range, f"late_range_{key}", LATE=late_terms))
        if self.half:
            self.pair_range = njit(cache=cache, _nrt=False)(
                terms.bind(pairs, f"pair_range_{key}"))
            self.force_pass = variant(forces._force_pass_half, f"force_pass_half_{key}",
                                      force_range=self.force_range, pair_range=self.pair_range)
        else:
            self.pair_range = None
            self.force_pass = variant(forces._force_pass, f"force_pass_{key}",
                                      force_range=self.force_range)
        self.late_pass = variant(forces._late_pass, f"late_pass_{key}",
                                 late_range=self.late_range)
        self.build_neighbors = variant(
            neighbours._build_neighbors, "build_neighbors_half" if self.half else
            "build_neighbors", GATHER=(neighbours.gather_range_half if self.half
                                       else neighbours.gather_range))
        self.cell_pass = variant(cells._cell_pass, "cell_pass")
        self.leader_pass = terms.stage(rules, "leaders")
        self.boundary_pass = variant(terms.stage(rules, "boundary"), "boundary_pass")
        self.link_pass = variant(terms.stage(rules, "links"), "link_pass")
        self.advance = njit(cache=cache)(terms.bind(
            _advance, f"advance{suffix}_{key}", build_neighbors=self.build_neighbors,
            force_pass=self.force_pass, cell_pass=self.cell_pass, leader_pass=self.leader_pass,
            boundary_pass=self.boundary_pass, link_pass=self.link_pass,
            late_pass=self.late_pass, NLATE=nlate, own_leaders=terms.own(rules, "leaders"),
            own_boundary=terms.own(rules, "boundary"), own_cable=terms.own(rules, "cable")))


_VARIANTS: dict[tuple, Kernels] = {}


def kernels(threads: int, rules=None) -> Kernels:
    """The kernels to use with this many threads (serial for one) and these rules (default:
    the registered ones, ``terms.registered()``)."""
    rules = terms.registered() if rules is None else tuple(rules)
    k = (threads > 1, terms.rules_key(rules))
    if k not in _VARIANTS:
        _VARIANTS[k] = Kernels(threads > 1, rules)
    return _VARIANTS[k]
