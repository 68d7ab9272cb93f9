"""Baseline learning-from-demonstration methods the paper compares elastic maps with (Sec. V-E).

    from elmap_cvx import baselines
    model = baselines.make("dmp", K=50.0).fit(demos)      # or baselines.DMP(K=50.0)
    Y = model.reproduce(n_samples=200, goal=[1.0, 2.0])    # (200, d)

==========  ==========================================================  ======  =====  =====
name        method                                                      start   goal   via
==========  ==========================================================  ======  =====  =====
elmap       elastic maps, Hertel et al. IROS 2022 (this package; the    yes     yes    yes
            conditions are hard constraints, met exactly)
pastor-dmp  the paper's DMP: Pastor et al. 2009 [1], LWR forcing term,   yes     yes    no
            20 kernels, K = 50, D = K/4 (our implementation)
dmp         DMP, Pastor et al. 2009 [1] (movement_primitives; a second,  yes     yes    no
            differently regressed formulation)
corrdmp     CorrDMP, Calinon et al. IROS 2010 [2] (our implementation)  yes     no     no
promp       ProMP, Paraschos et al. 2013 [3] (movement_primitives)      yes     yes    yes
gmr         time-indexed GMM/GMR, Calinon et al. 2007 [4] (gmr)         no      no     no
==========  ==========================================================  ======  =====  =====

Every class follows :class:`~elmap_cvx.baselines.base.Baseline`: ``fit(demos) -> self`` and
``reproduce(n_samples=None, start=None, goal=None, via_points=()) -> (n, d) array``; an unsupported
condition raises ``NotImplementedError``.

References
----------
[1] P. Pastor, H. Hoffmann, T. Asfour, S. Schaal, ICRA 2009.
[2] S. Calinon, I. Sardellitti, D. G. Caldwell, IROS 2010.
[3] A. Paraschos, C. Daniel, J. Peters, G. Neumann, NeurIPS 2013.
[4] S. Calinon, F. Guenter, A. Billard, IEEE Trans. SMC-B 37(2), 2007.
"""

from __future__ import annotations

from .base import Baseline
from .corrdmp import CorrDMP
from .dmp import DMP
from .elmap import ElasticMapModel
from .gmr import GMR
from .pastor_dmp import PastorDMP
from .promp import ProMP

__all__ = ["BASELINES", "Baseline", "CorrDMP", "DMP", "ElasticMapModel", "GMR", "PastorDMP", "ProMP", "make"]

#: name -> class of every baseline
BASELINES: dict[str, type[Baseline]] = {
    "elmap": ElasticMapModel,
    "dmp": DMP,
    "pastor-dmp": PastorDMP,
    "corrdmp": CorrDMP,
    "promp": ProMP,
    "gmr": GMR,
}


def make(name: str, **params) -> Baseline:
    """An unfitted baseline by registry ``name`` (see :data:`BASELINES`) with constructor ``params``.

    Parameters
    ----------
    name : str
        A key of :data:`BASELINES` (case-insensitive): elmap, pastor-dmp, dmp, corrdmp, promp, gmr.
    **params
        Constructor parameters of that class (an unknown one is a ValueError).

    Returns
    -------
    Baseline
        The unfitted model; ``.fit(demos)`` then ``.reproduce(...)``.
    """
    if not isinstance(name, str) or name.lower() not in BASELINES:
        raise ValueError(f"name must be one of {sorted(BASELINES)}, got {name!r}")
    cls = BASELINES[name.lower()]
    try:
        return cls(**params)
    except TypeError as exc:  # unknown keyword
        raise ValueError(f"params: {exc}") from None
