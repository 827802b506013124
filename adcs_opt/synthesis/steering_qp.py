"""The QP steering problem for design studies (cvxpy + Clarabel) and a steering-law comparison.

Problem, per step: ``min |J x - h_dot|^2 + lambda |x|^2`` subject to ``|x_i| <= rate_max`` and,
with the previous rates ``x_prev`` and step ``dt``, ``|x_i - x_prev,i| <= accel_max dt``. The flight
version (:func:`adcs_opt.control.steering.qp_steering`) solves the rate-limited problem by fixed
projected-gradient iterations; this one is the reference it is tested against and adds the
acceleration limit.
"""

from __future__ import annotations

import numpy as np

from adcs_opt.synthesis.gains import SynthesisError


def qp_steering_reference(J, h_dot, *, rate_max, lam=0.0, x_prev=None, accel_max=None, dt=None) -> np.ndarray:
    """Rates [rad/s] of the QP by cvxpy + Clarabel (module docstring)."""
    import cvxpy as cp

    J = np.asarray(J, float)
    x = cp.Variable(J.shape[1])
    cons = [cp.abs(x) <= rate_max]
    if accel_max is not None:
        cons.append(cp.abs(x - np.asarray(x_prev, float)) <= accel_max * dt)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(J @ x - np.asarray(h_dot, float)) + lam * cp.sum_squares(x)), cons)
    prob.solve(solver=cp.CLARABEL)
    if prob.status not in ("optimal", "optimal_inaccurate"):
        raise SynthesisError(f"steering QP: solver status {prob.status}", constraint="rate box", status=prob.status)
    return np.asarray(x.value)


def track_momentum(geometry, laws: dict, *, delta0, h_dot_cmd, duration_s: float, dt: float = 0.01) -> dict:
    """Gimbal kinematics ``delta_dot = law(J(delta)/h, h_dot/h)`` clipped to the rate limit, for each law,
    along a constant momentum-rate command [N m]; returns per law the momentum error [N m s] at the
    end, the largest rate [rad/s] and the smallest singularity measure."""
    from adcs_opt.models.actuators.cmg import cmg_jacobian, cmg_momentum
    from adcs_opt.models.actuators.cmg_singularity import singularity_measure

    h = float(np.max(geometry.h_rotor)) if np.ndim(geometry.h_rotor) else float(geometry.h_rotor)
    out = {}
    for name, law in laws.items():
        d = np.asarray(delta0, float).copy()
        H0 = np.asarray(cmg_momentum(geometry, d), float).ravel()
        rmax, mmin = 0.0, np.inf
        n = int(round(duration_s / dt))
        for k in range(n):
            J = np.asarray(cmg_jacobian(geometry, d), float) / h
            rate = np.clip(
                np.asarray(law(J, np.asarray(h_dot_cmd) / h, k * dt), float).ravel(),
                -geometry.rate_max,
                geometry.rate_max,
            )
            rmax, mmin = max(rmax, float(np.max(np.abs(rate)))), min(mmin, float(singularity_measure(J)))
            d = d + dt * rate
        H = np.asarray(cmg_momentum(geometry, d), float).ravel()
        err = float(np.linalg.norm(H - H0 - np.asarray(h_dot_cmd) * duration_s))
        out[name] = {"momentum_error_Nms": err, "max_rate_rad_s": rmax, "min_singularity": mmin}
    return out
