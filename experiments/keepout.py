"""Beyond the paper: keep-out regions on the 26 LASA shapes and a UR5e recording.

    python experiments/keepout.py [--shapes Angle,Sine] [--ur5e ../shared/data/ur5e/pushing_1.h5]
                                  [--out paper_figures] [--format pdf,png]

For each LASA shape (first demonstration) a disc of radius 10 % of the demo's extent sits on the middle
of the path, margin 1 % of the extent, hard via-points at start and end (the core:
:mod:`elmap_cvx.paper.keepout_experiment`); the same on the UR5e pushing recording with a 3 cm sphere on
the path, margin 5 mm. Writes ``keepout.md`` (one row per case: least node and segment clearance, via
error, largest energy rise, iterations, time with and without the keep-out), ``keepout.{pdf,png}`` and
``timings/keepout.json``.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from elmap_cvx.core import compiled
from elmap_cvx.paper import keepout_experiment as ko
from elmap_cvx.paper import provenance, timings
from elmap_cvx.paper.figures import DEFAULT_FORMATS, check_formats, save_figure, style
from elmap_cvx.plotting import _pyplot

DEFAULT_UR5E = Path(__file__).resolve().parents[2] / "shared" / "data" / "ur5e" / "pushing_1.h5"
SHOWN = ("Angle", "CShape", "GShape", "Khamesh", "Line", "Snake", "Spoon", "WShape")


def _disc(ax, keep, dims=(0, 1), scale=1.0) -> None:
    import matplotlib.patches as mpatches

    c = scale * keep.region.centre[list(dims)]
    ax.add_patch(mpatches.Circle(c, scale * keep.region.radius, color="tab:red", alpha=0.25, lw=0))
    ax.add_patch(mpatches.Circle(c, scale * (keep.region.radius + keep.margin), fill=False, ls=":",
                                 color="tab:red", lw=0.8))


def plot(cases, stem: Path, command: str, formats) -> None:
    plt = _pyplot()
    shown = [c for c in cases if c.name in SHOWN] or cases[:8]
    ur = [c for c in cases if c.name.startswith("ur5e")]
    n = len(shown) + len(ur)
    cols = min(5, n)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(1.9 * cols, 2.0 * rows + 0.4), squeeze=False)
    for ax, case in zip(axes.flat, shown + ur):
        scale, dims, unit = 1.0, (0, 1), ""
        if case.name.startswith("ur5e"):   # the two axes the map leaves the demo along, near the sphere
            dev = np.abs(case.fit.nodes - case.free.nodes).max(axis=0)
            scale, dims, unit = 1e3, tuple(sorted(np.argsort(dev)[-2:].tolist())), " [mm]"
            c = 1e3 * case.keep_out.region.centre[list(dims)]
            ax.set_xlim(c[0] - 120, c[0] + 120)
            ax.set_ylim(c[1] - 120, c[1] + 120)
        X, Y, F = (scale * a[:, list(dims)] for a in (case.demo, case.fit.nodes, case.free.nodes))
        ax.plot(*X.T, color="0.7", lw=2.0, label="demonstration")
        ax.plot(*F.T, color="tab:blue", lw=0.9, ls="--", label="map without keep-out")
        ax.plot(*Y.T, color="black", lw=1.0, marker=".", ms=2, label="map with keep-out")
        _disc(ax, case.keep_out, dims, scale)
        ax.set_aspect("equal", adjustable="box" if unit else "datalim")
        ax.set_title(case.name + (f" ({'xyz'[dims[0]]}, {'xyz'[dims[1]]})" + unit if unit else ""), fontsize=8)
        ax.tick_params(labelsize=6)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    h, lab = axes.flat[0].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=3, frameon=False, fontsize=7.5)
    fig.suptitle("Beyond the paper: keep-out regions by sequential convex programming", fontsize=9)
    fig.tight_layout(rect=(0, 0.06, 1, 0.96))
    save_figure(fig, stem, formats, command=command, title="Beyond the paper: keep-out regions")
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shapes", default="", help="comma-separated LASA shapes (default: the paper's 26)")
    ap.add_argument("--ur5e", default=str(DEFAULT_UR5E), help="UR5e recording (.h5); 'none' to skip")
    ap.add_argument("--out", default="paper_figures")
    ap.add_argument("--format", default=",".join(DEFAULT_FORMATS), help="figure formats, e.g. pdf,png,svg")
    args = ap.parse_args(argv)
    formats = check_formats(args.format)
    argv = list(argv) if argv is not None else sys.argv[1:]
    cmd = "python experiments/keepout.py" + (" " + shlex.join(argv) if argv else "")
    shapes = [s for s in args.shapes.split(",") if s] or None
    compiled.warm_up()
    seconds = {}
    with threadpool_limits(limits=1):
        t0 = time.perf_counter()
        cases = ko.lasa_cases(shapes)
        seconds["LASA fits"] = time.perf_counter() - t0
        if args.ur5e != "none":
            t0 = time.perf_counter()
            cases.append(ko.ur5e_case(args.ur5e))
            seconds["UR5e fits"] = time.perf_counter() - t0
    rows = [c.row for c in cases]
    bad = [r["case"] for r in rows if not ko.holds(r)]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    style()
    plot(cases, out / "keepout", cmd, formats)
    lasa = [r for r in rows if not r["case"].startswith("ur5e")]
    ratio = np.median([r["seconds"] / r["free_seconds"] for r in lasa]) if lasa else float("nan")
    text = ["# Beyond the paper: keep-out regions by sequential convex programming", "",
            f"Made by `{cmd}` (times in `timings/keepout.json`).", "",
            "Not in the paper (issue 17, part 1). `KeepOut(Sphere(centre, radius), margin)` asks every node *and* "
            "every segment of the map to stay outside the disc by the margin; before every M-step EM replaces the "
            "disc by tangent half-spaces at the current map (an inner approximation of the free space, so the "
            "previous map stays feasible and the energy cannot rise; `elmap_cvx/core/keepout.py`).", "",
            "LASA: first demonstration of each shape, N = 100, lambda = 0.1, mu = 0.01, curvature weights, distance "
            "init, hard via-points on the first and last sample, a disc of radius 10 % of the demo's extent on the "
            "sample at half its arc length (the demo runs through the disc's centre), margin 1 % of the extent. "
            f"UR5e: `{Path(args.ur5e).name}` [m], N = 100, lambda = mu = 0.01, a 3 cm sphere on the path, margin "
            "5 mm. Clearance = distance to the region minus the margin (>= 0 required); 'largest energy rise' is "
            "max_t (E_t+1 - E_t) / E_0 (<= 0: monotone; +1e-16 is rounding). Times are one fit each on a shared "
            "2-core machine (the benchmark `benchmarks/results_keepout.md` has medians).", "",
            *ko.markdown_table(rows), "",
            f"Every case holds (nodes and segments outside by the margin, via-points exact, energy monotone to 1e-9): "
            f"{'yes' if not bad else 'NO: ' + ', '.join(bad)}. Without the keep-out every map cuts its region. "
            f"Median time ratio with / without the keep-out on LASA: {ratio:.0f} x (one convex QP per M-step with "
            "the tangent planes instead of one banded solve).", "",
            "![keep-out](keepout.png)", "",
            "*Beyond the paper: grey, the demonstration; blue dashed, the map without keep-out (it runs through the "
            "disc); black, the map with `KeepOut(Sphere, margin)` (red disc; dotted: the margin).*", "",
            provenance.markdown(cmd)]
    (out / "keepout.md").write_text("\n".join(text))
    timings.write(out, "keepout", seconds, cmd)
    if bad:
        raise SystemExit(f"keep-out guarantee fails for {bad}")


if __name__ == "__main__":
    main()
