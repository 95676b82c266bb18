"""The demo preset (a small S1) grows a finger that ``epifinger analyze`` lists."""

import json

from epifinger.cli import main
from epifinger.io.config import load
from epifinger.runner import run


def test_demo_grows_an_attached_finger_with_its_leader(tmp_path, capsys):
    out = tmp_path / "demo"
    res = run(load("demo"), out, quiet=True)
    assert res.exit_reason == "completed"
    summ = json.loads((out / "summary.json").read_text())
    assert summ["leaders_selected"] >= 1 and summ["detachments"] == 0
    assert summ["phenotype"]["cable_links"] > 0
    # the run's own neighbour builds, not those of the preparation before it
    diag = summ["diagnostics"]
    assert 0 < diag["neighbour_builds"] < diag["neighbour_builds_since_preparation"]
    assert main(["analyze", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["time"] == 520.0
    fingers = [f for f in d["fingers"] if f["leaders"] >= 1]
    assert fingers, d
    # a finger that looks like one (18.4 x 11.0 l0 when measured): longer than wide by half
    longest = max(fingers, key=lambda f: f["length"])
    assert longest["length"] >= 14.0 and longest["aspect"] >= 1.5, fingers
