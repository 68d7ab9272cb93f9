r"""Dynamic movement primitives in the formulation of Pastor et al. [1], via ``movement_primitives``.

The paper compares elastic maps with a DMP "as formulated in [1] with 20 basis functions" (Sec. V-E,
Table II) and with several spring/damping tunings (Fig. 11); the authors' usual DMP used K = 50 and
D = K / 4.

Formulation [1], for each of the d coordinates, with execution time tau [s]:

.. math::

    \tau \dot v = K (g - x) - D v - K (g - x_0) s + K f(s), \qquad \tau \dot x = v, \qquad
    \tau \dot s = -\alpha_s s,

so that :math:`\tau^2 \ddot x = K (g - x) - D \tau \dot x - K (g - x_0) s + K f(s)`, with start
:math:`x_0`, goal :math:`g`, phase :math:`s` decaying from 1 and the forcing term
:math:`f(s) = s \sum_i w_i \psi_i(s) / \sum_i \psi_i(s)` (normalised Gaussian basis functions
:math:`\psi_i`). The term :math:`-K (g - x_0) s` is what distinguishes [1] from the original
formulation of Ijspeert et al. [2]: the forcing term is not scaled by :math:`g - x_0`, so a new goal
does not mirror or blow up the shape when :math:`g \approx x_0`.

Mapping to the library. ``movement_primitives.dmp.DMP`` with ``smooth_scaling=True`` integrates [3]

.. math::

    \tau^2 \ddot y = \alpha_y \left(\beta_y (g - y) - \tau \dot y - \beta_y (g - y_0) z\right) + f(z),

hence :math:`K = \alpha_y \beta_y` and :math:`D = \alpha_y`, i.e. **alpha_y = D, beta_y = K / D**,
and the library's forcing term equals :math:`K f(s)` of [1] (a re-parametrisation of the same
weights: reproductions are identical). The library's phase is :math:`z = \exp(-\alpha_z t / \tau)` with
:math:`\alpha_z = -\ln 0.01` (z = 0.01 at t = tau), i.e. the canonical system of [1]. K and D are
dimensionless because time is measured in units of tau (for tau = 1 s they equal K [1/s^2] and
D [1/s] of a unit-mass spring-damper). K = 50, D = 12.5 gives a damping ratio D / (2 sqrt(K)) = 0.88.
The library's own defaults (alpha_y = 25, beta_y = 6.25) are K = 156.25, D = 25 (critically damped).

Learning (library, [2]): the target forcing term along the demonstration is
:math:`\tau^2 \ddot x - \alpha_y(\beta_y (g - x) - \tau \dot x - \beta_y (g - x_0) z)`, with
finite-difference velocities and accelerations (the final velocity and acceleration are set to zero),
and the weights solve a (ridge) least-squares problem.

Assumptions: a DMP encodes **one** demonstration. Given several, this class fits the sample-wise mean
of the demonstrations after resampling them to a common length (``mean_demo_``). Integration starts at
rest (zero velocity) and the transformation system converges to the goal at rest, so the method assumes
the demonstration starts and ends at rest; a demonstration that starts moving is followed with a
transient. Execution time tau is the mean demonstrated duration (1.0 s without time stamps); the
integration step is the demonstration's sample spacing tau / (T - 1) [s], and the reproduction is
resampled linearly in time to the requested number of samples.

Conditions: start and goal (x_0 and g above); **no via-points** (a DMP has no mechanism for them [1]).

References
----------
[1] P. Pastor, H. Hoffmann, T. Asfour, S. Schaal, "Learning and generalization of motor skills by
    learning from demonstration", IEEE ICRA 2009, pp. 763-768.
[2] A. J. Ijspeert, J. Nakanishi, H. Hoffmann, P. Pastor, S. Schaal, "Dynamical movement primitives:
    learning attractor models for motor behaviors", Neural Computation 25(2), 2013.
[3] A. Fabisch, ``movement_primitives`` (Python library), ``movement_primitives.dmp.DMP``.
"""

from __future__ import annotations

import numpy as np

from ..core.demonstration import Demonstration
from .base import Baseline, check_float, check_int

__all__ = ["DMP", "gains_to_library"]

STEP_FUNCTIONS = ("rk4", "euler", "rk4-cython", "euler-cython")


def gains_to_library(K: float, D: float) -> tuple[float, float]:
    """(alpha_y, beta_y) of ``movement_primitives`` for spring constant K and damping D: (D, K / D).

    Parameters
    ----------
    K : float
        Spring constant (stiffness) of the transformation system.
    D : float
        Damping of the transformation system.
    """
    return float(D), float(K) / float(D)


def _import_library_dmp():
    try:
        from movement_primitives.dmp import DMP as LibraryDMP  # needs pytransform3d
    except ImportError as exc:  # pragma: no cover - environment problem
        raise ImportError(
            "the DMP baseline needs the packages movement_primitives and pytransform3d: "
            f"pip install 'elmap_cvx[baselines]' ({exc})"
        ) from exc
    return LibraryDMP


class DMP(Baseline):
    """Pastor et al. 2009 DMP [1] fitted to one demonstration (the mean of several).

    Parameters
    ----------
    n_weights_per_dim : int, default 20
        Basis functions per dimension (the paper's setting, Sec. V-E).
    K : float, default 50.0
        Spring constant (dimensionless, time in units of tau); the authors' usual DMP.
    D : float or None, default None
        Damping; None means K / 4 (the authors' usual DMP).
    smooth_scaling : bool, default True
        True: the formulation of [1] (with the -K (g - x_0) s term). False: Ijspeert et al.'s
        transformation system without it.
    regularization : float, default 0.0
        Ridge coefficient of the weight regression (the library's ``regularization_coefficient``).
    step_function : str, default "rk4"
        Library integrator: "rk4", "euler" (sub-stepped at ``int_dt``), or their "-cython" variants.
    int_dt : float, default 0.001
        Internal Euler step [s] of the "euler" integrators.
    """

    name = "dmp"
    supports_start = True
    supports_goal = True
    supports_via_points = False

    def __init__(
        self,
        n_weights_per_dim: int = 20,
        K: float = 50.0,
        D: float | None = None,
        smooth_scaling: bool = True,
        regularization: float = 0.0,
        step_function: str = "rk4",
        int_dt: float = 0.001,
    ) -> None:
        self.n_weights_per_dim = check_int(n_weights_per_dim, "n_weights_per_dim", 2)
        self.K = check_float(K, "K", positive=True)
        self.D = self.K / 4.0 if D is None else check_float(D, "D", positive=True)
        if not isinstance(smooth_scaling, (bool, np.bool_)):
            raise ValueError(f"smooth_scaling must be True or False, got {smooth_scaling!r}")
        self.smooth_scaling = bool(smooth_scaling)
        self.regularization = check_float(regularization, "regularization", nonnegative=True)
        if step_function not in STEP_FUNCTIONS:
            raise ValueError(f"step_function must be one of {STEP_FUNCTIONS}, got {step_function!r}")
        self.step_function = step_function
        self.int_dt = check_float(int_dt, "int_dt", positive=True)
        self._params = dict(
            n_weights_per_dim=self.n_weights_per_dim,
            K=self.K,
            D=self.D,
            smooth_scaling=self.smooth_scaling,
            regularization=self.regularization,
            step_function=self.step_function,
            int_dt=self.int_dt,
        )

    @property
    def alpha_y(self) -> float:
        """The library's alpha_y (= D)."""
        return gains_to_library(self.K, self.D)[0]

    @property
    def beta_y(self) -> float:
        """The library's beta_y (= K / D)."""
        return gains_to_library(self.K, self.D)[1]

    def _fit(self, demos: list[Demonstration]) -> None:
        LibraryDMP = _import_library_dmp()
        X = np.array(self.mean_demo_, dtype=float, copy=True)  # (T, d), fresh copy for the library
        T = X.shape[0]
        tau = self.duration_
        times = np.linspace(0.0, tau, T)  # the demonstration's (normalised) time stamps [s]
        dmp = LibraryDMP(
            n_dims=self.dim_,
            execution_time=tau,
            dt=tau / (T - 1),
            n_weights_per_dim=self.n_weights_per_dim,
            int_dt=self.int_dt,
            smooth_scaling=self.smooth_scaling,
            alpha_y=self.alpha_y,
            beta_y=self.beta_y,
        )
        dmp.imitate(times, X, regularization_coefficient=self.regularization)
        self.dmp_ = dmp
        self.start_ = np.array(X[0], copy=True)
        self.goal_ = np.array(X[-1], copy=True)
        self.weights_ = np.array(dmp.forcing_term.weights_, copy=True)  # (d, n_weights_per_dim)

    def _reproduce(
        self, n_samples: int, start: np.ndarray | None, goal: np.ndarray | None, via_points: list
    ) -> np.ndarray:
        x0 = self.start_ if start is None else start
        g = self.goal_ if goal is None else goal
        dmp = self.dmp_
        dmp.configure(start_y=np.array(x0, copy=True), goal_y=np.array(g, copy=True))
        t, Y = dmp.open_loop(step_function=self.step_function)
        tau = self.duration_
        t_out = np.linspace(0.0, tau, n_samples)
        return np.column_stack([np.interp(t_out, t, Y[:, j]) for j in range(self.dim_)])

    def _unsupported_reason(self, what: str) -> str:
        return "a DMP [Pastor et al. 2009] only adapts its start and goal; it has no mechanism for via-points"
