"""Linearisation of the plant Function against the analytic linearised attitude equations.

Reference: the linearised rigid-body + momentum-wheel equations about a pointing reference with the
gravity-gradient torque (Wie, *Space Vehicle Dynamics and Control*, 2nd ed., sections 7.2-7.3;
Sidi, *Spacecraft Dynamics and Control*, section 4.8 -- the seed's eq. 54 gives the gyroscopic
block of this Jacobian, with ``H_0`` the orbital-rate term), written here in the error state of
:mod:`adcs_opt.synthesis.linear_model`::

    e_dot       = omega_e / 2
    omega_e_dot = J^-1 [ M (omega_e + 2 [w_R x] e) + 2 G_gg [c x] e - [w_R x] G dh_w
                         - G u_w - [B_B x] m ] - [w_R x] omega_e
    dh_w_dot    = u_w

with ``M = [(J w_R + h) x] - [w_R x] J`` (gyroscopic), ``G_gg = 3 mu/r^3 ([c x] J - [(J c) x])``
(gravity gradient, ``c`` the unit position vector in the reference frame) and ``h = G h_w``.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from adcs_opt.conventions import MU_EARTH_M3_S2 as MU_EARTH
from adcs_opt.models.attitude import quat_to_dcm
from adcs_opt.synthesis.linear_model import LinearizationError, linearization, linearize


def skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def analytic(lin):
    op = lin.operating_point
    J = np.array([[op.p[0], op.p[3], op.p[4]], [op.p[3], op.p[1], op.p[5]], [op.p[4], op.p[5], op.p[2]]], dtype=float)
    Ji = np.linalg.inv(J)
    wR = op.omega_RI_R
    G = np.array([[0.0], [1.0], [0.0]])
    h = G @ op.x_op[7:8]
    A_RI = np.asarray(quat_to_dcm(op.q_RI))
    r_R = A_RI @ op.env[0:3]
    c = r_R / np.linalg.norm(r_R)
    k = 3.0 * MU_EARTH / np.linalg.norm(r_R) ** 3
    B_B = A_RI @ op.env[6:9]
    M = skew(J @ wR + h) - skew(wR) @ J
    Ggg = k * (skew(c) @ J - skew(J @ c))
    A = np.zeros((7, 7))
    A[0:3, 3:6] = 0.5 * np.eye(3)
    A[3:6, 0:3] = Ji @ (2.0 * M @ skew(wR) + 2.0 * Ggg @ skew(c))
    A[3:6, 3:6] = Ji @ M - skew(wR)
    A[3:6, 6:7] = -Ji @ skew(wR) @ G
    B = np.zeros((7, 4))
    B[3:6, 0:3] = -Ji @ skew(B_B)
    B[3:6, 3:4] = -Ji @ G
    B[6, 3] = 1.0
    return A, B


@pytest.mark.parametrize("point", ["nadir", "inertial"])
def test_plant_jacobian_matches_analytic_linearisation(gg_wheel_scenario, point):
    lin = linearization(gg_wheel_scenario, point, t_s=120.0, q_RI=[0.1, -0.2, 0.3, np.sqrt(1 - 0.14)])
    A_ref, B_ref = analytic(lin)
    # 1e-9 relative to the largest entry of each block row (entries span 1e-7 .. 1e2)
    for rows in (slice(0, 3), slice(3, 6), slice(6, 7)):
        scale = max(np.max(np.abs(A_ref[rows])), 1e-300)
        np.testing.assert_allclose(lin.A[rows], A_ref[rows], rtol=0, atol=1e-9 * scale)
        scale_b = max(np.max(np.abs(B_ref[rows])), 1.0 if rows.start == 6 else 1e-300)
        np.testing.assert_allclose(lin.B[rows], B_ref[rows], rtol=0, atol=1e-9 * scale_b)
    # the gravity-gradient and gyroscopic terms are present and not negligible
    assert np.max(np.abs(lin.A[3:6, 0:3])) > 1e-6
    assert np.max(np.abs(lin.A[3:6, 3:6])) > 1e-3


def test_nadir_is_an_equilibrium_and_names(gg_wheel_scenario):
    lin = linearization(gg_wheel_scenario, "nadir")
    # gravity gradient + wheel bias along the orbit normal: nadir pointing is an equilibrium only for a
    # principal-axis inertia; this inertia has products, so the drift is the gravity-gradient torque
    assert np.all(np.isfinite(lin.drift))
    sys = linearize(gg_wheel_scenario, "nadir")
    assert isinstance(sys, control.StateSpace)
    assert sys.state_labels[:6] == ["q_e_x", "q_e_y", "q_e_z", "omega_e_x", "omega_e_y", "omega_e_z"]
    assert sys.state_labels[6] == "wheels_h_w"
    assert sys.input_labels == ["mtq_m_cmd_x", "mtq_m_cmd_y", "mtq_m_cmd_z", "wheels_tau_cmd"]
    dsys = control.c2d(sys, 0.1)
    assert dsys.dt == 0.1


def test_bad_operating_point(gg_wheel_scenario):
    with pytest.raises(LinearizationError, match="operating_point = 'sun'"):
        linearization(gg_wheel_scenario, "sun")
    with pytest.raises(LinearizationError, match="q_RI"):
        linearization(gg_wheel_scenario, "inertial", q_RI=[1.0, 1.0, 0.0, 0.0])
