"""TRIAD, q-method, QUEST and FOAM: exact recovery, agreement on noisy data, 180 deg, weights, CasADi parity."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from adcs_opt.estimation import AttitudeDeterminationError, foam, q_method, quest, triad, weights_from_sigmas
from adcs_opt.estimation.qmethod import AttitudeSolution, attitude_profile_matrix, davenport_matrix
from adcs_opt.models.attitude import attitude_error_angle, quat_to_dcm


def _random_quat(rng):
    q = rng.standard_normal(4)
    return q / np.linalg.norm(q)


def _random_units(rng, n):
    v = rng.standard_normal((n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _angle(q1, q2):
    return float(attitude_error_angle(np.asarray(q1), np.asarray(q2)))


SPECIAL = [
    np.array([1.0, 0, 0, 0]),  # 180 deg about x
    np.array([0, 1.0, 0, 0]),  # 180 deg about y
    np.array([0, 0, 1.0, 0]),  # 180 deg about z
    np.array([0.6, 0, 0.8, 0]),  # 180 deg about an oblique axis
    np.array([0, 0, 0, 1.0]),  # identity
]


@pytest.mark.parametrize("case", range(25))
def test_exact_vectors_recover_attitude(case):
    rng = np.random.default_rng(100 + case)
    q = SPECIAL[case] if case < len(SPECIAL) else _random_quat(rng)
    A = np.asarray(quat_to_dcm(q))
    r = _random_units(rng, 4)
    b = r @ A.T
    w = np.array([0.4, 0.3, 0.2, 0.1])
    assert _angle(triad(b[0], b[1], r[0], r[1]), q) < 1e-12
    assert _angle(q_method(b, r, w).q_BI, q) < 1e-12
    assert _angle(quest(b, r, w).q_BI, q) < 1e-12
    assert _angle(foam(b, r, w).q_BI, q) < 1e-12


def test_quest_near_180_deg_uses_sequential_rotation():
    """Without sequential rotations gamma ~ 0 here and the QUEST quaternion would be undefined."""
    rng = np.random.default_rng(7)
    for eps in (0.0, 1e-9, 1e-6):
        q = np.array([0.0, 1.0, 0.0, eps])
        q /= np.linalg.norm(q)
        r = _random_units(rng, 3)
        b = r @ np.asarray(quat_to_dcm(q)).T
        assert _angle(quest(b, r, np.ones(3) / 3).q_BI, q) < 1e-12


def test_methods_agree_on_noisy_vectors():
    """q-method and QUEST solve the same Wahba problem (agree to 1e-9 rad); TRIAD is within a few sigma."""
    rng = np.random.default_rng(3)
    sig = np.deg2rad([0.05, 0.5])
    for _ in range(50):
        q = _random_quat(rng)
        r = _random_units(rng, 2)
        b = r @ np.asarray(quat_to_dcm(q)).T + sig[:, None] * rng.standard_normal((2, 3))
        b /= np.linalg.norm(b, axis=1, keepdims=True)
        w = weights_from_sigmas(sig)
        q_qm, q_qu, q_tr = q_method(b, r, w).q_BI, quest(b, r, w).q_BI, triad(b[0], b[1], r[0], r[1])
        assert _angle(q_qm, q_qu) < 1e-9
        assert _angle(foam(b, r, w).q_BI, q_qm) < 1e-9  # FOAM solves the same problem without an eigensolver
        # Two-vector geometry: the error about the first vector grows as 1/sin(angle between them).
        bound = 6 * sig[1] / np.sqrt(1 - (r[0] @ r[1]) ** 2)
        assert _angle(q_tr, q_qm) < bound
        assert _angle(q_qm, q) < bound


def test_q_method_matches_numpy_eigh():
    """Independent reference: numpy's LAPACK eigensolver on Davenport's K."""
    rng = np.random.default_rng(11)
    for _ in range(20):
        b, r = _random_units(rng, 5), _random_units(rng, 5)  # inconsistent vectors: a hard eigenproblem
        w = rng.uniform(0.1, 1.0, 5)
        K = np.asarray(davenport_matrix(attitude_profile_matrix(b, r, w)))
        lam, V = np.linalg.eigh(K)
        q_ref = V[:, -1] * np.sign(V[3, -1])
        q = np.asarray(q_method(b, r, w).q_BI)
        assert np.allclose(np.abs(q @ q_ref), 1.0, atol=1e-10)
        assert np.isclose(q @ K @ q, lam[-1], rtol=1e-12)


def test_weights_behave_as_documented():
    rng = np.random.default_rng(5)
    q = _random_quat(rng)
    r = _random_units(rng, 3)
    b = r @ np.asarray(quat_to_dcm(q)).T + 0.01 * rng.standard_normal((3, 3))
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    w = np.array([0.2, 0.3, 0.5])
    for f in (q_method, quest):
        # Scaling all weights leaves the solution unchanged.
        assert _angle(f(b, r, w).q_BI, f(b, r, 7.0 * w).q_BI) < 1e-12
        # A heavier weight on vector 0 makes its residual smaller.
        res = []
        for w0 in (0.01, 1.0, 100.0):
            A = np.asarray(quat_to_dcm(f(b, r, np.array([w0, 1.0, 1.0])).q_BI))
            res.append(np.arccos(np.clip(b[0] @ (A @ r[0]), -1, 1)))
        assert res[0] > res[1] > res[2]
        # A zero weight removes the vector: same as solving with the other two only.
        assert _angle(f(b, r, np.array([0.0, 0.5, 0.5])).q_BI, f(b[1:], r[1:], np.array([0.5, 0.5])).q_BI) < 1e-10
    # weights_from_sigmas: inverse variances normalised to 1.
    assert np.allclose(weights_from_sigmas([1.0, 2.0]), [0.8, 0.2])


def test_triad_first_pair_exact():
    rng = np.random.default_rng(9)
    q = _random_quat(rng)
    A = np.asarray(quat_to_dcm(q))
    r = _random_units(rng, 2)
    b = r @ A.T + 0.02 * rng.standard_normal((2, 3))
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    At = np.asarray(quat_to_dcm(triad(b[0], b[1], r[0], r[1])))
    assert np.allclose(At @ r[0], b[0], atol=1e-12)
    assert not np.allclose(At @ r[1], b[1], atol=1e-4)


def test_casadi_parity():
    rng = np.random.default_rng(21)
    b, r = _random_units(rng, 3), _random_units(rng, 3)
    w = np.array([0.5, 0.3, 0.2])
    B = ca.SX.sym("b", 3, 3)
    R = ca.SX.sym("r", 3, 3)
    W = ca.SX.sym("w", 3)
    f = ca.Function(
        "ad",
        [B, R, W],
        [q_method(B, R, W).q_BI, quest(B, R, W).q_BI, triad(B[0, :].T, B[1, :].T, R[0, :].T, R[1, :].T)],
    )
    out = [np.asarray(o).ravel() for o in f(b, r, w)]
    assert np.allclose(out[0], q_method(b, r, w).q_BI, atol=1e-13)
    assert np.allclose(out[1], quest(b, r, w).q_BI, atol=1e-13)
    assert np.allclose(out[2], triad(b[0], b[1], r[0], r[1]), atol=1e-13)


def test_input_errors():
    with pytest.raises(AttitudeDeterminationError, match="sigmas_rad"):
        weights_from_sigmas([0.1, 0.0])
    with pytest.raises(AttitudeDeterminationError, match="N x 3"):
        q_method(np.ones((3, 2)), np.ones((3, 2)), np.ones(3))
    with pytest.raises(AttitudeDeterminationError, match="weights has 2"):
        quest(np.eye(3), np.eye(3), np.ones(2))


def test_foam_numpy_and_casadi_agree():
    rng = np.random.default_rng(11)
    r = _random_units(rng, 3)
    b = r @ np.asarray(quat_to_dcm(_random_quat(rng))).T + 1e-3 * rng.standard_normal((3, 3))
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    w = np.array([0.5, 0.3, 0.2])
    bs = ca.SX.sym("b", 3, 3)
    f = ca.Function("foam", [bs], [foam(bs, r, w).q_BI])
    np.testing.assert_allclose(np.array(f(b)).ravel(), foam(b, r, w).q_BI, atol=1e-13)


# ----------------------------------------------------------------------------- named results (issue 15)
def _noisy_case(rng, n=3, sig=(1e-3, 2e-3, 5e-3)):
    q = _random_quat(rng)
    r = _random_units(rng, n)
    sig = np.asarray(sig[:n])
    b = r @ np.asarray(quat_to_dcm(q)).T + sig[:, None] * rng.standard_normal((n, 3))
    return q, r, b / np.linalg.norm(b, axis=1, keepdims=True), sig


@pytest.mark.parametrize("solver", [q_method, quest, foam])
def test_solution_eigenvalue_loss_and_covariance_against_scipy(solver):
    """Independent library: scipy's ``Rotation.align_vectors`` (SVD solution of Wahba's problem) gives the
    root-sum-square residual and a sensitivity matrix that, multiplied by the harmonic mean of the
    variances, is the attitude covariance of M&C section 5.5 in the frame of its first argument (body)."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(31)
    for _ in range(10):
        _, r, b, sig = _noisy_case(rng)
        w = 1.0 / sig**2
        sol = solver(b, r, w)
        assert isinstance(sol, AttitudeSolution)
        rot, rssd, sens = Rotation.align_vectors(b, r, weights=w, return_sensitivity=True)
        # scipy's matrix maps r to b (our A_BI); its quaternion is the Hamilton (active) one, our conjugate
        A = np.asarray(quat_to_dcm(sol.q_BI))
        assert np.allclose(rot.as_matrix(), A, atol=1e-9)
        assert abs((rot.as_quat() * np.array([-1.0, -1.0, -1.0, 1.0])) @ sol.q_BI) == pytest.approx(1.0, abs=1e-9)
        # Wahba's loss 1/2 sum a_k |b_k - A r_k|^2 = lambda_0 - lambda_max (M&C eq. 5.34)
        direct = 0.5 * np.sum(w * np.sum((b - r @ A.T) ** 2, axis=1))
        assert sol.loss == pytest.approx(direct, rel=1e-6, abs=1e-9)
        assert sol.loss == pytest.approx(0.5 * rssd**2, rel=1e-6, abs=1e-9)
        assert sol.lambda_max == pytest.approx(np.sum(w) - direct, rel=1e-12)
        P_ref = sens * len(w) / np.sum(w)  # harmonic mean of the variances sigma_k^2
        # scipy evaluates the covariance from the measured B (M&C eq. 5.109), ours from A r_k (eq. 5.108): equal
        # for consistent vectors, and to first order in the noise (measured <= 0.5 % here)
        assert np.linalg.norm(sol.P_theta_B - P_ref) < 2e-2 * np.linalg.norm(P_ref)
        b_exact = r @ A.T
        _, _, sens_exact = Rotation.align_vectors(b_exact, r, weights=w, return_sensitivity=True)
        assert np.allclose(solver(b_exact, r, w).P_theta_B, sens_exact * len(w) / np.sum(w), rtol=1e-8, atol=0)


def test_covariance_matches_monte_carlo():
    """The stated covariance is the spread of the estimate: 4000 noisy draws of three vectors with the
    QUEST measurement model (isotropic noise orthogonal to each vector), q-method solution."""
    rng = np.random.default_rng(8)
    q = _random_quat(rng)
    A = np.asarray(quat_to_dcm(q))
    r = _random_units(rng, 3)
    sig = np.array([1e-3, 3e-3, 1e-2])
    w = 1.0 / sig**2
    n = 4000
    B = ca.SX.sym("b", 3, 3)
    solve = ca.Function("qm", [B], [q_method(B, r, w).q_BI]).map(n)  # the same code, evaluated in one batch
    draws = r @ A.T + sig[:, None] * rng.standard_normal((n, 3, 3))
    draws /= np.linalg.norm(draws, axis=2, keepdims=True)
    qs = np.array(solve(np.hstack(list(draws))))
    errs = []
    for k in range(n):
        E = np.asarray(quat_to_dcm(qs[:, k])) @ A.T  # = I - [dtheta x] for a small error
        errs.append([E[1, 2], E[2, 0], E[0, 1]])
    errs = np.asarray(errs)
    P_mc = errs.T @ errs / len(errs)
    P = q_method(r @ A.T, r, w).P_theta_B
    # sample covariance of 4000 draws: ~2.2 % relative standard error on each variance
    assert np.allclose(np.diag(P_mc), np.diag(P), rtol=0.08)
    assert np.linalg.norm(P_mc - P) < 0.08 * np.linalg.norm(P)


def test_normalised_weights_scale_the_covariance_by_sigma_tot_squared():
    rng = np.random.default_rng(2)
    _, r, b, sig = _noisy_case(rng)
    sigma_tot2 = 1.0 / np.sum(sig**-2.0)
    a = quest(b, r, 1.0 / sig**2)
    n = quest(b, r, weights_from_sigmas(sig))
    assert np.allclose(n.P_theta_B * sigma_tot2, a.P_theta_B, rtol=1e-9)
    assert _angle(a.q_BI, n.q_BI) < 1e-12
    # consistent vectors: zero loss
    assert q_method(r @ np.asarray(quat_to_dcm(a.q_BI)).T, r, np.ones(3)).loss == pytest.approx(0.0, abs=1e-12)


def test_named_result_on_casadi_symbols():
    rng = np.random.default_rng(4)
    _, r, b, sig = _noisy_case(rng)
    w = 1.0 / sig**2
    B = ca.SX.sym("b", 3, 3)
    for solver in (q_method, quest, foam):
        s = solver(B, r, w)
        f = ca.Function("f", [B], [s.q_BI, s.lambda_max, s.loss, s.P_theta_B])
        ref = solver(b, r, w)
        out = f(b)
        assert np.allclose(np.array(out[0]).ravel(), ref.q_BI, atol=1e-12)
        assert float(out[1]) == pytest.approx(ref.lambda_max, rel=1e-12)
        assert np.allclose(np.array(out[3]), ref.P_theta_B, rtol=1e-9)


def test_weight_errors():
    e = np.eye(3)
    with pytest.raises(AttitudeDeterminationError, match="non-negative numbers with a positive sum"):
        q_method(e, e, np.array([1.0, -1.0, 1.0]))
    with pytest.raises(AttitudeDeterminationError, match="positive sum"):
        foam(e, e, np.zeros(3))
