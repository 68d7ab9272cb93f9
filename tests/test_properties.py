"""Property-based tests (hypothesis) over random demonstrations and constraint sets.

* A hard-constrained fit satisfies its constraints, or raises InfeasibleConstraints, and then the
  constraints really are infeasible (checked with an independent LP).
* The EM energy never increases (from the first M-step on when the initial map violates an inequality).
* Fits are deterministic.
* Equivariance, as the energy implies: U(sY + t; sG + t) = s^2 U(Y; G) for all three terms (the data term
  is a weighted mean with weights normalised by their sum, curvature/jerk weights scale by s and are
  translation invariant), so scaling and translating the data and every constraint scales and
  translates the fit with the SAME lambda and mu. Soft via-points break the scaling when the data
  weights depend on the data (their published weight (M + n) d does not scale), not with uniform weights.
* Random task tables are either valid or rejected with a TaskError, never another exception.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

import elmap_cvx as em
from elmap_cvx.constraints import Box, HalfSpace, InfeasibleConstraints, ViaPoint
from elmap_cvx.tasks import Task
from elmap_cvx.tasks import TaskError

SETTINGS = settings(
    max_examples=30,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


# ----------------------------------------------------------------------------------------------
# strategies
# ----------------------------------------------------------------------------------------------


def curve(seed: int, T: int, d: int, n_demos: int) -> list:
    """n_demos smooth, slightly different curves in d dimensions, values O(1)."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, T)[:, None]
    freq = rng.uniform(0.5, 2.5, size=(1, d))
    phase = rng.uniform(0, 2 * np.pi, size=(1, d))
    amp = rng.uniform(0.3, 1.5, size=(1, d))
    trend = rng.uniform(-2, 2, size=(1, d))
    base = trend * s + amp * np.sin(2 * np.pi * freq * s + phase)
    return [base + 0.05 * k * rng.standard_normal((1, d)) + 0.01 * rng.standard_normal((T, d)) for k in range(n_demos)]


@st.composite
def problems(draw, dims=(2, 3)):
    d = draw(st.sampled_from(dims))
    T = draw(st.integers(40, 120))
    m = draw(st.integers(1, 2))
    seed = draw(st.integers(0, 2**31 - 1))
    demos = curve(seed, T, d, m)
    N = draw(st.integers(5, min(40, T)))
    lam = draw(st.sampled_from([1e-4, 1e-2, 1e-1]))
    mu = draw(st.sampled_from([0.0, 1e-3, 1e-1]))
    return demos, N, lam, mu


@st.composite
def hard_sets(draw, demos, N, general_halfspaces: bool):
    """Random via-points, boxes and half-spaces near the data; feasible or not."""
    X = np.vstack(demos)
    d = X.shape[1]
    lo, hi = X.min(axis=0), X.max(axis=0)
    span = hi - lo
    rng = np.random.default_rng(draw(st.integers(0, 2**31 - 1)))
    cons = []
    for _ in range(draw(st.integers(0, 3))):
        node = int(rng.integers(-N, N))
        cons.append(ViaPoint(lo + rng.uniform(0, 1, d) * span, node=node))
    for _ in range(draw(st.integers(0, 2))):
        a = lo + rng.uniform(-0.1, 0.5, d) * span
        b = a + rng.uniform(0.2, 1.2, d) * span
        if rng.uniform() < 0.3:
            a[rng.integers(d)] = -np.inf
        nodes = None if rng.uniform() < 0.6 else sorted(set(rng.integers(0, N, size=3).tolist()))
        cons.append(Box(a, b, nodes))
    for _ in range(draw(st.integers(0, 2))):
        if general_halfspaces:
            normal = rng.standard_normal(d)
        else:
            normal = np.zeros(d)
            normal[rng.integers(d)] = rng.choice([-1.0, 1.0])
        point = lo + rng.uniform(0.2, 0.8, d) * span
        cons.append(HalfSpace(normal, float(normal @ point)))
    return cons


def lp_feasible(cons, N: int, d: int) -> bool:
    """Independent check, from the constraint objects themselves (not the library's compiled form):
    is there any Y (N, d) meeting every constraint? An LP with scipy's HiGHS."""
    n = N * d
    lower, upper = np.full((N, d), -np.inf), np.full((N, d), np.inf)
    A_eq, b_eq, A_ub, b_ub = [], [], [], []
    for c in cons:
        if isinstance(c, ViaPoint):
            k = c.node_index(N)
            for j in range(d):
                row = np.zeros(n)
                row[k * d + j] = 1.0
                A_eq.append(row)
                b_eq.append(c.position[j])
        elif isinstance(c, Box):
            idx = c.node_indices(N)
            lower[idx] = np.maximum(lower[idx], c.lower)
            upper[idx] = np.minimum(upper[idx], c.upper)
        elif isinstance(c, HalfSpace):
            for k in c.node_indices(N):
                row = np.zeros(n)
                row[k * d : (k + 1) * d] = c.normal
                A_ub.append(row)
                b_ub.append(c.offset)
    if np.any(lower > upper):
        return False
    bounds = [
        (lo if np.isfinite(lo) else None, hi if np.isfinite(hi) else None)
        for lo, hi in zip(lower.ravel(), upper.ravel())
    ]
    res = linprog(
        np.zeros(n),
        A_ub=np.array(A_ub) if A_ub else None,
        b_ub=b_ub or None,
        A_eq=np.array(A_eq) if A_eq else None,
        b_eq=b_eq or None,
        bounds=bounds,
        method="highs",
    )
    return res.status == 0


def violation_of_each(cons, Y: np.ndarray) -> float:
    """Worst violation over the constraints, computed directly."""
    N = Y.shape[0]
    worst = 0.0
    for c in cons:
        if isinstance(c, ViaPoint):
            worst = max(worst, float(np.linalg.norm(Y[c.node_index(N)] - c.position)) - c.radius)
        elif isinstance(c, Box):
            idx = c.node_indices(N)
            worst = max(worst, float(np.max(c.lower - Y[idx], initial=0)), float(np.max(Y[idx] - c.upper, initial=0)))
        elif isinstance(c, HalfSpace):
            idx = c.node_indices(N)
            worst = max(worst, float(np.max((Y[idx] @ c.normal - c.offset) / np.linalg.norm(c.normal))))
    return max(worst, 0.0)


# ----------------------------------------------------------------------------------------------
# hard constraints: satisfied, or infeasible for real
# ----------------------------------------------------------------------------------------------


@SETTINGS
@given(problem=problems(), data=st.data())
def test_active_set_fit_meets_hard_constraints_or_they_are_infeasible(problem, data):
    demos, N, lam, mu = problem
    cons = data.draw(hard_sets(demos, N, general_halfspaces=False))
    d = demos[0].shape[1]
    try:
        rep = em.fit(demos, n_nodes=N, lam=lam, mu=mu, constraints=cons, solver="active-set", max_iter=200)
    except InfeasibleConstraints:
        assert not lp_feasible(cons, N, d), "reported infeasible, but an LP finds a feasible map"
        return
    scale = 1.0 + float(np.abs(np.vstack(demos)).max())
    assert violation_of_each(cons, rep.nodes) <= 1e-9 * scale
    assert rep.max_constraint_violation <= 1e-9 * scale


@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(problem=problems(), data=st.data())
def test_qp_fit_meets_general_hard_constraints_or_they_are_infeasible(problem, data):
    demos, N, lam, mu = problem
    cons = data.draw(hard_sets(demos, N, general_halfspaces=True))
    d = demos[0].shape[1]
    try:
        rep = em.fit(demos, n_nodes=N, lam=lam, mu=mu, constraints=cons, solver="osqp", max_iter=200)
    except InfeasibleConstraints:
        assert not lp_feasible(cons, N, d), "reported infeasible, but an LP finds a feasible map"
        return
    scale = 1.0 + float(np.abs(np.vstack(demos)).max())
    assert violation_of_each(cons, rep.nodes) <= 1e-6 * scale


# ----------------------------------------------------------------------------------------------
# the energy never increases
# ----------------------------------------------------------------------------------------------


def _non_increasing(E: np.ndarray, start: int = 0) -> bool:
    E = np.asarray(E)[start:]
    return bool(np.all(np.diff(E) <= 1e-10 * (1.0 + np.abs(E[:-1]))))


@SETTINGS
@given(
    problem=problems(),
    n_pins=st.integers(0, 3),
    soft=st.booleans(),
    weights=st.sampled_from(["curvature", "uniform", "jerk-published"]),
    init=st.sampled_from(["distance", "naive", "distance-interpolated", "douglas-peucker"]),
)
def test_energy_never_increases_with_pins_or_soft_via_points(problem, n_pins, soft, weights, init):
    demos, N, lam, mu = problem
    X = demos[0]
    idx = np.linspace(0, len(X) - 1, n_pins).astype(int) if n_pins else []
    nodes = np.linspace(0, N - 1, n_pins).astype(int) if n_pins else []
    cons = [ViaPoint(X[i] + 0.05, node=int(k), soft=soft) for i, k in zip(idx, nodes)]
    solver = "kkt" if cons and not soft else "closed-form"
    rep = em.fit(
        demos, n_nodes=N, lam=lam, mu=mu, init=init, weights=weights, constraints=cons, solver=solver, max_iter=300
    )
    assert _non_increasing(rep.energies), np.diff(rep.energies).max()


@SETTINGS
@given(problem=problems(), data=st.data())
def test_energy_never_increases_after_the_first_m_step_with_inequalities(problem, data):
    """With boxes and half-spaces the initial map may violate them; from the first M-step on every map is
    feasible and EM cannot increase the energy."""
    demos, N, lam, mu = problem
    cons = data.draw(hard_sets(demos, N, general_halfspaces=False))
    try:
        rep = em.fit(demos, n_nodes=N, lam=lam, mu=mu, constraints=cons, solver="active-set", max_iter=200)
    except InfeasibleConstraints:
        return
    assert _non_increasing(rep.energies, start=1), np.diff(rep.energies[1:]).max()


def test_energy_trace_starts_from_a_feasible_map():
    s = np.linspace(0, 1, 200)
    X = np.column_stack([10 * s, 3 * np.sin(6 * s)])
    rep = em.fit(X, n_nodes=30, lam=0.01, mu=0.001, constraints=[Box([-1, -1.0], [11, 1.0])], solver="active-set")
    assert rep.energies[1] <= rep.energies[0]


# ----------------------------------------------------------------------------------------------
# determinism
# ----------------------------------------------------------------------------------------------


@SETTINGS
@given(problem=problems(), data=st.data(), solver=st.sampled_from(["active-set", "osqp"]))
def test_fits_are_deterministic(problem, data, solver):
    demos, N, lam, mu = problem
    cons = data.draw(hard_sets(demos, N, general_halfspaces=solver == "osqp"))
    results = []
    for _ in range(2):
        try:
            rep = em.fit(
                [x.copy() for x in demos], n_nodes=N, lam=lam, mu=mu, constraints=cons, solver=solver, max_iter=100
            )
        except InfeasibleConstraints as exc:
            results.append(str(exc))
            continue
        results.append((rep.nodes.tobytes(), rep.energies.tobytes(), rep.assignment.tobytes(), rep.iterations))
    assert results[0] == results[1]


# ----------------------------------------------------------------------------------------------
# scaling and translation
# ----------------------------------------------------------------------------------------------


def transform(c, s: float, t: np.ndarray):
    """The constraint moved with the data x -> s x + t (s > 0)."""
    if isinstance(c, ViaPoint):
        return ViaPoint(
            s * c.position + t, node=c.node, phase=c.phase, radius=s * c.radius, soft=c.soft, weight=c.weight
        )
    if isinstance(c, Box):
        return Box(s * c.lower + t, s * c.upper + t, c.nodes)
    if isinstance(c, HalfSpace):
        return HalfSpace(c.normal, s * c.offset + float(c.normal @ t), c.nodes)
    raise TypeError(c)


@SETTINGS
@given(
    problem=problems(),
    data=st.data(),
    log_s=st.floats(-2, 2),
    shift=st.floats(-5, 5),
    weights=st.sampled_from(["curvature", "uniform", "jerk"]),
)
def test_scaling_and_translating_the_task_moves_the_fit(problem, data, log_s, shift, weights):
    """Same lambda and mu: fit(s G + t, transformed constraints) = s fit(G, constraints) + t."""
    demos, N, lam, mu = problem
    d = demos[0].shape[1]
    s = 10.0**log_s
    t = shift * np.linspace(1.0, -0.5, d)
    cons = data.draw(hard_sets(demos, N, general_halfspaces=False))
    kw = dict(n_nodes=N, lam=lam, mu=mu, weights=weights, solver="active-set", max_iter=300)
    try:
        ref = em.fit(demos, constraints=cons, **kw)
    except InfeasibleConstraints:
        return
    scale = 1.0 + float(np.abs(np.vstack(demos)).max())
    # Several initial nodes projected onto the same corner of the constraints make the first E-step a tie,
    # which round-off breaks differently once the task is moved: EM then takes another path, to another
    # fixed point just as valid (found by hypothesis: 4 of 5 nodes on one corner). Such starts say nothing
    # about invariance.
    Y0 = ref.initial_nodes
    gaps = np.sqrt(np.sum((Y0[:, None] - Y0[None]) ** 2, axis=-1))[np.triu_indices(len(Y0), 1)]
    assume(gaps.min() > 1e-9 * scale)
    moved = em.fit([s * x + t for x in demos], constraints=[transform(c, s, t) for c in cons], **kw)
    np.testing.assert_allclose(moved.nodes, s * ref.nodes + t, rtol=0, atol=1e-7 * s * scale + 1e-9 * np.abs(t).max())
    assert moved.iterations == ref.iterations
    np.testing.assert_allclose(moved.energies, s * s * ref.energies, rtol=1e-6)


@SETTINGS
@given(problem=problems(), log_s=st.floats(-2, 2), shift=st.floats(-5, 5))
def test_soft_via_points_scale_with_uniform_weights(problem, log_s, shift):
    demos, N, lam, mu = problem
    d = demos[0].shape[1]
    s, t = 10.0**log_s, shift * np.ones(d)
    X = demos[0]
    cons = [ViaPoint(X[0] + 0.1, node=0, soft=True), ViaPoint(X[-1] - 0.1, node=-1, soft=True)]
    kw = dict(n_nodes=N, lam=lam, mu=mu, weights="uniform", max_iter=300)
    ref = em.fit(demos, constraints=cons, **kw)
    moved = em.fit([s * x + t for x in demos], constraints=[transform(c, s, t) for c in cons], **kw)
    scale = 1.0 + float(np.abs(np.vstack(demos)).max())
    np.testing.assert_allclose(moved.nodes, s * ref.nodes + t, rtol=0, atol=1e-7 * s * scale + 1e-9 * abs(shift))


def test_soft_via_points_with_curvature_weights_do_not_scale():
    """The published soft weight (M + n) d is absolute while curvature weights scale with the data, so the
    via-points pull relatively less on larger data: the fit is not scale-equivariant (by the rule's design)."""
    X = curve(3, 200, 2, 1)[0]
    cons = [ViaPoint(X[0] + 0.3, node=0, soft=True), ViaPoint(X[100] + 0.3, node=15, soft=True)]
    kw = dict(n_nodes=30, lam=0.01, mu=0.001, weights="curvature")
    small = em.fit(X, constraints=cons, **kw)
    big = em.fit(1000.0 * X, constraints=[transform(c, 1000.0, np.zeros(2)) for c in cons], **kw)
    assert np.max(np.abs(big.nodes / 1000.0 - small.nodes)) > 1e-4
    # while translation alone changes nothing (weights are translation invariant)
    moved = em.fit(X + 7.0, constraints=[transform(c, 1.0, np.full(2, 7.0)) for c in cons], **kw)
    np.testing.assert_allclose(moved.nodes, small.nodes + 7.0, atol=1e-9)


# ----------------------------------------------------------------------------------------------
# the task layer: random tables are valid or a TaskError, nothing else
# ----------------------------------------------------------------------------------------------

_FOLDER = Path(tempfile.mkdtemp(prefix="elmap_task_props_"))
np.save(
    _FOLDER / "demo.npy",
    np.column_stack(
        [np.linspace(0.3, 0.5, 80), np.linspace(-0.3, -0.2, 80), 0.3 - 0.05 * np.sin(np.linspace(0, 3, 80))]
    ),
)

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-5, 300),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(
        [
            "",
            "all",
            "start",
            "end",
            "auto",
            "demo.npy",
            "missing.npy",
            "0:5",
            "z",
            "slerp",
            "fixed",
            "ur5e",
            "urdf",
            "kkt",
            "osqp",
            "via-point",
            "box",
            "half-space",
            "tube",
            "presses",
            "demonstration",
            "x.png",
            "../x.csv",
        ]
    ),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(
            st.sampled_from(
                ["type", "position", "node", "lower", "upper", "normal", "offset", "radius", "soft", "nodes"]
            ),
            inner,
            max_size=4,
        ),
    ),
    max_leaves=8,
)
SECTION_KEYS = {
    "demonstrations": ["files", "format", "demos", "writing_kind", "reference", "bogus"],
    "map": ["n_nodes", "lam", "mu", "init", "weights", "bending", "stop", "tol", "max_iter", "lamda"],
    "solver": ["name", "options"],
    "robot": ["enabled", "model", "urdf", "q_seed", "orientation", "quaternion_xyzw", "velocity_scale", "check"],
    "outputs": ["dir", "nodes", "figure", "summary", "report", "trajectory", "robot_figure"],
}


def _strip_none(v):
    if isinstance(v, dict):
        return {k: _strip_none(x) for k, x in v.items() if x is not None}
    if isinstance(v, list):
        return [_strip_none(x) for x in v if x is not None]
    return v


@st.composite
def task_tables(draw):
    d = {"demonstrations": {"files": ["demo.npy"]}, "map": {"n_nodes": 20}}
    for _ in range(draw(st.integers(1, 4))):
        section = draw(st.sampled_from(sorted(SECTION_KEYS) + ["constraints", "top"]))
        if section == "constraints":
            d["constraints"] = draw(
                st.lists(
                    st.fixed_dictionaries(
                        {"type": st.sampled_from(["via-point", "box", "half-space", "presses", "tube", "sphere"])},
                        optional={
                            "position": values,
                            "node": values,
                            "lower": values,
                            "upper": values,
                            "normal": values,
                            "offset": values,
                            "radius": values,
                            "soft": values,
                            "nodes": values,
                            "phase": values,
                            "reference": values,
                        },
                    ),
                    max_size=3,
                )
            )
        elif section == "top":
            d[draw(st.sampled_from(["name", "description", "extra"]))] = draw(values)
        else:
            d.setdefault(section, {})[draw(st.sampled_from(SECTION_KEYS[section]))] = draw(values)
    return _strip_none(d)


@settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(table=task_tables())
def test_random_task_tables_are_valid_or_a_task_error(table):
    try:
        task = Task.from_dict(table, _FOLDER)
        task.check()
    except TaskError as exc:
        assert str(exc).startswith(exc.key + ": ") and exc.problem
        return


coords = st.floats(-0.6, 0.6, allow_nan=False)
_DEMO = np.load(_FOLDER / "demo.npy")
_LO, _HI = _DEMO.min(axis=0), _DEMO.max(axis=0)


@st.composite
def task_constraint_lists(draw):
    """Constraint tables around the demonstration: mostly right-sized and near the data (so that many
    tasks succeed), sometimes of the wrong dimension, cutting into the data or conflicting."""
    items = []
    for _ in range(draw(st.integers(0, 4))):
        kind = draw(st.sampled_from(["via-point", "box", "half-space", "presses"]))
        dim = 2 if draw(st.integers(0, 11)) == 0 else 3
        margin = st.floats(-0.03, 0.2)
        if kind == "via-point":
            k = draw(st.integers(0, len(_DEMO) - 1))
            noise = draw(st.lists(st.floats(-0.02, 0.02), min_size=3, max_size=3))
            item = {
                "type": kind,
                "position": draw(
                    st.one_of(st.just("start"), st.just("end"), st.just((_DEMO[k] + noise)[:dim].tolist()))
                ),
            }
            where = draw(st.sampled_from(["node", "phase", "nearest"]))
            if where == "node":
                item["node"] = draw(st.integers(-22, 22))
            elif where == "phase":
                item["phase"] = draw(st.floats(0, 1))
            if draw(st.booleans()):
                item["soft"] = True
        elif kind == "box":
            lo = [float(v) - draw(margin) for v in _LO[:dim]]
            hi = [float(v) + draw(margin) for v in _HI[:dim]]
            item = {"type": kind, "lower": lo, "upper": hi}
        elif kind == "half-space":
            if draw(st.booleans()):
                normal = [0.0, 0.0, -1.0][:dim]
            else:
                normal = draw(st.lists(coords, min_size=dim, max_size=dim))
            centre = (_LO + _HI)[:dim] / 2
            offset = float(np.dot(normal, centre)) + draw(st.floats(-0.02, 0.3)) * float(np.linalg.norm(normal))
            item = {"type": kind, "normal": normal, "offset": offset}
        else:
            item = {"type": kind, "prominence": draw(st.floats(0.001, 0.2))}
        items.append(item)
    return items


@settings(max_examples=30, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(cons=task_constraint_lists(), n_nodes=st.integers(2, 25))
def test_random_task_constraints_are_met_or_rejected_with_a_task_error(cons, n_nodes):
    """End to end through the task layer: check + run either fail with a TaskError (and write nothing), or
    succeed with every hard constraint met on the written nodes."""
    table = {
        "demonstrations": {"files": [str(_FOLDER / "demo.npy")]},
        "map": {"n_nodes": n_nodes},
        "constraints": cons,
        "outputs": {"figure": False, "summary": False, "report": False},
    }
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        try:
            result = Task.from_dict(table, _FOLDER).run(out)
        except TaskError:
            assert not out.exists()
            return
        Y = np.loadtxt(out / "nodes.csv", delimiter=",", skiprows=1, ndmin=2)
    hard = [c for c in result.checked.constraints if not (isinstance(c, ViaPoint) and c.soft)]
    tol = 1e-6 if result.checked.solver in ("osqp", "piqp") or ":" in result.checked.solver else 1e-9
    assert violation_of_each(hard, Y) <= tol
