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


def _emit(obj, args) -> None:
    if args.json:
        print(json.dumps(obj))
    else:
        if isinstance(obj, list):
            for o in obj:
                print("  ".join(f"{k}={v}" for k, v in o.items()))
        else:
            print("  ".join(f"{k}={v}" for k, v in obj.items()))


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
    _emit(rows[0] if (len(rows) == 1 and args.q_range is None and len(args.q) == 1) else rows, args)
    return 0


@_guard
def cmd_threshold(args) -> int:
    p = _params(args)
    th = threshold(p, **_variant(args))
    _emit({"a1_critical": _num(th.a1_critical), "q_limit": _num(th.q_limit)}, args)
    return 0


@_guard
def cmd_most_unstable(args) -> int:
    p = _params(args)
    mu = most_unstable(args.a1, p, full=args.full, **_variant(args))
    band = None if mu.band is None else [float(mu.band[0]), float(mu.band[1])]
    _emit({"q_star": _num(mu.q_star), "omega_star": _num(mu.omega_star), "band": band}, args)
    return 0


@_guard
def cmd_figures(args) -> int:
    from .figures import write_all

    p = _params(args)
    paths = write_all(args.output, p, AlertParams())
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
                    help="semi-infinite tissue or strip with a rear wall at distance L")
    sp.add_argument("--L", type=float, default=None, help="strip width [um] (default 100)")
    sp.add_argument("--wall-f", dest="wall_f", choices=["zero", "flux"], default="zero",
                    help="f condition at the rear wall: f = 0 (zero) or df/dx = 0 (flux)")
    sp.add_argument("--compressible", action="store_true",
                    help="compressible variant of the SI (no pressure, no continuity, no f: a1 "
                    "does not enter)")
    sp.add_argument("--couple-f", dest="couple_f", action="store_true",
                    help="with --compressible: keep the curvature coupling a1 f (an extension "
                    "of the SI model)")
    if full:
        sp.add_argument("--full", action="store_true",
                        help="keep omega in the decay rate of f (default: the paper's reduction)")
    sp.add_argument("--set", action="append", metavar="name=value",
                    help=f"override a parameter ({', '.join(FrontParams.names())})")
    sp.add_argument("--json", action="store_true", help="print JSON")


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``stability``: sub-commands ``omega``, ``threshold``, ``most-unstable``, ``figures``."""
    st = subparsers.add_parser("stability", help="continuum front stability (active-fluid model)",
                               description="Linear stability of the active-fluid front.")
    sub = st.add_subparsers(
        dest="stability_command", metavar="{omega,threshold,most-unstable,figures}"
    )
    sub.required = True

    om = sub.add_parser("omega", help="growth rate omega(q) [1/s]")
    _common(om, a1=True)
    om.add_argument("--q", type=float, action="extend", nargs="+",
                    help="wavenumber(s) [1/um]: --q 0.01 0.1, or repeated --q 0.01 --q 0.1")
    om.add_argument("--q-range", dest="q_range", type=float, nargs=3, metavar=("QMIN", "QMAX", "N"),
                    help="N wavenumbers from QMIN to QMAX [1/um]")
    om.set_defaults(func=cmd_omega)

    th = sub.add_parser("threshold", help="critical a1 and where in q the instability appears")
    _common(th, a1=False, full=False)
    th.set_defaults(func=cmd_threshold)

    mu = sub.add_parser("most-unstable", help="most unstable q*, its growth rate and the band")
    _common(mu, a1=True)
    mu.set_defaults(func=cmd_most_unstable)

    fg = sub.add_parser("figures", help="Fig. 7 and the SI figures (PNG + PDF + CSV)")
    fg.add_argument("-o", "--output", required=True, help="output directory")
    fg.add_argument("--set", action="append", metavar="name=value", help="override a parameter")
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
