"""Attitude determination (TRIAD, q-method, QUEST, FOAM) and recursive estimators (AEKF, MEKF), seed section 9.

Every routine is written once with :mod:`adcs_opt.backend`: it runs on numpy and on CasADi symbols,
with fixed-size arrays and no Python branching on data, so that it can be emitted as C.
"""

from adcs_opt.estimation.foam import foam
from adcs_opt.estimation.qmethod import AttitudeDeterminationError, AttitudeSolution, q_method, weights_from_sigmas
from adcs_opt.estimation.quest import quest
from adcs_opt.estimation.triad import triad

__all__ = [
    "AttitudeDeterminationError",
    "AttitudeSolution",
    "foam",
    "q_method",
    "quest",
    "triad",
    "weights_from_sigmas",
]
