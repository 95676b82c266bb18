"""``epifinger claims``: the claims report from the command line."""

from __future__ import annotations

import shlex

from ..cliparse import folder_name

EXIT_INTERRUPTED = 130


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
        ``note: ...`` when the scale's verdicts mean nothing (``tiny``: each verdict is then
        ``meaningless (pass)`` or ``meaningless (fail)``, as in index.html), then the verdicts.
    """
    from .plan import SCALES
    from .report import verdict_word

    sc = SCALES.get(scale)
    meaningful = not (sc is not None and sc.warning)
    lines = [f"note: {sc.warning}"] if not meaningful else []
    lines += [f"{r['id']:<4} {verdict_word(r['verdict'], meaningful):<5} "
              f"{r['pass_fraction']:>4.0%}  {r['claim']}" for r in records]
    return lines


def rerun_command(args) -> str:
    """The command line that goes on with this report."""
    words = ["epifinger", "claims", "-o", str(args.output), "--scale", args.scale,
             "--seeds", str(args.seeds)]
    if args.workers is not None:
        words += ["--workers", str(args.workers)]
    if args.scheduler:
        words += ["--scheduler", args.scheduler]
    if args.in_process:
        words.append("--in-process")
    if args.quiet:
        words.append("--quiet")
    for x in args.set or ():
        words += ["--set", x]
    return shlex.join(words)


def _cmd_claims(args) -> int:
    from ..sweep.interrupt import Guard
    from .report import claims_report

    with Guard(f"epifinger claims: interrupted; what is done is kept (the strip, finished "
               f"runs, measurements), the rest goes on from its last checkpoint: rerun "
               f"`{rerun_command(args)}` to go on") as guard:
        try:
            records = claims_report(args.output, seeds=args.seeds, scale=args.scale,
                                    workers=args.workers, scheduler=args.scheduler,
                                    quiet=args.quiet, processes=not args.in_process,
                                    sets=args.set or ())
            guard.check()  # a signal whose KeyboardInterrupt a library swallowed
        except KeyboardInterrupt:
            guard.say()
            return EXIT_INTERRUPTED
    for line in verdict_lines(records, args.scale):
        print(line)
    print(f"{args.output}/claims.json, {args.output}/index.html")
    return 0


def add_parser(subparsers) -> None:
    from .plan import SCALES

    scales = "; ".join(f"{k}: {v.description}, {v.duration}" for k, v in SCALES.items())
    p = subparsers.add_parser(
        "claims", help="check the paper's claims C1-C12 over seeds; writes claims.json and "
                       "index.html",
        description="Run the experiments S1-S7 and the C12 variants as sweeps (resumable: a "
                    "rerun goes on where it stopped), evaluate claims C1-C12 (docs/CLAIMS.md) "
                    "and write REPORT/claims.json and REPORT/index.html. Ctrl-C or SIGTERM "
                    "stops it within seconds at any stage (exit status 130) and says how to "
                    "go on. Times are on 2 cores (docs/PERFORMANCE.md).")
    p.add_argument("-o", "--output", type=folder_name, required=True, metavar="REPORT",
                   help="report folder: new, empty, or an earlier report to go on with")
    p.add_argument("--seeds", type=int, default=5,
                   help="replicate seeds per experiment and per C12 variant (default 5)")
    p.add_argument("--scale", choices=tuple(SCALES), default="demo",
                   help=f"strip and times ({scales}; default demo)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="LocalCluster worker processes (default: the cores)")
    p.add_argument("--in-process", action="store_true",
                   help="the LocalCluster's workers are threads of this process, not processes "
                        "(one run steps at a time: slower; for debugging)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="use a running Dask scheduler")
    p.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE",
                   help="override one parameter in every experiment's config, after the "
                        "scale's own keys (repeatable): the whole report under one model "
                        "reading, e.g. --set cell.core=none; a report folder keeps its "
                        "own --set keys (report.json), other keys need another folder")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=_cmd_claims)
