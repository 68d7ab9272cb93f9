"""Elastic-map M-steps as a qpbenchmark test set, sparse (CSC) matrices, every recorded QP instance.

    pip install qpbenchmark
    python benchmarks/qpbenchmark/elmap_msteps_sparse.py run --author YOU

Only qpsolvers' sparse solvers run (``sparse_only = True``); the dense variant is ``elmap_msteps.py``.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import qpbenchmark

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import DESCRIPTION, problems  # noqa: E402


class ElmapMstepsSparse(qpbenchmark.TestSet):
    """The sparse variant: csc_matrix inputs, sparse solvers only."""

    @property
    def description(self) -> str:
        return DESCRIPTION + " Sparse (CSC) matrices; all QP instances."

    @property
    def title(self) -> str:
        return "Elastic-map M-step test set (sparse)"

    @property
    def sparse_only(self) -> bool:
        return True

    def __iter__(self):
        yield from problems(sparse=True)


if __name__ == "__main__":
    from qpbenchmark.benchmark import main

    here = Path(__file__).resolve().parent
    main(test_set_path=os.path.abspath(__file__), results_path=str(here / "results" / "elmap_msteps_sparse.csv"))
