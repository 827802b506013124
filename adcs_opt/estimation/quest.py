"""QUEST (Shuster & Oh 1981) with sequential rotations (seed eq. 39-44; M&C section 5.3.2).

The optimal eigenvalue of Davenport's ``K`` is the largest root of the characteristic equation
(M&C eq. 5.45, equivalent to seed eq. 42 ``det(K - lambda I) = 0``)::

    f(l) = l^4 - (a + b) l^2 - c l + (a b + c s - d),
    s = tr B, kappa = tr adj(S), Delta = det S, a = s^2 - kappa, b = s^2 + z^T z,
    c = Delta + z^T S z, d = z^T S^2 z,

found by a fixed number of Newton-Raphson steps from ``l0 = sum a_k`` (seed eq. 40-41). The
quaternion follows from ``alpha = l^2 - s^2 + kappa``, ``beta = l - s``, ``gamma = (l + s) alpha - Delta``,
``x = (alpha I + beta S + S^2) z`` and ``q = [x; gamma] / |[x; gamma]|`` (M&C eq. 5.48-5.49; the
seed's eq. 43 is the Gibbs-vector form).

Sequential rotations: ``gamma -> 0`` for a 180 deg rotation (seed 9.1.3). The solution is computed in
the reference frame and in the three frames rotated by 180 deg about each reference axis
(``B -> B R_i``); the candidate with the largest unnormalised ``|gamma|`` (proportional to ``q'4^2``)
is kept and the rotation undone (``q_BI = q_BI' (x) q_I'I``). All four candidates are evaluated and blended by indicator
weights, so the code is branch-free for CasADi/C.
"""

from __future__ import annotations

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.estimation.qmethod import AttitudeSolution, attitude_profile_matrix, solution
from adcs_opt.models.attitude import quat_mul

_NEWTON_ITERATIONS = 6


def _adj_trace(S):
    """Trace of the adjugate of a 3 x 3 matrix (sum of principal 2 x 2 minors)."""
    return (
        S[1, 1] * S[2, 2]
        - S[1, 2] * S[2, 1]
        + S[0, 0] * S[2, 2]
        - S[0, 2] * S[2, 0]
        + S[0, 0] * S[1, 1]
        - S[0, 1] * S[1, 0]
    )


def quest_eigenvalue(B, lam0, *, iterations: int = _NEWTON_ITERATIONS):
    """Largest eigenvalue of ``K(B)`` by Newton-Raphson on the characteristic equation (eq. 41-42)."""
    s = bk.trace(B)
    S = B + bk.transpose(B)
    z = bk.vec(B[1, 2] - B[2, 1], B[2, 0] - B[0, 2], B[0, 1] - B[1, 0])
    kappa = _adj_trace(S)
    delta = bk.det(S)
    Sz = bk.matmul(S, z)
    a = s * s - kappa
    b = s * s + bk.dot(z, z)
    c = delta + bk.dot(z, Sz)
    d = bk.dot(Sz, Sz)
    lam = lam0
    for _ in range(iterations):
        f = lam**4 - (a + b) * lam**2 - c * lam + (a * b + c * s - d)
        fp = 4 * lam**3 - 2 * (a + b) * lam - c
        fp = bk.where(bk.fabs(fp) < 1e-300, 1e-300, fp)
        lam = lam - f / fp
    return lam


def _quest_unnormalized(B, lam):
    """``[x; gamma]`` of M&C eq. 5.48 for the eigenvalue ``lam``."""
    s = bk.trace(B)
    S = B + bk.transpose(B)
    z = bk.vec(B[1, 2] - B[2, 1], B[2, 0] - B[0, 2], B[0, 1] - B[1, 0])
    kappa = _adj_trace(S)
    delta = bk.det(S)
    alpha = lam * lam - s * s + kappa
    beta = lam - s
    gamma = (lam + s) * alpha - delta
    Sz = bk.matmul(S, z)
    x = alpha * z + beta * Sz + bk.matmul(S, Sz)
    return bk.vec(x[0], x[1], x[2], gamma)


def quest(b_B, r_I, weights, *, iterations: int = _NEWTON_ITERATIONS) -> AttitudeSolution:
    """QUEST attitude from N vector pairs.

    Parameters
    ----------
    b_B : (N, 3) measured unit vectors, body frame.
    r_I : (N, 3) reference unit vectors, I frame.
    weights : (N,) non-negative weights, see :mod:`adcs_opt.estimation.qmethod`.
    iterations : Newton-Raphson steps on the characteristic equation (fixed, branch-free).

    Returns
    -------
    :class:`~adcs_opt.estimation.qmethod.AttitudeSolution`: ``q_BI`` (scalar last, ``q4 >= 0``), the
    Newton eigenvalue ``lambda_max``, the loss and ``P_theta_B``.
    """
    B = attitude_profile_matrix(b_B, r_I, weights)
    lam0 = weights[0]
    for k in range(1, (b_B.shape[0])):
        lam0 = lam0 + weights[k]
    lam = quest_eigenvalue(B, lam0, iterations=iterations)
    # Candidate frames: identity and 180 deg about each reference axis; R_i = diag with two -1.
    flips = (None, np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0]))
    q_rot = (None, np.array([1.0, 0, 0, 0]), np.array([0, 1.0, 0, 0]), np.array([0, 0, 1.0, 0]))
    cands, scores = [], []
    for R, qr in zip(flips, q_rot):
        Bi = B if R is None else bk.matmul(B, R)
        v = _quest_unnormalized(Bi, lam)
        # [x; gamma] = alpha q' q'4 with the same alpha in every frame (adj(l I - K') = alpha q' q'^T),
        # so the largest unnormalised |gamma| marks the frame with the largest |q'4|.
        scores.append(bk.fabs(v[3]))
        v = v / bk.sqrt(bk.dot(v, v) + 1e-300)
        cands.append(v if qr is None else quat_mul(v, qr))
    q = bk.select_by_max(scores, cands)
    q = q / bk.norm(q)
    q = q * bk.where(q[3] < 0, -1.0, 1.0)
    return solution(q, lam, b_B, r_I, weights)
