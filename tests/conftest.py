"""Shared fixtures: the shared data folder (required in CI) and small synthetic demonstrations."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """../shared/data; a missing folder skips locally but fails in CI, where it must exist."""
    if not SHARED_DATA.is_dir():
        if os.environ.get("CI") == "true":
            pytest.fail(f"shared data folder {SHARED_DATA} is missing in CI")
        pytest.skip(f"shared data folder {SHARED_DATA} not found")
    return SHARED_DATA


def wavy_curve(T: int = 300, d: int = 2, seed: int = 0) -> np.ndarray:
    """A smooth, non-self-intersecting test curve in d dimensions with a little noise."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, T)
    cols = [10.0 * s]
    for k in range(1, d):
        cols.append(np.sin((2 + k) * np.pi * s + k) * (2.0 + k))
    X = np.column_stack(cols)
    return X + 0.02 * rng.standard_normal(X.shape)


@pytest.fixture
def curve2d() -> np.ndarray:
    return wavy_curve()
