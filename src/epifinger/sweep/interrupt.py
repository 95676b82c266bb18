"""Ctrl-C and SIGTERM in the commands that drive a Dask cluster (``sweep``, ``claims``).

What used to go wrong: a Ctrl-C in a terminal reaches the whole process group, the Dask worker
processes included.  Their event loop, in their main thread, raised KeyboardInterrupt and printed
its tracebacks, while the task thread went on inside the simulation (or the analysis) and held
the worker until it ended; the client's ``cluster.close()`` then waited on those workers, for as
long as the task had left (about 14 minutes once, at the paper's scale), and a second Ctrl-C
landed inside Dask's shutdown (a RuntimeError).  SIGTERM killed the client with no message.

What happens now:

* the worker processes are started with SIGINT blocked (:func:`starting_workers`: the mask is
  inherited through fork and exec, by the restarted ones too), so only the client sees a
  Ctrl-C.  The resource tracker of multiprocessing is started first: starting it unblocks
  SIGINT in the thread that starts it, which then used to start the workers with SIGINT open
  (they printed KeyboardInterrupt tracebacks from their imports);
* a signal while the cluster starts is held back until the cluster is whole and known to the
  command (it then interrupts as anywhere else, and the cluster is stopped); the watchdog is
  armed at once, so a start that hangs still ends within :data:`DEADLINE`;
* the command runs under :class:`Guard`: the first SIGINT or SIGTERM raises KeyboardInterrupt
  in the client (wherever it waits: the strip's preparation, ``as_completed``, ``gather``, the
  figures), silences the logging, and arms a watchdog that ends the process with status 130
  a few seconds later (:data:`DEADLINE`) whatever the shutdown waits for; any later signal is
  ignored.  A KeyboardInterrupt that never reaches the command (raised inside a library's
  finalizer, which the interpreter swallows) still stops it: :func:`check` raises it again
  between the stages (the report's figures), and the command checks once more at its end;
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

__all__ = ["Guard", "close_all", "starting_workers", "workers_ignore_sigint", "check",
           "quiet_shutdown", "EXIT_INTERRUPTED", "DEADLINE"]

EXIT_INTERRUPTED = 130
#: seconds from the first signal to the exit at the latest (the watchdog's)
DEADLINE = 7.0
#: seconds the client and the cluster get to close after an interruption
CLOSE_WAIT = 3.0


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _start_resource_tracker() -> None:
    """Start multiprocessing's resource tracker now, in this thread, if it is not running:
    its start unblocks SIGINT in the thread that starts it (CPython's resource_tracker), which
    must not be a thread that then starts the workers."""
    try:
        from multiprocessing import resource_tracker
        resource_tracker.ensure_running()
    except Exception:  # no tracker on this platform: nothing to unblock either
        pass


@contextlib.contextmanager
def starting_workers(processes: bool = True):
    """Start a cluster's workers in this block: they ignore the terminal's Ctrl-C for good, and
    a signal that reaches this process meanwhile is held back to the block's end.

    SIGINT is blocked while the block starts processes and threads: they inherit the mask
    through fork and exec (Dask's nannies start each worker from a thread created here, the
    restarted ones too), so a Ctrl-C in the terminal, which signals the whole process group,
    reaches only this process.  A SIGINT or SIGTERM meanwhile (to this process) is noted, arms
    the :class:`Guard`'s watchdog and is raised as KeyboardInterrupt when the block ends, once
    the cluster is whole and the command holds it (append it to the list that
    :func:`close_all` is given inside the block), not halfway through Dask's start-up.
    ``processes``: False for a cluster of threads (no process to start).
    """
    if not _main_thread() or not hasattr(signal, "pthread_sigmask"):
        yield
        return
    if processes:
        _start_resource_tracker()
    caught: list[int] = []
    guard = Guard.active

    def hold_back(signum, frame):
        if not caught:
            caught.append(signum)
            if guard is not None:
                guard.note(signum)

    held = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        if callable(signal.getsignal(sig)):  # a Python handler (not SIG_DFL or SIG_IGN)
            held[sig] = signal.signal(sig, hold_back)
    old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        # a SIGINT held back by the mask arrives now (to hold_back, still installed)
        signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)
        for sig, h in held.items():
            if signal.getsignal(sig) is hold_back:  # (the guard ignores them once caught)
                signal.signal(sig, h)
    if caught:
        raise KeyboardInterrupt(signal.Signals(caught[0]).name)


#: the name this module had (it only blocked SIGINT)
workers_ignore_sigint = starting_workers


def check() -> None:
    """Raise KeyboardInterrupt if the active :class:`Guard` caught a signal that did not stop
    the command (its KeyboardInterrupt was raised inside a finalizer or a callback, where the
    interpreter swallows it): call it between the stages of a long command."""
    g = Guard.active
    if g is not None:
        g.check()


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


def _kill_children() -> None:
    """SIGKILL every process this one started through multiprocessing (a cluster's workers,
    whether or not the command got hold of the cluster)."""
    try:
        import multiprocessing
        children = multiprocessing.active_children()
    except Exception:
        return
    for p in children:
        try:
            if p.pid and p.pid != os.getpid():
                os.kill(p.pid, signal.SIGKILL)
        except (OSError, ValueError):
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
    _kill_children()  # (workers of a cluster the command did not get hold of, too)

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

    #: the guard of the command running (None outside one)
    active: "Guard | None" = None

    def __init__(self, line: str):
        self.line = line
        self.caught: str | None = None
        self._outer: Guard | None = None
        self._said = threading.Lock()
        self._old: dict = {}
        self._timer: threading.Timer | None = None

    def __enter__(self) -> "Guard":
        if _main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        self._outer, Guard.active = Guard.active, self
        return self

    def _handle(self, signum, frame):
        if self.caught is not None:
            return  # a second Ctrl-C while shutting down: the first one is being handled
        self.note(signum)
        raise KeyboardInterrupt(self.caught)

    def note(self, signum: int) -> None:
        """A signal, the first: remembered, the watchdog armed, later signals ignored (the
        KeyboardInterrupt is raised by the caller: :meth:`_handle`, or
        :func:`starting_workers` at its end)."""
        if self.caught is None:
            self.caught = signal.Signals(signum).name
            self._interrupted()

    def check(self) -> None:
        """Raise KeyboardInterrupt if a signal was caught (its own KeyboardInterrupt may have
        been swallowed where it was raised: inside a finalizer, a callback)."""
        if self.caught is not None:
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
        _kill_children()
        if self._said.acquire(blocking=False):  # straight to the file: no lock to wait on
            os.write(2, (self.line + "\n").encode())
        os._exit(EXIT_INTERRUPTED)

    def say(self) -> None:
        """Print the line (once, on stderr); from now on signals are ignored."""
        self._seen()
        if self._said.acquire(blocking=False):
            print(self.line, file=sys.stderr, flush=True)

    def __exit__(self, exc_type, exc, tb):
        Guard.active = self._outer
        if exc_type is not None and issubclass(exc_type, KeyboardInterrupt):
            self._seen()
            return False  # the handlers stay: a signal during the exit is ignored too
        if self.caught is not None:  # interrupted, and the command caught it: as above
            return False
        for sig, h in self._old.items():
            signal.signal(sig, h)
        return False
