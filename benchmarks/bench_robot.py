"""Speed of the robot-execution steps: IK along a 100-node path, TOPP-RA and jerk-limited timing on it,
collision checking of the sampled trajectory (targets 10 / 30 ms for IK / TOPP-RA).

Workloads (UR5e, built-in model, default limits: pi rad/s, 5 rad/s^2):

* ``pressing``: the pressing recording's tool positions subsampled uniformly in time to 100 nodes,
  orientations Slerp-ed at monotone-matched times, seeded from the first recorded joint angles;
* ``pressing-elmap``: an elastic map fitted to the same recording (N = 100, lambda = 0.01, mu = 0.001);
* ``pushing_1``: as ``pressing``, for the first pushing recording.

Timed, each the median of ``--repeats`` runs: IK (SE(3) and position-only), TOPP-RA
(``time_parameterize``: all solves and grid refinements, plus sampling at 500 Hz), the jerk-limited
timing (``jerk_limited``: 4 TOPP-RA solves, 12 smoothing candidates, sampling; reported as a ratio to
TOPP-RA's time in the same run), the collision check of every 500 Hz sample of the jerk-limited
trajectory (self-collision + table, ``CollisionChecker.check_trajectory``), the checks, and ``plan``
(all of it, TOPP-RA timing). Wall-clock (perf_counter) and process CPU time (process_time) are both reported:
on a shared machine the CPU time is the steadier of the two. BLAS is pinned to one thread
(threadpoolctl); the 1-minute load average before and after the run is printed.

    python benchmarks/bench_robot.py [--repeats 15] [--data ../shared/data] [--out results_robot.md]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

import elmap_cvx as em
from elmap_cvx import robot
from elmap_cvx.robot.collision import CollisionChecker

DEFAULT_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
TARGETS_MS = {"IK (SE(3))": 10.0, "TOPP-RA": 30.0}


def _median_times(fn, repeats: int) -> tuple[float, float, object]:
    """Median wall-clock and CPU seconds of fn() over repeats runs (after one warm-up call)."""
    out = fn()
    wall, cpu = [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return statistics.median(wall), statistics.median(cpu), out


def _workloads(data: Path) -> dict:
    out = {}
    for name in ("pressing", "pushing_1"):
        demo = em.datasets.ur5e(data / "ur5e" / f"{name}.h5")[0]
        idx = np.linspace(0, demo.n_samples - 1, 100).round().astype(int)
        out[name] = (demo, demo.positions[idx])
    demo = out["pressing"][0]
    out["pressing-elmap"] = (demo, em.fit(demo, n_nodes=100, lam=0.01, mu=0.001).nodes)
    return out


def bench(data: Path, repeats: int) -> list[dict]:
    arm = robot.UR5e()
    rows = []
    for name, (demo, nodes) in _workloads(data).items():
        ori = robot.orientations_from_demonstration(nodes, demo)
        q0 = np.asarray(demo.extras["joint_positions"][0])
        row = {"workload": name}
        w, c, ik = _median_times(lambda: arm.ik(nodes, ori, q0), repeats)
        row["IK (SE(3))"] = (w, c)
        row["ik"] = ik
        w, c, _ = _median_times(lambda: arm.ik(nodes, None, q0), repeats)
        row["IK (position only)"] = (w, c)
        w, c, traj = _median_times(lambda: robot.time_parameterize(ik.q, arm), repeats)
        row["TOPP-RA"] = (w, c)
        row["traj"] = traj
        w, c, jerk = _median_times(lambda: robot.jerk_limited(ik.q, arm), max(3, repeats // 3))
        row["jerk-limited"] = (w, c)
        row["jerk"] = jerk
        checker = CollisionChecker(arm)
        w, c, col = _median_times(lambda: checker.check_trajectory(jerk, raise_on_collision=False),
                                  max(3, repeats // 3))
        row["collisions"] = (w, c)
        row["col"] = col
        w, c, report = _median_times(lambda: robot.check_trajectory(traj, arm, nodes, ori), max(3, repeats // 3))
        row["checks"] = (w, c)
        row["report"] = report
        w, c, _ = _median_times(lambda: robot.plan(nodes, ori, q0, arm), max(3, repeats // 3))
        row["plan (all)"] = (w, c)
        rows.append(row)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--data", default=str(DEFAULT_DATA), help="the shared data folder (with ur5e/*.h5)")
    ap.add_argument("--out", default=None, help="also write the markdown report to this file")
    args = ap.parse_args()
    data = Path(args.data)
    if not (data / "ur5e").is_dir():
        raise SystemExit(f"no UR5e recordings under {data}; pass --data")
    load_before = os.getloadavg()[0]
    with threadpool_limits(limits=1):
        rows = bench(data, args.repeats)
    load_after = os.getloadavg()[0]
    steps = ["IK (SE(3))", "IK (position only)", "TOPP-RA", "jerk-limited", "collisions", "checks", "plan (all)"]
    lines = [
        "# Benchmark: robot execution (IK, TOPP-RA, jerk-limited timing, collisions; 100 nodes)", "",
        f"Command: `python benchmarks/bench_robot.py --repeats {args.repeats}`; BLAS pinned to 1 thread "
        f"(threadpoolctl); {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"Python {platform.python_version()}; 1-min load average {load_before:.2f} before, "
        f"{load_after:.2f} after.", "",
        "Median ms per call, wall-clock / CPU. Targets: IK under 10 ms, TOPP-RA under 30 ms for 100 nodes.", "",
        "| workload | " + " | ".join(steps) + " |", "|---" * (len(steps) + 1) + "|",
    ]
    for r in rows:
        cells = [f"{1e3 * r[s][0]:.1f} / {1e3 * r[s][1]:.1f}" for s in steps]
        lines.append(f"| {r['workload']} | " + " | ".join(cells) + " |")
    lines += ["", "| workload | IK iterations (total, max per node) | largest joint step [rad] | "
              "TOPP-RA solves (grid points) | duration [s] | max velocity / acceleration ratio | "
              "jerk-limited duration [s] (x TOPP-RA) | jerk-limited time / TOPP-RA time (CPU) | "
              "collision-check samples, closest pair |",
              "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ik, traj, rep, jerk, col = r["ik"], r["traj"], r["report"], r["jerk"], r["col"]
        lines.append(f"| {r['workload']} | {int(ik.iterations.sum())}, {int(ik.iterations.max())} | "
                     f"{ik.max_joint_step:.3f} | {1 + traj.info['refinements'] + traj.info['retries']} "
                     f"({traj.info['gridpoints']}) | {traj.duration:.2f} | "
                     f"{rep.velocity_ratio:.3f} / {rep.acceleration_ratio:.4f} | "
                     f"{jerk.duration:.2f} ({jerk.duration / traj.duration:.2f}x) | "
                     f"{r['jerk-limited'][1] / r['TOPP-RA'][1]:.1f}x | "
                     f"{col.samples}, {col.closest_pair[0]} - {col.closest_pair[1]} {1e3 * col.min_distance:.0f} mm |")
    verdict = []
    for step, target in TARGETS_MS.items():
        worst = max(1e3 * r[step][1] for r in rows)
        verdict.append(f"{step}: worst workload {worst:.1f} ms CPU vs target {target:.0f} ms "
                       f"({'met' if worst <= target else 'MISSED'})")
    lines += ["", "; ".join(verdict) + "."]
    text = "\n".join(lines) + "\n"
    if args.out:
        Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
