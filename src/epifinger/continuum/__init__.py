"""Continuum theory of the leading front: an active fluid with a curvature-driven propulsion.

Stands alone (imports nothing else of epifinger). Layers:

- :mod:`.params`        frozen, validated parameters (paper defaults, units in the docstrings)
- :mod:`.dispersion`    closed forms, incompressible front (semi-infinite, strip), reduced and full
- :mod:`.compressible`  the compressible variant of the SI
- :mod:`.alert`         the SI check of Alert et al.'s model with surface tension
- :mod:`.numerics`      independent numerical solutions (BC determinant, Chebyshev QZ)
- :mod:`.stability`     one ``omega()`` entry point, thresholds, most unstable mode, band
- :mod:`.figures`       Fig. 7 and SI figures;  :mod:`.cli`  the ``stability`` command

Derivation and errata: docs/CONTINUUM.md.
"""

from .params import AlertParams, FrontParams, ParameterError
from .stability import (GEOMETRIES, MostUnstable, Threshold, a1_critical, most_unstable, omega,
                        threshold)
from .dispersion import (a1_critical_longwave, omega_semi_infinite, omega_semi_infinite_full,
                         omega_semi_infinite_printed, omega_strip)
from .compressible import (a1_critical_longwave_compressible, omega_compressible,
                           omega_compressible_printed)
from .alert import alert_front_velocity, alert_front_velocity_printed

__all__ = [
    "AlertParams", "FrontParams", "ParameterError", "GEOMETRIES", "MostUnstable", "Threshold",
    "a1_critical", "most_unstable", "omega", "threshold", "a1_critical_longwave",
    "omega_semi_infinite", "omega_semi_infinite_full", "omega_semi_infinite_printed",
    "omega_strip", "a1_critical_longwave_compressible", "omega_compressible",
    "omega_compressible_printed", "alert_front_velocity", "alert_front_velocity_printed",
]
