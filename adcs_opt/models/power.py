"""Power availability (seed section 11, Power Analysis block): body-mounted or fixed solar panels.

Each panel ``i`` has an outward normal ``n_i`` (body frame) and the electrical power ``P_i`` it
delivers in full sun at normal incidence at 1 AU; it delivers

    P_i * illumination * max(0, n_i . s_B) * (1 AU / d_sun)^2

(the cosine law of the seed; the shadow fraction from the eclipse model). The consumption side is
the actuators' logged ``power`` outputs; the run summary reports both and their balance.
"""

from __future__ import annotations

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.conventions import AU_M
from adcs_opt.errors import AdcsOptError
from adcs_opt.models.context import PlantContext
from adcs_opt.models.plant import Contribution, PlantComponent, Signal


class SolarArrayError(AdcsOptError):
    """Invalid solar-array parameter."""


class SolarArray(PlantComponent):
    """Solar panels fixed to the body; logs ``generated_power`` [W] (total) and ``panel_power`` per panel.

    Parameters
    ----------
    normals_B : (N, 3) outward panel normals, body frame (normalised here).
    peak_power_W : (N,) power of each panel in full sun at normal incidence, 1 AU [W].
    """

    def __init__(self, normals_B, peak_power_W, *, name: str = "solar_array"):
        n = np.asarray(normals_B, dtype=float)
        p = np.asarray(peak_power_W, dtype=float).ravel()
        if n.ndim != 2 or n.shape[1] != 3 or n.shape[0] < 1 or not np.all(np.isfinite(n)):
            raise SolarArrayError(f"SolarArray.normals_B: got shape {n.shape}; allowed: (N, 3) finite, N >= 1")
        if np.any(np.linalg.norm(n, axis=1) < 1e-9):
            raise SolarArrayError("SolarArray.normals_B: a normal is the zero vector; allowed: non-zero vectors")
        if p.shape != (n.shape[0],) or not np.all(np.isfinite(p)) or np.any(p < 0):
            raise SolarArrayError(
                f"SolarArray.peak_power_W: got {p.tolist()}; allowed: {n.shape[0]} finite values >= 0 [W]"
            )
        self.normals_B = n / np.linalg.norm(n, axis=1, keepdims=True)
        self.peak_power_W = p
        self.name = name
        self.outputs = (Signal("generated_power", 1, "W"), Signal("panel_power", n.shape[0], "W"))

    def evaluate(self, ctx: PlantContext, x, u, p) -> Contribution:
        scale = ctx.env["illumination"] * (AU_M / ctx.env["sun_distance"]) ** 2
        panels = [
            self.peak_power_W[i] * scale * bk.fmax(bk.dot(bk.vec(*self.normals_B[i]), ctx.sun_B), 0.0)
            for i in range(self.normals_B.shape[0])
        ]
        return Contribution(outputs={"generated_power": sum(panels), "panel_power": bk.vec(*panels)})
