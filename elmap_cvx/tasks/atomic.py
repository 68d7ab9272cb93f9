"""Atomic file writes: a file is either its old content or its complete new content, never half of it.

Each write goes to a temporary file in the *same folder* as the target (so the final step is a rename
on one file system), is flushed and fsync-ed, and then moved over the target with :func:`os.replace`,
which is atomic on POSIX and Windows. If anything fails before that, the temporary file is removed and
the target is untouched. The temporary name keeps the target's extension
(``.fit.png.<random>.tmp.png``), so writers that choose a format from the extension (matplotlib's
``savefig``, ``JointTrajectory.save``) work on it unchanged.

    from elmap_cvx.tasks.atomic import atomic_path, atomic_write, AtomicBatch

    atomic_write("nodes.csv", text)                  # str or bytes
    with atomic_path("fit.png") as tmp:              # any writer that takes a path
        fig.savefig(tmp)
    with AtomicBatch() as batch:                     # several files: all replaced, or none
        np.savetxt(batch.path("nodes.csv"), nodes)
        fig.savefig(batch.path("fit.png"))

A new file gets the permissions an ordinary ``open(path, "w")`` would give it (0o666 less the umask);
an existing file keeps its mode.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from pathlib import Path
from typing import IO, Iterator, Union

from .outputs import COMMITTED as _COMMITTED
from .outputs import signals_deferred, test_hook

__all__ = ["atomic_write", "atomic_path", "atomic_open", "AtomicBatch", "committed_paths"]


def committed_paths() -> list:
    """The targets the batches of this process have replaced so far."""
    return list(_COMMITTED)


PathLike = Union[str, "os.PathLike[str]"]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _temp_for(target: Path) -> Path:
    """A new, empty temporary file next to ``target`` with the same extension."""
    folder = target.parent
    if not folder.is_dir():
        raise FileNotFoundError(f"cannot write {target}: folder {folder} does not exist")
    fd, name = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=".tmp" + target.suffix)
    os.close(fd)
    return Path(name)


def _finish(tmp: Path, target: Path) -> None:
    """fsync ``tmp``, give it the target's mode, and move it over ``target``."""
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        mode = 0o666 & ~_umask()
    os.chmod(tmp, mode)
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, target)
    _fsync_folder(target.parent)


def _fsync_folder(folder: Path) -> None:
    """Make the rename durable where the platform allows it (POSIX); a no-op elsewhere."""
    if os.name != "posix":
        return
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _discard(tmp: Path) -> None:
    with contextlib.suppress(FileNotFoundError):
        os.unlink(tmp)


@contextlib.contextmanager
def atomic_path(path: PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on a normal exit it replaces ``path`` atomically.

    On an exception the temporary file is deleted, ``path`` keeps its old content (or stays absent),
    and the exception propagates. The writer may replace or re-create the temporary file.

    Parameters
    ----------
    path : str or os.PathLike
        The file to replace.

    Yields
    ------
    Path
        The temporary path to write.
    """
    target = Path(path)
    tmp = _temp_for(target)
    try:
        yield tmp
        if not tmp.exists():
            raise FileNotFoundError(f"the writer for {target} did not write its temporary file {tmp}")
        _finish(tmp, target)
    except BaseException:
        _discard(tmp)
        raise


@contextlib.contextmanager
def atomic_open(path: PathLike, mode: str = "w", **kwargs) -> Iterator[IO]:
    """``open`` for writing through :func:`atomic_path`: the target changes only when the ``with`` block
    ends without an exception.

    Parameters
    ----------
    path : str or os.PathLike
        The target file.
    mode : {'w', 'wt', 'wb'}
        Text or binary writing (any other mode is a ValueError).
    **kwargs
        Passed to ``open`` (encoding, newline, ...).

    Yields
    ------
    file object
        Open on the temporary file.
    """
    if mode not in ("w", "wb", "wt"):
        raise ValueError(f"atomic_open: mode must be 'w', 'wt' or 'wb', got {mode!r}")
    with atomic_path(path) as tmp:
        with open(tmp, mode, **kwargs) as fh:
            yield fh


def atomic_write(path: PathLike, data: Union[str, bytes], encoding: str = "utf-8") -> Path:
    """Write ``data`` to ``path`` atomically (a temporary file in the same folder, then ``os.replace``).

    Parameters
    ----------
    path : str or os.PathLike
        The target file.
    data : str or bytes
        The content; a str is encoded with ``encoding``.
    encoding : str
        Text encoding for a str.

    Returns
    -------
    pathlib.Path
        The path written.
    """
    target = Path(path)
    if isinstance(data, str):
        data = data.encode(encoding)
    elif not isinstance(data, (bytes, bytearray, memoryview)):
        raise TypeError(f"atomic_write: data must be str or bytes, got {type(data).__name__}")
    with atomic_open(target, "wb") as fh:
        fh.write(data)
    return target


class AtomicBatch:
    """Several files written together: each ``batch.path(target)`` is a temporary file; when the
    ``with`` block ends normally every target is replaced (in the order they were asked for), and on an
    exception every temporary file is deleted and no target changes.

    SIGINT and SIGTERM are deferred while the targets are replaced, so an interrupt leaves the complete
    previous set or the complete new set. A crash (power, SIGKILL) between two renames can still leave
    some new and some old files, but each file on its own is always complete."""

    def __init__(self) -> None:
        self._pending: list[tuple[Path, Path]] = []
        self.committed: list[Path] = []

    def path(self, target: PathLike) -> Path:
        """A temporary path (same folder) to write ``target`` to; it replaces ``target`` on commit.

        Parameters
        ----------
        target : str or os.PathLike
            The file to replace.
        """
        target = Path(target)
        if any(t == target for t, _ in self._pending):
            raise ValueError(f"AtomicBatch: {target} is already part of this batch")
        tmp = _temp_for(target)
        self._pending.append((target, tmp))
        return tmp

    def write(self, target: PathLike, data: Union[str, bytes], encoding: str = "utf-8") -> Path:
        """Queue ``data`` for ``target``.

        Parameters
        ----------
        target : str or os.PathLike
            The file it replaces on commit.
        data : str or bytes
            The contents.
        encoding : str
            Encoding of a str.

        Returns
        -------
        Path
            The temporary file written.
        """
        tmp = self.path(target)
        tmp.write_bytes(data.encode(encoding) if isinstance(data, str) else bytes(data))
        return tmp

    def discard(self) -> None:
        """Remove every temporary file of the batch; the targets stay as they were."""
        for _, tmp in self._pending:
            _discard(tmp)
        self._pending.clear()

    def commit(self) -> list[Path]:
        """Replace every target by its temporary file (``os.replace``); returns the targets."""
        try:
            for target, tmp in self._pending:
                if not tmp.exists():
                    raise FileNotFoundError(f"the writer for {target} did not write its temporary file {tmp}")
            test_hook("staged")
            with signals_deferred():
                while self._pending:
                    target, tmp = self._pending[0]
                    _finish(tmp, target)
                    self._pending.pop(0)
                    self.committed.append(target)
                    _COMMITTED.append(target)
                    if len(self.committed) == 1:
                        test_hook("commit")
        finally:
            self.discard()
        test_hook("after-write")
        return list(self.committed)

    def __enter__(self) -> "AtomicBatch":
        test_hook("before-write")
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()
