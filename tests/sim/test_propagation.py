"""propagate_attitude: closed forms (axisymmetric free body, constant torque), invariants and an independent
integrator for an asymmetric free body, and the gravity-gradient pitch libration frequency."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from adcs_opt import backend as bk
from adcs_opt.conventions import MU_EARTH_M3_S2
from adcs_opt.models.attitude import attitude_error_angle, quat_kinematics, quat_mul, quat_to_dcm
from adcs_opt.models.environment import gravity_gradient_torque
from adcs_opt.models.frames import lvlh_dcm_OI, lvlh_quat_OI
from adcs_opt.sim.propagation import AttitudePropagationError, propagate_attitude


def test_axisymmetric_free_body_matches_the_closed_form():
    """Torque-free axisymmetric body (Markley & Crassidis section 3.3.4; Wie section 6.3): omega_3 constant,
    the transverse rate turns at lambda = (I_t - I_a) omega_3 / I_t: omega_1 + i omega_2 = w0 exp(-i lambda t)."""
    It, Ia = 0.007, 0.003
    w0 = np.array([0.05, -0.02, 0.3])
    t = np.linspace(0.0, 300.0, 301)
    tr = propagate_attitude([0, 0, 0, 1], w0, [It, It, Ia], t)
    lam = (It - Ia) * w0[2] / It
    ref = (w0[0] + 1j * w0[1]) * np.exp(-1j * lam * t)
    # RK4 phase error ~(lambda h)^5 / 120 per 0.1 s step: ~2e-9 rad/s after 300 s (measured 2.0e-9)
    assert np.max(np.abs(tr.omega_BI_B[0] + 1j * tr.omega_BI_B[1] - ref)) < 5e-9  # [rad/s]
    assert np.allclose(tr.omega_BI_B[2], w0[2], rtol=0, atol=1e-14)


def test_constant_torque_from_rest_about_a_principal_axis():
    """theta = tau t^2 / (2 J_z) about z: q_BI = [0, 0, sin(theta/2), cos(theta/2)] (M&C eq. 2.124)."""
    J = np.diag([0.003, 0.007, 0.008])
    tau = 1e-5
    t = np.linspace(0.0, 60.0, 13)
    tr = propagate_attitude([0, 0, 0, 1], np.zeros(3), J, t, torque=[0.0, 0.0, tau])
    th = 0.5 * tau / J[2, 2] * t**2
    q_ref = np.stack([0 * t, 0 * t, np.sin(th / 2), np.cos(th / 2)])
    assert np.allclose(tr.omega_BI_B[2], tau / J[2, 2] * t, rtol=1e-12)
    err = [float(attitude_error_angle(tr.q_BI[:, k], q_ref[:, k])) for k in range(t.size)]
    assert max(err) < 1e-10
    # the same torque as a function of (t, q, w)
    tr2 = propagate_attitude([0, 0, 0, 1], np.zeros(3), J, t, torque=lambda t_, q, w: bk.vec(0.0, 0.0, tau + 0 * t_))
    assert np.allclose(tr2.q_BI, tr.q_BI, atol=1e-14)


def test_asymmetric_free_body_invariants_and_an_independent_integrator():
    """Tumbling ORCASat (seed Table 3 inertia and rates): momentum in I and kinetic energy are conserved,
    and the motion agrees with scipy's DOP853 on Euler's equations and q_dot = 1/2 Xi(q) w."""
    J = np.diag([0.003, 0.007, 0.008])
    w0 = np.array([0.2, 0.2, 0.2])
    q0 = np.array([0.1, -0.2, 0.3, 0.9])
    q0 /= np.linalg.norm(q0)
    t = np.linspace(0.0, 600.0, 121)
    tr = propagate_attitude(q0, w0, J, t, max_step_s=0.05)
    H0 = quat_to_dcm(q0).T @ (J @ w0)
    assert np.max(np.abs(tr.H_I - H0[:, None])) < 1e-12 * 1e3 * np.linalg.norm(H0)
    assert np.max(np.abs(tr.kinetic_energy / tr.kinetic_energy[0] - 1.0)) < 5e-11  # measured 1.1e-11
    Ji = np.linalg.inv(J)

    def rhs(_t, y):
        q, w = y[:4], y[4:]
        return np.concatenate([quat_kinematics(q, w), Ji @ (-np.cross(w, J @ w))])

    sol = solve_ivp(rhs, (0.0, 600.0), np.concatenate([q0, w0]), method="DOP853", t_eval=t, rtol=1e-12, atol=1e-14)
    assert np.max(np.abs(tr.omega_BI_B - sol.y[4:])) < 1e-8
    ang = [
        float(attitude_error_angle(tr.q_BI[:, k], sol.y[:4, k] / np.linalg.norm(sol.y[:4, k]))) for k in range(t.size)
    ]
    assert max(ang) < 1e-7  # [rad] after 600 s (~30 turns); measured 1.1e-8 (RK4 at 0.05 s)


def test_gravity_gradient_pitch_libration_frequency():
    """Small pitch oscillation of an LVLH-pointing body on a circular orbit: J_y theta'' + 3 n^2 (J_x - J_z)
    theta = 0, i.e. omega_p = n sqrt(3 (J_x - J_z) / J_y) (Wie, Space Vehicle Dynamics and Control, 2nd ed.,
    section 6.4; x along track, y = -orbit normal, z nadir). The torque is the package's gravity gradient
    with the attitude form, along the orbit in the torque function's closure."""
    a = 7.0e6
    n = math.sqrt(MU_EARTH_M3_S2 / a**3)
    J = np.diag([0.008, 0.007, 0.003])

    def r_of(t):
        return bk.vec(a * bk.cos(n * t), a * bk.sin(n * t), 0.0 * t)

    def v_of(t):
        return bk.vec(-a * n * bk.sin(n * t), a * n * bk.cos(n * t), 0.0 * t)

    th0 = math.radians(1.0)
    q_BO = np.array([0.0, math.sin(th0 / 2), 0.0, math.cos(th0 / 2)])
    r0, v0 = r_of(0.0), v_of(0.0)
    q0 = np.asarray(quat_mul(q_BO, lvlh_quat_OI(r0, v0)))
    w0 = quat_to_dcm(q_BO) @ np.array([0.0, -n, 0.0])  # at rest in LVLH: omega_BI = omega_OI
    omega_p = n * math.sqrt(3 * (J[0, 0] - J[2, 2]) / J[1, 1])
    T_p = 2 * math.pi / omega_p
    t = np.arange(0.0, 3.2 * T_p, 5.0)
    tr = propagate_attitude(
        q0, w0, J, t, torque=lambda t_, q, w: gravity_gradient_torque(J=J, r_I=r_of(t_), q_BI=q), max_step_s=1.0
    )
    pitch = []
    for k in range(t.size):
        A_BO = quat_to_dcm(tr.q_BI[:, k]) @ lvlh_dcm_OI(r_of(t[k]), v_of(t[k])).T
        pitch.append(math.atan2(-A_BO[0, 2], A_BO[0, 0]))
    pitch = np.asarray(pitch)
    assert np.max(np.abs(pitch)) == pytest.approx(th0, rel=1e-3)  # a pure pitch oscillation of 1 deg
    s = np.sign(pitch)
    k = np.flatnonzero(s[1:] != s[:-1])
    tz = t[k] - pitch[k] * (t[k + 1] - t[k]) / (pitch[k + 1] - pitch[k])
    period = 2.0 * np.mean(np.diff(tz))
    assert period == pytest.approx(T_p, rel=1e-3)  # measured 7.6e-5 (finite amplitude, 5 s sampling)


def test_bad_input():
    J = np.diag([1.0, 2.0, 3.0])
    t = np.linspace(0, 1, 3)
    with pytest.raises(AttitudePropagationError, match="inertia_B"):
        propagate_attitude([0, 0, 0, 1], np.zeros(3), np.diag([1.0, -2.0, 3.0]), t)
    with pytest.raises(AttitudePropagationError, match="q0_BI has norm 2"):
        propagate_attitude([0, 0, 0, 2], np.zeros(3), J, t)
    with pytest.raises(AttitudePropagationError, match="t_s"):
        propagate_attitude([0, 0, 0, 1], np.zeros(3), J, t[::-1])
    with pytest.raises(AttitudePropagationError, match="omega0_BI_B"):
        propagate_attitude([0, 0, 0, 1], np.zeros(4), J, t)
    with pytest.raises(AttitudePropagationError, match="torque"):
        propagate_attitude([0, 0, 0, 1], np.zeros(3), J, t, torque=[1.0, 2.0])
