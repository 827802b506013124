"""Permanent magnet: a fixed body dipole, torque ``m x B`` (seed eq. 22)."""

from __future__ import annotations

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.errors import AdcsOptError
from adcs_opt.models.context import PlantContext
from adcs_opt.models.plant import Contribution, PlantComponent, Signal


class MagnetError(AdcsOptError):
    """Invalid magnet dipole."""


class PermanentMagnet(PlantComponent):
    """Permanent magnet of body-frame moment ``dipole`` [A m^2] (tunable parameter); logs ``torque`` [N m]."""

    parameters = (Signal("dipole", 3, "A m^2"),)
    outputs = (Signal("torque", 3, "N m"),)

    def __init__(self, dipole_A_m2, *, name: str = "magnet"):
        m = np.asarray(dipole_A_m2, dtype=float)
        if m.shape != (3,) or not np.all(np.isfinite(m)):
            raise MagnetError(
                f"PermanentMagnet.dipole_A_m2: got {np.asarray(dipole_A_m2).tolist()}; "
                "allowed: 3 finite numbers [A m^2]"
            )
        self.dipole = m
        self.name = name

    def parameter_values(self) -> np.ndarray:
        return self.dipole.copy()

    def evaluate(self, ctx: PlantContext, x, u, p) -> Contribution:
        tau = bk.cross(p[0:3], ctx.B_B)
        return Contribution(tau_B=tau, outputs={"torque": tau})
