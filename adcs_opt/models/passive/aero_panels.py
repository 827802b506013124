"""Aerodynamic stabilisation panels in a "shuttlecock" arrangement (seed section 7.1.4, eq. 24-26).

``n`` flat rectangular panels (length ``l`` along the panel, width ``w``, mass ``m_p``) are hinged
on the rear of the body at axial position ``x_h`` along the flight axis ``a`` (a body axis) and
radius ``R_h``, spaced evenly in azimuth (radial unit vectors ``e_i``). At aperture angle
``alpha`` (between the panel and ``-a``) the panel runs along ``u_i = -cos(alpha) a + sin(alpha) e_i``,
with centre ``c_i = x_h a + R_h e_i + l/2 u_i`` and normal ``n_i = u_i x (a x e_i)``.

Drag per panel (eq. 24, 25, a plate wetted on one side or the other)::

    f_i = -1/2 rho |v|^2 C_D A |n_i . v_hat| v_hat,      tau_i = (c_i - r_cm) x f_i   (eq. 26)

``|x| = H(x) x + H(-x)(-x)``: the seed's Heaviside projection applied to both faces, written
branch-free. Deployment rotates the panels uniformly in time from ``stowed_angle`` (default 180 deg:
folded forward along the body sides) to the aperture angle; the inertia about the hub's centre of mass
``sum m_p/12 (w^2 u u^T + l^2 t t^T + (l^2 + w^2) n n^T) + m_p ((c.c) I - c c^T)``, the first moment
``sum m_p c`` and their exact rates enter the plant, which subtracts the single parallel-axis term
``M ((r_cm.r_cm) I - r_cm r_cm^T)`` of all deployables together (``J_dot w``). The lever arms are
taken from the composite centre of mass ``r_cm`` the plant passes in ``ctx.r_cm_B`` (booms included).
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


class AeroPanelError(AdcsOptError):
    """Invalid panel geometry."""


@dataclass(frozen=True)
class AeroPanelSpec:
    """Shuttlecock geometry: ``count`` panels [-], sizes [m], mass [kg], angles [rad], flight axis (body)."""

    count: int = 4
    length_m: float = 0.3
    width_m: float = 0.1
    mass_kg: float = 0.05
    aperture_rad: float = np.deg2rad(30.0)
    stowed_angle_rad: float = np.pi
    hinge_axial_m: float = -0.17
    hinge_radius_m: float = 0.05
    axis_B: tuple = (1.0, 0.0, 0.0)
    drag_coefficient: float = 2.2

    def __post_init__(self):
        if isinstance(self.count, bool) or not isinstance(self.count, (int, np.integer)) or not 2 <= self.count <= 16:
            raise AeroPanelError(f"AeroPanelSpec.count: got {self.count!r}; allowed: an integer 2..16")
        for name in ("length_m", "width_m", "mass_kg", "drag_coefficient"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise AeroPanelError(f"AeroPanelSpec.{name}: got {v!r}; allowed: finite, > 0")
        for name in ("aperture_rad", "stowed_angle_rad"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0.0 <= v <= np.pi):
                raise AeroPanelError(f"AeroPanelSpec.{name}: got {v!r}; allowed: 0..pi rad")
        a = np.asarray(self.axis_B, dtype=float)
        if a.shape != (3,) or np.linalg.norm(a) == 0:
            raise AeroPanelError(f"AeroPanelSpec.axis_B: got {self.axis_B!r}; allowed: a non-zero 3-vector")
        object.__setattr__(self, "axis_B", tuple(a / np.linalg.norm(a)))

    def radial_axes(self) -> list[np.ndarray]:
        a = np.asarray(self.axis_B)
        ref = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        e1 = np.cross(a, ref)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(a, e1)
        return [
            np.cos(2 * np.pi * i / self.count) * e1 + np.sin(2 * np.pi * i / self.count) * e2 for i in range(self.count)
        ]


def panel_geometry(spec: AeroPanelSpec, alpha):
    """Per panel ``(centre c_i, unit along u_i, unit across t_i, normal n_i)`` at aperture ``alpha``."""
    a = np.asarray(spec.axis_B)
    ca_, sa = bk.cos(alpha), bk.sin(alpha)
    out = []
    for e in spec.radial_axes():
        t = np.cross(a, e)
        u = [-ca_ * a[k] + sa * e[k] for k in range(3)]
        n = [u[(k + 1) % 3] * t[(k + 2) % 3] - u[(k + 2) % 3] * t[(k + 1) % 3] for k in range(3)]
        c = [spec.hinge_axial_m * a[k] + spec.hinge_radius_m * e[k] + 0.5 * spec.length_m * u[k] for k in range(3)]
        out.append((c, u, t, n))
    return out


def panel_mass_properties(spec: AeroPanelSpec, alpha) -> MassProperties:
    """Mass [kg], first moment [kg m] and inertia [kg m^2] of the panels about the hub's centre of mass,
    body frame, at aperture ``alpha`` [rad] (no centre-of-mass correction)."""
    m, ell, w = spec.mass_kg, spec.length_m, spec.width_m
    J, S = None, None
    for c, u, t, n in panel_geometry(spec, alpha):
        own = (m / 12.0) * (w * w * _outer(u) + ell * ell * np.outer(t, t) + (ell * ell + w * w) * _outer(n))
        J_i = own + point_mass_inertia(c, m)
        S_i = bk.vec(*[m * ck for ck in c])
        J = J_i if J is None else J + J_i
        S = S_i if S is None else S + S_i
    return MassProperties(mass_kg=spec.count * m, first_moment_B=S, inertia_B=J)


def panel_inertia(spec: AeroPanelSpec, alpha, *, hub_mass_kg: float):
    """Added inertia [kg m^2] and centre-of-mass shift [m] of the panels alone at aperture ``alpha``."""
    mp = panel_mass_properties(spec, alpha)
    com = composite_centre_of_mass(mp.first_moment_B, hub_mass_kg=hub_mass_kg, device_mass_kg=mp.mass_kg)
    return mp.inertia_B - com.parallel_axis_B, com.r_cm_B


def _outer(v):
    return bk.mat([[v[i] * v[j] for j in range(3)] for i in range(3)])


class AeroPanels(PlantComponent):
    """Shuttlecock panels: drag torque about the composite centre of mass plus deployment inertia.

    The lever arms are ``c_i - ctx.r_cm_B``: the plant's composite centre of mass of all deployables
    (zero in a context built without deployables).

    Outputs: ``torque`` [N m], ``force`` [N], ``aperture`` [rad].
    """

    outputs = (Signal("torque", 3, "N m"), Signal("force", 3, "N"), Signal("aperture", 1, "rad"))

    def __init__(
        self,
        spec: AeroPanelSpec = AeroPanelSpec(),
        *,
        hub_mass_kg: float,
        deployment: Deployment | None = None,
        name: str = "aero_panels",
    ):
        if not (np.isfinite(hub_mass_kg) and hub_mass_kg > 0):
            raise AeroPanelError(f"AeroPanels.hub_mass_kg: got {hub_mass_kg!r}; allowed: > 0 kg")
        self.spec, self.hub_mass_kg, self.name = spec, float(hub_mass_kg), name
        self.deployment = Deployment() if deployment is None else deployment
        self._schedule = MassSchedule(lambda s: panel_mass_properties(spec, self._angle(s)), f"{name}_mass")

    def _angle(self, s):
        return self.spec.stowed_angle_rad + s * (self.spec.aperture_rad - self.spec.stowed_angle_rad)

    def evaluate(self, ctx: PlantContext, x, u, p) -> Contribution:
        s = self.deployment.fraction(ctx.t)
        s_dot = self.deployment.rate(ctx.t)
        alpha = self._angle(s)
        m = self._schedule(s)
        v = ctx.v_rel_B
        speed = bk.sqrt(bk.dot(v, v) + 1e-12)
        v_hat = v / speed
        q = 0.5 * ctx.env["rho"] * speed * speed * self.spec.drag_coefficient * self.spec.length_m * self.spec.width_m
        force, torque = 0.0 * v_hat, 0.0 * v_hat
        for c, _u, _t, n in panel_geometry(self.spec, alpha):
            f = -q * bk.fabs(bk.dot(bk.vec(*n), v_hat)) * v_hat
            arm = bk.vec(*c) - ctx.r_cm_B
            force = force + f
            torque = torque + bk.cross(arm, f)
        return Contribution(
            tau_B=torque,
            J_B=m.inertia_B,
            J_dot_B=m.inertia_ds_B * s_dot,
            mass_kg=m.mass_kg,
            first_moment_B=m.first_moment_B,
            first_moment_dot_B=m.first_moment_ds_B * s_dot,
            outputs={"torque": torque, "force": force, "aperture": alpha},
        )
