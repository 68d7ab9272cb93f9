r"""Time-indexed Gaussian mixture model / Gaussian mixture regression (GMM/GMR) [1], via ``gmr`` [3].

Model [1]: the joint density of phase and position, :math:`\xi = (s, x) \in \mathbb R^{1+d}`, is a
mixture of K Gaussians,

.. math::

    p(s, x) = \sum_{k=1}^K \pi_k \, \mathcal N\!\left((s, x); \mu_k, \Sigma_k\right), \qquad
    \mu_k = \begin{pmatrix} \mu_k^s \\ \mu_k^x \end{pmatrix}, \quad
    \Sigma_k = \begin{pmatrix} \Sigma_k^{ss} & \Sigma_k^{sx} \\ \Sigma_k^{xs} & \Sigma_k^{xx}
    \end{pmatrix},

fitted by expectation-maximisation to the samples of all demonstrations. GMR [1, 2] retrieves the
reproduction as the conditional mean

.. math::

    \hat x(s) = \sum_k h_k(s) \left(\mu_k^x + \Sigma_k^{xs} (\Sigma_k^{ss})^{-1} (s - \mu_k^s)\right),
    \qquad h_k(s) = \frac{\pi_k \mathcal N(s; \mu_k^s, \Sigma_k^{ss})}
                          {\sum_j \pi_j \mathcal N(s; \mu_j^s, \Sigma_j^{ss})}

(``gmr.GMM.predict``). The input is the normalised time (phase) s in [0, 1] of each sample, so
demonstrations of different durations align the way elmap_cvx resamples them.

Implementation choices (ours; [1] leaves them open):

* every column of (s, x) is standardised (zero mean, unit std) before fitting and the prediction is
  mapped back, so the EM does not depend on the length unit;
* initialisation is time-based: the phase axis is cut into K equal slices and each component starts
  from the mean and covariance of its slice (deterministic; ``init="kmeans++"`` uses gmr's k-means++
  seeded by ``random_state`` instead);
* EM is gmr's (``GMM.from_samples``) run one iteration at a time so that ``reg`` x I is added to every
  covariance after each M-step (in standardised units), which keeps a component that lies on a
  straight segment of a single demonstration from becoming singular; it stops when the mean
  log-likelihood improves by less than ``tol`` or after ``n_iter`` iterations.

Default K = 10 components: on the first demonstration of each of the 26 LASA shapes (1000 samples)
the RMSE of the GMR reproduction relative to the bounding-box diagonal is on average 2.2 % / 1.4 % /
1.0 % / 0.6 % (worst 3.8 % / 2.8 % / 1.6 % / 1.3 %) for K = 6 / 8 / 10 / 12; K = 10 keeps every
component supported by many samples of a single demonstration. [1] selects K by BIC, which this
class does not do.

GMR has no mechanism for start, goal or via-point conditions (Sec. II of the paper): requesting any
raises ``NotImplementedError``.

References
----------
[1] S. Calinon, F. Guenter, A. Billard, "On learning, representing, and generalizing a task in a
    humanoid robot", IEEE Trans. Systems, Man, and Cybernetics, Part B, 37(2), 2007.
[2] Z. Ghahramani, M. I. Jordan, "Supervised learning from incomplete data via an EM approach",
    NeurIPS 1994.
[3] A. Fabisch, ``gmr`` (Python library), ``gmr.GMM``.
"""

from __future__ import annotations

import numpy as np

from ..core.demonstration import Demonstration
from .base import Baseline, check_float, check_int

__all__ = ["GMR"]

INITS = ("time", "kmeans++")


def _import_gmm():
    try:
        from gmr import GMM
    except ImportError as exc:  # pragma: no cover - environment problem
        raise ImportError(
            f"the GMR baseline needs the package gmr: pip install 'elmap_cvx[baselines]' ({exc})"
        ) from exc
    return GMM


def _mean_log_likelihood(Z: np.ndarray, priors: np.ndarray, means: np.ndarray, covs: np.ndarray) -> float:
    """Mean over the rows of Z of log sum_k pi_k N(z; mu_k, Sigma_k) (log-sum-exp, vectorised)."""
    n, D = Z.shape
    L = np.linalg.cholesky(covs)  # (K, D, D)
    diff = Z[None, :, :] - means[:, None, :]  # (K, n, D)
    sol = np.linalg.solve(L, diff.transpose(0, 2, 1))  # (K, D, n): L^-1 (z - mu)
    maha = np.einsum("kdn,kdn->kn", sol, sol)
    log_det = 2.0 * np.log(np.abs(np.diagonal(L, axis1=1, axis2=2))).sum(axis=1)
    log_p = np.log(np.maximum(priors, np.finfo(float).tiny))[:, None] - 0.5 * (
        maha + log_det[:, None] + D * np.log(2.0 * np.pi)
    )
    top = log_p.max(axis=0)
    return float(np.mean(top + np.log(np.exp(log_p - top).sum(axis=0))))


class GMR(Baseline):
    """GMM on (phase, position) with GMR retrieval of the position given the phase [1].

    Parameters
    ----------
    n_components : int, default 10
        Number K of Gaussian components.
    n_iter : int, default 200
        Maximum number of EM iterations.
    tol : float, default 1e-6
        Stop when the mean log-likelihood per sample improves by less than this.
    reg : float, default 1e-6
        Diagonal regularisation added to every covariance after each M-step (standardised units).
    init : {"time", "kmeans++"}, default "time"
        Initialisation of the components (see the module docstring).
    random_state : int, default 0
        Seed handed to gmr (used by "kmeans++"); fixed so results are deterministic.
    """

    name = "gmr"
    supports_start = False
    supports_goal = False
    supports_via_points = False

    def __init__(
        self,
        n_components: int = 10,
        n_iter: int = 200,
        tol: float = 1e-6,
        reg: float = 1e-6,
        init: str = "time",
        random_state: int = 0,
    ) -> None:
        self.n_components = check_int(n_components, "n_components", 1)
        self.n_iter = check_int(n_iter, "n_iter", 1)
        self.tol = check_float(tol, "tol", nonnegative=True)
        self.reg = check_float(reg, "reg", positive=True)
        if init not in INITS:
            raise ValueError(f"init must be one of {INITS}, got {init!r}")
        self.init = init
        self.random_state = check_int(random_state, "random_state", 0)
        self._params = dict(
            n_components=self.n_components,
            n_iter=self.n_iter,
            tol=self.tol,
            reg=self.reg,
            init=self.init,
            random_state=self.random_state,
        )

    def _fit(self, demos: list[Demonstration]) -> None:
        GMM = _import_gmm()
        T, d, K = self.n_samples_, self.dim_, self.n_components
        s = np.linspace(0.0, 1.0, T)
        data = np.vstack([np.column_stack([s, demo.positions]) for demo in demos])  # (m T, 1 + d)
        if K > data.shape[0]:
            raise ValueError(f"n_components={K} exceeds the number of samples {data.shape[0]}")
        self.offset_ = data.mean(axis=0)
        scale = data.std(axis=0)
        self.scale_ = np.where(scale > 0.0, scale, 1.0)
        Z = (data - self.offset_) / self.scale_
        eye = np.eye(1 + d)

        if self.init == "time":
            edges = np.linspace(0.0, 1.0, K + 1)
            slot = np.clip(np.searchsorted(edges, data[:, 0], side="right") - 1, 0, K - 1)
            means = np.empty((K, 1 + d))
            covs = np.empty((K, 1 + d, 1 + d))
            for k in range(K):
                Zk = Z[slot == k]
                if Zk.shape[0] == 0:  # cannot happen with T >= K, kept for safety
                    Zk = Z
                means[k] = Zk.mean(axis=0)
                centred = Zk - means[k]
                covs[k] = centred.T @ centred / Zk.shape[0] + self.reg * eye
            gmm = GMM(
                n_components=K,
                priors=np.full(K, 1.0 / K),
                means=means,
                covariances=covs,
                random_state=self.random_state,
            )
            init_params = "random"  # unused: means and covariances are given
        else:
            gmm = GMM(n_components=K, random_state=self.random_state)
            init_params = "kmeans++"

        loglik = -np.inf
        self.n_iter_ = 0
        for it in range(self.n_iter):
            gmm.from_samples(Z, n_iter=1, init_params=init_params)  # one E- and one M-step
            gmm.covariances = gmm.covariances + self.reg * eye
            self.n_iter_ = it + 1
            new = _mean_log_likelihood(Z, gmm.priors, gmm.means, gmm.covariances)
            if new - loglik < self.tol:
                loglik = max(new, loglik)
                break
            loglik = new
        self.log_likelihood_ = loglik  # mean log-density per sample, standardised units
        self.gmm_ = gmm

    def _reproduce(self, n_samples: int, start, goal, via_points) -> np.ndarray:
        s = np.linspace(0.0, 1.0, n_samples)
        z_s = ((s - self.offset_[0]) / self.scale_[0])[:, None]
        z_x = self.gmm_.predict(np.array([0]), z_s)
        return z_x * self.scale_[1:] + self.offset_[1:]

    def _unsupported_reason(self, what: str) -> str:
        return (
            "GMM/GMR retrieves the regression of the demonstrations and has no mechanism for start, "
            "goal or via-point constraints (paper Sec. II)"
        )
