r"""The DMP the paper compares with: Pastor et al. 2009 [1], improved form, forcing term by LWR.

This is our own implementation of the formulation in [1], with the settings the paper's authors used
(paper_facts.md, "DMP baseline"): 20 kernels, K = 50, D = K / 4, canonical cutoff 0.001, kernel
activation 0.1, explicit Euler rolled out at the demonstration's own sample count. It is distinct from
:class:`~elmap_cvx.baselines.dmp.DMP` (``movement_primitives``), which learns its weights by global
least squares on a different basis: the two differ in how they keep sharp corners (Fig. 11).

Equations (one per coordinate, all coordinates share the phase s; time t in [s], tau [s] the duration):

canonical system
    :math:`\tau \dot s = -\alpha s`, :math:`s(0) = 1`, so :math:`s(t) = \exp(-\alpha t / \tau)` with
    :math:`\alpha = -\ln s_{\min}` (``cutoff`` :math:`s_{\min} = 0.001` is reached at t = tau).
transformation system [1, eqs. 4-5]
    :math:`\tau \dot v = K (g - x) - D v - K (g - x_0) s + K f(s)`, :math:`\tau \dot x = v`
    (x position [data units], v = tau dx/dt, K and D dimensionless because time is in units of tau).
forcing term (locally weighted regression, local models without offset)
    :math:`f(s) = s \sum_i \psi_i(s) w_i / \sum_i \psi_i(s)`, :math:`\psi_i(s) = \exp(-(s - c_i)^2 / h_i)`;
    centres :math:`c_i = \exp(-\alpha i / (n - 1))`, i = 0..n-1 (exponentially spaced in s, i.e. equally
    spaced in time, from s = 1 to s = s_min); widths :math:`h_i = (c_{i+1} - c_i)^2 / (-\ln a)` so that
    kernel i has fallen to the activation a = 0.1 at the next centre (:math:`c_n = \exp(-\alpha n/(n-1))`).
learning
    the target along the demonstration (sample k at :math:`t_k = k \tau / (T - 1)`, :math:`s_k = s(t_k)`)
    is :math:`f_k = (\tau^2 \ddot x_k + D \tau \dot x_k) / K - (g - x_k) + (g - x_0) s_k`, i.e. the
    transformation system solved for f; derivatives by 5-point central differences on the recording extended
    at rest (end samples held), so a demonstration that starts moving is learnt as coming from rest.
    Each kernel's slope is the weighted least-squares fit of :math:`f \approx w_i s` with weights :math:`\psi_i(s_k)`:
    :math:`w_i = \sum_k \psi_i(s_k) s_k f_k / (\sum_k \psi_i(s_k) s_k^2 + r)` (r = 1e-10).
rollout
    forward Euler with step :math:`\Delta t = \tau / (T - 1)`, T the demonstration's sample count:
    :math:`a_k = (K (g - x_k) - D v_k - K (g - x_0) s_k + K f(s_k)) / \tau`,
    :math:`x_{k+1} = x_k + \Delta t\, v_k / \tau`, :math:`v_{k+1} = v_k + \Delta t\, a_k`;
    ``substeps`` > 1 integrates with :math:`\Delta t / \text{substeps}` and keeps every substeps-th state.

Because the stiff limit (K large) makes x follow :math:`g - (g - x_0) s + f(s)`, a stiff DMP tracks the
20-kernel regression of the demonstration, not the demonstration: corners that the kernels smooth stay
rounded however large K is.

Checked against the authors' own DMP (their unlicensed code, run outside this repository): on the writing
demo ``eel.h5`` #0 both give Fréchet 0.0335 / 0.0336, angular dissimilarity 0.2152 / 0.2152 and total jerk
12.03 / 12.03 against the demonstration; the rollouts differ by at most 0.001 there (0.007 on ``box.h5``,
which starts moving fast), what remains being the authors' one-step phase lag and time step 1/T instead
of 1/(T-1).

Conditions: start :math:`x_0` and goal g; no via-points. Given several demonstrations it fits their
sample-wise mean (``mean_demo_``), as :class:`~elmap_cvx.baselines.dmp.DMP` does.

References
----------
[1] P. Pastor, H. Hoffmann, T. Asfour, S. Schaal, "Learning and generalization of motor skills by
    learning from demonstration", IEEE ICRA 2009, pp. 763-768.
[2] S. Schaal, C. G. Atkeson, "Constructive incremental learning from only local information",
    Neural Computation 10(8), 1998 (locally weighted regression).
"""

from __future__ import annotations

import numpy as np

from ..core.demonstration import Demonstration
from .base import Baseline, check_float, check_int

__all__ = ["PastorDMP", "kernel_centres_widths", "five_point_derivatives"]

#: ridge term of each kernel's slope (keeps an empty kernel at w_i = 0)
RIDGE = 1e-10


def kernel_centres_widths(
    n_kernels: int, cutoff: float = 0.001, activation: float = 0.1
) -> tuple[np.ndarray, np.ndarray]:
    """Centres c_i = exp(-alpha i / (n-1)) and widths h_i = (c_{i+1} - c_i)^2 / (-ln a), alpha = -ln cutoff.

    Parameters
    ----------
    n_kernels : int
        Number of kernels n.
    cutoff : float
        Value of the phase at the end of the movement, exp(-alpha).
    activation : float
        Activation a of a kernel at its neighbour's centre.

    Returns
    -------
    centres, widths : (n,) ndarray
        c_i and h_i.
    """
    alpha = -np.log(cutoff)
    c = np.exp(-alpha * np.arange(n_kernels + 1) / (n_kernels - 1))
    h = (c[1:] - c[:-1]) ** 2 / (-np.log(activation))
    return c[:-1], h


def _stencil(p: np.ndarray, dt: float) -> np.ndarray:
    """(p[k-2] - 8 p[k-1] + 8 p[k+1] - p[k+2]) / (12 dt) at the interior samples k = 2..len(p)-3."""
    return (p[:-4] - 8.0 * p[1:-3] + 8.0 * p[3:-1] - p[4:]) / (12.0 * dt)


def five_point_derivatives(x: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration of samples x (T, ...) at step dt by 5-point central differences.

    The recording is extended at rest (its first and last samples held for 4 more steps), the
    velocity is differenced on the extension (T + 4 values) and the acceleration on that velocity,
    so a demonstration that starts or ends while moving gets the acceleration of coming from rest.

    Parameters
    ----------
    x : (T, ...) ndarray
        The samples [data units].
    dt : float
        The time step [s].

    Returns
    -------
    velocity, acceleration : (T, ...) ndarray
        [data units/s] and [data units/s^2].
    """
    p = np.concatenate([np.repeat(x[:1], 4, axis=0), x, np.repeat(x[-1:], 4, axis=0)])
    v = _stencil(p, dt)  # T + 4 values, v[2:-2] at the recorded samples
    return v[2:-2], _stencil(v, dt)


class PastorDMP(Baseline):
    """Pastor et al. 2009 DMP [1] with an LWR forcing term, the paper's DMP (see the module docstring).

    Parameters
    ----------
    n_kernels : int, default 20
        LWR kernels per coordinate (the paper's "20 basis functions").
    K : float, default 50.0
        Spring constant (dimensionless, time in units of tau).
    D : float or None, default None
        Damping; None means K / 4 (the authors' setting; damping ratio D / (2 sqrt K) = 0.88 at K = 50).
    cutoff : float, default 0.001
        Phase s_min reached at t = tau; alpha = -ln(cutoff).
    activation : float, default 0.1
        Value of a kernel at its neighbour's centre.
    substeps : int, default 1
        Euler substeps per output sample (1: the authors' rollout at the demonstration's sample count).
    """

    name = "pastor-dmp"
    supports_start = True
    supports_goal = True
    supports_via_points = False

    def __init__(
        self,
        n_kernels: int = 20,
        K: float = 50.0,
        D: float | None = None,
        cutoff: float = 0.001,
        activation: float = 0.1,
        substeps: int = 1,
    ) -> None:
        self.n_kernels = check_int(n_kernels, "n_kernels", 2)
        self.K = check_float(K, "K", positive=True)
        self.D = self.K / 4.0 if D is None else check_float(D, "D", positive=True)
        self.cutoff = check_float(cutoff, "cutoff", positive=True)
        if not self.cutoff < 1.0:
            raise ValueError(f"cutoff must lie in (0, 1), got {self.cutoff}")
        self.activation = check_float(activation, "activation", positive=True)
        if not self.activation < 1.0:
            raise ValueError(f"activation must lie in (0, 1), got {self.activation}")
        self.substeps = check_int(substeps, "substeps", 1)
        self.alpha = float(-np.log(self.cutoff))
        self.centres_, self.widths_ = kernel_centres_widths(self.n_kernels, self.cutoff, self.activation)
        self._params = dict(
            n_kernels=self.n_kernels,
            K=self.K,
            D=self.D,
            cutoff=self.cutoff,
            activation=self.activation,
            substeps=self.substeps,
        )

    # -- the model ---------------------------------------------------------------------------------

    def phase(self, t: np.ndarray) -> np.ndarray:
        """s(t) = exp(-alpha t / tau) for times t [s] (tau = the demonstrated duration).

        Parameters
        ----------
        t : ndarray
            Times [s].

        Returns
        -------
        ndarray
            The phases s, same shape as ``t``.
        """
        return np.exp(-self.alpha * np.asarray(t, dtype=float) / self.duration_)

    def kernels(self, s: np.ndarray) -> np.ndarray:
        """psi_i(s) = exp(-(s - c_i)^2 / h_i).

        Parameters
        ----------
        s : ndarray
            Phases s.

        Returns
        -------
        (len(s), n_kernels) ndarray
            The kernel activations.
        """
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return np.exp(-((s[:, None] - self.centres_[None]) ** 2) / self.widths_[None])

    def forcing(self, s: np.ndarray) -> np.ndarray:
        """f(s) = s sum_i psi_i w_i / sum_i psi_i; 0 where the kernels vanish.

        Parameters
        ----------
        s : ndarray
            Phases s.

        Returns
        -------
        (len(s), d) ndarray
            The forcing term.
        """
        s = np.atleast_1d(np.asarray(s, dtype=float))
        psi = self.kernels(s)
        total = psi.sum(axis=1, keepdims=True)
        out = s[:, None] * (psi @ self.weights_) / np.where(total > 1e-9, total, 1.0)
        return np.where(total > 1e-9, out, 0.0)

    def _fit(self, demos: list[Demonstration]) -> None:
        X = np.array(self.mean_demo_, dtype=float)  # (T, d)
        T = X.shape[0]
        tau = self.duration_
        dt = tau / (T - 1)
        xd, xdd = five_point_derivatives(X, dt)
        s = self.phase(np.arange(T) * dt)
        x0, g = X[0], X[-1]
        target = (tau**2 * xdd + self.D * tau * xd) / self.K - (g - X) + (g - x0) * s[:, None]
        psi = self.kernels(s)  # (T, n)
        self.weights_ = (psi.T @ (s[:, None] * target)) / ((psi.T @ s**2) + RIDGE)[:, None]  # (n, d)
        self.target_ = target
        self.phases_ = s
        self.start_ = np.array(X[0], copy=True)
        self.goal_ = np.array(X[-1], copy=True)

    def rollout(
        self,
        start: np.ndarray | None = None,
        goal: np.ndarray | None = None,
        n_samples: int | None = None,
        periods: float = 1.0,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Forward-Euler integration: times t (n,) [s], positions x (n, d), velocities dx/dt (n, d).

        ``n_samples`` output samples over [0, tau] (default T, the demonstration's count), step
        tau / (n - 1) / substeps; ``periods`` > 1 integrates on past tau at the same step (the phase
        keeps decaying, f -> 0), e.g. to check convergence at the goal.

        Parameters
        ----------
        start, goal : (d,) ndarray, optional
            New start and goal [data units] (default: the demonstration's).
        n_samples : int, optional
            Number of output samples n over [0, tau] (default T).
        periods : float
            Integrate over periods * tau.

        Returns
        -------
        t, x, dx : ndarray
            Times (n,) [s], positions (n, d) [data units], velocities (n, d) [data units/s].
        """
        if not hasattr(self, "weights_"):
            raise RuntimeError("PastorDMP: call fit(demos) first")
        n = self.n_samples_ if n_samples is None else check_int(n_samples, "n_samples", 2)
        x0 = self.start_ if start is None else np.asarray(start, dtype=float)
        g = self.goal_ if goal is None else np.asarray(goal, dtype=float)
        tau, K, D, m = self.duration_, self.K, self.D, self.substeps
        dt = tau / (n - 1) / m
        n_out = int(round((n - 1) * periods)) + 1
        steps = (n_out - 1) * m
        s_all = self.phase(np.arange(steps + 1) * dt)
        f_all = self.forcing(s_all)  # the forcing term depends on t only: evaluate it once
        x = np.empty((n_out, x0.size))
        v_out = np.empty_like(x)
        xk, vk = x0.astype(float).copy(), np.zeros(x0.size)
        x[0], v_out[0] = xk, 0.0
        for k in range(steps):
            a = (K * (g - xk) - D * vk - K * (g - x0) * s_all[k] + K * f_all[k]) / tau
            xk = xk + dt * vk / tau
            vk = vk + dt * a
            if (k + 1) % m == 0:
                j = (k + 1) // m
                x[j], v_out[j] = xk, vk / tau
        return np.arange(n_out) * (tau / (n - 1)), x, v_out

    def _reproduce(
        self, n_samples: int, start: np.ndarray | None, goal: np.ndarray | None, via_points: list
    ) -> np.ndarray:
        t, X, _ = self.rollout(start, goal)  # at the demonstration's sample count
        if n_samples == X.shape[0]:
            return X
        t_out = np.linspace(0.0, self.duration_, n_samples)
        return np.column_stack([np.interp(t_out, t, X[:, j]) for j in range(self.dim_)])

    def _unsupported_reason(self, what: str) -> str:
        return "a DMP [Pastor et al. 2009] only adapts its start and goal; it has no mechanism for via-points"
