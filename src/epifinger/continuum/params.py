"""Parameters of the active-fluid front model, frozen and validated when built.

Units follow the paper (supplement, "Stability analysis"): lengths in micrometres (um), times in
seconds (s), stresses in pascals (Pa). The fluid is two-dimensional, so the "viscosity" ``mu`` and
the coefficients ``a``, ``b`` carry the units printed in the paper; only their ratios enter the
growth rate.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, Mapping

__all__ = ["ParameterError", "FrontParams", "AlertParams", "check_wavenumber", "check_a1"]


class ParameterError(ValueError):
    """A parameter is outside its allowed range (the message names it and the range)."""


def _check(name: str, value: float, *, lo: float, lo_open: bool, hi: float = math.inf,
           unit: str = "") -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise ParameterError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    bad = (not math.isfinite(v)) or (v <= lo if lo_open else v < lo) or v > hi
    if bad:
        lo_txt = f"> {lo:g}" if lo_open else f">= {lo:g}"
        u = f" [{unit}]" if unit else ""
        raise ParameterError(f"{name} must be finite and {lo_txt}{u}, got {value!r}")


def check_wavenumber(q: float, name: str = "q") -> float:
    """Validate a wavenumber [1/um]: finite and > 0. Returns it as a float."""
    _check(name, q, lo=0.0, lo_open=True, unit="1/um")
    return float(q)


def check_a1(a1: float) -> float:
    """Validate the curvature coupling a1 [Pa s / um]: any finite real number."""
    if not isinstance(a1, (int, float)) or isinstance(a1, bool) or not math.isfinite(float(a1)):
        raise ParameterError(f"a1 must be a finite real number (any sign), got {a1!r}")
    return float(a1)


class _Base:
    """Shared constructors and overrides for the parameter dataclasses."""

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))  # type: ignore[arg-type]

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]):
        """Build from a mapping; unknown keys raise :class:`ParameterError`."""
        unknown = sorted(set(d) - set(cls.names()))
        if unknown:
            raise ParameterError(
                f"unknown parameter(s) {', '.join(unknown)}; allowed: {', '.join(cls.names())}"
            )
        return cls(**{k: float(v) for k, v in d.items()})

    def with_overrides(self, items: Mapping[str, Any] | None = None, **kw: Any):
        """A copy with some parameters replaced (validated). Unknown names raise."""
        merged = dict(items or {}, **kw)
        unknown = sorted(set(merged) - set(self.names()))
        if unknown:
            raise ParameterError(
                f"unknown parameter(s) {', '.join(unknown)}; allowed: {', '.join(self.names())}"
            )
        return replace(self, **{k: float(v) for k, v in merged.items()})  # type: ignore[type-var]

    def to_dict(self) -> dict[str, float]:
        return asdict(self)  # type: ignore[call-overload]


@dataclass(frozen=True)
class FrontParams(_Base):
    """Incompressible (and compressible-variant) active fluid with a curvature-regulated propulsion.

    Defaults are the values printed for Fig. 7 of the paper (end of the supplement section
    "Stability analysis"). The curvature coupling ``a1`` is *not* a field: it is the control
    parameter and is passed to every function explicitly.

    Attributes
    ----------
    mu : float
        Viscosity of the tissue [Pa s]. Default 1e4. Must be > 0.
    gamma : float
        Surface tension of the leading front [Pa um]. Default 1e3. Must be >= 0.
    a0 : float
        Self-propulsion coefficient of the flat state, ``a = a0 + a1 f`` [Pa s um^-2]. Default 60.
        Must be > 0 (the front moves at ``v0 = sqrt(a0 / b)``).
    b : float
        Cubic substrate-friction coefficient [Pa s^3 um^-4]. Default 100. Must be > 0.
    D_f : float
        Diffusion constant of the curvature signal f [um^2 s^-1]. Default 1e4. Must be > 0.
    alpha : float
        Decay rate of the curvature signal f [s^-1]. Default 10. Must be >= 0.
    L : float
        Width of the strip, distance from the front to the rear wall [um]. Default 100. Must be > 0.
        Used only for the strip geometry.
    """

    mu: float = 1.0e4
    gamma: float = 1.0e3
    a0: float = 60.0
    b: float = 100.0
    D_f: float = 1.0e4
    alpha: float = 10.0
    L: float = 100.0

    def __post_init__(self) -> None:
        _check("mu", self.mu, lo=0.0, lo_open=True, unit="Pa s")
        _check("gamma", self.gamma, lo=0.0, lo_open=False, unit="Pa um")
        _check("a0", self.a0, lo=0.0, lo_open=True, unit="Pa s um^-2")
        _check("b", self.b, lo=0.0, lo_open=True, unit="Pa s^3 um^-4")
        _check("D_f", self.D_f, lo=0.0, lo_open=True, unit="um^2 s^-1")
        _check("alpha", self.alpha, lo=0.0, lo_open=False, unit="s^-1")
        _check("L", self.L, lo=0.0, lo_open=True, unit="um")

    @property
    def v0(self) -> float:
        """Speed of the flat front, ``sqrt(a0 / b)`` [um s^-1]."""
        return math.sqrt(self.a0 / self.b)

    @property
    def kappa(self) -> float:
        """Hydrodynamic inverse length ``sqrt(2 a0 / mu)`` [um^-1] of the incompressible modes."""
        return math.sqrt(2.0 * self.a0 / self.mu)


@dataclass(frozen=True)
class AlertParams(_Base):
    """Parameters of the surface-tension check of Alert et al.'s model (supplement, last section).

    The paper prints no values for this check; the defaults are illustrative magnitudes of the kind
    used by Alert, Blanch-Mercader & Casademunt (PRL 122, 088104, 2019) and should be treated as
    such. Only the printed linear problem is implemented (see docs/CONTINUUM.md).

    Attributes
    ----------
    eta : float
        Tissue viscosity [Pa s]. Default 2.5e7. Must be > 0.
    lam : float
        Hydrodynamic screening length ``lambda = sqrt(eta h / xi)`` [um]. Default 1e3. Must be > 0.
    T0 : float
        Maximal active traction stress [Pa]. Default 100. Must be >= 0.
    h : float
        Tissue thickness [um]. Default 5. Must be > 0.
    gamma : float
        Surface tension added at the front [Pa um]. Default 1e3. Must be >= 0.
    """

    eta: float = 2.5e7
    lam: float = 1.0e3
    T0: float = 100.0
    h: float = 5.0
    gamma: float = 1.0e3

    def __post_init__(self) -> None:
        _check("eta", self.eta, lo=0.0, lo_open=True, unit="Pa s")
        _check("lam", self.lam, lo=0.0, lo_open=True, unit="um")
        _check("T0", self.T0, lo=0.0, lo_open=False, unit="Pa")
        _check("h", self.h, lo=0.0, lo_open=True, unit="um")
        _check("gamma", self.gamma, lo=0.0, lo_open=False, unit="Pa um")
