"""epifinger: leader-cell fingering of epithelial sheets (Yang & Levine, arXiv:2001.11663).

A two-element sub-cellular particle model of an epithelial sheet with leader cells, graded
followers and a supracellular cable; the analysis of its fingers; and the paper's continuum
theory of front stability.

The functions of the ``epifinger`` command, for scripts and notebooks (:mod:`epifinger.api`):

- :func:`prepare` a walled strip once (``epifinger prepare``),
- :func:`run` an experiment from it (``epifinger run``),
- :func:`resume` a run from its last checkpoint (``epifinger resume``),
- :func:`open` a run folder's trajectory (frames, pandas tables, time series, cell tracks),
- :func:`analyze` the fingers at one time (``epifinger analyze --json``).

``import epifinger`` is light: the engine is imported (and its compiled step loaded) by the
first call that needs it. docs/TUTORIAL.md walks through a whole session.
"""
__version__ = "0.1.0"

from ._numba_cache import configure as _configure_numba_cache
from .api import analyze, load_config, open, prepare, resume, run

__all__ = ["prepare", "run", "resume", "open", "analyze", "load_config", "__version__"]

_configure_numba_cache()
