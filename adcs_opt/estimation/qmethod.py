"""Wahba's problem and Davenport's q-method (seed eq. 30-38; Markley & Crassidis section 5.3).

Weights
-------
Wahba's loss is ``E = 1/2 sum_k a_k |b_k - A r_k|^2`` (seed eq. 30). With the QUEST measurement
model (vector ``k`` has isotropic angular noise of 1-sigma ``sigma_k``) the maximum-likelihood choice
is ``a_k proportional to 1/sigma_k^2`` (M&C section 5.4); :func:`weights_from_sigmas` returns these
normalised to sum to 1. Multiplying all weights by one positive constant leaves the solution
unchanged; a vector with a larger weight is matched more closely; a zero weight removes the vector.

The eigenproblem of Davenport's ``K`` (4 x 4, symmetric) is solved by a fixed number of cyclic Jacobi
sweeps, written once with :mod:`adcs_opt.backend` so that the same branch-free code runs on numpy
and on CasADi symbols (for C export); 10 sweeps reach machine precision for 4 x 4 matrices
(Jacobi converges quadratically; Golub & Van Loan section 8.5).

Results
-------
:func:`q_method`, :func:`~adcs_opt.estimation.quest` and :func:`~adcs_opt.estimation.foam` return an
:class:`AttitudeSolution`: the quaternion ``q_BI``, the optimal eigenvalue ``lambda_max`` of ``K``
(equivalently of FOAM's characteristic equation), Wahba's loss at the optimum
``loss = sum_k a_k - lambda_max`` (M&C eq. 5.34 with ``g(q) = lambda_max``), and the attitude-error
covariance of the QUEST measurement model (M&C section 5.5.1, eq. 5.84 and 5.108)::

    P_theta_B = [ sum_k a_k (I - b_k b_k^T) ]^-1,    b_k = A(q_BI) r_k / |r_k|,

the covariance [rad^2] of the small body-frame rotation ``delta_theta`` with ``A = exp(-[delta_theta x])
A_true`` when the weights are the inverse noise variances ``a_k = 1 / sigma_k^2`` [rad^-2]; for weights
normalised to sum to 1 (:func:`weights_from_sigmas`) it is in units of ``sigma_tot^2 = 1 / sum_k
sigma_k^-2``, i.e. multiply by ``sigma_tot^2``. Its inverse is computed by the adjugate with a guarded
determinant, so an unobservable case (fewer than two non-parallel vectors) gives huge, finite values.

Argument forms
--------------
The Wahba solvers take ``(N, 3)`` arrays of body and reference vectors and ``(N,)`` weights (any number
of vectors, weighted); :func:`~adcs_opt.estimation.triad` takes four named vectors because it is
defined for exactly two ordered pairs and its ordering is its weighting.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.errors import AdcsOptError

_JACOBI_SWEEPS = 10
_PAIRS = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))


class AttitudeDeterminationError(AdcsOptError):
    """Invalid input to a static attitude determination routine (shapes, weights)."""


@dataclass(frozen=True)
class AttitudeSolution:
    """Solution of Wahba's problem (numpy arrays, or CasADi expressions on symbols).

    Attributes
    ----------
    q_BI : (4,) quaternion, scalar last, ``q4 >= 0``.
    lambda_max : optimal (largest) eigenvalue of Davenport's ``K`` [same units as the weights].
    loss : Wahba's loss at the optimum, ``sum_k a_k - lambda_max`` (>= 0; 0 for consistent vectors).
    P_theta_B : (3, 3) attitude-error covariance in body axes [rad^2] for weights ``1 / sigma_k^2``
        (module docstring; multiply by ``sigma_tot^2`` for normalised weights).
    """

    q_BI: Any
    lambda_max: Any
    loss: Any
    P_theta_B: Any


def _adjugate3(M):
    """Adjugate of a 3 x 3 matrix (``adj(M) M = det(M) I``), numpy or CasADi."""
    c = [
        [
            M[(j + 1) % 3, (i + 1) % 3] * M[(j + 2) % 3, (i + 2) % 3]
            - M[(j + 1) % 3, (i + 2) % 3] * M[(j + 2) % 3, (i + 1) % 3]
            for j in range(3)
        ]
        for i in range(3)
    ]
    return bk.mat(c)


def attitude_covariance(q_BI, r_I, weights):
    """``P_theta_B = [sum_k a_k (I - b_k b_k^T)]^-1`` with ``b_k = A(q_BI) r_k / |r_k|`` (M&C eq. 5.108) [rad^2]."""
    from adcs_opt.models.attitude import quat_to_dcm

    A = quat_to_dcm(q_BI)
    F = None
    for k, r in enumerate(vector_rows(r_I)):
        b = bk.safe_normalize(bk.matmul(A, r))
        term = weights[k] * (bk.eye(3) - bk.outer(b, b))
        F = term if F is None else F + term
    adj = _adjugate3(F)
    det = F[0, 0] * adj[0, 0] + F[0, 1] * adj[1, 0] + F[0, 2] * adj[2, 0]
    return adj / bk.where(bk.fabs(det) > 1e-300, det, 1e-300)


def _weight_sum(weights, n: int):
    total = weights[0]
    for k in range(1, n):
        total = total + weights[k]
    return total


def _check_weights(weights, n: int):
    if bk.is_symbolic(weights):
        return weights
    w = np.asarray(weights, dtype=float)
    if w.shape != (n,) or not np.all(np.isfinite(w)) or np.any(w < 0) or not np.sum(w) > 0:
        raise AttitudeDeterminationError(
            f"weights = {weights!r}; allowed: {n} finite non-negative numbers with a positive sum"
        )
    return w


def solution(q, lam, b_B, r_I, weights) -> AttitudeSolution:
    """The :class:`AttitudeSolution` of a Wahba solver's quaternion ``q`` and eigenvalue ``lam``."""
    n = len(vector_rows(r_I))
    return AttitudeSolution(
        q_BI=q,
        lambda_max=lam,
        loss=_weight_sum(weights, n) - lam,
        P_theta_B=attitude_covariance(q, r_I, weights),
    )


def weights_from_sigmas(sigmas_rad) -> np.ndarray:
    """Wahba weights ``a_k = sigma_k^-2 / sum_j sigma_j^-2`` from 1-sigma angular errors [rad]."""
    s = np.asarray(sigmas_rad, dtype=float)
    if s.ndim != 1 or s.size == 0 or not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise AttitudeDeterminationError(f"sigmas_rad = {sigmas_rad!r}; expected a 1-D list of finite numbers > 0")
    w = 1.0 / s**2
    return w / np.sum(w)


def vector_rows(M):
    """The rows of an N x 3 array as 3-vectors of the matching backend (numpy (3,), CasADi (3, 1))."""
    if bk.is_symbolic(M):
        return [bk.transpose(M[k, :]) for k in range(M.shape[0])]
    M = np.asarray(M, dtype=float)
    if M.ndim != 2 or M.shape[1] != 3:
        raise AttitudeDeterminationError(f"expected an N x 3 array of vectors, got shape {M.shape}")
    return [M[k] for k in range(M.shape[0])]


def attitude_profile_matrix(b_B, r_I, weights):
    """``B = sum_k a_k b_k r_k^T`` (seed eq. 35, M&C eq. 5.30)."""
    bs, rs = vector_rows(b_B), vector_rows(r_I)
    if len(bs) != len(rs):
        raise AttitudeDeterminationError(f"b_B has {len(bs)} vectors but r_I has {len(rs)}")
    if not bk.is_symbolic(weights) and np.size(weights) != len(bs):
        raise AttitudeDeterminationError(f"weights has {np.size(weights)} entries for {len(bs)} vectors")
    weights = _check_weights(weights, len(bs))
    B = None
    for k, (b, r) in enumerate(zip(bs, rs)):
        term = weights[k] * bk.outer(b, r)
        B = term if B is None else B + term
    return B


def davenport_matrix(B):
    """Davenport's ``K = [[S - tr(B) I, z], [z^T, tr(B)]]`` with ``S = B + B^T``, ``z = [B23-B32, B31-B13, B12-B21]``.

    This is M&C eq. 5.33 in the scalar-last convention, for which ``g(q) = q^T K q`` (seed eq. 33).
    The seed's eq. 34 writes ``-Z`` in the upper-right block, a sign typo (with ``+Z`` in the lower
    left the matrix would not be symmetric); the symmetric standard form is used.
    """
    s = bk.trace(B)
    z = bk.vec(B[1, 2] - B[2, 1], B[2, 0] - B[0, 2], B[0, 1] - B[1, 0])
    S = B + bk.transpose(B)
    rows = []
    for i in range(3):
        rows.append([S[i, j] - (s if i == j else 0.0) for j in range(3)] + [z[i]])
    rows.append([z[0], z[1], z[2], s])
    return bk.mat(rows)


def _jacobi_rotation(K, V, p, q):
    """One Jacobi rotation annihilating ``K[p, q]`` (Golub & Van Loan algorithm 8.5.1), branch-free."""
    apq = K[p, q]
    small = bk.fabs(apq) < 1e-300
    tau = (K[q, q] - K[p, p]) / (2.0 * bk.where(small, 1.0, apq))
    # |tau| > 1e150 would overflow tau^2: use the asymptote t = 1 / (2 tau) there (both branches stay finite).
    big = bk.fabs(tau) > 1e150
    tau_s = bk.where(big, 0.0, tau)
    t = bk.where(big, 0.5 / bk.where(big, tau, 1.0), bk.sign(tau_s) / (bk.fabs(tau_s) + bk.sqrt(1.0 + tau_s * tau_s)))
    t = bk.where(tau == 0, 1.0, t)
    t = bk.where(small, 0.0, t)
    c = 1.0 / bk.sqrt(1.0 + t * t)
    s = t * c
    n = 4
    J = [[(1.0 if i == j else 0.0) for j in range(n)] for i in range(n)]
    J[p][p], J[q][q], J[p][q], J[q][p] = c, c, s, -s
    Jm = bk.mat(J)
    K_new = bk.matmul(bk.transpose(Jm), bk.matmul(K, Jm))
    V_new = bk.matmul(V, Jm)
    return K_new, V_new


def symmetric_eig4(K, *, sweeps: int = _JACOBI_SWEEPS):
    """Eigen-decomposition of a symmetric 4 x 4 matrix by cyclic Jacobi: ``(eigenvalues, V)``.

    ``K ~= V diag(eigenvalues) V^T``; eigenvalues are the diagonal after ``sweeps`` sweeps (unsorted).
    """
    V = bk.eye(4)
    for _ in range(sweeps):
        for p, q in _PAIRS:
            K, V = _jacobi_rotation(K, V, p, q)
    return bk.vec(K[0, 0], K[1, 1], K[2, 2], K[3, 3]), V


def q_method(b_B, r_I, weights) -> AttitudeSolution:
    """Davenport's q-method: ``q_BI`` = eigenvector of ``K`` for its largest eigenvalue (seed eq. 38).

    Parameters
    ----------
    b_B : (N, 3) measured unit vectors, body frame.
    r_I : (N, 3) reference unit vectors, I frame.
    weights : (N,) non-negative weights (see the module docstring; e.g. :func:`weights_from_sigmas`).

    Returns
    -------
    :class:`AttitudeSolution`: ``q_BI`` (scalar last, ``q4 >= 0``), ``lambda_max``, ``loss``, ``P_theta_B``.
    """
    K = davenport_matrix(attitude_profile_matrix(b_B, r_I, weights))
    lam, V = symmetric_eig4(K)
    # Branch-free arg-max: the eigenvector of the largest eigenvalue (ties to the lowest index).
    lams = [lam[i] for i in range(4)]
    q = bk.asvector(bk.select_by_max(lams, [V[:, i] for i in range(4)]))
    lam_max = bk.select_by_max(lams, lams)
    q = q / bk.norm(q)
    q = q * bk.where(q[3] < 0, -1.0, 1.0)
    return solution(q, lam_max, b_B, r_I, weights)
