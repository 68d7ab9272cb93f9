"""Tests written for the surviving mutants of elmap_cvx.core.em (issue 18, tests/MUTANTS.md): the
documented defaults of ``fit`` (a scripted E-step reaches max_iter and the energy rule), the exact
messages of its argument checks, the timings (a clock that ticks once per reading), the callback against
brute-force cluster shares, the loop's cycle rule, what a Reproduction and a KeepOutError carry, and the
accelerated fits' independence of the data's origin and scale."""

import re

import numpy as np
import pytest

import elmap_cvx as em


def _curve(n=150):
    t = np.linspace(0.0, 1.0, n)
    return np.column_stack([t, np.sin(3.0 * t)])


DOCUMENTED = dict(
    n_nodes=100,
    lam=0.01,
    mu=0.001,
    init="distance",
    weights="curvature",
    solver="auto",
    bending="eq3",
    stop="assignment",
    tol=1e-9,
    max_iter=1000,
    accelerate=False,
    assignment="nearest",
)


@pytest.mark.parametrize("stop", ["assignment", "energy"])
def test_fit_defaults_are_the_documented_values(stop):
    """``fit(X)`` is ``fit(X, **the documented defaults)``: the same nodes, iterations and stop reason."""
    X = _curve()
    extra = dict(energy_tol=1e-9, energy_window=10) if stop == "energy" else {}
    a = em.fit(X, stop=stop)
    b = em.fit(X, **{**DOCUMENTED, "stop": stop, **extra})
    np.testing.assert_array_equal(a.nodes, b.nodes)
    assert (a.iterations, a.stop_reason, a.solver) == (b.iterations, b.stop_reason, b.solver)
    assert a.n_nodes == 100


def test_repr_shows_the_data_size_and_the_last_energy():
    X = _curve(60)
    rep = em.fit(X, n_nodes=12, lam=0.05, mu=0.01)
    assert len(rep.energies) >= 3 and len(set(np.round(rep.energies, 12))) >= 2
    text = repr(rep)
    assert "data=60," in text and "dim=2," in text and "n_nodes=12," in text
    assert f"energy={rep.energies[-1]:.6g}," in text


def test_unordered_rows_warn_at_the_caller_naming_the_demonstration():
    """Shuffled rows: one UserWarning naming the demonstration, the cause and the remedy, attributed
    to the caller of ``fit`` (checked outside mutmut only: its trampoline adds a frame)."""
    X = _curve(150)
    shuffled = X[np.random.default_rng(0).permutation(len(X))]
    with pytest.warns(UserWarning) as record:
        em.fit([X, shuffled], n_nodes=10, max_iter=3)
    unordered = [w for w in record if "unordered" in str(w.message)]
    assert len(unordered) == 1
    w = unordered[0]
    if "mutmut" not in w.filename:
        assert w.filename == __file__
    expected = (
        "demonstration 1: consecutive samples are far apart compared with the data's extent: "
        "the rows look unordered (a point cloud, not a time series); the initialisation walks "
        'them in row order, so EM starts from a tangle: use init="cloud"'
    )
    assert re.fullmatch(re.escape(expected), str(w.message))


# --- argument checks: the exact messages (a name inside "XX...XX" still matches a bare search) ------------

M_CURVE = 150


def _ko():
    return em.KeepOut(em.Sphere([0.5, 0.5], 0.1))


@pytest.mark.parametrize(
    "kwargs, expected",
    [
        ({"n_nodes": 1}, "n_nodes must be at least 2, got 1"),
        ({"n_nodes": M_CURVE + 1}, f"n_nodes={M_CURVE + 1} exceeds the number of data points M={M_CURVE}"),
        ({"n_nodes": "ten"}, "n_nodes must be an integer, got 'ten'"),
        ({"max_iter": 0}, "max_iter must be at least 1, got 0"),
        ({"tol": "0.1"}, "tol must be a non-negative number, got '0.1'"),
        ({"tol": -1.0}, "tol must be a non-negative number, got -1.0"),
        ({"energy_tol": "0.1"}, "energy_tol must be a non-negative number, got '0.1'"),
        ({"energy_tol": -1.0}, "energy_tol must be a non-negative number, got -1.0"),
        ({"energy_window": 0}, "energy_window must be at least 1, got 0"),
        ({"accelerate": 1}, "accelerate must be True or False, got 1"),
        ({"stop": "never"}, "stop must be one of ('assignment', 'movement', 'energy'), got 'never'"),
        (
            {"assignment": "sorted"},
            "assignment must be one of ('nearest', 'monotone', 'monotone-onto', 'monotone-shared'), got 'sorted'",
        ),
        ({"assignment": "monotone", "accelerate": True}, "assignment='monotone' does not combine with accelerate=True"),
        ({"constraints": [_ko()], "accelerate": True}, "KeepOut constraints do not combine with accelerate=True"),
    ],
)
def test_argument_errors_have_their_exact_messages(kwargs, expected):
    with pytest.raises(ValueError) as info:
        em.fit(_curve(M_CURVE), **kwargs)
    assert str(info.value) == expected


@pytest.mark.parametrize(
    "kwargs, prefix",
    [
        ({"init": "random"}, "init: unknown initialisation method 'random'"),
        ({"weights": "speed"}, "weights: unknown weighting 'speed'"),
        ({"solver_options": {"bogus": 1}}, None),
    ],
)
def test_errors_passed_on_name_fits_argument(kwargs, prefix):
    """The initialisation's and the weighting's "method: " prefix becomes fit's argument name; the
    solver options reach the backend (which refuses an unknown one)."""
    with pytest.raises(ValueError) as info:
        em.fit(_curve(M_CURVE), **kwargs)
    if prefix is None:
        assert "bogus" in str(info.value)
    else:
        assert str(info.value).startswith(prefix)  # not "init: method: unknown ..."


def test_boundary_values_are_accepted():
    """The least values the checks accept: N = 2 and N = M, energy_tol = 0, energy_window = 1, tol = 0."""
    X = _curve(40)
    assert em.fit(X, n_nodes=2).n_nodes == 2
    assert em.fit(X, n_nodes=40, max_iter=3).n_nodes == 40
    rep = em.fit(X, n_nodes=8, stop="energy", energy_tol=0.0, energy_window=1)
    assert rep.converged and len(rep.energies) == rep.iterations + 1
    rep = em.fit(X, n_nodes=8, stop="movement", tol=0.0)
    assert rep.converged


def test_n_nodes_none_takes_the_size_of_the_initial_map():
    X = _curve(80)
    Y0 = X[::8].copy()
    assert em.fit(X, n_nodes=None, init=Y0).n_nodes == len(Y0)
    # "douglas-peucker" with a tolerance: as many nodes as the tolerance rule keeps (init_options reach it)
    from elmap_cvx.core.initialisation import initial_nodes

    expected = len(initial_nodes("douglas-peucker", X, None, epsilon=0.02))
    assert 2 < expected < 80
    rep = em.fit(X, n_nodes=None, init="douglas-peucker", init_options={"epsilon": 0.02})
    assert rep.n_nodes == expected
    a = em.fit(X, n_nodes=10, init="cloud", init_options={"seed": 1, "coarse": 4})
    b = em.fit(X, n_nodes=10, init="cloud", init_options={"seed": 1})
    c = em.fit(X, n_nodes=10, init="cloud", init_options={"seed": 1, "coarse": 4})
    np.testing.assert_array_equal(a.initial_nodes, c.initial_nodes)
    assert not np.array_equal(a.initial_nodes, b.initial_nodes)


@pytest.mark.parametrize("init", ["douglas_peucker", "Distance_Interpolated"])
def test_the_unordered_warning_reads_init_names_as_the_initialisation_does(init):
    X = _curve(150)
    shuffled = X[np.random.default_rng(0).permutation(len(X))]
    with pytest.warns(UserWarning, match="look unordered"):
        em.fit(shuffled, n_nodes=10, init=init, max_iter=2)


def test_bending_printed_is_a_quarter_of_mu():
    """bending="printed" (the authors' code) equals eq. (3) with mu / 4."""
    X = _curve(120)
    a = em.fit(X, n_nodes=15, mu=0.08, bending="printed")
    b = em.fit(X, n_nodes=15, mu=0.02)
    c = em.fit(X, n_nodes=15, mu=0.08)
    np.testing.assert_allclose(a.nodes, b.nodes, rtol=0, atol=1e-12)
    assert np.abs(a.nodes - c.nodes).max() > 1e-6


# --- the timings, with a clock that ticks once per reading --------------------------------------------------


class _Ticks:
    """Stands in for em.py's ``time`` module: perf_counter() returns 1000, 1001, 1002, ..."""

    def __init__(self):
        self.now = 999.0

    def perf_counter(self):
        self.now += 1.0
        return self.now


@pytest.mark.parametrize("accelerate, method", [(False, None), (True, "squarem"), (True, "overrelax")])
def test_timings_add_up_every_e_and_m_step(monkeypatch, accelerate, method):
    """Each timed E- and M-step reads the clock twice (one tick each): e_step counts the E-steps (the
    first one, then one per plain step or candidate), m_step the M-steps; setup is one tick and total the
    readings after the start."""
    from elmap_cvx.core import em as em_module

    monkeypatch.setattr(em_module, "time", _Ticks())
    X = np.vstack([_curve(200), _curve(200)[::-1] + [0.0, 0.05]])
    opts = {"method": method} if method else None
    rep = em.fit(X, n_nodes=25, weights="uniform", accelerate=accelerate, acceleration_options=opts)
    assert rep.iterations >= 3
    n_e = 1 + (rep.acceleration["e_steps"] if accelerate else rep.iterations)
    if accelerate:
        assert rep.acceleration["e_steps"] >= rep.iterations // 2
    assert set(rep.timings) == {"setup", "solver_setup", "e_step", "m_step", "total"}
    assert rep.timings["setup"] == 1.0
    assert rep.timings["e_step"] == n_e
    assert rep.timings["m_step"] == rep.iterations
    assert rep.timings["total"] == 1 + 2 * n_e + 2 * rep.iterations + 1
    assert 0.0 <= rep.timings["solver_setup"] < 60.0  # the backend's own clock


# --- the callback: every M-step, numbered, with the cluster shares of the previous map ----------------------


def _brute_cluster_shares(G, w, Y):
    """v_i = sum of w_j over the points nearest to node i, c_i = sum of w_j g_j, both over sum(w)."""
    lab = np.argmin(((G[:, None, :] - Y[None, :, :]) ** 2).sum(axis=2), axis=1)
    v = np.array([w[lab == i].sum() for i in range(len(Y))]) / w.sum()
    c = np.array([(w[lab == i, None] * G[lab == i]).sum(axis=0) for i in range(len(Y))]) / w.sum()
    return v, c


@pytest.mark.parametrize("accelerate, method", [(False, None), (True, "squarem"), (True, "anderson")])
def test_callback_sees_every_m_step_with_its_cluster_shares(accelerate, method):
    X = np.vstack([_curve(120), _curve(120)[::-1] + [0.0, 0.05]])
    calls = []
    opts = {"method": method} if method else None
    rep = em.fit(
        X,
        n_nodes=15,
        lam=0.05,
        mu=0.01,
        accelerate=accelerate,
        acceleration_options=opts,
        callback=lambda *a: calls.append([np.array(x, copy=True) for x in a]),
    )
    assert rep.iterations >= 3
    assert [int(c[0]) for c in calls] == list(range(1, rep.iterations + 1))
    G, w = rep.data, rep.weights
    for it, v, c, y_prev, y_new in calls:
        v_ref, c_ref = _brute_cluster_shares(G, w, y_prev)
        np.testing.assert_allclose(v, v_ref, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(c, c_ref, rtol=1e-12, atol=1e-15)
    if not accelerate:
        np.testing.assert_array_equal(calls[-1][4], rep.nodes)
        for (_, _, _, _, y_new), (_, _, _, y_prev, _) in zip(calls, calls[1:]):
            np.testing.assert_array_equal(y_new, y_prev)


# --- the loop's rules with a scripted E-step ----------------------------------------------------------------


class _Scripted:
    """The exact nearest-node E-step, except that the points ``free`` (weight 0: they move no node and add
    no energy) get the node indices ``script(k)`` on the k-th call."""

    def __init__(self, G, free, script):
        self.G, self.free, self.script, self.k = G, free, script, 0

    def __call__(self, Y):
        d2 = ((self.G[:, None, :] - Y[None, :, :]) ** 2).sum(axis=2)
        lab = np.argmin(d2, axis=1)
        lab[self.free] = self.script(self.k)
        self.k += 1
        return lab, np.sqrt(d2[np.arange(len(lab)), lab])


def _scripted_fit(monkeypatch, script, n_free=12, **kwargs):
    from elmap_cvx.core import em as em_module

    X = _curve(60)
    free = np.arange(0, 60, 5)[:n_free]
    w = np.ones(60)
    w[free] = 0.0
    monkeypatch.setattr(em_module, "nearest_nodes", lambda G: _Scripted(G, free, script))
    return em.fit(X, n_nodes=6, weights=w, **kwargs)


def _bits(k, n=12):
    """A different assignment of n free points to nodes 0/1 for every k < 2**n."""
    return (k >> np.arange(n)) & 1


def test_max_iter_default_is_1000(monkeypatch):
    """An E-step whose assignment never repeats: EM runs the documented max_iter = 1000 M-steps."""
    rep = _scripted_fit(monkeypatch, _bits)
    assert (rep.iterations, rep.stop_reason, rep.converged) == (1000, "max_iter", False)
    assert len(rep.energies) == 1001


def test_a_repeated_assignment_is_a_cycle(monkeypatch):
    """Once the weighted points have settled (energy constant from the k0-th E-step on), the free points
    get assignments A, B, C, B: the return to B (seen before, not the last) ends the fit as "cycle" at
    that E-step's M-step; fresh assignments would run on to max_iter."""
    full = _scripted_fit(monkeypatch, _bits, max_iter=30)
    k0 = int(np.flatnonzero(full.energies != full.energies[-1]).max()) + 1
    assert 1 <= k0 <= 15
    script = {k0: 1, k0 + 1: 2, k0 + 2: 3, k0 + 3: 2}
    rep = _scripted_fit(monkeypatch, lambda k: _bits(script.get(k, 100 + k)), max_iter=30)
    assert (rep.iterations, rep.stop_reason, rep.converged) == (k0 + 3, "cycle", False)


def _energy_rule_stop(E, tol=1e-9, window=10):
    """The first t with E[t - window] - E[t] <= tol |E[t]| (brute force of the documented rule)."""
    for t in range(window, len(E)):
        if E[t - window] - E[t] <= tol * abs(E[t]):
            return t
    return None


def test_energy_rule_defaults_are_1e_9_over_10_iterations(monkeypatch):
    """Weighted points settle after a few M-steps (energy then constant to the bit) while the free points'
    assignment keeps changing: stop="energy" with its defaults ends where the documented rule first
    holds, which is after 11 or more M-steps (so window 11 or tolerance 1 would end elsewhere)."""
    full = _scripted_fit(monkeypatch, _bits, max_iter=40)
    t_star = _energy_rule_stop(full.energies)
    assert t_star is not None and t_star >= 11
    assert _energy_rule_stop(full.energies, window=11) != t_star
    assert _energy_rule_stop(full.energies, tol=1.000000001) != t_star
    rep = _scripted_fit(monkeypatch, _bits, stop="energy")
    assert (rep.iterations, rep.stop_reason) == (t_star, "energy")
    np.testing.assert_array_equal(rep.energies, full.energies[: t_star + 1])


def test_movement_rule_default_tol_is_1e_9():
    """stop="movement" with its default tol ends where no node moved more than 1e-9 (brute force on the
    recorded M-steps), not at 1 + 1e-9."""
    X = np.vstack([_curve(200), _curve(200)[::-1] + [0.0, 0.05]])
    moves = []
    rep = em.fit(X, n_nodes=25, stop="movement", callback=lambda i, v, c, a, b: moves.append(np.abs(b - a).max()))
    ref = em.fit(X, n_nodes=25, stop="movement", tol=1e-9)
    assert (rep.iterations, rep.stop_reason) == (ref.iterations, ref.stop_reason)
    assert rep.iterations >= 3 and max(moves) < 1.0  # a tolerance of 1 would stop after the first M-step


# --- what the Reproduction carries --------------------------------------------------------------------------


def test_reproduction_reports_the_solver_constraints_and_m_steps():
    X = _curve(100)
    soft = em.ViaPoint(X[0] + [0.0, 0.02], node=0, soft=True)
    box = em.Box([-1.0, -2.0], [2.0, 0.9])
    rep = em.fit(X, n_nodes=12, constraints=[soft, box])
    assert rep.solver == "active-set"  # the cheapest backend that takes a box
    assert rep.constraints == (soft, box)
    assert len(rep.multipliers) == 2
    assert isinstance(rep.m_steps, list) and len(rep.m_steps) == rep.iterations
    assert rep.solver_switches == [] and rep.keep_out == {}
    assert rep.max_constraint_violation <= 1e-9
    plain = em.fit(X, n_nodes=12)
    assert plain.solver == "closed-form" and plain.constraints == () and plain.multipliers == ()


def test_keep_out_report_is_of_the_final_map():
    from elmap_cvx.core.keepout import clearances

    X = _curve(100)
    keep = em.KeepOut(em.Sphere([0.5, 1.05], 0.12))
    rep = em.fit(X, n_nodes=20, constraints=[keep])
    node, seg = clearances(rep.nodes, [keep])
    assert rep.keep_out["node_clearance"] == pytest.approx(node.min(), rel=0, abs=0)
    assert rep.keep_out["segment_clearance"] == pytest.approx(seg.min(), rel=0, abs=0)
    assert node.min() >= -1e-9 and seg.min() >= -1e-9


def test_repr_of_a_result_without_energies_says_nan():
    import dataclasses

    rep = em.fit(_curve(60), n_nodes=10)
    text = repr(dataclasses.replace(rep, energies=np.zeros(0)))
    assert ", energy=nan," in text


def test_an_initial_map_that_cannot_be_made_feasible_has_no_energy():
    """With a custom CVXPY constraint the initial map cannot be checked: energies[0] is NaN, the later
    energies are finite."""
    X = _curve(60)
    con = em.CvxpyConstraint(lambda Y: [Y[:, 1] <= 5.0], name="low")
    rep = em.fit(X, n_nodes=8, constraints=[con], solver="cvxpy:CLARABEL", max_iter=3)
    assert np.isnan(rep.energies[0]) and np.isfinite(rep.energies[1:]).all()
    plain = em.fit(X, n_nodes=8, constraints=[em.Box([-5, -5], [5, 5])], max_iter=3)
    assert np.isfinite(plain.energies).all()


def test_cluster_sums_without_numba_give_the_same_fit(monkeypatch):
    """The NumPy cluster sums (no Numba: they read the reused G * w) give the compiled path's fit."""
    from elmap_cvx.core import model

    X = np.vstack([_curve(150), _curve(150)[::-1] + [0.0, 0.05]])
    refs = [em.fit(X, n_nodes=20, accelerate=accelerate) for accelerate in (False, True)]
    monkeypatch.setattr(model, "_compiled", lambda: None)
    for accelerate, ref in zip((False, True), refs):
        rep = em.fit(X, n_nodes=20, accelerate=accelerate)
        assert rep.iterations == ref.iterations >= 3
        np.testing.assert_allclose(rep.nodes, ref.nodes, rtol=0, atol=1e-12)


def test_keep_out_max_iter_error_carries_the_last_iterate_and_its_energy():
    """KeepOutError at max_iter: the whole message, the last iterate, its M-step count and its energy
    (recomputed by brute force: nearest-node distances and the map's internal energy)."""
    from elmap_cvx.core.keepout import KeepOutError
    from elmap_cvx.core.model import ElasticMap
    from elmap_cvx.core.weights import data_weights

    from conftest import wavy_curve

    X = wavy_curve(300, 2, seed=5)
    keep = em.KeepOut(em.Sphere([5.0, 0.4], 1.2), margin=0.1)
    with pytest.raises(KeepOutError) as info:
        em.fit(X, n_nodes=60, constraints=[keep], max_iter=2)
    err = info.value
    assert str(err) == (
        "keep-out: EM did not settle within max_iter=2 M-steps (the map still slides along a region); "
        ".nodes holds the last feasible iterate"
    )
    assert err.iteration == 2
    Y = err.nodes
    w = data_weights("curvature", [X])
    d2 = ((X[:, None, :] - Y[None, :, :]) ** 2).sum(axis=2).min(axis=1)
    energy = float(w @ d2 / w.sum()) + ElasticMap.create(60, 0.01, 0.001, "eq3").internal_energy(Y)
    assert err.energy == pytest.approx(energy, rel=1e-12)
    one = pytest.raises(KeepOutError, em.fit, X, n_nodes=60, constraints=[keep], max_iter=1).value
    assert abs(one.energy - err.energy) > 1e-9 * err.energy  # the first M-step's energy is another one


def _skewed_cloud():
    """Two noisy passes along a curve with a long one-sided tail (skewed in both coordinates)."""
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, 300)
    X = np.column_stack([t, 0.3 * np.sin(4.0 * t)])
    X = np.vstack([X, X[::-1] + 0.03]) + 0.01 * rng.standard_normal((600, 2))
    X[:30] += [-0.6, -0.4] * rng.random((30, 1))
    return X


@pytest.mark.parametrize("method", ["squarem", "overrelax"])
def test_accelerated_fits_do_not_depend_on_the_data_origin_or_scale(method):
    """Translating or scaling the data (and the stiffness with the scale: U scales with s^2) moves the
    accelerated fit with it: the same M-steps and the same candidates accepted and rejected. (The
    acceptance bound E(Y | a) is evaluated about the data's weighted mean: a wrong offset or a wrong
    constant in it accepts or rejects other candidates.)"""
    X = _skewed_cloud()
    opts = {"method": method}
    kw = dict(n_nodes=30, weights="uniform", accelerate=True, acceleration_options=opts)
    ref = em.fit(X, **kw)
    assert ref.acceleration["accepted"] >= 1 and ref.iterations >= 6
    for shift, scale in [((1e4, -3e4), 1.0), ((0.0, 0.0), 1e3), ((0.0, 0.0), 1e-3)]:
        rep = em.fit(scale * X + shift, **kw)
        assert rep.iterations == ref.iterations
        assert rep.acceleration == ref.acceleration
        np.testing.assert_allclose(rep.nodes, scale * ref.nodes + shift, rtol=0, atol=1e-7 * scale * 3e4)


@pytest.mark.parametrize("seed, n_nodes", [(0, 60), (4, 40)])
def test_keep_out_fits_end_settled_not_on_the_first_repeated_assignment(seed, n_nodes):
    """With keep-outs an unchanged assignment ends EM only once the last M-step moved no node more than
    SETTLE L (L the data frame's length), and a repeated assignment is no "cycle" (the planes moved).
    Brute force on the recorded M-steps: these fits keep an assignment for several M-steps while the map
    still slides, and end at the first M-step that moved less than SETTLE L."""
    from elmap_cvx.core.keepout import SETTLE
    from elmap_cvx.solvers.frame import frame_of

    from conftest import wavy_curve

    X = wavy_curve(300, 2, seed=seed)
    keep = em.KeepOut(em.Sphere([5.0, 0.4], 1.2), margin=0.1)
    steps = []
    rep = em.fit(
        X, n_nodes=n_nodes, constraints=[keep], callback=lambda i, v, c, a, b: steps.append((a.copy(), b.copy()))
    )
    G, tol = rep.data, SETTLE * frame_of(rep.data).length

    def labels(Y):
        return np.argmin(((G[:, None, :] - Y[None, :, :]) ** 2).sum(axis=2), axis=1)

    keys = [labels(a).tobytes() for a, _ in steps] + [labels(steps[-1][1]).tobytes()]
    moved = [float(np.sqrt(((b - a) ** 2).sum(axis=1)).max()) for a, b in steps]
    # EM ends after M-step t (1-based) at the first t whose E-step repeats the assignment and which moved <= tol
    ends = [t for t in range(1, len(steps) + 1) if keys[t] == keys[t - 1] and moved[t - 1] <= tol]
    sliding = [t for t in range(1, len(steps) + 1) if keys[t] == keys[t - 1] and moved[t - 1] > tol]
    assert sliding and min(sliding) < rep.iterations  # the same assignment while the map still slid
    assert (rep.stop_reason, rep.iterations) == ("assignment", ends[0])
    assert ends == [len(steps)]


@pytest.mark.parametrize("kind", ["monotone", "monotone-shared"])
def test_order_preserving_fits_give_soft_points_their_nearest_node(kind):
    """Soft via-points are extra rows after the demonstrations: an order-preserving E-step gives them
    their nearest node (brute force), not a place in a demonstration's order (a soft point at the start
    would otherwise go to the last node)."""
    X = _curve(100)
    vp = em.ViaPoint(X[0] + [0.0, 0.1], node=0, soft=True)
    for demos in (X, [X, X + [0.0, 0.02]]):
        rep = em.fit(demos, n_nodes=12, assignment=kind, constraints=[vp])
        d2 = ((rep.nodes - rep.data[-1]) ** 2).sum(axis=1)
        assert rep.assignment[-1] == np.argmin(d2) == 0
        assert np.sqrt(d2[0]) < 0.05
