"""``--assignment``, ``--accelerate`` and ``--acceleration-method`` of ``elmap-cvx fit`` and ``execute``: every
choice reaches :func:`elmap_cvx.fit` (the map equals a direct call's bit for bit), wrong values and
combinations are refused with a message naming the options."""

from __future__ import annotations

import re
from itertools import combinations
from pathlib import Path

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx.cli import main
from elmap_cvx.core.acceleration import METHODS
from elmap_cvx.core.monotone import KINDS

#: all 7 GShape demonstrations, 40 nodes: each of the seven E-step / acceleration settings below ends on a
#: different map (checked by test_the_settings_give_different_maps), so a setting lost on the way to fit shows
SHAPE, NODES = "GShape", 40
ASSIGNMENT_CHOICES = ["nearest", "monotone", "monotone-onto", "monotone-shared"]
METHOD_CHOICES = ["squarem", "overrelax", "anderson"]
#: the CLI's default stiffness for seven demonstrations
LAM, MU = 0.1, 0.01
EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "rail_reaching_shared.toml"


def _settings() -> dict[str, dict]:
    out: dict[str, dict] = {k: dict(assignment=k) for k in ASSIGNMENT_CHOICES}
    for m in METHOD_CHOICES:
        out[f"accelerate-{m}"] = dict(accelerate=True, acceleration_options={"method": m})
    return out


@pytest.fixture(scope="module")
def direct():
    """The direct em.fit of every setting: name -> Reproduction."""
    demos = em.datasets.lasa(SHAPE)
    return {name: em.fit(demos, n_nodes=NODES, lam=LAM, mu=MU, **kw) for name, kw in _settings().items()}


def _cli_fit(tmp_path, capsys, extra: list[str]) -> tuple[np.ndarray, int, str]:
    """elmap-cvx fit with ``extra``: the written nodes, the printed EM iterations and the whole stdout."""
    out = tmp_path / "nodes.npy"
    assert main(["fit", f"lasa:{SHAPE}", "--nodes", str(NODES), *extra, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    printed = re.search(r"(\d+) EM iterations", text)
    assert printed is not None
    return np.load(out), int(printed.group(1)), text


def test_the_choices_are_fits_options():
    """The lists tested here are exactly fit's E-steps and acceleration methods (a new one fails this)."""
    assert set(ASSIGNMENT_CHOICES) == {"nearest", *KINDS}
    assert set(METHOD_CHOICES) == set(METHODS)


def test_the_settings_give_different_maps(direct):
    """The comparisons below can fail: no two settings give the same nodes on this input."""
    for (a, ra), (b, rb) in combinations(direct.items(), 2):
        assert not np.array_equal(ra.nodes, rb.nodes), (a, b)


@pytest.mark.parametrize("kind", ASSIGNMENT_CHOICES)
def test_assignment_reaches_fit(kind, direct, tmp_path, capsys):
    nodes, iterations, text = _cli_fit(tmp_path, capsys, ["--assignment", kind])
    np.testing.assert_array_equal(nodes, direct[kind].nodes)
    assert iterations == direct[kind].iterations
    assert ("E-step: " in text) == (kind != "nearest") and (kind == "nearest" or f"E-step: {kind}\n" in text)


@pytest.mark.parametrize("method", METHOD_CHOICES)
def test_acceleration_method_reaches_fit(method, direct, tmp_path, capsys):
    nodes, iterations, text = _cli_fit(tmp_path, capsys, ["--accelerate", "--acceleration-method", method])
    ref = direct[f"accelerate-{method}"]
    np.testing.assert_array_equal(nodes, ref.nodes)
    assert iterations == ref.iterations
    counts = ref.acceleration
    line = f"acceleration: {method}, {counts['accepted']} of {counts['proposed']} extrapolated steps accepted"
    assert line in text


def test_accelerate_alone_is_squarem(direct, tmp_path, capsys):
    nodes, _, text = _cli_fit(tmp_path, capsys, ["--accelerate"])
    np.testing.assert_array_equal(nodes, direct["accelerate-squarem"].nodes)
    assert "acceleration: squarem, " in text


@pytest.mark.parametrize("command", ["fit", "execute"])
@pytest.mark.parametrize(
    "option, choices",
    [("--assignment", ASSIGNMENT_CHOICES), ("--acceleration-method", METHOD_CHOICES)],
)
def test_a_wrong_value_names_the_choices(command, option, choices, capsys):
    assert main([command, "any-input", option, "nearst"]) == 2
    err = capsys.readouterr().err
    assert f"argument {option}: invalid choice: 'nearst'" in err
    listed = re.search(r"\(choose from (.*)\)", err)
    assert listed is not None
    assert sorted(re.findall(r"'([a-z-]+)'", listed.group(1))) == sorted(choices)


@pytest.mark.parametrize("command", ["fit", "execute"])
@pytest.mark.parametrize(
    "extra, message",
    [
        (["--acceleration-method", "overrelax"], "--acceleration-method overrelax chooses the method of --accelerate"),
        (["--assignment", "monotone", "--accelerate"], "--assignment monotone does not combine with --accelerate"),
        (
            ["--assignment", "monotone-shared", "--accelerate", "--acceleration-method", "anderson"],
            "--assignment monotone-shared does not combine with --accelerate",
        ),
    ],
)
def test_combinations_refused_before_reading_the_input(command, extra, message, tmp_path, capsys):
    """Refused by the options alone: the input does not exist, and the message is about the options."""
    out = tmp_path / ("nodes.npy" if command == "fit" else "trajectory.npz")
    assert main([command, str(tmp_path / "missing.h5"), *extra, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("elmap-cvx: error: ") and message in err
    assert not out.exists()


def test_monotone_onto_needs_a_sample_per_node(tmp_path, capsys):
    """LASA demonstrations have 1000 samples: 1001 nodes (M = 7000 points) cannot each get one of every demo."""
    out = tmp_path / "nodes.npy"
    assert main(["fit", f"lasa:{SHAPE}", "--nodes", "1001", "--assignment", "monotone-onto", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--assignment monotone-onto" in err and "(1000)" in err and "--nodes 1001" in err
    assert not out.exists()


@pytest.fixture(scope="module")
def pushing(shared_data):
    return shared_data / "ur5e" / "pushing_2.h5"


@pytest.mark.parametrize(
    "extra, options",
    [
        (["--assignment", "monotone"], dict(assignment="monotone")),
        (
            ["--accelerate", "--acceleration-method", "overrelax"],
            dict(accelerate=True, acceleration_options={"method": "overrelax"}),
        ),
    ],
)
def test_execute_passes_the_options_to_its_fit(pushing, extra, options, tmp_path, monkeypatch):
    """execute's map (start and end pinned, kkt, lambda = mu = 0.01) is the direct fit's with the same options,
    bit for bit, and its EM run differs from the default fit's."""
    import elmap_cvx.cli.execute_command as execute_command

    fitted = []

    def spy(*args, **kwargs):
        rep = em.fit(*args, **kwargs)
        fitted.append(rep)
        return rep

    monkeypatch.setattr(execute_command, "fit", spy)
    out = tmp_path / "trajectory.npz"
    assert main(["execute", str(pushing), *extra, "--no-collision-check", "--out", str(out)]) == 0
    assert out.is_file() and len(fitted) == 1
    demo = em.datasets.ur5e(pushing)[0]
    X = demo.positions
    ends = [em.ViaPoint(X[0], node=0), em.ViaPoint(X[-1], node=99)]
    common = dict(n_nodes=100, lam=0.01, mu=0.01, constraints=ends, solver="kkt")
    ref = em.fit(demo, **common, **options)
    np.testing.assert_array_equal(fitted[0].nodes, ref.nodes)
    assert fitted[0].iterations == ref.iterations
    plain = em.fit(demo, **common)  # (the monotone E-step ends on the nearest-node map here, 2 iterations later)
    assert ref.iterations != plain.iterations or not np.array_equal(ref.nodes, plain.nodes)


def _length(x: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(x, axis=0), axis=1).sum())


def test_the_shared_example_follows_the_bundle(shared_data, tmp_path, capsys):
    """examples/rail_reaching_shared.toml run by ``elmap-cvx run``: the map through user 1's start and end is
    at most 1.2x as long as the sample-wise mean of the five demonstrations (issue 17's target), where the
    nearest-node E-step with the same settings loops (more than 1.5x)."""
    assert re.search(r'^assignment = "monotone-shared"', EXAMPLE.read_text(), re.M)
    assert main(["run", str(EXAMPLE), "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    nodes = np.loadtxt(tmp_path / "nodes.csv", delimiter=",", skiprows=1)
    demos = [em.datasets.load(shared_data / "rail" / "reaching" / f"{u}.mat")[3] for u in range(1, 6)]
    X = np.stack([d.positions for d in demos])  # (5, 1000, 3): equal lengths, no resampling
    mean_demo = X.mean(axis=0)
    assert _length(nodes) <= 1.2 * _length(mean_demo)
    np.testing.assert_array_equal(nodes[0], X[0, 0])
    np.testing.assert_array_equal(nodes[-1], X[0, -1])
    ends = [em.ViaPoint(X[0, 0], node=0), em.ViaPoint(X[0, -1], node=-1)]
    nearest = em.fit(demos, n_nodes=100, lam=0.01, mu=0.1, constraints=ends)
    assert _length(nearest.nodes) > 1.5 * _length(mean_demo)
