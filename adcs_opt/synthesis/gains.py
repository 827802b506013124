"""Attitude gain designs on the linearised plant: LQR (continuous, discrete), quaternion-feedback Kp, Kd.

Every design here computes the gain of the quaternion feedback law flown by the flight software
(:class:`adcs_opt.fsw.control.QuaternionFeedback`)::

    tau_B = -Kp e - Kd omega_e + omega x (J omega)        (e = q_e,1:3; seed eq. 78-81)

so the design model is the *torque* model of the linearisation (:func:`torque_model`): the six
attitude states of :func:`adcs_opt.synthesis.linear_model.linearization`, the body torque as input
(``B = [0; J^-1]``, ``J`` the plant's inertia at the operating point), and the law's gyroscopic
compensation linearised into ``A`` by a CasADi Jacobian (so the model is the plant the gains fly
in, not the bare rigid body). ``K = [Kp, Kd]`` (3 x 6). The momentum-device states are left out:
the allocation (wheel distribution, CMG steering) delivers the torque, and the device momentum
is a slow integrator that the attitude gains do not regulate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import control
import numpy as np
import scipy.linalg

from adcs_opt.errors import AdcsOptError
from adcs_opt.models.attitude import quat_to_dcm
from adcs_opt.models.plant import inertia_from_vector
from adcs_opt.synthesis.linear_model import Linearization

STATE_NAMES = ("q_e_x", "q_e_y", "q_e_z", "omega_e_x", "omega_e_y", "omega_e_z")
INPUT_NAMES = ("tau_B_x", "tau_B_y", "tau_B_z")


class SynthesisError(AdcsOptError):
    """A design that cannot be computed: bad limits, an unstabilisable model, an infeasible problem.

    ``constraint`` names what could not be met and ``status`` is the solver's status, when a solver ran.
    """

    def __init__(self, message: str, *, constraint: str | None = None, status: str | None = None):
        self.constraint, self.status = constraint, status
        super().__init__(message)


@dataclass(frozen=True)
class TorqueModel:
    """The 6-state design model ``z_dot = A z + B tau`` (module docstring)."""

    A: np.ndarray
    B: np.ndarray
    J_plant: np.ndarray  #: inertia of the plant at this operating point [kg m^2]
    J_law: np.ndarray  #: inertia the law compensates with (the nominal one) [kg m^2]

    def closed_loop(self, K) -> np.ndarray:
        return self.A - self.B @ np.asarray(K)


def torque_model(lin: Linearization, *, J_law=None) -> TorqueModel:
    """The torque-input design model of a linearisation (module docstring).

    ``J_law`` is the inertia the law's ``omega x J omega`` uses (default the plant's): for an
    inertia-uncertainty vertex, the plant's inertia changes and the law keeps the nominal one.
    """
    op = lin.operating_point
    J = np.asarray(inertia_from_vector(op.p[0:6]), float)
    J_law = J if J_law is None else np.asarray(J_law, float)
    z = ca.SX.sym("z", 6)
    e = z[0:3]
    q_e = ca.vertcat(e, ca.sqrt(1.0 - ca.dot(e, e)))
    w = z[3:6] + ca.mtimes(quat_to_dcm(q_e), ca.DM(op.omega_RI_R))
    comp = ca.cross(w, ca.mtimes(ca.DM(J_law), w))
    C = np.asarray(ca.Function("comp_jac", [z], [ca.jacobian(comp, z)])(np.zeros(6)))
    B = np.vstack([np.zeros((3, 3)), np.linalg.inv(J)])
    A = np.asarray(lin.A)[0:6, 0:6] + B @ C
    return TorqueModel(A=A, B=B, J_plant=J, J_law=J_law)


@dataclass(frozen=True)
class Limits:
    """Allowed excursions and the actuator limit behind Bryson's rule and the saturation bound."""

    pointing_error_rad: float  #: allowed attitude error (rotation angle) [rad]
    rate_error_rad_s: float  #: allowed body-rate error [rad/s]
    torque_N_m: float  #: torque the actuators deliver about any body axis [N m]

    def __post_init__(self):
        for name in ("pointing_error_rad", "rate_error_rad_s", "torque_N_m"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise SynthesisError(f"Limits.{name} = {v!r}; must be finite and > 0")
        if self.pointing_error_rad >= math.pi:
            raise SynthesisError(f"Limits.pointing_error_rad = {self.pointing_error_rad!r}; must be < pi")

    @property
    def e_max(self) -> float:
        """Error-quaternion vector part of the allowed error, ``sin(theta / 2)`` [-]."""
        return math.sin(0.5 * self.pointing_error_rad)

    @property
    def scale(self) -> np.ndarray:
        """State scaling ``diag(e_max (3), rate (3))``."""
        return np.array([self.e_max] * 3 + [self.rate_error_rad_s] * 3)


def actuator_torque_limit(scenario) -> float:
    """Torque the scenario's momentum devices (else magnetorquers) deliver about any axis [N m].

    Wheels: the motor's ``K_i i_max`` per wheel times the smallest singular value of ``G_B`` (the
    torque reachable in every direction); CMGs: ``h rate_max`` times the smallest singular value of
    the Jacobian at the initial gimbal angles; magnetorquers only: ``m_max`` times 30 uT.
    """
    act = scenario.sections.get("actuators")
    comps = {c.name: c for c in scenario.built.components}
    if act is not None and getattr(act, "wheels", None) is not None:
        w = act.wheels
        tau_w = float(w.motor.K_i * w.motor.i_max)
        s = np.linalg.svd(np.asarray(w.geometry.G_B, float), compute_uv=False)
        return tau_w * float(s[min(2, s.size - 1)] if s.size >= 3 else s[-1])
    if "cmg" in comps:
        g = comps["cmg"].geometry
        Jr = np.asarray(g.jacobian_function(comps["cmg"].delta0), float)
        s = np.linalg.svd(Jr, compute_uv=False)
        return float(g.rate_max * s[min(2, s.size - 1)])
    if act is not None and getattr(act, "magnetorquers", None) is not None:
        return float(np.max(act.magnetorquers.m_max) * 30e-6)
    raise SynthesisError("the scenario has no actuator: add [actuators.wheels], [actuators.cmg] or magnetorquers")


def bryson_weights(limits: Limits) -> tuple[np.ndarray, np.ndarray]:
    """Bryson's rule: ``Q = diag(1 / z_max^2)``, ``R = diag(1 / tau_max^2)`` (Bryson & Ho 1975, sec. 5.4)."""
    return np.diag(1.0 / limits.scale**2), np.eye(3) / limits.torque_N_m**2


@dataclass
class GainDesign:
    """A synthesised gain and what was checked of it."""

    method: str  #: "lqr" | "dlqr" | "lmi" | "quaternion_pd" | "magnetic"
    K: np.ndarray  #: ``u = -K z``
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    weights: dict = field(default_factory=dict)
    closed_loop_eigenvalues: np.ndarray | None = None
    verification: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)

    @property
    def Kp(self) -> np.ndarray:
        return np.asarray(self.K)[:, 0:3]

    @property
    def Kd(self) -> np.ndarray:
        return np.asarray(self.K)[:, 3:6]


def _check_stabilisable(A, B):
    n = A.shape[0]
    for lam in np.linalg.eigvals(A):
        if lam.real >= 0 and np.linalg.matrix_rank(np.hstack([A - lam * np.eye(n), B]), tol=1e-10) < n:
            raise SynthesisError(
                f"the model is not stabilisable (mode {lam:.3g} uncontrollable)", constraint="stabilisability"
            )


def lqr_design(model: TorqueModel, limits: Limits, *, dt: float | None = None) -> GainDesign:
    """LQR with Bryson's-rule weights; continuous (``control.lqr``) or discrete at ``dt`` (``control.dlqr``
    on the zero-order-hold model ``control.c2d``)."""
    Q, R = bryson_weights(limits)
    _check_stabilisable(model.A, model.B)
    if dt is None:
        K, _, E = control.lqr(model.A, model.B, Q, R)
        method, eig = "lqr", np.asarray(E)
    else:
        if not (np.isfinite(dt) and dt > 0):
            raise SynthesisError(f"dt = {dt!r}; must be finite and > 0")
        d = control.c2d(control.ss(model.A, model.B, np.eye(6), np.zeros((6, 3))), dt, method="zoh")
        K, _, E = control.dlqr(d.A, d.B, Q, R)
        method, eig = "dlqr", np.asarray(E)
    return GainDesign(
        method=method,
        K=np.asarray(K),
        state_names=STATE_NAMES,
        input_names=INPUT_NAMES,
        weights={"Q": np.diag(Q), "R": np.diag(R), "rule": "Bryson", **({"dt_s": dt} if dt else {})},
        closed_loop_eigenvalues=eig,
    )


def care_gain(model: TorqueModel, Q, R) -> np.ndarray:
    """``K = R^-1 B^T P`` with ``P`` from ``scipy.linalg.solve_continuous_are`` (the reference of the tests)."""
    P = scipy.linalg.solve_continuous_are(model.A, model.B, Q, R)
    return np.linalg.solve(R, model.B.T @ P)


def quaternion_pd_design(
    model: TorqueModel, limits: Limits, *, damping_ratio: float = 0.9, J_nominal=None
) -> GainDesign:
    """Kp, Kd of the quaternion feedback law from Wie, Weiss & Arapostathis (1989), Theorem 1.

    Stated condition: with ``Kp = k J`` (``k > 0`` a scalar, ``J`` the inertia) and ``Kd`` positive
    definite, ``V = omega^T J omega / (2k) + |q_e,1:3|^2 + (1 - q_e4)^2`` has
    ``V_dot = -omega^T Kd omega / k <= 0`` (LaSalle: global asymptotic stability of a fixed target;
    seed eq. 78). We take ``Kp = 2 wn^2 J``, ``Kd = 2 zeta wn J`` and choose the largest ``wn`` for which
    the command at the allowed error and rate (the Bryson limits) stays within the torque limit on
    every axis: ``2 wn^2 J_ii e_max + 2 zeta wn J_ii w_max <= tau_max`` (a quadratic in ``wn``).
    """
    if not (np.isfinite(damping_ratio) and damping_ratio > 0):
        raise SynthesisError(f"damping_ratio = {damping_ratio!r}; must be finite and > 0")
    J = model.J_law if J_nominal is None else np.asarray(J_nominal, float)
    jmax = float(np.max(np.sum(np.abs(J), axis=1)))  # worst row of J acting on a per-axis error
    a, b, c = 2.0 * jmax * limits.e_max, 2.0 * damping_ratio * jmax * limits.rate_error_rad_s, -limits.torque_N_m
    wn = (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)
    k = 2.0 * wn**2
    K = np.hstack([k * J, 2.0 * damping_ratio * wn * J])
    eig = np.linalg.eigvals(model.closed_loop(K))
    return GainDesign(
        method="quaternion_pd",
        K=K,
        state_names=STATE_NAMES,
        input_names=INPUT_NAMES,
        weights={"natural_frequency_rad_s": wn, "damping_ratio": damping_ratio, "k": k},
        closed_loop_eigenvalues=eig,
        extra={
            "stability_condition": "Kp = k J with k > 0 and Kd positive definite (Wie, Weiss & Arapostathis 1989)",
            "Kd_min_eigenvalue": float(np.min(np.linalg.eigvalsh(0.5 * (K[:, 3:] + K[:, 3:].T)))),
        },
    )


def spectral_abscissa(M) -> float:
    """Largest real part of the eigenvalues [1/s]."""
    return float(np.max(np.real(np.linalg.eigvals(M))))


def inertia_vertices(J_B, fraction: float) -> list[np.ndarray]:
    """The 8 vertices of ``+-fraction`` on each principal moment of ``J_B`` (principal axes kept)."""
    if not (np.isfinite(fraction) and 0 <= fraction < 1):
        raise SynthesisError(f"inertia uncertainty = {fraction!r}; allowed: 0 <= F < 1")
    lam, V = np.linalg.eigh(np.asarray(J_B, float))
    out = []
    for s in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1], indexing="ij")).reshape(3, -1).T:
        out.append(V @ np.diag(lam * (1.0 + fraction * s)) @ V.T)
    return out
