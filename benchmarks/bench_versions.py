"""Is a single LASA fit slower than it was at an earlier commit? Both timed in the same run.

Each revision is exported with ``git archive`` into a temporary folder and timed in its own Python
process (``PYTHONPATH`` pointing at that tree, the same venv), interleaved round by round so that a
change of machine load hits every revision alike. Workload: the 26 LASA shapes, first demonstration
(M = 1000), N = 100, lambda = 0.01, mu = 0.001, distance initialisation, curvature weights (the
defaults of issue 2's benchmark). A fit's time is the median over ``--repeats`` fits inside one round;
the table reports, per revision, the median over shapes of the median over rounds, and the ratio
against the first revision. BLAS is pinned to one thread.

    python benchmarks/bench_versions.py 1ed54ab HEAD [--rounds 5] [--repeats 7] [--out FILE]

Issue 14 asks that single fits be "no slower than today": the revisions compared are the one the issue
was measured against and the working tree (``WORKTREE`` = the files as they are, uncommitted changes
included).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from tqdm import tqdm

from elmap_cvx.paper.provenance import markdown as provenance_markdown

ROOT = Path(__file__).resolve().parents[1]

# what each child process runs: warm the kernels, then time every shape `repeats` times
CHILD = r"""
import json, statistics, sys, time
from threadpoolctl import threadpool_limits
import elmap_cvx as em
try:
    from elmap_cvx.core import compiled
except ImportError:
    from elmap_cvx import compiled
compiled.warm_up()
repeats = int(sys.argv[1])
out = {}
with threadpool_limits(limits=1):
    for shape in em.datasets.lasa_shapes():
        X = em.datasets.lasa(shape)[0]
        em.fit(X, n_nodes=100, lam=0.01, mu=0.001, init="distance", weights="curvature")
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            r = em.fit(X, n_nodes=100, lam=0.01, mu=0.001, init="distance", weights="curvature")
            times.append(time.perf_counter() - t0)
        out[shape] = [statistics.median(times) if sys.argv[2] == "median" else min(times), r.iterations,
                      float(r.energies[-1])]
print(json.dumps(out))
"""


def export(rev: str, into: Path) -> Path:
    """The package of revision ``rev`` (or the work tree for WORKTREE) in a folder of its own."""
    if rev == "WORKTREE":
        return ROOT
    dest = into / rev
    dest.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "elmap_cvx"], check=True, capture_output=True)
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive.stdout, check=True)
    return dest


def run(tree: Path, repeats: int, stat: str = "median") -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MPLBACKEND="Agg")
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(repeats), stat],
        cwd=tree.parent,
        env=env,
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("revisions", nargs="+", help="git revisions, or WORKTREE for the files as they are")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument(
        "--stat",
        choices=("median", "min"),
        default="median",
        help="a fit's time inside one round: the median of the repeats, or the least (robust to other "
        "jobs on a shared machine: they only ever add time)",
    )
    ap.add_argument("--out", default=str(Path(__file__).with_name("results_versions.md")))
    args = ap.parse_args()
    names = {
        rev: (
            subprocess.run(
                ["git", "-C", str(ROOT), "rev-parse", "--short", rev], capture_output=True, text=True, check=True
            ).stdout.strip()
            if rev != "WORKTREE"
            else "work tree"
        )
        for rev in args.revisions
    }
    results: dict = {rev: [] for rev in args.revisions}
    load_start = " / ".join(f"{x:.1f}" for x in os.getloadavg())
    with tempfile.TemporaryDirectory() as tmp:
        trees = {rev: export(rev, Path(tmp)) for rev in args.revisions}
        for rev, tree in trees.items():  # first run compiles (or loads) each tree's Numba kernels
            run(tree, 1)
        for _ in tqdm(range(args.rounds), desc="rounds"):
            for rev, tree in trees.items():
                results[rev].append(run(tree, args.repeats, args.stat))
    shapes = list(results[args.revisions[0]][0])
    per_shape = {rev: {s: statistics.median(r[s][0] for r in results[rev]) for s in shapes} for rev in results}
    base = args.revisions[0]
    lines = [
        "# A single LASA fit at different revisions, timed in one run",
        "",
        f"Command: `python benchmarks/bench_versions.py {' '.join(args.revisions)} --rounds {args.rounds} "
        f"--repeats {args.repeats}{' --stat min' if args.stat == 'min' else ''}` (load averages at the start "
        f"and the end: {load_start}, {' / '.join(f'{x:.1f}' for x in os.getloadavg())}). 26 LASA shapes, "
        "first demonstration, N = 100, lambda = 0.01, mu = 0.001; each revision in its own process, rounds "
        "interleaved; BLAS pinned to one thread. Time: median over shapes of the per-shape median over rounds "
        "of the in-round statistic; ratio: median over shapes of (revision / first revision).",
        "",
        provenance_markdown("python benchmarks/bench_versions.py"),
        "",
        "| revision | ms per fit (median over shapes) | ratio to " + names[base] + " | EM iterations (median) "
        "| same iterations and energy as " + names[base] + " |",
        "|---|---|---|---|---|",
    ]
    for rev in args.revisions:
        ms = statistics.median(per_shape[rev].values()) * 1e3
        ratio = statistics.median(per_shape[rev][s] / per_shape[base][s] for s in shapes)
        its = statistics.median(results[rev][0][s][1] for s in shapes)
        same = sum(
            results[rev][0][s][1] == results[base][0][s][1]
            and abs(results[rev][0][s][2] - results[base][0][s][2]) <= 1e-12 * abs(results[base][0][s][2])
            for s in shapes
        )
        lines.append(f"| {names[rev]} | {ms:.3f} | {ratio:.3f} | {its:.0f} | {same} of {len(shapes)} shapes |")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
