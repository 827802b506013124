"""evaluate_environment: every ENV field, B_dot_I accuracy, coarse-grid interpolation error, options."""

from __future__ import annotations

import datetime as dt

import numpy as np
import pytest

from adcs_opt.conventions import MU_EARTH_M3_S2, OMEGA_EARTH_RAD_S
from adcs_opt.models.context import ENV_SIZE, unpack_env
from adcs_opt.models.environment import EnvironmentConfig, evaluate_environment, igrf_eci, sun_position_eci
from adcs_opt.models.environment.grid import EnvironmentConfigError
from adcs_opt.models.frames import earth_orientation, julian_date

EPOCH = dt.datetime(2022, 1, 1, 19, 0, 0)


def orbit(t, a=6768.24e3, inc=0.9012880, raan=2.0552997):  # 51.64 deg, 117.76 deg
    n = np.sqrt(MU_EARTH_M3_S2 / a**3)
    u = n * t
    p = np.array([np.cos(raan), np.sin(raan), 0.0])
    q = np.array([-np.sin(raan) * np.cos(inc), np.cos(raan) * np.cos(inc), np.sin(inc)])
    r = a * (np.outer(p, np.cos(u)) + np.outer(q, np.sin(u)))
    v = a * n * (np.outer(p, -np.sin(u)) + np.outer(q, np.cos(u)))
    return r, v


def test_fields_are_consistent():
    t = np.linspace(0.0, 6000.0, 3001)
    r, v = orbit(t)
    env = evaluate_environment(t, r, v, epoch_utc=EPOCH, config=EnvironmentConfig(field_step_s=0.0))
    assert env.shape == (ENV_SIZE, t.size)
    e = unpack_env(env)
    jd = julian_date(EPOCH) + t / 86400.0
    theta, A_TEME_I = earth_orientation(jd)
    year = 2022.0 + 19 / 24 / 365 + 3000 / 86400 / 365
    assert np.allclose(e["B_I"], igrf_eci(r, year, gmst_rad=theta, A_TEME_I=A_TEME_I), atol=2e-12)
    assert np.allclose(np.linalg.norm(e["sun_I"], axis=0), 1.0)
    s = sun_position_eci(jd)
    assert np.allclose(e["sun_distance"], np.linalg.norm(s - r, axis=0))
    assert np.all((e["illumination"] >= 0) & (e["illumination"] <= 1))
    assert 0.2 < np.mean(e["illumination"] < 0.5) < 0.45
    assert np.all((e["rho"] > 1e-12) & (e["rho"] < 1e-11))  # ~390-400 km heights
    w = np.array([0.0, 0.0, OMEGA_EARTH_RAD_S])
    assert np.allclose(e["v_rel_I"], v - np.cross(w[:, None], r, axis=0))


def test_field_rate_matches_numerical_derivative_of_the_field():
    # Reference: fourth-order central differences of B_I along the exact Keplerian orbit (0.1 s spacing).
    t = np.arange(0.0, 600.0, 0.1)
    r, v = orbit(t)
    env = evaluate_environment(t, r, v, epoch_utc=EPOCH, config=EnvironmentConfig(field_step_s=0.0))
    e = unpack_env(env)
    B, Bd = e["B_I"], e["B_dot_I"]
    h = 0.1
    ref = (B[:, :-4] - 8 * B[:, 1:-3] + 8 * B[:, 3:-1] - B[:, 4:]) / (12 * h)
    err = np.max(np.linalg.norm(Bd[:, 2:-2] - ref, axis=0))
    scale = np.max(np.linalg.norm(ref, axis=0))
    assert err < 1e-4 * scale, f"relative B_dot error {err / scale:.2e}"
    assert scale > 1e-8  # ~ |B| * 2 pi / period: tens of nT/s


def test_coarse_field_grid_interpolation_error_below_0p01_nT():
    t = np.arange(0.0, 5600.0, 0.25)
    r, v = orbit(t)
    fine = unpack_env(evaluate_environment(t, r, v, epoch_utc=EPOCH, config=EnvironmentConfig(field_step_s=0.0)))
    coarse = unpack_env(evaluate_environment(t, r, v, epoch_utc=EPOCH, config=EnvironmentConfig(field_step_s=10.0)))
    assert np.max(np.abs(fine["B_I"] - coarse["B_I"])) < 1e-11
    assert np.max(np.abs(fine["B_dot_I"] - coarse["B_dot_I"])) < 1e-3 * np.max(np.abs(fine["B_dot_I"]))


def test_options_dipole_none_cylindrical_nrlmsis_and_timezone():
    t = np.linspace(0.0, 600.0, 61)
    r, v = orbit(t)
    igrf = unpack_env(evaluate_environment(t, r, v, epoch_utc=EPOCH, config=EnvironmentConfig()))
    dip = unpack_env(evaluate_environment(t, r, v, epoch_utc=EPOCH, config=EnvironmentConfig(field_model="dipole")))
    rel = np.linalg.norm(dip["B_I"] - igrf["B_I"], axis=0) / np.linalg.norm(igrf["B_I"], axis=0)
    assert 0.0 < np.mean(rel) < 0.4
    none = unpack_env(
        evaluate_environment(
            t, r, v, epoch_utc=EPOCH, config=EnvironmentConfig(field_model="none", sun=False, atmosphere="none")
        )
    )
    assert not np.any(none["B_I"]) and not np.any(none["rho"]) and not np.any(none["illumination"])
    msis = unpack_env(evaluate_environment(t, r, v, epoch_utc=EPOCH, config=EnvironmentConfig(atmosphere="nrlmsis")))
    assert 0.2 < np.mean(msis["rho"] / igrf["rho"]) < 5.0
    aware = EPOCH.replace(tzinfo=dt.UTC)
    cyl = evaluate_environment(t, r, v, epoch_utc=aware, config=EnvironmentConfig(eclipse_model="cylindrical"))
    assert set(np.unique(unpack_env(cyl)["illumination"])) <= {0.0, 1.0}


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"field_model": "wmm"}, "field_model"),
        ({"igrf_degree": 0}, "igrf_degree"),
        ({"field_step_s": -1.0}, "field_step_s"),
        ({"field_rate_step_s": 0.0}, "field_rate_step_s"),
        ({"eclipse_model": "flat"}, "eclipse_model"),
        ({"atmosphere": "jacchia"}, "atmosphere"),
    ],
)
def test_config_errors(kwargs, match):
    with pytest.raises(EnvironmentConfigError, match=match):
        EnvironmentConfig(**kwargs)


def test_shape_error():
    with pytest.raises(EnvironmentConfigError, match="r_I"):
        evaluate_environment(
            np.zeros(3), np.zeros((3, 2)), np.zeros((3, 3)), epoch_utc=EPOCH, config=EnvironmentConfig()
        )
