"""Disturbance torques as plant components (summed into the external torque of seed eq. 20).

Each component logs its torque as the output ``torque`` [N m] (body frame), so the plant's output
table shows every disturbance separately (e.g. column ``gravity_gradient.torque_x [N m]``).
"""

from __future__ import annotations

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.conventions import MU_EARTH_M3_S2
from adcs_opt.errors import AdcsOptError
from adcs_opt.models.context import PlantContext
from adcs_opt.models.disturbances.facets import (
    FacetedBody,
    aerodynamic_force_torque,
    box_body,
    solar_pressure_force_torque,
)
from adcs_opt.models.environment.gravity import gravity_gradient_torque
from adcs_opt.models.passive.magnet import PermanentMagnet
from adcs_opt.models.plant import Contribution, PlantComponent, Signal

_TORQUE = Signal("torque", 3, "N m")


class DisturbanceConfigError(AdcsOptError):
    """Invalid disturbance-component parameter."""


class GravityGradientDisturbance(PlantComponent):
    """Gravity-gradient torque ``3 mu / r^5 r_B x J r_B`` (M&C eq. 3.155) with the context inertia."""

    outputs = (_TORQUE,)

    def __init__(self, *, mu: float = MU_EARTH_M3_S2, name: str = "gravity_gradient"):
        if not (np.isfinite(mu) and mu > 0):
            raise DisturbanceConfigError(f"GravityGradientDisturbance.mu: got {mu!r}; allowed: > 0")
        self.mu = float(mu)
        self.name = name

    def evaluate(self, ctx: PlantContext, x, u, p) -> Contribution:
        tau = gravity_gradient_torque(ctx.r_B, ctx.J_B, mu=self.mu)
        return Contribution(tau_B=tau, outputs={"torque": tau})


class ResidualDipoleDisturbance(PermanentMagnet):
    """Residual (parasitic) magnetic dipole torque ``m x B_B`` (M&C section 3.3.6.1).

    The same body-fixed-dipole model as :class:`~adcs_opt.models.passive.magnet.PermanentMagnet` (seed
    eq. 22), under the disturbance's name; the dipole is the tunable parameter ``dipole`` [A m^2]
    (default: ORCASat, seed Table 3). Logs ``torque`` [N m].
    """

    def __init__(self, dipole_A_m2=(0.00707, 0.0, 0.00707), *, name: str = "residual_dipole"):
        super().__init__(dipole_A_m2, name=name)


class AerodynamicDisturbance(PlantComponent):
    """Drag torque of a faceted body in the co-rotating atmosphere (seed eq. 24-26)."""

    outputs = (_TORQUE, Signal("force", 3, "N"))

    def __init__(self, body: FacetedBody | None = None, *, name: str = "aero_drag"):
        self.body = box_body() if body is None else body
        self.name = name

    def evaluate(self, ctx: PlantContext, x, u, p) -> Contribution:
        ft = aerodynamic_force_torque(self.body, ctx.env["rho"], ctx.v_rel_B)
        # Facet centres are given about the hub's centre of mass; deployables may shift the composite one.
        tau = ft.torque_B - bk.cross(ctx.r_cm_B, ft.force_B)
        return Contribution(tau_B=tau, outputs={"torque": tau, "force": ft.force_B})


class SolarPressureDisturbance(PlantComponent):
    """Solar-radiation-pressure torque of a faceted body, scaled by the illumination fraction."""

    outputs = (_TORQUE, Signal("force", 3, "N"))

    def __init__(self, body: FacetedBody | None = None, *, name: str = "srp"):
        self.body = box_body() if body is None else body
        self.name = name

    def evaluate(self, ctx: PlantContext, x, u, p) -> Contribution:
        ft = solar_pressure_force_torque(
            self.body, ctx.sun_B, sun_distance_m=ctx.env["sun_distance"], illumination=ctx.env["illumination"]
        )
        tau = ft.torque_B - bk.cross(ctx.r_cm_B, ft.force_B)  # about the composite centre of mass
        return Contribution(tau_B=tau, outputs={"torque": tau, "force": ft.force_B})
