"""Named points of the long commands where a test can hold the work (``sweep``, ``claims``).

The interruption tests (tests/test_interrupt.py) must send Ctrl-C or SIGTERM while a given
stage is under way: the strip's preparation, the runs, the analysis on the workers, the
writing of the tables or of the report.  The stages are short at the test's scale, so the
test asks one of them to hold: with ``EPIFINGER_HOLD_AT=STAGE:FILE`` in the environment (the
workers inherit it), :func:`hold` at that stage creates FILE and then waits there (as long as
a long compiled chunk or analysis would, up to ``EPIFINGER_HOLD_S`` seconds, default 600),
in whichever process reaches it.  Without the variable it does nothing (one dictionary look-up).
With ``EPIFINGER_HOLD_IN=finalizer`` the wait is spent in short sleeps inside an object's
finalizer (``__del__``), as a library's clean-up code would: a KeyboardInterrupt raised there
cannot leave it and is swallowed by the interpreter, the case that
:func:`epifinger.sweep.interrupt.check` is for.

Imports nothing of the package: every layer may call it.
"""

from __future__ import annotations

import os
import time

__all__ = ["hold", "STAGES"]

#: the stages that call :func:`hold`, and where
STAGES = {
    "strip": "claims: the preparation of the report's strip, in the command's process",
    "cluster": "sweep and claims: the LocalCluster just started, its workers up, before the "
               "command goes on (a signal here is held back to the start's end)",
    "run": "sweep and claims: a run on a worker, before it steps",
    "measure": "sweep and claims: the analysis of a finished run, on a worker",
    "tables": "sweep: the results tables, in the command's process",
    "report": "claims: the figures and the report, in the command's process",
    "figures": "claims: the panels of each experiment, after the first experiment's",
}


class _Sleep:
    """A short sleep in a finalizer (``EPIFINGER_HOLD_IN=finalizer``)."""

    def __del__(self):
        time.sleep(0.05)


def hold(stage: str) -> None:
    """Hold here if the environment asks for ``stage`` (see the module docstring)."""
    spec = os.environ.get("EPIFINGER_HOLD_AT")
    if not spec:
        return
    name, _, path = spec.partition(":")
    if name != stage:
        return
    if path:
        with open(path, "a") as f:
            f.write(f"{stage} {os.getpid()}\n")
    end = time.monotonic() + float(os.environ.get("EPIFINGER_HOLD_S", "600"))
    in_finalizer = os.environ.get("EPIFINGER_HOLD_IN") == "finalizer"
    while time.monotonic() < end:
        if in_finalizer:
            _Sleep()  # deleted at once: it sleeps in its __del__
        else:
            time.sleep(0.05)
