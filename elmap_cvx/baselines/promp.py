r"""Probabilistic movement primitives (ProMP) [1, 2], via ``movement_primitives.promp.ProMP`` [4].

Model [1]: each coordinate of a trajectory is a weighted sum of B normalised Gaussian
basis functions of the phase s in [0, 1],

.. math::

    y_t = \Psi_t^\top w + \epsilon_y, \qquad
    \Psi_t = \mathrm{blockdiag}(\psi(s_t), \dots, \psi(s_t)) \in \mathbb{R}^{dB \times d}, \qquad
    w \sim \mathcal N(\mu_w, \Sigma_w),

so the trajectory distribution is Gaussian with mean :math:`\Psi_t^\top \mu_w` and covariance
:math:`\Psi_t^\top \Sigma_w \Psi_t` (the library's basis: B centres equally spaced on [0, 1], widths
from an overlap of 0.7, activations normalised to sum to one).

Learning, ``estimator="ridge"`` (default; the usual estimator, e.g. [2]): for every
demonstration k, :math:`w_k = (\Phi^\top \Phi + \lambda I)^{-1} \Phi^\top y_k` (the library's
``ProMP.weights``), then the maximum-likelihood Gaussian :math:`\mu_w = \frac1m \sum_k w_k`,
:math:`\Sigma_w = \frac1m \sum_k (w_k - \mu_w)(w_k - \mu_w)^\top`.
``estimator="em"``: the library's ``ProMP.imitate``, an EM algorithm for the same Gaussian after
Lazaric and Ghavamzadeh [3] (memory O((d T)^2) per demonstration: use it for short demonstrations).

Prior: with m demonstrations :math:`\Sigma_w` has rank at most m - 1 (zero for one demonstration), so a
conditioned ProMP could not move away from the mean. We therefore add an isotropic prior,
:math:`\Sigma_w \leftarrow \Sigma_w + \sigma_0^2 I` with ``prior_std`` = sigma_0 [data units]
(default 0.1 x the bounding-box diagonal of the demonstrations); this is our choice, not part of [1].

Conditioning [1] (the library's eqs. (5)-(6)) on a position :math:`y^*` at phase s with covariance
:math:`\Sigma_y^* = \sigma_c^2 I`:

.. math::

    \mu_w \leftarrow \mu_w + L (y^* - \Psi_s^\top \mu_w), \quad
    \Sigma_w \leftarrow \Sigma_w - L \Psi_s^\top \Sigma_w, \quad
    L = \Sigma_w \Psi_s (\Sigma_y^* + \Psi_s^\top \Sigma_w \Psi_s)^{-1},

applied in turn to the start (s = 0), the goal (s = 1) and every via-point (the library's
``condition_position``). The conditioned mean misses a single condition by
:math:`\sigma_c^2 (\sigma_c^2 I + \Psi_s^\top \Sigma_w \Psi_s)^{-1} (y^* - \Psi_s^\top \mu_w)`,
i.e. it is within :math:`\sigma_c^2 / (\sigma_c^2 + \lambda_{min})` of the prior deviation, where
:math:`\lambda_{min}` is the smallest eigenvalue of the prior position covariance at s.
``condition_std`` = sigma_c [data units] defaults to 1e-3 x the bounding-box diagonal.
:meth:`ProMP.reproduce` returns the (conditioned) mean trajectory.

Note: ``movement_primitives``' ProMP divides its time argument by its maximum **in place**; every time
array handed to it here is a fresh copy.

References
----------
[1] A. Paraschos, C. Daniel, J. Peters, G. Neumann, "Probabilistic movement primitives", NeurIPS 2013.
[2] A. Paraschos, C. Daniel, J. Peters, G. Neumann, "Using probabilistic movement primitives in
    robotics", Autonomous Robots 42, 2018.
[3] A. Lazaric, M. Ghavamzadeh, "Bayesian multi-task reinforcement learning", ICML 2010.
[4] A. Fabisch, ``movement_primitives`` (Python library), ``movement_primitives.promp.ProMP``.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..core.demonstration import Demonstration
from .base import Baseline, check_float, check_int, single_threaded_blas

__all__ = ["ProMP"]

ESTIMATORS = ("ridge", "em")


def _import_library_promp():
    try:
        from movement_primitives.promp import ProMP as LibraryProMP
    except ImportError as exc:  # pragma: no cover - environment problem
        raise ImportError(
            f"the ProMP baseline needs the package movement_primitives: pip install 'elmap_cvx[baselines]' ({exc})"
        ) from exc
    return LibraryProMP


class ProMP(Baseline):
    """ProMP [1] learnt from one or several demonstrations; conditions on start, goal and via-points.

    Parameters
    ----------
    n_weights_per_dim : int, default 20
        Basis functions per dimension (as many as the paper's DMP).
    estimator : {"ridge", "em"}, default "ridge"
        Weight-distribution estimator (see the module docstring).
    ridge : float, default 1e-8
        Ridge coefficient lambda of the per-demonstration regression.
    prior_std : float or None, default None
        Isotropic prior std sigma_0 added to the weight distribution [data units];
        None: 0.1 x the bounding-box diagonal of the demonstrations.
    condition_std : float or None, default None
        Std sigma_c of the conditioning observations [data units]; None: 1e-3 x the diagonal.
    n_iter : int, default 1000
        Maximum EM iterations (``estimator="em"`` only).
    """

    name = "promp"
    supports_start = True
    supports_goal = True
    supports_via_points = True

    def __init__(
        self,
        n_weights_per_dim: int = 20,
        estimator: str = "ridge",
        ridge: float = 1e-8,
        prior_std: float | None = None,
        condition_std: float | None = None,
        n_iter: int = 1000,
    ) -> None:
        self.n_weights_per_dim = check_int(n_weights_per_dim, "n_weights_per_dim", 2)
        if estimator not in ESTIMATORS:
            raise ValueError(f"estimator must be one of {ESTIMATORS}, got {estimator!r}")
        self.estimator = estimator
        self.ridge = check_float(ridge, "ridge", nonnegative=True)
        self.prior_std = None if prior_std is None else check_float(prior_std, "prior_std", nonnegative=True)
        self.condition_std = (
            None if condition_std is None else check_float(condition_std, "condition_std", positive=True)
        )
        self.n_iter = check_int(n_iter, "n_iter", 1)
        self._params = dict(
            n_weights_per_dim=self.n_weights_per_dim,
            estimator=self.estimator,
            ridge=self.ridge,
            prior_std=self.prior_std,
            condition_std=self.condition_std,
            n_iter=self.n_iter,
        )

    def _fit(self, demos: list[Demonstration]) -> None:
        LibraryProMP = _import_library_promp()
        d, B = self.dim_, self.n_weights_per_dim
        T = self.n_samples_
        promp = LibraryProMP(n_dims=d, n_weights_per_dim=B)
        if self.estimator == "ridge":
            W = np.stack(
                [
                    promp.weights(
                        np.linspace(0.0, 1.0, T),  # fresh phase array per call
                        np.array(demo.positions, copy=True),
                        lmbda=self.ridge,
                    )
                    for demo in demos
                ]
            )  # (m, d B)
            mean = W.mean(axis=0)
            centred = W - mean
            cov = centred.T @ centred / W.shape[0]
        else:
            Ts = np.tile(np.linspace(0.0, 1.0, T), (len(demos), 1))  # fresh (m, T) phases
            Ys = np.stack([np.array(demo.positions, copy=True) for demo in demos])
            promp.imitate(Ts, Ys, n_iter=self.n_iter)
            mean = np.array(promp.weight_mean, copy=True)
            cov = np.array(promp.weight_cov, copy=True)
        self.prior_std_ = 0.1 * self.extent_ if self.prior_std is None else self.prior_std
        self.condition_std_ = 1e-3 * self.extent_ if self.condition_std is None else self.condition_std
        cov = 0.5 * (cov + cov.T) + self.prior_std_**2 * np.eye(d * B)
        self.weight_mean_ = mean
        self.weight_cov_ = cov
        self.promp_ = LibraryProMP(n_dims=d, n_weights_per_dim=B).from_weight_distribution(mean.copy(), cov.copy())

    def _conditioned(
        self,
        start: np.ndarray | None = None,
        goal: np.ndarray | None = None,
        via_points: Sequence[tuple[float, np.ndarray]] = (),
    ):
        """The library ProMP conditioned on start (s = 0), goal (s = 1) and via-points (validated)."""
        promp = self.promp_
        cond_cov = self.condition_std_**2 * np.eye(self.dim_)
        conditions = []
        if start is not None:
            conditions.append((0.0, start))
        if goal is not None:
            conditions.append((1.0, goal))
        conditions.extend(via_points)
        for s, y in conditions:
            promp = promp.condition_position(
                np.array(y, dtype=float, copy=True), y_cov=cond_cov.copy(), t=float(s), t_max=1.0
            )
        return promp

    def _reproduce(
        self, n_samples: int, start: np.ndarray | None, goal: np.ndarray | None, via_points: list
    ) -> np.ndarray:
        promp = self._conditioned(start, goal, via_points)
        return promp.mean_trajectory(np.linspace(0.0, 1.0, n_samples))  # fresh phase array

    def variance(
        self, n_samples: int | None = None, start: object = None, goal: object = None, via_points=()
    ) -> np.ndarray:
        """Per-coordinate variance (n, d) [data units^2] of the (conditioned) ProMP at the samples.

        Parameters
        ----------
        n_samples : int, optional
            Number of samples n (default T).
        start, goal : (d,) array_like, optional
            Conditions, as :meth:`reproduce` [data units].
        via_points : sequence of (float, (d,) array_like)
            (phase s, position) conditions, as :meth:`reproduce`.
        """
        n, start_v, goal_v, vias = self._check_conditions(n_samples, start, goal, via_points)
        with single_threaded_blas():
            promp = self._conditioned(start_v, goal_v, vias)
            return promp.var_trajectory(np.linspace(0.0, 1.0, n))  # fresh phase array
