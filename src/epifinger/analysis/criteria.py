"""The thresholds of the claims C1-C12 and of the invariant I1, each written once.

The paper states its results in words; docs/CLAIMS.md ("The criteria") turns each into
numbers, this project's reading of the sentences (the paper gives none).  These constants are
those numbers: the claims' helpers (:mod:`.claims`, ``passes_*``), the claims report's
verdicts and criterion texts (``epifinger.report.evaluate``), the sweep metrics
(``epifinger.sweep.metrics``) and the per-frame measurements (:mod:`.measure`) read them from
here.  A change of one is a change of docs/CLAIMS.md first.
"""

from __future__ import annotations

__all__ = [
    "PASS_FRACTION", "C1_LENGTH", "C1_ASPECT", "C1_TIP_SPEED_RATIO", "C1_DEMOTIONS_PER_FINGER",
    "meets_c1_size", "C2_FRONT_STD", "C3_LENGTH_FRACTION", "C3_DEMOTION_RATIO",
    "C4_LENGTH_FRACTION", "C4_T_L_CORRELATION", "C4_T_IN_KEPT", "C4_FRONT_STD_RATIO",
    "C4_PROTRUSION_RATIO", "C5_SPEARMAN", "C5_TIP_BASE_RATIO", "C6_F30", "C7_TIP_OVER_REST",
    "C7_REST_FROM", "C7_MID", "C7_D_MIN", "C8_EDGE_S", "C8_CENTRE_S", "C8_EDGE_OVER_CENTRE",
    "C9_LENGTH_KEPT", "C9_F30_KEPT", "C10_LENGTH_KEPT", "C10_F30", "C10_SIDEWAYS", "C11_DEPTH",
    "C11_FRACTION", "C12_VARIATION", "CELL_SIZE_LIMITS",
]

#: a claim holds when it holds in at least this fraction of the seeds (docs/CLAIMS.md, C1)
PASS_FRACTION = 0.8

# C1 (docs/CLAIMS.md): a stable finger at t_main, "an attached finger with L_f >= 10 l0 and
# L_f/W_f >= 1.5, whose tip moves at >= 1.5x the baseline front speed, with <= 2 leader
# demotions per finger"; C2 and C12 reuse its size criterion and the whole of it
C1_LENGTH = 10.0  # l0: L_f at least
C1_ASPECT = 1.5  # L_f / W_f at least
C1_TIP_SPEED_RATIO = 1.5  # the tip's speed over the baseline front's, at least
C1_DEMOTIONS_PER_FINGER = 2  # leader demotions per finger, at most


def meets_c1_size(length: float, aspect: float) -> bool:
    """C1's size criterion: L_f >= :data:`C1_LENGTH` and L_f/W_f >= :data:`C1_ASPECT`."""
    return length >= C1_LENGTH and aspect >= C1_ASPECT


# C2 (docs/CLAIMS.md): without leaders, no bump of C1's size and std(h) <= 3 l0
C2_FRONT_STD = 3.0  # l0

# C3 (docs/CLAIMS.md): without graded followers, L_f <= 0.3 L_f(S1) and demotions >= 3x S1's
C3_LENGTH_FRACTION = 0.3
C3_DEMOTION_RATIO = 3.0

# C4 (docs/CLAIMS.md): without the cable, (a) L_f >= 0.5 L_f(S1); (b) Pearson >= 0.7 between
# the T_l(d) profiles; (c) the edge T_in drops by >= 50 % (kept at most 0.5 of S1's); (d)
# std(h) >= 1.5x and one-cell protrusions >= 2x per 100 l0
C4_LENGTH_FRACTION = 0.5
C4_T_L_CORRELATION = 0.7
C4_T_IN_KEPT = 0.5
C4_FRONT_STD_RATIO = 1.5
C4_PROTRUSION_RATIO = 2.0

# C5 (docs/CLAIMS.md): Spearman rho(speed, d) <= -0.7, tip-bin speed >= 2x the base bin's
C5_SPEARMAN = -0.7
C5_TIP_BASE_RATIO = 2.0

# C6 (docs/CLAIMS.md): f30 >= 0.5 in the finger (isotropic: 1/6)
C6_F30 = 0.5

# C7 (docs/CLAIMS.md): the tip bin (d in [0, 0.1]) is the largest, > 0 and >= 3x max |T_l|
# over d >= 0.2; mean T_l < 0 over d in [0.3, 0.8]; its minimum at 0.3 <= d_min <= 0.7
C7_TIP_OVER_REST = 3.0
C7_REST_FROM = 0.2
C7_MID = (0.3, 0.8)
C7_D_MIN = (0.3, 0.7)

# C8 (docs/CLAIMS.md): T_in > 0 over |s| >= 0.4, its mean >= 2x the mean over |s| <= 0.1
C8_EDGE_S = 0.4
C8_CENTRE_S = 0.1
C8_EDGE_OVER_CENTRE = 2.0

# C9 (docs/CLAIMS.md): leader removed, cable kept: L_f(t_r + 100) >= 0.7 L_f(t_r) and
# f30(t_r + 100) <= 0.6 f30(t_r)
C9_LENGTH_KEPT = 0.7
C9_F30_KEPT = 0.6

# C10 (docs/CLAIMS.md): leader and cable removed: L_f(t_r + 200) <= 0.5 L_f(t_r); at t_r + 100
# f30 <= 0.25 and the sideways (60-120 deg) fraction >= 0.4
C10_LENGTH_KEPT = 0.5
C10_F30 = 0.25
C10_SIDEWAYS = 0.4

# C11 (docs/CLAIMS.md): >= 70 % of divisions lie more than 5 l0 below h(x)
C11_DEPTH = 5.0  # l0
C11_FRACTION = 0.7

# C12 (docs/CLAIMS.md): C1 still holds with each varied parameter at -30 % and +30 %
C12_VARIATION = 0.3

#: I1 (docs/CLAIMS.md, "Invariants"; issue 31): <= 2 % of cells collapsed (shorter than 0.1
#: l0), no leader shorter than 0.3 l0, the leaders' median length >= 1 l0, the graded
#: followers' median >= 0.9x the bulk's
CELL_SIZE_LIMITS = {"collapsed_fraction": 0.02, "leader_min": 0.3, "leader_median": 1.0,
                    "graded_over_bulk": 0.9}
