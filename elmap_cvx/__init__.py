"""elmap_cvx: robot learning from demonstration with elastic maps (Hertel, Pelland, Ahmadzadeh, IROS 2022).

import elmap_cvx as em
demos = em.datasets.lasa("Angle")
rep = em.fit(demos, n_nodes=100, lam=0.01, mu=0.001, init="distance", weights="curvature")
em.metrics.frechet(demos[0].positions, rep.nodes)
"""

from . import datasets, metrics, solvers
from .core import initialisation, weights
from .constraints import Box, CvxpyConstraint, HalfSpace, InfeasibleConstraints, Tube, ViaPoint
from .constraints import Capsule, KeepOut, Sphere
from .core.keepout import KeepOutError
from .core.demonstration import Demonstration, stack
from .core.em import Reproduction, fit
from .core.model import ElasticMap
from .core.orientation_map import OrientationReproduction, OrientationViaPoint, ToolAxisWithin, fit_orientation_map

__all__ = [
    "Box",
    "CvxpyConstraint",
    "HalfSpace",
    "InfeasibleConstraints",
    "Tube",
    "Demonstration",
    "ElasticMap",
    "Reproduction",
    "ViaPoint",
    "datasets",
    "fit",
    "initialisation",
    "metrics",
    "solvers",
    "stack",
    "weights",
]
__all__ += ["Capsule", "KeepOut", "KeepOutError", "Sphere"]
__all__ += ["OrientationReproduction", "OrientationViaPoint", "ToolAxisWithin", "fit_orientation_map"]
__version__ = "0.1.0"
