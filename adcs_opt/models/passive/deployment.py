"""Uniform deployment in time and deployment-dependent inertia as one CasADi Function.

A deployable (booms, panels) is described by its added inertia ``J_add(s)`` as a function of the
deployed fraction ``s`` in [0, 1], written once against :mod:`adcs_opt.backend`. The rate
``J_dot = dJ/ds * s_dot`` (the ``J_dot w`` term of the plant's Euler equation) comes from CasADi's
exact derivative of that same expression, so it is never written twice.

A deployable that moves the centre of mass reports its :class:`MassProperties` about the hub's
centre of mass (no centre-of-mass correction); :class:`MassSchedule` compiles them with their
derivatives in ``s`` and the plant combines all deployables into one composite centre of mass
(:func:`adcs_opt.models.plant.composite_centre_of_mass`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from adcs_opt import backend as bk
from adcs_opt.errors import AdcsOptError


class DeploymentError(AdcsOptError):
    """Invalid deployment timing."""


@dataclass(frozen=True)
class Deployment:
    """Uniform deployment from ``start_s`` over ``duration_s`` [s].

    ``duration_s = 0`` means deployed from the start (``start_s`` must then be 0): an instantaneous
    jump of the inertia part-way through a run would change ``J w`` without any torque, so a
    deployment during the run needs a finite duration.
    """

    start_s: float = 0.0
    duration_s: float = 0.0

    def __post_init__(self):
        for name in ("start_s", "duration_s"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0.0):
                raise DeploymentError(f"Deployment.{name}: got {v!r}; allowed: finite, >= 0 s")
        if self.duration_s == 0.0 and self.start_s > 0.0:
            raise DeploymentError(
                f"Deployment.duration_s: got 0 with start_s = {self.start_s!r}; an instantaneous deployment "
                "part-way would break angular-momentum conservation: give a finite deploy_duration_s"
            )

    def fraction(self, t):
        """Deployed fraction ``s(t)`` in [0, 1]."""
        if self.duration_s == 0.0:
            return bk.where(t >= self.start_s, 1.0 + 0.0 * t, 0.0 * t)
        return bk.clip((t - self.start_s) / self.duration_s, 0.0, 1.0)

    def rate(self, t):
        """``ds/dt`` [1/s]: ``1 / duration`` while deploying, else 0.

        The rate jumps at the start and end of a uniform deployment, so a fixed-step RK4 step
        straddling either instant is only first-order accurate there (relative momentum error
        ~6e-4 for a 0.1 s step and a 60 s boom deployment; it halves with the step).
        """
        if self.duration_s == 0.0:
            return 0.0 * t
        moving = (t > self.start_s) * (t < self.start_s + self.duration_s)
        return bk.where(moving, 1.0 / self.duration_s + 0.0 * t, 0.0 * t)


@dataclass(frozen=True)
class MassProperties:
    """Mass properties of a deployable about the hub's centre of mass, body frame (numpy or CasADi).

    ``mass_kg`` [kg]; ``first_moment_B = int r dm`` [kg m]; ``inertia_B = int ((r.r) I - r r^T) dm``
    [kg m^2], both about the hub's centre of mass and without any centre-of-mass correction.
    """

    mass_kg: Any
    first_moment_B: Any
    inertia_B: Any


@dataclass(frozen=True)
class ScheduledMass:
    """:class:`MassSchedule` at one deployed fraction: values and their ``d/ds``."""

    mass_kg: float  #: [kg], constant
    inertia_B: Any  #: [kg m^2] about the hub CoM
    inertia_ds_B: Any  #: ``d inertia_B / ds`` [kg m^2]
    first_moment_B: Any  #: [kg m] about the hub CoM
    first_moment_ds_B: Any  #: ``d first_moment_B / ds`` [kg m]


class MassSchedule:
    """``s -> (J(s), dJ/ds, S(s), dS/ds)`` compiled once from a backend-generic ``properties(s)``.

    The derivatives are CasADi's exact ones of the same expressions; the mass must not depend on ``s``.
    """

    def __init__(self, properties: Callable[[Any], MassProperties], name: str):
        s = ca.SX.sym("s")
        mp = properties(s)
        mass = mp.mass_kg
        if bk.is_symbolic(mass):
            if ca.depends_on(ca.SX(mass), s):
                raise DeploymentError(
                    f"MassSchedule {name!r}: the mass depends on the deployed fraction; allowed: constant"
                )
            mass = ca.evalf(ca.SX(mass))
        self.mass_kg = float(mass)
        J, S = mp.inertia_B, ca.reshape(ca.SX(mp.first_moment_B), 3, 1)
        dJ = ca.reshape(ca.jacobian(ca.vec(J), s), 3, 3)
        dS = ca.jacobian(S, s)
        self._fn = ca.Function(name, [s], [J, dJ, S, dS], ["s"], ["J", "dJ_ds", "S", "dS_ds"])

    def __call__(self, s) -> ScheduledMass:
        J, dJ, S, dS = self._fn(s)
        if not (bk.is_symbolic(s) and not isinstance(s, ca.DM)):
            J, dJ = np.array(J.full()), np.array(dJ.full())
            S, dS = np.array(S.full()).reshape(3), np.array(dS.full()).reshape(3)
        return ScheduledMass(self.mass_kg, J, dJ, S, dS)
