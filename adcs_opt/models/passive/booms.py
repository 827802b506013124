"""Gravity-gradient booms: rods with solid-sphere tip masses, deploying uniformly (seed eq. 21).

About the hub's centre of mass ``O``, body frame, a boom of root ``rho``, unit direction ``d`` and
deployed length ``l = s L`` adds: rod (thin, uniform) about its centre ``c = rho + l/2 d``:
``m_r l^2 / 12 (I - d d^T)`` plus the parallel-axis term ``m_r ((c.c) I - c c^T)``; tip (solid
sphere of radius ``a``) at ``p = rho + l d``: ``2/5 m_t a^2 I + m_t ((p.p) I - p p^T)``; first
moment ``m_r c + m_t p`` (:func:`boom_mass_properties`). The total inertia about the (moving)
centre of mass is then::

    J_B = J_hub + sum_i (J_tip_i + J_rod_i) - M [ (r_cm . r_cm) I - r_cm r_cm^T ]

with ``M`` the total mass and ``r_cm = sum m c / M`` the centre-of-mass shift from the hub's (Wie
section 6.4; Markley & Crassidis section 3.3.4). In the plant the last term is applied once for all
deployables together (booms with aero panels), by :func:`adcs_opt.models.plant.build_plant`;
:func:`boom_inertia` gives it for the booms alone. ``J_hub`` is the plant's base inertia (hub
without booms, about its own centre of mass). Deployment is uniform in time, and the plant adds
``J_dot w``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.errors import AdcsOptError
from adcs_opt.models.context import PlantContext
from adcs_opt.models.passive.deployment import Deployment, MassProperties, MassSchedule
from adcs_opt.models.plant import (
    Contribution,
    PlantComponent,
    Signal,
    composite_centre_of_mass,
    point_mass_inertia,
)


class BoomError(AdcsOptError):
    """Invalid boom geometry or mass."""


@dataclass(frozen=True)
class BoomSpec:
    """One boom: root on the hub [m], unit direction, deployed length [m], rod and tip masses [kg], tip radius [m]."""

    root_B_m: tuple = (0.0, 0.0, 0.05)
    direction_B: tuple = (0.0, 0.0, 1.0)
    length_m: float = 1.0
    rod_mass_kg: float = 0.05
    tip_mass_kg: float = 0.1
    tip_radius_m: float = 0.02

    def __post_init__(self):
        d = np.asarray(self.direction_B, dtype=float)
        if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0:
            raise BoomError(f"BoomSpec.direction_B: got {self.direction_B!r}; allowed: a non-zero 3-vector")
        if np.asarray(self.root_B_m, dtype=float).shape != (3,):
            raise BoomError(f"BoomSpec.root_B_m: got {self.root_B_m!r}; allowed: a 3-vector [m]")
        for name in ("length_m", "rod_mass_kg", "tip_mass_kg", "tip_radius_m"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0.0):
                raise BoomError(f"BoomSpec.{name}: got {v!r}; allowed: finite, >= 0")
        object.__setattr__(self, "direction_B", tuple(d / np.linalg.norm(d)))


def boom_mass_properties(booms, s) -> MassProperties:
    """Mass [kg], first moment [kg m] and inertia [kg m^2] of the booms about the hub's centre of mass,
    body frame, at deployed fraction ``s`` (no centre-of-mass correction)."""
    J, S, mass = None, None, 0.0
    for b in booms:
        rho, d = np.asarray(b.root_B_m, float), np.asarray(b.direction_B, float)
        ell = s * b.length_m
        c = [rho[k] + 0.5 * ell * d[k] for k in range(3)]
        p = [rho[k] + ell * d[k] for k in range(3)]
        rod_self = (b.rod_mass_kg * ell * ell / 12.0) * (np.eye(3) - np.outer(d, d))
        tip_self = 0.4 * b.tip_mass_kg * b.tip_radius_m**2 * np.eye(3)
        J_i = point_mass_inertia(c, b.rod_mass_kg) + point_mass_inertia(p, b.tip_mass_kg) + rod_self + tip_self
        S_i = bk.vec(*[b.rod_mass_kg * c[k] + b.tip_mass_kg * p[k] for k in range(3)])
        J = J_i if J is None else J + J_i
        S = S_i if S is None else S + S_i
        mass += b.rod_mass_kg + b.tip_mass_kg
    return MassProperties(mass_kg=mass, first_moment_B=S, inertia_B=J)


def boom_inertia(booms, s, *, hub_mass_kg: float):
    """Added inertia ``J_B - J_hub`` [kg m^2] and centre-of-mass shift [m] of the booms alone at ``s``."""
    mp = boom_mass_properties(booms, s)
    com = composite_centre_of_mass(mp.first_moment_B, hub_mass_kg=hub_mass_kg, device_mass_kg=mp.mass_kg)
    return mp.inertia_B - com.parallel_axis_B, com.r_cm_B


class GravityGradientBooms(PlantComponent):
    """N deployable gravity-gradient booms (seed section 7.1.1): adds ``J_B(t)`` and ``J_dot_B(t)``.

    The contribution reports the booms' mass, first moment and inertia about the hub's centre of
    mass; the plant shifts the summed inertia of all deployables to their composite centre of mass.

    Outputs: ``deployed_fraction`` [-] and ``com_shift`` (3) [m], the composite centre-of-mass shift
    from the hub's (all deployables of the plant, ``ctx.r_cm_B``).
    """

    outputs = (Signal("deployed_fraction", 1, "-"), Signal("com_shift", 3, "m"))

    def __init__(self, booms, *, hub_mass_kg: float, deployment: Deployment | None = None, name: str = "gg_booms"):
        self.booms = tuple(booms)
        if not self.booms:
            raise BoomError("GravityGradientBooms.booms: got an empty list; allowed: at least one BoomSpec")
        if not (np.isfinite(hub_mass_kg) and hub_mass_kg > 0):
            raise BoomError(f"GravityGradientBooms.hub_mass_kg: got {hub_mass_kg!r}; allowed: > 0 kg")
        self.hub_mass_kg = float(hub_mass_kg)
        self.deployment = Deployment() if deployment is None else deployment
        self.name = name
        self._schedule = MassSchedule(lambda s: boom_mass_properties(self.booms, s), f"{name}_mass")

    def evaluate(self, ctx: PlantContext, x, u, p) -> Contribution:
        s = self.deployment.fraction(ctx.t)
        s_dot = self.deployment.rate(ctx.t)
        m = self._schedule(s)
        return Contribution(
            J_B=m.inertia_B,
            J_dot_B=m.inertia_ds_B * s_dot,
            mass_kg=m.mass_kg,
            first_moment_B=m.first_moment_B,
            first_moment_dot_B=m.first_moment_ds_B * s_dot,
            outputs={"deployed_fraction": s, "com_shift": ctx.r_cm_B},
        )
