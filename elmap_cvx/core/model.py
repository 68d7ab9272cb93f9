"""The elastic-map energy of a polyline of N nodes (Sec. IV-B, eqs. (1)-(3)) and its banded operators.

With nodes Y (N x d), data G (M x d), weights w (M,), b = sum_j w_j and the assignment K_i of data
points to their nearest node,

    U_Y = (1/b) sum_i sum_{j in K_i} w_j ||g_j - y_i||^2                  (1)
    U_E = sum_{i=1}^{N-1} lambda_i ||y_{i+1} - y_i||^2 = tr(Y^T E Y)       (2)
    U_R = sum_{i=1}^{N-2} mu_i ||y_i - 2 y_{i+1} + y_{i+2}||^2 = tr(Y^T S Y) (3)

E = D1^T diag(lambda) D1 is the weighted path-graph Laplacian (diagonal [l_1, l_1+l_2, ..., l_{N-1}],
off-diagonals -l_i; the paper prints +1 there, a typo) and S = D2^T diag(mu) D2 with D2 the second
difference operator (rows [1,-2,1], [-2,5,-4,1], [1,-4,6,-4,1], ... for constant mu). The paper's printed
S carries an extra factor 1/4; ``bending="printed"`` reproduces that, the default ``"eq3"`` is what eq. (3)
implies and what produced the published tables.

For a fixed assignment the energy is quadratic, and its minimiser solves the M-step system

    (V/b + E + S) Y = C/b,   V = diag(sum_{j in K_i} w_j),  C_i = sum_{j in K_i} w_j g_j,

a symmetric positive semi-definite pentadiagonal system (definite as soon as lambda > 0 and one cluster
is non-empty). Matrices are kept in LAPACK's upper banded storage ``ab`` of shape (3, N):
``ab[2 + i - j, j] = A[i, j]`` for ``i <= j`` (what ``scipy.linalg.solveh_banded`` takes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import ModuleType
from typing import Union

import numpy as np

from ..numerics.bands import band_matvec, band_to_dense  # noqa: F401  (re-exported: the model's storage)

ArrayLike = Union[float, np.ndarray]
BENDING_SCALES = {"eq3": 1.0, "printed": 0.25}
_D1 = np.array([-1.0, 1.0])
_D2 = np.array([1.0, -2.0, 1.0])


def _coefficients(value: ArrayLike, n: int, name: str) -> np.ndarray:
    """A scalar or per-element array of non-negative stiffnesses, as an (n,) float array."""
    if type(value) is float or type(value) is int:  # the common case, checked without building arrays
        scalar = float(value)
        if not math.isfinite(scalar):
            raise ValueError(f"{name} must be finite, got {value!r}")
        if scalar < 0:
            raise ValueError(f"{name} must be non-negative, got {value!r}")
        return np.full(n, scalar)
    if isinstance(value, (str, bytes)):
        raise ValueError(f"{name} must be a non-negative number or array, got the string {value!r}")
    if isinstance(value, (bool, np.bool_)) or getattr(value, "dtype", None) == np.bool_:
        raise ValueError(f"{name} must be a number or an array of numbers, got a boolean {value!r}")
    try:
        arr = np.array(value, dtype=float, copy=True)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a non-negative number or array, got {value!r}") from None
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    elif arr.shape != (n,):
        raise ValueError(
            f"{name} must be a scalar or have {n} entries (one per "
            f"{'edge' if name.startswith('lam') else 'rib'}), got shape {arr.shape}"
        )
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {value!r}")
    if (arr < 0).any():
        raise ValueError(f"{name} must be non-negative, got {value!r}")
    return arr


def _difference_band(n_nodes: int, stencil: np.ndarray, coeff: np.ndarray) -> np.ndarray:
    """Upper banded storage (3, N) of D^T diag(coeff) D, D the difference operator with ``stencil``."""
    ab = np.zeros((3, n_nodes))
    rows = n_nodes - len(stencil) + 1  # number of edges or ribs
    if rows <= 0:
        return ab
    for p, cp in enumerate(stencil):
        for q in range(p, len(stencil)):
            # row r of D touches columns r+p and r+q: entry A[r+p, r+q], offset q-p above the diagonal
            ab[2 - (q - p), q : q + rows] += coeff * cp * stencil[q]
    return ab


#: E + S by N and the dtype, shape and bytes of lambda and mu (:meth:`ElasticMap.stiffness_band`), at
#: most this many
_STIFFNESS_BANDS: dict[tuple, np.ndarray] = {}
_STIFFNESS_CACHE_SIZE = 64


@dataclass(frozen=True)
class ElasticMap:
    """A polyline elastic map: N nodes, per-edge lambda_i (N-1,) and per-rib mu_i (N-2,).

    Build it with :meth:`create`, which accepts scalars or arrays and validates them.

    Parameters
    ----------
    n_nodes : int
        N >= 2, the number of nodes.
    lam : (N-1,) ndarray
        Stretching stiffness lambda_i of each edge, >= 0 (dimensionless; U_E of eq. (2)).
    mu : (N-2,) ndarray
        Bending stiffness mu_i of each rib, >= 0, with the 1/4 already applied for ``bending="printed"``.
    bending : {"eq3", "printed"}
        Which S: eq. (3)'s D2^T diag(mu) D2, or the paper's printed matrix (mu / 4).
    """

    n_nodes: int
    lam: np.ndarray
    mu: np.ndarray
    bending: str = "eq3"

    @classmethod
    def create(cls, n_nodes: int, lam: ArrayLike = 0.01, mu: ArrayLike = 0.001, bending: str = "eq3") -> "ElasticMap":
        """The map of ``n_nodes`` nodes with validated stiffnesses.

        Parameters
        ----------
        n_nodes : int
            N >= 2.
        lam : float or (N-1,) array_like
            Stretching stiffness lambda, a scalar or one per edge, >= 0.
        mu : float or (N-2,) array_like
            Bending stiffness mu, a scalar or one per rib, >= 0.
        bending : {"eq3", "printed"}
            "eq3": S = D2^T diag(mu) D2 as eq. (3) implies; "printed": the paper's printed S (mu / 4).

        Returns
        -------
        ElasticMap
            The map (arrays are copies).

        Raises
        ------
        ValueError
            ``n_nodes`` not an integer >= 2, an unknown ``bending``, or stiffnesses of the wrong shape,
            negative or not finite.
        """
        if isinstance(n_nodes, bool) or not isinstance(n_nodes, (int, np.integer)):
            raise ValueError(f"n_nodes must be an integer, got {n_nodes!r}")
        if n_nodes < 2:
            raise ValueError(f"n_nodes must be at least 2, got {n_nodes}")
        if bending not in BENDING_SCALES:
            raise ValueError(f"bending must be one of {sorted(BENDING_SCALES)}, got {bending!r}")
        lam_arr = _coefficients(lam, n_nodes - 1, "lam")
        mu_arr = _coefficients(mu, max(n_nodes - 2, 0), "mu")
        return cls(int(n_nodes), lam_arr, mu_arr * BENDING_SCALES[bending], bending)

    def stretching_band(self) -> np.ndarray:
        """E = D1^T diag(lambda) D1 in upper banded storage (3, N)."""
        return _difference_band(self.n_nodes, _D1, self.lam)

    def bending_band(self) -> np.ndarray:
        """S = D2^T diag(mu) D2 in upper banded storage (3, N) (mu already includes the 1/4 if printed)."""
        return _difference_band(self.n_nodes, _D2, self.mu)

    def stiffness_band(self) -> np.ndarray:
        """E + S, the data-independent part of the M-step matrix, upper banded (3, N) (a new array).

        Cached on the stiffnesses' values (N, lambda, mu: most fits use the same ones), a copy each call."""
        lam, mu = np.asarray(self.lam), np.asarray(self.mu)
        key = (self.n_nodes, lam.dtype.str, lam.shape, lam.tobytes(), mu.dtype.str, mu.shape, mu.tobytes())
        band = _STIFFNESS_BANDS.get(key)
        if band is None:
            band = self.stretching_band() + self.bending_band()
            if len(_STIFFNESS_BANDS) >= _STIFFNESS_CACHE_SIZE:
                _STIFFNESS_BANDS.pop(next(iter(_STIFFNESS_BANDS)))  # the oldest entry
            _STIFFNESS_BANDS[key] = band
        return band.copy()

    def stretching_energy(self, Y: np.ndarray) -> float:
        """U_E of eq. (2) [data units^2].

        Parameters
        ----------
        Y : (N, d) ndarray
            Nodes [data units].

        Returns
        -------
        float
        """
        return float(np.sum(self.lam * np.sum(np.diff(Y, axis=0) ** 2, axis=1)))

    def internal_energy(self, Y: np.ndarray) -> float:
        """U_E + U_R of eqs. (2)-(3) in one pass over the differences (compiled where Numba is installed).

        Parameters
        ----------
        Y : (N, d) ndarray
            Nodes [data units].

        Returns
        -------
        float
            [data units^2].
        """
        compiled = _compiled()
        if compiled is not None:
            return compiled.internal_energy(Y, self.lam, self.mu)
        d1 = Y[1:] - Y[:-1]
        energy = float(np.dot(self.lam, np.einsum("ij,ij->i", d1, d1)))
        if self.n_nodes >= 3:
            d2 = d1[1:] - d1[:-1]
            energy += float(np.dot(self.mu, np.einsum("ij,ij->i", d2, d2)))
        return energy

    def bending_energy(self, Y: np.ndarray) -> float:
        """U_R of eq. (3) [data units^2].

        Parameters
        ----------
        Y : (N, d) ndarray
            Nodes [data units].

        Returns
        -------
        float
        """
        if self.n_nodes < 3:
            return 0.0
        ribs = Y[:-2] - 2.0 * Y[1:-1] + Y[2:]
        return float(np.sum(self.mu * np.sum(ribs**2, axis=1)))


def approximation_energy(Y: np.ndarray, G: np.ndarray, w: np.ndarray, assignment: np.ndarray) -> float:
    """U_Y of eq. (1): weighted mean squared distance of each data point to its assigned node.

    Parameters
    ----------
    Y : (N, d) ndarray
        Nodes [data units].
    G : (M, d) ndarray
        Data [data units].
    w : (M,) ndarray
        Data weights (b = sum w).
    assignment : (M,) ndarray of int
        The node of each data point.

    Returns
    -------
    float
        U_Y [data units^2].
    """
    r = G - Y[assignment]
    return float(np.dot(w, np.einsum("ij,ij->i", r, r)) / np.sum(w))


@dataclass(frozen=True)
class EnergyTerms:
    """The three energies of eqs. (1)-(3) and their sum.

    Attributes
    ----------
    approximation : float
        U_Y of eq. (1) [data units^2].
    stretching : float
        U_E of eq. (2) [data units^2].
    bending : float
        U_R of eq. (3) [data units^2].
    """

    approximation: float
    stretching: float
    bending: float

    @property
    def total(self) -> float:
        """U_Y + U_E + U_R, the total energy of eq. (1)-(3)."""
        return self.approximation + self.stretching + self.bending


def energy_terms(emap: ElasticMap, Y: np.ndarray, G: np.ndarray, w: np.ndarray, assignment: np.ndarray) -> EnergyTerms:
    """U_Y, U_E, U_R for nodes Y with the given assignment of data rows to nodes.

    Parameters
    ----------
    emap : ElasticMap
        The stiffnesses.
    Y : (N, d) ndarray
        Nodes [data units].
    G : (M, d) ndarray
        Data [data units].
    w : (M,) ndarray
        Data weights.
    assignment : (M,) ndarray of int
        The node of each data point.

    Returns
    -------
    EnergyTerms
    """
    return EnergyTerms(approximation_energy(Y, G, w, assignment), emap.stretching_energy(Y), emap.bending_energy(Y))


def _compiled() -> ModuleType | None:
    """:mod:`elmap_cvx.core.compiled` if Numba is installed and the kernels are enabled, else None."""
    global _COMPILED
    if _COMPILED is None:
        from . import compiled  # imported on first use: Numba takes ~0.3 s to import

        _COMPILED = compiled
    return _COMPILED if _COMPILED.ENABLED else None


_COMPILED: ModuleType | None = None


def cluster_sums(
    G: np.ndarray, w: np.ndarray, assignment: np.ndarray, n_nodes: int, wG: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """V_ii = sum_{j in K_i} w_j and C_i = sum_{j in K_i} w_j g_j; empty clusters give 0.

    With Numba installed the sums run compiled (:mod:`elmap_cvx.core.compiled`, the same sums in the same
    order).

    Parameters
    ----------
    G : (M, d) ndarray
        Data [data units].
    w : (M,) ndarray
        Data weights.
    assignment : (M,) ndarray of int
        The node of each data point (K_i: the points of node i).
    n_nodes : int
        N.
    wG : (M, d) ndarray, optional
        G * w[:, None], when it is reused across EM iterations.

    Returns
    -------
    V : (N,) ndarray
        Cluster weights.
    C : (N, d) ndarray
        Weighted cluster sums [data units].
    """
    compiled = _compiled()
    if compiled is not None:
        return compiled.cluster_sums(G, w, assignment, n_nodes)
    d = G.shape[1]
    V = np.bincount(assignment, weights=w, minlength=n_nodes)
    if wG is None:
        wG = G * w[:, None]
    # one bincount over (node, coordinate) pairs instead of one per coordinate
    flat = (assignment[:, None] * d + np.arange(d)).ravel()
    C = np.bincount(flat, weights=wG.ravel(), minlength=n_nodes * d).reshape(n_nodes, d)
    return V, C


def energy_gradient(
    emap: ElasticMap, Y: np.ndarray, G: np.ndarray, w: np.ndarray, assignment: np.ndarray
) -> np.ndarray:
    """dU/dY for a fixed assignment: 2 [(V/b + E + S) Y - C/b].

    Parameters
    ----------
    emap : ElasticMap
        The stiffnesses (E + S).
    Y : (N, d) ndarray
        Nodes [data units].
    G : (M, d) ndarray
        Data [data units].
    w : (M,) ndarray
        Data weights (b = sum w).
    assignment : (M,) ndarray of int
        The node of each data point.

    Returns
    -------
    (N, d) ndarray
        The gradient [data units].
    """
    b = float(np.sum(w))
    V, C = cluster_sums(G, w, assignment, emap.n_nodes)
    return 2.0 * (band_matvec(emap.stiffness_band(), Y) + (V / b)[:, None] * Y - C / b)
