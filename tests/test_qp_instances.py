"""The fixed M-step instances of the solver benchmark (issue 11) and their qpbenchmark test sets."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx.paper import qp_instances as Q
from elmap_cvx.paper import solver_benchmark as B
from elmap_cvx.solvers.certificate import certify, objective

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "benchmarks" / "qp_instances"


@pytest.fixture(scope="module")
def lasa_instances():
    X = em.datasets.lasa("Sshape")[0].positions
    box = Q._cut_box(X, X[[0, -1]])
    rec = Q.Recording("lasa-sshape", "pins+box", X, 30, (em.ViaPoint(X[0], node=0), em.ViaPoint(X[-1], node=-1), box))
    return Q.record(rec)


def test_recorded_instances_round_trip_and_their_references_are_certified(lasa_instances, tmp_path):
    assert [i.name.rsplit("-", 1)[1] for i in lasa_instances] == ["first", "middle", "last"]
    Q.save_all(lasa_instances, tmp_path)
    back = Q.load_all(tmp_path)
    assert len(back) == 3
    for a, b in zip(sorted(lasa_instances, key=lambda i: i.name), back):
        assert a.name == b.name
        for f in ("band", "v", "c", "start", "reference"):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
        np.testing.assert_array_equal(a.constraints.lower, b.constraints.lower)
        assert certify(b.constraints, b.band, b.v, b.c, b.reference).ok
        assert np.abs(b.reference).max() <= 2.0  # the unit-free frame: data within about one half extent


def test_standard_form_is_the_m_step(lasa_instances):
    inst = lasa_instances[1]
    P, q, G, h, A, b, lb, ub = inst.qp(sparse=True)
    x = inst.reference.reshape(-1)
    rng = np.random.default_rng(0)
    y = x + 0.01 * rng.standard_normal(x.shape)

    # 1/2 x^T P x + q^T x = f(Z): compared through differences (the constant drops out)
    def f(z):
        return 0.5 * z @ (P @ z) + q @ z

    assert f(y) - f(x) == pytest.approx(
        objective(inst.band, inst.v, inst.c, y.reshape(inst.c.shape))
        - objective(inst.band, inst.v, inst.c, inst.reference),
        rel=1e-9,
    )
    assert abs(P - P.T).max() == 0
    np.testing.assert_allclose(A @ x, b, atol=1e-12)
    assert (x >= lb - 1e-12).all() and (x <= ub + 1e-12).all()
    dense = inst.qp(sparse=False)
    np.testing.assert_array_equal(dense[0], P.toarray())


def test_every_backend_solves_the_recorded_instances(lasa_instances):
    for inst in lasa_instances:
        for backend in ("active-set", "osqp", "qpsolvers:quadprog"):
            if backend not in em.solvers.available():
                continue
            r = B.run_instance(inst, backend, "high_accuracy")
            assert r.found and r.error <= 1e-6, (backend, r)


def test_shifted_geometric_mean_and_summary():
    assert B.shifted_geometric_mean([1e-3, 2e-3], 10.0) == pytest.approx(1.49999e-3, rel=1e-4)
    assert B.shifted_geometric_mean([1.0, 1.0, 1.0], 1.0) == pytest.approx(1.0)
    res = [
        B.Result("i1", "a", "high_accuracy", True, 0.001, 0.0, 1e-12, 0.0, 0.0, True),
        B.Result("i1", "b", "high_accuracy", False, 0.5, np.inf, np.inf, np.inf, np.inf, False),
    ]
    rows = B.summarise(res, "high_accuracy")
    assert rows["a"]["success"] == 100 and rows["b"]["success"] == 0
    assert rows["a"]["shm_ratio"] == 1.0 and rows["b"]["shm_ratio"] > 1000


def test_committed_instances_load_and_are_certified():
    insts = Q.load_all(COMMITTED)
    assert len(insts) >= 30
    assert {i.dim for i in insts} >= {2, 3, 6} and {i.n_nodes for i in insts} >= {100, 1000}
    kinds = {i.kinds for i in insts}
    assert {"pins+box", "pins+oblique", "ball", "tube"} <= kinds
    for inst in insts:
        assert certify(inst.constraints, inst.band, inst.v, inst.c, inst.reference).ok, inst.name


@pytest.mark.parametrize(
    "variant, cls", [("elmap_msteps", "ElmapMsteps"), ("elmap_msteps_sparse", "ElmapMstepsSparse")]
)
def test_qpbenchmark_test_sets_load(variant, cls):
    """With the optional qpbenchmark installed, both test sets iterate the recorded QP instances."""
    pytest.importorskip("qpbenchmark")
    path = ROOT / "benchmarks" / "qpbenchmark" / f"{variant}.py"
    spec = importlib.util.spec_from_file_location(variant, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    ts = getattr(mod, cls)()
    problems = list(ts)
    expected = [
        i for i in Q.load_all(COMMITTED) if i.is_qp and (variant.endswith("sparse") or i.n_nodes * i.dim <= 1000)
    ]
    assert sorted(p.name for p in problems) == sorted(i.name for i in expected)
