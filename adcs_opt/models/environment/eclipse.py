"""Earth shadow: fraction of the solar disc seen from the spacecraft, 0 (umbra) .. 1 (full sun).

* ``conical``: the sun and the Earth as discs of apparent radii ``a = asin(R_sun / |s - r|)`` and
  ``b = asin(R_E / |r|)`` separated by the angle ``c`` between the directions to them; the visible
  fraction is ``1 - A_overlap / (pi a^2)`` with the circle-overlap area of Montenbruck & Gill,
  *Satellite Orbits* (2000), section 3.4.2 (umbra, penumbra and annular phases).
* ``cylindrical``: a shadow cylinder of radius R_E behind the Earth (Vallado, 4th ed.,
  algorithm 34 with parallel rays): 0 inside, 1 outside.

Branches use :func:`adcs_opt.backend.where`; arguments of ``acos``/``sqrt`` are clipped so every
branch is finite (both sides of ``where`` are evaluated).

Over an interval, :func:`eclipse_events` finds the penumbra and umbra entry and exit times from the same
conical geometry (:func:`shadow_geometry`): penumbra while ``c < a + b``, umbra while ``c < b - a``;
each crossing is located between samples by linear interpolation of ``c - (a +- b)`` (a smooth
function of time: with 10 s samples in LEO the time error is ~0.01 s). :func:`eclipse_fraction` is the
fraction of the interval in umbra or in penumbra + umbra, and :func:`beta_angle` the angle between the
sun direction and the orbit plane (Rickman, *Introduction to Orbital Mechanics and Spacecraft
Attitudes for Thermal Engineers*, NASA, 2014).
"""

from __future__ import annotations

from dataclasses import dataclass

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


def shadow_geometry(r_I, r_sun_I, *, earth_radius_m: float = R_EARTH_M):
    """Apparent radii of the sun ``a`` and of the Earth ``b`` and their separation ``c`` seen from the
    spacecraft [rad] (Montenbruck & Gill section 3.4.2): ``a = asin(R_sun / |s - r|)``,
    ``b = asin(R_E / |r|)``, ``c`` the angle between ``-r`` and ``s - r``. numpy (batched) and CasADi."""
    r_sun_I = _bcast(r_sun_I, r_I)
    r_I = _bcast(r_I, r_sun_I)
    d_sun = r_sun_I - r_I
    dist_sun, dist_earth = bk.norm(d_sun), bk.norm(r_I)
    a = bk.arcsin(bk.fmin(R_SUN_M / dist_sun, 1.0))
    b = bk.arcsin(bk.fmin(earth_radius_m / dist_earth, 1.0))
    cos_c = bk.dot(-r_I, d_sun) / (dist_earth * dist_sun)
    c = bk.arccos(bk.clip(cos_c, -1.0, 1.0))
    return a, b, c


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
    a, b, c = shadow_geometry(r_I, r_sun_I, earth_radius_m=earth_radius_m)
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


def beta_angle(r_I, v_I, r_sun_I):
    """Solar beta angle [rad] in ``[-pi/2, pi/2]``: ``asin(h_hat . s_hat)``, the angle between the
    direction to the sun and the orbit plane, positive on the side of the orbit angular momentum
    ``h = r x v`` (Rickman 2014, section on the beta angle). numpy (batched) and CasADi.

    ``r_sun_I`` is the geocentric sun position (:func:`sun_position_eci`); the parallax of the
    spacecraft's own position (< 3e-5 rad) is neglected by using the geocentric direction.
    """
    h = bk.cross(r_I, v_I)
    r_sun_I = _bcast(r_sun_I, h)
    return bk.arcsin(bk.clip(bk.dot(h, r_sun_I) / (bk.norm(h) * bk.norm(r_sun_I)), -1.0, 1.0))


class EclipseInputError(AdcsOptError):
    """Bad samples given to :func:`eclipse_events` (shapes, time order)."""


@dataclass(frozen=True)
class EclipseEvents:
    """Shadow crossings over a sampled interval [s] (conical model), each sorted.

    ``penumbra_entry_s`` / ``penumbra_exit_s`` bound the partial shadow (``c = a + b``), ``umbra_entry_s`` /
    ``umbra_exit_s`` the total one (``c = b - a``). An interval starting or ending in shadow has an exit
    without its entry (or the reverse). ``t_start_s``, ``t_end_s`` are the interval's ends.
    """

    penumbra_entry_s: np.ndarray
    penumbra_exit_s: np.ndarray
    umbra_entry_s: np.ndarray
    umbra_exit_s: np.ndarray
    t_start_s: float
    t_end_s: float


def _crossings(t, g):
    """Times where ``g`` changes sign (linear interpolation): ``(downward, upward)``."""
    s = g < 0.0
    k = np.flatnonzero(s[1:] != s[:-1])
    tc = t[k] - g[k] * (t[k + 1] - t[k]) / (g[k + 1] - g[k])
    down = s[k + 1]
    return tc[down], tc[~down]


def _samples(t_s, r_I, r_sun_I):
    t = np.asarray(t_s, dtype=float)
    r = np.asarray(r_I, dtype=float)
    s_ = np.asarray(r_sun_I, dtype=float)
    if t.ndim != 1 or t.size < 2 or not np.all(np.diff(t) > 0):
        raise EclipseInputError(f"eclipse_events: t_s has shape {t.shape}; allowed: (N,) increasing, N >= 2")
    if r.shape != (3, t.size) or s_.shape not in ((3,), (3, t.size)):
        raise EclipseInputError(
            f"eclipse_events: r_I {r.shape}, r_sun_I {s_.shape}; allowed: (3, {t.size}) and (3,) or (3, {t.size})"
        )
    return t, r, s_


def eclipse_events(t_s, r_I, r_sun_I, *, earth_radius_m: float = R_EARTH_M) -> EclipseEvents:
    """Penumbra and umbra entry and exit times along a sampled trajectory (conical shadow).

    Parameters
    ----------
    t_s : (N,) increasing sample times [s] (e.g. 10 s apart in LEO).
    r_I : (3, N) spacecraft positions, I frame [m].
    r_sun_I : (3, N) or (3,) geocentric sun positions, I frame [m].
    earth_radius_m : radius of the shadowing sphere [m].
    """
    t, r, s_ = _samples(t_s, r_I, r_sun_I)
    a, b, c = shadow_geometry(r, s_, earth_radius_m=earth_radius_m)
    pen_in, pen_out = _crossings(t, c - (a + b))
    umb_in, umb_out = _crossings(t, c - (b - a))
    return EclipseEvents(pen_in, pen_out, umb_in, umb_out, float(t[0]), float(t[-1]))


def _time_inside(entries, exits, t0, t1, inside_at_start):
    times = np.sort(np.concatenate([entries, exits]))
    inside, last, total = inside_at_start, t0, 0.0
    for tc in times:
        if inside:
            total += tc - last
        inside, last = not inside, tc
    if inside:
        total += t1 - last
    return total


def eclipse_fraction(t_s, r_I, r_sun_I, *, shadow: str = "umbra", earth_radius_m: float = R_EARTH_M) -> float:
    """Fraction of the sampled interval spent in the umbra (``shadow="umbra"``) or in any shadow,
    penumbra included (``"penumbra"``), from the crossings of :func:`eclipse_events`. Over one orbital
    period it is the eclipse fraction of that orbit."""
    if shadow not in ("umbra", "penumbra"):
        raise EclipseInputError(f"eclipse_fraction: shadow = {shadow!r}; allowed: ['umbra', 'penumbra']")
    t, r, s_ = _samples(t_s, r_I, r_sun_I)
    ev = eclipse_events(t, r, s_, earth_radius_m=earth_radius_m)
    a, b, c = shadow_geometry(r[:, :1], s_ if s_.ndim == 1 else s_[:, :1], earth_radius_m=earth_radius_m)
    if shadow == "umbra":
        inside0 = bool(np.asarray(c - (b - a)).ravel()[0] < 0.0)
        total = _time_inside(ev.umbra_entry_s, ev.umbra_exit_s, ev.t_start_s, ev.t_end_s, inside0)
    else:
        inside0 = bool(np.asarray(c - (a + b)).ravel()[0] < 0.0)
        total = _time_inside(ev.penumbra_entry_s, ev.penumbra_exit_s, ev.t_start_s, ev.t_end_s, inside0)
    return total / (ev.t_end_s - ev.t_start_s)
