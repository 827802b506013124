"""Physics tests of adcs_opt.models.orbit: invariants, closed forms, an independent propagator (SGP4)."""

from __future__ import annotations

import datetime as dt
import math

import casadi as ca
import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from adcs_opt.conventions import J2_EARTH, MU_EARTH_M3_S2, R_EARTH_M
from adcs_opt.models import orbit as o
from adcs_opt.models.frames import julian_date, teme_to_gcrs

# ORCASat orbit, seed Table 3
ORCA = dict(
    a_m=6768.24e3,
    e=0.00005,
    i_rad=math.radians(51.64),
    raan_rad=math.radians(117.76),
    argp_rad=math.radians(34.8),
    mean_anomaly_rad=math.radians(60.0),
)
# ISS TLE of 2008-09-20 (the widely reproduced example, e.g. Wikipedia "Two-line element set"); checksums valid
ISS_L1 = "1 25544U 98067A   08264.51782528 -.00002182  00000-0 -11606-4 0  2927"
ISS_L2 = "2 25544  51.6416 247.4627 0006703 130.5360 325.0288 15.72125391563537"


def _fix_checksum(line: str) -> str:
    from sgp4.io import compute_checksum

    return line[:68] + str(compute_checksum(line))


# ----------------------------------------------------------------------------- Kepler's equation
def test_solve_kepler_residual_at_machine_precision_including_e_near_one():
    es = np.concatenate([np.linspace(0.0, 0.99, 100), 1.0 - np.logspace(-2, -12, 60)])
    Ms = np.concatenate(
        [
            np.linspace(-np.pi, np.pi, 1001),
            np.logspace(-12, 0, 100),
            -np.logspace(-12, 0, 100),
            [0.0, 5.0 * np.pi, -100.0, 1e4],
        ]
    )
    e, M = np.meshgrid(es, Ms)
    E = o.solve_kepler(M, e)
    res = np.abs(E - e * np.sin(E) - M)
    ulp = np.spacing(np.abs(E) + np.abs(M) + 1e-300)
    # measured: max 1.9 ulp of |E| + |M| (4 iterations already suffice; 6 are used)
    assert np.max(res / ulp) <= 4.0
    assert np.all(np.isfinite(E))


def test_solve_kepler_against_high_precision_root():
    mpmath.mp.dps = 40
    rng = np.random.default_rng(3)
    for e, M in zip(np.r_[rng.uniform(0, 1, 20), 1 - 1e-9, 0.999], np.r_[rng.uniform(-np.pi, np.pi, 20), 1e-6, 3.0]):
        E = float(o.solve_kepler(M, e))
        E_ref = mpmath.findroot(lambda x, e=e, M=M: x - mpmath.mpf(e) * mpmath.sin(x) - mpmath.mpf(M), E)
        cond = (abs(M) + abs(E)) / (1.0 - e * math.cos(E))  # |dE/dM| times the size of the data
        assert abs(E - float(E_ref)) <= 4 * np.finfo(float).eps * cond + 1e-300


def test_solve_kepler_casadi_parity():
    M, e = ca.SX.sym("M"), ca.SX.sym("e")
    f = ca.Function("kep", [M, e], [o.solve_kepler(M, e)])
    for Mv, ev in [(0.3, 0.1), (-3.0, 0.95), (1e-7, 1 - 1e-10), (20.0, 0.5), (0.0, 0.0)]:
        assert float(f(Mv, ev)) == pytest.approx(float(o.solve_kepler(Mv, ev)), abs=1e-15, rel=1e-15)


# ----------------------------------------------------------------------------- elements <-> state
angle = st.floats(0.0, 2 * math.pi - 1e-9)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(
    a_km=st.floats(6700.0, 45000.0),
    e=st.floats(1e-4, 0.7),
    i=st.floats(1e-3, math.pi - 1e-3),
    raan=angle,
    argp=angle,
    M=angle,
)
def test_kepler_eci_round_trip(a_km, e, i, raan, argp, M):
    a = a_km * 1e3
    e = min(e, 1.0 - 1.01 * R_EARTH_M / a)  # perigee above the Earth
    if e < 1e-4:
        e = 1e-4
    r, v = o.kepler_to_eci(a, e, i, raan, argp, M)
    k = o.eci_to_kepler(r, v)
    wrap = lambda x: (x + math.pi) % (2 * math.pi) - math.pi  # noqa: E731
    assert k.a_m == pytest.approx(a, rel=1e-11)
    assert k.e == pytest.approx(e, abs=1e-12)
    assert k.i_rad == pytest.approx(i, abs=1e-11)
    # node, perigee and anomaly: conditioning ~ eps/sin(i) and eps/e
    tol = 1e-11 / min(math.sin(i), e)
    assert abs(wrap(k.raan_rad - raan)) < 1e-11 / math.sin(i)
    assert abs(wrap(k.argp_rad - argp)) < tol
    assert abs(wrap(k.mean_anomaly_rad - M)) < tol
    r2, v2 = o.kepler_to_eci(k.a_m, k.e, k.i_rad, k.raan_rad, k.argp_rad, k.mean_anomaly_rad)
    assert np.allclose(r2, r, rtol=0, atol=1e-7 * a) and np.allclose(v2, v, rtol=0, atol=1e-10 * np.linalg.norm(v))


def test_kepler_to_eci_orbit_geometry():
    r, v = o.kepler_to_eci(**ORCA)
    a, e = ORCA["a_m"], ORCA["e"]
    rn, vn = np.linalg.norm(r), np.linalg.norm(v)
    assert 0.5 * vn**2 - MU_EARTH_M3_S2 / rn == pytest.approx(-MU_EARTH_M3_S2 / (2 * a), rel=1e-13)  # vis-viva
    h = np.cross(r, v)
    assert np.linalg.norm(h) == pytest.approx(math.sqrt(MU_EARTH_M3_S2 * a * (1 - e**2)), rel=1e-13)
    assert math.acos(h[2] / np.linalg.norm(h)) == pytest.approx(ORCA["i_rad"], abs=1e-13)
    assert math.atan2(h[0], -h[1]) % (2 * math.pi) == pytest.approx(ORCA["raan_rad"], abs=1e-12)


def test_kepler_to_eci_batched_and_casadi_parity():
    rng = np.random.default_rng(7)
    n = 5
    els = [
        rng.uniform(7e6, 2e7, n),
        rng.uniform(0, 0.6, n),
        rng.uniform(0, np.pi, n),
        rng.uniform(0, 2 * np.pi, n),
        rng.uniform(0, 2 * np.pi, n),
        rng.uniform(-10, 10, n),
    ]
    rb, vb = o.kepler_to_eci(*els)
    assert rb.shape == (3, n) and vb.shape == (3, n)
    syms = [ca.SX.sym(s) for s in ("a", "e", "i", "O", "w", "M")]
    st_ = o.kepler_to_eci(*syms)
    f = ca.Function("k2e", syms, [st_.r_I, st_.v_I])
    for j in range(n):
        r_ca, v_ca = f(*[x[j] for x in els])
        r_np, v_np = o.kepler_to_eci(*[x[j] for x in els])
        assert np.allclose(np.array(r_ca).ravel(), r_np, rtol=1e-14, atol=1e-7)
        assert np.allclose(np.array(v_ca).ravel(), v_np, rtol=1e-14, atol=1e-10)
        assert np.allclose(rb[:, j], r_np, rtol=1e-14) and np.allclose(vb[:, j], v_np, rtol=1e-14)


# ----------------------------------------------------------------------------- gravity
def _potential_j2(r, *, central=True):
    rn = np.linalg.norm(r)
    u_j2 = -MU_EARTH_M3_S2 / rn * J2_EARTH * (R_EARTH_M / rn) ** 2 * 0.5 * (3 * (r[2] / rn) ** 2 - 1)
    return u_j2 + (MU_EARTH_M3_S2 / rn if central else 0.0)


def test_j2_acceleration_is_gradient_of_j2_potential():
    # U = mu/r [1 - J2 (R/r)^2 P2(sin phi)] (Vallado eq. 8-18); the J2 part by central differences (10 m)
    rng = np.random.default_rng(1)
    for _ in range(5):
        r = rng.normal(size=3)
        r *= rng.uniform(6.6e6, 8e6) / np.linalg.norm(r)
        g = np.array(
            [
                (_potential_j2(r + d, central=False) - _potential_j2(r - d, central=False)) / 20.0
                for d in 10.0 * np.eye(3)
            ]
        )
        a = o.two_body_j2_acceleration(r)
        a_j2 = a - o.two_body_acceleration(r)
        assert np.allclose(a_j2, g, rtol=0, atol=1e-10 * np.linalg.norm(g))
        assert 1e-4 < np.linalg.norm(a_j2) / np.linalg.norm(a) < 3e-3  # J2 is a ~1e-3 perturbation


def test_gravity_numpy_casadi_parity_and_batching():
    r = ca.SX.sym("r", 3)
    f2 = ca.Function("g2", [r], [o.two_body_acceleration(r)])
    fj = ca.Function("gj", [r], [o.two_body_j2_acceleration(r)])
    rng = np.random.default_rng(2)
    R = rng.normal(size=(3, 6)) * 7e6
    A2, AJ = o.two_body_acceleration(R), o.two_body_j2_acceleration(R)
    for j in range(6):
        assert np.allclose(np.array(f2(R[:, j])).ravel(), o.two_body_acceleration(R[:, j]), rtol=1e-14, atol=0)
        assert np.allclose(np.array(fj(R[:, j])).ravel(), o.two_body_j2_acceleration(R[:, j]), rtol=1e-14, atol=0)
        assert np.allclose(A2[:, j], o.two_body_acceleration(R[:, j]), rtol=1e-15)
        assert np.allclose(AJ[:, j], o.two_body_j2_acceleration(R[:, j]), rtol=1e-15)


# ----------------------------------------------------------------------------- propagation
def test_two_body_invariants_and_kepler_solution_over_ten_orbits():
    el = dict(ORCA, e=0.05, a_m=7.2e6)
    r0, v0 = o.kepler_to_eci(**el)
    T = o.orbital_period(el["a_m"])
    t = np.linspace(0.0, 10 * T, 2001)
    tr = o.propagate_orbit(t, r0, v0, model="two_body")
    energy = 0.5 * np.sum(tr.v_I**2, axis=0) - MU_EARTH_M3_S2 / np.linalg.norm(tr.r_I, axis=0)
    assert np.max(np.abs(energy / energy[0] - 1)) < 1e-10  # measured 2e-11 (e = 0.05)
    h = np.cross(tr.r_I, tr.v_I, axis=0)
    assert np.max(np.linalg.norm(h - h[:, :1], axis=0)) / np.linalg.norm(h[:, 0]) < 1e-10
    # against the closed-form Kepler solution M(t) = M0 + n t
    rk, _ = o.kepler_to_eci(
        *[np.full(t.shape, el[k]) for k in ("a_m", "e", "i_rad", "raan_rad", "argp_rad")],
        el["mean_anomaly_rad"] + o.mean_motion(el["a_m"]) * t,
    )
    assert np.max(np.linalg.norm(rk - tr.r_I, axis=0)) < 0.05  # [m]


def test_j2_invariants_energy_and_polar_angular_momentum():
    r0, v0 = o.kepler_to_eci(**ORCA)
    t = np.linspace(0.0, 3 * o.orbital_period(ORCA["a_m"]), 301)
    tr = o.propagate_orbit(t, r0, v0, model="j2")
    energy = 0.5 * np.sum(tr.v_I**2, axis=0) - np.array([_potential_j2(r) for r in tr.r_I.T])
    assert np.max(np.abs(energy / energy[0] - 1)) < 1e-10
    hz = np.cross(tr.r_I, tr.v_I, axis=0)[2]  # axisymmetric field: h . i3 conserved
    assert np.max(np.abs(hz / hz[0] - 1)) < 1e-10
    h = np.linalg.norm(np.cross(tr.r_I, tr.v_I, axis=0), axis=0)
    assert np.max(np.abs(h / h[0] - 1)) > 1e-5  # whereas |h| is not: J2 acts


def test_propagation_backwards_unsorted_and_repeated_times():
    r0, v0 = o.kepler_to_eci(**ORCA)
    T = o.orbital_period(ORCA["a_m"])
    t = np.array([0.3 * T, -0.5 * T, 0.0, 0.3 * T, -T])
    tr = o.propagate_orbit(t, r0, v0, model="two_body")
    n = o.mean_motion(ORCA["a_m"])
    for j, tj in enumerate(t):
        rk, vk = o.kepler_to_eci(
            *[ORCA[k] for k in ("a_m", "e", "i_rad", "raan_rad", "argp_rad")], ORCA["mean_anomaly_rad"] + n * tj
        )
        assert np.linalg.norm(tr.r_I[:, j] - rk) < 0.01
    assert np.array_equal(tr.t_s, t) and np.allclose(tr.r_I[:, 0], tr.r_I[:, 3])


def test_orcasat_j2_nodal_regression_rate_within_one_percent():
    r0, v0 = o.kepler_to_eci(**ORCA)
    t = np.linspace(0.0, 86400.0, 4001)
    tr = o.propagate_orbit(t, r0, v0, model="j2")
    k = o.eci_to_kepler(tr.r_I, tr.v_I)
    rate = np.polyfit(t, np.unwrap(k.raan_rad), 1)[0]  # least-squares trend of osculating RAAN over ~15 orbits
    ref = o.nodal_regression_rate_j2(ORCA["a_m"], ORCA["e"], ORCA["i_rad"])  # -1.0148e-6 rad/s = -5.02 deg/day
    assert math.degrees(ref) * 86400 == pytest.approx(-5.02, abs=0.01)
    assert rate == pytest.approx(ref, rel=0.01)  # measured -0.29 % (0.014 % with the mean a)


def test_period_and_mean_motion_geostationary():
    # a GEO of a = 42164.17 km has the sidereal-day period 86164.09 s (Vallado sec. 2.2)
    assert o.orbital_period(42164.17e3) == pytest.approx(86164.09, abs=1.0)
    assert o.mean_motion(42164.17e3) * o.orbital_period(42164.17e3) == pytest.approx(2 * math.pi, rel=1e-15)


# ----------------------------------------------------------------------------- SGP4 / TLE
def test_tle_epoch():
    ep = o.tle_epoch(ISS_L1, ISS_L2)  # 2008 day 264.51782528 = Sep 20, 12:25:40.104 UTC
    assert abs((ep - dt.datetime(2008, 9, 20, 12, 25, 40, 104192, tzinfo=dt.UTC)).total_seconds()) < 2e-6


def test_sgp4_matches_package_and_j2_propagator_over_one_orbit():
    from sgp4.api import Satrec

    ep = o.tle_epoch(ISS_L1, ISS_L2)
    T = 86400.0 / 15.72125391
    t = np.linspace(0.0, T, 400)
    s = o.propagate_sgp4(t, ISS_L1, ISS_L2, epoch_utc=ep)
    sat = Satrec.twoline2rv(ISS_L1, ISS_L2)
    _, r_km, v_km_s = sat.sgp4_tsince(t[-1] / 60.0)
    # The package's TEME output rotated to the GCRS (the rotation itself is checked against Vallado's
    # TEME -> J2000 example in test_frames.py); a rotation keeps the norms.
    jd = julian_date(ep) + t[-1] / 86400.0
    assert np.linalg.norm(s.r_I[:, -1] - teme_to_gcrs(1e3 * np.array(r_km), jd)) < 0.05  # same instant, in metres
    assert np.linalg.norm(s.v_I[:, -1] - teme_to_gcrs(1e3 * np.array(v_km_s), jd)) < 1e-4  # [m/s]
    assert np.linalg.norm(s.r_I[:, -1]) == pytest.approx(1e3 * np.linalg.norm(r_km), abs=1e-3)
    # TEME and GCRS differ by the precession since 2000 (8.7 years: 0.12 deg about the ecliptic pole),
    # up to ~14 km at this radius (8.9 km for this position)
    assert 5e3 < np.linalg.norm(s.r_I[:, -1] - 1e3 * np.array(r_km)) < 2e4
    assert 6.6e6 < np.min(np.linalg.norm(s.r_I, axis=0)) < np.max(np.linalg.norm(s.r_I, axis=0)) < 6.8e6
    j2 = o.propagate_orbit(t, s.r_I[:, 0], s.v_I[:, 0], model="j2")
    kep = o.propagate_orbit(t, s.r_I[:, 0], s.v_I[:, 0], model="two_body")
    d_j2 = np.max(np.linalg.norm(s.r_I - j2.r_I, axis=0))
    d_kep = np.max(np.linalg.norm(s.r_I - kep.r_I, axis=0))
    assert d_j2 < 1e3  # stated bound 1 km; measured 0.13 km (drag, J3/J4 and SGP4's theory remain)
    assert d_kep > 1e4  # and the test can tell: without J2, ~49 km


def test_sgp4_time_origin_from_scenario_epoch():
    ep = o.tle_epoch(ISS_L1, ISS_L2)
    a = o.propagate_sgp4(np.array([600.0]), ISS_L1, ISS_L2, epoch_utc=ep)
    b = o.propagate_sgp4(np.array([0.0]), ISS_L1, ISS_L2, epoch_utc=ep + dt.timedelta(seconds=600))
    assert np.linalg.norm(a.r_I - b.r_I) < 1e-3


@pytest.mark.parametrize(
    "l1, l2, match",
    [
        (ISS_L1[:-1] + "8", ISS_L2, "line 1: checksum digit is 8 but the line tallies to 7"),
        (ISS_L1, ISS_L2[:-1] + "0", "line 2: checksum"),
        (ISS_L1[:60], ISS_L2, "line 1: has 60 characters"),
        ("3" + ISS_L1[1:], ISS_L2, "line 1: must start with '1 '"),
        (ISS_L1, _fix_checksum(ISS_L2[:2] + "25545" + ISS_L2[7:]), "catalogue numbers differ"),
        (ISS_L1, 42, "line 2: expected a string"),
        (ISS_L1[:68] + "x", ISS_L2, "column 69 must be the checksum digit"),
        (_fix_checksum(ISS_L1[:18] + "08264.5178a528" + ISS_L1[32:]), ISS_L2, "unreadable epoch"),
    ],
)
def test_tle_errors(l1, l2, match):
    with pytest.raises(o.TLEError, match=match):
        o.propagate_sgp4(np.array([0.0]), l1, l2, epoch_utc=dt.datetime(2008, 9, 20))


def test_tle_trailing_whitespace_accepted():
    assert o.validate_tle(ISS_L1 + "  \n", ISS_L2 + " ") == (ISS_L1, ISS_L2)


# ----------------------------------------------------------------------------- error paths
def test_parameter_errors():
    with pytest.raises(o.OrbitError, match=r"KeplerElements.e = 1.0: allowed 0 <= e < 1"):
        o.KeplerElements(**dict(ORCA, e=1.0))
    with pytest.raises(o.OrbitError, match="perigee radius"):
        o.KeplerElements(**dict(ORCA, a_m=6000e3)).check_above_surface()
    with pytest.raises(o.OrbitError, match=r"KeplerElements.a_m = -1.0: allowed a > 0"):
        o.KeplerElements(**dict(ORCA, a_m=-1.0))
    with pytest.raises(o.OrbitError, match="i_rad"):
        o.KeplerElements(**dict(ORCA, i_rad=4.0))
    with pytest.raises(o.OrbitError, match="raan_rad = nan"):
        o.KeplerElements(**dict(ORCA, raan_rad=float("nan")))
    r0, v0 = o.kepler_to_eci(**ORCA)
    with pytest.raises(o.OrbitError, match=r"model = 'j4'; allowed: \['j2', 'two_body'\]"):
        o.propagate_orbit(np.array([1.0]), r0, v0, model="j4")
    with pytest.raises(o.OrbitError, match="finite 3-vectors"):
        o.propagate_orbit(np.array([1.0]), r0[:2], v0)
    with pytest.raises(o.OrbitError, match="finite times"):
        o.propagate_orbit(np.array([np.inf]), r0, v0)
    with pytest.raises(o.OrbitError, match="not a bound"):
        o.eci_to_kepler(r0, 2 * v0)
    with pytest.raises(o.OrbitError, match="expected a datetime"):
        o.propagate_sgp4(np.array([0.0]), ISS_L1, ISS_L2, epoch_utc="2008-09-20")


# ----------------------------------------------------------------------------- scenario builder
def test_orbit_trajectory_from_scenario_config():
    from adcs_opt.scenario.model import OrbitConfig

    cfg = OrbitConfig(
        "j2", ORCA["a_m"], ORCA["e"], ORCA["i_rad"], ORCA["raan_rad"], ORCA["argp_rad"], ORCA["mean_anomaly_rad"]
    )
    tr = o.orbit_trajectory(cfg, np.array([0.0, 10.0]), epoch_utc=dt.datetime(2022, 1, 1))
    assert np.allclose(tr.r_I[:, 0], o.kepler_to_eci(**ORCA).r_I, rtol=0, atol=1e-9)
    assert np.linalg.norm(tr.r_I[:, 1] - tr.r_I[:, 0]) == pytest.approx(10 * np.linalg.norm(tr.v_I[:, 0]), rel=1e-4)
    cfg = OrbitConfig("sgp4", tle_line1=ISS_L1, tle_line2=ISS_L2)
    ep = o.tle_epoch(ISS_L1, ISS_L2)
    tr = o.orbit_trajectory(cfg, np.array([0.0]), epoch_utc=ep)
    assert np.allclose(tr.r_I, o.propagate_sgp4(np.array([0.0]), ISS_L1, ISS_L2, epoch_utc=ep).r_I)
    with pytest.raises(o.OrbitError, match="KeplerElements.e = 1.5"):
        o.orbit_trajectory(OrbitConfig("j2", 7e6, 1.5, 0.0, 0.0, 0.0, 0.0), np.array([0.0]), epoch_utc=ep)


# ----------------------------------------------------------------------------- p / true-anomaly forms (issue 15)
MU_VALLADO = 398600.4418e9  # Vallado's mu [m^3/s^2]


def test_vallado_example_2_5_rv2coe_true_anomaly_and_semi_latus_rectum():
    # Vallado, Fundamentals of Astrodynamics and Applications, 4th ed., example 2-5:
    # r = [6524.834, 6862.875, 6448.296] km, v = [4.901327, 5.533756, -1.976341] km/s ->
    # p = 11067.790 km, a = 36127.343 km, e = 0.83285, i = 87.87, raan = 227.89, argp = 53.38, nu = 92.335 deg
    # (a perigee below the Earth's surface: elements are not rejected for it, check_above_surface is separate)
    r = np.array([6524.834, 6862.875, 6448.296]) * 1e3
    v = np.array([4.901327, 5.533756, -1.976341]) * 1e3
    el = o.eci_to_kepler(r, v, mu=MU_VALLADO)
    assert el.p_m / 1e3 == pytest.approx(11067.790, abs=0.01)
    assert el.a_m / 1e3 == pytest.approx(36127.343, abs=0.01)
    assert el.e == pytest.approx(0.83285, abs=1e-5)
    deg = np.degrees([el.i_rad, el.raan_rad, el.argp_rad, el.true_anomaly_rad])
    assert np.allclose(deg, [87.87, 227.89, 53.38, 92.335], atol=0.01)
    assert math.degrees(el.argument_of_latitude_rad) == pytest.approx(53.38493 + 92.33516, abs=1e-4)
    with pytest.raises(o.OrbitError, match="perigee radius"):
        el.check_above_surface()


def test_vallado_example_2_6_coe2rv_from_p_and_true_anomaly():
    # Example 2-6: p = 11067.790 km, e = 0.83285, i = 87.87, raan = 227.89, argp = 53.38, nu = 92.335 deg ->
    # r = [6525.368, 6861.532, 6449.119] km, v = [4.902279, 5.533140, -1.975710] km/s
    s = o.kepler_to_eci(
        p_m=11067.790e3,
        e=0.83285,
        i_rad=math.radians(87.87),
        raan_rad=math.radians(227.89),
        argp_rad=math.radians(53.38),
        true_anomaly_rad=math.radians(92.335),
        mu=MU_VALLADO,
    )
    assert np.allclose(s.r_I / 1e3, [6525.368, 6861.532, 6449.119], atol=1e-3)
    assert np.allclose(s.v_I / 1e3, [4.902279, 5.533140, -1.975710], atol=1e-6)


def test_the_four_element_forms_agree_and_anomaly_conversions_invert():
    e = np.array([0.0, 0.1, 0.5, 0.9])
    a = 8.0e6
    M = np.array([0.3, 2.0, 4.0, 6.0])
    nu = o.mean_to_true_anomaly(M, e)
    assert np.allclose(np.mod(o.true_to_mean_anomaly(nu, e), 2 * np.pi), M, atol=1e-12)
    ang = (0.9, 1.0, 0.4)
    ref = o.kepler_to_eci(a, e, *ang, M)
    for kw in (
        dict(a_m=a, true_anomaly_rad=nu),
        dict(p_m=a * (1 - e**2), mean_anomaly_rad=M),
        dict(p_m=a * (1 - e**2), true_anomaly_rad=nu),
    ):
        s = o.kepler_to_eci(e=e, i_rad=ang[0], raan_rad=ang[1], argp_rad=ang[2], **kw)
        assert np.allclose(s.r_I, ref.r_I, rtol=0, atol=1e-6) and np.allclose(s.v_I, ref.v_I, rtol=0, atol=1e-9)
    el = o.eci_to_kepler(ref.r_I, ref.v_I)
    wrap = lambda x: np.mod(x + 1.0, 2 * np.pi) - 1.0  # noqa: E731
    assert np.allclose(wrap(el.true_anomaly_rad[1:] - nu[1:]), 0.0, atol=1e-9)
    # a circular orbit has no perigee: only the argument of latitude is defined
    assert np.allclose(wrap(el.argument_of_latitude_rad - (ang[2] + nu)), 0.0, atol=1e-9)


def test_kepler_to_eci_bad_input():
    ang = dict(i_rad=0.9, raan_rad=1.0, argp_rad=0.4)
    with pytest.raises(o.OrbitError, match=r"e = 1.5; allowed: 0 <= e < 1"):
        o.kepler_to_eci(7e6, 1.5, mean_anomaly_rad=0.0, **ang)
    with pytest.raises(o.OrbitError, match=r"e = -0.1"):
        o.kepler_to_eci(7e6, -0.1, mean_anomaly_rad=0.0, **ang)
    with pytest.raises(o.OrbitError, match=r"a_m = -7000000.0; allowed: a finite length > 0"):
        o.kepler_to_eci(-7e6, 0.1, mean_anomaly_rad=0.0, **ang)
    with pytest.raises(o.OrbitError, match="exactly one of a_m"):
        o.kepler_to_eci(7e6, 0.1, mean_anomaly_rad=0.0, p_m=7e6, **ang)
    with pytest.raises(o.OrbitError, match="exactly one of mean_anomaly_rad"):
        o.kepler_to_eci(7e6, 0.1, **ang)
    with pytest.raises(o.OrbitError, match="missing argp_rad"):
        o.kepler_to_eci(7e6, 0.1, 0.9, 1.0, mean_anomaly_rad=0.0)


# ----------------------------------------------------------------------------- J2 secular rates
def test_j2_secular_rates_against_sgp4_initialisation():
    """Independent implementation: SGP4's initialisation (sgp4 package, Vallado et al. 2006) computes the
    secular rates of M, argp and raan from Brouwer mean elements (J2 terms plus J2^2 / J4 terms ~1e-3
    of them); with SGP4's WGS72 constants ours agree to that order."""
    from sgp4.api import WGS72, Satrec

    mu72, re72, j2_72 = 398600.8e9, 6378.135e3, 0.001082616
    for e, inc, n_rev_day in ((0.0005, 51.64, 15.5), (0.01, 98.0, 14.2), (0.7, 63.4, 2.0), (0.1, 10.0, 5.0)):
        sat = Satrec()
        sat.sgp4init(
            WGS72, "i", 1, 20000.0, 0.0, 0.0, 0.0, e, 0.5, math.radians(inc), 1.0, n_rev_day * 2 * math.pi / 1440, 2.0
        )
        a = sat.a * re72  # SGP4's (un-Kozai) mean semi-major axis [m]
        kw = dict(mu=mu72, j2=j2_72, r_e=re72)
        i = math.radians(inc)
        assert o.mean_anomaly_rate_j2(a, e, i, **kw) * 60.0 == pytest.approx(sat.mdot, rel=2e-6)
        assert o.apsidal_rate_j2(a, e, i, **kw) * 60.0 == pytest.approx(sat.argpdot, rel=3e-3, abs=1e-9)
        assert o.nodal_regression_rate_j2(a, e, i, **kw) * 60.0 == pytest.approx(sat.nodedot, rel=3e-3)


def test_sun_synchronous_and_critical_inclination():
    # Sun-synchronous: the node follows the mean sun, 360 deg per 365.2422 days = 0.9856 deg/day; the widely
    # tabulated inclination for a circular 800 km orbit is 98.6 deg (e.g. Vallado, 4th ed., section 11.4)
    day = 86400.0
    rate = o.nodal_regression_rate_j2(R_EARTH_M + 800e3, 0.0, math.radians(98.6))
    assert math.degrees(rate) * day == pytest.approx(0.9856, rel=0.005)
    # argp is frozen at the critical inclination acos(1/sqrt(5)) = 63.435 deg (Molniya orbits)
    assert abs(o.apsidal_rate_j2(26600e3, 0.74, math.acos(1 / math.sqrt(5)))) < 1e-20


def test_propagate_orbit_single_time_shape_and_j2_keywords():
    r0, v0 = o.kepler_to_eci(**ORCA)
    one = o.propagate_orbit(600.0, r0, v0)
    many = o.propagate_orbit(np.array([600.0]), r0, v0)
    assert one.r_I.shape == (3,) and one.v_I.shape == (3,) and np.ndim(one.t_s) == 0
    assert many.r_I.shape == (3, 1)
    assert np.allclose(one.r_I, many.r_I[:, 0])
    # j2 = 0 is the two-body model; a larger r_e scales the J2 term by r_e^2
    assert np.allclose(
        o.propagate_orbit(600.0, r0, v0, j2=0.0).r_I, o.propagate_orbit(600.0, r0, v0, model="two_body").r_I, atol=1e-5
    )
    a = o.propagate_orbit(3000.0, r0, v0, j2=2 * J2_EARTH).r_I
    b = o.propagate_orbit(3000.0, r0, v0, r_e=math.sqrt(2) * R_EARTH_M).r_I
    assert np.allclose(a, b, atol=1e-4)
