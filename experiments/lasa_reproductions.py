"""The paper's Fig. 6 on all 26 LASA shapes, with the via-points as soft (paper) and as hard constraints.

    python experiments/lasa_reproductions.py [--shapes Angle,CShape] [--jobs 2] [--scheduler tcp://host:8786]
        [--out paper_figures]

Four columns per shape. The first three are ``elmap_cvx.paper.lasa_figure.fit_shape`` (the figure of
``elmap-cvx demo``): one demonstration, all seven, seven with the paper's soft via-points (initial point,
mid-point of the first demo, mean end point), the last with lambda = mu = 1e-5 because with the paper's
lambda = 0.1, mu = 0.01 the heavy soft points collapse the map (see that module's docstring). The fourth
column puts the same three via-points as hard constraints (``solver="kkt"``: exact pins in every M-step)
with the paper's stated lambda = 0.1, mu = 0.01. N = 100, curvature weights, distance initialisation.
Writes ``lasa_reproductions.png`` and ``lasa_reproductions.md`` (per shape: EM iterations, soft and hard
via-point residuals, Fréchet distance of every column to the first demonstration).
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

from elmap_cvx import datasets, metrics
from elmap_cvx.core.em import Reproduction, fit
from elmap_cvx.paper.lasa_figure import COLUMNS, PAPER_SETTINGS, SOFT_CONSTRAINT_SETTINGS, fit_shape, lasa_constraints
from elmap_cvx.paper.parallel import parallel_map
from elmap_cvx.plotting import _pyplot, draw_reproduction

HARD_SOLVER = "kkt"
ALL_COLUMNS = COLUMNS + ("7 demos + hard via-points\n(kkt, lambda = 0.1, mu = 0.01)",)


@dataclass
class ShapeColumns:
    """The four fits of one shape. ``fits``: (1 demo, 7 demos, 7 + soft via-points, 7 + hard via-points);
    ``frechet``: discrete Fréchet distance of each fit to the first demonstration [mm]."""

    shape: str
    demos: list
    soft_constraints: list
    hard_constraints: list
    fits: tuple
    frechet: tuple
    seconds: float

    @property
    def iterations(self) -> tuple:
        return tuple(f.iterations for f in self.fits)

    @property
    def soft_residual(self) -> float:
        return self.fits[2].max_constraint_error

    @property
    def hard_residual(self) -> float:
        return max(self.fits[3].max_constraint_error, self.fits[3].max_constraint_violation)


def fit_hard(demos, **settings) -> tuple[list, Reproduction]:
    """All demonstrations with lasa_figure's via-points as hard constraints, paper settings, kkt M-step."""
    cons = lasa_constraints(demos, soft=False)
    return cons, fit(demos, constraints=cons, solver=HARD_SOLVER, **{**PAPER_SETTINGS, **settings})


def fit_shape_columns(shape: str) -> ShapeColumns:
    """The three fits of ``lasa_figure.fit_shape`` plus the hard-constraint fit, with their numbers."""
    t0 = time.perf_counter()
    three = fit_shape(shape)
    hard_cons, hard = fit_hard(three.demos)
    fits = tuple(three.fits) + (hard,)
    first = three.demos[0].positions
    frechet = tuple(metrics.frechet(first, f.nodes) for f in fits)
    return ShapeColumns(shape, three.demos, three.constraints, hard_cons, fits, frechet, time.perf_counter() - t0)


def _picklable_by_value() -> None:
    """Let joblib/Dask workers run this script's functions when it was imported by path (tests), not run."""
    if __name__ != "__main__":
        import cloudpickle

        cloudpickle.register_pickle_by_value(sys.modules[__name__])


def plot(results: Sequence[ShapeColumns], path: Path, command: str) -> None:
    plt = _pyplot()
    ncol = len(ALL_COLUMNS)
    per_row = 2 if len(results) > 4 else 1
    rows = int(np.ceil(len(results) / per_row))
    fig, axes = plt.subplots(rows, ncol * per_row, figsize=(2.1 * ncol * per_row, 2.0 * rows + 0.8), squeeze=False)
    for ax in axes.flat:
        ax.set_axis_off()
    for k, r in enumerate(results):
        row, col0 = divmod(k, per_row)
        for j, rep in enumerate(r.fits):
            ax = axes[row, ncol * col0 + j]
            ax.set_axis_on()
            demos = r.demos[:1] if j == 0 else r.demos
            cons = r.soft_constraints if j == 2 else r.hard_constraints if j == 3 else ()
            draw_reproduction(ax, demos, rep.nodes, cons, ALL_COLUMNS[j] if row == 0 else "")
            if j == 0:
                ax.set_ylabel(r.shape, fontsize=9)
    fig.suptitle("Elastic maps on LASA (N=100, curvature weights, distance init; lambda=0.1, mu=0.01 except the "
                 f"soft column)\nmade by `{command}`", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.8 / (2.0 * rows + 0.8)))
    fig.savefig(path, dpi=70)
    plt.close(fig)


def markdown(results: Sequence[ShapeColumns], command: str, elapsed: float, jobs: int, scheduler) -> str:
    where = f"Dask scheduler {scheduler}" if scheduler else f"{jobs} local process{'es' if jobs != 1 else ''}"
    lines = ["# LASA reproductions with soft and hard via-points (paper Fig. 6)", "",
             f"Made by `{command}` in {elapsed:.1f} s ({where}).", "",
             "N = 100, curvature weights, distance initialisation. Columns: (1) first demonstration, (2) all 7, "
             "(3) all 7 with the paper's soft via-points (start of demo 1 on node 0, its mid-point on node 50, the "
             f"mean end point on node 99) at lambda = {SOFT_CONSTRAINT_SETTINGS['lam']:g}, mu = "
             f"{SOFT_CONSTRAINT_SETTINGS['mu']:g} (the values of the authors' published constraint runs; at the "
             "stated 0.1 / 0.01 the soft points collapse the map), (4) the same via-points as hard constraints "
             f"(`solver=\"{HARD_SOLVER}\"`) at the stated lambda = 0.1, mu = 0.01; columns 1 and 2 use 0.1 / 0.01 too.",
             "", "Residual: largest distance of a constrained node from its via-point [mm]. Fréchet: discrete Fréchet "
             "distance of each column's map to the first demonstration [mm].", "",
             "| shape | EM iterations (1 / 7 / 7+soft / 7+hard) | soft residual [mm] | hard residual [mm] | "
             "Fréchet to demo 1 [mm] (1 / 7 / 7+soft / 7+hard) |", "|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r.shape} | {' / '.join(map(str, r.iterations))} | {r.soft_residual:.2e} | "
                     f"{r.hard_residual:.1e} | {' / '.join(f'{f:.2f}' for f in r.frechet)} |")
    fr = np.array([r.frechet for r in results])
    lines += ["", f"Over {len(results)} shapes: largest soft residual {max(r.soft_residual for r in results):.2e} mm, "
              f"largest hard residual {max(r.hard_residual for r in results):.1e} mm; mean Fréchet to demo 1 "
              + " / ".join(f"{m:.2f}" for m in fr.mean(axis=0)) + " mm; EM iterations median "
              + " / ".join(f"{m:.0f}" for m in np.median([r.iterations for r in results], axis=0)) + ".", "",
              "![LASA reproductions](lasa_reproductions.png)", ""]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shapes", default=None, help="comma-separated LASA shapes (default: all 26)")
    ap.add_argument("--jobs", type=int, default=1, help="local processes, -1 = all cores (default: %(default)s)")
    ap.add_argument("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786 (overrides --jobs)")
    ap.add_argument("--out", default="paper_figures", help="output folder (default: %(default)s)")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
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
    plot(results, out / "lasa_reproductions.png", command)
    text = markdown(results, command, elapsed, args.jobs, args.scheduler)
    (out / "lasa_reproductions.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
