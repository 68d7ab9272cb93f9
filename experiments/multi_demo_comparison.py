"""Table III and Fig. 12 of the paper: elastic maps against GMM/GMR, CorrDMP and ProMP on three UR5e pushes.

    python experiments/multi_demo_comparison.py [--data-dir ../shared/data/ur5e] [--out paper_figures]

The three pushing demonstrations (``pushing_{1,2,3}.h5``, 3-D tool positions in metres, 6193 / 7482 /
6689 samples) are resampled in normalised time to 1000 samples each. Every method learns from all
three: an elastic map (N = 100, lambda = 0.01, mu = 0.1 -- the paper's setting for its pushing skills --
distance init, curvature weights), GMM/GMR (10 components), CorrDMP (15 states) and ProMP (20 basis
functions), the baselines taken at N = 100 instants equally spaced in time. Fréchet, angular
dissimilarity and total jerk of each reproduction against each demonstration; each metric divided by its
maximum over all 4 x 3 (method, demonstration) pairs, then averaged over the demonstrations (the Table I
rule). Also a labelled sensitivity study over lambda, mu and the baselines' main settings
(:mod:`elmap_cvx.paper.sensitivity`). Writes ``table3.md``, ``multi_demo_comparison.{pdf,png}`` and
``timings/multi_demo_comparison.json``. The computations are in :mod:`elmap_cvx.paper.comparisons`.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from elmap_cvx.paper import comparisons as cmp
from elmap_cvx.paper import provenance, timings
from elmap_cvx.paper.figures import DEFAULT_FORMATS, check_formats, save_figure, style
from elmap_cvx.paper.sensitivity import table3_sensitivity
from elmap_cvx.plotting import _pyplot

UR5E = Path(__file__).resolve().parents[2] / "shared" / "data" / "ur5e"
FILES = ("pushing_1.h5", "pushing_2.h5", "pushing_3.h5")
COLOURS = {"elastic map": "tab:red", "gmr": "tab:green", "corrdmp": "tab:purple", "promp": "tab:orange"}
SAMPLING_TEXT = {"native": "at their native output (the demonstrations' 1000 time steps)",
                 "time": "at N instants equally spaced in time (their natural output)",
                 "arclength": "at the demonstrations' T time steps, resampled to N points equally spaced in arc length"}


def _command() -> str:
    return "python experiments/multi_demo_comparison.py" + "".join(" " + shlex.quote(a) for a in sys.argv[1:])


def plot_table3(t: cmp.Table3, stem: Path, command: str, formats=DEFAULT_FORMATS) -> None:
    plt = _pyplot()
    fig = plt.figure(figsize=(7.2, 7.0))
    for k, method in enumerate(cmp.TABLE3_METHODS):
        ax = fig.add_subplot(2, 2, k + 1, projection="3d")
        for j, d in enumerate(t.demos):
            ax.plot(*d.positions.T, color="0.6", lw=1.0, label="demonstrations" if j == 0 else None)
            ax.scatter(*d.positions[0], color="0.4", s=10)
        Y = t.curves[method]
        ax.plot(*Y.T, color=COLOURS[method], lw=1.8, label=cmp.TABLE3_LABELS[method])
        ax.scatter(*Y[0], color=COLOURS[method], marker="o", s=20, label="start")
        ax.scatter(*Y[-1], color=COLOURS[method], marker="s", s=20, label="end")
        cells = ", ".join(f"{cmp.METRIC_LABELS[m]} {t.cells[i, k]:.2f}" for i, m in enumerate(cmp.METRICS))
        ax.set_title(f"{cmp.TABLE3_LABELS[method]}\n{cells}", fontsize=8)
        ax.set_xlabel("x [m]", fontsize=7)
        ax.set_ylabel("y [m]", fontsize=7)
        ax.set_zlabel("z [m]", fontsize=7)
        ax.tick_params(labelsize=6)
        ax.view_init(elev=25, azim=-60)
        ax.legend(fontsize=6.5, loc="upper left")
    fig.tight_layout()
    save_figure(fig, stem, formats, command=command, title="Fig. 12 / Table III: four LfD methods on three UR5e pushes")
    plt.close(fig)


def sensitivity_markdown(sens) -> list[str]:
    """The labelled sensitivity table and the combination closest to the published one."""
    names = sens.settings["parameter_names"]

    def label(m: str, v) -> str:
        return f"lambda = {v[0]:g}, mu = {v[1]:g}" if m == "elastic map" else f"{names[m]} = {v}"

    def cells(c: np.ndarray) -> str:
        return " | ".join(" / ".join(f"{x:.2f}" for x in c[i]) for i in range(3))

    base = sens.default()
    base_cells = sens.cells(base)
    lines = ["## Sensitivity (labelled: not part of the reproduction)", "",
             "Each method's main setting varied one at a time from our defaults (elastic map lambda = "
             f"{base['elastic map'][0]:g}, mu = {base['elastic map'][1]:g}; GMM/GMR {base['gmr']} components; CorrDMP "
             f"{base['corrdmp']} states; ProMP {base['promp']} basis functions), cells renormalised each time; last "
             "column: largest |cell - published|.", "",
             "| varied | setting | Fréchet (EM / GMR / CorrDMP / ProMP) | Angular | Jerk | max diff |",
             "|---|---|---|---|---|---|",
             f"| (defaults) | - | {cells(base_cells)} | {np.abs(base_cells - cmp.PUBLISHED_TABLE3).max():.2f} |"]
    for m, v, c in sens.one_at_a_time():
        lines.append(f"| {cmp.TABLE3_LABELS[m]} | {label(m, v)} | {cells(c)} | "
                     f"{np.abs(c - cmp.PUBLISHED_TABLE3).max():.2f} |")
    best, best_cells, best_diff = sens.closest()
    n = sum(1 for _ in sens.combinations())
    lines += ["", f"**Tuned to the paper (labelled; not our default)**: of all {n} combinations of the grid, the one "
              "closest to the published table (smallest largest difference) is "
              + "; ".join(f"{cmp.TABLE3_LABELS[m]} {label(m, best[m])}" for m in cmp.TABLE3_METHODS)
              + f". It still differs from the published cells by up to {best_diff:.2f} (defaults: "
              f"{np.abs(base_cells - cmp.PUBLISHED_TABLE3).max():.2f}):", "",
              "| Metric | " + " | ".join(cmp.TABLE3_LABELS[m] for m in cmp.TABLE3_METHODS) + " |", "|---|---|---|---|---|"]
    for i, m in enumerate(cmp.METRICS):
        lines.append(f"| {cmp.METRIC_LABELS[m]} | " + " | ".join(f"{best_cells[i, k]:.2f} ({cmp.PUBLISHED_TABLE3[i, k]:.2f})"
                                                                 for k in range(4)) + " |")
    diff = np.abs(best_cells - cmp.PUBLISHED_TABLE3)
    i, k = np.unravel_index(int(np.argmax(diff)), diff.shape)
    lines += ["", f"The remaining largest gap is {cmp.METRIC_LABELS[cmp.METRICS[i]]} / {cmp.TABLE3_LABELS[cmp.TABLE3_METHODS[k]]} "
              f"({best_cells[i, k]:.2f} vs {cmp.PUBLISHED_TABLE3[i, k]:.2f}): no setting of this grid reaches the "
              "published cells, so the published table used settings or implementations outside it.", ""]
    return lines


def _row_max_markdown(cells: np.ndarray) -> str:
    header = ["Metric"] + [cmp.TABLE3_LABELS[m] for m in cmp.TABLE3_METHODS]
    rows = [[cmp.METRIC_LABELS[m]] + [f"{v:.2f} ({p:.2f})" for v, p in zip(cells[i], cmp.PUBLISHED_TABLE3[i])]
            for i, m in enumerate(cmp.METRICS)]
    return cmp._markdown_table(header, rows)


def _orderings(cells: np.ndarray) -> list[str]:
    """For each metric: is the elastic map's cell above or below every baseline's, as in the paper?"""
    out = []
    for i, m in enumerate(cmp.METRICS):
        ours = "worst" if cells[i, 0] > cells[i, 1:].max() else "best" if cells[i, 0] < cells[i, 1:].min() else "middle"
        pub = cmp.PUBLISHED_TABLE3[i]
        paper = "worst" if pub[0] > pub[1:].max() else "best" if pub[0] < pub[1:].min() else "middle"
        out.append(f"{cmp.METRIC_LABELS[m]}: elastic map {ours} (paper: {paper})")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--data-dir", default=str(UR5E), help="folder with the pushing recordings")
    ap.add_argument("--files", nargs="+", default=list(FILES), help="recordings (one demonstration each)")
    ap.add_argument("--samples", type=int, default=1000, help="common length the demonstrations are resampled to")
    ap.add_argument("--nodes", type=int, default=100, help="N, also the number of baseline samples")
    ap.add_argument("--lam", type=float, default=0.01, help="elastic-map stretching")
    ap.add_argument("--mu", type=float, default=0.1, help="elastic-map bending")
    ap.add_argument("--gmr-components", type=int, default=10)
    ap.add_argument("--corrdmp-states", type=int, default=15)
    ap.add_argument("--promp-basis", type=int, default=20)
    ap.add_argument("--normalisation", default="per-demo", choices=["per-demo", "row-max"],
                    help="per-demo: divide by the maximum over all (method, demo) pairs, then average over demos; "
                         "row-max: average over demos, then divide by the row maximum")
    ap.add_argument("--sampling", default="time", choices=list(cmp.SAMPLINGS),
                    help="baselines at N instants equally spaced in time, or resampled to N points equally spaced "
                         "in arc length (the other one is reported as a check)")
    ap.add_argument("--format", default=",".join(DEFAULT_FORMATS), help="figure formats, e.g. pdf,png,svg")
    ap.add_argument("--out", default="paper_figures")
    args = ap.parse_args()
    formats = check_formats(args.format)
    command = _command()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [Path(args.data_dir) / f for f in args.files]
    params = {"gmr": {"n_components": args.gmr_components}, "corrdmp": {"n_states": args.corrdmp_states},
              "promp": {"n_weights_per_dim": args.promp_basis}}
    common = dict(n_samples=args.samples, n_nodes=args.nodes, baseline_params=params)
    other = "arclength" if args.sampling != "arclength" else "time"
    seconds = {}
    with threadpool_limits(limits=1):
        t0 = time.perf_counter()
        t = cmp.table3(paths, lam=args.lam, mu=args.mu, normalisation=args.normalisation, sampling=args.sampling,
                       progress=True, **common)
        seconds["Table III"] = time.perf_counter() - t0
        t_other = cmp.table3(paths, lam=args.lam, mu=args.mu, normalisation=args.normalisation, sampling=other,
                             **common)
        t0 = time.perf_counter()
        sens = table3_sensitivity(paths, n_samples=args.samples, n_nodes=args.nodes, normalisation=args.normalisation,
                                  sampling=args.sampling, progress=True)
        seconds["sensitivity"] = time.perf_counter() - t0
    seconds.update({f"fit + reproduce {cmp.TABLE3_LABELS[m]}": v for m, v in t.fit_seconds.items()})
    style()
    plot_table3(t, out / "multi_demo_comparison", command, formats)

    raw_lengths = [int(n) for n in _raw_lengths(paths)]
    s = t.settings
    alt = cmp.normalise_table3(t.raw, "row-max" if args.normalisation == "per-demo" else "per-demo")
    diff = t.difference()
    text = ["# Table III and Fig. 12: elastic maps vs GMM/GMR, CorrDMP, ProMP on three UR5e pushes", "",
            f"Made by `{command}` (BLAS pinned to one thread; times in `timings/multi_demo_comparison.json`). The "
            "same command wrote `multi_demo_comparison.pdf/.png` (Fig. 12 style).", "",
            "## Provenance", "",
            "- The three recordings are the paper's: `pushing_1..3.h5` in `../shared/data/ur5e` are byte-identical "
            "to the three files behind Table III in the authors' repository (paper_facts.md).",
            "- Not published: the script that made the table, lambda and mu, the baselines' implementations and "
            "hyper-parameters, how their reproductions were sampled. Everything below that is not the data is "
            "therefore our choice, stated as such; the sensitivity study shows how much the cells move with it.", "",
            "## Settings", "",
            f"- Demonstrations: {', '.join(f'`{p.name}`' for p in paths)} (first `demoN` group of each, 3-D tool "
            f"positions in metres, {' / '.join(map(str, raw_lengths))} samples), resampled linearly in normalised time "
            f"to {s['n_samples']} samples each (the 1000-sample convention of LASA, RAIL and the writing data).",
            f"- Elastic map from all three: N = {s['n_nodes']}, lambda = {s['lam']:g}, mu = {s['mu']:g} (the paper "
            "states no values for this experiment; these are its values for the RAIL pushing skills), distance init, "
            "curvature weights, per-demo weights interleaved as in the paper.",
            f"- Baselines from all three (settings not stated in the paper; the package defaults): GMM/GMR with "
            f"{args.gmr_components} components, CorrDMP with {args.corrdmp_states} states, ProMP with "
            f"{args.promp_basis} basis functions; reproductions of the mean skill (no conditioning), taken "
            f"{SAMPLING_TEXT[s['sampling']]} (N = {s['n_nodes']}).",
            "- Metrics: discrete Fréchet [m], angular dissimilarity, total jerk (2022 code stencil, about 8 x path "
            "length, [m]) of each reproduction against each demonstration (jerk does not depend on the demonstration).",
            "- Normalisation: " + (
                "each metric is divided by its maximum over all 4 methods x 3 demonstrations, then averaged over the "
                "three demonstrations (the Table I rule). This is the rule that matches the published table: its "
                "jerk row (independent of the demonstration) has a 1.00 while its Fréchet and angular rows do not, "
                "which division by the row maximum of the averages cannot produce." if t.normalisation == "per-demo"
                else "the metrics are averaged over the demonstrations, then divided by the row maximum "
                "(`--normalisation row-max`); the published Fréchet and angular rows have no 1.00, so this is not "
                "how they were made."), "",
            "## Table III: ours (published)", "", t.markdown(), "",
            "Raw values per demonstration:", "", t.raw_markdown(), "",
            "Elastic map vs the baselines, per metric: " + "; ".join(_orderings(t.cells)) + ".", "",
            f"With the other normalisation ({'row-max' if t.normalisation == 'per-demo' else 'per-demo'}):", "",
            _row_max_markdown(alt), "",
            f"With the baselines taken {SAMPLING_TEXT[other]} (`--sampling {other}`):", "", t_other.markdown(), "",
            "Per metric: " + "; ".join(_orderings(t_other.cells)) + ".", ""]
    text += sensitivity_markdown(sens)
    text += ["## Where ours differ from the published numbers, and why", "",
             f"Largest |ours - published| over the 12 cells: {np.abs(diff).max():.2f}.", "",
             "- The data are the paper's, but the paper states neither lambda, mu nor the baselines' "
             "hyper-parameters for this experiment, and our CorrDMP is our own reading of Calinon et al. 2010. "
             "The cells can be expected to agree in pattern; the sensitivity study above shows how far any "
             "setting of the grid gets.",
             *why_lines(t, t_other), ""]
    text.append(provenance.markdown(command))
    (out / "table3.md").write_text("\n".join(text))
    timings.write(out, "multi_demo_comparison", seconds, command)
    print("\n".join(text))


def start_region(t: cmp.Table3, drop: float = 0.04) -> dict:
    """How much of each curve lies near the start: path length [m] (and node count) before the curve first
    goes ``drop`` metres below the lowest starting height of the demonstrations (they start up and reach down)."""
    from elmap_cvx import metrics

    z0 = min(d.positions[0, 2] for d in t.demos) - drop

    def part(Y):
        below = np.flatnonzero(Y[:, 2] < z0)
        k = int(below[0]) if below.size else len(Y) - 1
        return metrics.path_length(Y[:k + 1]), k, metrics.path_length(Y)

    out = {m: part(t.curves[m]) for m in cmp.TABLE3_METHODS}
    out["demos"] = [part(d.positions) for d in t.demos]
    out["z0"] = z0
    slow, rest = [], []
    for d in t.demos:
        v = np.linalg.norm(np.gradient(d.positions, d.times, axis=0), axis=1)
        moving = v >= 0.05 * v.max()
        slow.append(1.0 - moving.mean())
        rest.append(np.argmax(moving) / len(v))
    out["slow"], out["rest"] = (min(slow), max(slow)), (min(rest), max(rest))
    return out


def why_lines(t: cmp.Table3, t_other: cmp.Table3) -> list[str]:
    """The explanations of the differences, from the computed numbers."""
    c, p = t.cells, cmp.PUBLISHED_TABLE3
    reg = start_region(t)
    em_len, em_k, em_total = reg["elastic map"]
    demo_parts = [x[0] for x in reg["demos"]]
    demo_totals = [x[2] for x in reg["demos"]]
    base_totals = [reg[m][2] for m in cmp.TABLE3_METHODS[1:]]
    lines = [f"- Near the start: the three demonstrations start at different places with the tool up and reach "
             f"down; the map spends its first {em_k} nodes and {em_len:.2f} m of path above z = {reg['z0']:.2f} m "
             f"(the demonstrations: {min(demo_parts):.2f}-{max(demo_parts):.2f} m), looping over the three starting "
             "positions and the samples where the robot rests before moving (in each recording the first "
             f"{reg['rest'][0]:.0%}-{reg['rest'][1]:.0%} of the samples move at less than 5 % of the peak speed; see "
             "the loop at the top of the elastic-map "
             "panel). Its whole path is "
             f"{em_total:.2f} m against {min(demo_totals):.2f}-{max(demo_totals):.2f} m for the demonstrations and "
             f"{min(base_totals):.2f}-{max(base_totals):.2f} m for the baselines, which average the demonstrations "
             "sample by sample in time."]
    em_worst_fr = c[0, 0] > c[0, 1:].max()
    lines.append("- Fréchet: " + ("the loop keeps the map farther from each single demonstration than the "
                                  "baselines, " if em_worst_fr else "the map is not the farthest from the "
                                  "demonstrations here, ")
                 + ("as in the paper" if (p[0, 0] > p[0, 1:].max()) == em_worst_fr else "unlike in the paper")
                 + f" ({c[0, 0]:.2f} vs {c[0, 1:].min():.2f}-{c[0, 1:].max():.2f}; published 0.85 vs 0.47). The "
                 "published baselines tie at 0.47, ours spread more (different recordings and hyper-parameters).")
    lines.append("- Jerk: the jerk sum is about 8 x path length, so the map, with the longest path, "
                 + ("has the 1.00, as in the paper." if c[2, 0] >= c[2, 1:].max() else
                    f"would be expected to have the 1.00; here it has {c[2, 0]:.2f}.")
                 + f" Our baselines come out lower than the published ones ({c[2, 1:].min():.2f}-{c[2, 1:].max():.2f} "
                 f"vs 0.85-0.87): our map's jerk sum is {1 / c[2, 1:].mean():.2f} x the baselines' (mean), the "
                 f"paper's about {1 / p[2, 1:].mean():.2f} x.")
    em_best_ang = c[1, 0] < c[1, 1:].min()
    em_best_ang_other = t_other.cells[1, 0] < t_other.cells[1, 1:].min()
    other = t_other.settings["sampling"]
    lines.append(
        "- Angular: with the baselines taken " + SAMPLING_TEXT[t.settings["sampling"]] + ", the map has "
        + ("the smallest angular dissimilarity, as in the paper" if em_best_ang else
           "not the smallest angular dissimilarity, unlike in the paper")
        + f" ({c[1, 0]:.2f} vs {c[1, 1:].min():.2f}-{c[1, 1:].max():.2f}; published 0.60 vs 0.86-0.94). "
        + ("With the baselines taken " + SAMPLING_TEXT[other] + f" (`--sampling {other}`), the order flips "
           f"({t_other.cells[1, 0]:.2f} vs {t_other.cells[1, 1:].min():.2f}-{t_other.cells[1, 1:].max():.2f}). The "
           f"demonstrations dwell ({reg['slow'][0]:.0%}-{reg['slow'][1]:.0%} of their samples move at less than 5 % of "
           "the peak speed: at rest before the reach and after the push), so time-uniform samples "
           "crowd where the motion is slow and the directions of those tiny segments are dominated by noise, which "
           "raises the angular dissimilarity; the map's nodes are spread along the path. The paper's angular "
           "advantage of elastic maps on this task therefore depends on how the other reproductions were sampled, "
           "which the paper does not state; time sampling (their natural output) is the one that reproduces it."
           if em_best_ang != em_best_ang_other else
           f"The other sampling (`--sampling {other}`) gives the same order "
           f"({t_other.cells[1, 0]:.2f} vs {t_other.cells[1, 1:].min():.2f}-{t_other.cells[1, 1:].max():.2f})."))
    return lines


def _raw_lengths(paths) -> list[int]:
    from elmap_cvx import datasets

    return [datasets.ur5e(p)[0].n_samples for p in paths]


if __name__ == "__main__":
    main()
