"""CMG steering laws of seed Table 2 and the wheel torque distribution law (flight algorithms).

All laws are symbolic (numpy or CasADi through ``adcs_opt.backend``) so they can be emitted as C.
They map a commanded rate of the cluster momentum ``h_dot_cmd`` (the control torque asked of the
spacecraft is ``tau = -h_dot_cmd``) to gimbal-rate commands through the Jacobian ``J`` (k x N) of
the cluster on its torque axes. With Wie's dimensionless parameters, pass the Jacobian and the
command normalised by the flywheel momentum ``h`` (``J/h``, ``h_dot/h``); the returned rates are
then in [rad/s].

* Moore-Penrose pseudo-inverse ``J^T (J J^T)^-1`` (Wie 2008 eq. 7.60).
* Singularity-robust (SR) inverse ``J^T (J J^T + lambda I)^-1`` with
  ``lambda = lambda0 exp(-mu det(J J^T))`` (Nakamura & Hanafusa 1986; Wie, Bailey & Heiberg 2001).
* Singularity-passing generalised SR inverse ``J^T (J J^T + lambda E(t))^-1`` with the
  time-varying symmetric off-diagonal dither ``E = [[1, e3, e2], [e3, 1, e1], [e2, e1, 1]]``,
  ``e_i = eps0 sin(omega t + phi_i)`` (Wie, "Singularity escape/avoidance steering logic for
  control moment gyro systems", AIAA GNC 2003 / JGCD 28(5) 2005); for a 2-D torque space the
  single off-diagonal is ``e1``; for 1-D it reduces to the SR inverse.
* QP steering (:func:`qp_steering`): least squares with the SR weight under the gimbal-rate box,
  by a fixed number of projected-gradient steps.
* Singularity measure ``m = sqrt(det(J J^T))``: defined with the CMG models
  (:mod:`adcs_opt.models.actuators.cmg_singularity`, beside the singular direction and the
  elliptic/hyperbolic classification) and re-exported here.
"""

from __future__ import annotations

import math

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.models.actuators.cmg_singularity import singularity_measure  # noqa: F401  (re-exported)


def _gram(J):
    return bk.matmul(J, bk.transpose(J))


def _k(J) -> int:
    return int(J.shape[0])


def pseudo_inverse_steering(J, h_dot_cmd, *, eps: float = 1e-12):
    """Moore-Penrose law ``delta_dot = J^T (J J^T + eps I)^-1 h_dot_cmd``.

    ``eps`` is only a numerical guard (1e-12 in normalised units) so that the expression stays
    finite at an exact singularity; the rates then grow as ``1/eps`` — the law's known failure.
    """
    k = _k(J)
    return bk.matmul(bk.transpose(J), bk.solve(_gram(J) + eps * np.eye(k), h_dot_cmd))


def sr_weight(J, *, lambda0: float = 0.01, mu: float = 10.0):
    """``lambda = lambda0 exp(-mu det(J J^T))``."""
    return lambda0 * bk.exp(-mu * bk.det(_gram(J)))


def singularity_robust_steering(J, h_dot_cmd, *, lambda0: float = 0.01, mu: float = 10.0):
    """SR inverse ``delta_dot = J^T (J J^T + lambda I)^-1 h_dot_cmd``."""
    lam = sr_weight(J, lambda0=lambda0, mu=mu)
    return bk.matmul(bk.transpose(J), bk.solve(_gram(J) + lam * np.eye(_k(J)), h_dot_cmd))


def dither_matrix(
    t,
    k: int,
    *,
    eps0: float = 0.01,
    omega: float = math.pi / 2,
    phases: tuple[float, float, float] = (0.0, math.pi / 2, math.pi),
):
    """Symmetric dither ``E(t)`` (k x k) with unit diagonal and ``eps0 sin(omega t + phi_i)`` terms."""
    e = [eps0 * bk.sin(omega * t + ph) for ph in phases]
    if k == 3:
        return bk.mat([[1.0, e[2], e[1]], [e[2], 1.0, e[0]], [e[1], e[0], 1.0]])
    if k == 2:
        return bk.mat([[1.0, e[0]], [e[0], 1.0]])
    return bk.mat([[1.0 + 0.0 * e[0]]])


def singularity_passing_steering(
    J,
    h_dot_cmd,
    t,
    *,
    lambda0: float = 0.01,
    mu: float = 10.0,
    eps0: float = 0.01,
    omega: float = math.pi / 2,
    phases: tuple[float, float, float] = (0.0, math.pi / 2, math.pi),
):
    """Generalised SR inverse ``delta_dot = J^T (J J^T + lambda E(t))^-1 h_dot_cmd`` (Wie 2005).

    The off-diagonal dither makes ``(J J^T + lambda E)^-1 h_dot`` leave the singular direction, so
    the gimbals move (with a small, transient torque error) where the pseudo-inverse and the SR
    inverse stall.
    """
    lam = sr_weight(J, lambda0=lambda0, mu=mu)
    E = dither_matrix(t, _k(J), eps0=eps0, omega=omega, phases=phases)
    return bk.matmul(bk.transpose(J), bk.solve(_gram(J) + lam * E, h_dot_cmd))


def qp_steering(
    J,
    h_dot_cmd,
    *,
    rate_max: float,
    lambda0: float = 0.01,
    mu: float = 10.0,
    iterations: int = 40,
    **_unused,
):
    """Box-constrained least-squares (QP) steering, fixed iterations, branch-free (runs in the
    compiled loop and emits as C).

    ``min |J x - h_dot|^2 + lambda |x|^2  s.t.  |x_i| <= rate_max`` with the SR weight
    ``lambda = lambda0 exp(-mu det(J J^T))``, solved by ``iterations`` steps of the accelerated
    projected gradient (FISTA, Beck & Teboulle 2009) from the clipped SR solution, step
    ``1 / L`` with ``L = 2 (|J|_F^2 + lambda)`` (an upper bound of the Hessian's norm, so no
    eigenvalue is computed). Unlike clipping the pseudo-inverse, the rates keep the torque
    direction as far as the limits allow. ``adcs_opt.synthesis.steering_qp`` solves the same
    problem with cvxpy + Clarabel (the reference of the tests).
    """
    lam = sr_weight(J, lambda0=lambda0, mu=mu)
    Jt = bk.transpose(J)
    L = 2.0 * (bk.sumsqr(J) + lam)
    x = bk.clip(singularity_robust_steering(J, h_dot_cmd, lambda0=lambda0, mu=mu), -rate_max, rate_max)
    y, x_prev, tk = x, x, 1.0
    for _ in range(int(iterations)):
        grad = 2.0 * (bk.matmul(Jt, bk.matmul(J, y) - h_dot_cmd) + lam * y)
        x = bk.clip(y - grad / L, -rate_max, rate_max)
        t_next = 0.5 * (1.0 + math.sqrt(1.0 + 4.0 * tk * tk))
        y = x + ((tk - 1.0) / t_next) * (x - x_prev)
        x_prev, tk = x, t_next
    return x


#: Steering laws by scenario name; each is ``f(J, h_dot_cmd, t, **params)`` ("qp" also takes ``rate_max``).
STEERING_LAWS = {
    "pseudo_inverse": lambda J, h, t, **kw: pseudo_inverse_steering(J, h, **kw),
    "singularity_robust": lambda J, h, t, **kw: singularity_robust_steering(J, h, **kw),
    "singularity_passing": lambda J, h, t, **kw: singularity_passing_steering(J, h, t, **kw),
    "qp": lambda J, h, t, rate_max=math.inf, **kw: qp_steering(J, h, rate_max=rate_max, **kw),
}


def wheel_torque_distribution(D, tau_cmd_B):
    """Wheel motor torque commands ``tau_w = -D tau_cmd_B`` [N m] for a body torque ``tau_cmd_B``.

    ``D`` is the (N x 3) minimum-norm distribution matrix ``G_B^+``
    (:func:`adcs_opt.models.actuators.wheels.distribution_matrix`); the minus sign because the body
    feels ``-G_B tau_w``.
    """
    return -bk.matmul(D, tau_cmd_B)
