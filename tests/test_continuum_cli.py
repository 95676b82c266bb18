"""The `stability` command: JSON contract and error handling."""

import json

import pytest

from epifinger.continuum import FrontParams, a1_critical_longwave
from epifinger.continuum.cli import main


def run(capsys, *argv):
    rc = main(["stability", *argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_omega_single_and_list(capsys):
    rc, out, _ = run(capsys, "omega", "--a1", "200", "--q", "0.05", "--json")
    assert rc == 0
    d = json.loads(out)
    assert set(d) == {"q", "a1", "omega_re", "omega_im"} and d["omega_re"] > 0
    rc, out, _ = run(capsys, "omega", "--a1", "200", "--q", "0.05", "--q", "0.1",
                     "--geometry", "strip", "--L", "80", "--wall-f", "flux", "--full", "--json")
    rows = json.loads(out)
    assert rc == 0 and isinstance(rows, list) and [r["q"] for r in rows] == [0.05, 0.1]
    rc, out2, _ = run(capsys, "omega", "--a1", "200", "--q", "0.05", "0.1", "--geometry",
                      "strip", "--L", "80", "--wall-f", "flux", "--full", "--json")
    assert rc == 0 and json.loads(out2) == rows  # --q Q1 Q2 is the same as --q Q1 --q Q2
    rc, out, _ = run(capsys, "omega", "--a1", "0", "--q-range", "0.01", "0.1", "4",
                     "--compressible", "--set", "gamma=500", "--json")
    rows = json.loads(out)
    assert rc == 0 and len(rows) == 4 and all(r["omega_re"] < 0 for r in rows)


def test_threshold_and_most_unstable(capsys):
    rc, out, _ = run(capsys, "threshold", "--json")
    d = json.loads(out)
    assert rc == 0 and set(d) == {"a1_critical", "q_limit"}
    assert d["a1_critical"] == pytest.approx(a1_critical_longwave(FrontParams()), rel=1e-12)
    rc, out, _ = run(capsys, "most-unstable", "--a1", "200", "--json")
    d = json.loads(out)
    assert rc == 0 and set(d) == {"q_star", "omega_star", "band"}
    assert d["band"][0] <= d["q_star"] <= d["band"][1] and d["omega_star"] > 0
    rc, out, _ = run(capsys, "most-unstable", "--a1", "10", "--json")
    assert json.loads(out) == {"q_star": None, "omega_star": None, "band": None}


@pytest.mark.parametrize("argv,word", [
    (["omega", "--a1", "1", "--q", "-0.1"], "q"),
    (["omega", "--a1", "1", "--q", "0"], "q"),
    (["omega", "--a1", "1", "--q", "0.1", "--set", "mu=-5"], "mu"),
    (["omega", "--a1", "1", "--q", "0.1", "--set", "viscosity=5"], "viscosity"),
    (["threshold", "--set", "L=-1", "--geometry", "strip"], "L"),
])
def test_bad_input_exit_2_one_line(capsys, argv, word):
    rc, out, err = run(capsys, *argv, "--json")
    assert rc == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and word in lines[0] and (">" in lines[0] or "allowed" in lines[0])


def test_figures_written(tmp_path, capsys):
    rc, out, _ = run(capsys, "figures", "-o", str(tmp_path / "figs"))
    assert rc == 0
    names = {p.name for p in (tmp_path / "figs").iterdir()}
    for stem in ("fig7_omega_vs_q", "si_compressible", "si_alert_check", "errata_eq_S4"):
        assert {f"{stem}.png", f"{stem}.pdf", f"{stem}.csv"} <= names
    header = (tmp_path / "figs" / "fig7_omega_vs_q.csv").read_text().splitlines()[0]
    assert header.startswith("q_per_um,re_omega_a1_0")


def test_plot_functions_take_and_return_axes():
    import matplotlib.pyplot as plt

    from epifinger.continuum import figures

    fig, ax = plt.subplots()
    assert figures.plot_fig7(ax=ax) is ax
    assert figures.plot_alert() is not None
    plt.close("all")


def test_text_output_has_units_rounded_numbers_and_says_stable(capsys):
    rc, out, _ = run(capsys, "threshold")
    assert rc == 0 and "Pa s/um" in out and "None" not in out
    a1c = a1_critical_longwave(FrontParams())
    assert f"critical a1 = {a1c:.4g} Pa s/um" in out and repr(a1c) not in out
    rc, out, _ = run(capsys, "threshold", "--compressible")
    assert rc == 0 and "stable for every q" in out and "None" not in out
    rc, out, _ = run(capsys, "most-unstable", "--a1", "10")
    assert rc == 0 and out.startswith("stable for every q at a1 = 10 Pa s/um") and "None" not in out
    rc, out, _ = run(capsys, "most-unstable", "--a1", "200")
    assert rc == 0 and "1/um" in out and "1/s" in out and "unstable band 0 < q <" in out
    d = json.loads(run(capsys, "most-unstable", "--a1", "200", "--json")[1])
    assert f"q* = {d['q_star']:.4g} 1/um" in out and repr(d["q_star"]) not in out
    rc, out, _ = run(capsys, "omega", "--a1", "200", "--q", "0.05", "0.1")
    lines = out.strip().splitlines()
    assert rc == 0 and "[1/um]" in lines[1] and "[1/s]" in lines[1] and len(lines) == 4
    w = json.loads(run(capsys, "omega", "--a1", "200", "--q", "0.05", "--json")[1])["omega_re"]
    assert lines[2].split()[:2] == ["0.05", f"{w:.4g}"]


def test_help_gives_units(capsys):
    for argv, units in [(["--help"], ["1/um", "1/s", "Pa s/um"]),
                        (["omega", "--help"], ["[1/um]", "[Pa s/um]", "mu [Pa s]", "[um]"]),
                        (["threshold", "--help"], ["gamma [Pa um]", "[um]"]),
                        (["most-unstable", "--help"], ["[Pa s/um]", "alpha [1/s]"])]:
        with pytest.raises(SystemExit):
            main(["stability", *argv])
        text = " ".join(capsys.readouterr().out.split())
        for u in units:
            assert u in text, (argv, u)


@pytest.mark.parametrize("L", ["50", "100"])
def test_strip_threshold_is_long_wave_for_both_widths(capsys, L):
    """A grid point a hair below the q -> 0 plateau is not a finite wavelength (L = 50 said
    "first at q = 1.4e-6 1/um (wavelength 4.5e6 um)" while L = 100 said "as q -> 0")."""
    rc, out, _ = run(capsys, "threshold", "--geometry", "strip", "--L", L)
    assert rc == 0 and "as q -> 0 (long waves)" in out and "first at q" not in out
    rc, out, _ = run(capsys, "threshold", "--geometry", "strip", "--L", L, "--json")
    d = json.loads(out)
    assert d["q_limit"] == 0.0 and d["a1_critical"] > a1_critical_longwave(FrontParams())


def test_help_shows_the_default_parameters(capsys):
    from epifinger.continuum.cli import UNITS, _g

    defaults = FrontParams().to_dict()
    for argv in (["--help"], ["omega", "--help"], ["threshold", "--help"],
                 ["most-unstable", "--help"], ["figures", "--help"]):
        with pytest.raises(SystemExit):
            main(["stability", *argv])
        text = " ".join(capsys.readouterr().out.split())
        assert "default parameters" in text, argv
        for k, u in UNITS.items():
            assert f"{k} = {_g(defaults[k])} {u}" in text, (argv, k)
    with pytest.raises(SystemExit):
        main(["stability", "threshold", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: semi-infinite)" in text and "(default: zero)" in text
    assert "mu [Pa s] (default: 1e+04)" in text and "(default: 100)" in text
