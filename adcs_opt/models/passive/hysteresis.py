"""Hysteresis rods: the Flatley & Henretty (1995) arctangent model, rod flux density as a state.

Limiting loop (Flatley & Henretty, "A magnetic hysteresis model", NASA CP-3299, 1995; also
Gerhardt & Palo, SSC10-XII-1, 2010, eq. 11-13)::

    B_lim(H) = 2/pi Bs atan(k (H -+ Hc)),   k = tan(pi Br / (2 Bs)) / Hc

(``-`` on the ascending branch, ``+`` on the descending one). Inside the loop the rod follows

    dB/dt = ((H - H_L) / (2 Hc))^2 (dB/dH)_lim H_dot,   (dB/dH)_lim = 2/pi k Bs cos^2(pi B / (2 Bs))

with ``H_L = tan(pi B / (2 Bs)) / k - sign(H_dot) Hc`` the field strength on the branch the rod
left: the slope is zero on that branch and reaches the limiting slope on the branch it approaches.
Multiplying through by ``cos^2`` gives the form used here, finite for ``|B| -> Bs``::

    dB/dt = 2/pi k Bs ((H + sign(H_dot) Hc) cos(u) - sin(u) / k)^2 / (2 Hc)^2 H_dot,  u = pi B / (2 Bs)

``H = (B_geo . e) / mu0`` is the geomagnetic field strength along the rod axis ``e`` and
``H_dot = (B_dot_B . e) / mu0`` its rate seen in the rotating body (``PlantContext.B_dot_B``).
The rod's moment is ``m = B V / mu0 e`` (seed eq. 23), its torque ``m x B`` (seed eq. 22).

Default material: the *apparent* (shape-dependent) loop of the CSSWE HyMu-80 rods, 1 mm diameter x
95 mm (Gerhardt & Palo 2010): Hc = 12 A/m, Br = 0.004 T, Bs = 0.025 T, the values also used in
Princeton Satellite Systems' CubeSat toolbox demo *MagneticHysteresisOrbit*.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.conventions import MU0
from adcs_opt.errors import AdcsOptError
from adcs_opt.models.context import PlantContext
from adcs_opt.models.plant import Contribution, PlantComponent, Signal


class HysteresisError(AdcsOptError):
    """Invalid hysteresis material or rod geometry."""


@dataclass(frozen=True)
class HysteresisMaterial:
    """Loop parameters: coercivity ``Hc`` [A/m], remanence ``Br`` [T], saturation ``Bs`` [T] (Br < Bs)."""

    Hc: float = 12.0
    Br: float = 0.004
    Bs: float = 0.025

    def __post_init__(self):
        for name in ("Hc", "Br", "Bs"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise HysteresisError(f"HysteresisMaterial.{name}: got {v!r}; allowed: finite, > 0")
        if not self.Br < self.Bs:
            raise HysteresisError(f"HysteresisMaterial.Br: got {self.Br!r} with Bs = {self.Bs!r}; allowed: Br < Bs")

    @property
    def k(self) -> float:
        """Loop shape constant ``tan(pi Br / (2 Bs)) / Hc`` [m/A]."""
        return float(np.tan(np.pi * self.Br / (2.0 * self.Bs)) / self.Hc)


def limiting_loop(H, material: HysteresisMaterial, *, ascending: bool):
    """Flux density on the ascending (or descending) limiting branch [T] at field strength ``H`` [A/m]."""
    shift = -material.Hc if ascending else material.Hc
    return 2.0 / np.pi * material.Bs * bk.arctan(material.k * (H + shift))


def hysteresis_flux_rate(B_rod, H, H_dot, material: HysteresisMaterial):
    """``dB_rod/dt`` [T/s] of the Flatley & Henretty model (module docstring)."""
    k, Hc, Bs = material.k, material.Hc, material.Bs
    u = bk.clip(np.pi * B_rod / (2.0 * Bs), -0.5 * np.pi * (1 - 1e-9), 0.5 * np.pi * (1 - 1e-9))
    gap = (H + bk.sign(H_dot) * Hc) * bk.cos(u) - bk.sin(u) / k
    return 2.0 / np.pi * k * Bs * gap * gap / (4.0 * Hc * Hc) * H_dot


class HysteresisRod(PlantComponent):
    """A hysteresis rod along body axis ``axis_B`` of volume ``volume_m3``; state ``B_rod`` [T].

    Outputs: ``torque`` [N m], ``H`` [A/m] (field strength along the rod) and ``moment`` [A m^2].
    """

    states = (Signal("B_rod", 1, "T"),)
    outputs = (Signal("torque", 3, "N m"), Signal("H", 1, "A/m"), Signal("moment", 1, "A m^2"))

    def __init__(
        self,
        axis_B,
        *,
        volume_m3: float,
        material: HysteresisMaterial = HysteresisMaterial(),
        initial_flux_T: float = 0.0,
        name: str = "hysteresis_rod",
    ):
        e = np.asarray(axis_B, dtype=float)
        if e.shape != (3,) or not np.all(np.isfinite(e)) or np.linalg.norm(e) == 0:
            raise HysteresisError(
                f"HysteresisRod.axis_B: got {np.asarray(axis_B).tolist()}; allowed: a non-zero 3-vector"
            )
        if not (np.isfinite(volume_m3) and volume_m3 > 0):
            raise HysteresisError(f"HysteresisRod.volume_m3: got {volume_m3!r}; allowed: > 0 m^3")
        if not (np.isfinite(initial_flux_T) and abs(initial_flux_T) < material.Bs):
            raise HysteresisError(
                f"HysteresisRod.initial_flux_T: got {initial_flux_T!r}; allowed: |B| < Bs = {material.Bs}"
            )
        self.axis_B = e / np.linalg.norm(e)
        self.volume_m3 = float(volume_m3)
        self.material = material
        self.initial_flux_T = float(initial_flux_T)
        self.name = name

    def initial_state(self, *, omega0_BI_B=None) -> np.ndarray:
        return np.array([self.initial_flux_T])

    def evaluate(self, ctx: PlantContext, x, u, p) -> Contribution:
        e = self.axis_B
        H = bk.dot(e, ctx.B_B) / MU0
        H_dot = bk.dot(e, ctx.B_dot_B) / MU0
        B_rod = x[0]
        moment = B_rod * self.volume_m3 / MU0
        tau = bk.cross(moment * e, ctx.B_B)
        return Contribution(
            x_dot=hysteresis_flux_rate(B_rod, H, H_dot, self.material),
            tau_B=tau,
            outputs={"torque": tau, "H": H, "moment": moment},
        )
