"""Table I of the paper (3 initialisations x 3 weightings, 26 LASA shapes) beside the published cells.

    python experiments/init_weight_table.py [--conventions published|printed|both] [--out paper_figures]

Writes ``table1.md`` to the output folder: our metric cells with the published ones in brackets and the
cell-wise difference (what does not change between runs); the time cells, measured per fit and as a ratio
against the published times, go to ``timings/table1.md`` and ``timings/table1.json``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from elmap_cvx.paper import provenance, timings
from elmap_cvx.paper.tables import METRICS, PUBLISHED_TABLE1, table1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--conventions", default="both", choices=["published", "printed", "both"])
    ap.add_argument("--out", default="paper_figures")
    args = ap.parse_args()
    conventions = ["published", "printed"] if args.conventions == "both" else [args.conventions]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    command = f"python experiments/init_weight_table.py --conventions {args.conventions}"
    text = ["# Table I: initialisation x weighting on 26 LASA shapes", "",
            f"Made by `{command}` (BLAS pinned to one thread). N = 100, lambda = 0.01, mu = 0.001, first demonstration "
            "of each shape. Cells: ours (published). Fréchet, angular and total jerk are divided by their maximum "
            "over all 26 x 9 fits, then averaged over shapes. The time cells (seconds per fit on this machine) are "
            "in [timings/table1.md](timings/table1.md), so that this file changes only when results do.", ""]
    time_text = ["# Table I: time per fit (seconds) on this machine", "", f"Made by `{command}` (BLAS pinned to "
                 "one thread; the published times are on one thread of a Ryzen 5 3600).", ""]
    seconds = {}
    for conv in conventions:
        with threadpool_limits(limits=1):
            t = table1(conventions=conv)
        worst = max(np.abs(t.difference()[m]).max() for m in METRICS[1:])
        ratio = PUBLISHED_TABLE1["time"] / t.cells["time"]
        text += [f"## Conventions: {conv}", "",
                 "Jerk weighting = " + ("the 2022 code's stencil ||x[j-2] + 2x[j-1] - 2x[j+1] - x[j+2]||"
                                        if conv == "published" else "the printed stencil "
                                        "||-x[j-2] + 2x[j-1] - 2x[j+1] + x[j+2]||") + "; total jerk metric: "
                 "the 2022 code's stencil in both.", "",
                 t.markdown(metrics=METRICS[1:]), "",
                 f"Largest |ours - published| over the 27 metric cells: **{worst:.3f}**.", ""]
        time_text += [f"## Conventions: {conv}", "", t.markdown(metrics=("time",)), "",
                      "Speed-up against the published times, per cell (rows uniform / curvature / jerk, columns "
                      "naive / distance / Douglas-Peucker): "
                      + "; ".join(" / ".join(f"{r:.0f}x" for r in row) for row in ratio) + ".", ""]
        seconds.update({f"{conv}: {w} / {i}": float(t.cells["time"][a, b])
                        for a, w in enumerate(("uniform", "curvature", "jerk"))
                        for b, i in enumerate(("naive", "distance", "douglas-peucker"))})
    (out / "table1.md").write_text("\n".join(text) + provenance.markdown(command))
    timings.write(out, "table1", seconds, command, {"unit": "seconds per fit, mean over the 26 shapes"})
    (out / "timings" / "table1.md").write_text("\n".join(time_text) + provenance.markdown(command))
    print("\n".join(text + time_text))


if __name__ == "__main__":
    main()
