"""``elmap-cvx run`` / ``elmap-cvx check`` (and ``python -m elmap_cvx.tasks``): print, and return the exit
status, 0 or 2 with one ``elmap-cvx: error: ...`` line (interrupts and internal errors: see
:func:`elmap_cvx.tasks.outputs.guarded`).
"""

from __future__ import annotations

import argparse
import sys
import traceback
from pathlib import Path
from typing import Optional, Sequence, TextIO, Union

from .errors import TaskError
from .summary import _em_settings
from .task import Task

_CLI_ERRORS = (TaskError, ValueError, OSError, RuntimeError, ImportError)


def _error(exc: BaseException, stderr: TextIO, debug: bool = False) -> int:
    if debug:  # the traceback as well (--debug), the exit status the same
        traceback.print_exception(exc, file=stderr)
    text = " ".join(str(exc).split("\n"))
    print(f"elmap-cvx: error: {text}", file=stderr)
    return 2


def cli_check(
    path: Union[str, Path], *, stdout: Optional[TextIO] = None, stderr: Optional[TextIO] = None, debug: bool = False
) -> int:
    """``elmap-cvx check TASK.toml``: validate without fitting and print a summary.

    Parameters
    ----------
    path : str or os.PathLike
        The task file.
    stdout, stderr : text stream, optional
        Where the summary and the error line go (default: the process's).
    debug : bool
        Also print the traceback of an error (``--debug``).

    Returns
    -------
    int
        0 if valid, else 2 with one ``elmap-cvx: error: <key>: <problem>`` line on stderr.
    """
    stdout = stdout or sys.stdout
    stderr = stderr or sys.stderr
    try:
        checked = Task.from_file(path).check()
    except _CLI_ERRORS as exc:
        return _error(exc, stderr, debug)
    print(checked.summary(), file=stdout)
    return 0


def cli_run(
    argv_path: Union[str, Path],
    out_dir: Union[str, Path, None] = None,
    *,
    stdout: Optional[TextIO] = None,
    stderr: Optional[TextIO] = None,
    debug: bool = False,
) -> int:
    """``elmap-cvx run TASK.toml [--out DIR]``: check, fit, robot step, write the outputs; print what was done.

    Parameters
    ----------
    argv_path : str or os.PathLike
        The task file.
    out_dir : str or os.PathLike, optional
        Output folder (default: the task's ``outputs.dir``).
    stdout, stderr : text stream, optional
        Where the report and the error line go (default: the process's).
    debug : bool
        Also print the traceback of an error (``--debug``).

    Returns
    -------
    int
        0 on success, else 2 with one ``elmap-cvx: error: ...`` line on stderr (the exit codes of
        :mod:`elmap_cvx.cli`).
    """
    stdout = stdout or sys.stdout
    stderr = stderr or sys.stderr
    try:
        task = Task.from_file(argv_path)
        result = task.run(out_dir)
    except _CLI_ERRORS as exc:
        return _error(exc, stderr, debug)
    rep, m = result.reproduction, result.metrics
    print(
        f"task {task.name}: {len(result.checked.demos)} demonstration(s), M = {result.checked.n_data} points, "
        f"{len(result.checked.constraints)} constraint(s), solver {result.checked.solver}",
        file=stdout,
    )
    print(
        f"fit: N = {rep.n_nodes}, {rep.iterations} EM iterations ({rep.stop_reason}), energy "
        f"{rep.energies[-1]:.6g}, max constraint violation {m['max_constraint_violation']:.3g}, "
        f"{1e3 * rep.timings['total']:.0f} ms",
        file=stdout,
    )
    settings = _em_settings(task.map, rep)
    if settings:  # which EM ran, when it is not the paper's
        print(f"EM: {', '.join(settings)}", file=stdout)
    if result.plan is not None:
        print(result.plan.summary(), file=stdout)
    for name, p in result.files.items():
        print(f"{name} written to {p}", file=stdout)
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m elmap_cvx.tasks run TASK.toml [--out DIR]`` or ``... check TASK.toml``.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: 0 ok, 2 bad input or infeasible, 1 internal error, 130 / 143 interrupted.
    """
    ap = argparse.ArgumentParser(prog="python -m elmap_cvx.tasks", description="Run or check elmap_cvx task files.")
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="check, fit, robot step, write the outputs")
    r.add_argument("task", help="a TOML task file")
    r.add_argument("--out", default=None, help="output folder (default: outputs.dir, else out/<name>)")
    c = sub.add_parser("check", help="validate a task file without fitting")
    c.add_argument("task", help="a TOML task file")
    ap.add_argument("--debug", action="store_true", help="show Python tracebacks of errors")
    for p in (r, c):  # also after the subcommand, as elmap-cvx takes it (SUPPRESS keeps a --debug given before)
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show Python tracebacks")
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else 2
    from .outputs import guarded

    return guarded(
        lambda: (
            cli_run(args.task, args.out, debug=args.debug)
            if args.command == "run"
            else cli_check(args.task, debug=args.debug)
        ),
        debug=args.debug,
    )
