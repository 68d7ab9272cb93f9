"""Table II and Figs. 10-11 of the paper: elastic maps against DMPs on 2-D writing demonstrations.

    python experiments/dmp_comparison.py [--demo-file ../shared/data/writing/alt_a.h5] [--out paper_figures]

Table II: one writing demonstration (default: demo 0 of ``alt_a.h5``, a handwritten letter "a"; the
paper's own writing demonstration was not published) reproduced by an elastic map (N = 100,
lambda = 0.01, mu = 0.001 -- Table I's values, the paper gives none for this experiment -- distance
init, curvature weights) and by a DMP (Pastor et al. 2009, 20 basis functions, K = 50, D = K/4, taken
at N = 100 instants equally spaced in time), unconstrained and constrained (new start and goal moved by
10 % of the drawing's bounding-box diagonal; the elastic map also passes a hard via-point at half the
drawing's arc length; the DMP can only take the new start and goal). Metrics against the
demonstration, each row divided by its maximum over the whole table. Also: Table II with the DMP
resampled by arc length, Table II on every writing file (same settings), and the Fig. 11 grid on
``box.h5``: DMP (K, D) tunings against elastic-map (lambda, mu) tunings, with the distance of each
reproduction to the box's corners. Writes ``table2.md``, ``dmp_comparison.png`` and ``box_tunings.png``
(about 20 s). The computations are in :mod:`elmap_cvx.paper.comparisons`.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits
from tqdm import tqdm

from elmap_cvx.paper import comparisons as cmp
from elmap_cvx.plotting import _pyplot

WRITING = Path(__file__).resolve().parents[2] / "shared" / "data" / "writing"
DEFAULT_DEMO = WRITING / "alt_a.h5"
DEFAULT_BOX = WRITING / "box.h5"
COLUMN_TITLES = ("EM unc.", "DMP unc.", "EM con.", "DMP con.")
# published orderings of elastic map vs DMP: True where the elastic map's value is the smaller one
PUBLISHED_EM_BETTER = cmp.PUBLISHED_TABLE2[:, [0, 2]] < cmp.PUBLISHED_TABLE2[:, [1, 3]]


def _command() -> str:
    return "python experiments/dmp_comparison.py" + "".join(" " + shlex.quote(a) for a in sys.argv[1:])


def _fmt(x: float) -> str:
    return f"{x:.2e}" if x and abs(x) < 1e-3 else f"{x:.4f}"


def plot_table2(t: cmp.Table2, path: Path, command: str) -> None:
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 5))
    X = t.demo.positions
    for ax, scenario in zip(axes, ("unconstrained", "constrained")):
        ax.plot(*X.T, color="0.65", lw=4, label="demonstration", zorder=1)
        em_curve, dmp_curve = t.curves[(scenario, "elastic map")], t.curves[(scenario, "dmp")]
        ax.plot(*dmp_curve.T, color="tab:blue", lw=1.6, label=f"DMP (K={t.settings['K']:g}, D={t.settings['D']:g})",
                zorder=2)
        ax.plot(*em_curve.T, ".-", color="tab:red", lw=1.4, ms=3, label="elastic map", zorder=3)
        if scenario == "constrained":
            sc = t.scenario
            pts = np.array([c.position for c in sc.constraints])
            ax.scatter(*pts.T, color="black", s=30, zorder=4, label="elastic-map via-points")
            ax.scatter(*np.array([sc.start, sc.goal]).T, facecolors="none", edgecolors="tab:blue", s=110, lw=1.5,
                       zorder=4, label="DMP start / goal")
        ax.plot(*X[0], "k>", ms=7, zorder=5)
        ax.set_title(f"{scenario} (Table II, {t.settings['demo_file'].split('/')[-1]} #{t.settings['demo_index']})",
                     fontsize=10)
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(fontsize=7, loc="best")
    fig.suptitle(f"Elastic map (N={t.settings['n_nodes']}, lambda={t.settings['lam']:g}, mu={t.settings['mu']:g}) "
                 f"vs DMP ({t.settings['n_basis']} basis functions); > marks the demo's start\nmade by `{command}`",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_box_grid(g: cmp.BoxGrid, path: Path, command: str, per_row: int = 5) -> None:
    plt = _pyplot()
    rows = int(np.ceil(len(g.tunings) / per_row))
    fig, axes = plt.subplots(rows, per_row, figsize=(3.0 * per_row, 3.0 * rows), squeeze=False)
    X = g.demos[0].positions
    C = X[g.corners[0]]
    for ax in axes.flat:
        ax.set_axis_off()
    for ax, tun in zip(axes.flat, g.tunings):
        ax.set_axis_on()
        ax.plot(*X.T, color="0.65", lw=3)
        colour = "tab:blue" if tun.method == "dmp" else "tab:red"
        ax.plot(*tun.curve.T, color=colour, lw=1.2)
        ax.scatter(*C.T, marker="x", color="black", s=30, zorder=4)
        ax.set_title(f"{tun.label}\ncorners {tun.mean_corner:.4f}, Fréchet {tun.frechet[0]:.3f}", fontsize=7.5)
        ax.set_aspect("equal", adjustable="datalim")
        ax.tick_params(labelsize=6)
    fig.suptitle("Fig. 11: DMP tunings (blue, 20 basis functions) vs elastic-map tunings (red, N=100) on box.h5 #0; "
                 "x = corners, 'corners' = mean distance of the 3 corners to the reproduction\n"
                 f"made by `{command}`", fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(path, dpi=90)
    plt.close(fig)


def survey(files: list[Path], args: argparse.Namespace) -> tuple[list, np.ndarray]:
    """Table II on demo ``args.demo`` of every writing file, same settings."""
    out = []
    for f in tqdm(files, desc="Table II on every writing file", unit="file"):
        out.append((f.stem, cmp.table2(f, args.demo, **_settings(args))))
    agree = np.zeros((3, 2), dtype=int)
    for _, t in out:
        agree += ((t.raw[:, [0, 2]] < t.raw[:, [1, 3]]) == PUBLISHED_EM_BETTER)
    return out, agree


def _settings(args: argparse.Namespace) -> dict:
    return dict(n_nodes=args.nodes, lam=args.lam, mu=args.mu, n_basis=args.basis, K=args.K, D=args.D,
                start_offset=tuple(args.start_offset), goal_offset=tuple(args.goal_offset), via=not args.no_via,
                scope=args.scope, sampling=args.sampling)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--demo-file", default=str(DEFAULT_DEMO), help="writing .h5 file for Table II")
    ap.add_argument("--demo", type=int, default=0, help="demonstration index in the file")
    ap.add_argument("--box-file", default=str(DEFAULT_BOX), help="writing .h5 file of the Fig. 11 grid")
    ap.add_argument("--nodes", type=int, default=100, help="N, also the number of DMP samples")
    ap.add_argument("--lam", type=float, default=0.01, help="elastic-map stretching (Table II)")
    ap.add_argument("--mu", type=float, default=0.001, help="elastic-map bending (Table II)")
    ap.add_argument("--basis", type=int, default=20, help="DMP basis functions per dimension")
    ap.add_argument("--K", type=float, default=50.0, help="DMP spring constant (Table II)")
    ap.add_argument("--D", type=float, default=None, help="DMP damping (Table II); default K/4")
    ap.add_argument("--start-offset", type=float, nargs=2, default=(-0.1, 0.1),
                    help="constrained start = demo start + this x bounding-box diagonal")
    ap.add_argument("--goal-offset", type=float, nargs=2, default=(0.1, -0.1),
                    help="constrained goal = demo goal + this x bounding-box diagonal")
    ap.add_argument("--no-via", action="store_true", help="constrained elastic map without the middle via-point")
    ap.add_argument("--scope", default="table", choices=["table", "scenario"],
                    help="normalise each metric row over the whole table or within each scenario")
    ap.add_argument("--sampling", default="time", choices=list(cmp.SAMPLINGS),
                    help="DMP reproductions as N instants equally spaced in time, or resampled to N points "
                         "equally spaced in arc length (the other one is reported as a check)")
    ap.add_argument("--no-survey", action="store_true", help="skip Table II on every writing file")
    ap.add_argument("--out", default="paper_figures")
    args = ap.parse_args()
    command = _command()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    with threadpool_limits(limits=1):
        t = cmp.table2(args.demo_file, args.demo, **_settings(args))
        files = sorted(Path(args.demo_file).parent.glob("*.h5"))
        rows, agree = ([], None) if args.no_survey else survey(files, args)
        other = [x for x in cmp.SAMPLINGS if x != args.sampling][0]
        t_other = cmp.table2(args.demo_file, args.demo, **{**_settings(args), "sampling": other})
        g = cmp.box_grid(args.box_file, n_nodes=args.nodes, n_basis=args.basis, sampling=args.sampling, progress=True)
        g_other = cmp.box_grid(args.box_file, n_nodes=args.nodes, n_basis=args.basis, sampling=other,
                                 progress=True)
    elapsed = time.perf_counter() - t_start
    plot_table2(t, out / "dmp_comparison.png", command)
    plot_box_grid(g, out / "box_tunings.png", command)
    text = table2_markdown(t, t_other, rows, agree, args, command, elapsed)
    text += box_markdown(g, g_other, args)
    (out / "table2.md").write_text("\n".join(text))
    print("\n".join(text))


SAMPLING_TEXT = {"time": "at N instants equally spaced in time (its natural output)",
                 "arclength": "at the demonstration's T time steps, resampled to N points equally spaced in arc length"}


def table2_markdown(t: cmp.Table2, t_other: cmp.Table2, rows: list, agree, args, command: str,
                    elapsed: float) -> list[str]:
    s, e = t.settings, t.errors
    name = Path(s["demo_file"]).name
    text = ["# Table II and Figs. 10-11: elastic maps vs DMPs on 2-D writing", "",
            f"Made by `{command}` in {elapsed:.1f} s (BLAS pinned to one thread). The same command wrote "
            "`dmp_comparison.png` (Fig. 10 style) and `box_tunings.png` (Fig. 11 style).", "",
            "## Settings", "",
            f"- Demonstration: `{name}`, normalised demo #{s['demo_index']} (1000 samples, dimensionless "
            "coordinates). The paper's own writing demonstration was not published; the default is one of the ten "
            "2-D writing drawings in `../shared/data/writing`, `alt_a.h5` (a handwritten letter \"a\", the first file "
            "of the folder). Table II on all ten files is below.",
            f"- Elastic map: N = {s['n_nodes']}, lambda = {s['lam']:g}, mu = {s['mu']:g}, distance-based init, "
            "curvature weights. The paper does not state lambda and mu for this experiment; these are the values of "
            "its Table I, where this init/weight combination was chosen.",
            f"- DMP: Pastor et al. 2009 via movement_primitives, {s['n_basis']} basis functions, K = {s['K']:g}, "
            f"D = {s['D']:g} (the authors' usual K = 50, D = K/4), taken {SAMPLING_TEXT[s['sampling']]} "
            f"(N = {s['n_nodes']}, as many points as the map has nodes).",
            "- Unconstrained: both reproduce the demonstration from its own start to its own end.",
            f"- Constrained (Fig. 10 right: the text only says \"with constraints\"): the start is moved by "
            f"{tuple(s['start_offset'])} x the bounding-box diagonal ({_fmt(e['start shift'])}) and the goal by "
            f"{tuple(s['goal_offset'])} x it ({_fmt(e['goal shift'])}). The elastic map gets them as hard "
            "via-points on nodes 0 and N-1" + (", plus a hard via-point through the demonstration's sample at half "
                                               "its arc length (the reproduction must still pass the middle of the "
                                               "letter), on the nearest free node of the initial map"
                                               if s["via"] else "") + "; kkt M-step solver. The DMP gets the new "
            "start and goal, which is all a DMP can take.",
            "- Metrics against the demonstration: discrete Fréchet, angular dissimilarity, total jerk (2022 code "
            "stencil, about 8 x path length). Normalisation: "
            + ("each metric row divided by its maximum over all four cells. This matches the published pattern "
               "(one 1.00 per row, none among the unconstrained cells); per-scenario maxima (`--scope scenario`) "
               "would put a 1.00 into each scenario." if t.scope == "table" else
               "each metric row divided by its maximum within each scenario (`--scope scenario`); the published "
               "table has no 1.00 among its unconstrained cells, so it was normalised over the whole table."), "",
            "## Table II: ours (published)", "", t.markdown(), "",
            "Raw values (Fréchet in the drawing's normalised units, angular dimensionless, jerk = stencil sum):", "",
            t.markdown(raw=True), "",
            f"With the DMP taken {SAMPLING_TEXT[t_other.settings['sampling']]} (`--sampling "
            f"{t_other.settings['sampling']}`) instead:", "", t_other.markdown(), "",
            f"Constraint errors: elastic-map hard via-points {e['elastic map via-points']:.1e} (max over the "
            f"{len(t.scenario.constraints)} via-points); DMP start {e['dmp start (constrained)']:.1e}; the DMP ends "
            f"{_fmt(e['dmp goal (constrained)'])} from its new goal "
            f"({e['dmp goal (constrained)'] / e['goal shift']:.0%} "
            f"of the goal shift; {_fmt(e['dmp goal (unconstrained)'])} from the demo's goal unconstrained): at t = tau "
            "its transformation system is still moving; integrated on to 3 tau it ends "
            f"{_fmt(e['dmp goal at 3 tau (constrained)'])} from the new goal.", ""]
    diff = t.difference()
    tie = np.isclose(t.raw[0, 2], t.raw[0, 3], rtol=1e-6)
    em_loses_angular = t.raw[1, 0] > t.raw[1, 1]
    text += ["## Where ours differ from the published numbers, and why", "",
             f"Largest |ours - published| over the 12 cells: {np.abs(diff).max():.2f}.", "",
             "- The demonstration is not the paper's (unpublished), so no cell can be expected to agree; "
             "what can be compared is the pattern (which method is smaller in each row and scenario).",
             "- Constrained Fréchet: both methods meet the new start and goal, so both Fréchet distances are at "
             f"least the larger endpoint shift ({_fmt(max(e['start shift'], e['goal shift']))}). Here "
             + ("both are equal to it (1.00 / 1.00): neither deforms the drawing by more than the endpoint shift, "
                "so this row cannot separate them. If the paper's two methods met the same new end points, its "
                "0.72 vs 1.00 means that its DMP deformed the drawing by more than the end points moved." if tie
                else f"the elastic map's is {t.raw[0, 2]:.4f} and the DMP's {t.raw[0, 3]:.4f}."),
             "- Elastic maps deform the drawing only near a moved constraint (the data still pulls every other node "
             "onto the demonstration), with a sharp bend where the map leaves the data for the new start or goal; a "
             "DMP spreads the start/goal change over the whole movement. The sharp bends cost the elastic map on the "
             "angular metric in the constrained scenario"
             + (", as in the paper (published 1.00 vs 0.56)." if t.raw[1, 2] > t.raw[1, 3] else
                "; here the DMP's is larger still, unlike in the paper."),
             ("- Unconstrained angular: on this drawing the DMP follows the direction of the stroke better than the "
              f"map ({t.raw[1, 1]:.4f} vs {t.raw[1, 0]:.4f}), unlike in the paper; the cell depends on the drawing "
              "(see the ten files below)." if em_loses_angular else
              f"- Unconstrained angular: the map follows the stroke direction better ({t.raw[1, 0]:.4f} vs "
              f"{t.raw[1, 1]:.4f}), as in the paper."),
             "- The jerk row (about 8 x path length) differs little between methods, as in the paper.",
             "- The sampling of the DMP changes the angular cells most (compare the two tables above); the paper "
             "does not say how its DMP reproduction was sampled.", ""]
    if rows:
        text += [f"## Table II on every writing file (demo #{args.demo}, same settings)", "",
                 "Cells: EM unconstrained / DMP unconstrained / EM constrained / DMP constrained, normalised as above.",
                 "", "| file | Fréchet | Angular | Jerk |", "|---|---|---|---|"]
        for stem, tt in rows:
            text.append(f"| {stem} | " + " | ".join(" / ".join(f"{v:.2f}" for v in tt.cells[i]) for i in range(3))
                        + " |")
        med = np.median(np.stack([tt.cells for _, tt in rows]), axis=0)
        text.append("| **median** | " + " | ".join(" / ".join(f"{v:.2f}" for v in med[i]) for i in range(3)) + " |")
        text.append("| published | " + " | ".join(" / ".join(f"{v:.2f}" for v in cmp.PUBLISHED_TABLE2[i])
                                                   for i in range(3)) + " |")
        n = len(rows)
        text += ["", f"Files (of {n}) where elastic map vs DMP is ordered as in the paper "
                 "(published: the map is smaller in every cell except constrained angular):", "",
                 "| metric | unconstrained | constrained |", "|---|---|---|"]
        for i, m in enumerate(cmp.METRICS):
            text.append(f"| {cmp.METRIC_LABELS[m]} | {agree[i, 0]} / {n} | {agree[i, 1]} / {n} |")
        text += ["", "A tie (equal raw values, e.g. both constrained Fréchet distances equal to the endpoint shift) "
                 "counts as the map not being smaller.", ""]
    return text


def _corner_speed_ratio(g: cmp.BoxGrid) -> tuple[float, float]:
    """Pen speed at the corners relative to the median speed of the drawing: (mean, max) over all corners."""
    ratios = []
    for d, idx in zip(g.demos, g.corners):
        v = np.linalg.norm(np.gradient(d.positions, d.times, axis=0), axis=1)
        ratios.extend(v[idx] / np.median(v))
    return float(np.mean(ratios)), float(np.max(ratios))


def fr_sentence(em_best: cmp.Tuning, dmp_best: cmp.Tuning, dmp_best_other: cmp.Tuning, other: str) -> str:
    em_v, dmp_v, dmp_o = (float(np.mean(u.frechet)) for u in (em_best, dmp_best, dmp_best_other))
    text = (f"- By the Fréchet distance to the whole drawing (mean over the demos), the best map ({em_best.label}, "
            f"{em_v:.4f}) is {'closer than' if em_v < dmp_v else 'not closer than'} the best DMP ({dmp_best.label}, "
            f"{dmp_v:.4f}). With the DMPs sampled by {other} the best DMP ({dmp_best_other.label}) has {dmp_o:.4f}")
    if (em_v < dmp_v) != (em_v < dmp_o):
        text += (", so this ordering comes from how the DMP's curve is sampled (sparse where the pen is fast), "
                 "not from its shape.")
    else:
        text += ", the same ordering."
    return text


def box_markdown(g: cmp.BoxGrid, g_other: cmp.BoxGrid, args) -> list[str]:
    em_small = g.find("elastic map", lam=1e-4, mu=1e-5)
    em_best = min(g.by_method("elastic map"), key=lambda u: u.mean_corner_all)
    dmp_usual = g.find("dmp", K=50.0, D=12.5)
    dmps = g.by_method("dmp")
    # "rounds the corners": mean corner distance more than twice the small-lambda map's
    farther = [u.label for u in dmps if u.mean_corner_all > 2 * em_small.mean_corner_all]
    closer = [u for u in dmps if u.mean_corner_all <= 2 * em_small.mean_corner_all]
    dmp_best = min(dmps, key=lambda u: u.mean_corner_all)
    dmp_best_fr = min(dmps, key=lambda u: np.mean(u.frechet))
    em_best_fr = min(g.by_method("elastic map"), key=lambda u: np.mean(u.frechet))
    other = g_other.settings["sampling"]
    ratio_mean, ratio_max = _corner_speed_ratio(g)
    table = g.markdown().split("\n")
    table[0] += f" corner mean / Fréchet mean ({len(g.demos)} demos), DMP sampled by {other} |"
    table[1] += "---|"
    for k, (a, b) in enumerate(zip(g.tunings, g_other.tunings)):
        table[k + 2] += f" {b.mean_corner_all:.4f} / {np.mean(b.frechet):.4f} |"
    text = ["## Figs. 10-11: tunings on the box drawing, and keeping the corners", "",
            f"`{Path(args.box_file).name}`, all {len(g.demos)} normalised demos (the figure shows #0). DMPs with 20 "
            f"basis functions taken {SAMPLING_TEXT[g.settings['sampling']]}, N = 100; elastic maps with N = 100, "
            "distance init, curvature weights. Corners: the 3 interior corners of each drawing (largest turning "
            "angle over +-2 % of the arc length, at least 10 % apart, not within 5 % of either end: the box starts "
            "and ends at its fourth corner, which every method meets by construction). Corner distance: Euclidean "
            "distance of a corner to the reproduction polyline, in the drawing's normalised units (the box is about "
            "0.5 wide). The last column repeats the two means with the DMPs sampled the other way.", "",
            *table, "",
            "What this shows:", "",
            f"- Elastic maps can be tuned to keep or to round the corners: small lambda, mu (1e-4, 1e-5) come within "
            f"{em_small.mean_corner_all:.4f} of the corners on average, lambda = 1 stays "
            f"{g.find('elastic map', lam=1.0, mu=0.1).mean_corner_all:.4f} "
            "away (rounded corners, and the map's open ends pull in).",
            f"- The DMP at the authors' usual gains (K = 50, D = K/4) rounds the corners and drifts from the drawing: "
            f"mean corner distance {dmp_usual.mean_corner_all:.4f}, "
            f"{dmp_usual.mean_corner_all / em_small.mean_corner_all:.0f} x the small-lambda map's. Counting a tuning "
            "as "
            "rounding the corners when its mean corner distance is more than twice the small-lambda map's, the "
            f"paper's claim holds for {len(farther)} of the {len(dmps)} DMP tunings: " + ", ".join(farther) + ".",
            ("- The claim that *no* DMP tuning keeps the corners does not hold on this data: "
             + ", ".join(f"{u.label} ({u.mean_corner_all:.4f})" for u in closer)
             + f" come within twice the small-lambda map's distance or closer (closest DMP: {dmp_best.label}, "
             f"{dmp_best.mean_corner_all:.4f}; closest map: {em_best.label}, {em_best.mean_corner_all:.4f}). The "
             f"hand-drawn box slows down at its corners (pen speed there {ratio_mean:.2f} x the drawing's median speed "
             f"on average, at most {ratio_max:.2f} x), so each coordinate is a smooth function of time through a "
             "corner and a stiff DMP tracks it." if closer else
             "- No DMP tuning of the grid comes within twice the small-lambda map's corner distance."),
            fr_sentence(em_best_fr, dmp_best_fr, min(g_other.by_method("dmp"), key=lambda u: np.mean(u.frechet)),
                        other), ""]
    return text


if __name__ == "__main__":
    main()
