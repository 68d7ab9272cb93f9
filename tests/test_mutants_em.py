"""Tests written for the surviving mutants of elmap_cvx.core.em (issue 18, tests/MUTANTS.md): the
documented defaults of ``fit``, ``Reproduction``'s one-line repr and the unordered-rows warning."""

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
