"""Markdown tables of the phenotype validation (``phenotype_claims.json`` written by
``tests/test_validate_phenotype.py`` into ``$EPIFINGER_VALIDATION_DIR``), as in docs/VALIDATION.md.

    python studies/validation_tables.py VALIDATION_DIR/phenotype_claims.json
"""

from __future__ import annotations

import json
import sys


def fmt(x, nd=2):
    return "-" if x is None else f"{x:.{nd}f}" if isinstance(x, float) else str(x)


def main(path):
    d = json.loads(open(path).read())
    if "C1" in d:
        print("| seed | fingers (L x W, L/W, tip/front speed) | demotions | detachments | pass |")
        print("|---|---|---|---|---|")
        for seed, r in d["C1"]["values"].items():
            if r.get("blowup"):
                print(f"| {seed} | blow-up | | | False |")
                continue
            fs = "; ".join(f"{f['L']:.1f} x {f['W']:.1f}, {f['aspect']:.2f}, "
                           f"{f['tip_speed']:.3f}/{f['front_speed']:.4f}" for f in r["fingers"])
            print(f"| {seed} | {fs} | {r['demotions']} | {r['detachments']} | {r['pass']} |")
        print(f"\nC1 pass fraction: {d['C1']['pass_fraction']:.2f}\n")
    if "C2" in d:
        print("| seed | std(h) | longest bump | finger-sized bumps | pass |\n|---|---|---|---|---|")
        for seed, r in d["C2"]["values"].items():
            if r.get("blowup"):
                print(f"| {seed} | blow-up | | | False |")
                continue
            print(f"| {seed} | {r['front_std']:.2f} | {r['longest_bump']:.1f} | {r['fingers']} | "
                  f"{r['pass']} |")
        print(f"\nC2 pass fraction: {d['C2']['pass_fraction']:.2f}\n")
    if "C3" in d:
        c = d["C3"]
        print("| seed | longest finger L_f | demotions | pass |\n|---|---|---|---|")
        for seed, r in c["values"].items():
            if r.get("blowup"):
                print(f"| {seed} | blow-up | | False |")
                continue
            print(f"| {seed} | {r['L_f']:.1f} | {r['demotions']} | {r['pass']} |")
        print(f"\nC3: S1 median L_f {c['L_f_full_median']:.1f}; demotions per run S6 "
              f"{c['demotions_s6_mean']:.1f}, S1 {c['demotions_s1_mean']:.1f}; pass fraction "
              f"{c['pass_fraction']:.2f}\n")
    for cid in ("C9", "C10"):
        if cid not in d:
            continue
        print(f"{cid}:\n\n| seed | finger | L(t_r) | L(+100) | L(+200) | f30(t_r) | f30(+50) | "
              "f30(+100) | sideways(+100) |\n|---|---|---|---|---|---|---|---|---|")
        for seed, per in d[cid]["values"].items():
            if per.get("blowup"):
                print(f"| {seed} | blow-up | | | | | | | |")
                continue
            for fing, by in per.items():
                g = lambda t, k: by.get(t, {}).get(k)  # noqa: E731
                print(f"| {seed} | {fing} | {fmt(g('0.0', 'length'), 1)} | "
                      f"{fmt(g('100.0', 'length'), 1)} | {fmt(g('200.0', 'length'), 1)} | "
                      f"{fmt(g('0.0', 'f30'))} | {fmt(g('50.0', 'f30'))} | "
                      f"{fmt(g('100.0', 'f30'))} | {fmt(g('100.0', 'sideways'))} |")
        print()


if __name__ == "__main__":
    main(sys.argv[1])
