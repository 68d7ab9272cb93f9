"""The pressing task on the UR5e (paper Sec. V-D, Fig. 1): our hard via-points beside the authors' soft ones.

    python experiments/pressing_ur5e.py [--data ../shared/data/ur5e/pressing.h5] [--out paper_figures]
                                        [--format pdf,png]

Two reproductions of the recorded pressing demonstration (``pressing.h5``, the Fig. 1 recording), both
N = 100, distance init, curvature weights:

* **ours**: the demonstration's presses (local minima in z, prominence 2 cm), its start and its end as
  hard via-points (kkt M-step) on the nearest nodes of the initial map, at the paper's stated
  lambda = mu = 0.01;
* **the authors'** (their pressing script, paper_facts.md): two soft via-points, recorded samples 1580 and
  3060 lowered by 5 mm in z (to press through the button), on nodes 33 and 66, no start or end
  constraint, lambda = 1e-7, mu = 1e-6; and the same soft points at the stated lambda = mu = 0.01.

Each is planned on the UR5e (Slerp orientations, IK seeded from the recorded joints, TOPP-RA, the
package's checks). Writes ``pressing_ur5e.md``, ``pressing_ur5e.{pdf,png}`` and ``timings/pressing_ur5e.json``.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

import elmap_cvx as em
from elmap_cvx import robot
from elmap_cvx.core import compiled
from elmap_cvx.core.keypoints import press_points, via_points_at_samples
from elmap_cvx.paper import provenance, timings
from elmap_cvx.paper.figures import DEFAULT_FORMATS, check_formats, save_figure, style
from elmap_cvx.plotting import _pyplot

DEFAULT_DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "ur5e" / "pressing.h5"
#: the authors' pressing constraints: (recorded sample, node), lowered by AUTHORS_DEPTH in z [m]
AUTHORS_PRESSES = ((1580, 33), (3060, 66))
AUTHORS_DEPTH = 0.005
AUTHORS_SETTINGS = dict(lam=1e-7, mu=1e-6)
STATED_SETTINGS = dict(lam=0.01, mu=0.01)
COMMON = dict(init="distance", weights="curvature")


def authors_via_points(demo, n_nodes: int = 100) -> list[em.ViaPoint]:
    """The authors' two soft via-points: samples 1580 and 3060 lowered 5 mm, on nodes 33 and 66 (of 100)."""
    X = demo.positions
    out = []
    for sample, node in AUTHORS_PRESSES:
        p = np.array(X[sample], dtype=float)
        p[2] -= AUTHORS_DEPTH
        out.append(em.ViaPoint(p, node=int(round(node * (n_nodes - 1) / 99)), soft=True))
    return out


def via_errors(rep, vias) -> dict:
    """Per via-point: distance of its node from it and of the nearest node [m]."""
    errs = []
    for v in vias:
        k = v.node_index(rep.n_nodes)
        errs.append((float(np.linalg.norm(rep.nodes[k] - v.position)),
                     float(np.min(np.linalg.norm(rep.nodes - v.position, axis=1)))))
    return {"node": max(e[0] for e in errs), "nearest": max(e[1] for e in errs)}


def try_plan(rep, demo):
    """plan_demonstration, or (None, reason) when a check fails."""
    try:
        return robot.plan_demonstration(rep, demo), ""
    except Exception as exc:  # a failed check is a result here, reported in the table
        return None, f"{type(exc).__name__}: {str(exc).splitlines()[0][:160]}"


def plot(demo, fits: dict, stem: Path, command: str, formats) -> None:
    plt = _pyplot()
    fig = plt.figure(figsize=(7.2, 3.4))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    axz = fig.add_subplot(1, 2, 2)
    X = 1e3 * demo.positions

    def arc(P: np.ndarray) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))]) / 1e3

    s_demo = arc(X)
    ax3.plot(*X.T, color="0.65", lw=2.5, label="demonstration")
    axz.plot(s_demo, X[:, 2], color="0.65", lw=2.5, label="demonstration")
    styles = {"ours": ("tab:red", "-"), "authors": ("tab:blue", "--"), "authors-stated": ("tab:green", ":")}
    for key, (label, rep, vias) in fits.items():
        colour, ls = styles[key]
        Y = 1e3 * rep.nodes
        s = arc(Y)
        ax3.plot(*Y.T, color=colour, ls=ls, lw=1.3, label=label)
        axz.plot(s, Y[:, 2], color=colour, ls=ls, lw=1.3, label=label)
        P = 1e3 * np.array([v.position for v in vias])
        ph = s[[v.node_index(rep.n_nodes) for v in vias]]
        marker = "o" if key == "ours" else "v"
        ax3.scatter(*P.T, color=colour, marker=marker, s=18)
        axz.scatter(ph, P[:, 2], color=colour, marker=marker, s=22, zorder=5)
    ax3.set_xlabel("x [mm]", fontsize=7)
    ax3.set_ylabel("y [mm]", fontsize=7)
    ax3.set_zlabel("z [mm]", fontsize=7)
    ax3.tick_params(labelsize=6)
    axz.set_xlabel("arc length along the path [m]")
    axz.set_ylabel("z [mm]")
    axz.set_title("height of the tool (presses are the minima)")
    h, lab = axz.get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=2, frameon=False, fontsize=7.5)
    fig.tight_layout(rect=(0, 0.14, 1, 1))
    save_figure(fig, stem, formats, command=command, title="Fig. 1: pressing on the UR5e")
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default=str(DEFAULT_DATA))
    ap.add_argument("--out", default="paper_figures")
    ap.add_argument("--nodes", type=int, default=100)
    ap.add_argument("--format", default=",".join(DEFAULT_FORMATS), help="figure formats, e.g. pdf,png,svg")
    args = ap.parse_args(argv)
    formats = check_formats(args.format)
    argv = list(argv) if argv is not None else sys.argv[1:]
    cmd = "python experiments/pressing_ur5e.py" + (" " + shlex.join(argv) if argv else "")
    demo = em.datasets.ur5e(args.data)[0]
    seconds = {}
    compiled.warm_up()  # the timed fits must not include loading the compiled kernels
    with threadpool_limits(limits=1):
        t0 = time.perf_counter()
        presses = press_points(demo)
        ours_vias = via_points_at_samples(demo, presses, args.nodes)
        ours = em.fit(demo, constraints=ours_vias, solver="kkt", n_nodes=args.nodes, **STATED_SETTINGS, **COMMON)
        auth_vias = authors_via_points(demo, args.nodes)
        auth = em.fit(demo, constraints=auth_vias, n_nodes=args.nodes, **AUTHORS_SETTINGS, **COMMON)
        auth_stated = em.fit(demo, constraints=auth_vias, n_nodes=args.nodes, **STATED_SETTINGS, **COMMON)
        seconds["fits"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        plans = {k: try_plan(r, demo) for k, r in (("ours", ours), ("authors", auth), ("authors-stated", auth_stated))}
        seconds["robot plans"] = time.perf_counter() - t0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fits = {"ours": ("ours: hard start/presses/end, λ = μ = 0.01", ours, ours_vias),
            "authors": ("authors': soft presses -5 mm, λ = 1e-7, μ = 1e-6", auth, auth_vias),
            "authors-stated": ("authors' soft points at the stated λ = μ = 0.01", auth_stated, auth_vias)}
    style()
    plot(demo, fits, out / "pressing_ur5e", cmd, formats)
    X = demo.positions
    demo_len = em.metrics.path_length(X)
    M = X.shape[0]

    def col(key: str) -> list[str]:
        _, rep, vias = fits[key]
        e = via_errors(rep, vias)
        plan, why = plans[key]
        share = float(np.sum(rep.weights[:M]) / np.sum(rep.weights))
        rows = [f"{len(vias)}", f"{rep.iterations}", f"{1e3 * e['node']:.3g}", f"{1e3 * e['nearest']:.3g}",
                f"{1e3 * em.metrics.frechet(X, rep.nodes):.1f}",
                f"{em.metrics.path_length(rep.nodes) / demo_len:.3f}", f"{share:.2e}"]
        if plan is None:
            rows += ["failed: " + why.replace("|", "/"), "-", "-", "-"]
        else:
            tr, rp = plan.trajectory, plan.report
            rows += ["passed" if rp.ok else "; ".join(rp.failures), f"{tr.duration:.2f}", f"{rp.velocity_ratio:.2f}",
                     f"{1e3 * rp.node_position_error:.4f}"]
        return rows

    names = ["via-points", "EM iterations", "max via-point error at its node [mm]",
             "max distance of a via-point from the nearest node [mm]", "Fréchet to the demonstration [mm]",
             "path length / demonstration's", "demonstration's share of the total weight b", "robot checks",
             "trajectory duration [s]", "peak joint speed / limit", "max FK deviation at the nodes [mm]"]
    cols = {k: col(k) for k in fits}
    text = ["# Pressing on the UR5e: our hard via-points beside the authors' soft ones", "",
            f"Made by `{cmd}` (times in `timings/pressing_ur5e.json`).", "",
            f"Demonstration `{Path(args.data).name}` ({M} samples, the Fig. 1 recording). N = {args.nodes}, distance "
            "init, curvature weights. Ours: the presses found as local minima in z (prominence 2 cm: samples "
            f"{presses.tolist()}), the start and the end as hard via-points (kkt) at the stated lambda = mu = 0.01. "
            "The authors' (from their pressing script): samples 1580 and 3060 lowered by 5 mm in z on nodes 33 and "
            "66, soft (inserted with weight (M + n) d), no start or end constraint, lambda = 1e-7, mu = 1e-6; the "
            "third column puts the same soft points at the stated lambda = mu = 0.01. All three are planned on the "
            "UR5e (Slerp orientations, IK seeded from the recorded joints, TOPP-RA, the package's checks).", "",
            "| quantity | ours (hard, 0.01 / 0.01) | authors' (soft, 1e-7 / 1e-6) | authors' points, soft, 0.01 / 0.01 |",
            "|---|---|---|---|"]
    for i, n in enumerate(names):
        text.append(f"| {n} | {cols['ours'][i]} | {cols['authors'][i]} | {cols['authors-stated'][i]} |")
    ea, es = via_errors(auth, auth_vias), via_errors(auth_stated, auth_vias)
    text += ["", f"Via-point errors: ours 0 (hard constraints are exact); the authors' soft points miss by "
             f"{1e3 * ea['node']:.3g} mm at their settings and by {1e3 * es['node']:.3g} mm at the stated lambda = mu = "
             "0.01 (paper_facts.md reports 0.44 mm for the authors' code at 0.01 / 0.01). The authors' tiny lambda, mu "
             "are what makes soft points accurate: the two inserted points hold all but "
             f"{float(np.sum(auth.weights[:M]) / np.sum(auth.weights)):.1e} of b, so the data term is scaled down by "
             "that factor and lambda, mu must shrink with it.", "",
             "![pressing](pressing_ur5e.png)", "",
             "*Fig. 1 (ours): left, the tool path in the base frame; right, its height over the arc length along each path. "
             "Grey: the demonstration; red: ours (hard via-points, dots); blue dashed: the authors' settings (soft "
             "via-points 5 mm below the recorded presses, triangles); green dotted: the authors' points at the stated "
             "lambda = mu = 0.01.*", ""]
    text.append(provenance.markdown(cmd))
    (out / "pressing_ur5e.md").write_text("\n".join(text))
    timings.write(out, "pressing_ur5e", seconds, cmd)
    print("\n".join(text))


if __name__ == "__main__":
    main()
