"""What a compiled library writes to the process's stderr (file descriptor 2), caught while it runs.

Pinocchio's URDF parser (urdfdom) prints its own lines (``Error:   Error=XML_ERROR_PARSING_TEXT ...
at line 103 in .../urdf_parser/src/model.cpp``) before it raises; the command line promises one error
line. :func:`native_stderr` catches them, so the caller can put them into its message; on success they
are written back unchanged.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from typing import Iterator


@contextlib.contextmanager
def native_stderr() -> Iterator[list[str]]:
    """Capture file descriptor 2 during the block.

    Yields
    ------
    list of str
        Empty during the block; afterwards, when the block raised, the captured text (one entry) for the
        caller's message. When the block returns normally the text is written back to stderr as it was.
    """
    caught: list[str] = []
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no descriptor 2 (a daemon): nothing to catch
        yield caught
        return
    ok = False
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield caught
            ok = True
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            data = tmp.read()
            if ok and data:
                os.write(2, data)
            elif data:
                caught.append(data.decode(errors="replace"))
