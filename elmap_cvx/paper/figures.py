"""Saving figures a reader can publish: vector PDF and PNG (>= 200 dpi), provenance in the metadata.

    from elmap_cvx.paper.figures import save_figure
    paths = save_figure(fig, out / "n_sweep", formats=("pdf", "png"), command=cmd, title="Fig. 7")

The provenance (command, git commit, library versions, :mod:`.provenance`) goes into the files'
metadata, not into the figure's title. PDF creation dates are dropped, and a file whose picture is
unchanged is left as it is (its metadata then names the run that last changed the picture): re-running
unchanged code, e.g. ``make demo`` after a commit, does not rewrite a committed figure just because the
git hash in its metadata moved.
"""

from __future__ import annotations

import io
import re
import struct
from pathlib import Path
from typing import Iterable, Sequence

from .provenance import figure_metadata

__all__ = ["FORMATS", "DEFAULT_FORMATS", "MIN_DPI", "save_figure", "same_picture", "check_formats", "style"]

FORMATS = ("pdf", "png", "svg")
DEFAULT_FORMATS = ("pdf", "png")
#: raster resolution [dots per inch]
MIN_DPI = 200


def check_formats(formats: str | Iterable[str]) -> tuple[str, ...]:
    """Formats from "pdf,png" or a sequence.

    Parameters
    ----------
    formats : str or iterable of str
        Comma-separated text or a sequence of names.

    Returns
    -------
    tuple of str
        The formats.

    Raises
    ------
    ValueError
        If one is not in :data:`FORMATS`, or none is given.
    """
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
    """Write ``fig`` to ``stem``.pdf / .png / .svg (as asked) with provenance metadata.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    stem : str or Path
        Path without extension (a known extension is dropped).
    formats : sequence of str or str
        ``"pdf"``, ``"png"``, ``"svg"``.
    dpi : int
        Resolution of raster formats (at least :data:`MIN_DPI`).
    command : str
        The command that made the figure, for the metadata.
    title : str
        Title metadata.

    Returns
    -------
    list of Path
        The files written.
    """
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
        buffer = io.BytesIO()
        fig.savefig(buffer, format=fmt, dpi=max(int(dpi), MIN_DPI), metadata=md, bbox_inches="tight")
        data = buffer.getvalue()
        if not (path.is_file() and same_picture(path.read_bytes(), data, fmt)):
            path.write_bytes(data)
        paths.append(path)
    return paths


#: PNG chunks that hold metadata, not the picture
_PNG_METADATA = {b"tEXt", b"zTXt", b"iTXt", b"tIME"}


def _picture(data: bytes, fmt: str) -> bytes | None:
    """The bytes of a saved figure without its metadata (PNG text chunks, the PDF Info dictionary, the
    SVG metadata element); None when the file does not have the layout :func:`save_figure` writes."""
    if fmt == "png":
        if not data.startswith(b"\x89PNG\r\n\x1a\n"):
            return None
        out, pos = [], 8
        while pos + 8 <= len(data):
            (length,) = struct.unpack(">I", data[pos : pos + 4])
            kind = data[pos + 4 : pos + 8]
            if kind not in _PNG_METADATA:
                out.append(data[pos : pos + 12 + length])
            pos += 12 + length
        return b"".join(out) if pos == len(data) else None
    if fmt == "pdf":
        body = data.rsplit(b"\nxref\n", 1)[0]
        stripped, n = re.subn(rb"\n\d+ 0 obj\n<< /Creator \(.*?\nendobj", b"", body, count=1, flags=re.S)
        return stripped if n == 1 else None
    stripped, n = re.subn(rb"<metadata>.*?</metadata>", b"", data, count=1, flags=re.S)
    return stripped if n == 1 else None


def same_picture(old: bytes, new: bytes, fmt: str) -> bool:
    """Whether two saved figures of format ``fmt`` ("pdf", "png", "svg") differ in their metadata only.

    Parameters
    ----------
    old, new : bytes
        The two files' contents.
    fmt : str
        Their format.

    Returns
    -------
    bool
        True when both have :func:`save_figure`'s layout and equal bytes apart from the metadata
        (PNG text and time chunks, the PDF Info dictionary, the SVG ``<metadata>`` element).
    """
    a, b = _picture(old, fmt), _picture(new, fmt)
    return a is not None and a == b
