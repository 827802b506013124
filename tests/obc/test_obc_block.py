"""On-board computer block: propagator error with and without GPS resets, reference vectors, parity."""

from __future__ import annotations

import datetime as dt

import casadi as ca
import numpy as np
import pytest

from adcs_opt.models.context import PlantContext, pack_env
from adcs_opt.models.environment import decimal_year, igrf_eci, sun_position_eci
from adcs_opt.models.frames import dcm_teme_from_gcrs, gmst_rad, julian_date
from adcs_opt.models.orbit import kepler_to_eci, orbital_period, propagate_orbit
from adcs_opt.models.sensors import GPS
from adcs_opt.obc import OnboardComputer, OnboardConfig, OnboardConfigError, reference_errors

EPOCH = dt.datetime(2022, 1, 1, 19, 0, 0)  # seed table 3
A = 6768.24e3
DT = 10.0


def _orbit():
    sv = kepler_to_eci(A, 0.00005, np.deg2rad(51.64), np.deg2rad(117.76), np.deg2rad(34.8), np.deg2rad(60.0))
    r0, v0 = (np.asarray(x, float) for x in sv)
    t = np.arange(0.0, orbital_period(A) + DT, DT)
    tr = propagate_orbit(t, r0, v0, model="j2")
    return t, np.asarray(tr.r_I), np.asarray(tr.v_I)


def _compile(obc):
    x = ca.SX.sym("x", 7)
    r = ca.SX.sym("r", 3)
    v = ca.SX.sym("v", 3)
    g = ca.SX.sym("g")
    t = ca.SX.sym("t")
    st = obc.step(x, {"gps.r_I": r, "gps.v_I": v, "gps.valid": g}, t, DT)
    return ca.Function("obc", [x, r, v, g, t], [st.x_next, st.refs["r_I"], st.refs["B_I"], st.refs["sun_I"], st.reset])


def _run(interval, *, noise=True, seed=0):
    t, r, v = _orbit()
    gps = GPS(sigma_r_m=10.0 if noise else 0.0, sigma_v_m_s=0.1 if noise else 0.0)
    obc = OnboardComputer(OnboardConfig(epoch_utc=EPOCH, igrf_degree=8, gps_reset_interval_s=interval, n_substeps=2))
    F = _compile(obc)
    rng = np.random.default_rng(seed)
    x = obc.initial_state(np.zeros(3), np.zeros(3))
    err, resets = [], []
    for k in range(t.size):
        env = pack_env(r_I=r[:, k], v_I=v[:, k])
        ctx = PlantContext.build(
            t=t[k], q_BI=np.array([0, 0, 0, 1.0]), omega_BI_B=np.zeros(3), env_vector=env, J_B=np.eye(3)
        )
        y = gps.sample(ctx, np.zeros(0), rng.standard_normal(6), t[k]).y
        x_next, r_obc, _, _, reset = F(x, y["r_I"], y["v_I"], y["valid"], t[k])
        err.append(np.linalg.norm(np.asarray(r_obc).ravel() - r[:, k]))
        resets.append(float(reset))
        x = np.asarray(x_next).ravel()
    return np.array(err), np.array(resets)


def test_propagator_matches_high_accuracy_reference_without_noise():
    """Exact initial fix, never reset: RK4 (5 s) vs DOP853 (rtol 1e-11) over one orbit."""
    err, resets = _run(np.inf, noise=False)
    assert resets[0] == 1.0 and np.sum(resets) == 1.0  # only the first fix is taken
    assert np.max(err) < 1.0


def test_propagator_error_with_and_without_gps_resets():
    err_free, res_free = _run(np.inf)
    err_reset, res_reset = _run(60.0)
    assert np.sum(res_free) == 1.0
    assert np.sum(res_reset) == pytest.approx(len(res_reset) / 6, abs=2)  # one fix accepted per 60 s
    # Without resets the 0.1 m/s velocity error of the single fix drifts along track (~km per orbit).
    assert err_free[-1] > 300.0
    # With resets the error stays at the GPS noise plus 60 s of drift.
    assert np.max(err_reset[10:]) < 100.0
    assert np.mean(err_reset) < 0.1 * np.mean(err_free[len(err_free) // 2 :])


def test_onboard_references_against_truth_environment():
    t, r, _ = _orbit()
    obc13 = OnboardComputer(OnboardConfig(epoch_utc=EPOCH, igrf_degree=13))
    obc5 = OnboardComputer(OnboardConfig(epoch_utc=EPOCH, igrf_degree=5))
    jd0 = julian_date(EPOCH)
    errs13, errs5 = [], []
    for k in range(0, t.size, 50):
        jd = jd0 + t[k] / 86400.0
        A = dcm_teme_from_gcrs(jd)
        B_true = np.asarray(igrf_eci(r[:, k], decimal_year(EPOCH), gmst_rad=float(gmst_rad(jd)), A_TEME_I=A))
        s = np.asarray(sun_position_eci(jd)) - r[:, k]
        s_true = s / np.linalg.norm(s)
        for obc, store in ((obc13, errs13), (obc5, errs5)):
            sun_I, B_I = obc.environment(r[:, k], t[k])
            e = reference_errors({"r_I": r[:, k], "sun_I": sun_I, "B_I": B_I}, r_I=r[:, k], sun_I=s_true, B_I=B_true)
            store.append(
                [e["sun_angle_error"], e["B_angle_error"], abs(e["B_magnitude_error"]) / np.linalg.norm(B_true)]
            )
    errs13, errs5 = np.array(errs13), np.array(errs5)
    # Same models: only the linearised sidereal angle differs from the truth path, and the sun's time
    # argument (centuries since J2000 on board, a Julian date of ~2.46e6 days in the truth: 5e-11 s
    # of round-off there, 1e-11 rad of sun direction).
    assert np.max(errs13[:, 0]) < 2e-11
    assert np.max(errs13[:, 1]) < 1e-7
    # Truncation to degree 5 costs a fraction of a degree in direction and ~1 % in magnitude.
    assert 1e-4 < np.max(errs5[:, 1]) < np.deg2rad(2.0)
    assert np.max(errs5[:, 2]) < 0.05


def test_numpy_casadi_parity():
    obc = OnboardComputer(OnboardConfig(epoch_utc=EPOCH, igrf_degree=6, gps_reset_interval_s=30.0))
    x = np.array([5.0e6, 3.0e6, 3.5e6, -4.0e3, 5.0e3, 2.0e3, 10.0])
    meas = {
        "gps.r_I": np.array([5.0e6 + 5, 3.0e6, 3.5e6]),
        "gps.v_I": np.array([-4.0e3, 5.0e3, 2.0e3]),
        "gps.valid": 1.0,
    }
    for since in (10.0, 40.0):
        x[6] = since
        st = obc.step(x, meas, 1234.0, DT)
        out = _compile(obc)(x, meas["gps.r_I"], meas["gps.v_I"], 1.0, 1234.0)
        assert float(out[4]) == float(st.reset) == (1.0 if since >= 30.0 else 0.0)
        assert np.allclose(np.asarray(out[0]).ravel(), st.x_next, rtol=1e-14, atol=1e-9)
        assert np.allclose(np.asarray(out[2]).ravel(), st.refs["B_I"], rtol=1e-12, atol=1e-20)
        assert np.allclose(np.asarray(out[3]).ravel(), st.refs["sun_I"], atol=1e-14)


def test_config_errors():
    with pytest.raises(OnboardConfigError, match="igrf_degree"):
        OnboardConfig(epoch_utc=EPOCH, igrf_degree=14)
    with pytest.raises(OnboardConfigError, match="gps_reset_interval_s"):
        OnboardConfig(epoch_utc=EPOCH, gps_reset_interval_s=0.0)
    with pytest.raises(OnboardConfigError, match="epoch_utc"):
        OnboardConfig(epoch_utc="2022-01-01")
