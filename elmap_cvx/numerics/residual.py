"""The M-step's stationarity residual in one pass (compiled with Numba where it is installed).

For A = diag(v) + K (K the stiffness band E + S in upper banded storage, see :mod:`.bands`) and nodes
Y (N, d), :func:`stationarity_terms` returns

    |s|_inf, |s|_2^2, scale, energy scale, min_i v_i,    s = 2 (A Y - c),

with scale = 2 (|c|_inf + |diag(v) Y|_inf + |K Y|_inf) (the size of the gradient's terms) and energy
scale = tr(Y^T A Y) + 2 |tr(c^T Y)|. These are what the certificate of an unconstrained M-step needs
(:mod:`elmap_cvx.solvers.certified`); one compiled pass costs about a microsecond at N = 100, the
NumPy version some twenty calls.
"""

from __future__ import annotations

import numpy as np

try:
    import numba
except ImportError:  # pragma: no cover - exercised only where numba is not installed
    numba = None  # type: ignore[assignment]

__all__ = ["stationarity_terms", "stationarity_terms_numpy"]


def stationarity_terms_numpy(band: np.ndarray, v: np.ndarray, c: np.ndarray, Y: np.ndarray) -> tuple:
    """The reference implementation (NumPy) of :func:`stationarity_terms`.

    Parameters
    ----------
    band : (3, N) ndarray
        K = E + S in upper banded storage.
    v : (N,) ndarray
        Cluster shares (diag(v)).
    c : (N, d) ndarray
        Weighted cluster centres [data units].
    Y : (N, d) ndarray
        Nodes [data units].

    Returns
    -------
    tuple of 5 float
        |s|_inf, |s|_2^2, scale, energy scale, min_i v_i (module docstring).
    """
    from .bands import band_matvec

    KY = band_matvec(band, Y)
    VY = v[:, None] * Y
    AY = KY + VY
    s = 2.0 * (AY - c)
    return (
        float(np.abs(s).max()),
        float((s * s).sum()),
        2.0 * float(np.abs(c).max() + np.abs(VY).max() + np.abs(KY).max()),
        float((Y * AY).sum()) + 2.0 * abs(float((c * Y).sum())),
        float(v.min()),
    )


def _band_row(band, Y, i, k):
    """(K Y)[i, k] for the symmetric pentadiagonal K in upper banded storage."""
    N = Y.shape[0]
    out = band[2, i] * Y[i, k]
    if i + 1 < N:
        out += band[1, i + 1] * Y[i + 1, k]
    if i + 2 < N:
        out += band[0, i + 2] * Y[i + 2, k]
    if i >= 1:
        out += band[1, i] * Y[i - 1, k]
    if i >= 2:
        out += band[0, i] * Y[i - 2, k]
    return out


if numba is not None:  # inlined into the kernels below (a call per entry would cost more than the work)
    _band_row = numba.njit(inline="always", cache=True)(_band_row)


def _terms(band, v, c, Y):
    N, d = Y.shape
    s_inf = 0.0
    s_sq = 0.0
    c_inf = 0.0
    vy_inf = 0.0
    ky_inf = 0.0
    yay = 0.0
    cy = 0.0
    vmin = np.inf
    for i in range(N):
        if v[i] < vmin:
            vmin = v[i]
        for k in range(d):
            ky = _band_row(band, Y, i, k)
            vy = v[i] * Y[i, k]
            ay = ky + vy
            s = 2.0 * (ay - c[i, k])
            s_inf = max(s_inf, abs(s))
            s_sq += s * s
            c_inf = max(c_inf, abs(c[i, k]))
            vy_inf = max(vy_inf, abs(vy))
            ky_inf = max(ky_inf, abs(ky))
            yay += Y[i, k] * ay
            cy += c[i, k] * Y[i, k]
    return s_inf, s_sq, 2.0 * (c_inf + vy_inf + ky_inf), yay + 2.0 * abs(cy), vmin


_compiled_terms = numba.njit(cache=True, nogil=True)(_terms) if numba is not None else None


def stationarity_terms(band: np.ndarray, v: np.ndarray, c: np.ndarray, Y: np.ndarray) -> tuple:
    """(|s|_inf, |s|_2^2, scale, energy scale, min v) of the module docstring; compiled when Numba is
    installed and every input is finite (else the NumPy version).

    Parameters
    ----------
    band : (3, N) ndarray
        K = E + S in upper banded storage.
    v : (N,) ndarray
        Cluster shares (diag(v)).
    c : (N, d) ndarray
        Weighted cluster centres [data units].
    Y : (N, d) ndarray
        Nodes [data units].

    Returns
    -------
    tuple of 5 float
    """
    if _compiled_terms is None:
        return stationarity_terms_numpy(band, v, c, Y)
    return _compiled_terms(
        np.ascontiguousarray(band, dtype=float),
        np.ascontiguousarray(v, dtype=float),
        np.ascontiguousarray(c, dtype=float),
        np.ascontiguousarray(Y, dtype=float),
    )


def _bound_terms(band, v, c, Z, lower, upper, pin_pos, pinned, active, grad, bound_mult):
    """One pass over an M-step answer Z with pins and bounds only (see :func:`bound_terms`)."""
    N, d = Z.shape
    primal = 0.0
    stat = 0.0
    comp = 0.0
    lam_sum = 0.0
    c_inf = 0.0
    vy_inf = 0.0
    ky_inf = 0.0
    yay = 0.0
    cy = 0.0
    ssq = 0.0
    vmin = np.inf
    for i in range(N):
        pin_sq = 0.0
        if not pinned[i] and v[i] < vmin:
            vmin = v[i]
        for k in range(d):
            z = Z[i, k]
            ky = _band_row(band, Z, i, k)
            vy = v[i] * z
            ay = ky + vy
            g = 2.0 * (ay - c[i, k])
            grad[i, k] = g
            c_inf = max(c_inf, abs(c[i, k]))
            vy_inf = max(vy_inf, abs(vy))
            ky_inf = max(ky_inf, abs(ky))
            yay += z * ay
            cy += c[i, k] * z
            bound_mult[i, k] = 0.0
            if pinned[i]:
                diff = z - pin_pos[i, k]
                pin_sq += diff * diff
                continue
            lo_slack = z - lower[i, k]  # inf where the side is open
            hi_slack = upper[i, k] - z
            primal = max(primal, -lo_slack, -hi_slack)
            s = g
            if lo_slack <= active:  # at the lower bound: g - lambda = 0, lambda >= 0
                lam = max(g, 0.0)
                bound_mult[i, k] = -lam
                s = g - lam
                comp = max(comp, lam * abs(lo_slack))
                lam_sum += lam * lo_slack
            elif hi_slack <= active:  # at the upper bound: g + lambda = 0
                lam = max(-g, 0.0)
                bound_mult[i, k] = lam
                s = g + lam
                comp = max(comp, lam * abs(hi_slack))
                lam_sum += lam * hi_slack
            stat = max(stat, abs(s))
            ssq += s * s
        if pinned[i]:
            primal = max(primal, np.sqrt(pin_sq))
    return (primal, stat, comp, lam_sum, 2.0 * (c_inf + vy_inf + ky_inf), yay + 2.0 * abs(cy), ssq, vmin)


_compiled_bound_terms = numba.njit(cache=True, nogil=True)(_bound_terms) if numba is not None else None


def bound_terms(band, v, c, Z, lower, upper, pin_pos, pinned, active):
    """Certificate terms of an M-step answer Z with pins and bounds only, in one pass. Bounds with slack
    <= ``active`` are active; their multipliers are the closed-form non-negative least squares of a
    coordinate (``Certificate``'s definitions).

    Parameters
    ----------
    band : (3, N) ndarray
        K = E + S in upper banded storage.
    v : (N,) ndarray
        Cluster shares.
    c : (N, d) ndarray
        Weighted cluster centres [data units].
    Z : (N, d) ndarray
        The answer [data units].
    lower, upper : (N, d) ndarray
        Bounds, +-inf where open [data units].
    pin_pos : (N, d) ndarray
        Pinned positions (read where ``pinned``).
    pinned : (N,) ndarray of bool
        The pinned nodes.
    active : float
        Slack at or below which a bound is active [data units].

    Returns
    -------
    terms : tuple of 8 float
        (primal, stationarity, complementarity, sum lambda*slack, scale, energy scale, |s|^2 off the pins,
        min v off the pins).
    grad : (N, d) ndarray
        The gradient 2 (A Z - c).
    mult : (N, d) ndarray
        The bound multipliers (+ at upper, - at lower).
    """
    N, d = Z.shape
    grad = np.empty((N, d))
    mult = np.empty((N, d))
    fn = _compiled_bound_terms if _compiled_bound_terms is not None else _bound_terms
    terms = fn(
        np.ascontiguousarray(band, dtype=float),
        np.ascontiguousarray(v, dtype=float),
        np.ascontiguousarray(c, dtype=float),
        np.ascontiguousarray(Z, dtype=float),
        np.ascontiguousarray(lower, dtype=float),
        np.ascontiguousarray(upper, dtype=float),
        np.ascontiguousarray(pin_pos, dtype=float),
        np.ascontiguousarray(pinned, dtype=np.bool_),
        float(active),
        grad,
        mult,
    )
    return terms, grad, mult
