"""The ``elmap-cvx`` command line: ``fit`` one input, ``execute`` a UR5e recording as a joint trajectory,
``run`` / ``check`` a task file, ``demo`` the LASA figure of ``make demo``.

Exit codes (every subcommand): 0 success; 2 bad input or an infeasible task, with one
``elmap-cvx: error: ...`` line; 1 an internal error, one line with a hint to report it; 130 / 143
interrupted by SIGINT / SIGTERM, one line saying what was written. ``--debug`` shows the traceback
instead. Every output path and format is checked before anything is computed; missing folders of an
output are made once the results are computed (``fit`` and ``execute`` for ``--out`` / ``--plot``, as
``run`` makes a task's outputs.dir and ``demo`` its ``--out`` folder: one rule for every subcommand). The
outputs of a command are written as one set (:class:`~elmap_cvx.tasks.atomic.AtomicBatch`): on an error or an
interrupt the previous files stay as they were and no temporary file is left.
"""

from __future__ import annotations

import argparse
import io
import os
import re
import signal
import sys
from typing import Sequence, TextIO, cast

from ..tasks.outputs import guarded
from .execute_command import _cmd_demo, _cmd_execute
from .fit_command import KEEP_OUT_KINDS, _cmd_fit, default_stiffness, length_ratio
from .parser import FIGURE_FORMATS, NODE_FORMATS, ZIGZAG_FACTOR, _parser

__all__ = [
    "main",
    "console_main",
    "default_stiffness",
    "length_ratio",
    "ZIGZAG_FACTOR",
    "NODE_FORMATS",
    "FIGURE_FORMATS",
    "KEEP_OUT_KINDS",
]


def _dispatch(args: argparse.Namespace) -> int:
    if args.command in ("run", "check"):
        from ..tasks import commands

        debug = bool(getattr(args, "debug", False))
        if args.command == "run":
            return commands.cli_run(args.task, args.out, debug=debug)
        return commands.cli_check(args.task, debug=debug)
    return {"fit": _cmd_fit, "execute": _cmd_execute, "demo": _cmd_demo}[args.command](args)


def main(argv: Sequence[str] | None = None) -> int:
    """The ``elmap-cvx`` command.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: 0 ok, 2 bad input or infeasible, 1 internal error, 130 / 143 interrupted.
    """
    try:
        args = _parser().parse_args(_join_negative_vias(sys.argv[1:] if argv is None else list(argv)))
    except SystemExit as exc:  # argparse: usage error (2) or --help (0), already printed
        return exc.code if isinstance(exc.code, int) else 2
    return guarded(lambda: _dispatch(args), debug=args.debug, stderr=cast(TextIO, _AfterProgressBars()))


class _AfterProgressBars(io.TextIOBase):
    """stderr for the one-line messages of :func:`~elmap_cvx.tasks.outputs.guarded`: a tqdm progress bar
    still open (an interrupt or an error in its loop) is closed first, which ends its line, so the message
    starts on a line of its own instead of after the bar."""

    def write(self, text: str) -> int:
        """Close the open progress bars, then write ``text`` to the current ``sys.stderr``."""
        from tqdm import tqdm

        for bar in list(getattr(tqdm, "_instances", ())):
            if not getattr(bar, "disable", True):
                bar.close()
        return sys.stderr.write(text)

    def flush(self) -> None:
        """Flush the current ``sys.stderr``."""
        sys.stderr.flush()


def _join_negative_vias(argv: list[str]) -> list[str]:
    """``--via -1:X,Y`` as ``--via=-1:X,Y``: argparse reads a value starting with "-" as an option."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        if argv[i] == "--via" and i + 1 < len(argv) and re.match(r"-\d+:", argv[i + 1]):
            out.append(f"--via={argv[i + 1]}")
            i += 2
            continue
        out.append(argv[i])
        i += 1
    return out


def console_main() -> None:
    """The ``elmap-cvx`` command: :func:`main`, then exit with its status. After SIGINT or SIGTERM the
    process ends without interpreter finalisation (``os._exit``, stdout and stderr flushed first): a
    worker thread of Numba, BLAS or tqdm still running at shutdown made Python abort ("PyThreadState_Get:
    the function must be called with the GIL held") about once in 30 interrupts. Nothing is lost: outputs
    are written whole or not at all (:mod:`elmap_cvx.tasks.atomic`).

    Raises
    ------
    SystemExit
        Always, with :func:`main`'s exit status (0 ok, 2 bad input or infeasible, 1 internal error,
        130 / 143 interrupted).
    """
    code = main()
    if code in (128 + int(signal.SIGINT), 128 + int(signal.SIGTERM)):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)
