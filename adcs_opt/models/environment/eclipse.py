"""Earth shadow: fraction of the solar disc seen from the spacecraft, 0 (umbra) .. 1 (full sun).

* ``conical``: the sun and the Earth as discs of apparent radii ``a = asin(R_sun / |s - r|)`` and
  ``b = asin(R_E / |r|)`` separated by the angle ``c`` between the directions to them; the visible
  fraction is ``1 - A_overlap / (pi a^2)`` with the circle-overlap area of Montenbruck & Gill,
  *Satellite Orbits* (2000), section 3.4.2 (umbra, penumbra and annular phases).
* ``cylindrical``: a shadow cylinder of radius R_E behind the Earth (Vallado, 4th ed.,
  algorithm 34 with parallel rays): 0 inside, 1 outside.

Branches use :func:`adcs_opt.backend.where`; arguments of ``acos``/``sqrt`` are clipped so every
branch is finite (both sides of ``where`` are evaluated).
"""

from __future__ import annotations

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.conventions import R_EARTH_M, R_SUN_M
from adcs_opt.errors import AdcsOptError

ECLIPSE_MODELS = ("conical", "cylindrical")


class EclipseModelError(AdcsOptError):
    """Unknown shadow model name."""


def _bcast(a, like):
    if not bk.is_symbolic(a, like) and np.ndim(like) == 2 and np.ndim(a) == 1:
        return a[:, None]
    return a


def illumination_fraction(r_I, r_sun_I, *, model: str = "conical", earth_radius_m: float = R_EARTH_M):
    """Fraction 0..1 of the solar disc visible from the spacecraft.

    Parameters
    ----------
    r_I : (3,) or (3, N) spacecraft position, ECI [m].
    r_sun_I : (3,) or (3, N) geocentric sun position, ECI [m] (:func:`sun_position_eci`).
    model : ``"conical"`` (umbra/penumbra) or ``"cylindrical"``.
    earth_radius_m : radius of the shadowing sphere [m] (spherical Earth).
    """
    if model not in ECLIPSE_MODELS:
        raise EclipseModelError(f"eclipse model: got {model!r}; allowed: {list(ECLIPSE_MODELS)}")
    r_sun_I = _bcast(r_sun_I, r_I)
    r_I = _bcast(r_I, r_sun_I)
    if model == "cylindrical":
        s_hat = r_sun_I / bk.norm(r_sun_I)
        along = bk.dot(r_I, s_hat)
        perp2 = bk.dot(r_I, r_I) - along * along
        shadow = (along < 0.0) * (perp2 < earth_radius_m**2)
        return bk.where(shadow, 0.0 * along, 1.0 + 0.0 * along)
    d_sun = r_sun_I - r_I
    dist_sun, dist_earth = bk.norm(d_sun), bk.norm(r_I)
    a = bk.arcsin(bk.fmin(R_SUN_M / dist_sun, 1.0))
    b = bk.arcsin(bk.fmin(earth_radius_m / dist_earth, 1.0))
    cos_c = bk.dot(-r_I, d_sun) / (dist_earth * dist_sun)
    c = bk.arccos(bk.clip(cos_c, -1.0, 1.0))
    # Partial overlap of two discs (M&G eq. 3.92-3.94), guarded for the branches not taken.
    c_safe = bk.fmax(c, 1e-12)
    x = (c_safe * c_safe + a * a - b * b) / (2.0 * c_safe)
    y = bk.sqrt(bk.fmax(a * a - x * x, 0.0))
    area = (
        a * a * bk.arccos(bk.clip(x / a, -1.0, 1.0))
        + b * b * bk.arccos(bk.clip((c_safe - x) / b, -1.0, 1.0))
        - c_safe * y
    )
    partial = 1.0 - area / (np.pi * a * a)
    annular = 1.0 - (b * b) / (a * a)
    full = c >= a + b
    inside = c <= bk.fabs(a - b)
    inner = bk.where(b >= a, 0.0 * c, annular)
    return bk.clip(bk.where(full, 1.0 + 0.0 * c, bk.where(inside, inner, partial)), 0.0, 1.0)
