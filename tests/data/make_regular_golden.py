"""Write tests/data/regular_golden.json: fingerprints of the final state of a short run of the
regular-cell engine (SHA-256 of each array's dtype, shape and bytes; no state file is kept).

Made with epifinger 0.1.0 at commit 75ae9f6 (before the phenotype rules existed) by
``python tests/data/make_regular_golden.py``.  ``tests/test_phenotype.py`` checks that a run with
every phenotype mechanism switched off still gives exactly these arrays, bitwise.
"""

import hashlib
import json
from pathlib import Path
import sys
import tempfile

import numpy as np

from epifinger.io.checkpoint import checkpoint_path, load_state
from epifinger.io.config import load
from epifinger.runner import run

OVERRIDES = ["box.width=20.0", "box.height=24.0", "box.strip_height=8.0", "prepare.relax_time=5.0",
             "prepare.density=0.85", "prepare.start_density=0.85", "run.until=8.0",
             "run.seed=11", "run.dt=0.005", "output.interval=2.0",
             "output.checkpoint_interval=4.0",
             # the demo preset became a small S1 later: switch every phenotype rule off
             "leader.enabled=false", "graded.enabled=false", "boundary.enabled=false",
             "cable.enabled=false",
             # the hard core became the default later: the SI's literal intracellular law
             "cell.core=none", "cell.division_min_radius=0.02", "cell.division_radius=0.1",
             "engine.step_limit=0.0", "prepare.dt=0.005"]


def fingerprints(arrays: dict) -> dict:
    """SHA-256 of each array's dtype, shape and bytes: equal exactly when the arrays are."""
    out = {}
    for k, a in sorted(arrays.items()):
        a = np.ascontiguousarray(a)
        h = hashlib.sha256(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
        out[k] = h.hexdigest()
    return out


def final_arrays(cfg_overrides=(), threads=1):
    with tempfile.TemporaryDirectory() as d:
        run(load("demo", OVERRIDES + list(cfg_overrides)), Path(d) / "r", quiet=True,
            threads=threads)
        s, _ = load_state(checkpoint_path(Path(d) / "r"))
        n = s.n_cells
        return dict(x=s.x[: 2 * n].copy(), v=s.v[: 2 * n].copy(), T=s.T[: 2 * n].copy(),
                    motile=s.motile[:n].copy(), tag=s.tag[:n].copy())


if __name__ == "__main__":
    out = Path(__file__).with_name("regular_golden.json")
    out.write_text(json.dumps(fingerprints(final_arrays()), indent=2) + "\n")
    print(out, file=sys.stderr)
