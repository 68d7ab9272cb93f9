"""Task files: a whole learning-from-demonstration task in one TOML file, checked, then run.

    from elmap_cvx.tasks import Task

    task = Task.from_file("examples/pressing.toml")   # schema validation (types, ranges, unknown keys)
    checked = task.check()                            # everything that needs no fit: files, dimensions,
                                                      # constraints, solver support, robot frames, reach
    result = task.run("out/pressing")                 # fit, optional IK + TOPP-RA, outputs, summary figure
    result.reproduction.nodes, result.plan, result.files, result.metrics

A task names its demonstrations (files relative to the task file, or ``"lasa:<shape>"``), the map
settings, hard or soft constraints (via-points by node, phase or nearest initial node; presses found
in the data; boxes; half-spaces; tubes), the M-step solver, an optional robot step (UR5e or a URDF,
Slerp or fixed orientation) and the outputs to write. The schema with its defaults is documented in
``examples/README.md``; :mod:`elmap_cvx.tasks.schema` holds the typed specifications and the errors.

Every failure is a :class:`~elmap_cvx.tasks.schema.TaskError` (a ``ValueError``) whose message starts
with the key path of its cause. Nothing is written before the fit and the robot step have succeeded
and all figures are rendered; each output file is then replaced atomically (:mod:`elmap_cvx.tasks.atomic`),
so a failed task leaves an existing output folder as it was.

``cli_run(path, out_dir)`` and ``cli_check(path)`` are the ``elmap-cvx run`` / ``elmap-cvx check``
commands (they print, and return the exit status: 0, or 2 with one ``elmap-cvx: error: ...`` line);
``python -m elmap_cvx.tasks run|check TASK.toml`` runs them directly.

Reading TOML needs :mod:`tomllib` (Python >= 3.11) or the ``tomli`` package on Python 3.10.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import (
    TYPE_CHECKING,
    Any,
    Mapping,
    Optional,
    Union,
)

try:  # Python >= 3.11
    import tomllib as _toml
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    try:
        import tomli as _toml  # type: ignore[no-redef]
    except ModuleNotFoundError:
        _toml = None  # type: ignore[assignment]

from .errors import MissingFileError, TaskFileError
from .resolve import _check
from .runner import _run
from .schema import parse_task

if TYPE_CHECKING:
    from .resolve import CheckedTask
    from .runner import TaskResult
    from .schema import OutputsSpec, RobotSpec, TaskSpec


@dataclass(frozen=True)
class Task:
    """A validated task file (see the module docstring). Build it with :meth:`from_file` or
    :meth:`from_dict`.

    Attributes
    ----------
    spec : TaskSpec
        The typed sections (also as the properties below).
    base_dir : Path
        The folder relative paths in the task were resolved against.
    source : Path or None
        The task file (None for :meth:`from_dict`).
    """

    spec: TaskSpec
    base_dir: Path
    source: Optional[Path] = None

    # convenient access to the sections
    @property
    def name(self) -> str:
        """The task's name."""
        return self.spec.name

    @property
    def demonstrations(self):
        """The ``[demonstrations]`` table, parsed."""
        return self.spec.demonstrations

    @property
    def map(self):
        """The ``[map]`` table, parsed."""
        return self.spec.map

    @property
    def constraints(self) -> tuple:
        """The ``[[constraints]]`` entries, parsed, in file order."""
        return self.spec.constraints

    @property
    def solver(self):
        """The ``[solver]`` table, parsed."""
        return self.spec.solver

    @property
    def robot(self) -> Optional[RobotSpec]:
        """The ``[robot]`` table, parsed (None without one)."""
        return self.spec.robot

    @property
    def outputs(self) -> OutputsSpec:
        """The ``[outputs]`` table, parsed."""
        return self.spec.outputs

    # ------------------------------------------------------------------------------------------
    @classmethod
    def from_file(cls, path: Union[str, Path]) -> "Task":
        """Read and validate a TOML task file; relative paths in it are relative to its folder.

        Parameters
        ----------
        path : str or os.PathLike
            A TOML task file (schema: examples/README.md).

        Returns
        -------
        Task
            The validated task.

        Raises
        ------
        MissingFileError
            If the file does not exist.
        TaskFileError
            If it is a folder, cannot be read, is not UTF-8, is empty or is not valid TOML.
        TaskError
            For a wrong key or value (the message names its key path).
        """
        p = Path(path)
        label = str(path)
        if not p.exists():
            raise MissingFileError(label, "no such task file")
        if p.is_dir():
            raise TaskFileError(label, "is a folder, not a task file")
        if _toml is None:  # pragma: no cover - Python 3.10 without tomli
            raise TaskFileError(label, "reading TOML on Python 3.10 needs the package tomli (pip install tomli)")
        try:
            raw = p.read_bytes()
        except OSError as exc:
            raise TaskFileError(label, f"cannot be read ({exc.strerror or exc})") from None
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise TaskFileError(label, f"is not UTF-8 text ({exc})") from None
        if not text.strip():
            raise TaskFileError(label, "is empty (a task needs at least a [demonstrations] table with files)")
        try:
            data = _toml.loads(text)
        except _toml.TOMLDecodeError as exc:
            raise TaskFileError(label, f"is not valid TOML: {exc}") from None
        return cls.from_dict(data, p.resolve().parent, name=p.stem, source=p.resolve())

    @classmethod
    def from_dict(
        cls,
        data: Mapping[str, Any],
        base_dir: Union[str, Path, None] = None,
        *,
        name: Optional[str] = None,
        source: Optional[Path] = None,
    ) -> "Task":
        """Validate a task given as a dict (the TOML table); relative paths are resolved against
        ``base_dir`` (default: the current folder). ``name`` is the default task name ("task").

        Parameters
        ----------
        data : Mapping
            The task as the TOML table would give it.
        base_dir : str or os.PathLike, optional
            Folder relative paths are resolved against (default: the current folder).
        name : str, optional
            Default task name, used when the table has no ``name`` key (default ``"task"``).
        source : Path, optional
            Where the table came from, for messages.

        Returns
        -------
        Task
            The validated task.

        Raises
        ------
        TaskError
            For a wrong key or value (the message names its key path).
        """
        base = Path(base_dir).resolve() if base_dir is not None else Path.cwd()
        spec = parse_task(data, base, default_name=name or "task")
        return cls(spec, base, source)

    # ------------------------------------------------------------------------------------------
    def output_dir(self, out_dir: Union[str, Path, None] = None) -> Path:
        """Where :meth:`run` writes: ``out_dir`` if given, else ``outputs.dir`` (relative to the task
        file), else ``out/<name>`` in the current folder.

        Parameters
        ----------
        out_dir : str or os.PathLike, optional
            An explicit output folder.

        Returns
        -------
        Path
            The output folder.
        """
        if out_dir is not None:
            return Path(out_dir)
        if self.outputs.dir is not None:
            return Path(self.outputs.dir)
        return Path.cwd() / "out" / self.name

    def check(self) -> "CheckedTask":
        """Validate everything that can be checked without fitting; returns what :meth:`run` needs.

        Loads the demonstrations (files exist and hold usable data, selected indices exist, one
        dimension), checks the map against the data (n_nodes <= M, weights and initial map defined),
        resolves the constraints (dimensions, node indices, presses found, nearest nodes of the
        initial map) and compiles them (cheap infeasibility), picks or checks the M-step solver
        (it must enforce every hard constraint and accept the options), and builds the robot model
        (URDF loads and has the frames, seed within the limits, via-points within reach).

        Returns
        -------
        CheckedTask
            Loaded demonstrations, compiled constraints, the chosen solver and robot set-up.

        Raises
        ------
        TaskError
            For any problem found (a subclass of :mod:`elmap_cvx.tasks.errors` where one fits: missing
            file, unusable data, conflicting constraints, unavailable solver, unreachable via-point);
            the message names its key.
        """
        return _check(self)

    def run(self, out_dir: Union[str, Path, None] = None) -> "TaskResult":
        """:meth:`check`, fit, the robot step if any, then write the outputs (all or none) to
        :meth:`output_dir`. Returns a :class:`TaskResult`.

        Parameters
        ----------
        out_dir : str or os.PathLike, optional
            Output folder (default: the task's ``outputs.dir``).

        Returns
        -------
        TaskResult
            The reproduction, the plan (with a robot step), the metrics and the files written.

        Raises
        ------
        TaskError
            As :meth:`check`, and :class:`~elmap_cvx.tasks.errors.FitError`,
            :class:`~elmap_cvx.tasks.errors.RobotError` when the fit or the robot step fails.
        """
        return _run(self, out_dir)
