"""Measured times kept apart from the tables: ``paper_figures/timings/<experiment>.json``.

Tables that hold only results do not change when a re-run only measures different times; the times
of each run go to their own JSON file (seconds, with the machine's load and core count), which
:func:`markdown` turns into a short section.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

__all__ = ["write", "read", "markdown"]


def _path(out: str | Path, experiment: str) -> Path:
    return Path(out) / "timings" / f"{experiment}.json"


def write(
    out: str | Path, experiment: str, seconds: dict[str, float], command: str = "", notes: dict | None = None
) -> Path:
    """Write {name: seconds} of one run (plus the command, cores and load average) as JSON.

    Parameters
    ----------
    out : str or Path
        The output folder (the file is ``out/timings/<experiment>.json``).
    experiment : str
        The experiment's name.
    seconds : dict
        Name -> wall time [s].
    command : str
        The command run.
    notes : dict, optional
        Other keys to record.

    Returns
    -------
    Path
        The file written.
    """
    path = _path(out, experiment)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:  # pragma: no cover - not on every platform
        load = []
    from .provenance import provenance

    record = {
        "command": command,
        "cores": os.cpu_count(),
        "load_average": load,
        "seconds": {k: round(float(v), 6) for k, v in seconds.items()},
        **(notes or {}),
        "provenance": provenance(),
    }
    path.write_text(json.dumps(record, indent=1) + "\n")
    return path


def read(out: str | Path, experiment: str) -> dict:
    """The record :func:`write` wrote, or {} if there is none.

    Parameters
    ----------
    out : str or Path
        The output folder.
    experiment : str
        The experiment's name.
    """
    path = _path(out, experiment)
    return json.loads(path.read_text()) if path.exists() else {}


def markdown(out: str | Path, experiment: str) -> str:
    """One line: the timings of the last run, from the JSON file.

    Parameters
    ----------
    out : str or Path
        The output folder.
    experiment : str
        The experiment's name.
    """
    rec = read(out, experiment)
    if not rec:
        return ""
    items = ", ".join(f"{k} {v:.3g} s" for k, v in rec["seconds"].items())
    return f"Times of the last run ({rec['cores']} cores, load {rec['load_average']}): {items}."
