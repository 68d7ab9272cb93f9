"""Elastic-map M-steps as a qpbenchmark test set, dense matrices (instances of up to 1000 variables).

    pip install qpbenchmark
    python benchmarks/qpbenchmark/elmap_msteps.py run --author YOU
    # or: qpbenchmark --results-path benchmarks/qpbenchmark/results/elmap_msteps.csv \\
    #         benchmarks/qpbenchmark/elmap_msteps.py run

Dense inputs send piqp and proxqp to their dense back ends; the sparse variant is
``elmap_msteps_sparse.py``. Run all settings groups before ``report`` (qpbenchmark needs each).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import qpbenchmark

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import DESCRIPTION, problems  # noqa: E402


class ElmapMsteps(qpbenchmark.TestSet):
    """The dense variant (``sparse_only = False``): every installed qpsolvers solver runs."""

    @property
    def description(self) -> str:
        return DESCRIPTION + " Dense matrices; instances of at most 1000 variables."

    @property
    def title(self) -> str:
        return "Elastic-map M-step test set (dense)"

    @property
    def sparse_only(self) -> bool:
        return False

    def __iter__(self):
        yield from problems(sparse=False, max_variables=1000)


if __name__ == "__main__":
    from qpbenchmark.benchmark import main

    here = Path(__file__).resolve().parent
    main(test_set_path=os.path.abspath(__file__), results_path=str(here / "results" / "elmap_msteps.csv"))
