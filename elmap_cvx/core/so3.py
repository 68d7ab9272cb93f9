"""Rotation arithmetic of the orientation elastic map (:mod:`elmap_cvx.core.orientation_map`).

Quaternions are xyzw; a quaternion and its negative are the same rotation and every function here gives
the same answer for either. log: SO(3) -> rotation vectors (angle in [0, pi]); the geodesic angle
theta(A, B) = |log(A B^T)| = 2 atan2(|v|, |s|) of the quaternion (v, s) of A B^T (accurate near 0, where
arccos of the trace is not); J_l^{-1}: the inverse left Jacobian of exp.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["rotation_matrices", "geodesic_angles", "unrolled_rotation_vectors"]


def rotation_matrices(orientations, what: str = "orientations") -> np.ndarray:
    """Orientations as validated rotation matrices (a new array).

    Parameters
    ----------
    orientations : (T, 4) or (T, 3, 3) array_like, or Rotation
        Quaternions xyzw (either sign; (4,) for one), rotation matrices ((3, 3) for one) or a scipy ``Rotation``.
    what : str
        Its name, for the message.

    Returns
    -------
    (T, 3, 3) ndarray

    Raises
    ------
    ValueError
        Not numeric, NaN or inf, a wrong shape, a zero quaternion, or a matrix that is not a rotation.
    """
    if isinstance(orientations, Rotation):
        return orientations.as_matrix().reshape(-1, 3, 3)
    try:
        arr = np.array(orientations, dtype=float, copy=True)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be quaternions (T, 4) or rotation matrices (T, 3, 3)") from None
    if not np.isfinite(arr).all():
        first = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ValueError(f"{what} contain NaN or inf (first at {first})")
    if arr.shape == (4,) or (arr.ndim == 2 and arr.shape[1] == 4):
        q = arr.reshape(-1, 4)
        norms = np.linalg.norm(q, axis=1)
        if np.any(norms < 1e-9):
            raise ValueError(f"{what}: quaternion {int(np.argmin(norms))} has zero norm")
        return Rotation.from_quat(q).as_matrix()
    if arr.shape == (3, 3) or (arr.ndim == 3 and arr.shape[1:] == (3, 3)):
        R = arr.reshape(-1, 3, 3)
        err = np.abs(np.einsum("nij,nkj->nik", R, R) - np.eye(3)).max(axis=(1, 2))
        bad = np.flatnonzero((err > 1e-6) | (np.linalg.det(R) < 0))
        if bad.size:
            raise ValueError(f"{what}: matrix {int(bad[0])} is not a rotation (R R^T - I up to {err[bad[0]]:.2g})")
        return R
    raise ValueError(f"{what} must be quaternions xyzw (T, 4) or rotation matrices (T, 3, 3), got shape {arr.shape}")


def log_matrices(R: np.ndarray) -> np.ndarray:
    """Rotation vectors of rotation matrices (angle in [0, pi]).

    Parameters
    ----------
    R : (n, 3, 3) ndarray

    Returns
    -------
    (n, 3) ndarray [rad]
    """
    return Rotation.from_matrix(R).as_rotvec().reshape(-1, 3)


def exp_vectors(w: np.ndarray) -> np.ndarray:
    """Rotation matrices of rotation vectors.

    Parameters
    ----------
    w : (n, 3) array_like [rad]

    Returns
    -------
    (n, 3, 3) ndarray
    """
    return Rotation.from_rotvec(np.asarray(w).reshape(-1, 3)).as_matrix()


def quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternions of rotation matrices.

    Parameters
    ----------
    R : (n, 3, 3) ndarray

    Returns
    -------
    (n, 4) ndarray, xyzw
    """
    return Rotation.from_matrix(R).as_quat().reshape(-1, 4)


def qrel(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """The quaternion of A B^T from those of A and B: qa (x) conj(qb).

    Parameters
    ----------
    qa, qb : (n, 4) ndarray
        Unit quaternions xyzw of A and B.

    Returns
    -------
    (n, 4) ndarray
        xyzw of A_n B_n^T.
    """
    ax, ay, az, aw = qa[:, 0], qa[:, 1], qa[:, 2], qa[:, 3]
    bx, by, bz, bw = qb[:, 0], qb[:, 1], qb[:, 2], qb[:, 3]
    out = np.empty((qa.shape[0], 4))
    # vector part: bw va - aw vb - va x vb; scalar: aw bw + va . vb
    out[:, 0] = bw * ax - aw * bx - (ay * bz - az * by)
    out[:, 1] = bw * ay - aw * by - (az * bx - ax * bz)
    out[:, 2] = bw * az - aw * bz - (ax * by - ay * bx)
    out[:, 3] = aw * bw + ax * bx + ay * by + az * bz
    return out


def qangle(q: np.ndarray) -> np.ndarray:
    """Rotation angle of quaternions, either sign: 2 atan2(|v|, |s|) (accurate near 0).

    Parameters
    ----------
    q : (n, 4) ndarray, xyzw

    Returns
    -------
    (n,) ndarray [rad], in [0, pi]
    """
    return 2.0 * np.arctan2(np.linalg.norm(q[:, :3], axis=1), np.abs(q[:, 3]))


def qlog(q: np.ndarray) -> np.ndarray:
    """Rotation vectors of quaternions, either sign (angle in [0, pi]).

    Parameters
    ----------
    q : (n, 4) ndarray, xyzw

    Returns
    -------
    (n, 3) ndarray [rad]
    """
    q = np.where(q[:, 3:] < 0, -q, q)
    vn = np.linalg.norm(q[:, :3], axis=1)
    angle = 2.0 * np.arctan2(vn, q[:, 3])
    small = vn < 1e-8
    # angle / sin(angle / 2), with its series 2 (1 + angle^2 / 24) / |q| near 0
    scale = np.where(small, 2.0 / np.linalg.norm(q, axis=1) * (1.0 + angle**2 / 24.0), angle / np.where(small, 1.0, vn))
    return q[:, :3] * scale[:, None]


def geodesic_angles(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """theta(A_n, B_n) = |log(A_n B_n^T)|, the geodesic angle (accurate near 0).

    Parameters
    ----------
    A, B : (n, 3, 3) ndarray
        Rotation matrices.

    Returns
    -------
    (n,) ndarray
        Angles [rad], in [0, pi].
    """
    return qangle(qrel(quat(A), quat(B)))


def steps(R: np.ndarray, qR: np.ndarray | None = None) -> np.ndarray:
    """d_i = log(R_{i+1} R_i^T), the spatial rotation vector from node i to node i+1.

    Parameters
    ----------
    R : (N, 3, 3) ndarray
        Rotation matrices.
    qR : (N, 4) ndarray, optional
        Their quaternions xyzw, when already known.

    Returns
    -------
    (N-1, 3) ndarray
        [rad].
    """
    if R.shape[0] < 2:
        return np.zeros((0, 3))
    q = quat(R) if qR is None else qR
    return qlog(qrel(q[1:], q[:-1]))


def unrolled_rotation_vectors(R: np.ndarray) -> np.ndarray:
    """a_0 = 0, a_{i+1} = a_i + log(R_{i+1} R_i^T): the orientation path unrolled into one tangent space
    (the chart's offsets; a rotation about a fixed axis becomes a straight line).

    Parameters
    ----------
    R : (N, 3, 3) or (N, 4) array_like
        Rotations (matrices or quaternions xyzw).

    Returns
    -------
    a : (N, 3) ndarray [rad]
    """
    R = rotation_matrices(R, "R")
    return np.vstack([np.zeros((1, 3)), np.cumsum(steps(R), axis=0)])


def skew(v: np.ndarray) -> np.ndarray:
    """The cross-product matrix [v]_x with [v]_x u = v x u.

    Parameters
    ----------
    v : (..., 3) ndarray

    Returns
    -------
    (..., 3, 3) ndarray
    """
    K = np.zeros(v.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    return K - np.swapaxes(K, -1, -2)


def inverse_left_jacobians(phi: np.ndarray) -> np.ndarray:
    """J_l^{-1}(phi) = I - [phi]/2 + (1/t^2 - (1 + cos t)/(2 t sin t)) [phi]^2, t = |phi|:
    log(exp(a) exp(phi)) = phi + J_l^{-1}(phi) a + O(|a|^2).

    Parameters
    ----------
    phi : (n, 3) ndarray
        Rotation vectors [rad].

    Returns
    -------
    (n, 3, 3) ndarray
        The inverse left Jacobians (series near t = 0).
    """
    t = np.linalg.norm(phi, axis=1)
    safe = np.where(t < 1e-4, 1.0, t)
    c = np.where(
        t < 1e-4, 1.0 / 12.0 + t**2 / 720.0, 1.0 / safe**2 - (1.0 + np.cos(safe)) / (2.0 * safe * np.sin(safe))
    )
    K = skew(phi)
    return np.eye(3) - 0.5 * K + c[:, None, None] * (K @ K)
