"""State feedback by linear matrix inequalities (cvxpy + Clarabel): decay rate, saturation, robustness.

Problem (Boyd, El Ghaoui, Feron & Balakrishnan, *Linear Matrix Inequalities in System and Control
Theory*, SIAM 1994, sections 5.1, 7.2.1 and 7.2.3), in the scaled state ``z = D s``, ``u = u_max v``
(``D`` the Bryson limits of :class:`adcs_opt.synthesis.gains.Limits`), variables ``X = X^T > 0``
(``P = X^-1``), ``W = K X``:

decay (every vertex ``i`` of the polytope of models)
    ``A_i X + X A_i^T - B_i W - W^T B_i^T + 2 alpha X <= 0``: ``V = s^T P s`` decays at least as
    ``exp(-2 alpha t)`` for every model in the convex hull (one common Lyapunov function);
saturation (the invariant ellipsoid ``E = {s : s^T P s <= 1}``)
    ``[[1, W_j], [W_j^T, X]] >= 0`` for each input row ``j``: ``|u_j| <= u_max`` everywhere in ``E``;
initial set
    ``X >= t I`` with ``t >= 1``: ``E`` contains the box of allowed errors, so a start inside the
    limits never asks more than the actuators give;

objective: maximise ``t`` (the largest ellipsoid). ``K = u_max W X^-1 D^-1``. An infeasible problem
is re-solved with the constraint groups added one at a time, and the error names the first that
cannot be met, with Clarabel's status.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from adcs_opt.synthesis.gains import INPUT_NAMES, STATE_NAMES, GainDesign, Limits, SynthesisError, TorqueModel

CONSTRAINT_GROUPS = ("decay", "saturation", "initial_set")


@dataclass(frozen=True)
class LmiCertificate:
    """Numerical check of an LMI design (recomputed from the returned ``K`` and ``P``)."""

    max_decay_residual: float  #: max over vertices of lambda_max(Acl^T P + P Acl + 2 alpha P), scaled [-]
    max_input_in_ellipsoid: float  #: max_j sqrt(K_j X K_j^T) / u_max [-]
    min_P_eigenvalue: float
    worst_spectral_abscissa: float  #: max over vertices of max Re eig(A - B K) [1/s]


def _solve(models, limits, alpha, groups):
    import cvxpy as cp

    D = limits.scale
    umax = limits.torque_N_m
    Di = np.diag(1.0 / D)
    n, m = 6, 3
    X = cp.Variable((n, n), symmetric=True)
    W = cp.Variable((m, n))
    t = cp.Variable()
    cons = [X >> 1e-6 * np.eye(n)]
    if "decay" in groups:
        for mdl in models:
            A = Di @ mdl.A @ np.diag(D)
            B = Di @ mdl.B * umax
            L = A @ X + X @ A.T - B @ W - W.T @ B.T + 2.0 * alpha * X
            cons.append(0.5 * (L + L.T) << 0)
    if "saturation" in groups:
        for j in range(m):
            cons.append(cp.bmat([[np.ones((1, 1)), W[j : j + 1, :]], [W[j : j + 1, :].T, X]]) >> 0)
    if "initial_set" in groups:
        cons += [X >> t * np.eye(n), t >= 1.0]
    else:
        cons += [X >> t * np.eye(n), t <= 1e3]
    prob = cp.Problem(cp.Maximize(t), cons)
    with warnings.catch_warnings():  # an inaccurate solution is reported through its status
        warnings.simplefilter("ignore", UserWarning)
        prob.solve(solver=cp.CLARABEL)
    return prob, X, W, t


def lmi_design(
    models: Sequence[TorqueModel], limits: Limits, *, decay_rate: float, groups: Sequence[str] = CONSTRAINT_GROUPS
) -> tuple[GainDesign, LmiCertificate]:
    """One gain for every model of ``models`` (the inertia vertices) with the decay rate ``decay_rate``
    [1/s], the saturation bound and the initial set (module docstring)."""
    if not (np.isfinite(decay_rate) and decay_rate >= 0):
        raise SynthesisError(f"decay rate = {decay_rate!r}; must be finite and >= 0", constraint="decay")
    unknown = set(groups) - set(CONSTRAINT_GROUPS)
    if unknown:
        raise SynthesisError(f"constraint groups {sorted(unknown)}; allowed: {CONSTRAINT_GROUPS}")
    prob, X, W, t = _solve(models, limits, decay_rate, groups)
    if prob.status not in ("optimal", "optimal_inaccurate"):
        failed, status = None, prob.status
        for k in range(1, len(groups) + 1):
            p_k = _solve(models, limits, decay_rate, groups[:k])[0]
            if p_k.status not in ("optimal", "optimal_inaccurate"):
                failed, status = groups[k - 1], p_k.status
                break
        what = {
            "decay": f"no common Lyapunov function gives decay rate {decay_rate} 1/s at all {len(models)} vertices",
            "saturation": "the torque limit cannot hold over the invariant ellipsoid",
            "initial_set": "the invariant ellipsoid within the torque limit cannot contain the allowed errors",
            None: "the full problem",
        }[failed]
        raise SynthesisError(
            f"LMI infeasible: constraint '{failed}' ({what}); solver status {status}",
            constraint=failed,
            status=status,
        )
    D, umax = limits.scale, limits.torque_N_m
    Xv, Wv = np.asarray(X.value), np.asarray(W.value)
    K_s = Wv @ np.linalg.inv(Xv)
    K = umax * K_s @ np.diag(1.0 / D)
    cert = certificate(models, K, Xv, limits, decay_rate)
    design = GainDesign(
        method="lmi",
        K=K,
        state_names=STATE_NAMES,
        input_names=INPUT_NAMES,
        weights={"decay_rate_1_s": decay_rate, "vertices": len(models), "ellipsoid_t": float(t.value)},
        closed_loop_eigenvalues=np.linalg.eigvals(models[0].closed_loop(K)),
        extra={"solver_status": prob.status, "X_scaled": Xv},
    )
    return design, cert


def certificate(models, K, X_scaled, limits: Limits, alpha: float) -> LmiCertificate:
    """Check the LMI certificate numerically from ``K`` and ``X`` (scaled coordinates)."""
    D = limits.scale
    Di = np.diag(1.0 / D)
    P = np.linalg.inv(X_scaled)
    K_s = np.asarray(K) @ np.diag(D) / limits.torque_N_m
    res, absc = [], []
    for mdl in models:
        Acl = Di @ mdl.closed_loop(K) @ np.diag(D)
        L = Acl.T @ P + P @ Acl + 2.0 * alpha * P
        res.append(float(np.max(np.linalg.eigvalsh(0.5 * (L + L.T))) / np.max(np.linalg.eigvalsh(P))))
        absc.append(float(np.max(np.real(np.linalg.eigvals(mdl.closed_loop(K))))))
    u_peak = float(np.max(np.sqrt(np.einsum("ij,jk,ik->i", K_s, X_scaled, K_s))))
    return LmiCertificate(
        max_decay_residual=max(res),
        max_input_in_ellipsoid=u_peak,
        min_P_eigenvalue=float(np.min(np.linalg.eigvalsh(P))),
        worst_spectral_abscissa=max(absc),
    )
