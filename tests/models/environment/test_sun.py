"""Low-precision sun against published almanac values; datetime/JD equivalence; CasADi parity."""

from __future__ import annotations

import datetime as dt

import casadi as ca
import numpy as np
import pytest

from adcs_opt.backend import to_numpy
from adcs_opt.conventions import AU_M
from adcs_opt.models.environment import sun_position_eci
from adcs_opt.models.frames import julian_date, precession_dcm_MI


def _ra_dec_deg(r, jd):
    """Right ascension and declination of date (mean equator and equinox of date) [deg]."""
    r = np.asarray(precession_dcm_MI(jd)) @ r
    n = np.linalg.norm(r)
    return np.degrees(np.arctan2(r[1], r[0])) % 360.0, np.degrees(np.arcsin(r[2] / n))


def test_vallado_example_5_1():
    # Vallado, Fundamentals of Astrodynamics and Applications, 4th ed., example 5-1:
    # 2 April 2006 0h UT1 -> r_sun = [146 186 212, 28 788 976, 12 481 064] km (mean of date): the
    # package's GCRS vector is precessed to the mean of date (IAU-76) for the comparison.
    when = dt.datetime(2006, 4, 2)
    r = np.asarray(precession_dcm_MI(julian_date(when))) @ sun_position_eci(when) / 1e3
    ref = np.array([146186212.0, 28788976.0, 12481064.0])
    angle = np.degrees(np.arccos(r @ ref / np.linalg.norm(r) / np.linalg.norm(ref)))
    assert angle < 1e-3
    assert abs(np.linalg.norm(r) - np.linalg.norm(ref)) < 100.0


@pytest.mark.parametrize(
    "when, ra, dec",
    [
        # USNO / Astronomical Almanac 2024: March equinox 20 Mar 03:06 UT, June solstice 20 Jun 20:51 UT
        # (apparent longitude 0 and 90 deg); obliquity of date 23.436 deg.
        (dt.datetime(2024, 3, 20, 3, 6), 0.0, 0.0),
        (dt.datetime(2024, 6, 20, 20, 51), 90.0, 23.436),
        (dt.datetime(2024, 9, 22, 12, 44), 180.0, 0.0),
        (dt.datetime(2024, 12, 21, 9, 20), 270.0, -23.436),
    ],
)
def test_equinoxes_and_solstices_2024_within_0p01_deg(when, ra, dec):
    r_ra, r_dec = _ra_dec_deg(sun_position_eci(when), julian_date(when))
    assert abs((r_ra - ra + 180.0) % 360.0 - 180.0) < 0.01
    assert abs(r_dec - dec) < 0.01


def test_earth_sun_distance_perihelion_aphelion_2024():
    # USNO 2024: perihelion 3 Jan 00:39 UT at 0.98331 AU, aphelion 5 Jul 05:06 UT at 1.01670 AU.
    assert np.linalg.norm(sun_position_eci(dt.datetime(2024, 1, 3, 0, 39))) / AU_M == pytest.approx(0.98331, abs=1e-4)
    assert np.linalg.norm(sun_position_eci(dt.datetime(2024, 7, 5, 5, 6))) / AU_M == pytest.approx(1.01670, abs=1e-4)


def test_datetime_julian_date_and_timezones_agree():
    naive = dt.datetime(2022, 1, 1, 19, 0, 0)
    aware = dt.datetime(2022, 1, 1, 14, 0, 0, tzinfo=dt.timezone(dt.timedelta(hours=-5)))
    jd = julian_date(naive)
    assert np.allclose(sun_position_eci(naive), sun_position_eci(jd))
    assert np.allclose(sun_position_eci(aware), sun_position_eci(jd))
    batch = sun_position_eci(np.array([jd, jd + 1.0]))
    assert batch.shape == (3, 2)
    assert np.allclose(batch[:, 1], sun_position_eci(jd + 1.0))


def test_casadi_parity():
    jd = ca.SX.sym("jd")
    f = ca.Function("sun", [jd], [sun_position_eci(jd)])
    for d in (2459581.29, 2461000.5, 2462500.75):
        assert np.allclose(to_numpy(f(d)), sun_position_eci(d), rtol=1e-12)


# ----------------------------------------------------------------------------- against JPL DE421
def _de421():
    skyfield_api = pytest.importorskip("skyfield.api")
    skyfield_data = pytest.importorskip("skyfield_data")
    import os
    import warnings

    with warnings.catch_warnings():  # skyfield-data warns that its Earth-orientation file is old (unused here)
        warnings.simplefilter("ignore", RuntimeWarning)
        path = os.path.join(skyfield_data.get_skyfield_data_path(), "de421.bsp")
    return skyfield_api.load_file(path), skyfield_api.load.timescale(builtin=True)


def _angle_deg(a, b):
    c = np.sum(a * b, axis=0) / (np.linalg.norm(a, axis=0) * np.linalg.norm(b, axis=0))
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


@pytest.mark.parametrize("year, bound_deg", [(2022, 0.007), (2026, 0.01)])
def test_direction_against_de421_over_a_year(year, bound_deg):
    """Independent ephemeris: JPL DE421 (shipped in the PyPI package ``skyfield-data``) through skyfield,
    the apparent geocentric sun (light time, aberration) in the GCRS, every 6 h over a year.

    Vallado's algorithm is stated to 0.01 deg (1950-2050); measured maxima: 0.0066 deg in 2022, 0.0097 deg
    in 2026 (the worst year of 2020-2029); the mean error is ~0.003 deg. Before the I frame became the
    GCRS the same comparison gave 0.30-0.31 deg (the precession since 2000).
    """
    eph, ts = _de421()
    hours = np.arange(0.0, 365 * 24.0, 6.0)
    t = ts.utc(year, 1, 1, hours)
    ref = eph["earth"].at(t).observe(eph["sun"]).apparent().position.m
    jd = np.array([julian_date(dt.datetime(year, 1, 1) + dt.timedelta(hours=float(h))) for h in hours])
    ours = sun_position_eci(jd)
    err = _angle_deg(ours, ref)
    assert np.max(err) < bound_deg
    assert np.mean(err) < 0.005
    # distance: the almanac series is good to ~1e-4 relative
    assert np.max(np.abs(np.linalg.norm(ours, axis=0) / np.linalg.norm(ref, axis=0) - 1.0)) < 2e-4
