"""Shared by the two qpbenchmark test sets of this folder: the recorded M-step instances as problems."""
from __future__ import annotations

from pathlib import Path

from elmap_cvx.paper.qp_instances import load_all

#: the recorded instances (``python experiments/solver_comparison.py --record`` writes them)
INSTANCES = Path(__file__).resolve().parents[1] / "qp_instances"

DESCRIPTION = (
    "M-step quadratic programs of elastic-map fits (Hertel et al., IROS 2022, with hard constraints), "
    "recorded by elmap_cvx from LASA handwriting, RAIL pushing and UR5e recordings: the first, middle and "
    "last EM iteration of each fit, in a unit-free frame (data centred, unit half extent). Objective "
    "1/2 x^T P x + q^T x with P = 2 (diag(v) + E + S) kron I_d pentadiagonal per coordinate; pins as "
    "equalities, workspace boxes as bounds, half-spaces (unit normals) as inequalities.")


def problems(sparse: bool, max_variables: int | None = None):
    """qpbenchmark Problems of the QP-expressible instances (cones have no QP form)."""
    import qpbenchmark

    for inst in load_all(INSTANCES):
        if not inst.is_qp or (max_variables is not None and inst.n_nodes * inst.dim > max_variables):
            continue
        P, q, G, h, A, b, lb, ub = inst.qp(sparse=sparse)
        yield qpbenchmark.Problem(P, q, G, h, A, b, lb, ub, name=inst.name)
