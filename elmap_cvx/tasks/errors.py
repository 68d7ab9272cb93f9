"""The errors a task can raise. Every one is a :class:`TaskError` (a ``ValueError``) whose message starts
with the key path of its cause; subclasses also derive from the library's own error where there is one
(a :class:`ConstraintConflict` is an :class:`~elmap_cvx.constraints.InfeasibleConstraints`, ...), so
code that catches the library errors catches these too.
"""

from __future__ import annotations

from typing import Optional

from ..constraints import InfeasibleConstraints
from ..solvers.base import SolverError, SolverNotFound, UnsupportedConstraint


class TaskError(ValueError):
    """A task is invalid or failed. ``str(error)`` is ``"<key>: <problem>"`` (``problem`` alone if
    ``key`` is empty).

    Parameters
    ----------
    key : str
        The key path of the cause (``"map.lam"``, ``"constraints[2].node"``; the task file's name for
        file-level errors).
    problem : str
        What is wrong, the rest of the message.

    Attributes
    ----------
    key : str
        As given.
    problem : str
        As given.
    """

    def __init__(self, key: str, problem: str) -> None:
        self.key = key
        self.problem = problem
        # not super().__init__: some library bases (IKError) take other arguments
        ValueError.__init__(self, f"{key}: {problem}" if key else problem)

    def __reduce__(self):
        return (type(self), (self.key, self.problem))


class TaskFileError(TaskError):
    """The task file cannot be read, is not valid TOML, or is not a table.

    Parameters
    ----------
    key, problem : str
        As :class:`TaskError`.
    """


class MissingFileError(TaskError, FileNotFoundError):
    """A file the task names (data, tube reference, URDF) does not exist.

    Parameters
    ----------
    key, problem : str
        As :class:`TaskError`.
    """


class DataError(TaskError):
    """A data file exists but cannot be used: unreadable, empty, wrong shapes, NaN, no motion.

    Parameters
    ----------
    key, problem : str
        As :class:`TaskError`.
    """


class ConstraintConflict(TaskError, InfeasibleConstraints):
    """The hard constraints cannot all hold (names the constraints in conflict).

    Parameters
    ----------
    key, problem : str
        As :class:`TaskError`.
    """


class SolverUnavailable(TaskError, SolverNotFound):
    """The M-step solver is unknown or not installed.

    Parameters
    ----------
    key, problem : str
        As :class:`TaskError`.
    """


class SolverUnsupported(TaskError, UnsupportedConstraint):
    """The M-step solver (or, for ``name = "auto"``, every installed one) cannot enforce a constraint.

    Parameters
    ----------
    key, problem : str
        As :class:`TaskError`.
    """


class RobotModelError(TaskError):
    """The robot model cannot be built: invalid URDF, missing frame, bad limits.

    Parameters
    ----------
    key, problem : str
        As :class:`TaskError`.
    """


class UnreachableError(TaskError):
    """A via-point or a node lies outside the arm's reach.

    Parameters
    ----------
    key, problem : str
        As :class:`TaskError`.
    node : int, optional
        The node index, if known.

    Attributes
    ----------
    node : int or None
        As given.
    """

    def __init__(self, key: str, problem: str, node: Optional[int] = None) -> None:
        super().__init__(key, problem)
        self.node = node

    def __reduce__(self):
        return (type(self), (self.key, self.problem, self.node))


class RobotError(TaskError):
    """The robot step failed while running: IK did not converge, TOPP-RA or the trajectory checks failed.

    Parameters
    ----------
    key, problem : str
        As :class:`TaskError`.
    """


class KeepOutCollision(RobotError):
    """With ``robot.keep_out_links = true``, a link of the arm enters a keep-out region of the task
    (``key``: that ``constraints[i]``); the keep-out constraint itself holds only for the tool point.

    Parameters
    ----------
    key, problem : str
        As :class:`TaskError`.
    """


class FitError(TaskError, SolverError):
    """The M-step solver failed while fitting (its status is in the message).

    Parameters
    ----------
    key, problem : str
        As :class:`TaskError`.
    """


#: (class, when it is raised) for the documentation table.
ERROR_TYPES = (
    (
        TaskError,
        "a key or value of the task is wrong: unknown key, wrong type, out of range, "
        "missing required key, keys that exclude each other, a selection index out of range, an option "
        "the solver does not take; an output figure that cannot be drawn",
    ),
    (TaskFileError, "the task file cannot be read, is not valid TOML, or needs tomli on Python 3.10"),
    (MissingFileError, "a data file, tube reference file or URDF does not exist"),
    (
        DataError,
        "a data file cannot be loaded or used: empty, not numeric, wrong array shape, NaN/inf, "
        "zero-length or non-moving demonstration, mixed dimensions",
    ),
    (
        ConstraintConflict,
        "the hard constraints contradict each other (two via-points on one node, a "
        "via-point outside a box or half-space, empty box), found before or while fitting",
    ),
    (SolverUnavailable, "solver.name is not an installed M-step solver"),
    (SolverUnsupported, "the solver cannot enforce a hard constraint (or no installed solver can, for auto)"),
    (RobotModelError, "the URDF does not load, lacks the base or tool frame, or has unusable limits"),
    (UnreachableError, "a via-point (check) or a node (run) is beyond the arm's reach"),
    (RobotError, "IK, TOPP-RA or the trajectory checks fail during run"),
    (
        KeepOutCollision,
        "with robot.keep_out_links = true, a link of the arm passes through a keep-out region during run",
    ),
    (FitError, "the M-step solver fails during the fit"),
)
