"""The ``epifinger`` command: parses arguments, then calls the same functions a notebook would."""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
from pathlib import Path

from . import __version__
from .cliparse import OneLineParser, folder_name, note_line, set_command
from .outdir import OutputRefused
from .params import ConfigError

DESCRIPTION = """\
Simulate, analyse and draw the leader-cell fingering of an epithelial sheet (Yang & Levine):
prepare a walled strip of cells, release it with leader cells, graded followers and a cable,
grow fingers, measure them, and draw the paper's figures and movies; plus the continuum theory
of the front's stability. Lengths are in cell lengths l0, times in t0, forces in F0."""

EPILOG = """\
a first session:
  epifinger presets                           the built-in experiments (s1 ... s7, paper, demo)
  epifinger prepare paper -o strip/           prepare the paper's strip once
  epifinger run s1 --from strip/ -o s1/       grow a finger (leader, followers, cable)
  epifinger analyze s1/                       the finger's length, width, speeds, tractions
  epifinger figures s1/                       the paper's panels into s1/figures/
  epifinger movie s1/ --color speed           a movie of the run
  epifinger branch s1/ s4 -o s4/              remove the leader at s1's end, t = 610 (Fig 4)
  epifinger demo                              all of it on a small strip, in a few minutes

exit codes: 0 done, 2 bad input (one line naming the option), 3 blow-up, 130 interrupted
(checkpointed: `epifinger resume` goes on). Every command takes --help."""


EXIT_OK, EXIT_BAD_INPUT, EXIT_BLOWUP, EXIT_INTERRUPTED = 0, 2, 3, 130


def _config(args):
    from .io.config import base_note, load, presets
    sets = list(args.set or [])
    if getattr(args, "protocol", None):
        sets.append(f'prepare.protocol="{args.protocol}"')
    if getattr(args, "until", None) is not None:
        sets.append(f"run.until={args.until!r}")
    # a run from a strip prepared already (run --from, branch): its prepare.* keys cannot act,
    # so they are not checked together (the run notes those that differ from the strip's)
    prepared = (getattr(args, "from_dir", None) is not None
                or getattr(args, "command", None) == "branch")
    cfg = load(args.config, sets, prepared=prepared)
    if args.config not in presets():  # a file: say which base it started from
        note = base_note(args.config)
        if note:
            note_line(note)
    return cfg


def _report(res, quiet: bool) -> int:
    limited = _limited_steps(res.path)
    if limited:
        note_line(f"{limited} steps had an element's move shortened to engine.step_limit "
                  "(summary.json limited_steps): those moves are not the model's; if they are "
                  "many, the step is unstable at this run.dt")
    if not quiet:
        print(f"{res.path}: {res.exit_reason} after {res.steps} steps, {res.cells_start} -> "
              f"{res.cells_end} cells, {res.wall_time_s:.1f} s stepping"
              + (f" ({res.message})" if res.message else "")
              + (f"; `epifinger resume {shlex.quote(str(res.path))}` goes on"
                 if res.exit_reason == "interrupted" else ""))
    if res.exit_reason == "interrupted":
        return EXIT_INTERRUPTED
    return EXIT_OK


def _limited_steps(path) -> int:
    try:
        d = json.loads((Path(path) / "summary.json").read_text())
        return int(d.get("diagnostics", {}).get("limited_steps", 0))
    except (OSError, ValueError, TypeError):
        return 0


def cmd_run(args) -> int:
    from .runner import run
    if args.from_dir is not None and args.protocol:
        raise ConfigError(f"--protocol {args.protocol}: the strip of --from is prepared "
                          "already; --protocol applies to a strip prepared by this command")
    cfg = _config(args)
    return _report(run(cfg, args.output, from_dir=args.from_dir, force=args.force,
                       quiet=args.quiet, threads=args.threads), args.quiet)


def cmd_prepare(args) -> int:
    from .runner import prepare
    cfg = _config(args)
    return _report(prepare(cfg, args.output, force=args.force, quiet=args.quiet,
                           threads=args.threads), args.quiet)


def cmd_resume(args) -> int:
    from .runner import resume
    return _report(resume(args.folder, until=args.until, quiet=args.quiet,
                          threads=args.threads), args.quiet)


def cmd_branch(args) -> int:
    from .runner import branch
    cfg = _config(args)
    return _report(branch(args.source, cfg, args.output, force=args.force, quiet=args.quiet,
                          threads=args.threads), args.quiet)


def cmd_presets(args) -> int:
    from .io.config import presets
    for name, desc in presets().items():
        print(f"{name:<10} {desc}")
    return EXIT_OK


def cmd_config(args) -> int:
    from .io.config import to_toml
    print(to_toml(_config(args)), end="")
    return EXIT_OK


def cmd_bench(args) -> int:
    from .bench import bench
    from .engine import check_threads
    args.threads = check_threads(args.threads)  # None: all of numba's threads, as for run
    for n in args.n:
        if n < 100:
            raise ConfigError(f"--n {n}: must be >= 100 particles")
    if not (args.seconds > 0 and math.isfinite(args.seconds)):
        raise ConfigError(f"--seconds {args.seconds:g}: must be a finite number of seconds > 0")
    results = [bench(n, threads=args.threads, seconds=args.seconds, pair_list=args.pair_list)
               for n in args.n]
    for r in results:
        if args.json:
            print(json.dumps({"n": r["n"], "threads": r["threads"],
                              "particle_steps_per_s": r["particle_steps_per_s"]}))
        else:
            print(f"N = {r['n']:>8}  threads = {r['threads']}  "
                  f"{r['particle_steps_per_s']:.3g} particle-steps/s  "
                  f"({r['state_bytes_per_particle']:.0f} B/particle of state)")
    return EXIT_OK


def cmd_demo(args) -> int:
    from .demo import demo
    return demo(args.output, force=args.force, quiet=args.quiet, threads=args.threads)


def _common_run_args(p, config=True):
    if config:
        p.add_argument("config", metavar="CONFIG|PRESET",
                       help="a TOML file or a preset name (`epifinger presets`)")
    p.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE",
                   help="override one key; repeatable (e.g. --set run.seed=3)")
    p.add_argument("--protocol", choices=("fill", "proliferate"),
                   help="how the strip is prepared (overrides prepare.protocol)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no report line")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.add_argument("--threads", type=int, default=None, help=THREADS_HELP)


OUTPUT_HELP = ("output folder: a new or empty one, or with --force one epifinger wrote "
               "(docs/CLI.md)")
FORCE_HELP = ("replace an existing output folder, if epifinger wrote it (or it is empty); "
              "any other folder is refused (docs/CLI.md)")
THREADS_HELP = "threads (default: NUMBA_NUM_THREADS); results do not depend on it"

#: the one-line description of each command, shown under its usage by `COMMAND --help`
RUN_DESCRIPTION = ("Release a walled strip (prepared here first, or taken from --from) with "
                   "the config's leader, follower and cable rules and run it to run.until, "
                   "writing trajectory.gsd, checkpoints and summary.json into the output folder.")
PREPARE_DESCRIPTION = ("Prepare a walled strip of cells once (prepare.protocol: fill or "
                       "proliferate, until the cell count is steady) into a folder that runs "
                       "start from with `epifinger run ... --from FOLDER`.")
RESUME_DESCRIPTION = ("Continue a run or prepare folder from its last checkpoint (after "
                      "Ctrl-C or a kill, or with --until to run it longer); a folder with no "
                      "checkpoint yet is refused, not started afresh.")
BRANCH_DESCRIPTION = ("Go on from the end of a completed run with another config: the run's "
                      "own config but a later run.until and events at or after its end (e.g. "
                      "`epifinger branch runs/s1 s4 -o runs/s4`: the leader removed at t = 610 "
                      "of an S1 run). The new folder starts as a copy of the run and is bitwise "
                      "the run of CONFIG from the strip; a config that differs otherwise is "
                      "refused with the first key that differs.")
PRESETS_DESCRIPTION = ("List the built-in presets (s1 ... s7, paper, demo, ...) with one line "
                       "each; `epifinger config NAME` prints one in full.")
BENCH_DESCRIPTION = ("Measure the throughput of the compiled step (particle-steps per second) "
                     "on a walled tissue at the paper's density, for one or more sizes.")
DEMO_DESCRIPTION = ("The quick fingering demo: prepare the demo's small strip, release it with "
                    "a leader, graded followers and the cable, run it, and write the trajectory, "
                    "a snapshot, a movie and figures into the output folder (a few minutes).")

CONFIG_DESCRIPTION = ("Print the fully resolved configuration of a preset or a TOML file, "
                      "with every key's meaning, unit and allowed range as comments: a "
                      "starting point to edit (`epifinger config paper > my.toml`). ")


def build_parser() -> argparse.ArgumentParser:
    ap = OneLineParser(prog="epifinger", description=DESCRIPTION, epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--version", action="version", version=f"epifinger {__version__}",
                    help="print the version and exit")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("run", help="release a strip and run it (preparing it first unless --from)",
                       description=RUN_DESCRIPTION)
    _common_run_args(p)
    p.add_argument("-o", "--output", required=True, type=folder_name, help=OUTPUT_HELP)
    p.add_argument("--until", type=float, help="end time, t0 since release (run.until)")
    p.add_argument("--from", dest="from_dir", type=Path,
                   help="start from the strip prepared in this folder (`epifinger prepare`)")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("prepare", help="prepare a walled strip once, to start runs from",
                       description=PREPARE_DESCRIPTION)
    _common_run_args(p)
    p.add_argument("-o", "--output", required=True, type=folder_name, help=OUTPUT_HELP)
    p.set_defaults(func=cmd_prepare, until=None)

    p = sub.add_parser("resume", help="continue a run or preparation from its last checkpoint",
                       description=RESUME_DESCRIPTION)
    p.add_argument("folder", type=Path, metavar="FOLDER",
                   help="a run or prepare folder (after Ctrl-C, kill, or to run it longer)")
    p.add_argument("--until", type=float, help="new end time, t0 since release")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no report line")
    p.add_argument("--threads", type=int, default=None, help=THREADS_HELP)
    p.set_defaults(func=cmd_resume)

    p = sub.add_parser("branch", help="go on from the end of a finished run with events added",
                       description=BRANCH_DESCRIPTION)
    p.add_argument("source", type=Path, metavar="RUN", help="a completed run folder")
    _common_run_args(p)
    p.add_argument("-o", "--output", required=True, type=folder_name, help=OUTPUT_HELP)
    p.add_argument("--until", type=float, help="end time, t0 since release (run.until)")
    p.set_defaults(func=cmd_branch)

    p = sub.add_parser("presets", help="list the built-in presets",
                       description=PRESETS_DESCRIPTION)
    p.set_defaults(func=cmd_presets)

    from .io.config import BASE_HELP
    p = sub.add_parser("config", help="print the fully resolved TOML of a preset or file",
                       description=CONFIG_DESCRIPTION + BASE_HELP)
    p.add_argument("config", metavar="CONFIG|PRESET",
                   help="a TOML file or a preset name (`epifinger presets`)")
    p.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE",
                   help="override one key; repeatable (e.g. --set run.seed=3)")
    p.set_defaults(func=cmd_config, until=None, protocol=None)

    p = sub.add_parser("bench", help="throughput of the step at the paper's density",
                       description=BENCH_DESCRIPTION)
    p.add_argument("--n", type=int, nargs="+", default=[10000, 50000],
                   help="numbers of particles (elements), one or more")
    p.add_argument("--threads", type=int, default=None,
                   help="threads (default: NUMBA_NUM_THREADS, as for run; --threads 1 for the "
                   "single-thread figure)")
    p.add_argument("--seconds", type=float, default=2.0, help="timed seconds per size")
    p.add_argument("--json", action="store_true", help="one JSON object per size")
    p.add_argument("--pair-list", choices=("full", "half"), default="full",
                   help="engine.pair_list of the benchmark's config (default full)")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("demo", help="the quick fingering demo: prepare, release, run, pictures",
                       description=DEMO_DESCRIPTION)
    p.add_argument("-o", "--output", type=folder_name, default=Path("demo_out"),
                   help="output folder (default: demo_out)")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--threads", type=int, default=None, help=THREADS_HELP)
    p.set_defaults(func=cmd_demo)

    from .analysis.cli import add_analyze_parser, add_compare_parser
    from .continuum.cli import add_parser as add_stability
    from .render.cli import add_parsers as add_drawing
    add_analyze_parser(sub)
    add_drawing(sub)  # fields, figures, movie: the commands that draw
    add_compare_parser(sub)
    add_stability(sub)
    from .sweep.cli import add_parser as add_sweep
    from .report.cli import add_parser as add_claims
    add_sweep(sub)
    add_claims(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    try:
        from .engine import SimulationError
        ap = build_parser()
        args = ap.parse_args(argv)
    except KeyboardInterrupt:  # Ctrl-C while the command line is read: nothing started
        print("epifinger: interrupted before the command started", file=sys.stderr)
        return EXIT_INTERRUPTED
    set_command(args.command)  # notes and warnings carry its name: `epifinger run: note: ...`
    try:
        return int(args.func(args) or 0)
    except (ConfigError, OutputRefused) as e:
        print(f"epifinger {args.command}: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SimulationError as e:  # its text says what happened ("blow-up at step ...")
        print(f"epifinger {args.command}: {e}", file=sys.stderr)
        return EXIT_BLOWUP
    except KeyboardInterrupt:  # (a run's driver checkpoints and returns instead)
        out = getattr(args, "output", None)
        hint = (f"; `epifinger resume {shlex.quote(str(out))}` goes on from its last "
                "checkpoint, if it has one"
                if out is not None and args.command in ("run", "prepare", "branch", "demo")
                else "")
        print(f"epifinger {args.command}: interrupted{hint}", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        set_command(None)  # (a notebook or a test calling main again, or the API, after it)


if __name__ == "__main__":
    sys.exit(main())
