"""Ctrl-C and SIGTERM in the commands that drive a Dask cluster (``sweep``, ``claims``).

What used to go wrong: a Ctrl-C in a terminal reaches the whole process group, the Dask worker
processes included.  Their event loop, in their main thread, raised KeyboardInterrupt and printed
its tracebacks, while the task thread went on inside the simulation (or the analysis) and held
the worker until it ended; the client's ``cluster.close()`` then waited on those workers, for as
long as the task had left (about 14 minutes once, at the paper's scale), and a second Ctrl-C
landed inside Dask's shutdown (a RuntimeError).  SIGTERM killed the client with no message.

What happens now:

* the worker processes are started with SIGINT blocked (:func:`workers_ignore_sigint`: the
  mask is inherited through fork and exec, by the restarted ones too), so only the client sees
  a Ctrl-C;
* the command runs under :class:`Guard`: the first SIGINT or SIGTERM raises KeyboardInterrupt
  in the client (wherever it waits: the strip's preparation, ``as_completed``, ``gather``, the
  figures), silences the logging, and arms a watchdog that ends the process with status 130
  a few seconds later (:data:`DEADLINE`) whatever the shutdown waits for; any later signal is
  ignored;
* on the way out, :func:`close_all` kills the worker processes (they hold no state that is not
  on disk: a run goes on from its last checkpoint, bitwise) and closes the client and the
  cluster with a short timeout;
* the command prints one line, how to go on, and exits with status 130.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
import threading
import warnings

__all__ = ["Guard", "close_all", "workers_ignore_sigint", "quiet_shutdown", "EXIT_INTERRUPTED",
           "DEADLINE"]

EXIT_INTERRUPTED = 130
#: seconds from the first signal to the exit at the latest (the watchdog's)
DEADLINE = 7.0
#: seconds the client and the cluster get to close after an interruption
CLOSE_WAIT = 3.0


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextlib.contextmanager
def workers_ignore_sigint():
    """Block SIGINT while processes and threads are started in this block (a cluster's
    workers): they inherit the mask, so a Ctrl-C in the terminal reaches only this process.

    A SIGINT that arrives meanwhile waits until the block ends, then acts as usual.
    """
    if not _main_thread() or not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def quiet_shutdown() -> None:
    """No more log records, warnings or thread tracebacks from Dask while it is torn down."""
    logging.disable(logging.CRITICAL)
    warnings.simplefilter("ignore")
    threading.excepthook = lambda args: None
    sys.unraisablehook = lambda unraisable: None


def _kill_workers(cluster) -> None:
    """SIGKILL the worker processes of a LocalCluster (not this process: in-process workers
    are threads), after telling their nannies not to start new ones."""
    try:
        nannies = list(getattr(cluster, "workers", {}).values())
    except Exception:  # a cluster being built or torn down in its own thread
        return
    for n in nannies:
        if hasattr(n, "close_gracefully"):
            try:
                n.close_gracefully(reason="epifinger-interrupted")  # no restart of the worker
            except Exception:
                pass
        pid = getattr(n, "pid", None)
        if isinstance(pid, int) and pid > 0 and pid != os.getpid():
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass


def close_all(own, interrupted: bool) -> None:
    """Close the clients and clusters in ``own`` (a client first, then its cluster).

    ``interrupted``: after a Ctrl-C or SIGTERM, the workers are killed first (a task deep in a
    compiled chunk or in the analysis would hold them until it ends), and everything gets
    :data:`CLOSE_WAIT` seconds to close, not more; nothing of it is printed.
    """
    if not interrupted:
        for c in own:
            c.close()
        return
    quiet_shutdown()
    for c in own:
        _kill_workers(c)

    def close():
        for c in own:
            try:
                c.close(timeout=2)
            except BaseException:  # a half-closed client or cluster: the process ends anyway
                pass

    t = threading.Thread(target=close, daemon=True, name="epifinger-close")
    t.start()
    t.join(CLOSE_WAIT)


class Guard:
    """SIGINT and SIGTERM for one command: the first raises KeyboardInterrupt, the others are
    ignored, and the process ends within :data:`DEADLINE` seconds with status 130.

    ``with Guard(line) as g:`` around the command's work; on KeyboardInterrupt, ``g.say()``
    prints ``line`` (once) and the command returns :data:`EXIT_INTERRUPTED`.  Outside the main
    thread (no signal handlers there) it only prints.
    """

    def __init__(self, line: str):
        self.line = line
        self.caught: str | None = None
        self._said = threading.Lock()
        self._old: dict = {}
        self._timer: threading.Timer | None = None

    def __enter__(self) -> "Guard":
        if _main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame):
        if self.caught is not None:
            return  # a second Ctrl-C while shutting down: the first one is being handled
        self.caught = signal.Signals(signum).name
        self._interrupted()
        raise KeyboardInterrupt(self.caught)

    def _seen(self) -> None:
        """A KeyboardInterrupt that this guard's handler did not raise: the runner's own
        handler saw the signal first (the strip's preparation in this process)."""
        if self.caught is None:
            self.caught = "SIGINT"
            if self._old:
                self._interrupted()

    def _interrupted(self) -> None:
        quiet_shutdown()
        if self._timer is None:
            self._timer = threading.Timer(DEADLINE, self._exit_now)
            self._timer.daemon = True
            self._timer.start()
        # from now on the signals are ignored, in the shutdown too: SIG_IGN, not a Python
        # function, which the interpreter's finalization would reset to the default (a second
        # Ctrl-C in the last moments of the exit would then kill the process: status -2)
        for sig in self._old:
            with contextlib.suppress(ValueError):
                signal.signal(sig, signal.SIG_IGN)

    def _exit_now(self) -> None:  # the watchdog: whatever the shutdown is waiting for
        if self._said.acquire(blocking=False):  # straight to the file: no lock to wait on
            os.write(2, (self.line + "\n").encode())
        os._exit(EXIT_INTERRUPTED)

    def say(self) -> None:
        """Print the line (once, on stderr); from now on signals are ignored."""
        self._seen()
        if self._said.acquire(blocking=False):
            print(self.line, file=sys.stderr, flush=True)

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None and issubclass(exc_type, KeyboardInterrupt):
            self._seen()
            return False  # the handlers stay: a signal during the exit is ignored too
        if self.caught is not None:  # interrupted, and the command caught it: as above
            return False
        for sig, h in self._old.items():
            signal.signal(sig, h)
        return False
