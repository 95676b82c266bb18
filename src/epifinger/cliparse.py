"""The argument parser of every ``epifinger`` command: a bad argument is one line.

``epifinger run: argument --threads: invalid int value: 'x' (epifinger run --help)``, exit
status 2, no usage block: the form of every other refusal (``epifinger CMD: what and why``).
An unknown option is reported by the command it was given to (``epifinger run: unrecognized
arguments: --bogus (epifinger run --help)``), and the notes and warnings a command prints carry
its name too (:func:`note_line`, :func:`warn_line`: ``epifinger run: note: ...``).
Imports nothing of the package, so that every layer's command line (the analysis commands
included) can use it.
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["OneLineParser", "EXIT_BAD_INPUT", "folder_name", "set_command", "prog",
           "note_line", "warn_line"]

#: exit status of a refused input (argparse's own convention)
EXIT_BAD_INPUT = 2

#: the command being run (``epifinger run``), set by the command line once it has parsed the
#: arguments; the prefix of every note and warning (``epifinger`` alone outside a command)
_PROG = ["epifinger"]


def set_command(name: str | None) -> None:
    """The command running in this process (``run``), for the prefix of notes and warnings."""
    _PROG[0] = f"epifinger {name}" if name else "epifinger"


def run_command(parser, argv=None) -> int:
    """Parse ``argv`` with ``parser`` and run the chosen subcommand's ``func`` under its name
    (:func:`set_command`): the standalone entry points of a module's subcommands."""
    args = parser.parse_args(argv)
    set_command(args.command)
    try:
        return int(args.func(args))
    finally:
        set_command(None)


def prog() -> str:
    """``epifinger CMD`` of the command running (``epifinger`` outside a command)."""
    return _PROG[0]


def note_line(msg: str) -> None:
    """One line on stderr: ``epifinger CMD: note: MSG``."""
    print(f"{_PROG[0]}: note: {msg}", file=sys.stderr)


def warn_line(msg: str) -> None:
    """One line on stderr: ``epifinger CMD: warning: MSG``."""
    print(f"{_PROG[0]}: warning: {msg}", file=sys.stderr)


def folder_name(s: str):
    """The type of an output folder's option: never empty (``Path('')`` would be the working
    directory: ``-o ""`` is refused with its empty name, not taken for ``.``)."""
    from pathlib import Path

    if not s.strip():
        raise argparse.ArgumentTypeError("'': the name is empty; give the name of a folder")
    return Path(s)


class OneLineParser(argparse.ArgumentParser):
    """Bad arguments: one line in the form of every other refusal, exit 2 (no usage block).

    The sub-commands' parsers are of this class too (``add_subparsers`` makes them so), and an
    argument that no parser knows is reported by the sub-command's parser, with its name.
    """

    def error(self, message):
        print(f"{self.prog}: {message} ({self.prog} --help)", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT)

    def parse_args(self, args=None, namespace=None):
        ns, extras = self.parse_known_args(args, namespace)
        if extras:
            self._chosen(ns).error(f"unrecognized arguments: {' '.join(extras)}")
        return ns

    def _chosen(self, ns) -> argparse.ArgumentParser:
        """The parser of the sub-command ``ns`` was parsed for (this one if none)."""
        for action in self._actions:
            if isinstance(action, argparse._SubParsersAction):
                name = getattr(ns, action.dest, None)
                sub = action.choices.get(name) if name is not None else None
                if isinstance(sub, OneLineParser):
                    return sub._chosen(ns)
                if sub is not None:
                    return sub
        return self
