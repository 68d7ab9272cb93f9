"""The method of the paper (Sec. IV): demonstrations stacked into G, initial maps, data weights, the
energy model with its banded operators, the exact E-step (NumPy reference and compiled kernels), the EM
loop of Algorithm 1 and a literal transcription of it as a test oracle.

Modules: :mod:`~elmap_cvx.core.demonstration`, :mod:`~elmap_cvx.core.initialisation`,
:mod:`~elmap_cvx.core.weights`, :mod:`~elmap_cvx.core.model`, :mod:`~elmap_cvx.core.estep`
(with ``_estep_numpy`` and :mod:`~elmap_cvx.core.compiled`), :mod:`~elmap_cvx.core.em`,
:mod:`~elmap_cvx.core.reference`, :mod:`~elmap_cvx.core.keypoints`. Nothing is imported here, so that
``import elmap_cvx.core.model`` stays cheap (Numba is imported only when a kernel is first used).
"""
