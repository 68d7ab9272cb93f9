"""Table II and Figs. 10-11 of the paper: elastic maps against DMPs on 2-D writing demonstrations.

    python experiments/dmp_comparison.py [--demo-file ../shared/data/writing/eel.h5] [--out paper_figures]
                                         [--format pdf,png]

Table II: demo 0 of ``eel.h5`` (the authors' writing demo kept at the top of their data folder, most
likely the paper's) reproduced by an elastic map (N = 100, lambda = 0.01, mu = 0.001, distance init,
curvature weights) and by the paper's DMP (Pastor et al. 2009 improved form, 20 LWR kernels, K = 50,
D = K/4, rolled out at the demo's 1000 samples: :class:`elmap_cvx.baselines.PastorDMP`), unconstrained
and in our constrained scenario (new start and goal moved by 10 % of the drawing's bounding-box
diagonal; the elastic map also passes a hard via-point at half the arc length). Also: the same table
with the DMP resampled to N = 100 points, with the movement_primitives DMP, on ``alt_a.h5``, and on
every writing file; the Fig. 11 grid on ``box.h5`` (both DMP formulations over K = 25..5000 against
elastic-map lambda, mu) with the distance of each reproduction to the box's corners. Writes
``table2.md``, ``dmp_comparison.{pdf,png}``, ``box_tunings.{pdf,png}`` and ``timings/dmp_comparison.json``.
The computations are in :mod:`elmap_cvx.paper.comparisons`.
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

from elmap_cvx.core import compiled
from elmap_cvx.paper import box_tunings as bt
from elmap_cvx.paper import comparisons as cmp
from elmap_cvx.paper import provenance, timings
from elmap_cvx.paper.figures import DEFAULT_FORMATS, check_formats, save_figure, style
from elmap_cvx.plotting import _pyplot

WRITING = Path(__file__).resolve().parents[2] / "shared" / "data" / "writing"
DEFAULT_DEMO = WRITING / "eel.h5"
SECOND_DEMO = WRITING / "alt_a.h5"
DEFAULT_BOX = WRITING / "box.h5"
# published orderings of elastic map vs DMP: True where the elastic map's value is the smaller one
PUBLISHED_EM_BETTER = cmp.PUBLISHED_TABLE2[:, [0, 2]] < cmp.PUBLISHED_TABLE2[:, [1, 3]]
#: the authors' 2022 code on eel.h5 #0, unconstrained (paper_facts.md): (Fréchet, angular, jerk)
AUTHORS_EEL = {"elastic map": (0.0122, 0.0097, 12.05), "dmp": (0.0336, 0.2152, 12.03)}
#: tunings drawn in Fig. 11 (the table has them all): K with D = K/4, and (lambda, mu)
FIG11_K = (50.0, 500.0, 5000.0)
FIG11_EM = ((1e-4, 1e-5), (1e-2, 1e-3), (1.0, 0.1))
COLOURS = {"elastic map": "tab:red", "pastor-dmp": "tab:blue", "dmp": "tab:orange"}


def _command() -> str:
    return "python experiments/dmp_comparison.py" + "".join(" " + shlex.quote(a) for a in sys.argv[1:])


def _fmt(x: float) -> str:
    return f"{x:.2e}" if x and abs(x) < 1e-3 else f"{x:.4f}"


# --------------------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------------------


def plot_table2(t: cmp.Table2, t_lib: cmp.Table2, stem: Path, command: str, formats) -> list[Path]:
    """Fig. 10: unconstrained and constrained reproductions of the demo by the map and both DMPs."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(7.2, 3.6))
    X = t.demo.positions
    for ax, scenario in zip(axes, ("unconstrained", "constrained")):
        ax.plot(*X.T, color="0.7", lw=3.5, label="demonstration", zorder=1)
        ax.plot(*t.curves[(scenario, "dmp")].T, color=COLOURS["pastor-dmp"], lw=1.4,
                label=f"DMP, paper's (K={t.settings['K']:g}, D={t.settings['D']:g})", zorder=2)
        ax.plot(*t_lib.curves[(scenario, "dmp")].T, color=COLOURS["dmp"], lw=1.2, ls="--",
                label="DMP, movement_primitives", zorder=2)
        ax.plot(*t.curves[(scenario, "elastic map")].T, ".-", color=COLOURS["elastic map"], lw=1.2, ms=2.5,
                label=f"elastic map (N={t.settings['n_nodes']})", zorder=3)
        if scenario == "constrained":
            sc = t.scenario
            pts = np.array([c.position for c in sc.constraints])
            ax.scatter(*pts.T, color="black", s=22, zorder=4, label="map via-points (hard)")
            ax.scatter(*np.array([sc.start, sc.goal]).T, facecolors="none", edgecolors="tab:blue", s=90, lw=1.2,
                       zorder=4, label="DMP start / goal")
        ax.plot(*X[0], "k>", ms=6, zorder=5, label="demo start")
        ax.set_title(scenario)
        ax.set_xlabel("x [normalised units]")
        ax.set_ylabel("y [normalised units]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.invert_yaxis()  # screen coordinates: y grows downwards
    h, lab = axes[1].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=3, frameon=False)
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    paths = save_figure(fig, stem, formats, command=command, title="Table II / Fig. 10: elastic map vs DMPs")
    plt.close(fig)
    return paths


def plot_box_grid(g: bt.BoxGrid, stem: Path, command: str, formats) -> list[Path]:
    """Fig. 11: a row per method (paper's DMP, movement_primitives DMP, elastic map), three tunings each."""
    plt = _pyplot()
    rows = [("pastor-dmp", [g.find("pastor-dmp", K=K, D=K / 4) for K in FIG11_K]),
            ("dmp", [g.find("dmp", K=K, D=K / 4) for K in FIG11_K]),
            ("elastic map", [g.find("elastic map", lam=a, mu=b) for a, b in FIG11_EM])]
    fig, axes = plt.subplots(3, 3, figsize=(7.2, 7.4), sharex=True, sharey=True)
    X = g.demos[0].positions
    C = X[g.corners[0]]
    names = {"pastor-dmp": "DMP (paper's)", "dmp": "DMP (movement_primitives)", "elastic map": "elastic map"}
    for r, (method, tuns) in enumerate(rows):
        for c, tun in enumerate(tuns):
            ax = axes[r, c]
            ax.plot(*X.T, color="0.7", lw=3, label="demonstration")
            ax.plot(*tun.curve.T, color=COLOURS[method], lw=1.2, label=names[method])
            ax.scatter(*C.T, marker="x", color="black", s=28, zorder=4, label="corners")
            p = tun.params
            what = f"K={p['K']:g}, D=K/4" if method != "elastic map" else f"λ={p['lam']:g}, μ={p['mu']:g}"
            ax.set_title(f"{names[method]}\n{what}: corners {tun.mean_corner_all:.4f}", fontsize=8)
            ax.set_aspect("equal", adjustable="box")
            if r == 2:
                ax.set_xlabel("x [normalised]")
            if c == 0:
                ax.set_ylabel("y [normalised]")
    axes[0, 0].invert_yaxis()
    handles = [axes[r, 0].get_legend_handles_labels() for r in range(3)]
    h = [handles[0][0][0], handles[0][0][2]] + [handles[r][0][1] for r in range(3)]
    lab = [handles[0][1][0], handles[0][1][2]] + [handles[r][1][1] for r in range(3)]
    fig.legend(h, lab, loc="lower center", ncol=5, frameon=False, fontsize=7.5)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    paths = save_figure(fig, stem, formats, command=command, title="Fig. 11: tunings on the box drawing")
    plt.close(fig)
    return paths


# --------------------------------------------------------------------------------------------------
# computations
# --------------------------------------------------------------------------------------------------


def _settings(args: argparse.Namespace) -> dict:
    return dict(n_nodes=args.nodes, lam=args.lam, mu=args.mu, n_basis=args.basis, K=args.K, D=args.D,
                start_offset=tuple(args.start_offset), goal_offset=tuple(args.goal_offset), via=not args.no_via,
                scope=args.scope, sampling=args.sampling)


def survey(files: list[Path], args: argparse.Namespace) -> tuple[list, np.ndarray]:
    """Table II on demo ``args.demo`` of every writing file, same settings."""
    out = []
    for f in tqdm(files, desc="Table II on every writing file", unit="file"):
        out.append((f.stem, cmp.table2(f, args.demo, **_settings(args))))
    agree = np.zeros((3, 2), dtype=int)
    for _, t in out:
        agree += ((t.raw[:, [0, 2]] < t.raw[:, [1, 3]]) == PUBLISHED_EM_BETTER)
    return out, agree


#: constrained scenarios tried (labelled): (name, start offset, goal offset, middle via-point) x bounding-box diagonal
SCENARIOS = tuple((f"start and goal moved {100 * f:g} %" + (" + middle via-point" if via else ""), (-f, f), (f, -f), via)
                  for f in (0.02, 0.05, 0.1, 0.2) for via in (True, False)) + (
    ("goal moved 10 % + middle via-point", (0.0, 0.0), (0.1, -0.1), True),
    ("start moved 10 % + middle via-point", (-0.1, 0.1), (0.0, 0.0), True))


def scenario_sweep(args: argparse.Namespace) -> list:
    """The constrained half of Table II under each scenario of SCENARIOS, the DMP native and resampled."""
    out = []
    for name, so, go, via in SCENARIOS:
        for sampling in ("native", "time"):
            opts = {**_settings(args), "start_offset": so, "goal_offset": go, "via": via, "sampling": sampling}
            out.append((name, sampling, cmp.table2(args.demo_file, args.demo, **opts)))
    return out


def scenario_markdown(scen: list, name: str) -> list[str]:
    pub = PUBLISHED_EM_BETTER[:, 1]
    lines = [f"## The constrained half under other scenarios (labelled exploration, `{name}`)", "",
             "The paper's constrained environment is unknown, so the constrained half was recomputed for a family of "
             "scenarios (end points moved by a fraction of the bounding-box diagonal, with or without the middle "
             "via-point, or only one end moved), with the DMP at its native rollout and resampled to N = 100. Raw "
             "values, elastic map / DMP; last column: how many of the three orderings (map smaller?) agree with the "
             "published ones (Fréchet: map smaller, angular: DMP smaller, jerk: map smaller).", "",
             "| scenario | DMP sampling | Fréchet | Angular | Jerk | orderings as published |", "|---|---|---|---|---|---|"]
    best = 0
    for sc_name, sampling, t in scen:
        better = t.raw[:, 2] < t.raw[:, 3]
        agree = int((better == pub).sum())
        best = max(best, agree)
        lines.append(f"| {sc_name} | {sampling} | " + " | ".join(f"{t.raw[i, 2]:.4g} / {t.raw[i, 3]:.4g}" for i in range(3))
                     + f" | {agree} / 3 |")
    n = len(scen)
    jerk_em = sum(t.raw[2, 2] > t.raw[2, 3] for *_, t in scen)
    ang_dmp = sum(t.raw[1, 3] > t.raw[1, 2] for *_, t in scen)
    fr_tie = sum(np.isclose(t.raw[0, 2], t.raw[0, 3], rtol=1e-6) for *_, t in scen)
    lines += ["", f"At most {best} of the 3 published orderings hold in any of these {n} cases. The map's jerk sum is "
              f"the larger in {jerk_em} of {n} (it bends sharply to reach the moved end points, the DMP spreads the "
              f"change), the DMP's angular dissimilarity the larger in {ang_dmp} of {n} (published: the map's jerk "
              "smaller, the DMP's angular smaller), and the two Fréchet distances are equal, set by the end-point "
              f"shift, in {fr_tie} of {n}. The published constrained column is not reproduced by any scenario of this "
              "family.", ""]
    return lines


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--demo-file", default=str(DEFAULT_DEMO), help="writing .h5 file for Table II")
    ap.add_argument("--second-file", default=str(SECOND_DEMO), help="writing .h5 file for the second Table II")
    ap.add_argument("--demo", type=int, default=0, help="demonstration index in the file")
    ap.add_argument("--box-file", default=str(DEFAULT_BOX), help="writing .h5 file of the Fig. 11 grid")
    ap.add_argument("--nodes", type=int, default=100, help="N (the resampled DMP has N points too)")
    ap.add_argument("--lam", type=float, default=0.01, help="elastic-map stretching (Table II)")
    ap.add_argument("--mu", type=float, default=0.001, help="elastic-map bending (Table II)")
    ap.add_argument("--basis", type=int, default=20, help="DMP kernels per dimension")
    ap.add_argument("--K", type=float, default=50.0, help="DMP spring constant (Table II)")
    ap.add_argument("--D", type=float, default=None, help="DMP damping (Table II); default K/4")
    ap.add_argument("--start-offset", type=float, nargs=2, default=(-0.1, 0.1),
                    help="constrained start = demo start + this x bounding-box diagonal")
    ap.add_argument("--goal-offset", type=float, nargs=2, default=(0.1, -0.1),
                    help="constrained goal = demo goal + this x bounding-box diagonal")
    ap.add_argument("--no-via", action="store_true", help="constrained elastic map without the middle via-point")
    ap.add_argument("--scope", default="table", choices=["table", "scenario"],
                    help="normalise each metric row over the whole table or within each scenario")
    ap.add_argument("--sampling", default="native", choices=list(cmp.SAMPLINGS),
                    help="DMP reproductions at their native rollout (the demo's samples), at N instants equally "
                         "spaced in time, or resampled to N points equally spaced in arc length")
    ap.add_argument("--no-survey", action="store_true", help="skip Table II on every writing file")
    ap.add_argument("--format", default=",".join(DEFAULT_FORMATS), help="figure formats, e.g. pdf,png,svg")
    ap.add_argument("--out", default="paper_figures")
    args = ap.parse_args(argv)
    formats = check_formats(args.format)
    command = _command()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    seconds = {}
    compiled.warm_up()  # the timed fits must not include loading the compiled kernels
    with threadpool_limits(limits=1):
        t0 = time.perf_counter()
        t = cmp.table2(args.demo_file, args.demo, **_settings(args))
        resampled = "time" if args.sampling == "native" else "native"
        t_res = cmp.table2(args.demo_file, args.demo, **{**_settings(args), "sampling": resampled})
        t_lib = cmp.table2(args.demo_file, args.demo, dmp="dmp", **_settings(args))
        t_alt = cmp.table2(args.second_file, args.demo, **_settings(args))
        t_alt_lib = cmp.table2(args.second_file, args.demo, dmp="dmp", **_settings(args))
        scen = scenario_sweep(args)
        seconds["Table II variants"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        files = sorted(Path(args.demo_file).parent.glob("*.h5"))
        rows, agree = ([], None) if args.no_survey else survey(files, args)
        seconds["survey of the writing files"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        g = bt.box_grid(args.box_file, n_nodes=args.nodes, n_basis=args.basis, progress=True)
        seconds["box grid"] = time.perf_counter() - t0
    style()
    plot_table2(t, t_lib, out / "dmp_comparison", command, formats)
    plot_box_grid(g, out / "box_tunings", command, formats)
    text = table2_markdown(t, t_res, t_lib, t_alt, t_alt_lib, rows, agree, args, command)
    text += scenario_markdown(scen, Path(args.demo_file).name)
    text += box_markdown(g, args)
    text.append(provenance.markdown(command))
    (out / "table2.md").write_text("\n".join(text))
    timings.write(out, "dmp_comparison", seconds, command)
    print("\n".join(text))


# --------------------------------------------------------------------------------------------------
# Markdown
# --------------------------------------------------------------------------------------------------


SAMPLING_TEXT = {"native": "at its native rollout (forward Euler at the demonstration's 1000 samples)",
                 "time": "resampled to N = 100 instants equally spaced in time",
                 "arclength": "resampled to N = 100 points equally spaced in arc length"}


def _raw_with_authors(t: cmp.Table2) -> str:
    header = ["Metric", "Elastic Maps (unc.)", "authors' code", "DMP (unc.)", "authors' code",
              "Elastic Maps (con.)", "DMP (con.)"]
    rows = []
    for i, m in enumerate(cmp.METRICS):
        rows.append([cmp.METRIC_LABELS[m], f"{t.raw[i, 0]:.4g}", f"{AUTHORS_EEL['elastic map'][i]:.4g}",
                     f"{t.raw[i, 1]:.4g}", f"{AUTHORS_EEL['dmp'][i]:.4g}", f"{t.raw[i, 2]:.4g}", f"{t.raw[i, 3]:.4g}"])
    return cmp._markdown_table(header, rows)


def table2_markdown(t: cmp.Table2, t_res: cmp.Table2, t_lib: cmp.Table2, t_alt: cmp.Table2, t_alt_lib: cmp.Table2,
                    rows: list, agree, args, command: str) -> list[str]:
    s, e = t.settings, t.errors
    name = Path(s["demo_file"]).name
    is_eel = name == "eel.h5" and s["demo_index"] == 0
    text = ["# Table II and Figs. 10-11: elastic maps vs DMPs on 2-D writing", "",
            f"Made by `{command}` (BLAS pinned to one thread; times in `timings/dmp_comparison.json`). The same "
            "command wrote `dmp_comparison.pdf/.png` (Fig. 10 style) and `box_tunings.pdf/.png` (Fig. 11 style).", "",
            "## Settings", "",
            f"- Demonstration: `{name}`, normalised demo #{s['demo_index']} (1000 samples, dimensionless "
            "coordinates). `eel.h5` is one of the authors' ten writing demos and the one also kept at the top of "
            "their data folder, most likely the paper's Table II demo (an inference: the paper does not name it). "
            f"A second table on `{Path(t_alt.settings['demo_file']).name}` and Table II on all ten files follow.",
            f"- Elastic map: N = {s['n_nodes']}, lambda = {s['lam']:g}, mu = {s['mu']:g}, distance-based init, "
            "curvature weights (the paper states no lambda, mu here; these are its Table I values).",
            f"- DMP (the paper's): Pastor et al. 2009 improved form, {s['n_basis']} LWR kernels, K = {s['K']:g}, "
            f"D = {s['D']:g}, canonical cutoff 0.001, taken {SAMPLING_TEXT[s['sampling']]} "
            "(`elmap_cvx.baselines.PastorDMP`, our implementation of the authors' DMP). A second DMP row uses "
            "movement_primitives' DMP (same equations, weights by global least squares on its own basis).",
            "- Unconstrained: both reproduce the demonstration from its own start to its own end.",
            f"- Constrained (**our scenario**: the paper's constrained environment was not published): the start is "
            f"moved by {tuple(s['start_offset'])} x the bounding-box diagonal ({_fmt(e['start shift'])}) and the goal by "
            f"{tuple(s['goal_offset'])} x it ({_fmt(e['goal shift'])}). The elastic map gets them as hard "
            "via-points on nodes 0 and N-1" + (", plus a hard via-point through the demonstration's sample at half "
                                               "its arc length, on the nearest free node of the initial map"
                                               if s["via"] else "") + " (kkt M-step). The DMP gets the new "
            "start and goal, which is all a DMP can take.",
            "- Metrics against the demonstration: discrete Fréchet, angular dissimilarity, total jerk (2022 code "
            "stencil, about 8 x path length). Normalisation: "
            + ("each metric row divided by its maximum over all four cells (one 1.00 per row, as published)."
               if t.scope == "table" else "each metric row divided by its maximum within each scenario."), "",
            f"## Table II on `{name}`: ours (published)", "", t.markdown(), "",
            "Raw values (Fréchet in normalised units, angular dimensionless, jerk = stencil sum)"
            + (", with the authors' 2022 code on the same demo (paper_facts.md) beside ours:" if is_eel else ":"), "",
            _raw_with_authors(t) if is_eel else t.markdown(raw=True), "",
            f"The DMP {SAMPLING_TEXT[t_res.settings['sampling']]} instead:", "", t_res.markdown(), "",
            "With movement_primitives' DMP (native rollout) instead of the paper's:", "", t_lib.markdown(), "",
            f"Constraint errors: elastic-map hard via-points {e['elastic map via-points']:.1e} (max over the "
            f"{len(t.scenario.constraints)} via-points); DMP start {e['dmp start (constrained)']:.1e}; the DMP ends "
            f"{_fmt(e['dmp goal (constrained)'])} from its new goal ({e['dmp goal (constrained)'] / e['goal shift']:.0%} "
            f"of the goal shift; {_fmt(e['dmp goal (unconstrained)'])} from the demo's goal unconstrained): at t = tau "
            "its transformation system is still moving; integrated on to 3 tau it ends "
            f"{_fmt(e['dmp goal at 3 tau (constrained)'])} from the new goal.", ""]
    em_better = (t.raw[:, [0, 2]] < t.raw[:, [1, 3]])
    same = em_better == PUBLISHED_EM_BETTER
    diff = t.difference()
    text += ["## Where ours differ from the published numbers, and why", "",
             f"Ordering of elastic map vs DMP as published in {int(same.sum())} of 6 (metric, scenario) pairs "
             f"(unconstrained: {int(same[:, 0].sum())} of 3, constrained: {int(same[:, 1].sum())} of 3); largest "
             f"|ours - published| over the 12 cells {np.abs(diff).max():.2f}.", ""]
    if is_eel:
        text.append("- Unconstrained, our raw values agree with the authors' own code on this demo to within "
                    f"{max(abs(t.raw[i, j] / AUTHORS_EEL[k][i] - 1) for i in range(3) for j, k in ((0, 'elastic map'), (1, 'dmp'))):.1%} "
                    "(table above), so the unconstrained half is the paper's computation. The Fréchet ratio map / DMP "
                    f"is {t.raw[0, 0] / t.raw[0, 1]:.2f} (published 0.15 / 0.46 = 0.33).")
    text += [f"- Angular: the native DMP (1000 points) has {t.raw[1, 1]:.4f}, resampled to 100 points "
             f"{t_res.raw[1, 1]:.4f}: the dense rollout's tiny steps where the pen is slow point in noisy directions. "
             "The published 0.03 vs 0.20 is matched in order by the native rollout "
             f"(map {t.raw[1, 0]:.4f}).",
             "- Constrained: the scenario is ours, so these cells can only agree in pattern. Both methods meet the new "
             f"start and goal, so both Fréchet distances are at least the larger endpoint shift "
             f"({_fmt(max(e['start shift'], e['goal shift']))}); ours are {t.raw[0, 2]:.4f} (map) and "
             f"{t.raw[0, 3]:.4f} (DMP). The map bends sharply where it leaves the data for a moved end point, the DMP "
             "spreads the change over the whole movement: constrained angular map "
             f"{t.raw[1, 2]:.4f} vs DMP {t.raw[1, 3]:.4f} (published 1.00 vs 0.56, the map worse).",
             "- The jerk row (about 8 x path length) differs little between methods, as in the paper.", "",
             "![Fig. 10](dmp_comparison.png)", "",
             f"*Fig. 10 (ours): `{name}` #{s['demo_index']} (grey) reproduced by the elastic map (red, nodes as dots), "
             "the paper's DMP (blue) and movement_primitives' DMP (orange, dashed); right: our constrained scenario "
             "(black: the map's hard via-points; circles: the DMP's new start and goal). y grows downwards (screen "
             "coordinates).*", "",
             f"## Table II on `{Path(t_alt.settings['demo_file']).name}` (second table, same settings)", "",
             t_alt.markdown(), "", "Raw values:", "", t_alt.markdown(raw=True), "",
             "With movement_primitives' DMP:", "", t_alt_lib.markdown(), ""]
    if rows:
        text += [f"## Table II on every writing file (demo #{args.demo}, same settings, the paper's DMP)", "",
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
        text += ["", "A tie (equal raw values) counts as the map not being smaller.", ""]
    return text


def box_summary(g: bt.BoxGrid) -> dict:
    """Numbers of the Fig. 11 claim: best/worst mean corner distance per method and the small-lambda map's."""
    em_small = g.find("elastic map", lam=1e-4, mu=1e-5)
    out = {"em_small": em_small.mean_corner_all,
           "em_round": g.find("elastic map", lam=1.0, mu=0.1).mean_corner_all}
    for m in cmp.DMP_METHODS:
        tuns = g.by_method(m)
        best = min(tuns, key=lambda u: u.mean_corner_all)
        out[m] = dict(best=best.mean_corner_all, best_label=best.label,
                      worst=max(u.mean_corner_all for u in tuns),
                      K_range=(min(u.params["K"] for u in tuns), max(u.params["K"] for u in tuns)),
                      rounding=sum(u.mean_corner_all > 2 * em_small.mean_corner_all for u in tuns), n=len(tuns))
    return out


def box_markdown(g: bt.BoxGrid, args) -> list[str]:
    b = box_summary(g)
    p, lib = b["pastor-dmp"], b["dmp"]
    return ["## Figs. 10-11: tunings on the box drawing, and keeping the corners", "",
            f"`{Path(args.box_file).name}`, all {len(g.demos)} normalised demos (the figure shows #0). Both DMP "
            "formulations with 20 kernels / basis functions at their native rollout (1000 samples); elastic maps "
            "with N = 100, distance init, curvature weights. **Corner metric**: the 3 interior corners of each "
            "drawing (largest turning angle over +-2 % of the arc length, at least 10 % apart, not within 5 % of "
            "either end: the box starts and ends at its fourth corner, which every method meets by construction); "
            "corner distance = Euclidean distance of a corner to the reproduction polyline, in the drawing's "
            "normalised units (the box is about 0.5 wide), averaged over the corners.", "",
            g.markdown(), "",
            "What this shows:", "",
            f"- The paper's DMP rounds the corners at every stiffness tried (K = {p['K_range'][0]:g} to "
            f"{p['K_range'][1]:g}): its mean corner distance stays between {p['best']:.4f} and {p['worst']:.4f}, "
            f"{p['best'] / b['em_small']:.0f}-{p['worst'] / b['em_small']:.0f} x the small-lambda map's "
            f"({b['em_small']:.4f}); {p['rounding']} of its {p['n']} tunings are more than twice the map's. Stiffer "
            "is not closer: in the stiff limit x follows g - (g - x0) s + f(s), the 20-kernel regression of the "
            "drawing, which smooths the corners. **The paper's claim holds with the paper's DMP.**",
            f"- movement_primitives' DMP, a different regression of the same equations, does reach the corners "
            f"when stiff (best {lib['best_label']}: {lib['best']:.4f}; {lib['rounding']} of its {lib['n']} tunings "
            "round them). The two DMP formulations disagree on the corners; the earlier report's \"stiff DMPs keep "
            "the corners too\" came from this one.",
            f"- Elastic maps can keep or round the corners: lambda = 1e-4, mu = 1e-5 come within {b['em_small']:.4f}, "
            f"lambda = 1, mu = 0.1 stay {b['em_round']:.4f} away.", "",
            "![Fig. 11](box_tunings.png)", "",
            "*Fig. 11 (ours): rows: the paper's DMP, movement_primitives' DMP (K = 50, 500, 5000, D = K/4), elastic "
            "maps (lambda, mu as titled); grey: demonstration #0; x: its three interior corners; the number in each "
            "title is the mean corner distance over all 5 demos (normalised units).*", ""]


if __name__ == "__main__":
    main()
