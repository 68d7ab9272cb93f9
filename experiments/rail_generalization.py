"""RAIL pushing and reaching from new initial points (paper Sec. V-D, Fig. 9), hard and soft constraints.

    python experiments/rail_generalization.py [--data ../shared/data/rail] [--out paper_figures]
        [--scenarios pushing:2,pushing:3,reaching:2,reaching:3] [--users 1,2,3,4,5] [--held-out-user 10]
        [--shift 0.10] [--nodes 100] [--lam 0.01] [--mu 0.1]

A scenario is one slot of the RAIL user files (object position slot % 2, start region slot // 2) fitted
from several users' demonstrations of it; see ``elmap_cvx.paper.rail_experiment`` for why (each user file mixes
two object positions and three starts). Two scenarios per skill: both object positions, start region 1.
Each scenario is reproduced from two new starts (the mean start shifted 10 cm sideways; a held-out
user's start) with the demonstrated end point, as hard constraints (kkt M-step) and as the paper's soft
data points, with the paper's lambda = 0.01, mu = 0.1; and, as a labelled variant, with hard constraints at
settings that follow the demonstrations (``follow_demos_settings``: the smallest lambda, mu = 10 lambda, whose
unconstrained map is at most 1.1 x as long as the mean demo). Writes ``rail_generalization.{pdf,png}`` (one
3-D panel per scenario), ``rail_generalization.md`` and ``timings/rail_generalization.json``.
"""

from __future__ import annotations

import argparse
import shlex
import time
from pathlib import Path
from typing import Sequence

import numpy as np
from threadpoolctl import threadpool_limits
from tqdm import tqdm

from elmap_cvx.core import compiled
from elmap_cvx.paper import provenance, timings
from elmap_cvx.paper.figures import DEFAULT_FORMATS, check_formats, save_figure, style
from elmap_cvx.paper.rail_experiment import (DEFAULT_DATA, HELD_OUT_USER, PAPER_SETTINGS, SHIFT, TRAIN_USERS,
                                             VARIANT_LAMBDAS, VARIANT_MAX_RATIO, VARIANT_MU_RATIO, Scenario,
                                             distance_from_segment, run_scenario)
from elmap_cvx.plotting import _pyplot, draw_reproduction

DEFAULT_SCENARIOS = "pushing:2,pushing:3,reaching:2,reaching:3"
#: The authors' 2022 EM (their unlicensed code, run in a scratch folder outside this repository on the same
#: scenarios: users 1-5, N = 100, distance init, per-demo curvature weights interleaved, lambda = 0.01,
#: mu = 0.1): unconstrained path length / mean demo's, and the soft map's largest distance [m] from the
#: straight line between its two constraint points (shifted start, demonstrated end).
AUTHORS_RAIL = {"pushing, object A, start region 1": (2.155, 4.82e-05),
                "pushing, object B, start region 1": (1.141, 3.65e-05),
                "reaching, object A, start region 1": (1.605, 2.10e-05),
                "reaching, object B, start region 1": (2.122, 2.61e-05)}


def parse_scenarios(text: str, users: Sequence[int], held_out: int) -> list[Scenario]:
    out = []
    for item in text.split(","):
        skill, _, slot = item.strip().partition(":")
        if not slot.strip().isdigit():
            raise SystemExit(f"--scenarios: expected SKILL:SLOT items such as pushing:2, got {item!r}")
        out.append(Scenario(skill.strip(), int(slot), tuple(users), held_out))
    return out


def _ints(text: str) -> list[int]:
    return [int(x) for x in text.split(",") if x.strip()]


def plot(results, stem: Path, command: str, settings: dict, formats=DEFAULT_FORMATS) -> None:
    plt = _pyplot()
    n = len(results)
    cols = 2 if n > 1 else 1
    rows = int(np.ceil(n / cols))
    fig = plt.figure(figsize=(3.6 * cols, 3.4 * rows + 0.8))
    for k, res in enumerate(results):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        shifted, held = res.run("shifted"), res.run("held-out")
        draw_reproduction(ax, res.demos, shifted.hard.nodes, (), "")
        ax.lines[-1].set_label(f"hard (kkt), shifted start, λ={settings['lam']:g}, μ={settings['mu']:g}")
        ax.plot(*shifted.soft.nodes.T, color="tab:blue", lw=1.2, ls="--", label="soft (paper), shifted start")
        if res.variant_runs:
            ax.plot(*res.variant_runs[0][1].nodes.T, color="tab:green", lw=1.3,
                    label="variant: hard, λ, μ from the demos")
        ax.plot(*res.held_out.positions.T, color="0.25", lw=0.8, ls=":", label="held-out user's demo")
        pts = np.array([shifted.start, held.start, shifted.end])
        ax.scatter(*pts.T, color="black", s=14, zorder=5, label="constraints (new starts, end)")
        extra = (f"\nvariant λ = {res.variant_settings['lam']:g}, μ = {res.variant_settings['mu']:g}"
                 if res.variant_runs else "")
        ax.set_title(f"{res.scenario.label} ({len(res.demos)} demos){extra}", fontsize=8)
        ax.set_xlabel("x [m]", fontsize=7)
        ax.set_ylabel("y [m]", fontsize=7)
        ax.set_zlabel("z [m]", fontsize=7)
        ax.tick_params(labelsize=6)
    from matplotlib.lines import Line2D

    h, lab = fig.axes[0].get_legend_handles_labels()
    h = [Line2D([], [], color="0.6", lw=1.0)] + h
    lab = ["demonstrations (users 1-5)"] + lab
    fig.legend(h, lab, loc="lower center", ncol=2, frameon=False, fontsize=7)
    fig.tight_layout(rect=(0, 0.8 / (3.4 * rows + 0.8) + 0.02, 1, 1))
    save_figure(fig, stem, formats, command=command, title="Fig. 9: RAIL generalisation to new initial points")
    plt.close(fig)


def markdown(results, command: str, settings: dict) -> str:
    lines = ["# RAIL generalisation to new initial points (paper Fig. 9)", "",
             f"Made by `{command}` (times in `timings/rail_generalization.json`).", "",
             f"Elastic map N = {settings['n_nodes']}, lambda = {settings['lam']}, mu = {settings['mu']}, "
             f"{settings['init']} initialisation, {settings['weights']} weights. Constraints: the new start on node 0 "
             "and the demonstrated end point (mean of the demos' last samples) on node N-1. Hard = exact pins "
             "in every M-step (`solver=\"kkt\"`); soft = the paper's way (points inserted into the data with "
             "weight (M + n) d, node 0 / N-1 of the initial map moved onto them).", "",
             "A scenario is one slot of the RAIL user files: each file holds 6 demos of one user, slot k with the "
             "object at position k % 2 (A/B) and the start in region k // 2 (three regions 18-55 cm apart), so "
             "one file is 6 different situations. The demos of a scenario are that slot from several users. "
             "Start region 1 (slots 2, 3) is used because there the users' starts agree best (within 1.4-4.7 cm).",
             "", "Lengths in metres unless marked. Fréchet: discrete Fréchet distance to the sample-wise mean of the "
             "scenario's demos (held-out: to the held-out user's demo). Residual: largest distance of node 0 / "
             "node N-1 from its constraint point. A Fréchet distance is never below the distance between the two curves' "
             "first points, so for a shifted start it is at least the shift.", "",
             "| scenario | demos used (users) | new start | how it was chosen | offset from mean start | "
             "hard residual (kkt) | soft residual (paper) | Fréchet hard / soft to mean | "
             "Fréchet hard to held-out demo | path length hard / mean demo | EM iterations hard / soft | "
             "demos' share of b, soft |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for res in results:
        users = ",".join(str(u) for u in res.scenario.users)
        for r in res.runs:
            lines.append(
                f"| {res.scenario.label} | {len(res.demos)} ({users}) | {np.round(r.start, 3).tolist()} | {r.how} | "
                f"{100 * r.start_offset:.1f} cm | {r.hard_residual:.1e} | {r.soft_residual:.1e} | "
                f"{r.frechet_hard_mean:.3f} / {r.frechet_soft_mean:.3f} | {r.frechet_hard_held_out:.3f} | "
                f"{r.hard_length_ratio:.2f} | "
                f"{r.hard_iterations} / {r.soft_iterations} | {r.soft_data_share:.1e} |")
    worst_hard = max(r.hard_residual for res in results for r in res.runs)
    worst_soft = max(r.soft_residual for res in results for r in res.runs)
    share = max(r.soft_data_share for res in results for r in res.runs)
    first = results[0].runs[0].soft
    n_soft = len(first.constraints)
    w_data = np.median(first.weights[:-n_soft])
    w_soft = first.weights[-n_soft:].min()
    lines += ["", f"Largest residual: hard {worst_hard:.1e} m, soft {worst_soft:.1e} m "
              f"({1e3 * worst_soft:.3f} mm).", "",
              "Soft constraints with these settings: each inserted point weighs (M + n) d (at least "
              f"{w_soft:.0f} here) while the curvature weight of a data point in metres is small (median "
              f"{w_data:.1e}), so the demonstrations hold at most {share:.1e} of the total weight b: the soft "
              "map is pulled into a near-straight line between the two constraint points and stops after a few EM "
              "iterations. The hard constraints leave b to the demonstrations.", "",
              "Where the demonstrations of a scenario spread by several centimetres, the hard reproduction winds "
              "between them (path length above 1x the mean demo's): with lambda = 0.01, mu = 0.1 at N = 100, the "
              "data term gains more from following individual demonstrations than bending and stretching cost. "
              "From a new start the map runs about straight from the pinned node 0 to the demonstrations "
              "(only the stretching and bending terms tie the first free nodes to the pinned node 0).", ""]
    lines += authors_check(results, settings) + variant_markdown(results)
    lines += ["![RAIL](rail_generalization.png)", "",
              "*Fig. 9 (ours): one panel per scenario, axes in metres. Grey: the fitted demonstrations; red: hard "
              "constraints at the paper's settings from the shifted start; blue dashed: the paper's soft constraints "
              "(a straight segment); green: the variant whose lambda, mu follow the demonstrations; dotted: the held-out "
              "user's demonstration; black: the constraint points.*", ""]
    return "\n".join(lines)


def authors_check(results, settings: dict) -> list[str]:
    """Our free and soft maps beside the authors' 2022 EM at the same settings (AUTHORS_RAIL)."""
    lines = ["## Checked against the authors' own EM", "",
             "The collapse and the winding are not ours: the authors' 2022 EM code (run on the same scenarios in a "
             "scratch folder outside this repository; the code is unlicensed), at the stated N = 100, distance init, "
             f"curvature weights, lambda = {settings['lam']:g}, mu = {settings['mu']:g}, gives the same numbers:", "",
             "| scenario | path length / mean demo, no constraints: ours | authors' code | soft map's largest distance "
             "from the start-end line [m]: ours | authors' code |", "|---|---|---|---|---|"]
    for res in results:
        a = AUTHORS_RAIL.get(res.scenario.label)
        g = res.run("shifted")
        off = distance_from_segment(g.soft.nodes, g.start, g.end)
        lines.append(f"| {res.scenario.label} | {res.free_length_ratio:.3f} | {a[0]:.3f} | {off:.2e} | {a[1]:.2e} |"
                     if a else f"| {res.scenario.label} | {res.free_length_ratio:.3f} | - | {off:.2e} | - |")
    lines += ["", "Without constraints the map winds between the users' demonstrations (path up to "
              f"{max(r.free_length_ratio for r in results):.2f} x the mean demo's); with the paper's soft constraints "
              "it is a straight segment to within 0.1 mm, because the demonstrations hold less than 1e-6 of b. The "
              "published Fig. 9 therefore used settings or data the paper does not state.", ""]
    return lines


def variant_markdown(results) -> list[str]:
    if not any(r.variant_runs for r in results):
        return []
    lines = ["## Variant (ours, labelled): settings that follow the demonstrations", "",
             f"Not the paper's settings. For each scenario, the smallest lambda of {list(VARIANT_LAMBDAS)} (mu = "
             f"{VARIANT_MU_RATIO:g} lambda, the paper's ratio here) whose unconstrained map is at most "
             f"{VARIANT_MAX_RATIO:g} x as long as the mean demonstration; the new starts are then fitted with hard "
             "constraints (kkt).", "",
             "| scenario | lambda, mu | unconstrained path / mean demo | new start | Fréchet to mean | Fréchet to "
             "held-out demo | path / mean demo | (paper's settings, hard: Fréchet to mean / path) |",
             "|---|---|---|---|---|---|---|---|"]
    for res in results:
        v = res.variant_settings
        for kind, _, fr_mean, fr_held, ratio in res.variant_runs:
            g = res.run(kind)
            lines.append(f"| {res.scenario.label} | {v['lam']:g}, {v['mu']:g} | {v['length_ratio']:.2f} | {kind} | "
                         f"{fr_mean:.3f} | {fr_held:.3f} | {ratio:.2f} | {g.frechet_hard_mean:.3f} / "
                         f"{g.hard_length_ratio:.2f} |")
    ratios = [r[4] for res in results for r in res.variant_runs]
    lines += ["", f"With settings that follow the demonstrations the hard reproductions stay {min(ratios):.2f}-"
              f"{max(ratios):.2f} x as long as the mean demo (paper's settings: "
              f"{min(g.hard_length_ratio for res in results for g in res.runs):.2f}-"
              f"{max(g.hard_length_ratio for res in results for g in res.runs):.2f} x).", ""]
    return lines


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default=str(DEFAULT_DATA), help="folder with pushing/ and reaching/ (default: %(default)s)")
    ap.add_argument("--out", default="paper_figures", help="output folder (default: %(default)s)")
    ap.add_argument("--scenarios", default=DEFAULT_SCENARIOS, help="SKILL:SLOT items (default: %(default)s)")
    ap.add_argument("--users", default=",".join(map(str, TRAIN_USERS)), help="users whose demos are fitted (default: %(default)s)")
    ap.add_argument("--held-out-user", type=int, default=HELD_OUT_USER, help="user whose start is the held-out start (default: %(default)s)")
    ap.add_argument("--shift", type=float, default=SHIFT, help="sideways shift of the mean start [m] (default: %(default)s)")
    ap.add_argument("--nodes", type=int, default=PAPER_SETTINGS["n_nodes"], help="N (default: %(default)s)")
    ap.add_argument("--lam", type=float, default=PAPER_SETTINGS["lam"], help="lambda (default: %(default)s, the paper's)")
    ap.add_argument("--mu", type=float, default=PAPER_SETTINGS["mu"], help="mu (default: %(default)s, the paper's)")
    ap.add_argument("--no-variant", action="store_true", help="skip the variant whose settings follow the demos")
    ap.add_argument("--format", default=",".join(DEFAULT_FORMATS), help="figure formats, e.g. pdf,png,svg")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    argv = list(argv) if argv is not None else __import__("sys").argv[1:]
    command = "python experiments/rail_generalization.py" + (" " + shlex.join(argv) if argv else "")
    settings = {**PAPER_SETTINGS, "n_nodes": args.nodes, "lam": args.lam, "mu": args.mu}
    scenarios = parse_scenarios(args.scenarios, _ints(args.users), args.held_out_user)
    formats = check_formats(args.format)
    compiled.warm_up()  # the timed fits must not include loading the compiled kernels
    t0 = time.perf_counter()
    with threadpool_limits(limits=1):
        results = [run_scenario(s, args.data, shift=args.shift, variant=not args.no_variant, **settings)
                   for s in tqdm(scenarios, desc="RAIL scenarios", unit="scenario", disable=args.quiet)]
    elapsed = time.perf_counter() - t0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    style()
    plot(results, out / "rail_generalization", command, settings, formats)
    text = markdown(results, command, settings) + provenance.markdown(command)
    (out / "rail_generalization.md").write_text(text)
    timings.write(out, "rail_generalization", {"all scenarios": elapsed}, command)
    print(text)


if __name__ == "__main__":
    main()
