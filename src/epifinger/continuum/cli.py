"""``epifinger stability ...``: thin command-line layer over :mod:`epifinger.continuum`.

``add_parser(subparsers)`` adds the ``stability`` command to a top-level argparse parser;
``main(argv)`` runs it standalone. Bad input prints one line to stderr and returns exit code 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from .params import AlertParams, FrontParams, ParameterError
from .stability import most_unstable, omega, threshold

__all__ = ["add_parser", "main"]

UNITS = {"mu": "Pa s", "gamma": "Pa um", "a0": "Pa s/um^2", "b": "Pa s^3/um^4",
         "D_f": "um^2/s", "alpha": "1/s", "L": "um"}


def _g(x: float | None, digits: int = 4) -> str:
    """A number rounded to ``digits`` significant digits (``-`` for None)."""
    return "-" if x is None else format(float(x), f".{digits}g")


_DEFAULTS = FrontParams().to_dict()
_SET_HELP = ("override a parameter; repeatable: "
             + ", ".join(f"{k} [{u}] (default: {_g(_DEFAULTS[k])})" for k, u in UNITS.items()))
#: the default parameters, under the help of `stability` and of each sub-command
DEFAULTS_EPILOG = ("default parameters (Fig. 7 of the paper; change them with --set "
                   "name=value): " + ", ".join(f"{k} = {_g(_DEFAULTS[k])} {u}"
                                                for k, u in UNITS.items()))


def _num(x):
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _params(args) -> FrontParams:
    d = {}
    for item in args.set or []:
        if "=" not in item:
            raise ParameterError(f"--set expects name=value, got {item!r}")
        k, v = item.split("=", 1)
        k = k.strip()
        if k not in FrontParams.names():
            raise ParameterError(
                f"unknown parameter {k!r} in --set; allowed: {', '.join(FrontParams.names())}"
            )
        try:
            d[k] = float(v)
        except ValueError:
            raise ParameterError(f"--set {k}: value must be a number, got {v!r}") from None
    if getattr(args, "L", None) is not None:
        d["L"] = args.L
    return FrontParams().with_overrides(d)


def _variant(args) -> dict:
    return dict(geometry=args.geometry, wall_f=args.wall_f, compressible=args.compressible,
                couple_f=args.couple_f)


def _emit(obj, args, text: str) -> None:
    """JSON (full precision, null where undefined) with --json, else ``text``."""
    print(json.dumps(obj) if args.json else text)


def _guard(fn):
    def run(args) -> int:
        try:
            return fn(args)
        except ParameterError as e:
            print(f"epifinger stability: error: {e}", file=sys.stderr)
            return 2

    return run


@_guard
def cmd_omega(args) -> int:
    p = _params(args)
    if args.q_range is not None:
        qmin, qmax, n = args.q_range
        if not float(n).is_integer() or n < 1:
            raise ParameterError(f"--q-range n must be an integer >= 1, got {n!r}")
        if not (qmin > 0 and qmax > 0):
            raise ParameterError(f"q must be finite and > 0 [1/um], got --q-range {qmin} {qmax}")
        qs = list(np.linspace(qmin, qmax, int(n)))
    else:
        qs = list(args.q or [])
        if not qs:
            raise ParameterError("give --q (one or more values) or --q-range qmin qmax n")
    rows = []
    for q in qs:
        w = omega(q, args.a1, p, full=args.full, **_variant(args))
        rows.append({"q": float(q), "a1": float(args.a1), "omega_re": float(w.real),
                     "omega_im": float(w.imag)})
    lines = [f"growth rate omega(q) at a1 = {_g(args.a1)} Pa s/um (omega > 0: the mode grows)",
             f"{'q [1/um]':>12} {'Re omega [1/s]':>16} {'Im omega [1/s]':>16}"]
    lines += [f"{_g(r['q']):>12} {_g(r['omega_re']):>16} {_g(r['omega_im']):>16}" for r in rows]
    single = len(rows) == 1 and args.q_range is None and len(args.q) == 1
    _emit(rows[0] if single else rows, args, "\n".join(lines))
    return 0


@_guard
def cmd_threshold(args) -> int:
    p = _params(args)
    th = threshold(p, **_variant(args))
    a1c, ql = _num(th.a1_critical), _num(th.q_limit)
    if a1c is None:
        text = "stable for every q at every a1: no curvature coupling destabilises this front"
    else:
        where = ("as q -> 0 (long waves)" if ql == 0.0 else
                 f"first at q = {_g(ql)} 1/um (wavelength {_g(2 * math.pi / ql)} um)")
        text = (f"critical a1 = {_g(a1c)} Pa s/um: for a1 above it the front is unstable, "
                f"{where}")
    _emit({"a1_critical": a1c, "q_limit": ql}, args, text)
    return 0


@_guard
def cmd_most_unstable(args) -> int:
    p = _params(args)
    mu = most_unstable(args.a1, p, full=args.full, **_variant(args))
    band = None if mu.band is None else [float(mu.band[0]), float(mu.band[1])]
    qs, ws = _num(mu.q_star), _num(mu.omega_star)
    if qs is None:
        text = f"stable for every q at a1 = {_g(args.a1)} Pa s/um: no mode grows"
    else:
        lam = f" (wavelength {_g(2 * math.pi / qs)} um)" if qs > 0 else ""
        text = f"most unstable q* = {_g(qs)} 1/um{lam}, growth rate omega* = {_g(ws)} 1/s"
        if ws is not None and ws > 0:
            text += f" (doubling time {_g(math.log(2) / ws)} s)"
        if band is not None:
            text += f"; unstable band {_g(band[0])} < q < {_g(band[1])} 1/um"
    _emit({"q_star": qs, "omega_star": ws, "band": band}, args, text)
    return 0


@_guard
def cmd_figures(args) -> int:
    from ..outdir import OutputRefused, check_output, folder_kind, mark_folder
    from .figures import write_all

    p = _params(args)
    try:  # the output-folder rule (docs/CLI.md): a new or empty folder, or a figures folder
        out = check_output(args.output, "files", kind="figures", option="-o",
                           command="epifinger stability figures")
    except OutputRefused as e:
        print(f"epifinger stability figures: {e}", file=sys.stderr)
        return 2
    paths = write_all(out, p, AlertParams())
    if folder_kind(out) is None:
        mark_folder(out, "figures")
    if args.json:
        print(json.dumps({"files": [str(x) for x in paths]}))
    else:
        for x in paths:
            print(x)
    return 0


def _common(sp, *, a1: bool, full: bool = True) -> None:
    if a1:
        sp.add_argument("--a1", type=float, required=True,
                        help="curvature coupling a1 [Pa s/um]")
    sp.add_argument("--geometry", choices=["semi-infinite", "strip"], default="semi-infinite",
                    help="semi-infinite tissue or strip with a rear wall at distance L "
                    "(default: semi-infinite)")
    sp.add_argument("--L", type=float, default=None,
                    help=f"strip width, front to rear wall [um] (default: {_g(_DEFAULTS['L'])})")
    sp.add_argument("--wall-f", dest="wall_f", choices=["zero", "flux"], default="zero",
                    help="f condition at the rear wall: f = 0 (zero) or df/dx = 0 (flux) "
                    "(default: zero)")
    sp.add_argument("--compressible", action="store_true",
                    help="compressible variant of the SI (no pressure, no continuity, no f: a1 "
                    "does not enter)")
    sp.add_argument("--couple-f", dest="couple_f", action="store_true",
                    help="with --compressible: keep the curvature coupling a1 f (an extension "
                    "of the SI model)")
    if full:
        sp.add_argument("--full", action="store_true",
                        help="keep omega in the decay rate of f (default: the paper's reduction)")
    sp.add_argument("--set", action="append", metavar="name=value", help=_SET_HELP)
    sp.add_argument("--json", action="store_true",
                    help="print JSON (full precision; null where no mode grows)")


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``stability``: sub-commands ``omega``, ``threshold``, ``most-unstable``, ``figures``."""
    st = subparsers.add_parser(
        "stability", help="continuum front stability (active-fluid model)",
        description="Linear stability of the active-fluid front of the paper's continuum model "
        "(supplement, \"Stability analysis\"): the growth rate omega(q) of a front "
        "perturbation of wavenumber q, the critical curvature coupling a1, the most unstable q. "
        "Units: lengths in um, times in s, q in 1/um, omega in 1/s, a1 in Pa s/um.",
        epilog=DEFAULTS_EPILOG)
    sub = st.add_subparsers(
        dest="stability_command", metavar="{omega,threshold,most-unstable,figures}"
    )
    sub.required = True

    om = sub.add_parser("omega", help="growth rate omega(q) [1/s] at wavenumbers q [1/um]",
                        epilog=DEFAULTS_EPILOG)
    _common(om, a1=True)
    om.add_argument("--q", type=float, action="extend", nargs="+",
                    help="wavenumber(s) [1/um]: --q 0.01 0.1, or repeated --q 0.01 --q 0.1")
    om.add_argument("--q-range", dest="q_range", type=float, nargs=3, metavar=("QMIN", "QMAX", "N"),
                    help="N wavenumbers from QMIN to QMAX [1/um]")
    om.set_defaults(func=cmd_omega)

    th = sub.add_parser("threshold",
                        help="critical a1 [Pa s/um] and where in q [1/um] the instability appears",
                        epilog=DEFAULTS_EPILOG)
    _common(th, a1=False, full=False)
    th.set_defaults(func=cmd_threshold)

    mu = sub.add_parser("most-unstable", help="most unstable q* [1/um], its growth rate "
                        "[1/s] and the unstable band [1/um]", epilog=DEFAULTS_EPILOG)
    _common(mu, a1=True)
    mu.set_defaults(func=cmd_most_unstable)

    fg = sub.add_parser("figures", help="Fig. 7 and the SI figures (PNG + PDF + CSV)",
                        epilog=DEFAULTS_EPILOG)
    fg.add_argument("-o", "--output", required=True,
                    help="output folder: a new or empty one, or a figures folder epifinger wrote")
    fg.add_argument("--set", action="append", metavar="name=value", help=_SET_HELP)
    fg.add_argument("--json", action="store_true", help="print the written paths as JSON")
    fg.set_defaults(func=cmd_figures)
    return st


def main(argv=None) -> int:
    """Standalone entry: ``python -m epifinger.continuum.cli stability omega ...``."""
    parser = argparse.ArgumentParser(prog="epifinger")
    sub = parser.add_subparsers(dest="command")
    sub.required = True
    add_parser(sub)
    args = parser.parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
