"""Tests of adcs_opt.models.attitude: identities, round trips, kinematics, an independent library, parity.

References: Markley & Crassidis (2014), "M&C", sections 2.7-2.9 and 3.1; Shepperd (1978). The independent
library is scipy.spatial.transform.Rotation, which is scalar-last like adcs_opt but *active* (it rotates
vectors) with Hamilton's product: for the same quaternion, ``A(q) = R(q)^T`` (checked below), and
``quat_mul(q, p)`` corresponds to ``R(p) * R(q)``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from adcs_opt.models import attitude as att

EPS = np.finfo(float).eps

# ----------------------------------------------------------------------------- strategies
_comp = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


quaternions = st.lists(_comp, min_size=4, max_size=4).filter(lambda v: np.linalg.norm(v) > 1e-3).map(_unit)
vectors = st.lists(st.floats(-2.0, 2.0, allow_nan=False), min_size=3, max_size=3).map(np.array)
SETTINGS = settings(max_examples=150, deadline=None, derandomize=True)


def _skew(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


# ----------------------------------------------------------------------------- products
@SETTINGS
@given(quaternions, quaternions, quaternions)
def test_product_is_associative(q, p, r):
    lhs = att.quat_mul(att.quat_mul(q, p), r)
    rhs = att.quat_mul(q, att.quat_mul(p, r))
    np.testing.assert_allclose(lhs, rhs, atol=8 * EPS)


@SETTINGS
@given(quaternions, quaternions)
def test_dcm_of_product_is_product_of_dcms(q, p):
    np.testing.assert_allclose(
        att.quat_to_dcm(att.quat_mul(q, p)), att.quat_to_dcm(q) @ att.quat_to_dcm(p), atol=16 * EPS
    )


@SETTINGS
@given(quaternions, quaternions)
def test_hamilton_product_of_seed_eq8_is_reversed_product(q, p):
    ham = att.quat_mul_hamilton(q, p)
    np.testing.assert_allclose(ham, att.quat_mul(p, q), atol=0)
    # Written out from seed eq. 8: q (.) p = [q4 p + p4 q + q x p ; q4 p4 - q . p]
    v = q[3] * p[:3] + p[3] * q[:3] + np.cross(q[:3], p[:3])
    np.testing.assert_allclose(ham, np.r_[v, q[3] * p[3] - q[:3] @ p[:3]], atol=4 * EPS)
    # ... and the composition rule is the reversed one: A(q (.) p) = A(p) A(q)
    np.testing.assert_allclose(att.quat_to_dcm(ham), att.quat_to_dcm(p) @ att.quat_to_dcm(q), atol=16 * EPS)


def test_product_not_commutative_and_identity():
    q = _unit([0.1, -0.5, 0.3, 0.8])
    p = _unit([0.7, 0.2, -0.1, 0.4])
    assert np.linalg.norm(att.quat_mul(q, p) - att.quat_mul(p, q)) > 0.1
    ident = np.array([0.0, 0.0, 0.0, 1.0])
    np.testing.assert_array_equal(att.quat_mul(q, ident), q)
    np.testing.assert_array_equal(att.quat_mul(ident, q), q)


@SETTINGS
@given(quaternions, quaternions)
def test_product_matches_scipy_composition(q, p):
    ref = (Rotation.from_quat(p) * Rotation.from_quat(q)).as_quat()  # active, Hamilton: R(p) R(q)
    got = att.quat_mul(q, p)
    assert min(np.linalg.norm(got - ref), np.linalg.norm(got + ref)) < 1e-14


@SETTINGS
@given(quaternions)
def test_conjugate_and_inverse(q):
    ident = np.array([0.0, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(att.quat_mul(q, att.quat_conj(q)), ident, atol=4 * EPS)
    np.testing.assert_allclose(att.quat_mul(att.quat_conj(q), q), ident, atol=4 * EPS)
    np.testing.assert_allclose(att.quat_to_dcm(att.quat_conj(q)), att.quat_to_dcm(q).T, atol=8 * EPS)
    s = 3.7  # a non-unit quaternion: the inverse divides by |q|^2
    np.testing.assert_allclose(att.quat_mul(s * q, att.quat_inv(s * q)), ident, atol=8 * EPS)
    np.testing.assert_allclose(att.quat_inv(q), att.quat_conj(q), atol=4 * EPS)
    np.testing.assert_allclose(att.quat_normalize(s * q), q, atol=4 * EPS)
    c = att.quat_canonical(-q)
    assert c[3] >= 0 and np.allclose(np.abs(c), np.abs(q), atol=0)


# ----------------------------------------------------------------------------- DCM
@SETTINGS
@given(quaternions)
def test_dcm_orthonormal_det_plus_one_and_sign_invariant(q):
    A = att.quat_to_dcm(q)
    np.testing.assert_allclose(A @ A.T, np.eye(3), atol=8 * EPS)
    assert np.linalg.det(A) == pytest.approx(1.0, abs=16 * EPS)
    np.testing.assert_array_equal(att.quat_to_dcm(-q), A)


@SETTINGS
@given(quaternions)
def test_dcm_is_transpose_of_scipy_active_matrix(q):
    np.testing.assert_allclose(att.quat_to_dcm(q), Rotation.from_quat(q).as_matrix().T, atol=8 * EPS)


def test_dcm_maps_inertial_to_body_components():
    """q_BI = rotation of +90 deg about z: the body x axis is inertial y, so v_I = y_I has v_B = x_B."""
    a = np.pi / 2
    q = np.array([0.0, 0.0, np.sin(a / 2), np.cos(a / 2)])
    np.testing.assert_allclose(att.quat_to_dcm(q) @ np.array([0.0, 1.0, 0.0]), [1.0, 0.0, 0.0], atol=1e-15)


def test_xi_psi_factorisation_of_dcm():
    q = _unit([0.3, -0.2, 0.6, 0.5])
    np.testing.assert_allclose(att.xi_matrix(q).T @ att.psi_matrix(q), att.quat_to_dcm(q), atol=4 * EPS)
    np.testing.assert_allclose(att.xi_matrix(q).T @ att.xi_matrix(q), np.eye(3), atol=4 * EPS)
    np.testing.assert_allclose(att.xi_matrix(q).T @ q, 0.0, atol=4 * EPS)


# ----------------------------------------------------------------------------- round trips
@SETTINGS
@given(quaternions)
def test_quat_dcm_quat_round_trip(q):
    q2 = att.dcm_to_quat(att.quat_to_dcm(q))
    assert q2[3] >= 0
    assert min(np.linalg.norm(q2 - q), np.linalg.norm(q2 + q)) < 1e-14


@pytest.mark.parametrize("eps", [0.0, 1e-12, 1e-9, 1e-6, 1e-3])
@pytest.mark.parametrize("axis", [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1], [0.3, -0.9, 0.1], [-1, 2, -0.5]])
def test_shepperd_near_180_degrees(axis, eps):
    """Rotations of pi - eps: q4 ~ 0, the trace pivot is useless and Shepperd must pick a diagonal one."""
    e = _unit(axis)
    ang = np.pi - eps
    q = np.r_[np.sin(ang / 2) * e, np.cos(ang / 2)]
    q2 = att.dcm_to_quat(att.quat_to_dcm(q))
    err = min(np.linalg.norm(q2 - q), np.linalg.norm(q2 + q))
    assert err < 2e-15  # measured max 3.7e-16 over these cases
    assert np.linalg.norm(q2) == pytest.approx(1.0, abs=4 * EPS)


def test_shepperd_each_pivot_branch_exercised():
    """One matrix per pivot (trace, A11, A22, A33 largest): all round-trip."""
    cases = [
        np.array([0.1, 0.1, 0.1, 0.98]),
        np.array([0.98, 0.1, 0.1, 0.1]),
        np.array([0.1, 0.98, 0.1, 0.1]),
        np.array([0.1, 0.1, 0.98, 0.1]),
    ]
    for q in map(_unit, cases):
        A = att.quat_to_dcm(q)
        piv = np.argmax([np.trace(A), A[0, 0], A[1, 1], A[2, 2]])
        q2 = att.dcm_to_quat(A)
        assert min(np.linalg.norm(q2 - q), np.linalg.norm(q2 + q)) < 1e-15, piv


def test_select_by_max_takes_the_first_largest_and_only_its_values():
    """Shepperd's pivot choice: ties go to the lowest index, and a candidate not taken cannot reach the
    result (an indicator-weighted sum would turn a non-finite one into NaN through 0 x inf)."""
    from adcs_opt import backend as bk

    cands = [np.array([1.0, 2.0]), np.array([np.inf, np.nan]), np.array([5.0, 6.0]), np.array([7.0, 8.0])]
    for scores, want in (([3.0, 1.0, 3.0, 2.0], 0), ([0.0, 1.0, 4.0, 4.0], 2), ([0.0, -1.0, -2.0, 0.5], 3)):
        np.testing.assert_array_equal(bk.select_by_max(scores, cands), cands[want])
        s = ca.SX.sym("s", 4)
        f = ca.Function("sel", [s], [bk.select_by_max([s[i] for i in range(4)], [ca.DM(c) for c in cands])])
        np.testing.assert_array_equal(np.asarray(f(scores)).ravel(), cands[want])


def test_dcm_to_quat_of_nearly_orthogonal_matrix():
    """A DCM with 1e-8 noise (e.g. an integrated DCM): a unit quaternion within O(noise) of the truth."""
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = _unit(rng.normal(size=4))
        A = att.quat_to_dcm(q) + 1e-8 * rng.normal(size=(3, 3))
        q2 = att.dcm_to_quat(A)
        assert np.linalg.norm(q2) == pytest.approx(1.0, abs=4 * EPS)
        assert min(np.linalg.norm(q2 - q), np.linalg.norm(q2 + q)) < 1e-7
        # Agrees with scipy's (orthogonalising) conversion of the transpose to the same order
        ref = Rotation.from_matrix(A.T).as_quat()
        assert min(np.linalg.norm(q2 - ref), np.linalg.norm(q2 + ref)) < 1e-7


euler = st.tuples(st.floats(-np.pi, np.pi), st.floats(-np.pi / 2, np.pi / 2), st.floats(-np.pi, np.pi))


@SETTINGS
@given(euler)
def test_euler321_matches_scipy_intrinsic_zyx(angles):
    phi, theta, psi = angles
    ref = Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix().T  # passive = transpose of active
    np.testing.assert_allclose(att.euler321_to_dcm(phi, theta, psi), ref, atol=8 * EPS)


@SETTINGS
@given(euler)
def test_euler_dcm_euler_round_trip(angles):
    phi, theta, psi = angles
    A = att.euler321_to_dcm(phi, theta, psi)
    back = att.dcm_to_euler321(A)
    np.testing.assert_allclose(att.euler321_to_dcm(*back), A, atol=1e-7)  # loose only at gimbal lock
    if abs(abs(theta) - np.pi / 2) > 1e-3 and abs(abs(phi) - np.pi) > 1e-9 and abs(abs(psi) - np.pi) > 1e-9:
        np.testing.assert_allclose(back, angles, atol=1e-12)


@pytest.mark.parametrize("d", [0.0, 1e-15, 1e-12, 1e-9, 1e-6, 1e-3])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_euler_round_trip_near_gimbal_lock(sign, d):
    """Pitch at and near +-90 deg: the angles are not separable, the DCM must still be reproduced."""
    phi, theta, psi = 0.4, sign * (np.pi / 2 - d), -1.1
    A = att.euler321_to_dcm(phi, theta, psi)
    back = att.dcm_to_euler321(A)
    err = np.max(np.abs(att.euler321_to_dcm(*back) - A))
    # measured max 9.2e-10 (d = 1e-9, at the lock threshold: asin(1 - d^2/2) rounds to pi/2, so theta is off by d)
    assert err < 2e-9
    assert back[1] == pytest.approx(theta, abs=2e-9)
    # Quaternion path through the same matrix
    q = att.dcm_to_quat(A)
    np.testing.assert_allclose(att.quat_to_dcm(q), A, atol=8 * EPS)


def test_euler_round_trip_far_from_lock_is_exact():
    for angles in [(0.1, 0.2, 0.3), (-3.0, 1.5, 3.0), (2.0, -1.2, -2.5)]:
        np.testing.assert_allclose(att.dcm_to_euler321(att.euler321_to_dcm(*angles)), angles, atol=1e-14)


# ----------------------------------------------------------------------------- kinematics
@SETTINGS
@given(quaternions, vectors)
def test_kinematics_omega_and_xi_forms_agree(q, w):
    qd = att.quat_kinematics(q, w)
    np.testing.assert_allclose(qd, 0.5 * att.omega_matrix(w) @ q, atol=4 * EPS)
    np.testing.assert_allclose(qd, 0.5 * att.xi_matrix(q) @ w, atol=4 * EPS)
    assert abs(q @ qd) < 8 * EPS  # the rate is tangent to the unit sphere


def test_kinematics_against_finite_differences_of_the_attitude_matrix():
    """A(t) = exp(-[w x] t) A0 for a constant body rate (M&C eq. 3.20: A_dot = -[w x] A); compare the
    central difference of that independent A(t) with dA/dq . q_dot from quat_kinematics."""
    rng = np.random.default_rng(3)
    qs = ca.SX.sym("q", 4)
    dA = ca.Function("dA", [qs], [ca.jacobian(ca.vec(att.quat_to_dcm(qs)), qs)])
    for _ in range(10):
        q0 = _unit(rng.normal(size=4))
        w = rng.normal(size=3) * 0.5
        A0 = att.quat_to_dcm(q0)
        dt = 1e-5
        A_fd = (expm(-_skew(w) * dt) @ A0 - expm(_skew(w) * dt) @ A0) / (2 * dt)
        A_dot = (np.array(dA(q0)) @ att.quat_kinematics(q0, w)).reshape(3, 3, order="F")
        np.testing.assert_allclose(A_dot, A_fd, atol=1e-10)
        np.testing.assert_allclose(A_dot, -_skew(w) @ A0, atol=1e-14)


def test_kinematics_integrates_to_the_exact_rotation():
    """Constant w for time T: q(T) = q_w(w T) (x) q0 with the rotation-vector quaternion (M&C eq. 3.26)."""
    q0 = _unit([0.2, 0.4, -0.1, 0.9])
    w = np.array([0.3, -0.2, 0.5])
    from scipy.integrate import solve_ivp

    sol = solve_ivp(lambda t, q: att.quat_kinematics(q, w), (0.0, 2.0), q0, rtol=1e-12, atol=1e-14)
    exact = att.quat_mul(att.rotation_vector_to_quat(w * 2.0), q0)
    np.testing.assert_allclose(sol.y[:, -1], exact, atol=1e-10)


# ----------------------------------------------------------------------------- attitude error angle
@SETTINGS
@given(quaternions, quaternions)
def test_error_angle_matches_scipy_and_is_sign_invariant(q, r):
    ang = att.attitude_error_angle(q, r)
    ref = (Rotation.from_quat(r).inv() * Rotation.from_quat(q)).magnitude()
    assert ang == pytest.approx(ref, abs=1e-12)  # measured max 4.4e-16 rad over 2000 random pairs
    for a, b in [(-q, r), (q, -r), (-q, -r)]:
        assert att.attitude_error_angle(a, b) == pytest.approx(ang, abs=1e-15)
    assert att.attitude_error_angle(r, q) == pytest.approx(ang, abs=1e-15)
    assert 0.0 <= ang <= np.pi


@pytest.mark.parametrize("angle", [1e-12, 1e-9, 1e-6, 1e-3, 0.5, 2.0, np.pi - 1e-3, np.pi - 1e-6, np.pi - 1e-9, np.pi])
def test_error_angle_small_and_near_180_degrees(angle):
    e = _unit([0.3, -0.4, 0.5])
    r = _unit([0.1, 0.2, 0.3, 0.9])
    q = att.quat_mul(att.rotation_vector_to_quat(angle * e), r)
    got = att.attitude_error_angle(q, r)
    # measured: absolute error <= 6.4e-17 rad at 1e-12 rad (the rounding of q itself),
    # relative <= 1.5e-16 above 1e-3 rad
    assert got == pytest.approx(angle, rel=1e-13, abs=4 * EPS)


def test_error_angle_zero_for_identical_attitudes_and_batched():
    rng = np.random.default_rng(1)
    Q = rng.normal(size=(4, 20))
    Q /= np.linalg.norm(Q, axis=0)
    R = rng.normal(size=(4, 20))
    R /= np.linalg.norm(R, axis=0)
    np.testing.assert_allclose(att.attitude_error_angle(Q, Q), 0.0, atol=1e-15)
    batched = att.attitude_error_angle(Q, R)
    single = [att.attitude_error_angle(Q[:, k], R[:, k]) for k in range(20)]
    np.testing.assert_allclose(batched, single, rtol=1e-15)


def test_scalar_first_io_round_trip_and_scipy_order():
    q = _unit([0.1, 0.2, 0.3, 0.9])
    wxyz = att.to_scalar_first(q)
    np.testing.assert_array_equal(wxyz, [q[3], q[0], q[1], q[2]])
    np.testing.assert_array_equal(att.from_scalar_first(wxyz), q)
    np.testing.assert_allclose(Rotation.from_quat(wxyz, scalar_first=True).as_quat(), q, atol=1e-15)


def test_rotation_vector_to_quat_series_and_closed_form_agree():
    e = _unit([1.0, -2.0, 0.5])
    for a in [0.0, 1e-9, 1e-6, 9.9e-7, 1.01e-6, 0.3, 3.0]:
        q = att.rotation_vector_to_quat(a * e)
        np.testing.assert_allclose(q, np.r_[np.sin(a / 2) * e, np.cos(a / 2)], atol=1e-15)
        # scipy's rotation vector gives the same quaternion (its matrix is the active R = A^T)
        np.testing.assert_allclose(q, Rotation.from_rotvec(a * e).as_quat(), atol=1e-15)


# ----------------------------------------------------------------------------- numpy / CasADi parity
def _sx(n, m=1):
    return ca.SX.sym("a", n, m)


def _parity(fn, args_np, shapes, *, tol=1e-14):
    """Evaluate ``fn`` on numpy and on SX symbols wrapped in a casadi.Function; compare every output."""
    syms = [_sx(*s) for s in shapes]
    out_s = fn(*syms)
    out_s = out_s if isinstance(out_s, tuple) else (out_s,)
    F = ca.Function("f", syms, list(out_s))
    res = F(*args_np)
    res = res if isinstance(res, tuple) else (res,)
    out_n = fn(*args_np)
    out_n = out_n if isinstance(out_n, tuple) else (out_n,)
    assert len(res) == len(out_n)
    for a, b in zip(res, out_n):
        a = np.array(a)
        b = np.asarray(b, dtype=float)
        np.testing.assert_allclose(a.reshape(b.shape), b, rtol=tol, atol=tol)


Q1 = _unit([0.3, -0.5, 0.2, 0.7])
Q2 = _unit([-0.6, 0.1, 0.4, -0.3])
W = np.array([0.2, -0.1, 0.05])


@pytest.mark.parametrize(
    "fn, args, shapes",
    [
        (att.quat_mul, (Q1, Q2), [(4,), (4,)]),
        (att.quat_mul_hamilton, (Q1, Q2), [(4,), (4,)]),
        (att.quat_conj, (Q1,), [(4,)]),
        (att.quat_inv, (2.0 * Q1,), [(4,)]),
        (att.quat_normalize, (2.0 * Q1,), [(4,)]),
        (att.quat_canonical, (Q2,), [(4,)]),
        (att.quat_canonical, (Q1,), [(4,)]),
        (att.xi_matrix, (Q1,), [(4,)]),
        (att.psi_matrix, (Q1,), [(4,)]),
        (att.omega_matrix, (W,), [(3,)]),
        (att.quat_kinematics, (Q1, W), [(4,), (3,)]),
        (att.quat_to_dcm, (Q1,), [(4,)]),
        (att.euler321_to_dcm, (0.3, -1.2, 2.5), [(1,), (1,), (1,)]),
        (att.attitude_error_quat, (Q1, Q2), [(4,), (4,)]),
        (att.attitude_error_angle, (Q1, Q2), [(4,), (4,)]),
        (att.rotation_vector_to_quat, (np.array([0.3, -1.0, 2.0]),), [(3,)]),
        (att.rotation_vector_to_quat, (np.array([1e-8, 0.0, -2e-8]),), [(3,)]),
        (att.to_scalar_first, (Q1,), [(4,)]),
        (att.from_scalar_first, (Q1,), [(4,)]),
    ],
    ids=lambda v: getattr(v, "__name__", None),
)
def test_numpy_casadi_parity(fn, args, shapes):
    _parity(fn, args, shapes)


@pytest.mark.parametrize(
    "q",
    [
        Q1,
        _unit([0.98, 0.1, 0.1, 0.1]),
        _unit([0.1, 0.98, 0.1, 0.1]),
        _unit([0.1, 0.1, 0.98, 0.1]),
        np.array([0.0, 0.0, 1.0, 0.0]),
        _unit([1.0, 1.0, 0.0, 1e-9]),
    ],
)
def test_dcm_to_quat_parity_on_every_pivot(q):
    _parity(att.dcm_to_quat, (att.quat_to_dcm(q),), [(3, 3)])


@pytest.mark.parametrize("angles", [(0.3, -1.2, 2.5), (0.4, np.pi / 2, -1.1), (0.4, -np.pi / 2 + 1e-12, 1.0)])
def test_dcm_to_euler321_parity_including_gimbal_lock(angles):
    _parity(att.dcm_to_euler321, (att.euler321_to_dcm(*angles),), [(3, 3)], tol=1e-13)


def test_error_angle_has_a_finite_derivative_at_zero_error():
    """Solvers differentiate the pointing error: its gradient must not be NaN where the error is zero."""
    q = ca.SX.sym("q", 4)
    q_ref = np.array([0.1, -0.2, 0.3, 0.9]) / np.linalg.norm([0.1, -0.2, 0.3, 0.9])
    grad = ca.Function("g", [q], [ca.gradient(att.attitude_error_angle(q, q_ref), q)])(q_ref)
    assert np.all(np.isfinite(np.array(grad)))
    assert float(att.attitude_error_angle(q_ref, q_ref)) < 1e-17
