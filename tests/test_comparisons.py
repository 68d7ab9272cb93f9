"""Tables II and III and the box-tuning grid (elmap_cvx.paper.comparisons) on the real data, and their helpers."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx.paper import box_tunings as bt
from elmap_cvx.paper import comparisons as cmp

ROOT = Path(__file__).resolve().parents[1]
PUSHING = ("pushing_1.h5", "pushing_2.h5", "pushing_3.h5")


def _check_normalised(cells: np.ndarray, every_row_has_one: bool = True) -> None:
    assert cells.shape == (3, 4)
    assert np.all(np.isfinite(cells))
    assert np.all((cells > 0) & (cells <= 1 + 1e-12))
    if every_row_has_one:
        assert np.allclose(cells.max(axis=1), 1.0)


# ------------------------------------------------------------------------------------------------
# Table II


@pytest.fixture(scope="module")
def table2(shared_data):
    return cmp.table2(shared_data / "writing" / "alt_a.h5")


@pytest.fixture(scope="module")
def table2_eel(shared_data):
    return cmp.table2(shared_data / "writing" / "eel.h5")


def test_table2_on_eel_matches_the_authors_measurements(table2_eel):
    """paper_facts.md: the authors' 2022 code on eel.h5 #0 gives the map 0.0122 / 0.0097 / 12.05 and their
    DMP (1000 points) 0.0336 / 0.2152 / 12.03 (Fréchet / angular / jerk); the map wins all three rows."""
    t = table2_eel
    assert t.settings["dmp"] == "pastor-dmp" and t.settings["sampling"] == "native"
    np.testing.assert_allclose(t.raw[:, 0], [0.0122, 0.0097, 12.05], rtol=0.01)
    np.testing.assert_allclose(t.raw[:, 1], [0.0336, 0.2152, 12.03], rtol=0.01)
    assert t.curves[("unconstrained", "dmp")].shape == (1000, 2)
    # the published ordering of the unconstrained half: the map's Fréchet and angular are smaller
    assert t.raw[0, 0] < t.raw[0, 1] and t.raw[1, 0] < t.raw[1, 1]


def test_table2_shape_and_whole_table_normalisation(table2):
    t = table2
    _check_normalised(t.cells)
    assert t.raw.shape == (3, 4) and np.all(t.raw > 0)
    np.testing.assert_allclose(t.cells, t.raw / t.raw.max(axis=1, keepdims=True))
    assert set(t.curves) == set(cmp.TABLE2_COLUMNS)
    for (scenario, method), curve in t.curves.items():
        # the map has N = 100 nodes; the DMP is taken at its native rollout (the demo's 1000 samples)
        assert curve.shape == ((100, 2) if method == "elastic map" else (1000, 2))
    assert "Fréchet" in t.markdown() and "(0.46)" in t.markdown()  # published value printed beside ours


def test_table2_per_scenario_normalisation_has_a_one_in_each_scenario(shared_data, table2):
    t = cmp.table2(shared_data / "writing" / "alt_a.h5", scope="scenario")
    np.testing.assert_allclose(t.raw, table2.raw)
    for block in ([0, 1], [2, 3]):
        assert np.allclose(t.cells[:, block].max(axis=1), 1.0)
    with pytest.raises(ValueError, match="scope"):
        cmp.table2(shared_data / "writing" / "alt_a.h5", scope="paper")


def test_table2_elastic_map_meets_its_hard_via_points(table2):
    held = table2.fits["held"]
    cons = table2.scenario.constraints
    assert len(cons) == 3 and held.converged
    assert held.max_constraint_error <= 1e-9
    for c in cons:
        assert np.linalg.norm(held.nodes[c.node_index(held.n_nodes)] - c.position) <= 1e-9
    np.testing.assert_allclose(held.nodes[0], table2.scenario.start, atol=1e-9)
    np.testing.assert_allclose(held.nodes[-1], table2.scenario.goal, atol=1e-9)
    # the middle via-point lies on the demonstration, on an interior node
    X = table2.demo.positions
    assert np.min(np.linalg.norm(X - table2.scenario.via, axis=1)) == 0.0
    assert 0 < cons[1].node < held.n_nodes - 1


def test_table2_elastic_maps_through_make_are_the_functional_fits(table2):
    """make("elmap") is how Table II gets its maps; they are fit()'s nodes bit for bit (unconstrained, and
    refitted from the initialisation under the scenario's hard via-points)."""
    opts = cmp.TABLE2_ELMAP
    free = em.fit(table2.demo, **opts)
    held = em.fit(table2.demo, constraints=table2.scenario.constraints, solver="kkt", **opts)
    np.testing.assert_array_equal(table2.curves[("unconstrained", "elastic map")], free.nodes)
    np.testing.assert_array_equal(table2.curves[("constrained", "elastic map")], held.nodes)
    assert table2.fits["held"].iterations == held.iterations


def test_table2_dmp_starts_at_and_reaches_its_new_goal(table2):
    dmp = table2.curves[("constrained", "dmp")]
    sc = table2.scenario
    X = table2.demo.positions
    assert np.linalg.norm(dmp[0] - sc.start) <= 1e-9
    err_new = np.linalg.norm(dmp[-1] - sc.goal)
    err_old = np.linalg.norm(dmp[-1] - X[-1])
    shift = np.linalg.norm(sc.goal - X[-1])
    assert shift > 0.05
    # it has not fully settled at t = tau (about 10 % of the shift is left), but it went to the new goal
    assert err_new <= 0.15 * shift
    assert err_new <= 0.2 * err_old
    assert table2.errors["dmp goal (constrained)"] == pytest.approx(err_new)
    # integrated on beyond t = tau it settles on the new goal
    assert table2.errors["dmp goal at 3 tau (constrained)"] <= 0.01 * shift


@pytest.mark.parametrize("which", ["table2", "table2_eel"])
def test_table2_constrained_frechet_is_bounded_by_the_endpoint_shift(which, request):
    t = request.getfixturevalue(which)
    shift = max(t.errors["start shift"], t.errors["goal shift"])
    assert np.all(t.raw[0, 2:] >= shift - 1e-12)
    # unconstrained, both stay much closer to the demonstration (on alt_a the paper's DMP is the closer one)
    assert max(t.raw[0, 0], t.raw[0, 1]) < shift


@pytest.mark.parametrize("sampling", ["arclength", "time"])
def test_table2_resampled_dmp_keeps_its_end_points(shared_data, table2, sampling):
    t = cmp.table2(shared_data / "writing" / "alt_a.h5", sampling=sampling)
    assert t.curves[("unconstrained", "dmp")].shape == (100, 2)
    _check_normalised(t.cells)
    for key in (("unconstrained", "dmp"), ("constrained", "dmp")):
        np.testing.assert_allclose(t.curves[key][[0, -1]], table2.curves[key][[0, -1]], atol=1e-12)
    np.testing.assert_array_equal(
        t.curves[("unconstrained", "elastic map")], table2.curves[("unconstrained", "elastic map")]
    )
    with pytest.raises(ValueError, match="sampling"):
        cmp.table2(shared_data / "writing" / "alt_a.h5", sampling="phase")


# ------------------------------------------------------------------------------------------------
# Table III


@pytest.fixture(scope="module")
def pushing_paths(shared_data):
    return [shared_data / "ur5e" / f for f in PUSHING]


@pytest.fixture(scope="module")
def table3(pushing_paths):
    return cmp.table3(pushing_paths)


def test_table3_shape_and_per_demo_normalisation(table3):
    t = table3
    assert len(t.demos) == 3 and all(d.positions.shape == (1000, 3) for d in t.demos)
    assert t.raw.shape == (3, 4, 3)
    _check_normalised(t.cells, every_row_has_one=False)
    # each metric's maximum over all (method, demo) pairs maps to 1; jerk does not depend on the demo
    np.testing.assert_allclose(t.cells, (t.raw / t.raw.max(axis=(1, 2), keepdims=True)).mean(axis=2))
    np.testing.assert_allclose(t.raw[2], t.raw[2, :, :1].repeat(3, axis=1))
    assert np.isclose(t.cells[2].max(), 1.0)
    for m in cmp.TABLE3_METHODS:
        assert t.curves[m].shape == (100, 3)
    row_max = cmp.normalise_table3(t.raw, "row-max")
    _check_normalised(row_max)


def test_table3_elastic_map_through_make_is_the_functional_fit(table3):
    rep = em.fit(table3.demos, **cmp.TABLE3_ELMAP)
    np.testing.assert_array_equal(table3.curves["elastic map"], rep.nodes)
    assert table3.elastic_map is not None and table3.elastic_map.iterations == rep.iterations


def test_table3_reproduces_the_published_orderings_with_time_sampling(table3):
    c = table3.cells
    assert c[0, 0] > c[0, 1:].max()  # Fréchet: elastic map worst (0.85 vs 0.47)
    assert c[1, 0] < c[1, 1:].min()  # angular: elastic map best (0.60 vs 0.86-0.94)
    assert c[2, 0] == pytest.approx(1.0) and c[2, 0] > c[2, 1:].max()  # jerk: elastic map 1.00
    assert np.abs(table3.difference()).max() < 0.25


def test_table3_angular_advantage_depends_on_sampling(pushing_paths, table3):
    t = cmp.table3(pushing_paths, sampling="arclength")
    _check_normalised(t.cells, every_row_has_one=False)
    np.testing.assert_array_equal(t.curves["elastic map"], table3.curves["elastic map"])
    assert t.cells[1, 0] > t.cells[1, 1:].max()  # resampled by arc length the baselines win on angular


def test_normalise_table3_rules():
    raw = np.ones((3, 4, 3))
    raw[0, 1, 2] = 4.0  # one large Fréchet value: only that pair reaches 1
    cells = cmp.normalise_table3(raw, "per-demo")
    assert cells[0, 1] == pytest.approx((0.25 + 0.25 + 1.0) / 3)
    assert cells[0, 0] == pytest.approx(0.25)
    assert np.allclose(cmp.normalise_table3(raw, "row-max")[0], [0.5, 1.0, 0.5, 0.5])
    with pytest.raises(ValueError, match="normalisation"):
        cmp.normalise_table3(raw, "global")


# ------------------------------------------------------------------------------------------------
# Figs. 10-11: the box grid


@pytest.fixture(scope="module")
def box_grid(shared_data):
    return bt.box_grid(
        shared_data / "writing" / "box.h5",
        demo_indices=[0, 1],
        dmp_tunings=((50.0, None), (1600.0, 80.0), (5000.0, None)),
        elmap_tunings=((1e-4, 1e-5), (1.0, 0.1)),
    )


def test_box_corners_are_the_three_interior_corners(box_grid):
    for d, idx in zip(box_grid.demos, box_grid.corners):
        X = d.positions
        assert idx.shape == (3,) and np.all(np.diff(idx) > 0)
        expected = [np.argmin(X[:, 0] + X[:, 1]), np.argmax(X[:, 0] - X[:, 1]), np.argmax(X[:, 0] + X[:, 1])]
        # bottom-left, bottom-right, top-right in drawing order (the top-left one is the start and the end)
        for j, e in zip(idx, expected):
            assert np.linalg.norm(X[j] - X[e]) < 0.03


def test_small_lambda_elastic_map_keeps_the_corners_better_than_the_usual_dmp(box_grid):
    em_small = box_grid.find("elastic map", lam=1e-4, mu=1e-5)
    em_stiff = box_grid.find("elastic map", lam=1.0, mu=0.1)
    dmp_usual = box_grid.find("dmp", K=50.0, D=12.5)
    assert len(em_small.corner_distances) == 2 and em_small.curve.shape == (100, 2)
    assert 5 * em_small.mean_corner_all < dmp_usual.mean_corner_all  # the paper's claim, at K = 50, D = K/4
    assert 5 * em_small.mean_corner_all < em_stiff.mean_corner_all  # elastic maps can also round them
    assert em_small.mean_corner_all < 0.005  # within 1 % of the box's width


def test_the_papers_dmp_rounds_the_corners_at_every_stiffness(box_grid):
    """The paper's claim, with the paper's DMP (20 LWR kernels): K = 50 to 5000 all stay far from the corners,
    and stiffer is not closer (the stiff limit tracks the kernels' regression, not the drawing)."""
    em_small = box_grid.find("elastic map", lam=1e-4, mu=1e-5)
    paper = [box_grid.find("pastor-dmp", K=K) for K in (50.0, 1600.0, 5000.0)]
    for t in paper:
        assert t.mean_corner_all > 5 * em_small.mean_corner_all, t.label
    assert paper[-1].mean_corner_all > 0.8 * paper[0].mean_corner_all


def test_the_library_dmp_reaches_the_corners_when_stiff(box_grid):
    """movement_primitives' DMP (global least squares on its own basis) is a different formulation: stiff, it
    does reach the corners -- the two formulations disagree (reported in table2.md)."""
    em_small = box_grid.find("elastic map", lam=1e-4, mu=1e-5)
    dmp_stiff = box_grid.find("dmp", K=1600.0, D=80.0)
    assert dmp_stiff.mean_corner_all < 2 * em_small.mean_corner_all
    assert "DMP mp K=1600" in box_grid.markdown() and "DMP paper K=5000" in box_grid.markdown()


def test_distance_to_polyline():
    curve = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    pts = np.array([[0.5, 0.0], [0.5, 0.3], [2.0, 0.5], [-1.0, 0.0], [1.0, 1.0]])
    np.testing.assert_allclose(bt.distance_to_polyline(pts, curve), [0.0, 0.3, 1.0, 1.0, 0.0])


def test_find_corners_on_a_synthetic_square():
    s = np.linspace(0.0, 1.0, 251)
    sides = [
        np.column_stack([s, 0 * s]),
        np.column_stack([1 + 0 * s, s]),
        np.column_stack([1 - s, 1 + 0 * s]),
        np.column_stack([0 * s, 1 - s]),
    ]
    X = np.vstack([sides[0]] + [side[1:] for side in sides[1:]])
    idx = bt.find_corners(X, 3)  # the start/end corner (0, 0) is excluded by the end margin
    # found to within one step of the internal arc-length resampling (length 4 over 499 steps)
    np.testing.assert_allclose(X[idx], [[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]], atol=4.0 / 499)


# ------------------------------------------------------------------------------------------------
# the scripts


@pytest.mark.parametrize("script", ["dmp_comparison.py", "multi_demo_comparison.py"])
def test_scripts_have_help(script):
    res = subprocess.run(
        [sys.executable, str(ROOT / "experiments" / script), "--help"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT), "PATH": ""},
        timeout=60,
    )
    assert res.returncode == 0, res.stderr
    assert "--out" in res.stdout and "--sampling" in res.stdout


# ------------------------------------------------------------------------------------------------
# Table III sensitivity


def test_table3_sensitivity_combines_settings_without_refitting(pushing_paths, table3):
    from elmap_cvx.paper.sensitivity import table3_sensitivity

    sens = table3_sensitivity(
        pushing_paths,
        em_grid=((0.01, 0.1), (0.1, 0.01)),
        baseline_grid={
            "gmr": ("n_components", (10,)),
            "corrdmp": ("n_states", (15, 25)),
            "promp": ("n_weights_per_dim", (20,)),
        },
    )
    # the default combination reproduces Table III exactly
    np.testing.assert_allclose(sens.cells(sens.default()), table3.cells, atol=1e-12)
    assert sum(1 for _ in sens.combinations()) == 4
    best, cells, diff = sens.closest()
    assert diff == pytest.approx(np.abs(cells - cmp.PUBLISHED_TABLE3).max())
    assert diff <= np.abs(table3.cells - cmp.PUBLISHED_TABLE3).max() + 1e-12
    assert len(sens.one_at_a_time()) == 2
