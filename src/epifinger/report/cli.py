"""``epifinger claims``: the claims report from the command line."""

from __future__ import annotations

from pathlib import Path


def verdict_lines(records: list[dict], scale: str) -> list[str]:
    """The lines ``epifinger claims`` prints: one per claim, with the scale's warning first.

    Parameters
    ----------
    records : list of dict
        The records of ``claims.json`` (``id``, ``verdict``, ``pass_fraction``, ``claim``).
    scale : str
        The report's scale (a key of :data:`epifinger.report.plan.SCALES`).

    Returns
    -------
    list of str
        ``note: ...`` when the scale's verdicts mean nothing (``tiny``), then the verdicts.
    """
    from .plan import SCALES

    sc = SCALES.get(scale)
    lines = [f"note: {sc.warning}"] if sc is not None and sc.warning else []
    lines += [f"{r['id']:<4} {r['verdict']:<5} {r['pass_fraction']:>4.0%}  {r['claim']}"
              for r in records]
    return lines


def _cmd_claims(args) -> int:
    from .report import claims_report

    try:
        records = claims_report(args.output, seeds=args.seeds, scale=args.scale,
                                workers=args.workers, scheduler=args.scheduler,
                                quiet=args.quiet)
    except KeyboardInterrupt:
        print(f"epifinger: claims interrupted; rerun the same command to go on in "
              f"{args.output}")
        return 130
    for line in verdict_lines(records, args.scale):
        print(line)
    print(f"{args.output}/claims.json, {args.output}/index.html")
    return 0


def add_parser(subparsers) -> None:
    from .plan import SCALES

    scales = "; ".join(f"{k}: {v.description}" for k, v in SCALES.items())
    p = subparsers.add_parser(
        "claims", help="check the paper's claims C1-C12 over seeds; writes claims.json and "
                       "index.html",
        description="Run the experiments S1-S7 and the C12 variants as sweeps (resumable: a "
                    "rerun goes on where it stopped), evaluate claims C1-C12 (docs/CLAIMS.md) "
                    "and write REPORT/claims.json and REPORT/index.html.")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="REPORT",
                   help="report folder")
    p.add_argument("--seeds", type=int, default=5,
                   help="replicate seeds per experiment and per C12 variant (default 5)")
    p.add_argument("--scale", choices=tuple(SCALES), default="paper",
                   help=f"strip and times ({scales}; default paper)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="LocalCluster worker processes (default: the cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="use a running Dask scheduler")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=_cmd_claims)
