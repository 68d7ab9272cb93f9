"""Press detection and via-points on the nearest initial nodes."""

import numpy as np
import pytest

from elmap_cvx.core.initialisation import distance
from elmap_cvx.core.keypoints import press_points, via_points_at_positions, via_points_at_samples


def _two_dips(T=600):
    s = np.linspace(0, 1, T)
    z = 0.4 - 0.3 * np.exp(-(((s - 0.3) / 0.05) ** 2)) - 0.35 * np.exp(-(((s - 0.7) / 0.05) ** 2))
    return np.column_stack([s, 0.1 * s, z])


def test_presses_are_the_deep_local_minima():
    X = _two_dips()
    X[:, 2] += 0.001 * np.sin(200 * np.linspace(0, 1, len(X)))  # ripples far below the prominence
    found = press_points(X, prominence=0.02)
    assert len(found) == 2
    np.testing.assert_allclose(found / (len(X) - 1), [0.3, 0.7], atol=0.01)
    with pytest.raises(ValueError, match="prominence"):
        press_points(X, prominence=0)


def test_via_points_sit_on_the_nearest_free_initial_nodes():
    X = _two_dips()
    vias = via_points_at_samples(X, press_points(X), 50)
    Y0 = distance(X, 50)
    assert [v.node for v in vias][0] == 0 and vias[-1].node == 49
    for v in vias[1:-1]:
        assert v.node == int(np.argmin(np.linalg.norm(Y0 - v.position, axis=1)))
    twice = via_points_at_positions(X, [X[100], X[100]], 50, with_ends=False)
    assert twice[0].node != twice[1].node
    with pytest.raises(ValueError, match="out of range"):
        via_points_at_samples(X, [len(X)], 50)
