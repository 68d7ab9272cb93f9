"""The cores of the paper's experiments, one module per table or figure; ``experiments/*.py`` are thin
command-line wrappers over them and ``experiments/reproduce_all.py`` runs them all.

:mod:`~elmap_cvx.paper.tables` (Table I), :mod:`~elmap_cvx.paper.sweeps` (Fig. 7, the N sweep),
:mod:`~elmap_cvx.paper.comparisons` (Tables II-III, Figs. 10-11), :mod:`~elmap_cvx.paper.lasa_figure`
(Fig. 6), :mod:`~elmap_cvx.paper.rail_experiment` (Fig. 9), :mod:`~elmap_cvx.paper.solver_comparison`
(the M-step backends on one workload), :mod:`~elmap_cvx.paper.sensitivity` (a labelled sensitivity
study of Table III) and :mod:`~elmap_cvx.paper.parallel` (joblib or Dask for sweeps). Output helpers:
:mod:`~elmap_cvx.paper.figures` (PDF + PNG >= 200 dpi with provenance metadata),
:mod:`~elmap_cvx.paper.provenance` (command, git commit, library versions) and
:mod:`~elmap_cvx.paper.timings` (measured times in their own files).
"""
