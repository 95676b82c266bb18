"""The argument parser of every ``epifinger`` command: a bad argument is one line.

``epifinger run: argument --threads: invalid int value: 'x' (epifinger run --help)``, exit
status 2, no usage block: the form of every other refusal (``epifinger CMD: what and why``).
Imports nothing of the package, so that every layer's command line (the analysis commands
included) can use it.
"""

from __future__ import annotations

import argparse
import sys

#: exit status of a refused input (argparse's own convention)
EXIT_BAD_INPUT = 2


class OneLineParser(argparse.ArgumentParser):
    """Bad arguments: one line in the form of every other refusal, exit 2 (no usage block).

    The sub-commands' parsers are of this class too (``add_subparsers`` makes them so).
    """

    def error(self, message):
        print(f"{self.prog}: {message} ({self.prog} --help)", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT)
