"""The claims report: the paper's results C1-C12 checked over seeds (docs/CLAIMS.md).

``claims_report`` runs the experiments through the sweep machinery and writes
``REPORT/claims.json`` and ``REPORT/index.html``.
"""

from .evaluate import CLAIMS
from .plan import SCALES

__all__ = ["CLAIMS", "SCALES", "claims_report"]


def __getattr__(name):
    if name == "claims_report":
        from .report import claims_report
        return claims_report
    raise AttributeError(name)
