"""What made a generated file: package version, git commit and the versions of the numerical stack.

Every experiment writes :func:`markdown` at the end of its report and :func:`figure_metadata` into its
figures (:mod:`elmap_cvx.paper.figures`), so a table or a figure can be traced to the code and the
libraries that produced it. Measured times are kept out of the tables (see :mod:`.timings`).
"""

from __future__ import annotations

import functools
import platform
import subprocess
from importlib import metadata
from pathlib import Path

__all__ = ["PACKAGES", "versions", "git_commit", "provenance", "markdown", "figure_metadata"]

ROOT = Path(__file__).resolve().parents[2]

#: distributions whose versions are recorded (absent ones are reported as "not installed")
PACKAGES = (
    "numpy",
    "scipy",
    "cvxpy",
    "osqp",
    "piqp",
    "clarabel",
    "qpsolvers",
    "scs",
    "daqp",
    "proxsuite",
    "highspy",
    "quadprog",
    "toppra",
    "pin",
    "numba",
    "movement_primitives",
    "gmr",
    "matplotlib",
)


@functools.lru_cache(maxsize=1)
def versions() -> dict[str, str]:
    """{distribution: version} for :data:`PACKAGES`, plus python and elmap_cvx."""
    from .. import __version__

    out = {"python": platform.python_version(), "elmap_cvx": __version__}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """Commit hash of the working tree (with "+dirty" when tracked package files differ), or "unknown"."""
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True, timeout=10
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", "elmap_cvx", "experiments"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + ("+dirty" if dirty.strip() else "")


def provenance(command: str = "") -> dict[str, str]:
    """{command, git commit, versions...} for a generated file.

    Parameters
    ----------
    command : str
        The command that generated it (left out if empty).
    """
    out = {"command": command} if command else {}
    out["git commit"] = git_commit()
    out.update(versions())
    return out


def markdown(command: str = "") -> str:
    """A short Markdown paragraph: the command, the commit and the versions (one line).

    Parameters
    ----------
    command : str
        The command that generated the file.
    """
    p = provenance()
    libs = ", ".join(f"{k} {v}" for k, v in p.items() if k != "git commit" and v != "not installed")
    lines = [
        "",
        "<sub>Provenance: "
        + (f"`{command}`, " if command else "")
        + f"git {p['git commit'][:12]}"
        + ("+dirty" if p["git commit"].endswith("+dirty") else "")
        + f"; {libs}.</sub>",
        "",
    ]
    return "\n".join(lines)


def figure_metadata(command: str = "", title: str = "") -> dict[str, str]:
    """Metadata keys for matplotlib's savefig (PDF Info / PNG text chunks) carrying the provenance.

    Parameters
    ----------
    command : str
        The command that made the figure.
    title : str
        The figure's title.

    Returns
    -------
    dict
        ``Title``, ``Subject`` (provenance) and ``Creator``.
    """
    p = provenance(command)
    text = "; ".join(f"{k}: {v}" for k, v in p.items())
    return {"Title": title, "Subject": text, "Creator": f"elmap_cvx {p['elmap_cvx']}"}
