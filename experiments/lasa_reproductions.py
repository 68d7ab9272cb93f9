"""The paper's Fig. 6 on all 26 LASA shapes, with the authors' via-points soft (as published) and hard.

    python experiments/lasa_reproductions.py [--shapes Angle,CShape] [--jobs 2] [--scheduler tcp://host:8786]
        [--out paper_figures] [--format pdf,png] [--per-page 7]

Five columns per shape. The first three are ``elmap_cvx.paper.lasa_figure.fit_shape`` (the figure of
``elmap-cvx demo``): one demonstration, all seven (lambda = 0.1, mu = 0.01 as stated), and seven with
the authors' constraints (``authors_constraints``: G[0] x 1.3 on node 0, G[M/2] x 1.3 on node 50, G[M-1]
on node 99, i.e. the first two moved 30 % outward) as soft via-points at the authors' lambda = mu =
1e-5. The fourth column puts the same three points as hard constraints (``solver="kkt"``, exact pins in
every M-step) at the same lambda = mu = 1e-5, the fifth at the stated lambda = 0.1, mu = 0.01. N = 100,
curvature weights, distance initialisation. Writes ``lasa_reproductions_<page>.{pdf,png}`` (``--per-page``
shapes a page), ``lasa_reproductions.md`` (per shape: EM iterations, via-point residuals, Fréchet
distance to the first demonstration, how far the map leaves the data) and ``timings/lasa_reproductions.json``.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
from scipy.spatial import cKDTree

from elmap_cvx import datasets, metrics
from elmap_cvx.core.em import Reproduction, fit
from elmap_cvx.paper import provenance, timings
from elmap_cvx.paper.figures import DEFAULT_FORMATS, check_formats, save_figure, style
from elmap_cvx.paper.lasa_figure import (AUTHORS_SCALE, COLUMNS, PAPER_SETTINGS, SOFT_CONSTRAINT_SETTINGS,
                                         authors_constraints, fit_shape)
from elmap_cvx.paper.parallel import parallel_map
from elmap_cvx.plotting import _pyplot, draw_reproduction

HARD_SOLVER = "kkt"
ALL_COLUMNS = COLUMNS + ("7 demos + hard via-points\n(kkt, λ = μ = 1e-5)",
                         "7 demos + hard via-points\n(kkt, λ = 0.1, μ = 0.01)")
#: a node "leaves the data" when it is farther than this from every demonstrated sample [mm]
OFF_DATA_MM = 1.0


@dataclass
class ShapeColumns:
    """The five fits of one shape. ``fits``: (1 demo, 7 demos, 7 + soft, 7 + hard at 1e-5, 7 + hard at 0.1/0.01);
    ``frechet``: discrete Fréchet distance of each fit to the first demonstration [mm]; ``off_data``: per fit,
    the fraction of nodes farther than OFF_DATA_MM from every demonstrated sample; ``path_ratio``: per fit, its
    path length over the mean demonstration's; ``demo_share``: the demonstrations' share of the total weight b
    in the soft fit (the inserted points carry the rest)."""

    shape: str
    demos: list
    soft_constraints: list
    hard_constraints: list
    fits: tuple
    frechet: tuple
    off_data: tuple
    path_ratio: tuple
    demo_share: float
    seconds: float

    @property
    def iterations(self) -> tuple:
        return tuple(f.iterations for f in self.fits)

    @property
    def soft_residual(self) -> float:
        return self.fits[2].max_constraint_error

    @property
    def hard_residual(self) -> float:
        return max(max(f.max_constraint_error, f.max_constraint_violation) for f in self.fits[3:])

    @property
    def shift(self) -> float:
        """How far the authors' scaling moved the first constraint point off the first demo's start [mm]."""
        return float(np.linalg.norm(self.soft_constraints[0].position - self.demos[0].positions[0]))


def fit_hard(demos, **settings) -> tuple[list, Reproduction]:
    """All demonstrations with the authors' via-points as hard constraints (kkt M-step), paper settings."""
    opts = {**PAPER_SETTINGS, **settings}
    cons = authors_constraints(demos, opts["n_nodes"], soft=False)
    return cons, fit(demos, constraints=cons, solver=HARD_SOLVER, **opts)


def fit_shape_columns(shape: str) -> ShapeColumns:
    """The three fits of ``lasa_figure.fit_shape`` plus the two hard-constraint fits, with their numbers."""
    t0 = time.perf_counter()
    three = fit_shape(shape)
    hard_cons, hard_small = fit_hard(three.demos, **SOFT_CONSTRAINT_SETTINGS)
    _, hard_paper = fit_hard(three.demos)
    fits = tuple(three.fits) + (hard_small, hard_paper)
    first = three.demos[0].positions
    frechet = tuple(metrics.frechet(first, f.nodes) for f in fits)
    tree = cKDTree(np.vstack([d.positions for d in three.demos]))
    off = tuple(float(np.mean(tree.query(f.nodes)[0] > OFF_DATA_MM)) for f in fits)
    demo_len = np.mean([metrics.path_length(d.positions) for d in three.demos])
    ratio = tuple(metrics.path_length(f.nodes) / demo_len for f in fits)
    soft = fits[2]
    M = sum(d.n_samples for d in three.demos)
    share = float(np.sum(soft.weights[:M]) / np.sum(soft.weights))
    return ShapeColumns(shape, three.demos, three.constraints, hard_cons, fits, frechet, off, ratio, share,
                        time.perf_counter() - t0)


def _picklable_by_value() -> None:
    """Let joblib/Dask workers run this script's functions when it was imported by path (tests), not run."""
    if __name__ != "__main__":
        import cloudpickle

        cloudpickle.register_pickle_by_value(sys.modules[__name__])


def plot_page(results: Sequence[ShapeColumns], stem: Path, command: str, formats, page: int, pages: int) -> None:
    """One page: a row per shape, a column per fit, axes in mm."""
    plt = _pyplot()
    ncol = len(ALL_COLUMNS)
    rows = len(results)
    fig, axes = plt.subplots(rows, ncol, figsize=(1.75 * ncol, 1.6 * rows + 0.9), squeeze=False)
    for k, r in enumerate(results):
        for j, rep in enumerate(r.fits):
            ax = axes[k, j]
            demos = r.demos[:1] if j == 0 else r.demos
            cons = r.soft_constraints if j == 2 else r.hard_constraints if j >= 3 else ()
            draw_reproduction(ax, demos, rep.nodes, cons, ALL_COLUMNS[j] if k == 0 else "")
            ax.tick_params(labelsize=6.5)
            if j == 0:
                ax.set_ylabel(f"{r.shape}\ny [mm]", fontsize=8)
            if k == rows - 1:
                ax.set_xlabel("x [mm]", fontsize=8)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color="0.6", lw=1.0), Line2D([], [], color="tab:red", lw=1.6),
               Line2D([], [], color="black", marker="o", ls="", ms=4)]
    fig.legend(handles, ["demonstrations", "elastic map (N = 100)",
                         f"via-points (authors': G[0], G[M/2] x {AUTHORS_SCALE:g}, G[M-1])"],
               loc="lower center", ncol=3, frameon=False, fontsize=8)
    fig.tight_layout(rect=(0, 0.6 / (1.6 * rows + 0.9), 1, 1))
    save_figure(fig, stem, formats, command=command, title=f"Fig. 6: LASA reproductions, page {page} of {pages}")
    plt.close(fig)


def plot(results: Sequence[ShapeColumns], out: Path, command: str, formats=DEFAULT_FORMATS,
         per_page: int = 7) -> list[str]:
    """Pages of ``per_page`` shapes: ``lasa_reproductions_<k>``; returns the PNG file names."""
    pages = int(np.ceil(len(results) / per_page))
    names = []
    for p in range(pages):
        stem = out / f"lasa_reproductions_{p + 1}"
        plot_page(results[p * per_page:(p + 1) * per_page], stem, command, formats, p + 1, pages)
        names.append(stem.name + ".png")
    return names


def markdown(results: Sequence[ShapeColumns], command: str, pages: Sequence[str]) -> str:
    lines = ["# LASA reproductions with the authors' via-points, soft and hard (paper Fig. 6)", "",
             f"Made by `{command}` (times in `timings/lasa_reproductions.json`).", "",
             "N = 100, curvature weights, distance initialisation. Columns: (1) first demonstration, (2) all 7, "
             "both at the stated lambda = 0.1, mu = 0.01; (3) all 7 with the **authors' constraints** (from their "
             f"script: G[0] x {AUTHORS_SCALE:g} on node 0, G[M/2] x {AUTHORS_SCALE:g} on node 50, G[M-1] on node 99; "
             "LASA shapes end at the origin, so x 1.3 moves the first two points 30 % outward, off the data) as "
             f"soft via-points at the authors' lambda = {SOFT_CONSTRAINT_SETTINGS['lam']:g}, mu = "
             f"{SOFT_CONSTRAINT_SETTINGS['mu']:g}; (4) the same points as hard constraints (`solver=\"{HARD_SOLVER}\"`) "
             "at the same lambda = mu = 1e-5; (5) hard at the stated lambda = 0.1, mu = 0.01.", "",
             "Residual: largest distance of a constrained node from its via-point [mm]. Fréchet: discrete Fréchet "
             "distance of each column's map to the first demonstration [mm] (at least the 30 % shift of the start "
             f"in columns 3-5). Off data: share of the nodes farther than {OFF_DATA_MM:g} mm from every demonstrated "
             "sample (how much of the map the constraints pull away from the demonstrations). Path: path length over "
             "the mean demonstration's (above 1 when the map winds between the demonstrations). Share of b: the "
             "demonstrations' share of the total weight b in the soft fit.", "",
             "| shape | start shift [mm] | EM iterations (1 / 7 / soft / hard 1e-5 / hard 0.1) | soft residual [mm] | "
             "hard residual [mm] | Fréchet to demo 1 [mm] (1 / 7 / soft / hard / hard 0.1) | off data (soft / hard / "
             "hard 0.1) | path (7 / soft / hard / hard 0.1) | share of b, soft |", "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r.shape} | {r.shift:.1f} | {' / '.join(map(str, r.iterations))} | {r.soft_residual:.2e} | "
                     f"{r.hard_residual:.1e} | {' / '.join(f'{f:.2f}' for f in r.frechet)} | "
                     f"{' / '.join(f'{o:.0%}' for o in r.off_data[2:])} | "
                     f"{' / '.join(f'{p:.2f}' for p in r.path_ratio[1:])} | {r.demo_share:.1e} |")
    fr = np.array([r.frechet for r in results])
    off = np.array([r.off_data for r in results])
    path = np.array([r.path_ratio for r in results])
    share = np.array([r.demo_share for r in results])
    lines += ["", f"Over {len(results)} shapes: largest soft residual {max(r.soft_residual for r in results):.2e} mm, "
              f"largest hard residual {max(r.hard_residual for r in results):.1e} mm; mean Fréchet to demo 1 "
              + " / ".join(f"{m:.2f}" for m in fr.mean(axis=0)) + " mm; mean share of nodes off the data (soft / "
              "hard 1e-5 / hard 0.1) " + " / ".join(f"{m:.0%}" for m in off.mean(axis=0)[2:]) + "; path length over the mean "
              "demo's (7 / soft / hard 1e-5 / hard 0.1) " + " / ".join(f"{m:.2f}" for m in path.mean(axis=0)[1:])
              + "; EM iterations median " + " / ".join(f"{m:.0f}" for m in np.median([r.iterations for r in results],
                                                                                      axis=0)) + ".", "",
              f"Why the authors' lambda = mu = 1e-5 work only with soft points: the inserted points carry all but "
              f"{share.min():.1e}-{share.max():.1e} of b, so the data term U_Y (divided by b) shrinks by that factor "
              "and the tiny lambda, mu still smooth the map (soft column, path "
              f"{path.mean(axis=0)[2]:.2f} x). The same lambda, mu with hard constraints leave b to the "
              f"demonstrations: the map winds between the seven demos (path {path.mean(axis=0)[3]:.2f} x the mean "
              "demo's). Hard constraints need the stated lambda = 0.1, mu = 0.01 (path "
              f"{path.mean(axis=0)[4]:.2f} x).", ""]
    lines += [f"![LASA reproductions, page {k + 1}]({name})" for k, name in enumerate(pages)]
    lines += ["", "*Fig. 6 (ours): grey: demonstrations; red: the elastic map; black: via-points; axes in mm. "
              "Columns as listed above.*", ""]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shapes", default=None, help="comma-separated LASA shapes (default: all 26)")
    ap.add_argument("--jobs", type=int, default=1, help="local processes, -1 = all cores (default: %(default)s)")
    ap.add_argument("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786 (overrides --jobs)")
    ap.add_argument("--out", default="paper_figures", help="output folder (default: %(default)s)")
    ap.add_argument("--format", default=",".join(DEFAULT_FORMATS), help="figure formats, e.g. pdf,png,svg")
    ap.add_argument("--per-page", type=int, default=7, help="shapes per figure page (default: %(default)s)")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    formats = check_formats(args.format)
    argv = list(argv) if argv is not None else sys.argv[1:]
    command = "python experiments/lasa_reproductions.py" + (" " + shlex.join(argv) if argv else "")
    shapes = [s.strip() for s in args.shapes.split(",")] if args.shapes else datasets.lasa_shapes()
    _picklable_by_value()
    t0 = time.perf_counter()
    results = parallel_map(fit_shape_columns, shapes, jobs=args.jobs, scheduler=args.scheduler,
                           desc="LASA shapes", progress=not args.quiet)
    elapsed = time.perf_counter() - t0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    style()
    pages = plot(results, out, command, formats, max(1, args.per_page))
    text = markdown(results, command, pages) + provenance.markdown(command)
    (out / "lasa_reproductions.md").write_text(text)
    where = f"Dask scheduler {args.scheduler}" if args.scheduler else f"{args.jobs} local process(es)"
    timings.write(out, "lasa_reproductions", {"all shapes": elapsed, **{r.shape: r.seconds for r in results}},
                  command, {"workers": where})
    print(text)


if __name__ == "__main__":
    main()
