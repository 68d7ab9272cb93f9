"""Task files: a whole learning-from-demonstration task in one TOML file, checked, then run.

    from elmap_cvx.tasks import Task

    task = Task.from_file("examples/pressing.toml")   # schema validation
    checked = task.check()                            # resolution: data, constraints, solver, robot
    result = task.run("out/pressing")                 # fit, robot step, outputs written atomically

One module per step: :mod:`~elmap_cvx.tasks.schema` (typed specifications, parsing, with the value
readers in :mod:`~elmap_cvx.tasks.values` and the errors in :mod:`~elmap_cvx.tasks.errors`),
:mod:`~elmap_cvx.tasks.task` (the :class:`Task`), :mod:`~elmap_cvx.tasks.resolve` (``check``: data
from :mod:`~elmap_cvx.tasks.data`, constraints with :mod:`~elmap_cvx.tasks.conflicts`, the solver
from :mod:`~elmap_cvx.tasks.solver_choice`, the robot from :mod:`~elmap_cvx.tasks.robot_setup`),
:mod:`~elmap_cvx.tasks.runner` (``run``), :mod:`~elmap_cvx.tasks.summary` (the summary figure),
:mod:`~elmap_cvx.tasks.atomic` (all-or-nothing writes), :mod:`~elmap_cvx.tasks.commands`
(``elmap-cvx run`` / ``check``) and :mod:`~elmap_cvx.tasks.toml_writer`.
"""

from .commands import cli_check, cli_run, main
from .errors import (
    ERROR_TYPES,
    ConstraintConflict,
    DataError,
    FitError,
    KeepOutCollision,
    MissingFileError,
    RobotError,
    RobotModelError,
    SolverUnavailable,
    SolverUnsupported,
    TaskError,
    TaskFileError,
    UnreachableError,
)
from .resolve import CheckedTask
from .runner import TaskResult
from .schema import parse_task
from .solver_choice import SOLVER_PREFERENCE
from .task import Task
from .toml_writer import to_toml

__all__ = [
    "Task",
    "CheckedTask",
    "TaskResult",
    "parse_task",
    "to_toml",
    "SOLVER_PREFERENCE",
    "ERROR_TYPES",
    "TaskError",
    "TaskFileError",
    "MissingFileError",
    "DataError",
    "ConstraintConflict",
    "SolverUnavailable",
    "SolverUnsupported",
    "RobotModelError",
    "UnreachableError",
    "RobotError",
    "KeepOutCollision",
    "FitError",
    "cli_run",
    "cli_check",
    "main",
]
