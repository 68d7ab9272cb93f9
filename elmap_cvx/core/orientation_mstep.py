"""The orientation M-step of an orientation elastic map (:mod:`elmap_cvx.core.orientation_map`): the rotation
energy U_rot (:func:`rotation_energy`), the unrolled tangent chart at the node orientations with the orientation
constraints on it, the bending correction that makes the chart model exact to first order, and one chart M-step
with backtracking on U_rot."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .. import solvers as solver_registry
from ..constraints import Box, HalfSpace, ViaPoint, compile_constraints
from ..solvers.certified import CertifiedMStep
from ..solvers.frame import frame_of
from .model import ElasticMap, cluster_sums
from .orientation_constraints import ToolAxisWithin, _rotate_towards
from .so3 import (
    exp_vectors as _exp,
    inverse_left_jacobians as _inverse_left_jacobians,
    log_matrices as _log,
    qangle as _qangle,
    qlog as _qlog,
    qrel as _qrel,
    quat as _quat,
    steps as _steps,
)

__all__ = ["rotation_energy"]

_HALVINGS = 40


def rotation_energy(
    emap: ElasticMap, R: np.ndarray, Q: np.ndarray, w: np.ndarray, assignment: np.ndarray
) -> tuple[float, float, float]:
    """The three terms of U_rot [rad^2] (data, stretching, bending) for node orientations R (N, 3, 3),
    data orientations Q (M, 3, 3), weights w (M,) and the assignment (M,)."""
    return _rotation_energy(emap, R, _quat(R), _quat(Q), w, assignment)


def _rotation_energy(emap, R, qR, qQ, w, assignment) -> tuple[float, float, float]:
    theta = _qangle(_qrel(qQ, qR[assignment]))
    d = _steps(R, qR)
    data = float(np.dot(w, theta * theta) / np.sum(w))
    stretch = float(np.dot(emap.lam, np.einsum("ij,ij->i", d, d)))
    bend = 0.0
    if emap.n_nodes >= 3:
        dd = d[1:] - d[:-1]
        bend = float(np.dot(emap.mu, np.einsum("ij,ij->i", dd, dd)))
    return data, stretch, bend


class _Chart:
    """The unrolled tangent chart at the node orientations Rbar (N, 3, 3): offsets a (N, 3)."""

    def __init__(self, Rbar: np.ndarray, qbar: np.ndarray) -> None:
        self.Rbar = Rbar
        self.qbar = qbar
        self.a = np.vstack([np.zeros((1, 3)), np.cumsum(_steps(Rbar, qbar), axis=0)])

    def data(self, qQ: np.ndarray, assignment: np.ndarray) -> np.ndarray:
        """u_j = a_a(j) + log(Q_j Rbar_a(j)^T) (M, 3) (from quaternions qQ (M, 4))."""
        return self.a[assignment] + _qlog(_qrel(qQ, self.qbar[assignment]))

    def constraints(self, vias: dict, cones: Sequence[ToolAxisWithin], trust: float, margin: float) -> list:
        """The orientation constraints as convex constraints on the chart coordinates z (N, 3)."""
        out: list[ViaPoint | Box | HalfSpace] = [
            ViaPoint(self.a[k] + _log((R @ self.Rbar[k].T)[None])[0], node=k) for k, R in vias.items()
        ]
        for cone in cones:
            theta = math.radians(cone.max_angle)
            for k in cone.node_indices(self.a.shape[0]):
                if k in vias:
                    continue
                phi = float(cone.angles(self.Rbar[k])[0])
                if phi < theta / 2:  # inner ball (as a box): the axis moves by at most |w|
                    r = (theta - phi) / math.sqrt(3.0)
                    out.append(Box(self.a[k] - r, self.a[k] + r, nodes=[int(k)]))
                    continue
                abar = self.Rbar[k] @ np.asarray(cone.tool_axis)
                n = np.cross(abar, np.asarray(cone.direction))
                n /= np.linalg.norm(n)
                # phi - n . (z_k - a_k) <= theta - margin
                out.append(HalfSpace(-n, theta - margin - phi - float(n @ self.a[k]), nodes=[int(k)]))
                out.append(Box(self.a[k] - trust, self.a[k] + trust, nodes=[int(k)]))
        return out


def _bending_correction(rmap: ElasticMap, d: np.ndarray) -> np.ndarray:
    """l (N, 3): the exact gradient of the bending sum_i mu_i |d_{i+1} - d_i|^2 with respect to the chart
    perturbations w at w = 0, minus the chart's own (identity Jacobians). Data and stretching need none:
    J^T phi = phi makes their chart gradients exact. With C/b - l/2 in the M-step the chart model is
    exact to first order, so its fixed point (no step) is a stationary point of U_rot."""
    n = d.shape[0] + 1
    out = np.zeros((n, 3))
    if n < 3:
        return out
    r = d[1:] - d[:-1]
    q = np.zeros_like(d)  # dB / d d_i
    q[1:] += 2.0 * rmap.mu[:, None] * r
    q[:-1] -= 2.0 * rmap.mu[:, None] * r
    J = _inverse_left_jacobians(d)  # d d_i / d w_{i+1} = J_i, d d_i / d w_i = -J_i^T
    out[1:] += np.einsum("nji,nj->ni", J, q) - q
    out[:-1] += -np.einsum("nij,nj->ni", J, q) + q
    return out


def _as_solver(name: str, problem, G):
    fallbacks: tuple = ()
    if name == "auto":
        name, *rest = solver_registry.candidates(problem)
        fallbacks = tuple(rest)
    return CertifiedMStep(name, solver_registry.get(name), problem, lambda: frame_of(G), fallbacks=fallbacks)


def _orientation_step(emap, R, qQ, w, b, assignment, vias, cones, trust, margin, solver, ls, cache):
    """One chart M-step with backtracking; returns the accepted orientations and the largest rotation
    of a node in the step [rad] (0 if no step was accepted)."""
    n = R.shape[0]
    qR = _quat(R)
    chart = _Chart(R, qR)
    U = chart.data(qQ, assignment)
    V, C = cluster_sums(U, w, assignment, n)
    if vias or cones or "m_step" not in cache:  # the chart constraints move with the chart: a new QP
        cs = compile_constraints(chart.constraints(vias, cones, trust, margin), n, 3)
        cache["m_step"] = _as_solver(solver, solver_registry.MStepProblem(emap.stiffness_band(), 3, cs, {}), U)
    m_step = cache["m_step"]
    Z = m_step.solve(V / b, C / b - 0.5 * _bending_correction(emap, np.diff(chart.a, axis=0)), chart.a)
    W = Z - chart.a
    for k in vias:
        W[k] = 0.0
    before = sum(_rotation_energy(emap, R, qR, qQ, w, assignment))
    t = 1.0
    for _ in range(_HALVINGS):
        cand = np.einsum("nij,njk->nik", _exp(t * W), R)
        for k, Rv in vias.items():
            cand[k] = Rv
        for c in cones:  # restoration: the linearisation's second-order excess turned back into the cone
            target = max(math.radians(c.max_angle) - margin, 0.0)
            for k in c.node_indices(n):
                if k not in vias:
                    cand[k] = _rotate_towards(cand[k], c, target)
        ok = all(np.all(c.angles(cand[c.node_indices(n)]) <= math.radians(c.max_angle)) for c in cones)
        if ok and sum(_rotation_energy(emap, cand, _quat(cand), qQ, w, assignment)) <= before:
            return cand, float(t * np.max(np.linalg.norm(W, axis=1)))
        t *= 0.5
        ls["halvings"] += 1
    ls["rejected_iterations"] += 1
    return R, 0.0
