"""Figure and table of a phase-diagram sweep (studies/phase_diagram.toml): fingers per 100 l0
and mean L_f over leader.m_max x adhesion.f_adh_leader, medians over seeds, the paper's point
marked.

    python studies/phase_diagram.py SWEEP -o docs/figures/phase_diagram

Writes PREFIX.png and PREFIX.csv (one row per grid point: medians, IQR, seeds, failed runs).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import xarray as xr

X, Y = "leader.m_max", "adhesion.f_adh_leader"
PAPER = {X: 3.5, Y: 5.6}
PANELS = {"fingers_per_100": "fingers per 100 l0", "mean_finger_length": "mean L_f [l0]"}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep", type=Path)
    ap.add_argument("-o", "--output", type=Path, required=True, help="prefix of .png and .csv")
    args = ap.parse_args(argv)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ds = xr.open_dataset(args.sweep / "results.nc").isel(time=-1)
    ok = ds["failed"] == 0
    fig, axes = plt.subplots(1, len(PANELS), figsize=(5 * len(PANELS), 4), layout="constrained")
    rows = []
    for ax, (name, label) in zip(axes, PANELS.items()):
        v = ds[name].where(ok)
        if name == "mean_finger_length":
            v = v.fillna(0.0).where(ok)  # no finger: mean length 0
        med = v.median("replicate").transpose(Y, X)
        im = ax.pcolormesh(ds[X], ds[Y], med, shading="nearest", cmap="viridis")
        fig.colorbar(im, ax=ax, label=label)
        for i, y in enumerate(ds[Y].values):
            for j, x in enumerate(ds[X].values):
                ax.text(x, y, f"{float(med[i, j]):.2g}", ha="center", va="center",
                        color="w", fontsize=9)
        ax.plot(PAPER[X], PAPER[Y], marker="*", ms=18, mfc="none", mec="r", mew=2,
                label="the paper's point")
        ax.set_xlabel("leader extra propulsion m_max [F0]")
        ax.set_ylabel("leader adhesion f_adh_leader [F0]")
        ax.set_title(f"{label} at t = {float(ds.time):g} t0 (median over seeds)")
        ax.legend(loc="upper left", fontsize=7)
    fig.savefig(args.output.with_suffix(".png"), dpi=130)
    for x in ds[X].values:
        for y in ds[Y].values:
            p = ds.sel({X: x, Y: y})
            good = p["failed"].values == 0
            rec = {X: float(x), Y: float(y), "seeds": int(good.sum()),
                   "failed": int((p["failed"].values == 1).sum())}
            for name in PANELS:
                vals = p[name].values[good]
                if name == "mean_finger_length":
                    vals = np.nan_to_num(vals)
                q = np.percentile(vals, [25, 50, 75]) if vals.size else [np.nan] * 3
                rec.update({f"{name}_median": q[1], f"{name}_q25": q[0], f"{name}_q75": q[2]})
            rows.append(rec)
    import pandas as pd
    pd.DataFrame(rows).to_csv(args.output.with_suffix(".csv"), index=False, float_format="%.4g")
    print(pd.DataFrame(rows).to_string(index=False))


if __name__ == "__main__":
    main()
