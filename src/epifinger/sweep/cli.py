"""``epifinger sweep``: run a sweep spec on Dask; ``--metrics`` lists what it can measure."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from ..cliparse import folder_name
from ..params import ConfigError

EXIT_OK, EXIT_UNFINISHED, EXIT_INTERRUPTED = 0, 1, 130


def _cmd_sweep(args) -> int:
    from .metrics import METRICS
    from .spec import SPEC_KEYS, load_spec

    if args.metrics:
        for name, m in METRICS.items():
            print(f"{name:<22} {m.line}")
        return EXIT_OK
    if args.keys:
        for name, line in SPEC_KEYS.items():
            print(f"{name:<12} {line}")
        return EXIT_OK
    if args.spec is None:
        raise ConfigError("give a spec file (SPEC.toml), or --metrics to list the metrics")
    spec = load_spec(args.spec)
    _check_cluster_options(args)
    if args.workers is not None:
        spec.workers = args.workers
    if args.dry_run:
        if not args.slurm:
            raise ConfigError("--dry-run goes with --slurm (it prints the job script)")
        from .driver import slurm_cluster
        cluster = slurm_cluster(spec)
        try:
            print(cluster.job_script())
        finally:
            cluster.close()
        n = len(spec.points) * spec.replicates
        print(f"# {n} runs ({len(spec.points)} points x {spec.replicates} replicates) on "
              f"{spec.slurm.get('jobs', 1)} jobs; nothing was submitted")
        return EXIT_OK
    if args.output is None:
        raise ConfigError("-o/--output SWEEP is required")
    from .driver import check_sweep_folder, run_sweep
    from .interrupt import Guard

    check_sweep_folder(args.output)  # before anything is written: not a folder of other files
    with Guard(f"epifinger sweep: interrupted; finished runs are kept, the others go on from "
               f"their last checkpoint: rerun `{rerun_command(args)}` to go on") as guard:
        try:
            # (a --scheduler that cannot be reached is refused before anything is written)
            res = run_sweep(spec, args.output, scheduler=args.scheduler, slurm=args.slurm,
                            quiet=args.quiet, processes=not args.in_process)
            guard.check()  # a signal whose KeyboardInterrupt a library swallowed
        except KeyboardInterrupt:
            guard.say()
            return EXIT_INTERRUPTED
    print(f"{res.path}: {res.tasks} runs ({res.ran} run now, {res.skipped} already done, "
          f"{res.failed} failed, {res.unfinished} unfinished); {len(res.table)} rows in "
          + ", ".join(str(p) for p in res.files))
    if res.unfinished:
        print(f"epifinger sweep: {res.unfinished} runs did not finish (their rows say why); "
              "rerun the same command to try them again", file=sys.stderr)
        return EXIT_UNFINISHED
    return EXIT_OK


def _check_cluster_options(args) -> None:
    """The options of the LocalCluster (--workers, --in-process) act only on the cluster this
    command starts: with --scheduler or --slurm they would be ignored, so they are refused."""
    from .driver import cluster_options_refused

    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers {args.workers}: must be >= 1")
    why = cluster_options_refused(args.workers, args.in_process, args.scheduler, args.slurm)
    if why:
        raise ConfigError(why)


def rerun_command(args) -> str:
    """The command line that goes on with this sweep (what was given, in the same order)."""
    words = ["epifinger", "sweep", str(args.spec), "-o", str(args.output)]
    if args.scheduler:
        words += ["--scheduler", args.scheduler]
    if args.slurm:
        words.append("--slurm")
    if args.workers is not None:
        words += ["--workers", str(args.workers)]
    if args.in_process:
        words.append("--in-process")
    if args.quiet:
        words.append("--quiet")
    return shlex.join(words)


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep", help="run a parameter and seed sweep on Dask (resumable; docs/SWEEPS.md)",
        description="Run every point x replicate of a sweep spec (a TOML file) on a Dask "
                    "cluster: a LocalCluster of single-thread workers by default. Finished runs "
                    "are skipped on a rerun; interrupted ones go on from their last checkpoint. "
                    "Ctrl-C or SIGTERM stops it within seconds (exit status 130) and says how to "
                    "go on.")
    p.add_argument("spec", nargs="?", type=Path, metavar="SPEC.toml",
                   help="the sweep spec (keys: `epifinger sweep --keys`)")
    p.add_argument("-o", "--output", type=folder_name, metavar="SWEEP",
                   help="sweep folder: runs/KEY/ per run, results.csv, .parquet, .nc")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="use a running Dask scheduler (e.g. tcp://host:8786)")
    p.add_argument("--slurm", action="store_true",
                   help="start workers as SLURM jobs with dask-jobqueue ([slurm] of the spec)")
    p.add_argument("--dry-run", action="store_true",
                   help="with --slurm: print the job script that would be submitted, run nothing")
    p.add_argument("--workers", type=int, metavar="N",
                   help="LocalCluster worker processes (default: spec's workers, else cores)")
    p.add_argument("--in-process", action="store_true",
                   help="the LocalCluster's workers are threads of this process, not processes "
                        "(the simulation holds the GIL: one run steps at a time; for "
                        "debugging, or where processes cannot be started)")
    p.add_argument("--metrics", action="store_true", help="list the metric names and exit")
    p.add_argument("--keys", action="store_true", help="list the keys of a spec and exit")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="epifinger-sweep")
    sub = ap.add_subparsers(dest="command", required=True)
    add_parser(sub)
    return ap
