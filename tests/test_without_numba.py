"""Without Numba the package falls back to the NumPy kernels and gives the same fit (run in a fresh
interpreter in which ``import numba`` fails)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

import elmap_cvx as em
from conftest import wavy_curve

ROOT = Path(__file__).resolve().parents[1]

SCRIPT = """
import json, sys
sys.modules["numba"] = None            # any 'import numba' now raises ImportError
import numpy as np
import elmap_cvx as em
from elmap_cvx import metrics
from elmap_cvx.core import compiled, estep
X = np.array(json.loads(sys.stdin.read()))
rep = em.fit(X, n_nodes=60)
print(json.dumps(dict(available=compiled.AVAILABLE, enabled=compiled.ENABLED,
                      estep=type(estep.nearest_nodes(X)).__name__, nodes=rep.nodes.tolist(),
                      assignment=rep.assignment.tolist(), frechet=metrics.frechet(X, rep.nodes))))
"""


def test_fit_without_numba_equals_the_compiled_fit():
    X = wavy_curve(600, 2, seed=9)
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT],
        input=json.dumps(X.tolist()),
        capture_output=True,
        text=True,
        check=True,
        env=env,
        cwd=ROOT,
    )
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["available"] is False and got["enabled"] is False and got["estep"] == "NearestNodes"
    rep = em.fit(X, n_nodes=60)
    np.testing.assert_array_equal(np.array(got["assignment"]), rep.assignment)
    np.testing.assert_allclose(np.array(got["nodes"]), rep.nodes, rtol=0, atol=1e-12)
    assert got["frechet"] == em.metrics.frechet(X, rep.nodes)
