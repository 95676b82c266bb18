"""Figures of the continuum theory: Fig. 7 and the SI checks (plotting layer only).

Every ``plot_*`` function takes ``ax=None`` (a new figure is made) and returns the Axes; the data
come from the public functions of the package. :func:`write_all` writes PNG + PDF + CSV per figure.
"""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import alert as _alert  # noqa: E402
from . import compressible as _comp  # noqa: E402
from . import dispersion as _disp  # noqa: E402
from . import numerics as _num  # noqa: E402
from . import stability as _stab  # noqa: E402
from .params import AlertParams, FrontParams  # noqa: E402

__all__ = ["FIG7_A1", "fig7_data", "plot_fig7", "plot_fig7_strip", "plot_threshold",
           "plot_compressible", "plot_alert", "plot_errata", "write_all"]

#: a1 values of the Fig. 7 curves [Pa s/um] (the paper does not print them)
FIG7_A1 = (0.0, 50.0, 100.0, 200.0, 400.0)


def _ax(ax):
    if ax is None:
        _, ax = plt.subplots(figsize=(5.0, 3.6))
    return ax


def fig7_data(p: FrontParams | None = None, a1s=FIG7_A1, q=None):
    """``q`` [1/um] and ``Re omega`` [1/s] of the semi-infinite reduced problem, one row per a1."""
    p = p or FrontParams()
    q = np.linspace(1e-3, 0.2, 400) if q is None else np.asarray(q, float)
    return q, np.array([_disp.omega_semi_infinite(q, a1, p) for a1 in a1s])


def plot_fig7(ax=None, p: FrontParams | None = None, a1s=FIG7_A1):
    """Fig. 7: ``Re omega(q)`` for several a1 (semi-infinite front, paper's reduction)."""
    ax = _ax(ax)
    q, w = fig7_data(p, a1s)
    for a1, row in zip(a1s, w):
        ax.plot(q, row * 1e3, label=f"$a_1$ = {a1:g}")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel(r"$q$ [$\mu$m$^{-1}$]")
    ax.set_ylabel(r"Re $\omega$ [$10^{-3}$ s$^{-1}$]")
    ax.set_ylim(-3, 3)
    ax.legend(fontsize=7, title=r"Pa s $\mu$m$^{-1}$", title_fontsize=7)
    ax.set_title("semi-infinite front", fontsize=9)
    return ax


def plot_fig7_strip(ax=None, p: FrontParams | None = None, a1: float = 200.0):
    """Strip (rear wall at L) against the semi-infinite front, both f conditions, one a1."""
    p = p or FrontParams()
    ax = _ax(ax)
    q = np.linspace(1e-3, 0.15, 200)
    ax.plot(q, 1e3 * _disp.omega_semi_infinite(q, a1, p), label="semi-infinite")
    for wf in ("zero", "flux"):
        w = [(_disp.omega_strip(x, a1, p, wall_f=wf)).real for x in q]
        ax.plot(q, 1e3 * np.array(w), ls="--", label=f"strip L={p.L:g}, f wall: {wf}")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel(r"$q$ [$\mu$m$^{-1}$]")
    ax.set_ylabel(r"Re $\omega$ [$10^{-3}$ s$^{-1}$]")
    ax.set_title(f"$a_1$ = {a1:g} Pa s/$\\mu$m", fontsize=9)
    ax.legend(fontsize=7)
    return ax


def plot_threshold(ax=None, p: FrontParams | None = None):
    """Critical coupling ``a1c(q)``, semi-infinite front and strip, with the long-wave limit."""
    p = p or FrontParams()
    ax = _ax(ax)
    q = np.logspace(-5, 0, 120)
    ax.semilogx(q, [_stab.a1_critical(x, p) for x in q], label="semi-infinite")
    for wf in ("zero", "flux"):
        ax.semilogx(q, [_stab.a1_critical(x, p, geometry="strip", wall_f=wf) for x in q], ls="--",
                    label=f"strip, f wall: {wf}")
    ax.axhline(_disp.a1_critical_longwave(p), color="k", lw=0.6, ls=":",
               label=r"$\gamma r_3(0)/v_0$")
    ax.set_yscale("log")
    ax.set_xlabel(r"$q$ [$\mu$m$^{-1}$]")
    ax.set_ylabel(r"$a_{1c}(q)$ [Pa s $\mu$m$^{-1}$]")
    ax.legend(fontsize=7)
    return ax


def plot_compressible(ax=None, p: FrontParams | None = None):
    """SI: the compressible front at a1 = 0 (stable for every q), corrected and as printed."""
    p = p or FrontParams()
    ax = _ax(ax)
    q = np.logspace(-4, 1, 300)
    ax.loglog(q, -np.real(_comp.omega_compressible(q, 0.0, p)),
              label="compressible (corrected roots)")
    ax.loglog(q, -np.real(_comp.omega_compressible_printed(q, p)), ls="--",
              label=r"as printed ($a_0$ for $a_0/\mu$)")
    ax.loglog(q, -_disp.omega_semi_infinite(q, 0.0, p), ls=":", label="incompressible, $a_1$=0")
    ax.set_xlabel(r"$q$ [$\mu$m$^{-1}$]")
    ax.set_ylabel(r"$-\omega$ [s$^{-1}$]")
    ax.legend(fontsize=7)
    return ax


def plot_alert(ax=None, p: AlertParams | None = None):
    """SI: front velocity per unit displacement in the Alert check; bounded above."""
    p = p or AlertParams()
    ax = _ax(ax)
    q = np.logspace(-6, 0, 400) * (1e3 / p.lam)
    V = _alert.alert_front_velocity(q, p)
    ax.semilogx(q, V, label=r"$\delta v_x(0)/\delta L$")
    ax.axhline(p.T0 * p.lam / (8 * np.sqrt(2) * p.h * p.eta), color="r", ls=":",
               label=r"bound $T_0\lambda/(8\sqrt{2} h\eta)$")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_ylim(-3 * np.max(V), 1.5 * p.T0 * p.lam / (8 * np.sqrt(2) * p.h * p.eta))
    ax.set_xlabel(r"$q$ [$\mu$m$^{-1}$]")
    ax.set_ylabel(r"$V_x(0)/\delta L$ [s$^{-1}$]")
    ax.legend(fontsize=7)
    return ax


def plot_errata(ax=None, p: FrontParams | None = None, a1: float = 200.0):
    """Evidence for the sign erratum in eq. (S4): printed vs corrected vs numerical determinant."""
    p = p or FrontParams()
    ax = _ax(ax)
    q = np.linspace(2e-3, 0.2, 60)
    ax.plot(q, 1e3 * _disp.omega_semi_infinite(q, a1, p), label="corrected closed form")
    ax.plot(q, 1e3 * np.real(_disp.omega_semi_infinite_printed(q, a1, p)), ls="--",
            label="eq. (S4) as printed")
    ax.plot(q[::3], [1e3 * _num.omega_det(x, a1, p).real for x in q[::3]], "k.",
            label="det K = 0 (numerical)")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel(r"$q$ [$\mu$m$^{-1}$]")
    ax.set_ylabel(r"Re $\omega$ [$10^{-3}$ s$^{-1}$]")
    ax.set_title(f"$a_1$ = {a1:g} Pa s/$\\mu$m", fontsize=9)
    ax.legend(fontsize=7)
    return ax


def _write_csv(path: Path, header, columns) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in zip(*columns):
            w.writerow([f"{v:.12g}" for v in row])


def write_all(outdir, p: FrontParams | None = None, ap: AlertParams | None = None) -> list[Path]:
    """Write every figure as PNG and PDF with its data as CSV into ``outdir``; returns the paths."""
    p = p or FrontParams()
    ap = ap or AlertParams()
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []

    def save(name, plot, header, columns):
        fig, ax = plt.subplots(figsize=(5.0, 3.6))
        plot(ax)
        fig.tight_layout()
        for ext in ("png", "pdf"):
            fig.savefig(out / f"{name}.{ext}", dpi=150)
            written.append(out / f"{name}.{ext}")
        plt.close(fig)
        _write_csv(out / f"{name}.csv", header, columns)
        written.append(out / f"{name}.csv")

    q, w = fig7_data(p)
    save("fig7_omega_vs_q", lambda ax: plot_fig7(ax, p),
         ["q_per_um"] + [f"re_omega_a1_{a:g}_per_s" for a in FIG7_A1], [q, *w])
    qs = np.linspace(1e-3, 0.15, 200)
    save("fig7_strip", lambda ax: plot_fig7_strip(ax, p),
         ["q_per_um", "re_omega_semi_infinite", "re_omega_strip_f_zero", "re_omega_strip_f_flux"],
         [qs, _disp.omega_semi_infinite(qs, 200.0, p),
          [_disp.omega_strip(x, 200.0, p, "zero").real for x in qs],
          [_disp.omega_strip(x, 200.0, p, "flux").real for x in qs]])
    qt = np.logspace(-5, 0, 120)
    save("threshold_a1c_vs_q", lambda ax: plot_threshold(ax, p),
         ["q_per_um", "a1c_semi_infinite", "a1c_strip_f_zero", "a1c_strip_f_flux"],
         [qt, [_stab.a1_critical(x, p) for x in qt],
          [_stab.a1_critical(x, p, geometry="strip", wall_f="zero") for x in qt],
          [_stab.a1_critical(x, p, geometry="strip", wall_f="flux") for x in qt]])
    qc = np.logspace(-4, 1, 300)
    save("si_compressible", lambda ax: plot_compressible(ax, p),
         ["q_per_um", "omega_compressible", "omega_compressible_printed", "omega_incompressible"],
         [qc, np.real(_comp.omega_compressible(qc, 0.0, p)),
          np.real(_comp.omega_compressible_printed(qc, p)), _disp.omega_semi_infinite(qc, 0.0, p)])
    qa = np.logspace(-6, 0, 400) * (1e3 / ap.lam)
    save("si_alert_check", lambda ax: plot_alert(ax, ap),
         ["q_per_um", "front_velocity_per_dL_per_s"], [qa, _alert.alert_front_velocity(qa, ap)])
    qe = np.linspace(2e-3, 0.2, 60)
    save("errata_eq_S4", lambda ax: plot_errata(ax, p),
         ["q_per_um", "omega_corrected", "omega_printed"],
         [qe, _disp.omega_semi_infinite(qe, 200.0, p),
          np.real(_disp.omega_semi_infinite_printed(qe, 200.0, p))])
    return written
