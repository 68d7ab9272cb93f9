"""``map.accelerate`` and ``map.acceleration_method`` of task files: the setting reaches :func:`elmap_cvx.fit`
(the task's nodes equal a direct ``em.fit(..., accelerate=True)`` bit for bit), what fit refuses is refused
when the file is parsed with the key in the message, and the report, the summary figure's text and
``elmap-cvx check`` say which E-step, stopping rule and acceleration ran."""

from __future__ import annotations

import inspect
import json
import re
from pathlib import Path

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx.core.acceleration import DEFAULTS, METHODS
from elmap_cvx.core.monotone import KINDS
from elmap_cvx.tasks import Task, TaskError
from elmap_cvx.tasks.schema import ACCELERATION_METHODS, MAP_KEYS, MapSpec
from elmap_cvx.tasks.summary import _summary_lines

ROOT = Path(__file__).resolve().parents[1]
#: all 7 GShape demonstrations, 40 nodes: plain EM and the three methods end on four different maps here
#: (test_the_settings_give_different_maps), so a setting lost on the way to fit shows
SHAPE, NODES, LAM, MU = "GShape", 40, 0.1, 0.01


def _task_dict(**map_keys) -> dict:
    return {
        "name": "acc",
        "demonstrations": {"files": [f"lasa:{SHAPE}"]},
        "map": {"n_nodes": NODES, "lam": LAM, "mu": MU, **map_keys},
        "outputs": {"figure": False, "summary": False, "nodes": "nodes.npy"},
    }


def _run(tmp_path: Path, **map_keys):
    return Task.from_dict(_task_dict(**map_keys), tmp_path).run(tmp_path / "out")


def _direct(**kw) -> em.Reproduction:
    return em.fit(em.datasets.lasa(SHAPE), n_nodes=NODES, lam=LAM, mu=MU, **kw)


@pytest.fixture(scope="module")
def direct() -> dict:
    """The direct fits: "plain" and one per acceleration method."""
    out = {"plain": _direct()}
    for m in METHODS:
        out[m] = _direct(accelerate=True, acceleration_options={"method": m})
    return out


def test_the_choices_and_defaults_are_fits():
    """The methods are exactly fit's, the file's default method is fit's, and acceleration is off by
    default as in fit (a new method or a changed default fails this)."""
    assert set(ACCELERATION_METHODS) == set(METHODS) and len(ACCELERATION_METHODS) == len(METHODS)
    assert MapSpec().acceleration_method == DEFAULTS["method"] == ACCELERATION_METHODS[0]
    assert MapSpec().accelerate is False
    assert inspect.signature(em.fit).parameters["accelerate"].default is False


def test_the_settings_give_different_maps(direct):
    """The comparisons below can fail: no two settings give the same nodes on this input, and the
    accelerated fits did extrapolate (accepted steps)."""
    names = list(direct)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert not np.array_equal(direct[a].nodes, direct[b].nodes), (a, b)
    for m in METHODS:
        assert direct[m].acceleration["accepted"] > 0, m
    assert direct["plain"].acceleration == {}


@pytest.mark.parametrize("method", [None, *METHODS])
def test_accelerated_task_equals_direct_fit_bit_for_bit(tmp_path, direct, method):
    """accelerate = true (with each method, and without the key: fit's default) gives the nodes, iterations
    and acceleration counts of the direct fit, in memory and in the written nodes.npy."""
    keys = {"accelerate": True} | ({} if method is None else {"acceleration_method": method})
    result = _run(tmp_path, **keys)
    ref = direct[method or DEFAULTS["method"]]
    assert np.array_equal(result.nodes, ref.nodes)
    assert np.array_equal(np.load(tmp_path / "out" / "nodes.npy"), ref.nodes)
    assert result.reproduction.iterations == ref.iterations
    assert result.reproduction.acceleration == ref.acceleration


def test_plain_task_equals_plain_fit(tmp_path, direct):
    """Without the keys (and with accelerate = false) the task runs the published iteration."""
    for keys in ({}, {"accelerate": False}):
        result = _run(tmp_path, **keys)
        assert np.array_equal(result.nodes, direct["plain"].nodes)
        assert result.reproduction.acceleration == {}


def test_accelerated_task_with_constraints_and_stop_rule(tmp_path):
    """The other [map] and [[constraints]] settings still reach fit with accelerate = true: hard via-points,
    stop = "movement" with its tol, max_iter."""
    start, end = [-20.0, 5.0], [0.0, 0.0]
    d = _task_dict(accelerate=True, acceleration_method="overrelax", stop="movement", tol=1e-4, max_iter=60)
    d["constraints"] = [
        {"type": "via-point", "position": start, "node": 0},
        {"type": "via-point", "position": end, "node": -1},
    ]
    result = Task.from_dict(d, tmp_path).run(tmp_path / "out")
    ref = _direct(
        constraints=[em.ViaPoint(start, node=0), em.ViaPoint(end, node=-1)],
        stop="movement",
        tol=1e-4,
        max_iter=60,
        accelerate=True,
        acceleration_options={"method": "overrelax"},
    )
    assert np.array_equal(result.nodes, ref.nodes)
    assert result.reproduction.stop_reason == ref.stop_reason
    assert np.allclose(result.nodes[[0, -1]], [start, end], atol=1e-9)
    # without the constraints the map ends elsewhere: they did reach the fit
    assert not np.allclose(_direct(accelerate=True, acceleration_options={"method": "overrelax"}).nodes[0], start)


# ---------------------------------------------------------------------------------------------------
# refused combinations: TaskError naming the key, when the file is parsed (the data file does not exist)

KEEP_OUT = {"type": "keep-out", "shape": "sphere", "centre": [0.0, 0.0], "radius": 1.0}

AC, AM = "map.accelerate", "map.acceleration_method"
VIA = {"type": "via-point", "position": "start"}
REFUSED = [
    ("method without accelerate", {"acceleration_method": "anderson"}, [], AM, r"map\.accelerate = true"),
    ("method with accelerate false", {"accelerate": False, "acceleration_method": "squarem"}, [], AM, r'"squarem"'),
    ("unknown method", {"accelerate": True, "acceleration_method": "nesterov"}, [], AM, r'"squarem"'),
    ("method not a string", {"accelerate": True, "acceleration_method": 2}, [], AM, r"2"),
    ("accelerate a string", {"accelerate": "yes"}, [], AC, r'"yes"'),
    ("accelerate an integer", {"accelerate": 1}, [], AC, r"1"),
    ("with an orientation map", {"accelerate": True, "orientations": True}, [], AC, r"orientation map"),
    ("with a keep-out", {"accelerate": True}, [VIA, KEEP_OUT], AC, r"keep-out constraint constraints\[1\]"),
] + [
    (f"with assignment {k}", {"accelerate": True, "assignment": k}, [], AC, rf'map\.assignment = "{k}"') for k in KINDS
]


@pytest.mark.parametrize("keys, constraints, key, fragment", [c[1:] for c in REFUSED], ids=[c[0] for c in REFUSED])
def test_refused_when_parsed(tmp_path, keys, constraints, key, fragment):
    d = {"demonstrations": {"files": ["missing.npy"]}, "map": {"n_nodes": 10, **keys}, "constraints": constraints}
    with pytest.raises(TaskError) as info:
        Task.from_dict(d, tmp_path)
    assert info.value.key == key and str(info.value).startswith(f"{key}: "), str(info.value)
    assert re.search(fragment, str(info.value)), str(info.value)


def test_the_refused_combinations_are_the_ones_fit_refuses():
    """What the task file refuses, fit (or fit_orientation_map) cannot do: fit raises for an order-preserving
    assignment and for keep-outs with accelerate=True, and fit_orientation_map has no accelerate."""
    demo = em.datasets.lasa(SHAPE)[0]
    for k in KINDS:
        with pytest.raises(ValueError, match="accelerate"):
            em.fit(demo, n_nodes=10, assignment=k, accelerate=True)
    keep = em.KeepOut(em.Sphere([0.0, 0.0], 1.0))
    with pytest.raises(ValueError, match="accelerate"):
        em.fit(demo, n_nodes=10, constraints=[keep], accelerate=True)
    assert "accelerate" not in inspect.signature(em.fit_orientation_map).parameters
    # and each alone is accepted by the task file
    for keys, constraints in (({"assignment": "monotone"}, []), ({}, [KEEP_OUT]), ({"accelerate": True}, [])):
        Task.from_dict({"demonstrations": {"files": ["x.npy"]}, "map": keys, "constraints": constraints}, ".")


# ---------------------------------------------------------------------------------------------------
# the report, the summary figure's text, elmap-cvx check


def test_report_names_the_em_settings_and_the_counts(tmp_path, direct):
    result = _run(tmp_path, accelerate=True, acceleration_method="anderson", stop="energy")
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    m = report["map"]
    assert (m["assignment"], m["stop"], m["accelerate"], m["acceleration_method"]) == (
        "nearest",
        "energy",
        True,
        "anderson",
    )
    assert (m["tol"], m["max_iter"]) == (1e-9, 1000)
    ref = _direct(accelerate=True, acceleration_options={"method": "anderson"}, stop="energy")
    assert report["acceleration"] == ref.acceleration == result.reproduction.acceleration
    assert set(report["acceleration"]) == {"proposed", "accepted", "rejected", "infeasible", "e_steps"}
    assert report["iterations"] == ref.iterations


def test_report_of_a_plain_task(tmp_path):
    _run(tmp_path, assignment="monotone-shared")
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    m = report["map"]
    assert (m["assignment"], m["stop"], m["accelerate"], m["acceleration_method"]) == (
        "monotone-shared",
        "assignment",
        False,
        None,
    )
    assert report["acceleration"] is None


def _em_lines(result) -> list:
    """The summary figure's text lines between the map's and the solver's."""
    lines = _summary_lines(result.task, result.checked, result.reproduction, result.metrics)
    first = next(i for i, s in enumerate(lines) if s.startswith("map "))
    last = next(i for i, s in enumerate(lines) if s.startswith("solver "))
    return lines[first + 2 : last]


def test_summary_line_only_for_non_default_settings(tmp_path):
    plain = _run(tmp_path / "a")
    assert _em_lines(plain) == []
    acc = _run(tmp_path / "b", accelerate=True, stop="movement", tol=1e-3)
    counts = acc.reproduction.acceleration
    (line,) = _em_lines(acc)
    assert "stop = movement (tol 0.001)" in line
    assert f"accelerated: squarem, {counts['accepted']} of {counts['proposed']} steps accepted" in line
    assert f"{counts['e_steps']} E-steps" in line
    shared = _run(tmp_path / "c", assignment="monotone-shared")
    assert _em_lines(shared) == ["                 E-step monotone-shared"]


def test_check_summary_says_which_em_runs(tmp_path):
    np.save(tmp_path / "demo.npy", em.datasets.lasa(SHAPE)[0].positions)
    base = {"demonstrations": {"files": ["demo.npy"]}}
    plain = Task.from_dict({**base, "map": {}}, tmp_path).check().summary()
    assert "E-step nearest, stop = assignment, max_iter = 1000, acceleration: off" in plain
    acc = Task.from_dict({**base, "map": {"accelerate": True, "acceleration_method": "overrelax"}}, tmp_path)
    assert "acceleration: overrelax" in acc.check().summary()


def test_examples_readme_documents_every_map_key():
    """Each key of [map] has a row in examples/README.md's [map] table (the accelerate rows included)."""
    text = (ROOT / "examples" / "README.md").read_text()
    section = text.split("### `[map]`", 1)[1].split("\n### ", 1)[0]
    first_cells = {row.split("|")[1] for row in section.splitlines() if row.startswith("| `")}
    documented = {k for cell in first_cells for k in re.findall(r"`([a-z_]+)`", cell)}
    assert set(MAP_KEYS) <= documented, sorted(set(MAP_KEYS) - documented)
    assert {"accelerate", "acceleration_method"} <= set(MAP_KEYS)


def test_run_prints_which_em_ran(tmp_path):
    """``elmap-cvx run`` prints one "EM:" line with the acceleration's counts (the direct fit's), none for the
    paper's EM."""
    import io

    from elmap_cvx.tasks.commands import cli_run
    from elmap_cvx.tasks.toml_writer import to_toml

    texts = {}
    for name, keys in (("plain", {}), ("acc", {"accelerate": True, "acceleration_method": "anderson"})):
        path = tmp_path / f"{name}.toml"
        path.write_text(to_toml(_task_dict(**keys)))
        out = io.StringIO()
        assert cli_run(path, tmp_path / name, stdout=out, stderr=io.StringIO()) == 0
        texts[name] = out.getvalue()
    assert "EM:" not in texts["plain"]
    c = _direct(accelerate=True, acceleration_options={"method": "anderson"}).acceleration
    expected = f"EM: accelerated: anderson, {c['accepted']} of {c['proposed']} steps accepted, {c['e_steps']} E-steps\n"
    assert expected in texts["acc"]
