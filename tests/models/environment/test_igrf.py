"""IGRF-14 synthesis: against ppigrf (independent implementation), published ranges, dipole, CasADi parity."""

from __future__ import annotations

import datetime as dt

import casadi as ca
import numpy as np
import ppigrf
import pytest

from adcs_opt.backend import to_numpy
from adcs_opt.models.environment import (
    decimal_year,
    dipole_ecef,
    ecef_to_geodetic,
    geodetic_to_ecef,
    igrf_ecef,
    igrf_eci,
    igrf_ned,
    ned_basis_E,
)
from adcs_opt.models.environment.igrf import IgrfInputError, gauss_coefficients, igrf_table
from adcs_opt.models.frames import dcm_teme_from_gcrs, ecef_to_eci, eci_to_ecef, teme_from_gcrs_along

RNG = np.random.default_rng(20240601)


@pytest.mark.parametrize("date", [dt.datetime(2021, 3, 1), dt.datetime(2024, 12, 31, 12), dt.datetime(2027, 9, 15)])
def test_ned_matches_ppigrf_to_1nT(date):
    n = 3000
    lat = RNG.uniform(-89.5, 89.5, n)
    lon = RNG.uniform(-180.0, 180.0, n)
    h_km = RNG.uniform(0.0, 1200.0, n)
    Be, Bn, Bu = (np.ravel(b) for b in ppigrf.igrf(lon, lat, h_km, date))
    B = igrf_ned(np.deg2rad(lat), np.deg2rad(lon), h_km * 1e3, decimal_year(date)) * 1e9
    err = np.max(np.abs(B - np.vstack([Bn, Be, -Bu])))
    assert err < 1.0, f"max |IGRF - ppigrf| = {err:.3f} nT"


def test_ecef_matches_ppigrf_geocentric():
    date = dt.datetime(2022, 1, 1, 19)
    n = 2000
    r = RNG.uniform(6371.2, 7400.0, n)
    theta = np.rad2deg(np.arccos(RNG.uniform(-1, 1, n)))
    phi = RNG.uniform(-180.0, 180.0, n)
    Br, Bt, Bp = (np.ravel(b) for b in ppigrf.igrf_gc(r, theta, phi, date))
    th, ph = np.deg2rad(theta), np.deg2rad(phi)
    r_E = 1e3 * r * np.vstack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)])
    ref = np.vstack(
        [
            Br * np.sin(th) * np.cos(ph) + Bt * np.cos(th) * np.cos(ph) - Bp * np.sin(ph),
            Br * np.sin(th) * np.sin(ph) + Bt * np.cos(th) * np.sin(ph) + Bp * np.cos(ph),
            Br * np.cos(th) - Bt * np.sin(th),
        ]
    )
    err = np.max(np.abs(igrf_ecef(r_E, decimal_year(date)) * 1e9 - ref))
    assert err < 1.0


def test_field_magnitude_at_400_km_in_known_range():
    # Surface total intensity spans ~22,000 nT (South Atlantic) to ~67,000 nT (near the south magnetic
    # pole) (NOAA/BGS WMM2020 report, total-intensity map); the dipole part scales as (a/r)^3 = 0.83
    # at 400 km, i.e. ~18-56 uT; the "~20-50 uT" is the mid-latitude band.
    lat, lon = np.meshgrid(np.linspace(-89, 89, 90), np.linspace(-180, 180, 180))
    B = igrf_ned(np.deg2rad(lat.ravel()), np.deg2rad(lon.ravel()), 400e3, 2022.0)
    F = np.linalg.norm(B, axis=0)
    assert 15e-6 < F.min() < 22e-6
    assert 45e-6 < F.max() < 58e-6
    mid = np.abs(lat.ravel()) < 52.0
    assert np.percentile(F[mid], 5) > 20e-6 and np.percentile(F[mid], 95) < 50e-6


def test_dipole_equals_degree_one_igrf():
    r_E = RNG.normal(size=(3, 500))
    r_E *= RNG.uniform(6.5e6, 8e6, 500) / np.linalg.norm(r_E, axis=0)
    B1 = igrf_ecef(r_E, 2023.4, degree=1)
    Bd = dipole_ecef(r_E, 2023.4)
    assert np.max(np.abs(B1 - Bd)) < 1e-15
    # the dipole carries most of the field: mean |B13 - B1| / |B13| is ~10 %
    B13 = igrf_ecef(r_E, 2023.4)
    rel = np.linalg.norm(B13 - Bd, axis=0) / np.linalg.norm(B13, axis=0)
    assert 0.02 < np.mean(rel) < 0.3


def test_secular_variation_after_2025_uses_sv_terms():
    tab = igrf_table()
    c = gauss_coefficients(2027.5)
    # IGRF-14 SV for g10 is +12.6 nT/yr (IAGA 2024 release)
    assert c.g[1, 0] == pytest.approx((-29350.0 + 2.5 * 12.6) * 1e-9, abs=1e-15)
    assert tab.sv_g[1, 0] == pytest.approx(12.6)
    c_mid = gauss_coefficients(2022.5)
    assert c_mid.g[1, 0] == pytest.approx(0.5 * (-29403.41 - 29350.0) * 1e-9, abs=1e-15)


def test_casadi_parity_ecef_ned_eci_and_symbolic_year():
    r = ca.SX.sym("r", 3)
    y = ca.SX.sym("y")
    f = ca.Function("f", [r, y], [igrf_ecef(r, y, degree=13), igrf_ecef(r, 2026.3, degree=8)])
    lat, lon, alt = ca.SX.sym("lat"), ca.SX.sym("lon"), ca.SX.sym("alt")
    g = ca.Function("g", [lat, lon, alt], [igrf_ned(lat, lon, alt, 2026.3)])
    th = ca.SX.sym("th")
    A = dcm_teme_from_gcrs(2461100.5)
    h = ca.Function("h", [r, th], [igrf_eci(r, 2026.3, gmst_rad=th, A_TEME_I=A)])
    for _ in range(5):
        p = RNG.normal(size=3)
        p *= 6.9e6 / np.linalg.norm(p)
        full, trunc = f(p, 2026.3)
        assert np.allclose(to_numpy(full), igrf_ecef(p, 2026.3), atol=1e-15, rtol=1e-12)
        assert np.allclose(to_numpy(trunc), igrf_ecef(p, 2026.3, degree=8), atol=1e-15, rtol=1e-12)
        geo = (0.3, -1.2, 5e5)
        assert np.allclose(to_numpy(g(*geo)), igrf_ned(*geo, 2026.3), atol=1e-15, rtol=1e-12)
        assert np.allclose(to_numpy(h(p, 1.1)), igrf_eci(p, 2026.3, gmst_rad=1.1, A_TEME_I=A), atol=1e-15, rtol=1e-12)
    # truncation error of degree 8 is tens of nT at LEO, not zero
    p = np.array([6.9e6, 0.0, 0.0])
    assert 1e-9 < np.linalg.norm(igrf_ecef(p, 2026.3) - igrf_ecef(p, 2026.3, degree=8)) < 5e-7


def test_eci_is_rotated_ecef_and_pole_is_finite():
    th = np.array([0.7, 2.0])
    A = teme_from_gcrs_along(np.array([2459581.29, 2459581.3]))
    r_E = np.array([[7e6, 0.0], [0.0, 0.0], [1e5, 7e6]])  # the second point on the polar axis
    r_I = ecef_to_eci(r_E, th, A_TEME_I=A)
    B_I = igrf_eci(r_I, 2022.0, gmst_rad=th, A_TEME_I=A)
    assert np.allclose(eci_to_ecef(r_I, th, A_TEME_I=A), r_E, atol=1e-8)
    assert np.allclose(eci_to_ecef(B_I, th, A_TEME_I=A), igrf_ecef(r_E, 2022.0), atol=1e-18)
    assert np.all(np.isfinite(B_I))
    near = igrf_ecef(np.array([1.0, 0.0, 7e6]), 2022.0)
    assert np.allclose(B_I[:, 1], ecef_to_eci(near, th[1], A_TEME_I=A[:, :, 1]), atol=1e-12)


def test_geodetic_round_trip_and_ned_basis():
    lat = RNG.uniform(-np.pi / 2, np.pi / 2, 200)
    lon = RNG.uniform(-np.pi, np.pi, 200)
    alt = RNG.uniform(-1e3, 2e6, 200)
    geo = ecef_to_geodetic(geodetic_to_ecef(lat, lon, alt))
    assert np.max(np.abs(geo.lat_rad - lat)) < 1e-10
    assert np.max(np.abs(geo.alt_m - alt)) < 1e-3
    A = ned_basis_E(0.4, 1.0)
    assert np.allclose(A @ A.T, np.eye(3))
    down = -geodetic_to_ecef(0.4, 1.0, 0.0) + geodetic_to_ecef(0.4, 1.0, -1.0)
    assert np.allclose(A @ down, [0.0, 0.0, 1.0])


def test_errors():
    with pytest.raises(IgrfInputError, match="degree"):
        igrf_ecef(np.array([7e6, 0, 0]), 2022.0, degree=14)
    with pytest.raises(IgrfInputError, match="decimal_year"):
        igrf_ecef(np.array([7e6, 0, 0]), 2031.0)
    with pytest.raises(IgrfInputError, match="decimal_year"):
        gauss_coefficients(float("nan"))


# ----------------------------------------------------------------------------- geocentric entry point (issue 15)
def test_igrf_spherical_matches_ppigrf_igrf_gc():
    """Independent implementation: ppigrf.igrf_gc (km, degrees, nT) at 500 random points and three dates."""
    from adcs_opt.models.environment import igrf_spherical

    rng = np.random.default_rng(17)
    r = rng.uniform(6.4e6, 7.5e6, 500)
    th = np.arccos(rng.uniform(-1.0, 1.0, 500))
    ph = rng.uniform(-np.pi, np.pi, 500)
    for date in (dt.datetime(2005, 3, 1), dt.datetime(2022, 1, 1, 19), dt.datetime(2028, 6, 30)):
        f = igrf_spherical(r, th, ph, date)
        Br, Bt, Bp = (np.ravel(b) for b in ppigrf.igrf_gc(r / 1e3, np.degrees(th), np.degrees(ph), date))
        err = np.max(np.abs(np.stack([f.B_r, f.B_theta, f.B_phi]) * 1e9 - np.stack([Br, Bt, Bp])))
        assert err < 1.0, f"max |igrf_spherical - ppigrf| = {err:.3f} nT"  # measured <= 0.1 nT
        # the decimal-year form gives the same field
        g = igrf_spherical(r, th, ph, decimal_year(date))
        assert np.allclose(g.B_r, f.B_r, rtol=0, atol=1e-18)


def test_igrf_spherical_casadi_parity_and_bad_radius():
    from adcs_opt.models.environment import igrf_spherical

    r, th, ph = ca.SX.sym("r"), ca.SX.sym("th"), ca.SX.sym("ph")
    s = igrf_spherical(r, th, ph, 2026.3, degree=10)
    f = ca.Function("f", [r, th, ph], [s.B_r, s.B_theta, s.B_phi])
    ref = igrf_spherical(6.9e6, 1.1, -0.4, 2026.3, degree=10)
    out = [float(x) for x in f(6.9e6, 1.1, -0.4)]
    assert np.allclose(out, [ref.B_r, ref.B_theta, ref.B_phi], rtol=1e-12, atol=1e-18)
    with pytest.raises(IgrfInputError, match="r_m"):
        igrf_spherical(-1.0, 1.0, 0.0, 2026.0)
