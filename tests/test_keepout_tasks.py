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


# ---------------------------------------------------------------------------------------------------
# robot.keep_out_links = true: the task's keep-out regions are obstacles for the arm's links too


def _keepout_example(**robot) -> dict:
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    d = tomllib.loads((ROOT / "examples" / "keepout.toml").read_text())
    d["robot"].update(robot)
    d["outputs"] = {"report": "report.json"}
    return d


def test_keep_out_links_refuses_the_example_whose_wrist_enters_the_sphere(shared_data, tmp_path):
    """examples/keepout.toml keeps the tool point 5 mm outside its sphere, but the wrist passes through it:
    with keep_out_links the run is refused, naming the keep-out constraint and the link."""
    from elmap_cvx.robot.collision import CollisionError
    from elmap_cvx.tasks import KeepOutCollision, RobotError

    task = Task.from_dict(_keepout_example(keep_out_links=True), ROOT / "examples")
    with pytest.raises(KeepOutCollision) as info:
        task.run(tmp_path / "out")
    exc = info.value
    assert isinstance(exc, RobotError) and not isinstance(exc, CollisionError)
    assert exc.key == "constraints[2]"  # the keep-out entry of the task file
    assert "wrist" in exc.problem and "hits the keep-out region constraints[2]" in exc.problem
    assert "robot.keep_out_links" in exc.problem
    assert not (tmp_path / "out" / "report.json").exists()  # nothing written


def test_keep_out_links_passes_a_region_away_from_the_arm(shared_data, tmp_path, monkeypatch):
    """The same task with the sphere 0.6 m behind the base: the links are checked against it (the
    checker's environment holds the region) and the run goes through."""
    import elmap_cvx.robot.collision as collision

    seen = []
    original = collision.CollisionChecker.__init__

    def recording_init(self, model, environment=None, **kwargs):
        seen.append(environment)
        original(self, model, environment, **kwargs)

    monkeypatch.setattr(collision.CollisionChecker, "__init__", recording_init)
    d = _keepout_example(keep_out_links=True)
    d["constraints"][2]["centre"] = [0.0, 0.6, 0.2]
    Task.from_dict(d, ROOT / "examples").run(tmp_path / "out")
    assert len(seen) == 1 and len(seen[0].regions) == 1
    region = seen[0].regions[0]
    assert isinstance(region, em.Sphere) and region.radius == 0.03
    np.testing.assert_array_equal(region.centre, [0.0, 0.6, 0.2])
    assert (tmp_path / "out" / "report.json").exists()


def test_keep_out_links_bad_uses_are_named(shared_data, tmp_path):
    from elmap_cvx.tasks import TaskError

    with pytest.raises(TaskError, match=r"robot\.keep_out_links: must be"):
        Task.from_dict(_keepout_example(keep_out_links="yes"), ROOT / "examples")
    with pytest.raises(TaskError, match=r"robot\.keep_out_links: needs collision_check = true"):
        Task.from_dict(_keepout_example(keep_out_links=True, collision_check=False), ROOT / "examples")
    d = _keepout_example(keep_out_links=True)
    del d["constraints"][2]
    with pytest.raises(TaskError, match=r"robot\.keep_out_links: is true but the task has no keep-out"):
        Task.from_dict(d, ROOT / "examples").check()
