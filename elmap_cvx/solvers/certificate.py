"""The optimality certificate of an M-step answer, its multipliers, and the polish that repairs it.

The M-step in the unit-free frame (:mod:`.frame`) is

    min_Z f(Z) = tr(Z^T A Z) - 2 tr(c^T Z),   A = diag(v) + E + S   (banded, PSD),

subject to hard constraints that each act on one node: pins z_k = p, bounds l <= z_ik <= u,
half-spaces n^ . z_i <= h (|n^| = 1), balls and tubes ||z_i - q|| <= r. Given an answer Z from any
backend, :func:`certify` computes

* **primal**: the largest violation of any constraint (unit-free lengths);
* **multipliers**: for each constraint active at Z (slack <= ``active``), lambda >= 0 (inequalities;
  any sign for pins) minimising the stationarity residual node by node (every constraint acts on one
  node, so this is a small non-negative least squares per node; bound-only nodes in closed form);
* **stationarity**: ||grad f(Z) + sum_j lambda_j grad g_j(Z)||_inf, grad f = 2 (A Z - c);
* **complementarity**: max_j lambda_j |g_j(Z)| over the constraints given a multiplier;
* **gap**: f(Z) minus the Lagrangian dual bound q(lambda) = min_Z L(Z, lambda). With the cones
  written as (||z - q||^2 - r^2) / (2 r) <= 0 (same gradient on the sphere) the Lagrangian is
  quadratic and f(Z) - q(lambda) = -sum_j lambda_j g_j(Z) + (1/4) s^T (A + D/2)^-1 s, s the
  stationarity residual, D the cones' lambda/r on the diagonal: one banded solve. The gap bounds
  f(Z) - f* from above (weak duality), so a small gap proves Z optimal to that accuracy.

Stationarity and complementarity are measured relative to the size of the gradient's terms,
``scale`` = |2 c|_inf + |2 diag(v) Z|_inf + |2 (E + S) Z|_inf; the gap relative to the energy's terms.
Custom CVXPY constraints cannot be certified here (no multipliers): problems with them are checked
for the built-in kinds only, which :attr:`Certificate.partial` says.

:func:`polish` repairs an answer that fails: it holds the constraints active at Z (slack below a
looser threshold) as equalities and solves the equality-constrained QP exactly (a sparse KKT
system; each held cone by Newton's method on its KKT conditions: the sphere linearised at Z with its
curvature nu (I - n n^T) / ||z - q|| added to the Hessian, nu the multiplier of the last solve, then
the node projected back onto the sphere, repeated; quadratic near the answer for any distance of the
node's free optimum from the centre, where the curvature-free step is a fixed-point iteration with
factor |1 - rho / r| that diverges beyond rho = 2 r), then drops
constraints whose multiplier has the wrong sign and adds violated ones, a few rounds, like one
primal active-set method started at the backend's active set.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, TypedDict

import numpy as np
import scipy.sparse as sp
from scipy.linalg import LinAlgError
from scipy.optimize import nnls
from scipy.sparse.linalg import splu

from ..constraints import ConstraintSet
from ..numerics.bands import band_matvec, band_to_dense
from ..numerics.residual import bound_terms
from .banded import banded_solve
from .base import box_bounds

__all__ = ["Certificate", "Tolerances", "certify", "polish", "objective"]


@dataclass(frozen=True)
class Tolerances:
    """What a certified M-step answer must meet (unit-free frame): primal violation <= ``primal``
    [half extents]; stationarity and complementarity <= ``dual`` x scale; gap <= ``gap`` x energy
    scale; constraints with slack <= ``active`` get a multiplier."""

    primal: float = 1e-9
    dual: float = 1e-7
    gap: float = 1e-9
    active: float = 1e-9


DEFAULT_TOLERANCES = Tolerances()

#: an inequality row's key: (kind "halfspace" | "ball" | "tube", (constraint index, row within it))
RowKey = tuple[str, tuple[int, int]]
#: one inequality row: (node, gradient (d,), value g(Z), kind, (constraint index, row), radius or None)
Row = tuple[int, np.ndarray, float, str, tuple[int, int], float | None]
#: a held constraint: ("bounds", (node, coordinate)) or ("rows", RowKey)
HeldKey = tuple[str, Any]


class Held(TypedDict):
    """The working set of :func:`polish`: bounds (node, coordinate) -> side (+1 upper, -1 lower), rows."""

    bounds: dict[tuple[int, int], int]
    rows: set[RowKey]


@dataclass
class Certificate:
    """Residuals of one M-step answer (see the module docstring) and whether they meet the tolerances."""

    primal: float
    stationarity: float
    complementarity: float
    gap: float
    scale: float
    energy_scale: float
    ok: bool
    partial: bool = False
    #: (N, d) pin multipliers, (N, d) bound multipliers (+ at upper, - at lower), per-row half-space,
    #: ball and tube multipliers, all in the unit-free frame (energy per unit length)
    multipliers: dict[str, Any] | None = None

    def describe(self) -> str:
        """The residuals in one line, each with the scale it is relative to."""
        return (
            f"primal violation {self.primal:.2e}, stationarity {self.stationarity:.2e}, "
            f"complementarity {self.complementarity:.2e} (relative to gradient scale {self.scale:.2e}), "
            f"duality gap {self.gap:.2e} (energy scale {self.energy_scale:.2e})"
        )


def objective(band: np.ndarray, v: np.ndarray, c: np.ndarray, Z: np.ndarray) -> float:
    """f(Z) = tr(Z^T A Z) - 2 tr(c^T Z) with A = diag(v) + band."""
    AZ = band_matvec(band, Z) + v[:, None] * Z
    return float(np.sum(Z * AZ) - 2.0 * np.sum(c * Z))


def _rows(cs: ConstraintSet, Z: np.ndarray) -> list[Row]:
    """Every inequality as (node, gradient (d,), value g(Z), kind, key) with g <= 0 feasible.

    Bounds are handled separately (closed form); here: half-spaces, balls, tubes."""
    out: list[Row] = []
    for hi, (nodes, unit, h) in enumerate(cs.halfspaces):
        vals = Z[nodes] @ unit - h
        for j, i in enumerate(nodes):
            out.append((int(i), unit, float(vals[j]), "halfspace", (hi, j), None))
    for bi, (k, q, r) in enumerate(cs.balls):
        diff = Z[k] - q
        dist = float(np.linalg.norm(diff))
        out.append((int(k), diff / dist if dist > 0 else np.zeros_like(diff), dist - r, "ball", (bi, 0), r))
    for ti, (nodes, centres, r) in enumerate(cs.tubes):
        diff = Z[nodes] - centres
        dist = np.linalg.norm(diff, axis=1)
        for j, i in enumerate(nodes):
            g = diff[j] / dist[j] if dist[j] > 0 else np.zeros(Z.shape[1])
            out.append((int(i), g, float(dist[j] - r), "tube", (ti, j), r))
    return out


class Prepared:
    """What a certificate needs of a constraint set that does not change during a fit (masks, pin
    indices and positions, the non-pinned rows of the band), computed once."""

    def __init__(self, cs: ConstraintSet) -> None:
        self.cs = cs
        lower, upper = box_bounds(cs)
        self.lo_fin = np.isfinite(lower)
        self.hi_fin = np.isfinite(upper)
        self.lower = np.where(self.lo_fin, lower, 0.0)
        self.upper = np.where(self.hi_fin, upper, 0.0)
        self.pins = np.array(sorted(cs.pins), dtype=int)
        self.pin_pos = np.array([cs.pins[k] for k in sorted(cs.pins)], dtype=float).reshape(-1, cs.dim)
        self.keep = np.ones(cs.n_nodes, dtype=bool)
        self.keep[self.pins] = False
        self.has_rows = bool(cs.halfspaces or cs.balls or cs.tubes)
        self.checkable = bool(cs.kinds() - {"custom"})
        self.pinned = ~self.keep
        self.pin_grid = np.zeros((cs.n_nodes, cs.dim))
        self.pin_grid[self.pins] = self.pin_pos


def certify(
    cs: ConstraintSet,
    band: np.ndarray,
    v: np.ndarray,
    c: np.ndarray,
    Z: np.ndarray,
    tol: Tolerances = DEFAULT_TOLERANCES,
    prepared: Prepared | None = None,
) -> Certificate:
    """The certificate of nodes Z (N, d) for the M-step (band, v, c) under constraints ``cs``, all
    in the unit-free frame (module docstring). ``prepared``: :class:`Prepared` of ``cs``, to reuse
    over many calls."""
    pr = prepared if prepared is not None and prepared.cs is cs else Prepared(cs)
    Z = np.asarray(Z, dtype=float)
    N, d = Z.shape
    if not pr.has_rows:
        return _certify_bounds(cs, band, v, c, Z, tol, pr)
    KZ = band_matvec(band, Z)
    VZ = v[:, None] * Z
    grad = KZ + VZ
    energy_scale = float((Z * grad).sum())
    grad -= c
    grad *= 2.0
    scale = 2.0 * float(np.abs(c).max() + np.abs(VZ).max() + np.abs(KZ).max()) or 1.0
    energy_scale = energy_scale + 2.0 * abs(float((c * Z).sum())) or 1.0
    # bounds: slacks (0 where a side is open), violation, multipliers coordinate-wise in closed form
    lo_slack = np.where(pr.lo_fin, Z - pr.lower, 0.0)
    hi_slack = np.where(pr.hi_fin, pr.upper - Z, 0.0)
    primal = max(0.0, -float(lo_slack.min()), -float(hi_slack.min()))
    if pr.pins.size:
        primal = max(primal, float(np.sqrt(((Z[pr.pins] - pr.pin_pos) ** 2).sum(axis=1).max())))
    at_lo = pr.lo_fin & (lo_slack <= tol.active)
    at_hi = pr.hi_fin & (hi_slack <= tol.active) & ~at_lo
    bound_mult = np.where(at_hi, np.maximum(-grad, 0.0), 0.0)  # r + lambda e = 0 at an upper bound
    bound_mult -= np.where(at_lo, np.maximum(grad, 0.0), 0.0)  # r - lambda e = 0 at a lower bound
    s = grad + bound_mult  # stationarity residual
    comp = 0.0
    lam_sum = 0.0  # sum_j lambda_j (-g_j), the complementarity part of the gap
    diag_extra: np.ndarray | None = None  # D/2: the cones' lambda / (2 r), per node
    row_mult: dict[RowKey, float] = {}
    if pr.has_rows:
        rows = _rows(cs, Z)
        primal = max(primal, max((r[2] for r in rows), default=0.0))
        active_rows = [r for r in rows if r[2] >= -tol.active]
        by_node: dict[int, list[Row]] = {}
        for r in active_rows:
            by_node.setdefault(r[0], []).append(r)
        diag_extra = np.zeros(N)
        for i, node_rows in by_node.items():
            if i in cs.pins:
                continue
            # columns: the active rows' gradients and this node's active bounds (+e_k upper, -e_k lower)
            cols = [r[1] for r in node_rows]
            bk = [(k, +1.0) for k in np.flatnonzero(at_hi[i])] + [(k, -1.0) for k in np.flatnonzero(at_lo[i])]
            for k, sign in bk:
                e = np.zeros(d)
                e[k] = sign
                cols.append(e)
            B = np.column_stack(cols)
            lam, _ = nnls(B, -grad[i])
            s[i] = grad[i] + B @ lam
            for j, r in enumerate(node_rows):
                row_mult[(r[3], r[4])] = lam[j]
                if r[3] != "halfspace" and lam[j] > 0:
                    radius = r[5]
                    assert radius is not None, "ball and tube rows carry their radius"
                    diag_extra[i] += lam[j] / (2.0 * radius)
            bound_mult[i] = 0.0
            for j, (k, sign) in enumerate(bk):
                bound_mult[i, k] += sign * lam[len(node_rows) + j]
        for r in active_rows:
            lam = row_mult.get((r[3], r[4]), 0.0)
            comp = max(comp, lam * abs(r[2]))
            lam_sum += lam * (-r[2])
    # a bound's complementarity: lambda times its slack (on the side it acts)
    side_slack = np.where(bound_mult < 0, lo_slack, hi_slack)
    prod = np.abs(bound_mult) * side_slack
    comp = max(comp, float(np.abs(prod).max()))
    lam_sum += float(prod.sum())
    pin_mult = np.zeros((N, d))
    if pr.pins.size:  # a pin's multiplier takes the whole residual of its node
        pin_mult[pr.pins] = -grad[pr.pins]
        s[pr.pins] = 0.0
        bound_mult[pr.pins] = 0.0
    stationarity = float(np.abs(s).max())
    gap = lam_sum + _stationarity_gap(
        band, v if diag_extra is None else v + diag_extra, s, pr, 1e-3 * tol.gap * energy_scale, tol.dual * scale
    )
    primal = primal if pr.checkable else 0.0
    ok = (
        primal <= tol.primal
        and stationarity <= tol.dual * scale
        and comp <= tol.dual * scale
        and abs(gap) <= tol.gap * energy_scale
    )
    mult = {"pins": pin_mult, "bounds": bound_mult, "rows": row_mult}
    return Certificate(primal, stationarity, comp, gap, scale, energy_scale, bool(ok), bool(cs.custom), mult)


def _certify_bounds(
    cs: ConstraintSet, band: np.ndarray, v: np.ndarray, c: np.ndarray, Z: np.ndarray, tol: Tolerances, pr: Prepared
) -> Certificate:
    """:func:`certify` for pins and bounds only, in one compiled pass
    (:func:`~elmap_cvx.numerics.residual.bound_terms`)."""
    (primal, stat, comp, lam_sum, scale, energy_scale, ssq, vmin), grad, bound_mult = bound_terms(
        band, v, c, Z, *box_bounds(cs), pr.pin_grid, pr.pinned, tol.active
    )
    scale, energy_scale = scale or 1.0, energy_scale or 1.0
    negligible = 1e-3 * tol.gap * energy_scale
    if vmin > 0 and 0.25 * ssq / vmin <= negligible:
        stat_gap = 0.25 * ssq / vmin
    else:
        s = grad + bound_mult
        s[pr.pins] = 0.0
        stat_gap = _stationarity_gap(band, v, s, pr, negligible, tol.dual * scale)
    gap = lam_sum + stat_gap
    primal = primal if pr.checkable else 0.0
    ok = (
        primal <= tol.primal
        and stat <= tol.dual * scale
        and comp <= tol.dual * scale
        and abs(gap) <= tol.gap * energy_scale
    )
    pin_mult = np.zeros((cs.n_nodes, cs.dim))
    pin_mult[pr.pins] = -grad[pr.pins]
    mult = {"pins": pin_mult, "bounds": bound_mult, "rows": {}}
    return Certificate(primal, stat, comp, gap, scale, energy_scale, bool(ok), bool(cs.custom), mult)


def _stationarity_gap(
    band: np.ndarray,
    diag: np.ndarray,
    s: np.ndarray,
    pr: Prepared,
    negligible: float = 0.0,
    residual_tol: float = 0.0,
) -> float:
    """(1/4) s^T (A + D/2)^-1 s, with pinned nodes removed (their multipliers absorb s there).

    When every kept node has data (v_i > 0), A + D/2 >= diag(v) (E, S, D are PSD), so the term is at
    most |s|^2 / (4 min v): returned as it is when that bound is below 1e-16 (the exact backends'
    residuals), which spares the banded solve; the gap stays an upper bound.

    A singular A + D/2 (nodes without data and lambda = 0): s is split into its part in the range of
    the matrix (least squares, giving the gap) and the rest. The rest is round-off in any direction
    when s is round-off, so it is accepted when it is below ``residual_tol`` (the stationarity
    tolerance, the same bound s itself is held to); larger, the Lagrangian is unbounded below at
    these multipliers and the gap is inf."""
    if not pr.keep.any():
        return 0.0
    vk = diag[pr.keep] if pr.pins.size else diag
    sk = s[pr.keep] if pr.pins.size else s
    vmin = float(vk.min())
    if vmin > 0:
        bound = 0.25 * float((sk * sk).sum()) / vmin
        if bound <= negligible:
            return bound
    ab = band.copy()
    ab[2] += diag
    if pr.pins.size:
        from .banded import submatrix_band

        ab = submatrix_band(ab, pr.keep)
        s = s[pr.keep]
    try:
        x = banded_solve(ab, s)
    except LinAlgError:
        A = band_to_dense(ab)
        x = np.linalg.lstsq(A, s, rcond=None)[0]
        if np.abs(A @ x - s).max() > max(1e-9 * (np.abs(s).max() + 1e-300), residual_tol):
            return np.inf  # the Lagrangian is unbounded below: no dual bound at these multipliers
    return 0.25 * float((s * x).sum())


# ---------------------------------------------------------------------------------------------------
# polish


def _equality_rows(
    cs: ConstraintSet, Z: np.ndarray, held: Held
) -> tuple[list[list[int]], list[list[float]], list[float], list[tuple[HeldKey | None, float]]]:
    """The held constraints as equality rows: (columns, values, right-hand side, key, sign) lists,
    sign such that sign * nu >= 0 is the right sign of the multiplier nu of the row."""
    N, d = Z.shape
    lower, upper = box_bounds(cs)
    idx: list[list[int]] = []
    vals: list[list[float]] = []
    rhs: list[float] = []
    keys: list[tuple[HeldKey | None, float]] = []
    for k, p in cs.pins.items():
        for j in range(d):
            idx.append([k * d + j])
            vals.append([1.0])
            rhs.append(float(p[j]))
            keys.append((None, 0.0))
    for (i, j), side in held["bounds"].items():
        idx.append([i * d + j])
        vals.append([1.0])
        rhs.append(float(upper[i, j] if side > 0 else lower[i, j]))
        keys.append((("bounds", (i, j)), float(side)))
    for key in sorted(held["rows"]):
        kind, (a, b) = key
        if kind == "halfspace":
            nodes, unit, h = cs.halfspaces[a]
            i, n, e = int(nodes[b]), unit, float(h)
        else:
            i, q, r = _cone(cs, key)
            diff = Z[i] - q
            n = diff / (np.linalg.norm(diff) or 1.0)
            e = float(n @ q + r)
        idx.append(list(i * d + np.arange(d)))
        vals.append(list(n))
        rhs.append(e)
        keys.append((("rows", key), 1.0))
    return idx, vals, rhs, keys


def _cone(cs: ConstraintSet, key: RowKey) -> tuple[int, np.ndarray, float]:
    """A ball or tube row as (node, centre q, radius r): ||z_node - q|| <= r."""
    kind, (a, b) = key
    if kind == "ball":
        i, q, r = cs.balls[a]
        return int(i), q, r
    nodes, centres, r = cs.tubes[a]
    return int(nodes[b]), centres[b], r


def _cone_curvature(cs: ConstraintSet, Z: np.ndarray, held: Held, nu: dict[RowKey, float]) -> sp.csc_matrix | None:
    """sum_j nu_j (I - n_j n_j^T) / ||z_i - q_j|| over the held cones with nu_j > 0 (the Hessian of
    nu_j (||z_i - q_j|| - r_j) at Z, node-major), or None if there is none."""
    N, d = Z.shape
    rows: list[np.ndarray] = []
    cols: list[np.ndarray] = []
    vals: list[np.ndarray] = []
    for key in sorted(held["rows"]):  # sorted: the same sums in every process
        lam = nu.get(key, 0.0)
        if key[0] == "halfspace" or not lam > 0:
            continue
        i, q, _ = _cone(cs, key)
        diff = Z[i] - q
        dist = float(np.linalg.norm(diff))
        if dist <= 0:
            continue
        n = diff / dist
        ix = i * d + np.arange(d)
        rows.append(np.repeat(ix, d))
        cols.append(np.tile(ix, d))
        vals.append((lam / dist * (np.eye(d) - np.outer(n, n))).reshape(-1))
    if not vals:
        return None
    data = (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols)))
    return sp.csc_matrix(data, shape=(N * d, N * d))


def _hessian(band: np.ndarray, v: np.ndarray, d: int) -> sp.csc_matrix:
    """2 (diag(v) + E + S) kron I_d, node-major (x[i d + k] = Z[i, k])."""
    n = band.shape[1] * d
    H = sp.diags(np.repeat(band[2] + v, d), 0, shape=(n, n))
    for off in (1, 2):
        blk = sp.diags(np.repeat(band[2 - off, off:], d), off * d, shape=(n, n))
        H = H + blk + blk.T
    return (2.0 * H).tocsc()


def _kkt_solve(
    cs: ConstraintSet,
    band: np.ndarray,
    v: np.ndarray,
    c: np.ndarray,
    Z: np.ndarray,
    held: Held,
    nu: dict[RowKey, float] | None = None,
) -> tuple[np.ndarray, dict[HeldKey, float]]:
    """min f(Z) s.t. the held constraints as equalities (cones linearised at Z), by a sparse KKT
    solve for the step from Z (minimum-norm least squares if the KKT matrix is singular). ``nu``:
    multiplier estimates of the held cones, whose curvature (:func:`_cone_curvature`) joins the
    Hessian of the step (a Newton step on the KKT conditions; none: the plain linearisation).
    Returns the nodes and the signed multipliers (sign * nu, >= 0 when right) of the held inequalities."""
    N, d = Z.shape
    n = N * d
    H = _hessian(band, v, d)
    curv = _cone_curvature(cs, Z, held, nu) if nu else None
    top = 2.0 * np.asarray(c, dtype=float).reshape(-1)
    if curv is not None:  # (H + C) x + B^T nu = 2 c + C Z: the step's model keeps f's gradient at Z
        H = (H + curv).tocsc()
        top = top + curv @ Z.reshape(-1)
    idx, vals, rhs, keys = _equality_rows(cs, Z, held)
    m = len(rhs)
    if m:
        rows = np.concatenate([np.full(len(ix), r) for r, ix in enumerate(idx)])
        B = sp.csc_matrix((np.concatenate(vals), (rows, np.concatenate(idx))), shape=(m, n))
        K = sp.bmat([[H, B.T], [B, None]], format="csc")
    else:
        K = H
    b = np.concatenate([top, np.asarray(rhs, dtype=float)])
    x0 = np.concatenate([Z.reshape(-1), np.zeros(m)])
    r0 = b - K @ x0
    try:
        step = splu(K).solve(r0)
        if not np.isfinite(step).all():
            raise RuntimeError("non-finite step")
    except (RuntimeError, ValueError):
        step = np.linalg.lstsq(K.toarray(), r0, rcond=None)[0]
    x = x0 + step
    signed = {key: sign * x[n + r] for r, (key, sign) in enumerate(keys) if key is not None}
    return x[:n].reshape(N, d), signed


def _project_cones(cs: ConstraintSet, Z: np.ndarray, held: Held) -> np.ndarray:
    """Nodes of held cone constraints moved radially onto their spheres."""
    Z = Z.copy()
    for key in sorted(held["rows"]):
        if key[0] == "halfspace":
            continue
        i, q, r = _cone(cs, key)
        diff = Z[i] - q
        dist = np.linalg.norm(diff)
        if dist > 0:
            Z[i] = q + diff * (r / dist)
    return Z


def polish(
    cs: ConstraintSet,
    band: np.ndarray,
    v: np.ndarray,
    c: np.ndarray,
    Z: np.ndarray,
    tol: Tolerances = DEFAULT_TOLERANCES,
    threshold: float = 1e-5,
    rounds: int = 20,
) -> tuple[np.ndarray, Certificate]:
    """An exact solution on the active set of Z (module docstring) and its certificate; the best
    answer found (by its worst residual over tolerance) is returned if none meets the tolerances."""
    Z = np.asarray(Z, dtype=float)
    best = (Z, certify(cs, band, v, c, Z, tol))
    if cs.custom:
        return best
    held = _active_at(cs, Z, threshold)
    has_cones = bool(cs.balls or cs.tubes)
    # the cones' multiplier estimates for the first Newton step: the certificate's, at Z
    nu: dict[RowKey, float] = dict(best[1].multipliers["rows"]) if has_cones and best[1].multipliers else {}
    for _ in range(rounds):
        W = Z
        signed: dict[HeldKey, float] = {}
        for _inner in range(12 if has_cones else 1):  # cones: Newton step, project, until settled
            W_new, signed = _kkt_solve(cs, band, v, c, W, held, nu)
            W_new = _project_cones(cs, W_new, held)
            nu = {key[1]: lam for key, lam in signed.items() if key[0] == "rows"}
            settled = np.abs(W_new - W).max() <= 1e-15 * (1.0 + np.abs(W).max())
            W = W_new
            if settled:
                break
        cert = certify(cs, band, v, c, W, tol)
        if _badness(cert, tol) < _badness(best[1], tol):
            best = (W, cert)
        if cert.ok:
            return W, cert
        if not _update_active(cs, W, held, signed, cert, tol):
            break
        Z = W
    return best


def _badness(cert: Certificate, tol: Tolerances) -> float:
    """The worst residual as a multiple of its tolerance (< 1 for a certified answer)."""
    return max(
        cert.primal / tol.primal,
        cert.stationarity / (tol.dual * cert.scale),
        cert.complementarity / (tol.dual * cert.scale),
        abs(cert.gap) / (tol.gap * cert.energy_scale),
    )


def _active_at(cs: ConstraintSet, Z: np.ndarray, threshold: float) -> Held:
    """Constraints with slack <= threshold at Z, pinned nodes left out (the pin decides there)."""
    pinned = set(cs.pins)
    lower, upper = box_bounds(cs)
    bounds: dict[tuple[int, int], int] = {}
    for i, j in np.argwhere(np.isfinite(upper) & (upper - Z <= threshold)):
        if int(i) not in pinned:
            bounds[(int(i), int(j))] = +1
    for i, j in np.argwhere(np.isfinite(lower) & (Z - lower <= threshold)):
        if int(i) not in pinned and (int(i), int(j)) not in bounds:
            bounds[(int(i), int(j))] = -1
    rows = {(r[3], r[4]) for r in _rows(cs, Z) if r[2] >= -threshold and r[0] not in pinned}
    return {"bounds": bounds, "rows": rows}


def _update_active(
    cs: ConstraintSet, Z: np.ndarray, held: Held, signed: dict[HeldKey, float], cert: Certificate, tol: Tolerances
) -> bool:
    """One primal active-set update: hold the most violated constraint, else release the held one
    whose multiplier has the most wrong sign. True if the set changed."""
    pinned = set(cs.pins)
    lower, upper = box_bounds(cs)
    worst = tol.primal
    add: tuple[str, Any, int | None] | None = None  # ("bounds", (node, coordinate), side) or ("rows", RowKey, None)
    for bound, side, viol in ((upper, +1, Z - upper), (lower, -1, lower - Z)):
        viol = np.where(np.isfinite(bound), viol, -np.inf)
        i, j = (int(x) for x in np.unravel_index(int(np.argmax(viol)), viol.shape))
        if viol[i, j] > worst and (i, j) not in held["bounds"] and i not in pinned:
            worst, add = float(viol[i, j]), ("bounds", (i, j), side)
    for r in _rows(cs, Z):
        if r[2] > worst and (r[3], r[4]) not in held["rows"] and r[0] not in pinned:
            worst, add = r[2], ("rows", (r[3], r[4]), None)
    if add is not None:
        if add[0] == "bounds":
            assert add[2] is not None, "a bound is held on a side"
            held["bounds"][add[1]] = add[2]
        else:
            held["rows"].add(add[1])
        return True
    drop = min(signed.items(), key=lambda kv: kv[1], default=(None, 0.0))
    if drop[0] is None or drop[1] >= -tol.dual * cert.scale:
        return False
    kind, key = drop[0]
    if kind == "bounds":
        held["bounds"].pop(key, None)
    else:
        held["rows"].discard(key)
    return True
