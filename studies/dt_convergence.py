"""The table of docs/TIMESTEP.md from the results of the sweep ``studies/dt_convergence.toml``.

    epifinger sweep studies/dt_convergence.toml -o studies/out/dt/sweep
    python studies/dt_convergence.py studies/out/dt/sweep

Prints mean +- standard error over the replicate seeds of each dt.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

COLUMNS = {"mean_speed": "mean speed [l0/t0]", "front_height": "front advance [l0]",
           "front_std": "std(h) [l0]"}


def table(df: pd.DataFrame) -> str:
    lines = ["| dt [t0] | " + " | ".join(COLUMNS.values()) + " | seeds |",
             "|---" * (len(COLUMNS) + 2) + "|"]
    ok = df[df["error"].fillna("") == ""]
    for dt, g in sorted(ok.groupby("run.dt"), key=lambda kv: -kv[0]):
        cells = []
        for k in COLUMNS:
            v = g[k].to_numpy(float)
            err = v.std(ddof=1) / np.sqrt(v.size) if v.size > 1 else 0.0
            cells.append(f"{v.mean():.4g} +- {err:.2g}")
        lines.append(f"| {dt:g} | " + " | ".join(cells) + f" | {len(g)} |")
    failed = df[df["error"].fillna("") != ""]
    for _, r in failed.iterrows():
        lines.append(f"(dt = {r['run.dt']:g}, seed {r['seed']}: {r['error']})")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep", type=Path, help="the sweep folder (holds results.csv)")
    args = ap.parse_args(argv)
    print(table(pd.read_csv(args.sweep / "results.csv", keep_default_na=False,
                            na_values=[""])))


if __name__ == "__main__":
    main()
