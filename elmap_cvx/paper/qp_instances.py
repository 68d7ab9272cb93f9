"""Fixed M-step instances for the solver benchmark (issue 11): real M-step QPs, recorded once.

Comparing backends on whole fits mixes solver accuracy with EM chaos (each backend follows its own EM
path). Here the M-steps are recorded from fits on real data (LASA handwriting, RAIL pushing, the UR5e
pressing recording in task space and a UR5e pushing recording in joint space) with pins, boxes,
oblique half-spaces, via-point balls and tubes, N = 100 and 1000, d = 2, 3 and 6, at the first,
middle and last EM iteration, and every backend then solves the *same* QPs.

Each instance is stored in the unit-free frame of :mod:`elmap_cvx.solvers.frame` (data centred, unit
half extent, unit normals, redundant rows removed): the M-step

    min_Z tr(Z^T (diag(v) + E + S) Z) - 2 tr(c^T Z)  s.t.  the constraints,

with the band of E + S, v, c, the previous nodes (the warm start) and a reference solution (the
certified answer of an exact or polished backend, with its certificate). :meth:`Instance.qp` gives
the standard form 1/2 x^T P x + q^T x, G x <= h, A x = b, lb <= x <= ub (x = Z.reshape(-1),
node-major, P = 2 (diag(v) + E + S) kron I_d, q = -2 c) of the QP-expressible instances, dense or
sparse, as qpbenchmark takes it. Files: one compressed ``.npz`` per instance.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ..constraints import Box, ConstraintSet, HalfSpace, Tube, ViaPoint
from ..core.em import fit
from ..solvers.base import box_bounds
from ..solvers.certificate import certify
from ..solvers.frame import frame_of, scaled_constraints

__all__ = ["Instance", "record", "default_recordings", "load_all", "save_all"]


@dataclass
class Instance:
    """One M-step QP in the unit-free frame (module docstring).

    Attributes
    ----------
    name : str
        ``<source>-<kinds>-N<N>-d<d>-<iteration>``.
    source, kinds : str
        Where it was recorded and its constraint kinds.
    band : ndarray
        The band of E + S.
    v : (N,) ndarray
        The total data weight of each node's cluster (the diag(v) term).
    c : (N, d) ndarray
        The linear term.
    start : (N, d) ndarray
        The previous nodes (the warm start).
    constraints : ConstraintSet
        The constraints, in the unit-free frame.
    reference : (N, d) ndarray
        The certified reference solution.
    """

    name: str
    source: str
    kinds: str
    band: np.ndarray
    v: np.ndarray
    c: np.ndarray
    start: np.ndarray
    constraints: ConstraintSet
    reference: np.ndarray

    @property
    def n_nodes(self) -> int:
        """Number of nodes N."""
        return self.c.shape[0]

    @property
    def dim(self) -> int:
        """Dimension d of the data."""
        return self.c.shape[1]

    @property
    def is_qp(self) -> bool:
        """True when the instance has no ball, tube or custom constraint (a QP, not a conic program)."""
        return not (self.constraints.balls or self.constraints.tubes or self.constraints.custom)

    # -- files -----------------------------------------------------------------------------------------

    def save(self, path: Path) -> None:
        """Write the instance to ``path`` as a compressed ``.npz`` (no pickles).

        Parameters
        ----------
        path : Path
            The file.
        """
        cs = self.constraints
        pins = sorted(cs.pins)
        hs_nodes, hs_normals, hs_offsets = cs.halfspace_rows()
        tube_nodes = np.concatenate([t[0] for t in cs.tubes]) if cs.tubes else np.zeros(0, int)
        tube_centres = np.vstack([t[1] for t in cs.tubes]) if cs.tubes else np.zeros((0, self.dim))
        tube_radius = np.concatenate([np.full(len(t[0]), t[2]) for t in cs.tubes]) if cs.tubes else np.zeros(0)
        np.savez_compressed(
            path,
            name=self.name,
            source=self.source,
            kinds=self.kinds,
            band=self.band,
            v=self.v,
            c=self.c,
            start=self.start,
            reference=self.reference,
            lower=box_bounds(cs)[0],
            upper=box_bounds(cs)[1],
            pin_nodes=np.array(pins, dtype=int),
            pin_positions=np.array([cs.pins[k] for k in pins]).reshape(-1, self.dim),
            hs_nodes=hs_nodes,
            hs_normals=hs_normals,
            hs_offsets=hs_offsets,
            ball_nodes=np.array([b[0] for b in cs.balls], dtype=int),
            ball_centres=np.array([b[1] for b in cs.balls]).reshape(-1, self.dim),
            ball_radii=np.array([b[2] for b in cs.balls], dtype=float),
            tube_nodes=tube_nodes,
            tube_centres=tube_centres,
            tube_radii=tube_radius,
        )

    @classmethod
    def load(cls, path: Path) -> "Instance":
        """Read an instance written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as f:
            N, d = f["c"].shape
            cs = ConstraintSet(N, d, lower=f["lower"].copy(), upper=f["upper"].copy())
            cs.pins = {int(k): p.copy() for k, p in zip(f["pin_nodes"], f["pin_positions"])}
            cs.halfspaces = [
                (np.array([int(i)]), n.copy(), float(h))
                for i, n, h in zip(f["hs_nodes"], f["hs_normals"], f["hs_offsets"])
            ]
            cs.balls = [
                (int(k), q.copy(), float(r)) for k, q, r in zip(f["ball_nodes"], f["ball_centres"], f["ball_radii"])
            ]
            cs.tubes = [
                (np.array([int(i)]), q[None].copy(), float(r))
                for i, q, r in zip(f["tube_nodes"], f["tube_centres"], f["tube_radii"])
            ]
            return cls(
                str(f["name"]),
                str(f["source"]),
                str(f["kinds"]),
                f["band"].copy(),
                f["v"].copy(),
                f["c"].copy(),
                f["start"].copy(),
                cs,
                f["reference"].copy(),
            )

    # -- standard form ---------------------------------------------------------------------------------

    def qp(self, sparse: bool = True) -> tuple:
        """(P, q, G, h, A, b, lb, ub) of a QP-expressible instance (None for absent parts).

        Parameters
        ----------
        sparse : bool
            P, G and A as SciPy sparse matrices (else dense arrays).

        Returns
        -------
        tuple
            1/2 x^T P x + q^T x, G x <= h, A x = b, lb <= x <= ub, x = Z.reshape(-1) (module docstring).

        Raises
        ------
        ValueError
            If the instance has second-order cone constraints (no QP form).
        """
        if not self.is_qp:
            raise ValueError(f"instance {self.name} has second-order cone constraints: no QP form")
        N, d = self.c.shape
        n = N * d
        band = self.band
        H = sp.diags(np.repeat(band[2] + self.v, d), 0, shape=(n, n))
        for off in (1, 2):
            blk = sp.diags(np.repeat(band[2 - off, off:], d), off * d, shape=(n, n))
            H = H + blk + blk.T
        P = sp.csc_matrix(2.0 * H)
        q = -2.0 * self.c.reshape(-1)
        cs = self.constraints
        A = b = G = h = None
        if cs.pins:
            cols = np.array([k * d + j for k in sorted(cs.pins) for j in range(d)])
            A = sp.csc_matrix((np.ones(cols.size), (np.arange(cols.size), cols)), shape=(cols.size, n))
            b = np.concatenate([cs.pins[k] for k in sorted(cs.pins)])
        nodes, normals, offsets = cs.halfspace_rows()
        if nodes.size:
            rows = np.repeat(np.arange(nodes.size), d)
            cols = (nodes[:, None] * d + np.arange(d)[None, :]).reshape(-1)
            G = sp.csc_matrix((normals.reshape(-1), (rows, cols)), shape=(nodes.size, n))
            h = offsets.astype(float)
        lower, upper = box_bounds(cs)
        lb: np.ndarray | None = lower.reshape(-1).copy()
        ub: np.ndarray | None = upper.reshape(-1).copy()
        if not (np.isfinite(lower).any() or np.isfinite(upper).any()):
            lb = ub = None
        if not sparse:
            P = P.toarray()
            G = None if G is None else G.toarray()
            A = None if A is None else A.toarray()
        return P, q, G, h, A, b, lb, ub


# ------------------------------------------------------------------------------------------------------
# recording


@dataclass(frozen=True)
class Recording:
    """One fit to record.

    Attributes
    ----------
    source, kinds : str
        Name of the data and of its constraint kinds.
    demos : Any
        Data (M, d) or demonstrations.
    n_nodes : int
        Number of nodes N.
    constraints : tuple
        Hard constraints in data units.
    lam : float
        Stretching stiffness lambda.
    mu : float
        Bending stiffness mu.
    """

    source: str
    kinds: str
    demos: Any
    n_nodes: int
    constraints: tuple
    lam: float = 0.01
    mu: float = 0.001


def record(rec: Recording, reference_solver: str | None = None) -> list[Instance]:
    """The first, middle and last M-step of the fit ``rec``, as instances with reference solutions.

    Parameters
    ----------
    rec : Recording
        The fit.
    reference_solver : str, optional
        The backend of the recorded fit, whose M-step answers are the references (default ``"auto"``).

    Raises
    ------
    ValueError
        If the fit has no hard constraints.
    RuntimeError
        If a reference fails its certificate.
    """
    steps = []

    def keep(it, v, c, y_prev, nodes):
        steps.append((it, v.copy(), c.copy(), y_prev.copy(), nodes.copy()))

    rep = fit(
        rec.demos,
        n_nodes=rec.n_nodes,
        lam=rec.lam,
        mu=rec.mu,
        weights="curvature",
        constraints=list(rec.constraints),
        solver=reference_solver or "auto",
        callback=keep,
    )
    frame = frame_of(rep.data)
    if rep.hard_constraints is None:
        raise ValueError(f"recording {rec.source!r}: the fit has no hard constraints to record")
    cs = scaled_constraints(rep.hard_constraints, frame)
    band = rep.elastic_map.stiffness_band()
    picks = {"first": 0, "middle": len(steps) // 2, "last": len(steps) - 1}
    out = []
    for label, i in picks.items():
        it, v, c, y_prev, nodes = steps[i]
        c_unit = frame.centres(v, c)
        ref = frame.to_unit(nodes)
        cert = certify(cs, band, v, c_unit, ref)
        if not cert.ok:  # the mapping back to data units rounds: certify what is stored
            raise RuntimeError(f"{rec.source}: reference of iteration {it} fails its certificate: {cert.describe()}")
        name = f"{rec.source}-{rec.kinds}-N{rec.n_nodes}-d{c.shape[1]}-{label}"
        out.append(Instance(name, rec.source, rec.kinds, band, v, c_unit, frame.to_unit(y_prev), cs, ref))
    return out


def _cut_box(X: np.ndarray, keep: np.ndarray, cut: float = 0.15) -> Box:
    """A box 10 % around X with one side moved ``cut`` of the extent into it, on the coordinate and
    side where that cuts deepest without leaving out the points ``keep`` (the pinned positions)."""
    lo, hi = X.min(0), X.max(0)
    ext = hi - lo
    lower, upper = lo - 0.1 * ext, hi + 0.1 * ext
    best = None
    for k in range(X.shape[1]):
        up = max(hi[k] - cut * ext[k], keep[:, k].max())
        dn = min(lo[k] + cut * ext[k], keep[:, k].min())
        for depth, side, bound in ((hi[k] - up, 1, up), (dn - lo[k], 0, dn)):
            if best is None or depth > best[0]:
                best = (depth, k, side, bound)
    if best is None:
        raise ValueError("the demonstration has no coordinate to cut a box into")
    _, k, side, bound = best
    (upper if side else lower)[k] = bound
    return Box(lower, upper)


def _oblique(X: np.ndarray, keep: np.ndarray, cut: float = 0.1) -> HalfSpace:
    """n . y <= h with n = (1, ..., 1)/sqrt(d), cutting ``cut`` of the extent off X where ``keep`` allows."""
    n = np.ones(X.shape[1]) / np.sqrt(X.shape[1])
    ext = float(np.max(X.max(0) - X.min(0)))
    return HalfSpace(n, float(max(np.max(X @ n) - cut * ext, np.max(keep @ n))))


def default_recordings(data_root: Path) -> list[Recording]:
    """The recordings of the benchmark: LASA (2-D, in the package), RAIL pushing (3-D, metres), the UR5e
    pressing recording (3-D, metres) and UR5e pushing joint angles (6-D, radians) from ``data_root``
    (../shared/data).

    Parameters
    ----------
    data_root : Path
        The folder holding ``rail/`` and ``ur5e/``.
    """
    from .. import datasets

    angle = datasets.lasa("Angle")
    X = angle[0].positions
    lo, hi = X.min(0), X.max(0)
    ext = hi - lo
    ends = (ViaPoint(X[0], node=0), ViaPoint(X[-1], node=-1))
    box = _cut_box(X, X[[0, -1]])
    oblique = _oblique(X, X[[0, -1]])
    ball = ViaPoint(X[500] + 0.05 * ext, phase=0.5, radius=0.02 * ext.max())
    recs = [
        Recording("lasa-angle", "pins+box", X, 100, ends + (box,)),
        Recording("lasa-angle", "pins+oblique", X, 100, ends + (oblique,)),
        Recording("lasa-angle", "ball", X, 100, ends[:1] + (ball,)),
        Recording("lasa-angle", "tube", X, 100, ends + (Tube(X, 0.01 * ext.max()),)),
        Recording("lasa-angle7", "pins+box", angle, 1000, ends + (box,)),
    ]
    # (a tube on all 7 Angle demonstrations at N = 1000 is not recorded: the polish of cvxpy:CLARABEL's
    #  inexact answers stalls there at a stationarity of ~1e-7 relative, and the fit raises SolverError)
    root = Path(data_root)
    rail = root / "rail" / "pushing" / "1.mat"
    if rail.exists():
        R = datasets.rail(rail)[0].positions
        rends = (ViaPoint(R[0], node=0), ViaPoint(R[-1], node=-1))
        recs += [
            Recording("rail-pushing1", "pins+box", R, 100, rends + (_cut_box(R, R[[0, -1]]),)),
            Recording("rail-pushing1", "pins+oblique", R, 100, rends + (_oblique(R, R[[0, -1]]),)),
        ]
    pressing = root / "ur5e" / "pressing.h5"
    if pressing.exists():
        P = datasets.ur5e(pressing)[0].positions
        recs.append(
            Recording(
                "ur5e-pressing",
                "pins+box",
                P,
                1000,
                (ViaPoint(P[0], node=0), ViaPoint(P[-1], node=-1), _cut_box(P, P[[0, -1]])),
                0.01,
                0.01,
            )
        )
    pushing = root / "ur5e" / "pushing_1.h5"
    if pushing.exists():
        import h5py

        with h5py.File(pushing, "r") as f:
            Q = np.array(f["demo1/joint_state_info/joint_positions"]).T
        Q = Q[::4]
        recs += [
            Recording(
                "ur5e-pushing1-joints",
                "pins+box",
                Q,
                100,
                (ViaPoint(Q[0], node=0), ViaPoint(Q[-1], node=-1), _cut_box(Q, Q[[0, -1]])),
            ),
            Recording(
                "ur5e-pushing1-joints",
                "pins+oblique",
                Q,
                100,
                (ViaPoint(Q[0], node=0), ViaPoint(Q[-1], node=-1), _oblique(Q, Q[[0, -1]])),
            ),
            Recording("ur5e-pushing1-joints", "tube", Q, 100, (Tube(Q, 0.02),)),
        ]
    return recs


def save_all(instances: list[Instance], folder: Path) -> None:
    """Write every instance to ``folder``/NAME.npz.

    Parameters
    ----------
    instances : list of Instance
        The instances.
    folder : Path
        The output folder.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for inst in instances:
        inst.save(folder / f"{inst.name}.npz")


def load_all(folder: Path) -> list[Instance]:
    """Every instance of ``folder``, in file-name order.

    Parameters
    ----------
    folder : Path
        A folder of ``.npz`` instances (:func:`save_all`).
    """
    return [Instance.load(p) for p in sorted(Path(folder).glob("*.npz"))]
