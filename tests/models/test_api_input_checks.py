"""Bad input to the numeric entry points (issue 14, "The Python API on bad input"): each case of the
issue raises a ValueError naming the argument and what is allowed; CasADi symbols pass unchecked."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import adcs_opt
from adcs_opt.models.checks import ModelInputError
from adcs_opt.models.orbit import OrbitError

Q1 = np.array([0.0, 0.0, 0.0, 1.0])


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: adcs_opt.quat_mul(np.ones(5), Q1), r"quat_mul: q has shape \(5,\); allowed: \(4,\)"),
        (lambda: adcs_opt.quat_mul(Q1, [1.0, 2.0, 3.0]), r"quat_mul: p has shape \(3,\)"),
        (lambda: adcs_opt.quat_to_dcm([0, 0, 0, 2]), r"quat_to_dcm: q has norm 2; allowed: a unit quaternion"),
        (lambda: adcs_opt.quat_to_dcm([0.0, 0.0, 1.0]), r"quat_to_dcm: q has shape \(3,\)"),
        (lambda: adcs_opt.quat_kinematics([0.0, 0.0, 1.0], np.zeros(3)), r"quat_kinematics: q_BI has shape \(3,\)"),
        (lambda: adcs_opt.quat_kinematics(Q1, np.zeros(4)), r"quat_kinematics: omega_BI_B has shape \(4,\)"),
        (lambda: adcs_opt.attitude_error_angle(Q1, [0.0, 1.0]), r"attitude_error_angle: q_ref has shape \(2,\)"),
        (lambda: adcs_opt.quat_conj(np.zeros(3)), r"quat_conj: q has shape"),
        (lambda: adcs_opt.quat_inv(np.zeros(4)), r"quat_inv: q is the zero quaternion"),
        (lambda: adcs_opt.quat_normalize(np.zeros(4)), r"quat_normalize: q is the zero quaternion"),
        (lambda: adcs_opt.dcm_to_quat(2.0 * np.eye(3)), r"dcm_to_quat: A is not a rotation matrix"),
        (lambda: adcs_opt.dcm_to_quat(np.diag([1.0, 1.0, -1.0])), r"det = -1"),
        (lambda: adcs_opt.dcm_to_quat(np.eye(4)), r"dcm_to_quat: A has shape \(4, 4\); allowed: \(3, 3\)"),
        (lambda: adcs_opt.dcm_to_euler321(np.ones((3, 3))), r"dcm_to_euler321: A is not a rotation matrix"),
        (lambda: adcs_opt.triad([1, 0, 0], [2, 0, 0], [1, 0, 0], [0, 1, 0]), r"triad: b1_B and b2_B are parallel"),
        (lambda: adcs_opt.triad([1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, -3]), r"triad: r1_I and r2_I are parallel"),
        (lambda: adcs_opt.triad([0, 0, 0], [0, 1, 0], [1, 0, 0], [0, 1, 0]), r"triad: b1_B is the zero vector"),
        (lambda: adcs_opt.triad([1, 0], [0, 1, 0], [1, 0, 0], [0, 1, 0]), r"triad: b1_B has shape \(2,\)"),
        (lambda: adcs_opt.kepler_to_eci(7e6, 1.5, 0.9, 1.0, 0.4, 0.0), r"kepler_to_eci: e = 1.5; allowed: 0 <= e < 1"),
    ],
)
def test_bad_numeric_input_raises_a_value_error_naming_the_argument(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_errors_are_package_errors():
    with pytest.raises(ModelInputError):
        adcs_opt.quat_to_dcm([0, 0, 0, 2])
    with pytest.raises(OrbitError):
        adcs_opt.kepler_to_eci(7e6, 1.5, 0.9, 1.0, 0.4, 0.0)
    assert issubclass(ModelInputError, adcs_opt.errors.AdcsOptError)


def test_tolerances_accept_hand_typed_values_and_batches():
    q = np.array([0.0, 0.0, 0.7071, 0.7071])  # |q| = 0.99999
    assert adcs_opt.quat_to_dcm(q).shape == (3, 3)
    A = np.round(adcs_opt.quat_to_dcm(adcs_opt.quat_normalize(q)), 5)
    assert adcs_opt.dcm_to_quat(A) == pytest.approx(adcs_opt.quat_normalize(q), abs=1e-5)
    batch = np.stack([Q1, adcs_opt.quat_normalize(q)], axis=1)
    assert adcs_opt.quat_to_dcm(batch).shape == (3, 3, 2)
    assert adcs_opt.quat_mul([0, 0, 0, 1], (0, 0, 0, 1)) == pytest.approx(Q1)  # lists and tuples are fine
    # NaN (e.g. a diverged row of a result) is not mistaken for a bad shape
    assert np.all(np.isnan(adcs_opt.quat_to_dcm(np.full(4, np.nan))))


def test_casadi_symbols_pass_unchecked():
    q, p = ca.SX.sym("q", 4), ca.SX.sym("p", 4)
    f = ca.Function("f", [q, p], [adcs_opt.quat_mul(q, p), adcs_opt.quat_to_dcm(q)])
    out = f([0, 0, 0, 2], Q1)  # a non-unit symbol value: the formula's |q|^2 scaling, no check
    assert np.allclose(np.array(out[1]), 4 * np.eye(3))
    b = ca.SX.sym("b", 3)
    g = ca.Function("g", [b], [adcs_opt.triad(b, b, b, b)])
    assert np.all(np.isfinite(np.array(g([1.0, 0.0, 0.0]))))  # degenerate but finite (flight code flags it)
    A = ca.SX.sym("A", 3, 3)
    assert ca.Function("h", [A], [adcs_opt.dcm_to_quat(A)]).n_out() == 1
