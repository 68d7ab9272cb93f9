"""The experiment scripts' cores (RAIL generalisation, LASA Fig. 6 with hard via-points, N-sweep speed
extrapolation) and each script's main() on tiny arguments."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from elmap_cvx.paper import rail_experiment as rx
from elmap_cvx.paper.sweeps import n_sweep

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


def load_script(name: str):
    """Import experiments/<name>.py by path (registered in sys.modules so dataclasses work)."""
    module_name = f"_experiment_{name}"
    if module_name in sys.modules:
        return sys.modules[module_name]
    spec = importlib.util.spec_from_file_location(module_name, EXPERIMENTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    spec.loader.exec_module(module)
    return module


# ------------------------------------------------------------------------------------------------ RAIL


def test_rail_scenario_meets_hard_constraints_and_starts_at_the_new_start(shared_data):
    scenario = rx.Scenario("pushing", 3, users=(1, 2, 3), held_out_user=10)
    res = rx.run_scenario(scenario, shared_data / "rail")
    assert len(res.demos) == 3 and [r.kind for r in res.runs] == ["shifted", "held-out"]
    shifted = res.run("shifted")
    assert shifted.start_offset == pytest.approx(rx.SHIFT, rel=1e-12)  # the shift is horizontal and exact
    for r in res.runs:
        assert r.hard_residual <= 1e-9 and r.hard_violation <= 1e-9
        np.testing.assert_allclose(r.hard.nodes[0], r.start, atol=1e-9)
        np.testing.assert_allclose(r.hard.nodes[-1], rx.demonstrated_end(res.demos), atol=1e-9)
        assert r.hard.converged and r.hard.iterations >= 1
        assert np.isfinite(r.frechet_hard_mean) and r.frechet_hard_mean >= r.hard_start_error
        # the soft way only approximately meets its points
        assert r.soft_residual > 0.0
    held = res.run("held-out")
    np.testing.assert_array_equal(held.start, res.held_out.positions[0])


def test_rail_scenario_guards(shared_data):
    with pytest.raises(ValueError, match="held-out user"):
        rx.Scenario("pushing", 2, users=(1, 10), held_out_user=10)
    with pytest.raises(ValueError, match="slot"):
        rx.Scenario("reaching", 6)
    demos, _ = rx.load_scenario(rx.Scenario("reaching", 2, users=(1, 2)), shared_data / "rail")
    start = np.mean([d.positions[0] for d in demos], axis=0)
    moved = rx.shifted_start(demos, 0.05) - start
    assert moved[2] == 0.0 and np.linalg.norm(moved) == pytest.approx(0.05)


# ------------------------------------------------------------------------------------------------ LASA


def test_lasa_columns_hard_column_meets_via_points():
    lr = load_script("lasa_reproductions")
    for shape in ("Angle", "Worm"):
        r = lr.fit_shape_columns(shape)
        assert len(r.fits) == 5 and len(r.frechet) == 5 and len(lr.ALL_COLUMNS) == 5
        for hard in r.fits[3:]:
            assert hard.solver == "kkt" and hard.elastic_map is not None
            for c in r.hard_constraints:
                assert np.linalg.norm(hard.nodes[c.node_index(hard.n_nodes)] - c.position) <= 1e-9
        assert r.fits[3].elastic_map.lam[0] == 1e-5 and r.fits[4].elastic_map.lam[0] == 0.1
        assert len(r.hard_constraints) == 3 and not any(c.soft for c in r.hard_constraints)
        assert r.hard_residual <= 1e-9
        assert r.soft_residual > r.hard_residual  # the paper's soft points miss a little
        assert all(np.isfinite(f) and f > 0 for f in r.frechet)
        # columns 2-5 fit all 7 demos, column 1 only the first
        assert r.fits[0].data.shape[0] == 1000 and r.fits[3].data.shape[0] == 7000


def test_authors_constraints_move_two_points_outward():
    from elmap_cvx import datasets
    from elmap_cvx.paper.lasa_figure import authors_constraints

    demos = datasets.lasa("Angle")
    cons = authors_constraints(demos, 100)
    X = np.stack([d.positions for d in demos])  # (7, 1000, 2); G[i*7 + k] = X[k, i]; M / 2 = 3500 -> X[0, 500]
    np.testing.assert_allclose(cons[0].position, 1.3 * X[0, 0])
    np.testing.assert_allclose(cons[1].position, 1.3 * X[0, 500])
    np.testing.assert_allclose(cons[2].position, X[6, 999])
    assert [c.node for c in cons] == [0, 50, 99] and all(c.soft for c in cons)
    # the scaled points lie off every demonstration (LASA ends at the origin: x 1.3 is 30 % outward)
    for c in cons[:2]:
        assert np.min(np.linalg.norm(X.reshape(-1, 2) - c.position, axis=1)) > 1.0


# ------------------------------------------------------------------------------------------------ N sweep


def test_literal_extrapolation_gives_a_positive_ratio():
    ns = load_script("n_sweep")
    res = n_sweep(["Angle"], [1, 2, 10], progress=False)
    est = ns.literal_estimate(["Angle"], [2, 10], res.n_nodes, 1, float(res.time.sum()), progress=False)
    assert est.literal_total > 0 and est.published_total > 0
    assert est.ratio_literal > 0 and est.ratio_published > 0
    assert est.published_factor == pytest.approx(ns.PUBLISHED_MS_AT_100 / est.literal_ms_at_100)
    # the interpolation is exact for a fake cost that is linear in N
    fake = ns.literal_estimate(
        ["Angle", "Worm"], [2, 10], range(1, 11), 3, 1.0, measure=lambda s, n: 0.001 * n, progress=False
    )
    expected = 3 * sum(0.001 * max(n, 2) for n in range(1, 11))
    assert fake.literal_total == pytest.approx(expected)
    assert fake.ratio_literal == pytest.approx(expected)
    assert fake.published_factor == pytest.approx(ns.PUBLISHED_MS_AT_100 / 100.0)


def test_default_literal_n_is_spread_and_bounded():
    ns = load_script("n_sweep")
    assert ns.default_literal_n(300) == [2, 50, 100, 150, 200, 250, 300]
    assert ns.default_literal_n(5) == [2, 5]
    assert ns.default_literal_n(1) == [2]


# ------------------------------------------------------------------------------------------------ mains


def test_lasa_reproductions_main_writes_its_files(tmp_path):
    load_script("lasa_reproductions").main(["--shapes", "Angle", "--out", str(tmp_path), "--quiet"])
    md = (tmp_path / "lasa_reproductions.md").read_text()
    for ext in ("png", "pdf"):
        assert (tmp_path / f"lasa_reproductions_1.{ext}").stat().st_size > 0
    assert (tmp_path / "timings" / "lasa_reproductions.json").exists()
    assert "python experiments/lasa_reproductions.py --shapes Angle" in md and "| Angle |" in md


def test_n_sweep_main_writes_its_files(tmp_path):
    load_script("n_sweep").main(["--shapes", "Angle", "--n-max", "5", "--out", str(tmp_path), "--quiet"])
    md = (tmp_path / "n_sweep.md").read_text()
    assert (tmp_path / "n_sweep.png").stat().st_size > 0 and (tmp_path / "n_sweep.pdf").stat().st_size > 0
    assert "python experiments/n_sweep.py --shapes Angle --n-max 5" in md
    assert "extrapolat" in md and "published-equivalent" in md and "N = 1..5 (5 fits)" in md
    assert "ms per fit" not in md  # the times live in their own files, so this one does not churn
    timing = (tmp_path / "timings" / "n_sweep.md").read_text()
    assert "literal dense Algorithm 1 grows" in timing and "ms per fit" in timing
    assert (tmp_path / "timings" / "n_sweep.json").exists()


def test_rail_generalization_main_writes_its_files(tmp_path, shared_data):
    load_script("rail_generalization").main(
        [
            "--data",
            str(shared_data / "rail"),
            "--scenarios",
            "reaching:3",
            "--users",
            "1,2",
            "--out",
            str(tmp_path),
            "--quiet",
        ]
    )
    md = (tmp_path / "rail_generalization.md").read_text()
    assert (tmp_path / "rail_generalization.png").stat().st_size > 0
    assert "python experiments/rail_generalization.py" in md and "--scenarios reaching:3" in md
    assert md.count("| reaching, object B, start region 1 |") == 5  # 2 starts, the authors' check, 2 variant rows
    assert "authors' own EM" in md and "Variant (ours, labelled)" in md
    assert (tmp_path / "rail_generalization.pdf").stat().st_size > 0


def test_rail_matches_the_authors_em_and_the_variant_follows_the_demos(shared_data):
    """paper_facts / the authors' 2022 EM on reaching slot 3, users 1-5: unconstrained path 2.12 x the mean demo,
    soft map a straight segment; the variant's settings bring the path back to the demos' length."""
    res = rx.run_scenario(rx.Scenario("reaching", 3), shared_data / "rail", kinds=("shifted",), variant=True)
    assert res.free_length_ratio == pytest.approx(2.122, abs=0.005)
    g = res.run("shifted")
    assert rx.distance_from_segment(g.soft.nodes, g.start, g.end) < 1e-4  # collapsed: within 0.1 mm of a line
    assert res.variant_settings["length_ratio"] <= rx.VARIANT_MAX_RATIO
    assert res.variant_settings["mu"] == pytest.approx(rx.VARIANT_MU_RATIO * res.variant_settings["lam"])
    kind, hard, _, _, ratio = res.variant_runs[0]
    assert kind == "shifted" and hard.max_constraint_error <= 1e-9 and ratio < g.hard_length_ratio


# ------------------------------------------------------------------------------------ reproduce_all report
def test_report_lists_every_experiment_and_keeps_the_last_timing(tmp_path):
    ra = load_script("reproduce_all")
    (tmp_path / "n_sweep.md").write_text("# Number of nodes\n\nsome table\n")
    report = ra.build_report(
        tmp_path, {"n_sweep": 12.0, "init_weight_table": 6.0}, "python experiments/reproduce_all.py"
    )
    text = report.read_text()
    assert "**0.3 min** (n_sweep 12 s, init_weight_table 6 s)" in text
    assert "## Number of nodes" in text  # the section's heading, demoted
    assert "## Verdicts" in text and text.count("| Fig. ") >= 4
    for row in ra.VERDICTS:
        assert row[0] in text and row[3].split(":")[0].split(" ")[0] in ("matches", "partly", "differs", "-")
    for script, _, md, *_ in ra.EXPERIMENTS:
        assert f"`experiments/{script}`" in text
    assert "*(not run: `python experiments/init_weight_table.py` writes table1.md)*" in text
    # --report-only runs nothing and says the timing is the last full run's
    for _ in range(2):
        text = ra.build_report(tmp_path, {}, "python experiments/reproduce_all.py --report-only").read_text()
        assert text.count("Wall time of") == 1
        assert "last full run" in text and "**0.3 min**" in text


def test_rail_experiment_default_data_is_the_shared_folder(shared_data):
    """The RAIL core finds ../shared/data/rail by itself (a path counted from its own file)."""
    from elmap_cvx.paper.rail_experiment import DEFAULT_DATA

    assert DEFAULT_DATA.resolve() == (shared_data / "rail").resolve()


# ------------------------------------------------------------------------------------------------ pressing


def test_pressing_authors_via_points_are_the_lowered_samples(shared_data):
    import elmap_cvx as em

    pr = load_script("pressing_ur5e")
    demo = em.datasets.ur5e(shared_data / "ur5e" / "pressing.h5")[0]
    vias = pr.authors_via_points(demo, 100)
    assert [v.node for v in vias] == [33, 66] and all(v.soft for v in vias)
    for v, sample in zip(vias, (1580, 3060)):
        np.testing.assert_allclose(v.position, demo.positions[sample] - [0.0, 0.0, 0.005])
    rep = em.fit(demo, constraints=vias, n_nodes=100, **pr.AUTHORS_SETTINGS, **pr.COMMON)
    err = pr.via_errors(rep, vias)
    assert err["node"] < 1e-6  # the authors' tiny lambda, mu make the soft points nearly exact (1e-5 mm)


# ------------------------------------------------------------------------------------------------ keep-out


def test_keepout_experiment_core_on_two_shapes_and_the_ur5e(shared_data):
    """Beyond the paper (issue 17): the disc on the middle of two LASA demos and a sphere on the UR5e
    pushing path; every node and segment outside by the margin, via-points exact, energy monotone, and
    the map without the keep-out does cut the region (so the test can fail)."""
    from elmap_cvx.core.keepout import clearances
    from elmap_cvx.paper import keepout_experiment as ko

    cases = ko.lasa_cases(["Angle", "Sine"], progress=False)
    cases.append(ko.ur5e_case(shared_data / "ur5e" / "pushing_1.h5"))
    for case in cases:
        node, seg = clearances(case.fit.nodes, [case.keep_out])
        assert node.min() >= 0 and seg.min() >= 0, case.name
        np.testing.assert_array_equal(case.fit.nodes[[0, -1]], case.demo[[0, -1]])
        assert np.all(np.diff(case.fit.energies) <= 1e-9 * case.fit.energies[0])
        assert case.row["free_segment_clearance"] < 0 and ko.holds(case.row)
        assert case.keep_out.region.radius == (
            0.03 if case.name.startswith("ur5e") else 0.1 * np.max(np.ptp(case.demo, axis=0))
        )
    assert "| Angle |" in "\n".join(ko.markdown_table([c.row for c in cases]))


# ------------------------------------------------------------------------------------ orientation map (beyond)


def test_orientation_map_experiment_on_a_pressing_subset(shared_data):
    """Every 10th sample of pressing.h5, 30 nodes, no robot: the cone holds at the press nodes (where the
    recording is 42 and 16 deg off vertical), the map's orientations are smoother than Slerp's."""
    from elmap_cvx.paper.orientation_experiment import compare_recording

    rows = {
        r["method"]: r
        for r in compare_recording(shared_data / "ur5e" / "pressing.h5", n_nodes=30, robot=False, every=10)
    }
    assert set(rows) == {"slerp", "map", "map-6d", "slerp+project", "map+cone"}
    assert max(rows["map+cone"]["press_angle_deg"]) <= 3.0 + 1e-9
    assert max(rows["slerp"]["press_angle_deg"]) > 10.0
    assert rows["map"]["angular_jerk_rad"] < rows["slerp"]["angular_jerk_rad"]
    assert rows["map+cone"]["angular_jerk_rad"] < rows["slerp+project"]["angular_jerk_rad"]
    assert 0.0 < rows["slerp"]["angular_error_mean_deg"] < rows["map"]["angular_error_mean_deg"] < 10.0
