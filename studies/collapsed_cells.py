"""What holds a collapsed cell (length < 0.1 l0) short: the forces on its two elements along
its axis, from a run folder's checkpoint (issue 18, hypothesis 6).

    python studies/collapsed_cells.py RUN [RUN ...] [--below 0.1]

For every cell shorter than ``--below`` [l0] it evaluates, on the checkpoint's state and with
the run's own parameters, the outward component (along the cell's axis, away from its partner)
of the intracellular force, of the sum of pair forces of the other cells' elements within R_cc
of the pair, and of the contact-inhibited propulsion, averaged over the two elements, and prints
their medians and how many cells the pair forces compress (outward component < 0).
"""

from __future__ import annotations

import argparse

import numpy as np

from epifinger.engine import build_parameters
from epifinger.io.checkpoint import checkpoint_path, load_state
from epifinger.io.config import load
from epifinger.state import LEADER


def outward_forces(run: str, below: float = 0.1) -> dict:
    s, _ = load_state(checkpoint_path(run))
    cfg = load(f"{run}/config.toml")
    _, T = build_parameters(cfg)
    cc, ad = cfg.cell, cfg.adhesion
    n = s.n_cells
    x = s.x[: 2 * n]
    cells = np.arange(2 * n) // 2
    short = np.flatnonzero((s.clen[:n] < below) & (s.ctype[:n] != LEADER))
    rows = []
    for c in short:
        comp = np.zeros(3)
        for i, p in ((2 * c, 2 * c + 1), (2 * c + 1, 2 * c)):
            d = x[p] - x[i]
            l = max(np.hypot(*d), 1e-12)
            out = -d / l  # away from the partner
            g = 0.5 * (s.g[2 * c] + s.g[2 * c + 1])
            fc = T.f_contr[s.ctype[c]] + T.f_contr_ext[s.ctype[c]] * g
            comp[0] += fc * -l / (cc.R_contr - l) + cc.f_exp / l  # along -d/l: outward
            dd = x[i] - x
            r = np.hypot(dd[:, 0], dd[:, 1])
            rc = np.maximum(s.rcc[c], s.rcc[cells])
            near = np.flatnonzero((r < rc) & (cells != c))
            F = np.zeros(2)
            R = d / l
            for j in near:
                w = (1.0 - ad.R_rep_factor) * rc[j]
                f_adh = (T.f_adh[s.ctype[c], s.ctype[cells[j]]]
                         + T.f_adh_g[s.ctype[c], s.ctype[cells[j]]] * (s.g[i] + s.g[j]))
                a = f_adh * 3 ** 1.5 / 2 / w
                q = rc[j] - r[j]
                F += a * q * (q * q / (w * w) - 1.0) * dd[j] / max(r[j], 1e-12)
                R -= dd[j] / max(r[j], 1e-12)
            comp[1] += F @ out
            front = (i & 1) == s.front[c]
            m0 = (cc.m_front_motile if s.motile[c] else cc.m_front_nonmotile) if front \
                else cc.m_rear
            comp[2] += (-m0 * R / (len(near) + 1)) @ out
        rows.append(comp / 2)
    rows = np.array(rows).reshape(-1, 3)
    return {"cells": int(n), "short": int(len(short)), "rows": rows}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--below", type=float, default=0.1)
    args = ap.parse_args(argv)
    for run in args.runs:
        r = outward_forces(run, args.below)
        m = np.median(r["rows"], axis=0) if len(r["rows"]) else [np.nan] * 3
        comp = int((r["rows"][:, 1] < 0).sum()) if len(r["rows"]) else 0
        print(f"{run}: {r['short']} of {r['cells']} cells shorter than {args.below} l0; "
              f"median outward force per element [F0]: intracellular {m[0]:+.3f}, pairs "
              f"{m[1]:+.3f}, propulsion {m[2]:+.3f}; the pair forces compress {comp} of them")


if __name__ == "__main__":
    main()
