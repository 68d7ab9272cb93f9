"""What the subcommands share: picking demonstrations, reading numbers from option values, checking
and writing output files."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from ..tasks.outputs import check_distinct, check_output
from .parser import FIGURE_FORMATS


def _select(demos: list, which: str | None) -> list:
    if which is None:
        return demos
    try:
        idx = [int(k) for k in which.split(",")]
    except ValueError:
        raise ValueError(f"--demos must be comma-separated integers, got {which!r}") from None
    bad = [k for k in idx if not 0 <= k < len(demos)]
    if bad:
        raise ValueError(
            f"--demos: index {bad[0]} out of range, the input has {len(demos)} demonstrations "
            f"(valid: 0..{len(demos) - 1})"
        )
    twice = sorted({k for k in idx if idx.count(k) > 1})
    if twice:  # a repeated demonstration would double its weight and change the stiffness defaults
        raise ValueError(f"--demos: index {twice[0]} is listed twice")
    return [demos[k] for k in idx]


def _write_nodes(tmp: Path, nodes: np.ndarray) -> None:
    """Nodes in the format of the extension (.csv, .npy or .npz) of ``tmp`` (a batch's temporary file)."""
    suffix = tmp.suffix.lower()
    if suffix in (".npy", ".npz"):  # through a file handle: given a path, numpy appends ".npy" / ".npz" to "N.NPY"
        with open(tmp, "wb") as fh:
            if suffix == ".npy":
                np.save(fh, nodes)
            else:
                np.savez(fh, nodes=nodes)
    else:
        header = ",".join("xyz"[k] if nodes.shape[1] <= 3 else f"x{k}" for k in range(nodes.shape[1]))
        np.savetxt(tmp, nodes, delimiter=",", header=header, comments="", fmt="%.17g")


def _check_output(path: str, suffixes: Sequence[str], option: str) -> None:
    """One output file: :func:`~elmap_cvx.tasks.outputs.check_output` where its folder exists; a missing
    folder is made before writing (:func:`_make_folders`, as ``run`` and ``demo`` make theirs), so then the
    extension is checked and the nearest existing folder above it must be a writable folder."""
    p = Path(path)
    if p.parent.exists():
        check_output(path, suffixes, option)
        return
    if p.suffix.lower() not in suffixes:
        got = f"unknown extension {p.suffix!r}" if p.suffix else "no extension"
        raise ValueError(f"{option} {path}: {got}; the format comes from the extension: use {', '.join(suffixes)}")
    above = next(a for a in p.parent.parents if a.exists())  # "." or "/" at the latest
    if not above.is_dir():
        raise ValueError(f"{option} {path}: {above} is not a folder")
    if not os.access(above, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {path}: cannot make the folder {p.parent}: {above} is not writable")


def _check_outputs(args: argparse.Namespace, out_formats: Sequence[str]) -> None:
    """Every output path and format, before anything is loaded or computed."""
    if args.out is not None:
        _check_output(args.out, out_formats, "--out")
    if args.plot is not None:
        _check_output(args.plot, FIGURE_FORMATS, "--plot")
    check_distinct([("--out", args.out), ("--plot", args.plot)])


def _make_folders(args: argparse.Namespace) -> None:
    """The missing folders of ``--out`` and ``--plot``, made once the results are computed, just before
    they are written."""
    for path in (args.out, args.plot):
        if path:
            Path(path).parent.mkdir(parents=True, exist_ok=True)


def _parse_point(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.replace(";", ",").split(",")]
    except ValueError:
        raise ValueError(f"--via must be x,y,z in metres, got {text!r}") from None
    if len(values) != 3:
        raise ValueError(f"--via must have 3 coordinates x,y,z, got {text!r}")
    return values


def _floats(text: str, n: int, what: str) -> list[float]:
    try:
        values = [float(v) for v in text.replace(";", ",").split(",")]
    except ValueError:
        raise ValueError(f"{what} must be {n} comma-separated numbers, got {text!r}") from None
    if len(values) != n:
        raise ValueError(f"{what} must have {n} numbers, got {len(values)} in {text!r}")
    return values
