"""Tests of adcs_opt.models.frames: published GMST, an independent library, frame geometry, parity."""

from __future__ import annotations

import datetime as dt
import math

import casadi as ca
import numpy as np
import pytest
from sgp4.propagation import gstime

from adcs_opt.conventions import OMEGA_EARTH_RAD_S
from adcs_opt.models import frames as fr
from adcs_opt.models.attitude import quat_to_dcm
from adcs_opt.models.orbit import kepler_to_eci, mean_motion

ORCA = dict(
    a_m=6768.24e3,
    e=0.00005,
    i_rad=math.radians(51.64),
    raan_rad=math.radians(117.76),
    argp_rad=math.radians(34.8),
    mean_anomaly_rad=math.radians(60.0),
)


def _states(n=7, seed=0):
    rng = np.random.default_rng(seed)
    els = [
        rng.uniform(6.8e6, 2e7, n),
        rng.uniform(0, 0.5, n),
        rng.uniform(0.01, np.pi - 0.01, n),
        rng.uniform(0, 2 * np.pi, n),
        rng.uniform(0, 2 * np.pi, n),
        rng.uniform(0, 2 * np.pi, n),
    ]
    return kepler_to_eci(*els)


# ----------------------------------------------------------------------------- time and sidereal angle
def test_julian_date_reference_epochs():
    assert fr.julian_date(dt.datetime(2000, 1, 1, 12)) == 2451545.0  # J2000.0
    assert fr.julian_date(dt.datetime(1992, 8, 20, 12, 14)) == pytest.approx(2448855.009722, abs=1e-6)  # Vallado 3-5
    aware = dt.datetime(2000, 1, 1, 14, tzinfo=dt.timezone(dt.timedelta(hours=2)))
    assert fr.julian_date(aware) == 2451545.0


def test_gmst_vallado_example_3_5():
    # Vallado, Fundamentals of Astrodynamics and Applications, Example 3-5: 1992 Aug 20, 12:14 UT1
    # -> GMST = 152.578787810 deg
    jd = fr.julian_date(dt.datetime(1992, 8, 20, 12, 14))
    assert math.degrees(fr.gmst_rad(jd)) == pytest.approx(152.578787810, abs=1e-8)  # measured 6e-10 deg


def test_gmst_matches_sgp4_gstime_and_earth_rate():
    rng = np.random.default_rng(4)
    jd = 2451545.0 + rng.uniform(-9000.0, 12000.0, 200)
    ours = fr.gmst_rad(jd)
    ref = np.array([gstime(j) for j in jd])
    d = np.angle(np.exp(1j * (ours - ref)))
    assert np.max(np.abs(d)) < 1e-10  # [rad]; the same IAU-82 series in an independent implementation
    assert np.all((ours >= 0) & (ours < 2 * np.pi))
    # the sidereal angle advances at the Earth rotation rate
    rate = np.angle(np.exp(1j * (fr.gmst_rad(jd + 0.01) - ours))) / 864.0
    assert np.allclose(rate, OMEGA_EARTH_RAD_S, rtol=1e-8)


# ----------------------------------------------------------------------------- ECI <-> ECEF
def test_eci_ecef_round_trip_batched_and_matrix_form():
    rng = np.random.default_rng(5)
    r_I = rng.normal(size=(3, 50)) * 7e6
    jd = 2459581.29 + np.linspace(0.0, 3.0, 50)
    th, A_b = fr.earth_orientation(jd)
    assert A_b.shape == (3, 3, 50)
    r_E = fr.eci_to_ecef(r_I, th, A_TEME_I=A_b)
    assert np.allclose(fr.ecef_to_eci(r_E, th, A_TEME_I=A_b), r_I, rtol=0, atol=1e-8)
    assert np.allclose(np.linalg.norm(r_E, axis=0), np.linalg.norm(r_I, axis=0), rtol=1e-15)
    for j in (0, 17, 49):
        A = fr.dcm_EI(th[j], A_TEME_I=fr.dcm_teme_from_gcrs(jd[j]))
        assert np.allclose(A @ A.T, np.eye(3), atol=1e-15) and np.linalg.det(A) == pytest.approx(1.0)
        # the binned matrix (0.01 day) differs from the exact one by < 1e-3 arcsec (~0.03 m here)
        assert np.allclose(A @ r_I[:, j], r_E[:, j], rtol=0, atol=0.05)


def test_greenwich_meridian_maps_to_ecef_x_axis():
    th = 1.234
    greenwich_TEME = np.array([math.cos(th), math.sin(th), 0.0])
    assert np.allclose(fr.teme_to_ecef(greenwich_TEME, th), [1.0, 0.0, 0.0], atol=1e-15)
    assert np.allclose(fr.eci_to_ecef(greenwich_TEME, th, A_TEME_I=np.eye(3)), [1.0, 0.0, 0.0], atol=1e-15)


# ----------------------------------------------------------------------------- GCRS <-> of-date frames
# Vallado, Fundamentals of Astrodynamics and Applications, 4th ed., example 3-15 (also Vallado et al.
# 2006, AIAA 2006-6753, the TEME example that the sgp4 package documents): 2004 April 6, 07:51:28.386009
# UTC, DUT1 = -0.4399619 s, DAT = 32 s (TT = UTC + 64.184 s). Published vectors [km]:
V_UTC = dt.datetime(2004, 4, 6, 7, 51, 28, 386009)
V_PEF = np.array([-1033.4750313, 7901.3055856, 6380.3445328])
V_TOD = np.array([5094.5147804, 6127.3664612, 6380.3445328])
V_MOD = np.array([5094.0283745, 6127.8708164, 6380.2485164])
V_TEME = np.array([5094.18016210, 6127.64465950, 6380.34453270])
V_GCRF = np.array([5102.5089579, 6123.0114007, 6378.1369282])  # IAU-76/FK5 with the EOP dPsi, dEps


def _vallado_dates():
    jd_utc = fr.julian_date(V_UTC)
    return jd_utc - 0.4399619 / 86400.0, jd_utc + 64.184 / 86400.0


def test_vallado_example_3_15_frame_chain():
    jd_ut1, jd_tt = _vallado_dates()
    # PEF -> TEME by GMST, then TEME -> GCRS: the published TEME vector to 0.1 mm
    r_teme = fr.ecef_to_teme(V_PEF, fr.gmst_rad(jd_ut1))
    assert np.max(np.abs(r_teme - V_TEME)) < 1e-6  # [km]; measured 1.0e-7 km
    # TEME -> GCRS: Vallado's result applies the IERS corrections dPsi = -0.052195", dEps = -0.003875"
    # (~1.7 m at this radius), which the package leaves out (its stated accuracy)
    r_I = fr.teme_to_gcrs(V_TEME, jd_tt)
    assert np.linalg.norm(r_I - V_GCRF) < 2e-3  # [km]; measured 0.94 m
    # the intermediate frames of date
    r_mod = np.asarray(fr.precession_dcm_MI(jd_tt)) @ V_GCRF
    assert np.linalg.norm(r_mod - V_MOD) < 1e-6  # precession alone: exact
    r_tod = fr.nutation_dcm_TM(jd_tt) @ V_MOD
    assert np.linalg.norm(r_tod - V_TOD) < 2e-3  # [km], the same EOP corrections
    # GAST: TOD -> PEF
    th = fr.gast_rad(jd_ut1, jd_tt)
    c, s = math.cos(th), math.sin(th)
    assert np.linalg.norm(np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) @ V_TOD - V_PEF) < 1e-6


def test_teme_to_gcrs_of_sgp4_velocity_example():
    # The same example's TEME velocity (AIAA 2006-6753) and its J2000 value [km/s]
    v_teme = np.array([-4.746131487, 0.785818041, 5.531931288])
    v_gcrf = np.array([-4.743220157, 0.790536497, 5.533755272])
    _, jd_tt = _vallado_dates()
    assert np.linalg.norm(fr.teme_to_gcrs(v_teme, jd_tt) - v_gcrf) < 2e-6  # [km/s]


def test_precession_nutation_against_erfa():
    """Independent library: ERFA (pyerfa, the C port of IAU SOFA): pmat76, nutm80, nut80, eqeq94, and
    the full IAU-2006/2000A chain c2t06a, over 1990-2050."""
    erfa = pytest.importorskip("erfa")
    rng = np.random.default_rng(11)
    for jd in 2451545.0 + rng.uniform(-3650.0, 18250.0, 25):
        assert np.max(np.abs(np.asarray(fr.precession_dcm_MI(jd)) - erfa.pmat76(jd, 0.0))) < 1e-14
        assert np.max(np.abs(fr.nutation_dcm_TM(jd) - erfa.nutm80(jd, 0.0))) < 1e-14
        dpsi, deps = fr.nutation_iau80(jd)
        ref = erfa.nut80(jd, 0.0)
        assert abs(dpsi - ref[0]) < 1e-15 and abs(deps - ref[1]) < 1e-15
        assert abs(fr.equation_of_equinoxes(jd) - erfa.eqeq94(jd, 0.0)) < 1e-15
        # the whole GCRS -> Earth-fixed rotation against IAU-2006/2000A (no polar motion): the
        # IAU-76/FK5 reduction without IERS corrections differs by ~0.05 arcsec (2.4e-7 rad)
        A_ref = erfa.c2t06a(jd, 0.0, jd, 0.0, 0.0, 0.0)
        A = fr.dcm_EI(fr.gmst_rad(jd), A_TEME_I=fr.dcm_teme_from_gcrs(jd))
        assert np.max(np.abs(A - A_ref)) < 1e-6  # [rad]; measured below 4e-7


def test_gcrs_differs_from_mean_of_date_by_the_precession():
    # in 2022 the precession since J2000 is 22 x 50.3" = 0.307 deg (the frame change of issue 15)
    jd = fr.julian_date(dt.datetime(2022, 1, 1, 19))
    A = np.asarray(fr.precession_dcm_MI(jd))
    angle = math.degrees(math.acos((np.trace(A) - 1.0) / 2.0))
    assert angle == pytest.approx(0.307, abs=0.005)


def test_atmosphere_relative_velocity():
    r, v = kepler_to_eci(**ORCA)
    w = np.array([0.0, 0.0, OMEGA_EARTH_RAD_S])
    assert np.allclose(fr.atmosphere_relative_velocity_I(r, v), v - np.cross(w, r), rtol=1e-15)


# ----------------------------------------------------------------------------- LVLH
def test_lvlh_orthonormal_right_handed_nadir_and_negative_orbit_normal():
    r, v = _states()
    for j in range(r.shape[1]):
        A = fr.lvlh_dcm_OI(r[:, j], v[:, j])
        assert np.allclose(A @ A.T, np.eye(3), atol=1e-14)
        assert np.linalg.det(A) == pytest.approx(1.0, abs=1e-14)
        assert np.allclose(np.cross(A[0], A[1]), A[2], atol=1e-14)  # o1 x o2 = o3
        assert np.allclose(A[2], -r[:, j] / np.linalg.norm(r[:, j]), atol=1e-15)  # o3 nadir
        h = np.cross(r[:, j], v[:, j])
        assert np.allclose(A[1], -h / np.linalg.norm(h), atol=1e-15)  # o2 opposite the angular momentum
        assert A[0] @ v[:, j] > 0  # o1 has the sense of the flight direction
        assert np.allclose(A @ (-r[:, j]), [0, 0, np.linalg.norm(r[:, j])], atol=1e-6)


def test_lvlh_o1_along_velocity_for_circular_orbit():
    r, v = kepler_to_eci(**dict(ORCA, e=0.0))
    A = fr.lvlh_dcm_OI(r, v)
    assert np.allclose(A[0], v / np.linalg.norm(v), atol=1e-14)


def test_lvlh_quaternion_matches_dcm():
    r, v = _states(4, seed=9)
    for j in range(4):
        q = fr.lvlh_quat_OI(r[:, j], v[:, j])
        assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-15)
        assert np.allclose(quat_to_dcm(q), fr.lvlh_dcm_OI(r[:, j], v[:, j]), atol=1e-14)


def test_lvlh_rate_matches_finite_difference_of_A_OI_on_eccentric_orbit():
    # A_OI_dot = -[w_OI_O x] A_OI (M&C eq. 3.21); measured on a Keplerian orbit with e = 0.2
    el = dict(ORCA, e=0.2, a_m=9.0e6)
    n = mean_motion(el["a_m"])
    dt_s = 0.05
    for M in (0.0, 1.0, 2.5):
        states = [kepler_to_eci(**dict(el, mean_anomaly_rad=M + n * k * dt_s)) for k in (-1, 0, 1)]
        A = [fr.lvlh_dcm_OI(s.r_I, s.v_I) for s in states]
        A_dot = (A[2] - A[0]) / (2 * dt_s)
        W = -A_dot @ A[1].T  # = [w x]
        w_fd = np.array([W[2, 1], W[0, 2], W[1, 0]])
        w = fr.lvlh_rate_OI_O(states[1].r_I, states[1].v_I)
        assert np.allclose(w, w_fd, rtol=0, atol=1e-8 * np.linalg.norm(w))  # central-difference error ~(n dt)^2/6
        assert w[1] < 0 and w[0] == 0 and w[2] == 0  # about -o2 (the positive orbit normal)
    # circular: the orbit rate is the mean motion
    s = kepler_to_eci(**dict(ORCA, e=0.0))
    assert fr.lvlh_rate_OI_O(s.r_I, s.v_I)[1] == pytest.approx(-mean_motion(ORCA["a_m"]), rel=1e-14)


# ----------------------------------------------------------------------------- numpy / CasADi parity
def test_frames_numpy_casadi_parity():
    A_PN = fr.dcm_teme_from_gcrs(2459581.29)
    r, v, th = ca.SX.sym("r", 3), ca.SX.sym("v", 3), ca.SX.sym("th")
    f = ca.Function(
        "frames",
        [r, v, th],
        [
            fr.lvlh_dcm_OI(r, v),
            fr.lvlh_rate_OI_O(r, v),
            fr.lvlh_quat_OI(r, v),
            fr.dcm_EI(th, A_TEME_I=A_PN),
            fr.eci_to_ecef(r, th, A_TEME_I=A_PN),
            fr.ecef_to_eci(r, th, A_TEME_I=A_PN),
            fr.precession_dcm_MI(th * 100.0 + 2451545.0),
            fr.atmosphere_relative_velocity_I(r, v),
        ],
    )
    rs, vs = _states(5, seed=2)
    for j in range(5):
        rj, vj, tj = rs[:, j], vs[:, j], 0.7 * j
        out = [np.array(x) for x in f(rj, vj, tj)]
        ref = [
            fr.lvlh_dcm_OI(rj, vj),
            fr.lvlh_rate_OI_O(rj, vj),
            fr.lvlh_quat_OI(rj, vj),
            fr.dcm_EI(tj, A_TEME_I=A_PN),
            fr.eci_to_ecef(rj, tj, A_TEME_I=A_PN),
            fr.ecef_to_eci(rj, tj, A_TEME_I=A_PN),
            fr.precession_dcm_MI(tj * 100.0 + 2451545.0),
            fr.atmosphere_relative_velocity_I(rj, vj),
        ]
        for a, b in zip(out, ref):
            b = np.asarray(b, dtype=float)
            assert np.allclose(a.reshape(b.shape), b, rtol=1e-13, atol=1e-12 * max(1.0, np.max(np.abs(b))))
