"""Saving figures a reader can publish: vector PDF and PNG (>= 200 dpi), provenance in the metadata.

    from elmap_cvx.paper.figures import save_figure
    paths = save_figure(fig, out / "n_sweep", formats=("pdf", "png"), command=cmd, title="Fig. 7")

The provenance (command, git commit, library versions, :mod:`.provenance`) goes into the files'
metadata, not into the figure's title. PDF creation dates are dropped so that re-running unchanged
code does not change the file's metadata.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, Sequence

from .provenance import figure_metadata

__all__ = ["FORMATS", "DEFAULT_FORMATS", "MIN_DPI", "save_figure", "check_formats", "style"]

FORMATS = ("pdf", "png", "svg")
DEFAULT_FORMATS = ("pdf", "png")
#: raster resolution [dots per inch]
MIN_DPI = 200


def check_formats(formats: str | Iterable[str]) -> tuple[str, ...]:
    """Formats from "pdf,png" or a sequence; ValueError for an unknown one."""
    items = formats.split(",") if isinstance(formats, str) else list(formats)
    out = tuple(f.strip().lower().lstrip(".") for f in items if f.strip())
    bad = [f for f in out if f not in FORMATS]
    if bad or not out:
        raise ValueError(f"formats must be a non-empty subset of {FORMATS}, got {formats!r}")
    return out


def style() -> None:
    """Readable defaults: 9 pt text, 8 pt ticks, light grid, no top/right spines."""
    import matplotlib

    matplotlib.rcParams.update(
        {
            "font.size": 9,
            "axes.titlesize": 9,
            "axes.labelsize": 9,
            "legend.fontsize": 8,
            "xtick.labelsize": 8,
            "ytick.labelsize": 8,
            "axes.grid": True,
            "grid.alpha": 0.3,
            "axes.spines.top": False,
            "axes.spines.right": False,
            "pdf.fonttype": 42,
            "svg.hashsalt": "elmap_cvx",
        }
    )


def save_figure(
    fig,
    stem: str | Path,
    formats: Sequence[str] | str = DEFAULT_FORMATS,
    dpi: int = MIN_DPI,
    command: str = "",
    title: str = "",
) -> list[Path]:
    """Write ``fig`` to ``stem``.pdf / .png / .svg (as asked) with provenance metadata; returns the paths."""
    stem = Path(stem)
    if stem.suffix.lower().lstrip(".") in FORMATS:
        stem = stem.with_suffix("")
    meta = figure_metadata(command, title)
    paths = []
    for fmt in check_formats(formats):
        path = stem.with_suffix("." + fmt)
        if fmt == "pdf":
            md = {
                "Title": meta["Title"],
                "Subject": meta["Subject"],
                "Creator": meta["Creator"],
                "CreationDate": None,
                "Producer": None,
            }
        elif fmt == "png":
            md = {"Title": meta["Title"], "Description": meta["Subject"], "Software": meta["Creator"]}
        else:
            md = {"Title": meta["Title"], "Description": meta["Subject"], "Date": None}
        fig.savefig(path, format=fmt, dpi=max(int(dpi), MIN_DPI), metadata=md, bbox_inches="tight")
        paths.append(path)
    return paths
