r"""CorrDMP: a DMP-like mixture of spring-damper systems with full, correlated stiffness matrices
learnt from several demonstrations (Calinon, Sardellitti, Caldwell, IROS 2010 [1]).

No library implements it; this module implements **our reading** of [1]. The paper's text was not
available to us. The formulation below follows how the method is described in the literature and a
public MATLAB demonstration by the first author ("learning and reproduction of a movement through a
mixture of dynamical systems, where variability and correlation information along the movement and
among the different examples is encapsulated as a full stiffness matrix in a set of mass-spring-damper
systems"), whose steps are labelled as equations (2)-(5); we take those to be the equations of [1]
and use the same labels, but cannot verify them against the paper. The code is written from the
mathematics, not copied.

Model (time in units of the execution time tau, i.e. :math:`u = t / \tau \in [0, 1]`; primes are
derivatives with respect to u, so :math:`x'' = \tau^2 \ddot x`):

.. math::

    x'' = \sum_{i=1}^{K} h_i(u) \, K^P_i (\mu^X_i - x) - \kappa^V x'                        \quad (2)

a mixture of K spring-damper systems: virtual attractors :math:`\mu^X_i \in \mathbb R^d` with full
symmetric positive-definite stiffness matrices :math:`K^P_i \in \mathbb R^{d \times d}`, a shared
scalar damping :math:`\kappa^V`, and weights

.. math::

    h_i(u) = \frac{\mathcal N(u; \mu^T_i, \sigma_T^2)}{\sum_k \mathcal N(u; \mu^T_k, \sigma_T^2)}  \quad (3)

with centres :math:`\mu^T_i` equally spaced on [0, 1]. In [1] the weights are driven by a decay term
:math:`\dot s = -\alpha s`, s(0) = 1, through :math:`t = -\ln(s) / \alpha`; that mapping is exact, so
it only re-parametrises time and we evaluate (3) at u directly. The off-diagonal entries of
:math:`K^P_i` couple the coordinates: the controller is stiff in the directions in which the
demonstrations agree and compliant in those in which they vary, and these directions need not be
axis-aligned ("correlated" DMP).

Learning from m demonstrations (all samples n of all demonstrations stacked, velocities and
accelerations by finite differences, ``np.gradient``, in u):

1. attractor targets with an initial scalar stiffness :math:`\kappa^P`:
   :math:`y_n = x''_n / \kappa^P + x'_n \kappa^V / \kappa^P + x_n`, and the attractors by least squares,
   :math:`\min_{\mu} \sum_n \| y_n - \sum_i h_i(u_n) \mu^X_i \|^2`                      (4)
2. residual covariance of each state,
   :math:`\Sigma^X_i = \sum_n h_i(u_n) (y_n - \mu^X_i)(y_n - \mu^X_i)^\top / \sum_n h_i(u_n)`, and
   :math:`W_i = (\Sigma^X_i + \epsilon I)^{-1}`: the variability of the demonstrations (across
   demonstrations and along the path within a state) sets the stiffness (we use the
   h-weighted covariance of the residuals; the MATLAB demonstration takes the covariance of the
   h-weighted residuals instead);                                                       (4)
3. eigenvalue rescaling: with :math:`W_i = V_i \Lambda_i V_i^\top`, every eigenvalue is mapped
   linearly from the global range :math:`[\lambda_{min}, \lambda_{max}]` over all states onto
   :math:`[\kappa^P_{min}, \kappa^P_{max}]`, :math:`K^P_i = V_i \tilde\Lambda_i V_i^\top`.     (5)

Our addition (``refit_attractors=True``, default): step 1 finds attractors that reproduce the
demonstrated accelerations under the scalar gain :math:`\kappa^P`, but (2) is then run with the
rescaled :math:`K^P_i`; we therefore re-estimate the attractors by the linear least-squares problem

.. math::

    \min_{\mu^X_1..\mu^X_K} \sum_n \Big\| \sum_i h_i(u_n) K^P_i \mu^X_i
        - \big(x''_n + \kappa^V x'_n + \textstyle\sum_i h_i(u_n) K^P_i \, x_n\big) \Big\|^2,

which makes (2) reproduce the demonstrated accelerations with the gains it actually uses. With
``refit_attractors=False`` the method is exactly steps 1-3.

Reproduction: (2) is integrated with classical fourth-order Runge-Kutta from ``start`` (default: the
mean demonstrated start) at rest, over u in [0, 1] with at most 1e-3 per step, and sampled at the
requested number of equally spaced phases. A start position is the only condition the method
honours; the formulation above has no goal or via-point mechanism.

Defaults: K = 15 states, :math:`\sigma_T` = 0.5 x the centre spacing; :math:`\kappa^P = 600`,
:math:`[\kappa^P_{min}, \kappa^P_{max}] = [400, 800]`, :math:`\kappa^V = 40` (in the normalised time
u). The gains are those of that 2 s MATLAB demonstration (kP = 150, range [100, 200],
kV = 20 per second) rescaled to unit duration (x tau^2 and x tau); the damping ratio
:math:`\kappa^V / (2 \sqrt{\kappa^P})` is then 0.7-1.0. K = 15 was chosen on the 26 LASA shapes:
the RMSE of the reproduction of the first demonstration, relative to its bounding-box diagonal, is
on average 0.79 % / 0.46 % / 0.33 % (worst 2.4 % / 1.3 % / 1.3 %) for K = 10 / 15 / 20, and 3.1 %
(worst 6.6 %) for K = 15 without ``refit_attractors``.

References
----------
[1] S. Calinon, I. Sardellitti, D. G. Caldwell, "Learning-based control strategy for safe human-robot
    interaction exploiting task and robot redundancies", IEEE/RSJ IROS 2010.
[2] P. Pastor, H. Hoffmann, T. Asfour, S. Schaal, "Learning and generalization of motor skills by
    learning from demonstration", IEEE ICRA 2009.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.demonstration import Demonstration
from .base import Baseline, check_float, check_int

__all__ = ["CorrDMP"]

MAX_STEP = 1e-3  # largest integration step in normalised time u


class CorrDMP(Baseline):
    """Mixture of spring-damper systems with full stiffness matrices learnt from demonstrations [1].

    Parameters
    ----------
    n_states : int, default 15
        Number K of spring-damper systems (states).
    width : float, default 0.5
        Std sigma_T of the weighting kernels as a fraction of the spacing of their centres.
    kp : float, default 600.0
        Scalar stiffness kappa^P used to compute the attractor targets (normalised time).
    kp_min, kp_max : float, default 400.0, 800.0
        Range onto which the stiffness eigenvalues are rescaled (normalised time).
    kv : float, default 40.0
        Damping kappa^V (normalised time).
    refit_attractors : bool, default True
        Re-estimate the attractors under the final stiffness matrices (our addition, see above).
    reg : float, default 1e-9
        epsilon of the covariance inversion, relative to the squared bounding-box diagonal.
    """

    name = "corrdmp"
    supports_start = True
    supports_goal = False
    supports_via_points = False

    def __init__(
        self,
        n_states: int = 15,
        width: float = 0.5,
        kp: float = 600.0,
        kp_min: float = 400.0,
        kp_max: float = 800.0,
        kv: float = 40.0,
        refit_attractors: bool = True,
        reg: float = 1e-9,
    ) -> None:
        self.n_states = check_int(n_states, "n_states", 2)
        self.width = check_float(width, "width", positive=True)
        self.kp = check_float(kp, "kp", positive=True)
        self.kp_min = check_float(kp_min, "kp_min", positive=True)
        self.kp_max = check_float(kp_max, "kp_max", positive=True)
        if self.kp_max < self.kp_min:
            raise ValueError(f"kp_max must be >= kp_min, got kp_min={self.kp_min}, kp_max={self.kp_max}")
        self.kv = check_float(kv, "kv", nonnegative=True)
        if not isinstance(refit_attractors, (bool, np.bool_)):
            raise ValueError(f"refit_attractors must be True or False, got {refit_attractors!r}")
        self.refit_attractors = bool(refit_attractors)
        self.reg = check_float(reg, "reg", positive=True)
        self._params = dict(
            n_states=self.n_states,
            width=self.width,
            kp=self.kp,
            kp_min=self.kp_min,
            kp_max=self.kp_max,
            kv=self.kv,
            refit_attractors=self.refit_attractors,
            reg=self.reg,
        )
        self.centres = np.linspace(0.0, 1.0, self.n_states)  # mu^T_i
        self.sigma_t = self.width / (self.n_states - 1)  # sigma_T

    # -- model -------------------------------------------------------------------------------------

    def weights(self, u: np.ndarray) -> np.ndarray:
        """Normalised kernel weights h_i(u), eq. (3).

        Parameters
        ----------
        u : array_like
            Normalised times u = t / tau in [0, 1].

        Returns
        -------
        (len(u), K) ndarray
            h_i(u), each row summing to 1.
        """
        u = np.atleast_1d(np.asarray(u, dtype=float))
        log_g = -0.5 * ((u[:, None] - self.centres[None, :]) / self.sigma_t) ** 2
        log_g -= log_g.max(axis=1, keepdims=True)  # stable normalisation far from all centres
        g = np.exp(log_g)
        return g / g.sum(axis=1, keepdims=True)

    def _acceleration(self, u: float, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        h = self.weights(np.array([u]))[0]  # (K,)
        # sum_i h_i K_i (mu_i - x) = sum_i h_i K_i mu_i - (sum_i h_i K_i) x
        Kx = np.einsum("i,ijk->jk", h, self.stiffness_)
        return h @ self.Kmu_ - Kx @ x - self.kv * v

    # -- learning ----------------------------------------------------------------------------------

    def _fit(self, demos: list[Demonstration]) -> None:
        T, d, K = self.n_samples_, self.dim_, self.n_states
        u = np.linspace(0.0, 1.0, T)
        X = np.concatenate([demo.positions for demo in demos])  # (m T, d), a fresh array
        V = np.concatenate([np.gradient(demo.positions, u, axis=0) for demo in demos])
        A = np.concatenate([np.gradient(np.gradient(demo.positions, u, axis=0), u, axis=0) for demo in demos])
        H = np.tile(self.weights(u), (len(demos), 1))  # (m T, K)

        # step 1: attractors under the scalar gain kp, eq. (4)
        Y = A / self.kp + V * (self.kv / self.kp) + X
        mu, *_ = np.linalg.lstsq(H, Y, rcond=None)  # (K, d)

        # step 2: residual covariances -> inverse -> stiffness directions, eq. (4)
        eps = self.reg * self.extent_**2
        covs = np.empty((K, d, d))
        for i in range(K):
            R = Y - mu[i]
            w = H[:, i]
            covs[i] = (w[:, None] * R).T @ R / w.sum() + eps * np.eye(d)
        W = np.linalg.inv(covs)
        W = 0.5 * (W + W.transpose(0, 2, 1))

        # step 3: rescale all eigenvalues into [kp_min, kp_max], eq. (5)
        lam, vec = np.linalg.eigh(W)  # (K, d), (K, d, d)
        lo, hi = lam.min(), lam.max()
        if hi - lo <= 1e-12 * max(abs(hi), 1.0):
            lam_new = np.full_like(lam, 0.5 * (self.kp_min + self.kp_max))
        else:
            lam_new = self.kp_min + (self.kp_max - self.kp_min) * (lam - lo) / (hi - lo)
        stiffness = np.einsum("kij,kj,klj->kil", vec, lam_new, vec)

        if self.refit_attractors:
            # sum_i h_ni K_i mu_i = a_n + kv v_n + (sum_i h_ni K_i) x_n, linear in (mu_1 .. mu_K)
            design = np.einsum("ni,ijk->njik", H, stiffness).reshape(-1, K * d)  # (mT d, K d)
            Kx = np.einsum("ni,ijk,nk->nj", H, stiffness, X)
            rhs = (A + self.kv * V + Kx).reshape(-1)
            sol, *_ = np.linalg.lstsq(design, rhs, rcond=None)
            mu = sol.reshape(K, d)

        self.attractors_ = mu  # (K, d) [data units]
        self.stiffness_ = stiffness  # (K, d, d) [1], normalised time
        self.residual_covariances_ = covs  # (K, d, d) [data units^2]
        self.Kmu_ = np.einsum("ijk,ik->ij", stiffness, mu)  # K_i mu_i, (K, d)
        self.start_ = np.mean([demo.positions[0] for demo in demos], axis=0)

    # -- reproduction ------------------------------------------------------------------------------

    def _reproduce(self, n_samples: int, start: np.ndarray | None, goal, via_points) -> np.ndarray:
        x = np.array(self.start_ if start is None else start, dtype=float, copy=True)
        v = np.zeros(self.dim_)
        out = np.empty((n_samples, self.dim_))
        out[0] = x
        sub = max(1, math.ceil((1.0 / (n_samples - 1)) / MAX_STEP))
        h = 1.0 / ((n_samples - 1) * sub)
        f = self._acceleration
        for k in range(1, n_samples):
            for j in range(sub):
                u = ((k - 1) * sub + j) * h
                a1 = f(u, x, v)
                x2, v2 = x + 0.5 * h * v, v + 0.5 * h * a1
                a2 = f(u + 0.5 * h, x2, v2)
                x3, v3 = x + 0.5 * h * v2, v + 0.5 * h * a2
                a3 = f(u + 0.5 * h, x3, v3)
                x4, v4 = x + h * v3, v + h * a3
                a4 = f(u + h, x4, v4)
                x = x + h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
                v = v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            out[k] = x
        return out

    def _unsupported_reason(self, what: str) -> str:
        return (
            "the CorrDMP of Calinon et al. (IROS 2010) is a mixture of spring-damper systems around "
            "learnt attractors; it starts anywhere but has no goal or via-point mechanism"
        )
