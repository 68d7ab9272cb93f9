"""What a compiled library writes to the process's stderr (file descriptor 2), caught while it runs.

Pinocchio's URDF parser (urdfdom) prints its own lines (``Error:   Error=XML_ERROR_PARSING_TEXT ...
at line 103 in .../urdf_parser/src/model.cpp``) before it raises; the command line promises one error
line. :func:`native_stderr` catches them, so the caller can put them into its message; on every other
exit they are written back unchanged.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from typing import IO, Iterator

#: the exceptions :class:`~elmap_cvx.robot.model.RobotModel` turns into its "not a valid URDF" message
URDF_ERRORS: tuple[type[BaseException], ...] = (RuntimeError, ValueError)


def _flush_python_stderr() -> None:
    """Flush ``sys.stderr`` so its pending text lands on the right side of a redirection.

    ``sys.stderr`` is None when the process started without descriptor 2 (``2>&-``, pythonw, some
    daemons), and a replaced or closed stream may refuse; neither is a reason to fail.
    """
    stream = sys.stderr
    if stream is None:
        return
    try:
        stream.flush()
    except (AttributeError, OSError, ValueError):
        pass


def _write_all(fd: int, data: bytes) -> None:
    """Write every byte (``os.write`` may write part); a stderr that is gone drops the rest."""
    view = memoryview(data)
    try:
        while view:
            view = view[os.write(fd, view) :]
    except OSError:  # a closed pipe or terminal: nowhere left to write to, and no reason to fail
        pass


def _redirect() -> tuple[IO[bytes], int] | None:
    """Point descriptor 2 at a new temporary file; return (file, saved descriptor 2), or None when not possible.

    Every failure path closes what it opened: the temporary file is made before descriptor 2 is duplicated,
    so a failing temporary file cannot leak the duplicate.
    """
    try:
        os.fstat(2)  # without descriptor 2 the temporary file itself would become descriptor 2
    except OSError:
        return None
    try:
        tmp = tempfile.TemporaryFile()
    except OSError:  # no writable temporary directory: run without catching
        return None
    try:
        saved = os.dup(2)
    except OSError:
        tmp.close()
        return None
    try:
        os.dup2(tmp.fileno(), 2)
    except OSError:
        os.close(saved)
        tmp.close()
        return None
    return tmp, saved


@contextlib.contextmanager
def native_stderr(hand_over: tuple[type[BaseException], ...] = URDF_ERRORS) -> Iterator[list[str]]:
    """Capture file descriptor 2 during the block.

    Descriptor 2 belongs to the whole process: during the block, whatever any thread writes to stderr
    (a log line, a warning) is captured with the library's output, and goes where that output goes.

    Parameters
    ----------
    hand_over : tuple of exception types
        The exceptions whose message the caller builds from the captured text (``except hand_over``
        around the block). Default: :data:`URDF_ERRORS`, as :class:`~elmap_cvx.robot.model.RobotModel`
        does.

    Yields
    ------
    list of str
        Empty during the block. When the block raised one of ``hand_over``, afterwards the captured text
        (one entry, none when nothing was written) for the caller's message, and nothing is written back.
        On every other exit (a normal return, any other exception, KeyboardInterrupt) the captured bytes
        are written back to descriptor 2 as they were, and the list stays empty. Without a descriptor 2 or
        a temporary file nothing is captured.
    """
    caught: list[str] = []
    _flush_python_stderr()
    redirect = _redirect()
    if redirect is None:
        yield caught
        return
    tmp, saved = redirect
    handed = False
    with tmp:
        try:
            yield caught
        except hand_over:
            handed = True
            raise
        finally:
            _flush_python_stderr()  # Python-level text of the block goes with the block's output
            try:
                os.dup2(saved, 2)
            finally:
                os.close(saved)
            tmp.seek(0)
            data = tmp.read()
            if handed:
                if data:
                    caught.append(data.decode(errors="replace"))
            elif data:
                _write_all(2, data)
