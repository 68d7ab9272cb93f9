"""Accelerated EM (issue 14): safeguards, fixed points, the energy stopping rule, and that the
published iteration is untouched with accelerate=False."""

import numpy as np
import pytest

import elmap_cvx as em
from elmap_cvx.core import acceleration
from elmap_cvx.core.estep import nearest_nodes
from elmap_cvx.paper.solver_comparison import lasa_task

from conftest import wavy_curve

SETTINGS = dict(n_nodes=100, lam=0.01, mu=0.001, init="distance", weights="curvature")
METHODS = [
    dict(method="overrelax"),
    dict(method="anderson"),
    dict(method="anderson", window=2),
    dict(method="overrelax", growth=1.5, max_step=4.0),
    dict(method="squarem"),
    dict(method="squarem", max_step=2.0),
]


def _scale(X):
    return float(np.ptp(np.asarray(X), axis=0).max())


def _cases():
    """(name, fit keyword arguments): one and seven LASA demonstrations, a hard-constrained task, 3-D."""
    task = lasa_task("Angle")
    yield "single", dict(demos=task.demo, **SETTINGS)
    yield "seven", dict(demos=[d.positions for d in em.datasets.lasa("Sshape")], **SETTINGS)
    yield "hard", dict(demos=task.demo, constraints=task.hard, solver="active-set", **SETTINGS)
    t2 = lasa_task("Line")
    yield "hard-line", dict(demos=t2.demo, constraints=t2.hard, solver="active-set", **SETTINGS)
    X = em.datasets.lasa("Sshape")[0].positions
    cut = float(X[:, 0].max() - 0.2 * np.ptp(X[:, 0]))
    yield (
        "halfspace",
        dict(
            demos=X,
            constraints=[em.HalfSpace(normal=[1.0, 0.0], offset=cut), em.ViaPoint(X[len(X) // 2], phase=0.5)],
            **SETTINGS,
        ),
    )
    yield "3d", dict(demos=wavy_curve(600, 3, seed=4), n_nodes=40, lam=0.05, mu=0.01, init="naive")


CASES = list(_cases())


def _recording(kwargs, **extra):
    """Fit with a callback that keeps the map before every M-step (the accepted iterates)."""
    iterates = []
    rep = em.fit(
        **kwargs, **extra, callback=lambda it, v, c, y_prev, y_new: iterates.append((y_prev.copy(), y_new.copy()))
    )
    return rep, iterates


@pytest.mark.parametrize("opts", METHODS, ids=lambda o: "-".join(f"{k}={v}" for k, v in o.items()))
@pytest.mark.parametrize("name, kwargs", CASES, ids=[c[0] for c in CASES])
def test_accelerated_fit_is_monotone_feasible_and_a_plain_fixed_point(name, kwargs, opts):
    rep, iterates = _recording(kwargs, accelerate=True, acceleration_options=opts)
    E = rep.energies
    assert len(E) == rep.iterations + 1 == len(iterates) + 1
    assert np.all(np.isfinite(E))
    # the energy of accepted iterates never increases
    assert np.all(np.diff(E) <= 1e-13 * abs(E[0])), np.diff(E).max()
    # hard constraints hold at every accepted iterate and every M-step answer
    hard = rep.hard_constraints
    tol = 1e-9 * _scale(rep.data)
    for y_prev, y_new in iterates:
        assert hard.violation(y_prev) <= tol and hard.violation(y_new) <= tol
    assert rep.max_constraint_violation <= tol
    # the published rule ended it: the result is a fixed point of plain EM
    assert rep.converged and rep.stop_reason == "assignment"
    assignment, _ = nearest_nodes(rep.data)(rep.nodes)
    np.testing.assert_array_equal(assignment, rep.assignment)
    again = em.fit(**{**kwargs, "init": rep.nodes}, max_iter=1)  # one plain E-step and M-step
    assert again.iterations == 1 and again.stop_reason == "assignment"
    np.testing.assert_array_equal(again.assignment, rep.assignment)
    assert np.abs(again.nodes - rep.nodes).max() <= 1e-9 * _scale(rep.data)
    assert rep.acceleration["proposed"] >= 1
    s = rep.acceleration
    assert s["accepted"] + s["rejected"] + s["infeasible"] == s["proposed"]


@pytest.mark.parametrize("name, kwargs", CASES, ids=[c[0] for c in CASES])
def test_accelerate_false_is_the_published_iteration_bit_for_bit(name, kwargs):
    ref = em.fit(**kwargs)
    off = em.fit(**kwargs, accelerate=False)
    assert off.iterations == ref.iterations and off.stop_reason == ref.stop_reason
    np.testing.assert_array_equal(off.nodes, ref.nodes)
    np.testing.assert_array_equal(off.energies, ref.energies)
    assert off.acceleration == {} and ref.acceleration == {}


@pytest.mark.parametrize("name, kwargs", CASES, ids=[c[0] for c in CASES])
def test_rejected_candidates_fall_back_to_the_plain_step(name, kwargs, monkeypatch):
    """A candidate far worse than the plain step is never accepted: the iteration is then plain EM."""

    def bad(self):
        x = self.xs[-1] if hasattr(self, "xs") else self.x
        return x + 1e3 * np.sin(np.arange(x.size))

    monkeypatch.setattr(acceleration.AndersonMixer, "propose", bad)
    monkeypatch.setattr(acceleration.OverRelaxation, "propose", bad)
    plain = em.fit(**kwargs)
    for method in ("overrelax", "anderson"):
        # (start="init": the plain fit's start; the pin-aware one is tested below)
        rep = em.fit(**kwargs, accelerate=True, acceleration_options=dict(method=method, start="init"))
        assert rep.acceleration["accepted"] == 0
        assert rep.iterations == plain.iterations and rep.stop_reason == plain.stop_reason
        np.testing.assert_array_equal(rep.nodes, plain.nodes)
        np.testing.assert_array_equal(rep.energies, plain.energies)


@pytest.mark.parametrize("name, kwargs", CASES, ids=[c[0] for c in CASES])
def test_rejected_squarem_candidates_leave_plain_em(name, kwargs, monkeypatch):
    """SQUAREM with every candidate far worse than the plain steps is plain EM, bit for bit (its E-step
    calls on the candidates change the E-step's bounds, never its exact answer)."""

    def bad(Y0, Y1, Y2, max_step):
        return Y2 + 1e3 * np.sin(np.arange(Y2.size)).reshape(Y2.shape), -2.0

    monkeypatch.setattr(acceleration, "squarem_step", bad)
    plain = em.fit(**kwargs)
    rep = em.fit(**kwargs, accelerate=True, acceleration_options=dict(method="squarem", start="init"))
    assert rep.acceleration["accepted"] == 0 and rep.acceleration["proposed"] >= 1
    assert rep.iterations == plain.iterations and rep.stop_reason == plain.stop_reason
    np.testing.assert_array_equal(rep.nodes, plain.nodes)
    np.testing.assert_array_equal(rep.energies, plain.energies)
    # with the default start (pin-aware where there are hard via-points): plain EM from that start
    rep = em.fit(**kwargs, accelerate=True)
    plain = em.fit(**{**kwargs, "init": rep.initial_nodes})
    assert rep.acceleration["accepted"] == 0
    assert rep.iterations == plain.iterations and rep.stop_reason == plain.stop_reason
    np.testing.assert_array_equal(rep.nodes, plain.nodes)
    np.testing.assert_array_equal(rep.energies, plain.energies)


def test_squarem_step_solves_a_linear_contraction_in_one_step():
    """F(x) = x* + rho (x - x*): S3's alpha = -1/(1 - rho) lands on x* from any x0; a cap on |alpha|
    gives the capped step; alpha = -1 is the second plain step."""
    rng = np.random.default_rng(3)
    x_star, x0 = rng.standard_normal((20, 2)), rng.standard_normal((20, 2))
    for rho in (0.5, 0.9, 0.97):
        x1 = x_star + rho * (x0 - x_star)
        x2 = x_star + rho * (x1 - x_star)
        cand, alpha = acceleration.squarem_step(x0, x1, x2, max_step=1e6)
        assert alpha == pytest.approx(-1.0 / (1.0 - rho))
        np.testing.assert_allclose(cand, x_star, atol=1e-9)
        capped, a = acceleration.squarem_step(x0, x1, x2, max_step=3.0)
        r, v = x1 - x0, x2 - 2 * x1 + x0
        assert a == (-3.0 if 1.0 / (1.0 - rho) > 3.0 else pytest.approx(-1.0 / (1.0 - rho)))
        np.testing.assert_allclose(capped, x0 - 2 * a * r + a * a * v)
    # a step that grows (rho > 1 or oscillation) clips to alpha = -1: the second plain step
    x1 = x0 + 1.0
    x2 = x1 + 10.0
    cand, a = acceleration.squarem_step(x0, x1, x2, max_step=16.0)
    assert a == -1.0
    np.testing.assert_allclose(cand, x2)


@pytest.mark.parametrize("method", ["overrelax", "squarem"])
def test_projection_keeps_extrapolated_maps_in_the_box(method):
    """Extrapolated steps leave a tight box unless projected: every accepted iterate is inside."""
    X = em.datasets.lasa("Sshape")[0].positions
    lo, hi = X.min(axis=0), X.max(axis=0)
    box = em.Box(lo + 0.2 * (hi - lo), hi - 0.1 * (hi - lo))
    rep, iterates = _recording(
        dict(demos=X, constraints=[box], solver="active-set", **SETTINGS),
        accelerate=True,
        acceleration_options=dict(method=method, max_step=16.0),
    )
    assert rep.acceleration["accepted"] >= 1
    for y_prev, _ in iterates:
        assert rep.hard_constraints.violation(y_prev) <= 1e-12 * _scale(X)


@pytest.mark.parametrize("max_iter", [1, 2, 3, 4, 7])
def test_squarem_counts_m_steps_and_respects_max_iter(max_iter):
    """Two M-steps per SQUAREM cycle: max_iter is kept whatever its parity, energies has one entry per
    M-step (plus the start) and never rises, and the counts add up."""
    kwargs = dict(demos=[d.positions for d in em.datasets.lasa("Sshape")], **SETTINGS)
    rep, iterates = _recording(kwargs, accelerate=True, acceleration_options=dict(method="squarem"), max_iter=max_iter)
    assert rep.iterations == len(iterates) == len(rep.energies) - 1 <= max_iter
    assert rep.stop_reason in ("assignment", "max_iter")
    assert rep.stop_reason == "assignment" or rep.iterations == max_iter
    assert np.all(np.diff(rep.energies) <= 1e-13 * abs(rep.energies[0]))
    a = rep.acceleration
    assert a["proposed"] == a["accepted"] + a["rejected"] + a["infeasible"]
    full = em.fit(**kwargs)
    assert rep.energies[-1] <= full.energies[0]


@pytest.mark.parametrize("stop", ["movement", "energy"])
def test_squarem_with_the_later_stopping_rules(stop):
    X = np.vstack([wavy_curve(400, 2, seed=s) for s in range(4)])
    X = X[np.random.default_rng(0).permutation(len(X))]
    rep = em.fit(
        X,
        n_nodes=60,
        init="naive",
        weights="uniform",
        stop=stop,
        tol=3e-2,  # [data units]; the cloud spans 10 x 6
        energy_tol=1e-3,
        energy_window=3,
        accelerate=True,
        acceleration_options=dict(method="squarem"),
        max_iter=400,
    )
    assert rep.stop_reason == stop  # before the published rule
    assert rep.converged
    assert np.all(np.diff(rep.energies) <= 1e-13 * abs(rep.energies[0]))


def test_energy_stopping_rule():
    X = np.vstack([wavy_curve(400, 2, seed=s) for s in range(4)])
    X = X[np.random.default_rng(0).permutation(len(X))]  # an unordered cloud: EM crawls
    full = em.fit(X, n_nodes=60, init="naive", weights="uniform")
    for accelerate in (False, True):
        rep = em.fit(
            X,
            n_nodes=60,
            init="naive",
            weights="uniform",
            stop="energy",
            energy_tol=1e-3,
            energy_window=5,
            accelerate=accelerate,
        )
        E = rep.energies
        if rep.stop_reason == "energy":
            assert rep.converged
            assert E[-6] - E[-1] <= 1e-3 * E[-1]
            # it did not hold one iteration earlier
            assert len(E) < 7 or E[-7] - E[-2] > 1e-3 * E[-2]
        else:
            assert rep.stop_reason == "assignment"
        if not accelerate:
            assert rep.iterations <= full.iterations
            np.testing.assert_array_equal(E, full.energies[: len(E)])  # the same iteration, stopped early
    assert acceleration.energy_stalled([3.0, 2.0, 2.0, 2.0], 0.0, 2)
    assert not acceleration.energy_stalled([3.0, 2.0, 2.0, 1.9], 0.01, 2)
    assert not acceleration.energy_stalled([2.0, 2.0], 0.1, 2)


def test_assigned_energy_matches_the_energy_of_an_assignment():
    X = wavy_curve(300, 3, seed=1) + 1e3  # far from the origin: cancellation
    rep = em.fit(X, n_nodes=20, init="naive", max_iter=2)
    G, w, b = rep.data, rep.weights, float(rep.weights.sum())
    Y = rep.nodes + 0.01
    a = rep.assignment
    from elmap_cvx.core.model import cluster_sums

    V, C = cluster_sums(G, w, a, Y.shape[0])
    origin = (w @ G) / b
    const = float(np.dot(w, np.sum((G - origin) ** 2, axis=1)))
    got = acceleration.assigned_energy(Y, V, C, const, origin, b, rep.elastic_map.internal_energy)
    direct = float(np.dot(w, np.sum((G - Y[a]) ** 2, axis=1)) / b) + rep.elastic_map.internal_energy(Y)
    assert got == pytest.approx(direct, rel=1e-10)


@pytest.mark.parametrize(
    "bad",
    [
        dict(method="lbfgs"),
        dict(window=0),
        dict(growth=1.0),
        dict(max_step=1.5),
        dict(regularisation=-1.0),
        dict(unknown=1),
    ],
)
def test_bad_options_are_errors(bad):
    X = wavy_curve(200, 2)
    with pytest.raises(ValueError):
        em.fit(X, n_nodes=10, accelerate=True, acceleration_options=bad)


@pytest.mark.parametrize(
    "bad", [dict(accelerate="yes"), dict(energy_tol=-1.0), dict(energy_window=0), dict(stop="energies")]
)
def test_bad_arguments_are_errors(bad):
    with pytest.raises(ValueError):
        em.fit(wavy_curve(200, 2), n_nodes=10, **bad)


def test_movement_rule_without_a_movement_and_over_relaxation_before_push_are_named_errors():
    from elmap_cvx.core.acceleration import OverRelaxation, later_stop

    with pytest.raises(ValueError, match="stop='movement' needs"):
        later_stop("movement", None, 1e-9, [1.0, 0.5], 1e-9, 10, np.zeros(3, dtype=np.intp), set())
    assert later_stop("movement", 0.0, 1e-9, [1.0, 0.5], 1e-9, 10, np.zeros(3, dtype=np.intp), set()) == "movement"
    with pytest.raises(RuntimeError, match="before push"):
        OverRelaxation().propose()
