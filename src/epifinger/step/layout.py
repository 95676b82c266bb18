"""The layout every stage of the step shares: parameter vectors, state indices, return codes.

The compiled step takes its inputs as a few named structures: :class:`StepParams` (the step's
parameters, by the names of params.py), :class:`Tables` (per cell type), each rule's own
``Params`` (rules/), :class:`StepState` (the state's arrays), :class:`Scratch`, and the int64
vector ``State.ints`` of the scalars it changes (``I_*``).  This module defines them, the cell
types, the return codes of the step and the fixed chunking of the parallel passes.  It imports
nothing of the package: every stage and every rule imports it, downward.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

# ---------------------------------------------------------------------------- named structures
class StepParams(NamedTuple):
    """The step's own parameters, by the names of params.py (built by
    ``engine.build_parameters``; float64 each, flags 1.0 / 0.0).  The phenotype rules' own
    parameters are their rules' ``Params`` (rules/)."""
    dt: float                      # run.dt [t0]
    width: float                   # box.width [l0]
    height: float                  # box.height [l0]
    y_top: float                   # strip_height while the upper wall is in place, else -1
    wall_stiffness: float          # wall.stiffness
    wall_range: float              # wall.range
    R_cc_factor: float             # adhesion.R_cc_factor
    R_cc_min: float                # adhesion.R_cc_min
    R_cc_max: float                # adhesion.R_cc_max
    R_rep_factor: float            # adhesion.R_rep_factor
    R_contr: float                 # cell.R_contr
    l_cap: float                   # cell.contraction_cap * cell.R_contr
    f_exp: float                   # cell.f_exp
    m_front_motile: float          # cell.m_front_motile
    m_front_nonmotile: float       # cell.m_front_nonmotile
    m_rear: float                  # cell.m_rear
    p_plus: float                  # 1 - exp(-cell.k_plus dt)
    k_minus0: float                # cell.k_minus0
    c_trans: float                 # cell.c_trans
    t_relax: float                 # cell.t_relax
    p_div: float                   # 1 - exp(-cell.k_div dt) (boosted in a preparation's growth)
    division_radius: float         # cell.division_radius
    skin: float                    # engine.skin
    max_displacement: float        # engine.max_displacement
    R_div_ext: float               # graded.R_div_ext
    xi_ext: float                  # graded.xi_ext
    periodic_x: float              # box.periodic_x (1.0 / 0.0)
    R_list: float                  # R_cc_max + range_grow + skin (the bins' side)
    max_divisions_per_step: float  # engine.max_divisions_per_step
    range_grow: float              # engine.range_grow
    division_min_radius: float     # cell.division_min_radius
    leader_daughter_g: float       # g of a leader's regular daughter (-1: copy the leader's)
    step_limit: float              # engine.step_limit (0: off)


class Tables(NamedTuple):
    """Per cell type (REGULAR, BOUNDARY, LEADER) tables (``engine.build_parameters``)."""
    f_contr: np.ndarray      # f_contr of the type
    f_contr_ext: np.ndarray  # graded increment of f_contr per unit mean g of the cell
    xi: np.ndarray           # friction
    inv_xi: np.ndarray       # 1 / xi
    m_max: np.ndarray        # extra propulsion of the type's front and rear (leader.m_max)
    f_adh: np.ndarray        # 3 x 3 f_adh of the type pair
    f_adh_g: np.ndarray      # 3 x 3 graded increment of f_adh per unit g_i + g_j
    R_div: np.ndarray        # division threshold


class StepState(NamedTuple):
    """The state arrays the step reads and writes (views of ``State``: ``State.arrays()``)."""
    x: np.ndarray
    v: np.ndarray
    m: np.ndarray
    T: np.ndarray
    g: np.ndarray
    mext: np.ndarray
    links: np.ndarray
    xref: np.ndarray
    ctype: np.ndarray
    motile: np.ndarray
    front: np.ndarray
    vm: np.ndarray
    tag: np.ndarray
    parent: np.ndarray
    clen: np.ndarray
    rcc: np.ndarray
    invrcc: np.ndarray
    rcc_ref: np.ndarray
    status: np.ndarray
    divflag: np.ndarray
    rng_buf: np.ndarray
    divlog: np.ndarray
    nbr: np.ndarray
    nn: np.ndarray
    zones: np.ndarray


class Scratch(NamedTuple):
    """The step's scratch (no state: the engine's, sized by the capacity; the bins are those of
    the last neighbour-list build, which the phenotype rules read)."""
    bin_start: np.ndarray
    bin_fill: np.ndarray
    bin_elems: np.ndarray
    bin_of: np.ndarray
    hit_j: np.ndarray   # the force pass's per-chunk pairs
    hit_d: np.ndarray
    lead: np.ndarray    # the leaders' centres and cells after the leader pass
    cand: np.ndarray
    bflags: np.ndarray
    sel: np.ndarray
    cj: np.ndarray      # per-chunk disk queries of the parallel rule passes
    cx: np.ndarray
    cy: np.ndarray
    cd: np.ndarray
    gt: np.ndarray      # graded targets (zero between steps)
    gl: np.ndarray
    sj: np.ndarray      # the serial leader pass's disk queries
    sx: np.ndarray
    sy: np.ndarray
    # the half pair list (engine.pair_list = "half"; tiny with "full"): pacc, per element the
    # pair sums (fx, fy, rx, ry, count) the pairs stage scatters (all zero between force
    # passes); pover, per chunk the pairs whose second element lies beyond the next chunk
    # (j, fx, fy, ux, uy), added after the stage in chunk order; pcount, their number
    pacc: np.ndarray
    pover: np.ndarray
    pcount: np.ndarray


DIR_NORMAL, DIR_VELOCITY, DIR_POLARITY = 0, 1, 2
FORM_CONTRACTION, FORM_PRINTED = 0, 1
EXIT_ENTRY_LOST, EXIT_BALANCED = 0, 1

# ---------------------------------------------------------------------------- state
# Cell types (GSD particles/types is in this order).
REGULAR, BOUNDARY, LEADER = 0, 1, 2
TYPE_NAMES = ("regular", "boundary", "leader")

# Indices into State.ints.
I_NCELLS = 0        # live cells
I_STEP = 1          # steps since the start of the first phase (preparation)
I_NEXT_TAG = 2      # next unique cell tag
I_REBUILD = 3       # 1: the neighbour list must be rebuilt before the next force pass
I_CURSOR = 4        # next unused uniform of the random buffer
I_NDIVLOG = 5       # division records in divlog
I_WALL_TOP = 6      # 1 while the upper wall is in place
I_DEFERRED = 7      # divisions that found no free slot in their step (should stay 0)
I_NBUILDS = 8       # neighbour-list builds so far (diagnostic)
I_ERR_CELL = 9      # cell index of the first fault of the last step
I_ERR_CODE = 10     # fault code (ERR_* below)
I_NBR_NEED = 11     # neighbour-list width needed when it overflowed
I_NCAP = 12         # steps at which some cell's intracellular force was capped (diagnostic)
I_SORTED = 13       # step of the last spatial sort of the cells (-1: none)
# phenotype rules (rules/; all zero in a strip before release)
I_PHENO = 14        # 1 once the phenotype rules act (set at the release)
I_SELECTED = 15     # leaders selected so far
I_DEMOTED = 16      # leaders demoted by the eligibility rule (detached or overtaken)
I_DEM_BEHIND = 17   # ... of which for too few elements behind (detached)
I_DEM_FRONT = 18    # ... of which for too many elements in front (no longer leading)
I_REMOVED = 19      # leaders removed by an event
I_NLINKS = 20       # cable links now
I_CABLE_OFF = 21    # 1 after a remove_cable event
I_LEADERS_OFF = 22  # 1 after a stop_leaders event
I_NZONES = 23       # forbidden disks for new leaders in use (rows of State.zones)
I_CAB_BROKEN = 24   # link-steps skipped because a link was longer than cable.break_length
I_PHENO_STEP = 25   # step at which the phenotype rules started (the release)
I_BOUNDARY_OFF = 26  # 1 after a remove_boundary event
I_PAIR_NEED = 27    # pair slots needed when the half list's slots overflowed
I_NLIMIT = 28       # steps at which some element's move was shortened to engine.step_limit
N_INTS = 32
MAX_ZONES = 64
MAX_LINKS = 3  # cable links per element (the unhidden-neighbour rule allows at most three)
# Columns of State.divlog (float64, one row per division not yet written to the trajectory):
# the centre [l0], then the tags of the mother (the cell that keeps its tag) and of the new
# daughter, exact as float64 (tags < 2**53).
DL_X, DL_Y, DL_MOTHER, DL_DAUGHTER = 0, 1, 2, 3
DL_WIDTH = 4

# ---------------------------------------------------------------------------- return codes
OK = 0
NEED_CAPACITY = 1   # fewer free cell slots than max_divisions_per_step
NEED_RNG = 2        # the random buffer cannot serve the next step
NEED_DIVLOG = 3     # the division log is full
NEED_NBR = 4        # a neighbour list overflowed its width
NEED_PAIRS = 5      # the half list has more pairs than its slots (engine.pair_list = "half")
ERR_NAN = 10        # a non-finite position
ERR_DISP = 11       # an element moved more than max_displacement in one step
ERR_BOX = 12        # an element left the box
ERR_LENGTH = 13     # a cell reached the divergence R_contr of the intracellular force
ERROR_TEXT = {
    ERR_NAN: "a position became NaN or infinite",
    ERR_DISP: "an element moved more than engine.max_displacement in one step (the step is "
              "unstable)",
    ERR_BOX: "an element left the box",
    ERR_LENGTH: "the cell reached the divergence of the intracellular force (l >= R_contr)",
}

# ---------------------------------------------------------------------------- chunks
# the most chunks a parallel pass splits into (the force pass has a scratch row per chunk)
MAX_CHUNKS = 256



@njit(cache=True)
def chunks(n):
    """Number of chunks a parallel pass splits n items into (fixed: results never depend on it).

    512 items or more per chunk.  128 (58 chunks at the paper's 7k elements, to balance two
    threads within a chunk) was slower on one thread and no faster on two: each chunk has its
    own scratch row, and more rows leave the caches (docs/PERFORMANCE.md)."""
    return max(1, min(MAX_CHUNKS, n // 512))

