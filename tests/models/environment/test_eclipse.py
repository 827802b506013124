"""Shadow models: full sun, umbra, monotonic penumbra, ORCASat eclipse duration vs closed form."""

from __future__ import annotations

import datetime as dt

import casadi as ca
import numpy as np
import pytest

from adcs_opt.backend import to_numpy
from adcs_opt.conventions import AU_M, MU_EARTH_M3_S2, R_EARTH_M
from adcs_opt.models.environment import illumination_fraction, sun_position_eci
from adcs_opt.models.environment.eclipse import EclipseModelError

SUN = np.array([AU_M, 0.0, 0.0])


def circular_orbit(a, inc, raan, t, u0=0.0):
    n = np.sqrt(MU_EARTH_M3_S2 / a**3)
    u = u0 + n * t
    cO, sO, ci, si = np.cos(raan), np.sin(raan), np.cos(inc), np.sin(inc)
    p_hat = np.array([cO, sO, 0.0])
    q_hat = np.array([-sO * ci, cO * ci, si])
    r = a * (np.outer(p_hat, np.cos(u)) + np.outer(q_hat, np.sin(u)))
    v = a * n * (np.outer(p_hat, -np.sin(u)) + np.outer(q_hat, np.cos(u)))
    return r, v, n


@pytest.mark.parametrize("model", ["conical", "cylindrical"])
def test_full_sun_and_umbra(model):
    r = np.array([[7e6, -7e6, 0.0], [0.0, 0.0, 7e6], [0.0, 0.0, 0.0]])
    f = illumination_fraction(r, SUN, model=model)
    assert np.allclose(f, [1.0, 0.0, 1.0])


def test_penumbra_monotonic_and_between_models():
    # Sweep a point at 400 km altitude from the sunlit side into the shadow.
    ang = np.linspace(np.deg2rad(100.0), np.deg2rad(180.0), 4001)
    rr = R_EARTH_M + 400e3
    r = rr * np.vstack([np.cos(ang), np.sin(ang), 0 * ang])
    f = illumination_fraction(r, SUN, model="conical")
    assert np.all(np.diff(f) <= 1e-12)
    pen = (f > 0.0) & (f < 1.0)
    assert pen.sum() > 5
    # penumbra of a LEO spacecraft lasts ~8 s: the angle span ~ 2 * R_sun/AU * (extra distance) / r
    span = np.rad2deg(ang[pen][-1] - ang[pen][0])
    assert 0.1 < span < 1.0
    fc = illumination_fraction(r, SUN, model="cylindrical")
    # the cylinder boundary lies inside the conical penumbra
    edge = ang[np.argmax(fc < 0.5)]
    assert ang[pen][0] <= edge <= ang[pen][-1]


def test_orcasat_eclipse_duration_matches_cylindrical_closed_form():
    # ORCASat (seed table 3): a = 6768.24 km, i = 51.64 deg, RAAN = 117.76 deg, epoch 2022-01-01 19:00 UT.
    a, inc, raan = 6768.24e3, np.deg2rad(51.64), np.deg2rad(117.76)
    epoch = dt.datetime(2022, 1, 1, 19)
    period = 2 * np.pi * np.sqrt(a**3 / MU_EARTH_M3_S2)
    t = np.linspace(0.0, period, 200001)
    r, v, _ = circular_orbit(a, inc, raan, t)
    s = sun_position_eci(epoch)
    h_hat = np.cross(r[:, 0], v[:, 0])
    h_hat /= np.linalg.norm(h_hat)
    beta = np.arcsin(h_hat @ s / np.linalg.norm(s))
    # Closed form (cylindrical shadow, circular orbit): fraction = acos(sqrt(1 - (R/a)^2) / cos(beta)) / pi
    fraction_ref = np.arccos(np.sqrt(1.0 - (R_EARTH_M / a) ** 2) / np.cos(beta)) / np.pi
    f_cyl = illumination_fraction(r, s, model="cylindrical")
    f_con = illumination_fraction(r, s, model="conical")
    frac_cyl = np.mean(f_cyl < 0.5)
    frac_con = np.mean(1.0 - f_con)
    assert frac_cyl == pytest.approx(fraction_ref, rel=5e-3)
    assert frac_con == pytest.approx(fraction_ref, rel=2e-2)
    assert 25.0 * 60 < fraction_ref * period < 40.0 * 60  # a 92-min ISS-like orbit: ~30-36 min of eclipse


def test_casadi_parity_and_errors():
    r, s = ca.SX.sym("r", 3), ca.SX.sym("s", 3)
    f = ca.Function("f", [r, s], [illumination_fraction(r, s), illumination_fraction(r, s, model="cylindrical")])
    rng = np.random.default_rng(3)
    for _ in range(30):
        ang = rng.uniform(150, 210)
        p = (R_EARTH_M + 500e3) * np.array([np.cos(np.deg2rad(ang)), np.sin(np.deg2rad(ang)), 0.0])
        con, cyl = f(p, SUN)
        assert float(con) == pytest.approx(float(illumination_fraction(p, SUN)), abs=1e-12)
        assert float(cyl) == pytest.approx(float(illumination_fraction(p, SUN, model="cylindrical")))
    with pytest.raises(EclipseModelError, match="allowed"):
        illumination_fraction(np.ones(3), SUN, model="flat")
    assert to_numpy(f(np.array([7e6, 0, 0]), SUN)[0]) == pytest.approx(1.0)


# ----------------------------------------------------------------------------- beta angle, events, fraction
def test_beta_angle_matches_the_published_element_formula():
    """Rickman (NASA, 2014, "Introduction to Orbital Mechanics and Spacecraft Attitudes for Thermal
    Engineers"): sin(beta) = cos(G) sin(raan) sin(i) - sin(G) cos(eps) cos(raan) sin(i) + sin(G) sin(eps) cos(i),
    G the ecliptic longitude of the sun and eps the obliquity."""
    from adcs_opt.models.environment.eclipse import beta_angle

    rng = np.random.default_rng(3)
    eps = np.deg2rad(23.44)
    for _ in range(20):
        G, raan, inc = rng.uniform(0, 2 * np.pi), rng.uniform(0, 2 * np.pi), rng.uniform(0, np.pi)
        sun = AU_M * np.array([np.cos(G), np.cos(eps) * np.sin(G), np.sin(eps) * np.sin(G)])
        r, v, _ = circular_orbit(7e6, inc, raan, np.array([0.0, 1000.0]))
        ref = np.arcsin(
            np.cos(G) * np.sin(raan) * np.sin(inc)
            - np.sin(G) * np.cos(eps) * np.cos(raan) * np.sin(inc)
            + np.sin(G) * np.sin(eps) * np.cos(inc)
        )
        assert np.allclose(beta_angle(r, v, sun), ref, atol=1e-12)  # constant along the orbit


@pytest.mark.parametrize("beta_deg", [0.0, 30.0, 60.0])
def test_eclipse_fraction_brackets_the_cylindrical_closed_form(beta_deg):
    """Closed form of the cylindrical shadow for a circular orbit at altitude h (Rickman 2014):
    f = acos(sqrt(h^2 + 2 R h) / ((R + h) cos beta)) / pi. The conical umbra is shorter and the penumbra
    longer; the cylinder's edge (the sun's centre on the Earth's limb) lies midway between them."""
    from adcs_opt.models.environment.eclipse import eclipse_events, eclipse_fraction

    h = 400e3
    a = R_EARTH_M + h
    n = np.sqrt(MU_EARTH_M3_S2 / a**3)
    t = np.linspace(0.0, 2 * np.pi / n, 556)  # one period, ~10 s samples
    beta = np.deg2rad(beta_deg)
    r, _, _ = circular_orbit(a, np.pi / 2, 0.0, t)  # orbit in the x-z plane, angular momentum along -y
    sun = AU_M * np.array([np.cos(beta), -np.sin(beta), 0.0])
    closed = np.arccos(np.sqrt(h * h + 2 * R_EARTH_M * h) / (a * np.cos(beta))) / np.pi
    f_umbra = eclipse_fraction(t, r, sun)
    f_pen = eclipse_fraction(t, r, sun, shadow="penumbra")
    assert f_umbra < closed < f_pen
    assert abs(0.5 * (f_umbra + f_pen) - closed) < 5e-5  # measured <= 1.5e-5 (0.08 s of a 92.6 min orbit)
    ev = eclipse_events(t, r, sun)
    assert len(ev.umbra_entry_s) == len(ev.umbra_exit_s) == 1
    # penumbra crossings last ~8 s in LEO at beta = 0 (the sun's 0.53 deg at the orbit rate), longer when grazing
    assert 8.0 < ev.umbra_entry_s[0] - ev.penumbra_entry_s[0] < 8.3 / np.cos(beta) ** 1.5
    assert ev.penumbra_entry_s[0] < ev.umbra_entry_s[0] < ev.umbra_exit_s[0] < ev.penumbra_exit_s[0]


def test_eclipse_events_agree_with_illumination_fraction():
    """The crossings bound where the same conical model (illumination_fraction) leaves 1 and reaches 0."""
    from adcs_opt.models.environment.eclipse import eclipse_events

    a = R_EARTH_M + 500e3
    t = np.arange(0.0, 6000.0, 10.0)
    r, _, n = circular_orbit(a, 0.9, 0.3, t)
    ev = eclipse_events(t, r, SUN)
    for t_in, level in ((ev.penumbra_entry_s[0], 1.0), (ev.umbra_entry_s[0], 0.0)):
        fine = np.array([t_in - 0.02, t_in + 0.02])
        rf, _, _ = circular_orbit(a, 0.9, 0.3, fine)
        f = illumination_fraction(rf, SUN)
        if level == 1.0:
            assert f[0] == 1.0 and f[1] < 1.0
        else:
            assert f[0] > 0.0 and f[1] == 0.0


def test_eclipse_fraction_of_the_orcasat_orbit_and_bad_input():
    from adcs_opt.models.environment.eclipse import EclipseInputError, eclipse_fraction

    a = 6768.24e3
    n = np.sqrt(MU_EARTH_M3_S2 / a**3)
    t = np.arange(0.0, 2 * np.pi / n, 5.0)
    r, _, _ = circular_orbit(a, np.deg2rad(51.64), np.deg2rad(117.76), t)
    s = sun_position_eci(dt.datetime(2022, 1, 1, 19))
    f = eclipse_fraction(t, r, s)
    assert 0.3 < f < 0.4  # ~35 min of a 92 min orbit at this beta angle
    with pytest.raises(EclipseInputError, match="increasing"):
        eclipse_fraction(t[::-1], r, s)
    with pytest.raises(EclipseInputError, match="shadow = 'full'"):
        eclipse_fraction(t, r, s, shadow="full")
