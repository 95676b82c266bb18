"""Whether code runs in a Jupyter kernel (progress bars are wanted there although stderr is not
a terminal); shared by the runner and the movie writer, imports nothing of the package."""

from __future__ import annotations

import sys


def in_notebook() -> bool:
    """Running in a Jupyter kernel (an IPython ZMQ shell)."""
    ip = sys.modules.get("IPython")
    try:
        shell = ip.get_ipython() if ip is not None else None
    except Exception:  # noqa: BLE001
        return False
    return shell is not None and type(shell).__name__ == "ZMQInteractiveShell"
