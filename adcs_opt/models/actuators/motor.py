"""Brushless/brushed DC motor of a wheel or gimbal drive (seed 12.1.1, eq. 61-64).

Armature circuit and shaft (seed eq. 61-62)::

    L_a di_a/dt + R_a i_a = e_a - K_b w_rel
    J_m dw_rel/dt + tau_d = K_i i_a        (shaft fixed to a load of inertia J_load)

friction (seed eq. 63) ``tau_d = B_m w_rel + c sign(w_rel)``, where ``sign`` is replaced by
``bk.smooth_sign(w_rel, eps) = tanh(w_rel / eps)`` so that the same expression is differentiable
for CasADi (linearisation, optimisation) and exact to 1e-4 for ``|w_rel| > 5 eps``; electrical power
(seed eq. 64) ``P = R_a i_a^2`` plus the driver's idle power. The seed's eq. 64 counts the copper
losses only; the mechanical power ``K_b w i`` returned to or drawn from the rotor is not included.

The wheel driver accepts a torque command and closes a PID loop on the armature current
(:func:`current_loop`); :func:`current_pid_for_bandwidth` places it by pole-zero cancellation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from adcs_opt import backend as bk
from adcs_opt.errors import AdcsOptError


class MotorParameterError(AdcsOptError):
    """An invalid DC motor or driver parameter."""


def _positive(obj, names, *, allow_zero=()):
    for n in names:
        v = getattr(obj, n)
        ok = isinstance(v, (int, float)) and math.isfinite(v) and (v > 0 or (n in allow_zero and v == 0))
        if not ok:
            rule = ">= 0" if n in allow_zero else "> 0"
            raise MotorParameterError(f"{type(obj).__name__}.{n} = {v!r}: must be a finite number {rule}")


@dataclass(frozen=True)
class DCMotorParams:
    """DC motor + driver parameters (SI).

    Attributes
    ----------
    R_a : armature resistance [Ohm].
    L_a : armature inductance [H] (used only when the current is a state).
    K_b : back-EMF constant [V s/rad].
    K_i : torque constant [N m/A].
    J_rotor : inertia of the rotor and everything spinning with it about the shaft [kg m^2].
    B_m : viscous friction coefficient [N m s/rad].
    c_coulomb : Coulomb friction torque [N m].
    friction_eps : width of the smooth sign in the Coulomb term [rad/s].
    V_max : driver voltage limit [V].
    i_max : driver current limit [A].
    omega_max : speed limit of the driver [rad/s] (torque commands that would exceed it are zeroed).
    P_idle : driver/electronics idle power [W].
    """

    R_a: float
    L_a: float
    K_b: float
    K_i: float
    J_rotor: float
    B_m: float = 0.0
    c_coulomb: float = 0.0
    friction_eps: float = 1e-2
    V_max: float = 5.0
    i_max: float = 1.0
    omega_max: float = 1000.0
    P_idle: float = 0.0

    def __post_init__(self):
        _positive(self, ("R_a", "K_b", "K_i", "J_rotor", "friction_eps", "V_max", "i_max", "omega_max"))
        _positive(self, ("L_a", "B_m", "c_coulomb", "P_idle"), allow_zero=("L_a", "B_m", "c_coulomb", "P_idle"))

    @property
    def tau_max(self) -> float:
        """Torque at the current limit ``K_i i_max`` [N m]."""
        return self.K_i * self.i_max

    @property
    def h_max(self) -> float:
        """Momentum at the speed limit ``J_rotor omega_max`` [N m s]."""
        return self.J_rotor * self.omega_max


def motor_from_datasheet(
    *,
    h_max: float,
    tau_max: float,
    omega_max: float,
    V_supply: float,
    P_idle: float = 0.0,
    emf_fraction: float = 0.8,
    friction_fraction: float = 0.02,
    L_a: float = 0.0,
) -> DCMotorParams:
    """Motor parameters consistent with a wheel datasheet (momentum, torque, speed, supply).

    Datasheets give ``h_max``, ``tau_max`` and the speed range, not the winding constants, so they
    are derived here by stated assumptions: the back-EMF at full speed is ``emf_fraction`` of the
    supply (``K_b = K_i = emf_fraction V / omega_max``, SI motor constants), the full torque is still
    available at full speed (``R_a = (1 - emf_fraction) V / i_max``), and friction at full speed is
    ``friction_fraction`` of ``tau_max`` (half viscous, half Coulomb). ``J_rotor = h_max / omega_max``.
    """
    for n, v in (("h_max", h_max), ("tau_max", tau_max), ("omega_max", omega_max), ("V_supply", V_supply)):
        if not (math.isfinite(v) and v > 0):
            raise MotorParameterError(f"motor_from_datasheet: {n} = {v!r}: must be a finite number > 0")
    if not 0 < emf_fraction < 1:
        raise MotorParameterError(f"motor_from_datasheet: emf_fraction = {emf_fraction!r}: must be in (0, 1)")
    K = emf_fraction * V_supply / omega_max
    i_max = tau_max / K
    tf = friction_fraction * tau_max
    return DCMotorParams(
        R_a=(1 - emf_fraction) * V_supply / i_max,
        L_a=L_a,
        K_b=K,
        K_i=K,
        J_rotor=h_max / omega_max,
        B_m=0.5 * tf / omega_max,
        c_coulomb=0.5 * tf,
        friction_eps=1e-3 * omega_max,
        V_max=V_supply,
        i_max=i_max,
        omega_max=omega_max,
        P_idle=P_idle,
    )


# ----------------------------------------------------------------------------- eq. 61-64
def friction_torque(omega_rel, motor: DCMotorParams):
    """Bearing friction ``B_m w + c smooth_sign(w, eps)`` [N m] (seed eq. 63)."""
    return motor.B_m * omega_rel + motor.c_coulomb * bk.smooth_sign(omega_rel, motor.friction_eps)


def armature_current_rate(i_a, omega_rel, e_a, motor: DCMotorParams):
    """``di_a/dt = (e_a - R_a i_a - K_b w) / L_a`` [A/s] (seed eq. 61); requires ``L_a > 0``."""
    if motor.L_a <= 0:
        raise MotorParameterError(f"DCMotorParams.L_a = {motor.L_a!r}: must be > 0 when the current is a state")
    return (e_a - motor.R_a * i_a - motor.K_b * omega_rel) / motor.L_a


def quasi_static_current(omega_rel, e_a, motor: DCMotorParams):
    """Armature current in the limit ``L_a -> 0`` of eq. 61: ``(e_a - K_b w) / R_a`` [A]."""
    return (e_a - motor.K_b * omega_rel) / motor.R_a


def motor_torque(i_a, motor: DCMotorParams):
    """Electromagnetic torque ``K_i i_a`` [N m] (seed eq. 62)."""
    return motor.K_i * i_a


def electrical_power(i_a, motor: DCMotorParams):
    """Per-motor power ``R_a i_a^2 + P_idle`` [W] (seed eq. 64 + driver idle power), elementwise."""
    return motor.R_a * i_a**2 + motor.P_idle


def saturate_voltage(e_a, motor: DCMotorParams):
    """Driver voltage limit ``clip(e_a, -V_max, V_max)`` [V]."""
    return bk.clip(e_a, -motor.V_max, motor.V_max)


@dataclass(frozen=True)
class ShaftRates:
    """Time derivatives of the motor states (``i_dot`` is None for the quasi-static current)."""

    omega_dot: Any  #: shaft angular acceleration relative to the stator [rad/s^2]
    i_dot: Any  #: armature current rate [A/s]
    i_a: Any  #: armature current [A]
    torque: Any  #: electromagnetic torque [N m]
    friction: Any  #: friction torque [N m]


def shaft_dynamics(omega_rel, e_a, motor: DCMotorParams, *, J_load: float = 0.0, i_a=None) -> ShaftRates:
    """Eq. 61-63 for a motor driving a load of inertia ``J_load`` fixed to a non-rotating stator.

    ``i_a`` None: quasi-static current (``L_a -> 0``); otherwise the current is a state and its rate
    is returned. ``(J_rotor + J_load) w_dot = K_i i_a - tau_d``.
    """
    if i_a is None:
        i = quasi_static_current(omega_rel, e_a, motor)
        i_dot = None
    else:
        i = i_a
        i_dot = armature_current_rate(i_a, omega_rel, e_a, motor)
    tq = motor_torque(i, motor)
    fr = friction_torque(omega_rel, motor)
    return ShaftRates(omega_dot=(tq - fr) / (motor.J_rotor + J_load), i_dot=i_dot, i_a=i, torque=tq, friction=fr)


# ----------------------------------------------------------------------------- current PID (seed 12.1.1)
@dataclass(frozen=True)
class CurrentPID:
    """PID gains of the driver's current loop.

    ``kp`` [V/A], ``ki`` [V/(A s)], ``kd`` [V s/A], derivative filter bandwidth ``n_filter`` [rad/s].
    The back-EMF ``K_b w`` is fed forward; the integrator uses back-calculation anti-windup.
    """

    kp: float
    ki: float
    kd: float = 0.0
    n_filter: float = 1e4

    def __post_init__(self):
        _positive(self, ("kp", "n_filter"))
        _positive(self, ("ki", "kd"), allow_zero=("ki", "kd"))


def current_pid_for_bandwidth(motor: DCMotorParams, bandwidth_rad_s: float) -> CurrentPID:
    """PI gains ``kp = L_a w_c``, ``ki = R_a w_c`` (``kd = 0``).

    The PI zero cancels the armature pole ``R_a/L_a``, so ``i/i_ref = w_c/(s + w_c)``: a first-order
    response with 2 % settling time ``4 / w_c`` (with the back-EMF fed forward). The derivative term
    is available but not needed once the pole is cancelled.
    """
    if not (math.isfinite(bandwidth_rad_s) and bandwidth_rad_s > 0):
        raise MotorParameterError(f"bandwidth_rad_s = {bandwidth_rad_s!r}: must be a finite number > 0")
    if motor.L_a <= 0:
        raise MotorParameterError(f"DCMotorParams.L_a = {motor.L_a!r}: a current loop needs L_a > 0")
    return CurrentPID(kp=motor.L_a * bandwidth_rad_s, ki=motor.R_a * bandwidth_rad_s)


@dataclass(frozen=True)
class CurrentLoopOutput:
    """Driver voltage and the derivatives of the PID states."""

    e_a: Any  #: applied (saturated) armature voltage [V]
    z_dot: Any  #: integrator rate [A]
    xf_dot: Any  #: derivative-filter state rate [A/s]


def current_loop(i_ref, i_a, z, xf, omega_rel, motor: DCMotorParams, gains: CurrentPID) -> CurrentLoopOutput:
    """PID on the armature current with back-EMF feed-forward and voltage saturation.

    ``e = i_ref - i_a``; derivative ``kd n (e - xf)`` with filter ``xf_dot = n (e - xf)``;
    ``V = K_b w + kp e + ki z + kd n (e - xf)``; ``z_dot = e + (sat(V) - V) / kp`` (back-calculation).
    """
    e = i_ref - i_a
    d = gains.n_filter * (e - xf)
    v = motor.K_b * omega_rel + gains.kp * e + gains.ki * z + gains.kd * d
    v_sat = saturate_voltage(v, motor)
    return CurrentLoopOutput(e_a=v_sat, z_dot=e + (v_sat - v) / gains.kp, xf_dot=d)


def torque_to_current_reference(tau_cmd, omega_rel, motor: DCMotorParams):
    """Current reference of the torque-commanded driver [A].

    ``tau_cmd / K_i`` limited to ``+-i_max``, and zero when the wheel is at its speed limit and the
    command would spin it further (speed saturation).
    """
    i_ref = bk.clip(tau_cmd / motor.K_i, -motor.i_max, motor.i_max)
    at_limit = bk.fabs(omega_rel) >= motor.omega_max
    same_dir = omega_rel * tau_cmd > 0
    if bk.is_symbolic(tau_cmd, omega_rel):
        import casadi as ca

        blocked = ca.logic_and(at_limit, same_dir)
    else:
        blocked = at_limit & same_dir
    return bk.where(blocked, 0.0 * i_ref, i_ref)


def ideal_driver_current(i_ref, omega_rel, motor: DCMotorParams):
    """Current of a driver whose current loop is much faster than the attitude dynamics [A].

    Singular-perturbation limit of :func:`current_loop` (``L_a -> 0``, loop bandwidth -> infinity):
    the current equals its reference within what the voltage limit allows,
    ``(-V_max - K_b w)/R_a <= i <= (V_max - K_b w)/R_a``.
    """
    lo = quasi_static_current(omega_rel, -motor.V_max, motor)
    hi = quasi_static_current(omega_rel, motor.V_max, motor)
    return bk.clip(i_ref, lo, hi)
