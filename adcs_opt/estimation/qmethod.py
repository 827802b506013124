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
"""

from __future__ import annotations

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.errors import AdcsOptError

_JACOBI_SWEEPS = 10
_PAIRS = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))


class AttitudeDeterminationError(AdcsOptError):
    """Invalid input to a static attitude determination routine (shapes, weights)."""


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


def q_method(b_B, r_I, weights):
    """Davenport's q-method: ``q_BI`` = eigenvector of ``K`` for its largest eigenvalue (seed eq. 38).

    Parameters
    ----------
    b_B : (N, 3) measured unit vectors, body frame.
    r_I : (N, 3) reference unit vectors, ECI.
    weights : (N,) non-negative weights (see the module docstring; e.g. :func:`weights_from_sigmas`).

    Returns
    -------
    (4,) quaternion, scalar last, ``q4 >= 0``.
    """
    K = davenport_matrix(attitude_profile_matrix(b_B, r_I, weights))
    lam, V = symmetric_eig4(K)
    # Branch-free arg-max: the eigenvector of the largest eigenvalue (ties to the lowest index).
    q = bk.asvector(bk.select_by_max([lam[i] for i in range(4)], [V[:, i] for i in range(4)]))
    q = q / bk.norm(q)
    return q * bk.where(q[3] < 0, -1.0, 1.0)
