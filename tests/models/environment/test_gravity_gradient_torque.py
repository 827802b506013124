"""Gravity-gradient torque: zero at equilibrium, equal to the exact point-mass sum elsewhere."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from adcs_opt.backend import to_numpy
from adcs_opt.conventions import MU_EARTH_M3_S2
from adcs_opt.models.environment import gravity_gradient_torque


def test_zero_along_principal_axes():
    J = np.diag([0.003, 0.007, 0.008])
    for axis in np.eye(3):
        assert np.allclose(gravity_gradient_torque(6.8e6 * axis, J), 0.0, atol=1e-20)


def test_matches_exact_torque_of_point_masses():
    rng = np.random.default_rng(11)
    rho = rng.normal(scale=0.2, size=(3, 6))
    m = rng.uniform(0.1, 1.0, 6)
    rho -= (rho @ m / m.sum())[:, None]  # centre of mass at the origin
    J = sum(mi * (ri @ ri * np.eye(3) - np.outer(ri, ri)) for mi, ri in zip(m, rho.T))
    for _ in range(5):
        r = rng.normal(size=3)
        r *= 6.8e6 / np.linalg.norm(r)
        # exact: sum of rho_i x F_i with F_i = -mu m_i (r + rho_i) / |r + rho_i|^3
        tau = sum(
            np.cross(ri, -MU_EARTH_M3_S2 * mi * (r + ri) / np.linalg.norm(r + ri) ** 3) for mi, ri in zip(m, rho.T)
        )
        approx = gravity_gradient_torque(r, J)
        assert np.linalg.norm(approx - tau) < 1e-6 * np.linalg.norm(tau) + 1e-18
        assert np.linalg.norm(tau) > 1e-9


def test_batched_and_casadi_parity():
    J = np.array([[0.004, 1e-4, 0.0], [1e-4, 0.006, 2e-4], [0.0, 2e-4, 0.009]])
    r = np.random.default_rng(2).normal(size=(3, 4)) * 6.9e6
    batch = gravity_gradient_torque(r, J)
    rs = ca.SX.sym("r", 3)
    f = ca.Function("gg", [rs], [gravity_gradient_torque(rs, J)])
    for k in range(4):
        assert np.allclose(batch[:, k], gravity_gradient_torque(r[:, k], J))
        assert np.allclose(to_numpy(f(r[:, k])), batch[:, k], rtol=1e-12, atol=1e-22)
    # magnitude check against 3 mu / r^3 |Iz - Iy| sin(2 theta) / 2 about x for a tilted radius
    th = 0.3
    Jd = np.diag([0.003, 0.007, 0.008])
    rr = 6.8e6 * np.array([0.0, np.sin(th), np.cos(th)])
    tau = gravity_gradient_torque(rr, Jd)
    assert tau[0] == pytest.approx(1.5 * MU_EARTH_M3_S2 / 6.8e6**3 * (0.008 - 0.007) * np.sin(2 * th), rel=1e-12)


def test_attitude_form_equals_the_body_position_form_and_bad_calls():
    """``gravity_gradient_torque(J=J, r_I=r, q_BI=q)`` is the same torque as with ``r_B = A(q_BI) r_I``;
    numpy and CasADi."""
    from adcs_opt.models.attitude import quat_to_dcm
    from adcs_opt.models.environment.gravity import GravityGradientInputError

    rng = np.random.default_rng(12)
    J = np.array([[0.003, 1e-4, 0.0], [1e-4, 0.007, 2e-4], [0.0, 2e-4, 0.008]])
    for _ in range(5):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        r = rng.normal(size=3) * 7e6
        ref = gravity_gradient_torque(quat_to_dcm(q) @ r, J)
        assert np.allclose(gravity_gradient_torque(J=J, r_I=r, q_BI=q), ref, rtol=1e-13, atol=0)
    qs, rs = ca.SX.sym("q", 4), ca.SX.sym("r", 3)
    f = ca.Function("gg", [qs, rs], [gravity_gradient_torque(J=J, r_I=rs, q_BI=qs)])
    assert np.allclose(np.array(f(q, r)).ravel(), ref, rtol=1e-13, atol=0)
    with pytest.raises(GravityGradientInputError, match="either r_B, or r_I together with q_BI"):
        gravity_gradient_torque(r, J, r_I=r, q_BI=q)
    with pytest.raises(GravityGradientInputError, match="r_I and q_BI go together"):
        gravity_gradient_torque(J=J, r_I=r)
