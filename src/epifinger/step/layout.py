"""The layout every stage of the step shares: parameter vectors, state indices, return codes.

The compiled step takes its parameters as two flat float64 vectors, ``P`` (the engine's:
indices ``P_*``) and ``Q`` (the phenotype rules': ``Q_*``), and keeps the scalars it changes in
the int64 vector ``State.ints`` (``I_*``).  This module names those positions, the cell types,
the return codes of :func:`epifinger.step.order.advance` and the fixed chunking of the parallel
passes.  It imports nothing of the package: every stage and every rule imports it, downward.
"""

from __future__ import annotations

from numba import njit

# ---------------------------------------------------------------------------- parameter vector P
# (the graded increments of adhesion and contraction are per type: tables gadh, gfcontr)
(P_DT, P_LX, P_LY, P_YTOP, P_WALL_K, P_WALL_R, P_RCC_F, P_RCC_MIN, P_RCC_MAX, P_RREP_F,
 P_RCONTR, P_LCAP, P_FEXP, P_M_FM, P_M_FN, P_M_R, P_P_PLUS, P_KMINUS0, P_CTRANS, P_TRELAX,
 P_P_DIV, P_DIV_R, P_SKIN, P_MAXDISP, P_RDIV_EXT, P_XI_EXT,
 P_PERIODIC, P_RLIST, P_MAXDIV, P_RANGE_GROW, P_DIV_RMIN, P_LEADER_DAUGHTER_G) = range(32)
N_PARAMS = 32

# ---------------------------------------------------------------------------- rules' vector Q
(Q_LEADER, Q_GRADED, Q_BOUNDARY, Q_CABLE, Q_P_SEL, Q_MAXLEAD, Q_EXCL, Q_MARGIN, Q_START,
 Q_RNEI_L, Q_MIN_BEHIND, Q_MAX_FRONT, Q_CAND_FRONT, Q_DIR, Q_D, Q_RLC, Q_PULL, Q_RNEI_B,
 Q_E1, Q_E2, Q_EXIT, Q_MAXDEF, Q_BEVERY, Q_CAB_F, Q_CAB_EXP, Q_CAB_R, Q_CAB_FORM, Q_LINKMAX,
 Q_BREAK, Q_TIP, Q_CAB_CAP, Q_EXIT_RULE, Q_G_RELAX, Q_WALLS_OPEN, Q_MAXDEF_OPEN,
 Q_OPEN_RATIO, Q_OPEN_FACTOR) = range(37)
N_Q = 37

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

