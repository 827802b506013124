"""Faceted body model and the aerodynamic and solar-radiation-pressure force/torque on it.

Each flat face ``i`` has an area ``A_i``, an outward unit normal ``n_i`` and a centre of pressure
``c_i`` relative to the centre of mass (body frame), with specular / diffuse reflectivities
``Cs_i``, ``Cd_i`` (absorbed ``1 - Cs - Cd``).

Drag (seed eq. 24-26; Markley & Crassidis section 3.3.6.3), one face::

    f_i = -1/2 rho |v|^2 C_D A_i max(cos a_i, 0) v_hat,   cos a_i = n_i . v_hat,   tau_i = c_i x f_i

``max(x, 0) = H(x) x`` is the seed's Heaviside projected area (eq. 25) written exactly and
branch-free (continuous, with a kink at grazing incidence), so it runs on CasADi as well.

Solar radiation pressure (Markley & Crassidis eq. 3.167; Wertz 1978 section 17.2)::

    f_i = -P A_i max(cos t_i, 0) [ 2 (Cd_i / 3 + Cs_i cos t_i) n_i + (1 - Cs_i) s_hat ],  cos t_i = n_i . s_hat

with ``P = nu Phi / c (1 AU / d)^2`` (``nu`` the illumination fraction, ``Phi`` the solar
constant at 1 AU, ``d`` the sun distance). Self-shadowing between faces is not modelled (exact for
convex bodies such as the box).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.conventions import AU_M, SOLAR_FLUX_W_M2, SPEED_OF_LIGHT_M_S
from adcs_opt.errors import AdcsOptError


class FacetedBodyError(AdcsOptError):
    """Inconsistent faceted-body data."""


@dataclass(frozen=True)
class FacetedBody:
    """Flat faces of the spacecraft (body frame B).

    Attributes
    ----------
    areas_m2 : (N,) face areas [m^2].
    normals_B : (3, N) outward unit normals [-].
    centres_B : (3, N) centres of pressure relative to the centre of mass [m].
    drag_coefficient : C_D [-] (2.2 for free-molecular flow on flat plates, Vallado section 8.6.2).
    specular : (N,) specular reflectivity Cs [-].
    diffuse : (N,) diffuse reflectivity Cd [-]; Cs + Cd <= 1.
    """

    areas_m2: np.ndarray
    normals_B: np.ndarray
    centres_B: np.ndarray
    drag_coefficient: float = 2.2
    specular: np.ndarray | None = None
    diffuse: np.ndarray | None = None

    def __post_init__(self):
        a = np.asarray(self.areas_m2, dtype=float).ravel()
        n = np.asarray(self.normals_B, dtype=float)
        c = np.asarray(self.centres_B, dtype=float)
        N = a.size
        if n.shape != (3, N) or c.shape != (3, N):
            raise FacetedBodyError(
                f"FacetedBody normals_B/centres_B: got shapes {n.shape}, {c.shape}; allowed: (3, {N})"
            )
        if np.any(~np.isfinite(a)) or np.any(a <= 0):
            raise FacetedBodyError(f"FacetedBody.areas_m2: got {a.tolist()}; allowed: finite values > 0")
        if not np.allclose(np.linalg.norm(n, axis=0), 1.0, atol=1e-9):
            raise FacetedBodyError("FacetedBody.normals_B: got non-unit normals; allowed: unit vectors")
        if not (np.isfinite(self.drag_coefficient) and 0.0 < self.drag_coefficient <= 5.0):
            raise FacetedBodyError(
                f"FacetedBody.drag_coefficient: got {self.drag_coefficient!r}; allowed: 0 < C_D <= 5"
            )
        cs = (
            np.full(N, 0.1) if self.specular is None else np.broadcast_to(np.asarray(self.specular, float), (N,)).copy()
        )
        cd = np.full(N, 0.2) if self.diffuse is None else np.broadcast_to(np.asarray(self.diffuse, float), (N,)).copy()
        if np.any(cs < 0) or np.any(cd < 0) or np.any(cs + cd > 1.0 + 1e-12):
            raise FacetedBodyError(
                f"FacetedBody specular/diffuse: got {cs.tolist()}, {cd.tolist()}; allowed: >= 0 with Cs + Cd <= 1"
            )
        object.__setattr__(self, "areas_m2", a)
        object.__setattr__(self, "normals_B", n)
        object.__setattr__(self, "centres_B", c)
        object.__setattr__(self, "specular", cs)
        object.__setattr__(self, "diffuse", cd)

    @property
    def n_faces(self) -> int:
        return int(self.areas_m2.size)


def box_body(
    dimensions_m=(0.34, 0.1, 0.1),
    *,
    centre_offset_B_m=(0.0, 0.0, 0.0),
    drag_coefficient: float = 2.2,
    specular: float = 0.1,
    diffuse: float = 0.2,
) -> FacetedBody:
    """Rectangular box with faces normal to +-b1, +-b2, +-b3.

    ``dimensions_m`` are the edge lengths along b1, b2, b3 [m] (default: a 3U CubeSat with its long
    axis on b1, the minor-inertia axis of the ORCASat inertia of seed table 3);
    ``centre_offset_B_m`` is the geometric centre relative to the centre of mass [m].
    """
    d = np.asarray(dimensions_m, dtype=float)
    if d.shape != (3,) or np.any(~np.isfinite(d)) or np.any(d <= 0):
        raise FacetedBodyError(f"box dimensions_m: got {np.asarray(dimensions_m).tolist()}; allowed: 3 lengths > 0")
    off = np.asarray(centre_offset_B_m, dtype=float)
    areas, normals, centres = [], [], []
    for k in range(3):
        i, j = [a for a in range(3) if a != k]
        for s in (1.0, -1.0):
            e = np.zeros(3)
            e[k] = s
            areas.append(d[i] * d[j])
            normals.append(e)
            centres.append(off + 0.5 * d[k] * e)
    return FacetedBody(np.array(areas), np.array(normals).T, np.array(centres).T, drag_coefficient, specular, diffuse)


@dataclass
class ForceTorque:
    """Force [N] and torque about the centre of mass [N m], body frame."""

    force_B: object
    torque_B: object


def aerodynamic_force_torque(body: FacetedBody, rho, v_rel_B) -> ForceTorque:
    """Drag force and torque (seed eq. 24-26) for density ``rho`` [kg/m^3] and relative wind ``v_rel_B`` [m/s]."""
    speed = bk.sqrt(bk.dot(v_rel_B, v_rel_B) + 1e-12)
    v_hat = v_rel_B / speed
    q = 0.5 * rho * speed * speed * body.drag_coefficient
    force = 0.0 * v_hat
    torque = 0.0 * v_hat
    for i in range(body.n_faces):
        n = body.normals_B[:, i]
        proj = bk.fmax(bk.dot(n, v_hat), 0.0) * float(body.areas_m2[i])
        f = -q * proj * v_hat
        force = force + f
        torque = torque + bk.cross(body.centres_B[:, i], f)
    return ForceTorque(force, torque)


def solar_pressure_force_torque(body: FacetedBody, sun_B, *, sun_distance_m, illumination) -> ForceTorque:
    """SRP force and torque for the unit sun vector ``sun_B`` (from the spacecraft), distance [m], fraction 0..1."""
    s_hat = sun_B / bk.sqrt(bk.dot(sun_B, sun_B) + 1e-30)
    ratio = AU_M / sun_distance_m
    P = illumination * SOLAR_FLUX_W_M2 / SPEED_OF_LIGHT_M_S * ratio * ratio
    force = 0.0 * s_hat
    torque = 0.0 * s_hat
    for i in range(body.n_faces):
        n = body.normals_B[:, i]
        cos_t = bk.dot(n, s_hat)
        lit = bk.fmax(cos_t, 0.0)
        cs, cd = float(body.specular[i]), float(body.diffuse[i])
        f = -P * float(body.areas_m2[i]) * lit * (2.0 * (cd / 3.0 + cs * lit) * n + (1.0 - cs) * s_hat)
        force = force + f
        torque = torque + bk.cross(body.centres_B[:, i], f)
    return ForceTorque(force, torque)
