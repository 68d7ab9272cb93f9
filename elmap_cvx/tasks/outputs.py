"""What every ``elmap-cvx`` command shares about outputs, interrupts and exit codes.

* :func:`check_output` validates one output path (extension, existing folder, not a folder itself)
  before anything is computed; :func:`check_distinct` refuses two outputs on one file.
* :func:`inside_folder` is the symlink rule of task outputs: an output must resolve to a file inside
  the output folder; a subfolder that is a symlink leading out of it is refused. (The output folder
  itself may be a symlink: its resolved path is the folder.)
* :func:`guarded` runs a command: SIGTERM becomes :class:`Interrupted` like SIGINT's
  KeyboardInterrupt; bad input prints one ``elmap-cvx: error: ...`` line and exits 2, an internal error
  one line with a hint and exits 1, an interrupt one line and exits 130 (SIGINT) or 143 (SIGTERM).
  ``debug=True`` prints the traceback as well; the exit status stays the same.

Exit codes: 0 success, 2 bad input or infeasible task (argparse's usage errors too), 1 internal error,
130 / 143 interrupted. Outputs are written through :class:`~elmap_cvx.tasks.atomic.AtomicBatch`, so an
interrupt leaves the complete previous set or the complete new set, and no temporary file.

Test hook: with ``ELMAP_CVX_TEST_PAUSE=<point>`` in the environment the process prints
``elmap-cvx-test-hook: <point>`` on stderr when it reaches that point of writing its outputs and waits
there (up to ``ELMAP_CVX_TEST_PAUSE_SECONDS``, default 60 s) until a signal arrives. Points:
``before-write`` (everything computed, nothing staged), ``staged`` (every temporary file written,
nothing replaced), ``commit`` (the first file replaced; SIGINT and SIGTERM are deferred until the set
is complete), ``after-write`` (the whole set replaced). Only tests set it (``tests/test_interrupts.py``).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import time
import traceback
import warnings
from pathlib import Path
from typing import Callable, Iterable, Iterator, Optional, Sequence, TextIO

__all__ = [
    "Interrupted",
    "signals_deferred",
    "check_output",
    "check_distinct",
    "inside_folder",
    "guarded",
    "test_hook",
    "BAD_INPUT",
    "EXIT_OK",
    "EXIT_BAD_INPUT",
    "EXIT_INTERNAL",
]

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT = 0, 1, 2

#: Exceptions that mean bad input (or an infeasible task, a missing package, an unreadable file).
BAD_INPUT = (ValueError, FileNotFoundError, OSError, ImportError, RuntimeError)

#: Errors that are never bad input even though they are RuntimeErrors.
_INTERNAL = (NotImplementedError, RecursionError)

PAUSE_ENV, PAUSE_SECONDS_ENV = "ELMAP_CVX_TEST_PAUSE", "ELMAP_CVX_TEST_PAUSE_SECONDS"
HOOK_POINTS = ("before-write", "staged", "commit", "after-write")


class Interrupted(KeyboardInterrupt):
    """SIGTERM (or SIGINT) received.

    Parameters
    ----------
    signum : int
        The signal's number.

    Attributes
    ----------
    signum : int
        As given: which signal.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def test_hook(point: str) -> None:
    """Pause at ``point`` when ``ELMAP_CVX_TEST_PAUSE`` names it (see the module docstring).

    Parameters
    ----------
    point : str
        ``"before-write"``, ``"staged"``, ``"commit"`` or ``"after-write"``.
    """
    wanted = os.environ.get(PAUSE_ENV)
    if not wanted or point not in wanted.split(","):
        return
    print(f"elmap-cvx-test-hook: {point}", file=sys.stderr, flush=True)
    deadline = time.monotonic() + float(os.environ.get(PAUSE_SECONDS_ENV, "60"))
    while time.monotonic() < deadline:
        if _DEFERRED:
            return  # received during a commit: it is acted on when the set is complete
        time.sleep(0.01)  # a handled signal interrupts the sleep and raises here


#: Signals received while :func:`signals_deferred` runs.
_DEFERRED: list = []


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """SIGINT and SIGTERM received during the block are recorded, and acted on when it ends (their
    previous handlers run then: KeyboardInterrupt, :class:`Interrupted`, or the default action).
    Python-level handlers, because a process-directed signal reaches any thread that does not block
    it (BLAS threads, ...), so blocking it in the main thread alone does not defer it. Outside the main
    thread the block runs as it is."""

    def record(signum, frame):
        _DEFERRED.append(signum)

    try:
        old = {s: signal.signal(s, record) for s in (signal.SIGINT, signal.SIGTERM)}
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        if _DEFERRED:
            signum = _DEFERRED[0]
            _DEFERRED.clear()
            signal.raise_signal(signum)


def check_output(path: str, suffixes: Sequence[str], option: str) -> Path:
    """Validate an output path before anything is computed: a known extension, an existing folder, not
    an existing folder itself.

    Parameters
    ----------
    path : str
        The output path.
    suffixes : sequence of str
        The accepted extensions (with the dot).
    option : str
        The option or key that gave it, for the message.

    Returns
    -------
    Path
        The path.

    Raises
    ------
    ValueError
        Naming ``option``: unknown extension, a folder, a missing or unwritable folder.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in suffixes:
        got = f"unknown extension {p.suffix!r}" if p.suffix else "no extension"
        raise ValueError(f"{option} {path}: {got}; the format comes from the extension: use {', '.join(suffixes)}")
    if p.is_dir():
        raise ValueError(f"{option} {path}: is a folder, not a file")
    folder = p.parent
    if not folder.exists():
        raise ValueError(f"{option} {path}: folder {folder} does not exist")
    if not folder.is_dir():
        raise ValueError(f"{option} {path}: {folder} is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {path}: folder {folder} is not writable")
    try:  # os.access says yes to root, on read-only mounts and in /proc: write a probe file to be sure
        import tempfile

        with tempfile.NamedTemporaryFile(dir=folder, prefix=".elmap-cvx-probe-"):
            pass
    except OSError as exc:
        raise ValueError(f"{option} {path}: folder {folder} is not writable ({exc.strerror or exc})") from None
    return p


def check_distinct(paths: Iterable[tuple]) -> None:
    """Refuse two outputs that are one file.

    Parameters
    ----------
    paths : iterable of tuple
        ``(option, path)`` pairs.

    Raises
    ------
    ValueError
        Naming both options, if two paths are one file.
    """
    seen: dict = {}
    for option, p in paths:
        if p is None:
            continue
        key = os.path.normcase(os.path.abspath(p))
        if key in seen:
            raise ValueError(f"{option} {p}: the same file as {seen[key]}; give each output its own file")
        seen[key] = option


def inside_folder(folder: Path, name: str, key: str) -> None:
    """Refuse an output ``folder / name`` whose existing part resolves outside ``folder`` (a symlinked
    subfolder or a symlink in place of the file leading elsewhere).

    Parameters
    ----------
    folder : Path
        The output folder.
    name : str
        The output's name inside it.
    key : str
        The task key that gave it, for the message.

    Raises
    ------
    ValueError
        Naming ``key``, if the output resolves outside ``folder``.
    """
    root = folder.resolve()
    target = folder / name
    probe = target
    while not os.path.lexists(probe) and probe != folder:
        probe = probe.parent
    real = probe.resolve()
    if probe != target and os.path.lexists(target):
        real = target.resolve()
    if real != root and root not in real.parents:
        raise ValueError(
            f"{key}: {name} leads out of the output folder {folder} (through the symlink to "
            f"{real}); outputs must stay inside it"
        )
    if os.path.islink(target):
        raise ValueError(f"{key}: {target} is a symlink; outputs replace files, not links: remove it")


def _on_sigterm(signum, frame) -> None:
    raise Interrupted(signum)


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


#: Every target an AtomicBatch of this process has replaced (what an interrupt message reports).
COMMITTED: list = []


def _written() -> list:
    return list(COMMITTED)


def guarded(
    command: Callable[[], int], *, debug: bool = False, stderr: Optional[TextIO] = None, prog: str = "elmap-cvx"
) -> int:
    """Run ``command()`` with the exit-code rules of the module docstring.

    Parameters
    ----------
    command : callable
        The command, returning its exit status.
    debug : bool
        Also print the traceback of an error.
    stderr : TextIO, optional
        Where the messages go (default ``sys.stderr``).
    prog : str
        The program name the messages start with.

    Returns
    -------
    int
        The exit status: the command's, 2 bad input, 1 internal error, 130 / 143 interrupted.
    """
    stderr = stderr or sys.stderr
    COMMITTED.clear()  # what this command writes
    previous = None
    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread: signals stay as they are
        pass
    try:
        # warnings as one line in the command's words (--debug: Python's, with the place)
        with warnings.catch_warnings():
            if not debug:
                warnings.showwarning = _warning_line(prog, stderr)
            return command()
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", signal.SIGINT)
        if debug:
            traceback.print_exc(file=stderr)
        done = _written()
        what = (
            "nothing written" if not done else f"the outputs were already written ({', '.join(str(p) for p in done)})"
        )
        print(f"{prog}: interrupted by {signal.Signals(signum).name}; {what}", file=stderr)
        return 128 + int(signum)
    except _INTERNAL as exc:
        if debug:
            traceback.print_exc(file=stderr)
        return _internal(exc, stderr, prog)
    except BAD_INPUT as exc:
        if debug:  # the traceback as well, the exit status the same (scripts branch on it)
            traceback.print_exc(file=stderr)
        print(f"{prog}: error: {_one_line(exc)}", file=stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # noqa: BLE001 - the last line of defence: one line, exit 1
        if debug:
            traceback.print_exc(file=stderr)
        return _internal(exc, stderr, prog)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _warning_line(prog: str, stderr: TextIO) -> Callable[..., None]:
    """A ``warnings.showwarning`` that prints ``<prog>: warning: <message>`` on one line, without Python's file,
    line number, category and source line (a user of the command line cannot act on those)."""

    def show(
        message: Warning | str,
        category: type[Warning],
        filename: str,
        lineno: int,
        file: Optional[TextIO] = None,
        line: Optional[str] = None,
    ) -> None:
        print(f"{prog}: warning: {' '.join(str(message).split())}", file=stderr)

    return show


def _internal(exc: BaseException, stderr: TextIO, prog: str) -> int:
    print(
        f"{prog}: internal error: {type(exc).__name__}: {_one_line(exc)} (a bug: rerun with --debug for the "
        f"traceback and report it with the command line)",
        file=stderr,
    )
    return EXIT_INTERNAL
