"""The sweep over the number of nodes N (paper Sec. V-B, Fig. 7), and its speed against the published code.

    python experiments/n_sweep.py [--n-max 300] [--shapes Angle,CShape] [--jobs 2] [--scheduler tcp://host:8786]
        [--literal-shapes Angle,Khamesh,Sine] [--literal-n 2,50,100,150,200,250,300] [--out paper_figures]

Each cell (26 LASA shapes x N = 1..300, first demonstration, M = 1000) is one fit with lambda = 0.01,
mu = 0.001, distance initialisation and curvature weights (``elmap_cvx.paper.sweeps.n_sweep``); the time per fit
and the Fréchet distance to the demonstration are averaged over the shapes, as in Fig. 7.

Speed comparison. The published 2022 code is not run here; its stand-in is the literal transcription
of Algorithm 1 (``elmap_cvx.paper.sweeps.literal_sweep_seconds``: dense matrices, full distance matrix, the same
stopping rule). Timing it on all 7800 cells would take long, so it is measured on a few shapes and a few N
spread over 1..n_max, its mean time is interpolated linearly over N and summed over every cell of the
sweep: an extrapolation, not a measurement. The published code runs about 2x faster than this literal
version (paper_facts.md: 21.6 ms median per fit at N = 100 for the 2022 code on this kind of machine); the
factor is measured here as 21.6 ms over the literal version's median at N = 100 over the sweep's shapes,
and the published-equivalent time is the literal estimate times that factor (assuming the 2022 code
scales with N as the literal version does). BLAS is pinned to one thread for every timed fit (ours in
``parallel_map``'s workers, the literal ones with threadpoolctl). Fig. 7 shows the literal Algorithm 1's
measured time per fit across N beside ours on the same shapes, so the difference in trend is a
measurement. Writes ``n_sweep.{pdf,png}``, ``n_sweep.md`` (settings, Fréchet distances, EM iterations:
what does not change between runs) and ``timings/n_sweep.md`` + ``timings/n_sweep.json`` (every time).
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
from threadpoolctl import threadpool_limits
from tqdm import tqdm

from elmap_cvx import datasets
from elmap_cvx.paper import provenance, timings
from elmap_cvx.paper.figures import DEFAULT_FORMATS, check_formats, save_figure, style
from elmap_cvx.plotting import _pyplot
from elmap_cvx.paper.sweeps import SETTINGS, SweepResult, literal_sweep_seconds, n_sweep

#: 2022 code, distance init + curvature weights, N = 100, lambda = 0.01, mu = 0.001: median per fit (paper_facts.md)
PUBLISHED_MS_AT_100 = 21.6
DEFAULT_LITERAL_SHAPES = ("Angle", "Khamesh", "Sine")  # every ninth of the 26, a spread of shapes
TARGET_SPEEDUP = 20.0


@dataclass
class LiteralEstimate:
    """The extrapolated cost of the sweep with the literal and the published-equivalent implementation.

    ``sample_n``/``sample_seconds``: measured N and mean literal seconds per fit over ``sample_shapes``;
    ``literal_total``: interpolated over N, summed over all ``n_shapes`` x ``sweep_n`` cells [s];
    ``literal_ms_at_100``: median literal ms per fit at N = 100 over ``calibration_shapes``;
    ``published_factor`` = 21.6 ms / literal_ms_at_100; ``published_total`` = literal_total x factor;
    ``ratio_literal`` / ``ratio_published``: those totals over ``our_seconds``.
    """

    sample_shapes: list
    sample_n: np.ndarray
    sample_seconds: np.ndarray
    sweep_n: np.ndarray
    n_shapes: int
    literal_total: float
    calibration_shapes: list
    literal_ms_at_100: float
    published_factor: float
    published_total: float
    our_seconds: float
    measured_seconds: float
    per_shape_seconds: np.ndarray | None = None  # (len(sample_shapes), len(sample_n)) literal seconds per fit

    @property
    def ratio_literal(self) -> float:
        return self.literal_total / self.our_seconds

    @property
    def ratio_published(self) -> float:
        return self.published_total / self.our_seconds


def literal_estimate(sample_shapes: Sequence[str], sample_n: Sequence[int], sweep_n: Sequence[int], n_shapes: int,
                     our_seconds: float, calibration_shapes: Sequence[str] | None = None,
                     measure: Callable[[str, int], float] = literal_sweep_seconds,
                     progress: bool = True) -> LiteralEstimate:
    """Measure the literal implementation on (sample_shapes x sample_n), extrapolate to the whole sweep
    (n_shapes x sweep_n cells) and compare with ``our_seconds`` (see the module docstring)."""
    sample_shapes = list(sample_shapes)
    calibration_shapes = list(calibration_shapes) if calibration_shapes else sample_shapes
    ns = np.unique(np.asarray(list(sample_n), dtype=int))
    sweep = np.asarray(list(sweep_n), dtype=int)
    if ns.size == 0 or not sample_shapes or sweep.size == 0 or n_shapes < 1:
        raise ValueError("literal_estimate needs sample shapes, sample N, sweep N and n_shapes >= 1")
    if our_seconds <= 0:
        raise ValueError(f"our_seconds must be positive, got {our_seconds}")
    jobs = [(s, int(n)) for n in ns for s in sample_shapes] + [(s, 100) for s in calibration_shapes]
    t0 = time.perf_counter()
    times = {}
    with threadpool_limits(limits=1):
        for shape, n in tqdm(jobs, desc="literal Algorithm 1", unit="fit", disable=not progress):
            times.setdefault((shape, n), []).append(measure(shape, n))
    measured = time.perf_counter() - t0
    per_shape = np.array([[times[(s, int(n))][0] for n in ns] for s in sample_shapes])
    sample_seconds = per_shape.mean(axis=0)
    literal_total = float(n_shapes * np.interp(sweep, ns, sample_seconds).sum())
    # the calibration fits at N = 100 (the last entry of each list when 100 is also a sample N)
    literal_ms = 1e3 * float(np.median([times[(s, 100)][-1] for s in calibration_shapes]))
    factor = PUBLISHED_MS_AT_100 / literal_ms
    return LiteralEstimate(sample_shapes, ns, sample_seconds, sweep, n_shapes, literal_total, calibration_shapes,
                           literal_ms, factor, literal_total * factor, float(our_seconds), measured, per_shape)


def default_literal_n(n_max: int) -> list[int]:
    """A few N spread over 1..n_max (N = 1 runs as N = 2 in the literal version)."""
    grid = [2, 50, 100, 150, 200, 250, 300]
    return sorted({n for n in grid if n <= n_max} | {max(2, n_max)})


def plot(res: SweepResult, est: LiteralEstimate, stem: Path, command: str, formats=DEFAULT_FORMATS) -> None:
    """Fig. 7: (left) time per fit against N, ours and the literal dense Algorithm 1 on the same shapes,
    log scale; (right) the mean Fréchet distance against N, log scale."""
    plt = _pyplot()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(7.2, 3.2))
    ax.plot(res.n_nodes, 1e3 * res.time.mean(axis=0), color="tab:blue", lw=1.2,
            label=f"ours, mean over {len(res.shapes)} shapes")
    idx = [res.shapes.index(s) for s in est.sample_shapes if s in res.shapes]
    if idx:
        ax.plot(res.n_nodes, 1e3 * res.time[idx].mean(axis=0), color="tab:cyan", lw=0.8, alpha=0.8,
                label=f"ours, mean over {', '.join(est.sample_shapes)}")
    ax.plot(est.sample_n, 1e3 * est.sample_seconds, "o-", color="black", lw=1.2, ms=4,
            label=f"literal dense Algorithm 1, mean over {', '.join(est.sample_shapes)}")
    ax.set_yscale("log")
    ax.set_xlabel("number of nodes N")
    ax.set_ylabel("time per fit [ms] (log)")
    ax.set_title("computation time (one core, one BLAS thread)")
    ax.legend(fontsize=6.5, loc="lower right", framealpha=0.9)
    ax2.plot(res.n_nodes, res.frechet.mean(axis=0), color="tab:red", lw=1.2)
    ax2.set_yscale("log")
    ax2.set_xlabel("number of nodes N")
    ax2.set_ylabel("mean Fréchet distance [mm] (log)")
    ax2.set_title(f"dissimilarity ({len(res.shapes)} LASA shapes)")
    fig.tight_layout()
    save_figure(fig, stem, formats, command=command, title="Fig. 7: number of nodes, time vs dissimilarity")
    plt.close(fig)


def growth_sentence(res: SweepResult, est: LiteralEstimate) -> str:
    """The trend in words, from the measurements: literal and ours, largest over smallest sampled N."""
    lo, hi = int(est.sample_n[0]), int(est.sample_n[-1])
    k_lo, k_hi = (int(np.argmin(np.abs(res.n_nodes - n))) for n in (lo, hi))
    idx = [res.shapes.index(s) for s in est.sample_shapes if s in res.shapes] or list(range(len(res.shapes)))
    ours = res.time[idx].mean(axis=0)
    return (f"From N = {lo} to N = {hi} the literal dense Algorithm 1 grows from {1e3 * est.sample_seconds[0]:.1f} to "
            f"{1e3 * est.sample_seconds[-1]:.1f} ms per fit ({est.sample_seconds[-1] / est.sample_seconds[0]:.0f}x: "
            "an N x N dense solve and an M x N distance matrix every iteration), ours from "
            f"{1e3 * ours[k_lo]:.2f} to {1e3 * ours[k_hi]:.2f} ms ({ours[k_hi] / ours[k_lo]:.1f}x: banded solve, local "
            "E-step) on the same shapes.")


def markdown(res: SweepResult, est: LiteralEstimate, wall: float, command: str, jobs: int, scheduler,
             load: tuple = ()) -> str:
    where = f"Dask scheduler {scheduler}" if scheduler else f"{jobs} local process{'es' if jobs != 1 else ''}"
    cells = res.time.size
    fit_sum = float(res.time.sum())
    n_lo, n_hi = int(res.n_nodes.min()), int(res.n_nodes.max())
    ratio_wall_lit, ratio_wall_pub = est.literal_total / wall, est.published_total / wall
    verdict = "meets" if est.ratio_published >= TARGET_SPEEDUP else "does not meet"
    k_mid = int(np.argmin(np.abs(res.n_nodes - min(50, n_hi))))
    n_mid, t_mid, t_hi = int(res.n_nodes[k_mid]), res.time[:, k_mid].mean(), res.time[:, -1].mean()
    it_mid, it_hi = res.iterations[:, k_mid].mean(), res.iterations[:, -1].mean()
    rows = [f"| {n} | {1e3 * t:.1f} |" for n, t in zip(est.sample_n, est.sample_seconds)]
    pick = sorted({int(np.argmin(np.abs(res.n_nodes - n))) for n in (1, 2, 10, 25, 50, 100, 150, 200, 250, 300)})
    table = [f"| {res.n_nodes[k]} | {res.frechet[:, k].mean():.3g} | {res.iterations[:, k].mean():.1f} |"
             for k in pick]
    main_lines = ["# Number of nodes: time vs. dissimilarity (paper Fig. 7)", "",
                  f"Made by `{command}` ({where}; BLAS pinned to one thread in every timed fit). Every measured time is "
                  "in [timings/n_sweep.md](timings/n_sweep.md), so that this file changes only when results do.", "",
                  f"{len(res.shapes)} LASA shapes x N = {n_lo}..{n_hi} ({cells} fits), first demonstration (M = 1000), "
                  f"lambda = {SETTINGS['lam']}, mu = {SETTINGS['mu']}, {SETTINGS['init']} initialisation, "
                  f"{SETTINGS['weights']} weights. N = 1 is the weighted mean of the data (no edges, no EM). The time "
                  f"panel of the figure also shows the literal dense Algorithm 1 (the published-equivalent "
                  f"implementation) timed on {', '.join(est.sample_shapes)} at N = {', '.join(map(str, est.sample_n))}; "
                  "the speed-up against the published code is extrapolated from those measurements (see the timings "
                  "file).", "",
                  "## Mean over the shapes at some N", "",
                  "| N | Fréchet [mm] | EM iterations |", "|---|---|---|", *table, "",
                  f"The mean Fréchet distance falls from {res.frechet[:, 0].mean():.3g} mm (N = {n_lo}) to "
                  f"{res.frechet[:, -1].mean():.3g} mm (N = {n_hi}); mean EM iterations {it_mid:.1f} at N = {n_mid} and "
                  f"{it_hi:.1f} at N = {n_hi}.", "",
                  "![N sweep](n_sweep.png)", "",
                  "*Fig. 7 (ours): left, time per fit against N (log scale): ours (blue: all shapes; cyan: the shapes "
                  "the literal version was timed on) and the literal dense Algorithm 1 (black); right, the mean "
                  "discrete Fréchet distance to the demonstration (log scale).*", ""]
    time_table = [f"| {res.n_nodes[k]} | {1e3 * res.time[:, k].mean():.2f} |" for k in pick]
    lines = ["# Number of nodes: measured times (paper Fig. 7)", "",
             f"Made by `{command}` ({where}; BLAS pinned to one thread in every timed fit).", "",
             growth_sentence(res, est), "",
             "## Time of the sweep", "",
             f"- measured wall-clock time of the whole sweep (fits and Fréchet distances): **{wall:.4g} s**",
             f"- sum of the per-fit times over all {cells} cells (one core, one BLAS thread): **{fit_sum:.4g} s**"
             + ("; the rest of the wall-clock time is mostly the Fréchet distances (1000 x N each)" if jobs == 1
                and not scheduler else ""),
             *([f"- machine: {os.cpu_count()} cores, load average {load[0]:.1f} before and {load[1]:.1f} after the "
                "sweep (other jobs share this machine; single timings per cell, so expect noise)"] if load else []),
             "",
             "## Against the published code (an extrapolation)", "",
             f"The literal Algorithm 1 (`literal_sweep_seconds`, the published-equivalent implementation) was timed on "
             f"{len(est.sample_shapes)} shapes ({', '.join(est.sample_shapes)}) at N = "
             f"{', '.join(map(str, est.sample_n))} ({est.measured_seconds:.3g} s of measurement, including the N = 100 calibration fits); its mean time per fit "
             f"was interpolated linearly over N and summed over all {cells} cells:", "",
             "| N | literal ms per fit (mean over the sampled shapes) |", "|---|---|", *rows, "",
             f"- literal implementation, extrapolated to the whole sweep: **{est.literal_total:.4g} s**",
             f"- the published 2022 code runs faster than the literal version: {PUBLISHED_MS_AT_100} ms per fit at "
             f"N = 100 (paper_facts.md) against a median of {est.literal_ms_at_100:.1f} ms for the literal version here "
             f"({len(est.calibration_shapes)} shapes), a factor {1 / est.published_factor:.2f}; published-equivalent "
             f"time of the sweep = literal estimate x {est.published_factor:.3f} = **{est.published_total:.4g} s** "
             "(assumes the 2022 code scales with N like the literal version)", "",
             "| speed-up of this sweep | against the literal version | against the published-equivalent code |",
             "|---|---|---|",
             f"| per core (sum of fit times, {fit_sum:.4g} s) | {est.ratio_literal:.3g}x | **{est.ratio_published:.3g}x** |",
             f"| wall clock as run ({wall:.4g} s) | {ratio_wall_lit:.3g}x | {ratio_wall_pub:.3g}x |", "",
             f"Per core, this sweep {verdict} the target of at least {TARGET_SPEEDUP:.0f}x faster than the published "
             "code would need (estimated, see above).", "",
             "## Mean time per fit over the shapes at some N", "",
             "| N | ms per fit |", "|---|---|", *time_table, "",
             f"Mean time per fit at N = {n_hi} is {t_hi / t_mid:.2f}x that at N = {n_mid} (mean EM iterations "
             f"{it_hi:.1f} vs {it_mid:.1f}).", ""]
    return "\n".join(main_lines), "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n-max", type=int, default=300, help="largest N; the sweep runs N = 1..n_max (default: %(default)s)")
    ap.add_argument("--shapes", default=None, help="comma-separated LASA shapes (default: all 26)")
    ap.add_argument("--jobs", type=int, default=1, help="local processes, -1 = all cores (default: %(default)s)")
    ap.add_argument("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786 (overrides --jobs)")
    ap.add_argument("--literal-shapes", default=None,
                    help="shapes on which the literal version is timed (default: Angle,Khamesh,Sine among the sweep's "
                         "shapes, else the first sweep shape)")
    ap.add_argument("--literal-n", default=None, help="N at which it is timed (default: 2,50,...,300 up to n_max)")
    ap.add_argument("--out", default="paper_figures", help="output folder (default: %(default)s)")
    ap.add_argument("--format", default=",".join(DEFAULT_FORMATS), help="figure formats, e.g. pdf,png,svg")
    ap.add_argument("--quiet", action="store_true", help="no progress bars")
    args = ap.parse_args(argv)
    argv = list(argv) if argv is not None else sys.argv[1:]
    command = "python experiments/n_sweep.py" + (" " + shlex.join(argv) if argv else "")
    if args.n_max < 1:
        ap.error("--n-max must be at least 1")
    shapes = [s.strip() for s in args.shapes.split(",")] if args.shapes else datasets.lasa_shapes()
    if args.literal_shapes:
        literal_shapes = [s.strip() for s in args.literal_shapes.split(",")]
    else:
        literal_shapes = [s for s in DEFAULT_LITERAL_SHAPES if s in shapes] or shapes[:1]
    literal_n = [int(x) for x in args.literal_n.split(",")] if args.literal_n else default_literal_n(args.n_max)

    load_before = os.getloadavg()[0]
    t0 = time.perf_counter()
    res = n_sweep(shapes, range(1, args.n_max + 1), jobs=args.jobs, scheduler=args.scheduler, progress=not args.quiet)
    wall = time.perf_counter() - t0
    load_after = os.getloadavg()[0]
    est = literal_estimate(literal_shapes, literal_n, res.n_nodes, len(shapes), float(res.time.sum()),
                           calibration_shapes=shapes, progress=not args.quiet)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    style()
    plot(res, est, out / "n_sweep", command, check_formats(args.format))
    text, timing_text = markdown(res, est, wall, command, args.jobs, args.scheduler, (load_before, load_after))
    (out / "n_sweep.md").write_text(text + provenance.markdown(command))
    timings.write(out, "n_sweep", {"sweep wall clock": wall, "sum of fit times": float(res.time.sum()),
                                   "literal measurement": est.measured_seconds}, command,
                  {"literal_ms_per_fit": dict(zip(map(str, est.sample_n.tolist()), (1e3 * est.sample_seconds).tolist())),
                   "speed_up_per_core_vs_published_equivalent": est.ratio_published})
    (out / "timings" / "n_sweep.md").write_text(timing_text + provenance.markdown(command))
    print(text)
    print(timing_text)


if __name__ == "__main__":
    main()
