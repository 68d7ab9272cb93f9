"""Table I of the paper (3 initialisations x 3 weightings, 26 LASA shapes) beside the published cells.

    python experiments/init_weight_table.py [--conventions published|printed|both] [--out paper_figures]

Writes ``table1.md`` to the output folder: our cells with the published ones in brackets, the
cell-wise difference, and the time per fit as measured and as a ratio against the published times.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from elmap_cvx.paper.tables import METRICS, PUBLISHED_TABLE1, table1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--conventions", default="both", choices=["published", "printed", "both"])
    ap.add_argument("--out", default="paper_figures")
    args = ap.parse_args()
    conventions = ["published", "printed"] if args.conventions == "both" else [args.conventions]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    text = ["# Table I: initialisation x weighting on 26 LASA shapes", "",
            f"Made by `python experiments/init_weight_table.py --conventions {args.conventions}` "
            "(BLAS pinned to one thread). N = 100, lambda = 0.01, mu = 0.001, first demonstration of each shape. "
            "Cells: ours (published). Fréchet, angular and total jerk are divided by their maximum over all "
            "26 x 9 fits, then averaged over shapes; time is seconds per fit on this machine.", ""]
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
                 t.markdown(), "",
                 f"Largest |ours - published| over the 27 metric cells: **{worst:.3f}**.", "",
                 "Speed-up against the published times (Ryzen 5 3600, one thread), per cell "
                 "(rows uniform / curvature / jerk, columns naive / distance / Douglas-Peucker): "
                 + "; ".join(" / ".join(f"{r:.0f}x" for r in row) for row in ratio) + ".", ""]
    (out / "table1.md").write_text("\n".join(text))
    print("\n".join(text))


if __name__ == "__main__":
    main()
