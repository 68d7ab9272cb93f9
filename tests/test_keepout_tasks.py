"""Keep-out regions in task files: the spec resolves to the library's KeepOut, a task with one fits
around it end to end, and the example task file checks against the shared data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx.core.keepout import clearances
from elmap_cvx.tasks import Task, to_toml

ROOT = Path(__file__).resolve().parents[1]
S = np.linspace(0.0, 1.0, 300)
CURVE2 = np.column_stack([10.0 * S, np.sin(2 * np.pi * S)])


def _task(tmp_path: Path, region: dict) -> Task:
    np.save(tmp_path / "demo.npy", CURVE2)
    d = {
        "name": "ko",
        "demonstrations": {"files": ["demo.npy"]},
        "map": {"n_nodes": 40},
        "constraints": [
            {"type": "via-point", "position": "start"},
            {"type": "via-point", "position": "end"},
            {"type": "keep-out", **region},
        ],
        "outputs": {"nodes": "nodes.csv"},
    }
    (tmp_path / "task.toml").write_text(to_toml(d))
    return Task.from_file(tmp_path / "task.toml")


@pytest.mark.parametrize(
    "region, expected",
    [
        ({"shape": "sphere", "centre": [2.5, 1.0], "radius": 0.5, "margin": 0.05}, em.Sphere([2.5, 1.0], 0.5)),
        (
            {"shape": "capsule", "a": [2.0, 0.8], "b": [3.0, 1.2], "radius": 0.3},
            em.Capsule([2.0, 0.8], [3.0, 1.2], 0.3),
        ),
        ({"shape": "box", "lower": [2.0, 0.5], "upper": [3.0, 1.5]}, em.Box([2.0, 0.5], [3.0, 1.5])),
    ],
    ids=["sphere", "capsule", "box"],
)
def test_keep_out_task_resolves_and_fits_around_the_region(tmp_path, region, expected):
    task = _task(tmp_path, region)
    checked = task.check()
    keep = checked.constraints[-1]
    assert isinstance(keep, em.KeepOut) and repr(keep.region) == repr(expected)
    assert keep.margin == region.get("margin", 0.0)
    assert checked.solver in em.solvers.available() and checked.solver not in ("kkt", "active-set")
    result = task.run(tmp_path / "out")
    Y = np.loadtxt(tmp_path / "out" / "nodes.csv", delimiter=",", skiprows=1)
    node, seg = clearances(Y, [keep])
    assert node.min() >= -1e-9 and seg.min() >= -1e-9  # the written nodes (csv rounding)
    assert result.reproduction.keep_out["segment_clearance"] >= 0
    # the demonstration crosses the region: the keep-out changed the map
    assert clearances(CURVE2, [keep])[0].min() < 0


def test_example_task_file_checks(shared_data):
    checked = Task.from_file(ROOT / "examples" / "keepout.toml").check()
    keep = [c for c in checked.constraints if isinstance(c, em.KeepOut)]
    assert len(keep) == 1 and keep[0].region.radius == 0.03 and keep[0].margin == 0.005
    # the sphere sits on the recorded path
    assert clearances(checked.reference.positions, keep)[0].min() < -0.03
