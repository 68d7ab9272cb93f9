"""Tests of the baseline LfD methods (DMP, CorrDMP, ProMP, GMM/GMR) in elmap_cvx.baselines."""

from __future__ import annotations

import importlib
import os

import numpy as np
import pytest

from elmap_cvx import baselines
from elmap_cvx.baselines import BASELINES, DMP, GMR, CorrDMP, ProMP, make
from elmap_cvx.baselines.base import extent
from elmap_cvx.constraints import ViaPoint
from elmap_cvx.core.demonstration import Demonstration
from elmap_cvx.metrics import frechet, rmse

NAMES = sorted(BASELINES)

#: the baselines that wrap a package of the [baselines] extra: name -> the module they import
EXTRA_MODULES = {"dmp": "movement_primitives.dmp", "promp": "movement_primitives.promp", "gmr": "gmr"}


def _baselines_used(node) -> set[str]:
    """The extra-backed baselines a test uses: its ``name`` / ``cls`` parameter, or its name (test_dmp_...)."""
    params = getattr(node, "callspec", None)
    params = params.params if params is not None else {}
    used = {params.get("name"), getattr(params.get("cls"), "name", None)}
    used |= {n for n in EXTRA_MODULES if node.originalname.startswith(f"test_{n}_")}
    return used & set(EXTRA_MODULES)


@pytest.fixture(autouse=True)
def _needs_the_baselines_extra(request):
    """A DMP / ProMP / GMR test skips when the [baselines] extra is missing, except in CI (CI=true), where
    a missing extra fails the test (the project rule for tests that skip on a missing dependency).
    Constructor checks (``test_bad_parameters...``, ``test_registry...``) need no library and always run."""
    if request.node.originalname in ("test_bad_parameters_raise_value_error", "test_registry_and_make"):
        return
    for name in sorted(_baselines_used(request.node)):
        try:
            importlib.import_module(EXTRA_MODULES[name])
        except ImportError as exc:
            what = f"the {name!r} baseline needs the [baselines] extra ({exc})"
            if os.environ.get("CI") == "true":
                pytest.fail(f"{what}: it must be installed in CI")
            pytest.skip(f"{what}: pip install 'elmap_cvx[baselines]'")


#: RMSE bound relative to the bounding-box diagonal for one demonstration (Frechet: twice that);
#: GMR approximates the curve piecewise-linearly in the phase with 10 components, hence looser
SINGLE_RMSE = {
    "dmp": 0.01,
    "promp": 0.01,
    "corrdmp": 0.01,
    "gmr": 0.04,
    # 20 LWR kernels (local slopes in the phase) approximate the 2.5-wave test curve coarsely
    "pastor-dmp": 0.04,
    # 100 nodes smoothed by lambda = 0.01, mu = 0.001 (the paper's Table I settings): ~1-2 %
    "elmap": 0.02,
}


def rest_curve(T: int = 150, d: int = 2, shift: float = 0.0, duration: float | None = None):
    """A smooth curve traversed rest-to-rest (minimum-jerk time law), about 10 units across."""
    t = np.linspace(0.0, 1.0, T)
    u = 10 * t**3 - 15 * t**4 + 6 * t**5
    cols = [10.0 * u]
    for k in range(1, d):
        cols.append((2.0 + k) * np.sin((2 + k) * np.pi * u + k) + shift * k)
    X = np.column_stack(cols)
    if duration is None:
        return X
    return Demonstration(X, times=duration * t)


def three_demos(d: int) -> list[np.ndarray]:
    """Three demonstrations of the same curve, offset and of different lengths."""
    return [rest_curve(150, d, -0.3), rest_curve(130, d, 0.0), rest_curve(170, d, 0.3)]


def rel(value: float, X: np.ndarray) -> float:
    return value / extent(X)


# -------------------------------------------------------------------------------------------------
# registry and interface
# -------------------------------------------------------------------------------------------------


def test_registry_and_make():
    assert set(BASELINES) == {"elmap", "dmp", "pastor-dmp", "corrdmp", "promp", "gmr"}
    assert BASELINES["dmp"] is DMP and BASELINES["corrdmp"] is CorrDMP
    assert BASELINES["promp"] is ProMP and BASELINES["gmr"] is GMR
    m = make("dmp", K=80.0)
    assert isinstance(m, DMP) and m.K == 80.0 and m.D == 20.0
    assert isinstance(make("GMR", n_components=4), GMR)
    assert all(issubclass(cls, baselines.Baseline) for cls in BASELINES.values())
    with pytest.raises(ValueError, match="name"):
        make("kmp")
    with pytest.raises(ValueError, match="params"):
        make("promp", n_basis=3)


@pytest.mark.parametrize("name", NAMES)
def test_reproduce_before_fit_raises(name):
    with pytest.raises(RuntimeError, match="fit"):
        make(name).reproduce()


# -------------------------------------------------------------------------------------------------
# reproduction accuracy
# -------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("name", NAMES)
def test_single_demo_reproduced(name, d):
    X = rest_curve(150, d)
    model = make(name).fit(X)
    Y = model.reproduce()
    assert Y.shape == (150, d)
    assert np.isfinite(Y).all()
    assert rel(rmse(X, Y), X) < SINGLE_RMSE[name]
    assert rel(frechet(X, Y), X) < 2 * SINGLE_RMSE[name]


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("name", NAMES)
def test_several_demos_reproduce_the_mean(name, d):
    demos = three_demos(d)
    model = make(name).fit(demos)
    assert model.n_samples_ == 170  # resampled to the longest demonstration
    Y = model.reproduce(n_samples=120)
    assert Y.shape == (120, d)
    mean = model.mean_demo_
    assert rel(rmse(mean, Y), mean) < 0.05, name


def test_corrdmp_reproduces_training_demos_within_5_percent():
    # the brief's acceptance test, with the method as published (no refit) reported for contrast
    for demos in (rest_curve(200, 2), three_demos(2), three_demos(3)):
        model = CorrDMP().fit(demos)
        mean = model.mean_demo_
        err = rel(rmse(mean, model.reproduce()), mean)
        assert err < 0.05
        plain = CorrDMP(refit_attractors=False).fit(demos)
        assert rel(rmse(mean, plain.reproduce()), mean) > err  # the refit is what buys accuracy


def test_corrdmp_stiffness_is_spd_in_range_and_correlated():
    # demonstrations that differ along the diagonal direction (1, 1): the stiffness must couple x, y
    base = rest_curve(150, 2)
    demos = [base + c * np.array([1.0, 1.0]) for c in (-0.4, 0.0, 0.4)]
    model = CorrDMP(kp_min=300.0, kp_max=900.0).fit(demos)
    Kp = model.stiffness_
    assert Kp.shape == (model.n_states, 2, 2)
    assert np.allclose(Kp, Kp.transpose(0, 2, 1))
    eig = np.linalg.eigvalsh(Kp)
    assert eig.min() >= 300.0 - 1e-6 and eig.max() <= 900.0 + 1e-6
    assert np.isclose(eig.min(), 300.0) and np.isclose(eig.max(), 900.0)
    assert np.abs(Kp[:, 0, 1]).max() > 1.0  # off-diagonal coupling
    assert np.allclose(model.weights(np.linspace(0, 1, 7)).sum(axis=1), 1.0)


def test_corrdmp_start_condition():
    X = rest_curve(150, 2)
    model = CorrDMP().fit(X)
    start = X[0] + np.array([0.5, -0.5])
    Y = model.reproduce(start=start)
    assert np.allclose(Y[0], start)
    assert np.linalg.norm(Y[-1] - X[-1]) < 0.05 * extent(X)  # converges back onto the learnt path


# -------------------------------------------------------------------------------------------------
# DMP specifics
# -------------------------------------------------------------------------------------------------


def test_dmp_gain_mapping_to_library():
    model = DMP()
    assert model.K == 50.0 and model.D == 12.5  # the authors' usual DMP, D = K / 4
    assert (model.alpha_y, model.beta_y) == (12.5, 4.0)
    model.fit(rest_curve(100, 2))
    assert np.allclose(model.dmp_.alpha_y, 12.5) and np.allclose(model.dmp_.beta_y, 4.0)
    assert model.dmp_.n_weights_per_dim == 20
    other = DMP(K=100.0, D=20.0)
    assert (other.alpha_y, other.beta_y) == (20.0, 5.0)  # alpha_y * beta_y = K, alpha_y = D


def test_dmp_new_goal_and_start():
    X = rest_curve(150, 2)
    model = DMP().fit(X)
    goal = X[-1] + np.array([2.0, -3.0])
    start = X[0] + np.array([-1.0, 1.0])
    Y = model.reproduce(start=start, goal=goal)
    assert np.allclose(Y[0], start)
    assert np.linalg.norm(Y[-1] - goal) < 0.02 * extent(X)
    assert np.linalg.norm(Y[-1] - X[-1]) > 0.2 * extent(X)  # really went somewhere else


def test_dmp_fits_the_mean_of_several_demos():
    A, B = rest_curve(150, 2, -0.5), rest_curve(150, 2, 0.5)
    Y_two = DMP().fit([A, B]).reproduce()
    Y_mean = DMP().fit(0.5 * (A + B)).reproduce()
    assert np.allclose(Y_two, Y_mean)


def test_dmp_uses_demo_duration():
    demo = rest_curve(150, 2, duration=4.0)
    model = DMP().fit(demo)
    assert model.duration_ == 4.0 and model.dmp_.execution_time_ == 4.0
    assert np.isclose(model.dmp_.dt_, 4.0 / 149)
    assert np.allclose(model.reproduction_times(5), [0.0, 1.0, 2.0, 3.0, 4.0])
    assert rel(rmse(demo.positions, model.reproduce()), demo.positions) < 0.03
    assert DMP().fit(rest_curve(50, 2)).duration_ == 1.0  # no time stamps: 1 s


# -------------------------------------------------------------------------------------------------
# ProMP specifics
# -------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("demos", ["single", "three"])
def test_promp_via_point_within_conditioning_tolerance(demos):
    data = rest_curve(150, 2) if demos == "single" else three_demos(2)
    model = ProMP().fit(data)
    free = model.reproduce(n_samples=101)
    via = free[50] + np.array([0.0, 2.5])  # phase 0.5 is sample 50 of 101
    Y = model.reproduce(n_samples=101, via_points=[(0.5, via)])
    miss = np.linalg.norm(Y[50] - via)
    assert miss < model.condition_std_  # conditioning covariance sigma_c^2 I
    # a looser observation covariance lets the mean miss by more
    loose = ProMP(condition_std=0.05 * model.extent_).fit(data)
    miss_loose = np.linalg.norm(loose.reproduce(n_samples=101, via_points=[(0.5, via)])[50] - via)
    assert miss_loose > 10 * miss
    # conditioned variance collapses at the via-point
    var = model.variance(n_samples=101, via_points=[(0.5, via)])
    assert var[50].max() < 2 * model.condition_std_**2
    assert var[25].max() > 10 * var[50].max()


def test_promp_start_goal_and_several_via_points():
    X = rest_curve(150, 3)
    model = ProMP().fit(X)
    start, goal = X[0] + 1.0, X[-1] - 1.0
    vias = [(0.25, X[37] + 0.5), ViaPoint(np.array(X[112]) - 0.5, phase=0.75)]
    Y = model.reproduce(n_samples=149, start=start, goal=goal, via_points=vias)
    tol = 2 * model.condition_std_
    assert np.linalg.norm(Y[0] - start) < tol and np.linalg.norm(Y[-1] - goal) < tol
    assert np.linalg.norm(Y[37] - (X[37] + 0.5)) < tol
    assert np.linalg.norm(Y[111] - (X[112] - 0.5)) < tol


def test_promp_em_estimator():
    demos = three_demos(2)
    model = ProMP(estimator="em", n_iter=50).fit(demos)
    mean = model.mean_demo_
    assert rel(rmse(mean, model.reproduce()), mean) < 0.05


# -------------------------------------------------------------------------------------------------
# unsupported conditions
# -------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, condition",
    [
        ("dmp", "via_points"),
        ("pastor-dmp", "via_points"),
        ("gmr", "start"),
        ("gmr", "goal"),
        ("gmr", "via_points"),
        ("corrdmp", "goal"),
        ("corrdmp", "via_points"),
    ],
)
def test_unsupported_condition_raises(name, condition):
    X = rest_curve(80, 2)
    model = make(name).fit(X)
    kwargs = {"start": X[0], "goal": X[-1], "via_points": [(0.5, X[40])]}
    with pytest.raises(NotImplementedError, match="cannot condition"):
        model.reproduce(**{condition: kwargs[condition]})
    flag = {"start": "supports_start", "goal": "supports_goal", "via_points": "supports_via_points"}
    assert getattr(model, flag[condition]) is False


# -------------------------------------------------------------------------------------------------
# caller's arrays, determinism, validation
# -------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_fit_does_not_modify_inputs(name):
    arrays = three_demos(2)
    times = [np.linspace(0.0, 2.0, len(a)) for a in arrays]
    demos = [Demonstration(a, times=t) for a, t in zip(arrays, times)]
    raw = [rest_curve(100, 2), rest_curve(120, 2, 0.2)]
    before = [a.copy() for a in arrays + times + raw]
    start, goal, via = np.array(arrays[0][0]), np.array(arrays[0][-1]), np.array(arrays[0][60])
    cond_before = [start.copy(), goal.copy(), via.copy()]
    model = make(name).fit(demos)
    model.fit(raw)
    cond = {k: v for k, v in (("start", start), ("goal", goal)) if getattr(model, f"supports_{k}")}
    if model.supports_via_points:
        cond["via_points"] = [(0.5, via)]
    model.reproduce(**cond)
    for a, b in zip(arrays + times + raw, before):
        assert np.array_equal(a, b)
    for a, b in zip((start, goal, via), cond_before):
        assert np.array_equal(a, b)
    for demo, t in zip(demos, times):
        assert np.array_equal(demo.times, t)


def test_promp_time_arrays_untouched():
    # movement_primitives' ProMP divides its time argument by its maximum in place
    t = np.linspace(0.0, 3.0, 150)
    t_before = t.copy()
    demo = Demonstration(rest_curve(150, 2), times=t)
    model = ProMP().fit([demo, demo])
    model.reproduce(via_points=[(0.3, demo.positions[45])])
    assert np.array_equal(t, t_before) and np.array_equal(demo.times, t_before)


@pytest.mark.parametrize("name", NAMES)
def test_deterministic(name):
    demos = three_demos(3)
    Y1 = make(name).fit(demos).reproduce(n_samples=90)
    Y2 = make(name).fit([d.copy() for d in demos]).reproduce(n_samples=90)
    assert np.array_equal(Y1, Y2)
    model = make(name).fit(demos)
    out = model.reproduce()
    out[:] = 0.0  # the returned array is the caller's
    assert np.array_equal(model.reproduce(n_samples=90), Y1)


@pytest.mark.parametrize("name", NAMES)
def test_bad_demonstrations_raise_value_error(name):
    X = rest_curve(60, 2)
    nan = X.copy()
    nan[10, 1] = np.nan
    with pytest.raises(ValueError, match="demos.*NaN"):
        make(name).fit(nan)
    with pytest.raises(ValueError, match="demos"):
        make(name).fit(np.zeros((2, 3, 4, 5)))  # not (T, d)
    with pytest.raises(ValueError, match="demos.*mismatched"):
        make(name).fit([X, rest_curve(60, 3)])
    with pytest.raises(ValueError, match="demos"):
        make(name).fit([])
    with pytest.raises(ValueError, match="demos"):
        make(name).fit(X[:2])  # too few samples


@pytest.mark.parametrize("name", NAMES)
def test_bad_reproduce_arguments_raise_value_error(name):
    X = rest_curve(60, 2)
    model = make(name).fit(X)
    with pytest.raises(ValueError, match="n_samples"):
        model.reproduce(n_samples=1)
    with pytest.raises(ValueError, match="n_samples"):
        model.reproduce(n_samples=10.0)
    if model.supports_start:
        with pytest.raises(ValueError, match="start"):
            model.reproduce(start=[1.0, 2.0, 3.0])  # d = 3 for a 2-D model
        with pytest.raises(ValueError, match="start"):
            model.reproduce(start=[np.nan, 0.0])
    if model.supports_goal:
        with pytest.raises(ValueError, match="goal"):
            model.reproduce(goal=[1.0])
    with pytest.raises(ValueError, match="via_points"):
        model.reproduce(via_points=[(1.5, X[0])])  # phase outside [0, 1]
    with pytest.raises(ValueError, match="via_points"):
        model.reproduce(via_points=[(0.5, X[0, :1])])  # wrong dimension
    with pytest.raises(ValueError, match="via_points"):
        model.reproduce(via_points=[X[0]])  # not a pair


@pytest.mark.parametrize(
    "cls, kwargs, word",
    [
        (DMP, {"K": -1.0}, "K"),
        (DMP, {"D": 0.0}, "D"),
        (DMP, {"n_weights_per_dim": 1}, "n_weights"),
        (DMP, {"step_function": "leapfrog"}, "step_function"),
        (ProMP, {"estimator": "mle"}, "estimator"),
        (ProMP, {"condition_std": 0.0}, "condition_std"),
        (GMR, {"n_components": 0}, "n_components"),
        (GMR, {"init": "spectral"}, "init"),
        (CorrDMP, {"kp_min": 500.0, "kp_max": 100.0}, "kp_max"),
        (CorrDMP, {"n_states": 1}, "n_states"),
        (CorrDMP, {"kv": float("nan")}, "kv"),
    ],
)
def test_bad_parameters_raise_value_error(cls, kwargs, word):
    with pytest.raises(ValueError, match=word):
        cls(**kwargs)


def test_gmr_too_many_components_leaves_model_unfitted():
    model = GMR(n_components=50)
    with pytest.raises(ValueError, match="n_components"):
        model.fit(rest_curve(20, 2))
    with pytest.raises(RuntimeError, match="fit"):
        model.reproduce()
