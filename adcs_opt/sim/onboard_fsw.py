"""Symbolic pieces of the ADCS area (seed Figure 2): the sensor Function, the flight-software Function
and the truth-comparison Function that :class:`adcs_opt.sim.onboard.AdcsSoftware` compiles.

Three CasADi Functions, each built once from the models (never a second copy of a model):

``adcs_sensors(t, x_plant, env, p, x_sensors, noise) -> (x_sensors_next, y)``
    every configured sensor sampled at once from the true state (``PlantContext.build`` with the
    plant's inertia from ``p``, and the whole plant state by signal name in
    ``ctx.extras["plant_state"]``, e.g. ``"wheels.h_w"`` for the wheel tachometer); the simulator
    keeps the outputs of sensors that are not due.
``adcs_fsw(t, x_fsw, y) -> (x_fsw_next, u, logs)``
    the flight software, the part that runs on the on-board computer and will be exported as C: it
    sees the sensor outputs only. On-board computer block (GPS-reset propagator, on-board IGRF and
    sun: the ECI references), static determination from the sun / magnetic-field pair, the
    recursive filter initialised by that determination, and the (still zero) actuator commands.
    With a wheel tachometer the AEKF's dynamics model receives the stored wheel momentum
    (:func:`wheel_momentum_inputs`).
``adcs_truth(x_plant, env, x_sensors, logs) -> errors``
    what a ground analyst computes against the truth: estimation and determination errors, gyro
    bias error, on-board reference errors (:func:`adcs_opt.obc.reference_errors`). It is kept out of
    the flight software so that the exported code never depends on the truth.

Freshness: a held output is not a new measurement. The flight software knows its sampling
schedule, so a sensor's validity flag is multiplied by ``fresh = [t is a multiple of period_s]``
before the filter and the GPS reset see it (the filter would otherwise fuse one sample several
times). The gyro that drives the MEKF's propagation and the wheel tachometer that gives the AEKF its
stored momentum are the exceptions: their held readings are the best values between their samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from adcs_opt import backend as bk
from adcs_opt.estimation.aekf import AEKF
from adcs_opt.estimation.foam import foam
from adcs_opt.estimation.kalman import EstimatorConfigError
from adcs_opt.estimation.mekf import MEKF
from adcs_opt.estimation.qmethod import q_method
from adcs_opt.estimation.quest import quest
from adcs_opt.estimation.triad import triad
from adcs_opt.models.actuators.wheels import cluster_momentum, cluster_torque
from adcs_opt.models.attitude import quat_conj, quat_mul, xi_matrix
from adcs_opt.models.context import ENV_SIZE, PlantContext, unpack_env
from adcs_opt.models.plant import Signal, inertia_from_vector
from adcs_opt.models.sensors import CoarseSunSensors, FineSunSensor, Gyro, Magnetometer, Sensor
from adcs_opt.models.sensors.tachometer import PLANT_STATE_KEY
from adcs_opt.obc import OnboardComputer, reference_errors
from adcs_opt.scenario.sections.estimation import CSS_SIGMA_RAD

_RAD2DEG = 180.0 / np.pi
#: Sun and field closer than this angle give no static attitude (TRIAD's second axis is undefined) [rad].
MIN_PAIR_ANGLE_RAD = np.deg2rad(5.0)


# ----------------------------------------------------------------------------- layouts
@dataclass(frozen=True)
class SensorLayout:
    """Where one sensor's outputs, states and noise draws sit in the stacked vectors."""

    sensor: Sensor
    y: slice
    x: slice
    noise: slice
    keys: tuple[tuple[str, slice], ...]  #: ``(f"{name}.{output}", slice in y)``

    @property
    def name(self) -> str:
        return self.sensor.name


def sensor_layouts(sensors: tuple[Sensor, ...]) -> tuple[SensorLayout, ...]:
    """Stacking order of the sensors' outputs ``y``, states and noise (the order of ``sensors``)."""
    out, iy, ix, jn = [], 0, 0, 0
    for s in sensors:
        keys, i0 = [], iy
        for sig in s.outputs:
            keys.append((f"{s.name}.{sig.name}", slice(iy, iy + sig.size)))
            iy += sig.size
        out.append(
            SensorLayout(s, slice(i0, iy), slice(ix, ix + s.state_size), slice(jn, jn + s.noise_size), tuple(keys))
        )
        ix += s.state_size
        jn += s.noise_size
    return tuple(out)


def sensor_columns(layouts) -> list[str]:
    """``sensor.<name>.<output>[_<label>] [unit]`` for every entry of ``y``."""
    cols = []
    for lay in layouts:
        for sig in lay.sensor.outputs:
            cols += [f"sensor.{lay.name}.{c}" for c in sig.column_names()]
    return cols


def _split(vector, keys):
    """``{key: vector[slice]}`` (scalars for 1-element slices)."""
    return {k: (vector[s] if s.stop - s.start > 1 else vector[s.start]) for k, s in keys}


# ----------------------------------------------------------------------------- sensors
def sensor_function(
    layouts, *, nx_plant: int, np_plant: int, state_slices: dict[str, slice] | None = None
) -> ca.Function:
    """``adcs_sensors(t, x_plant, env, p, x_sensors, noise) -> (x_sensors_next, y)``.

    ``state_slices`` (``Plant.slices("state")``) exposes the true plant state to the sensors as
    ``ctx.extras["plant_state"] = {signal name: x_plant[slice]}`` (the wheel tachometer reads
    ``"<wheels>.h_w"``).
    """
    t = ca.SX.sym("t")
    x = ca.SX.sym("x_plant", nx_plant)
    env = ca.SX.sym("env", ENV_SIZE)
    p = ca.SX.sym("p", np_plant)
    nxs = sum(lay.sensor.state_size for lay in layouts)
    nn = sum(lay.sensor.noise_size for lay in layouts)
    xs = ca.SX.sym("x_sensors", nxs)
    noise = ca.SX.sym("noise", nn)
    ctx = PlantContext.build(t=t, q_BI=x[0:4], omega_BI_B=x[4:7], env_vector=env, J_B=inertia_from_vector(p[0:6]))
    ctx.extras[PLANT_STATE_KEY] = {name: x[sl] for name, sl in (state_slices or {}).items()}
    ys, xn = [], []
    for lay in layouts:
        smp = lay.sensor.sample(ctx, xs[lay.x], noise[lay.noise], t)
        ys.append(lay.sensor.output_vector(smp.y))
        if lay.sensor.state_size:
            xn.append(smp.x_next)
    x_next = ca.vertcat(*xn) if xn else ca.SX(0, 1)
    return ca.Function(
        "adcs_sensors",
        [t, x, env, p, xs, noise],
        [x_next, ca.vertcat(*ys)],
        ["t", "x_plant", "env", "p", "x_sensors", "noise"],
        ["x_sensors_next", "y"],
    )


# ----------------------------------------------------------------------------- flight software
@dataclass(frozen=True)
class WheelMomentumSource:
    """How the flight software knows the momentum stored in the wheels: tachometer and commands.

    Attributes
    ----------
    tachometer : name of the :class:`~adcs_opt.models.sensors.WheelTachometer` (its ``speed`` output).
    G_B : (3, N) wheel spin axes, body frame [-].
    J_rotor : axial rotor inertia of one wheel [kg m^2].
    command : slice of the wheel torque commands ``tau_cmd`` [N m] in the flight software's command
        vector ``u`` (the plant input ``<wheels>.tau_cmd``).
    """

    tachometer: str
    G_B: np.ndarray
    J_rotor: float
    command: slice


@dataclass(frozen=True)
class FlightSoftwareSpec:
    """What the flight-software Function contains.

    Attributes
    ----------
    layouts : sensor layouts (the ``y`` input).
    obc : on-board computer block.
    estimator : MEKF, AEKF or None (static determination only).
    determination : ``"triad" | "q_method" | "quest" | "foam"``, or None when there is no sun/field pair.
    dt : on-board computer period [s].
    n_commands : size of the command part of the plant input (zeros until the control laws land).
    initial_attitude_sigma_rad, initial_second_sigma : prior 1-sigmas of the filter at its
        initialisation: attitude [rad], and gyro bias (MEKF) or rate (AEKF) [rad/s].
    momentum : stored wheel momentum for the AEKF's dynamics model (None: withheld, the filter
        propagates without it).
    """

    layouts: tuple[SensorLayout, ...]
    obc: OnboardComputer
    estimator: MEKF | AEKF | None
    determination: str | None
    dt: float
    n_commands: int
    initial_attitude_sigma_rad: float
    initial_second_sigma: float
    momentum: WheelMomentumSource | None = None

    @property
    def uses_momentum(self) -> bool:
        """True when the AEKF receives the stored wheel momentum."""
        return self.momentum is not None and isinstance(self.estimator, AEKF)

    @property
    def n_est(self) -> int:
        return 0 if self.estimator is None else sum(s.size for s in self.estimator.states)

    @property
    def n_fsw(self) -> int:
        """``x_fsw = [x_obc (7), x_est, initialised (1)]``."""
        return 7 + self.n_est + 1

    def sensors_of(self, cls) -> list[Sensor]:
        return [lay.sensor for lay in self.layouts if isinstance(lay.sensor, cls)]

    def log_signals(self) -> tuple[Signal, ...]:
        """Signals of the ``logs`` output (columns via :meth:`Signal.column_names`)."""
        sig = []
        if self.estimator is not None:
            second = ("sigma3_bias", "deg/s") if isinstance(self.estimator, MEKF) else ("sigma3_rate", "deg/s")
            sig += [
                Signal("est.q_BI", 4, "-", ("1", "2", "3", "4")),
                Signal("est.omega_BI_B", 3, "rad/s"),
                Signal("est.bias", 3, "rad/s"),
                Signal("est.sigma3_att", 3, "deg"),
                Signal(f"est.{second[0]}", 3, second[1]),
                Signal("est.initialised", 1, "-"),
            ]
            for name, size, unit in innovation_blocks(self.estimator):
                sig.append(Signal(f"est.innovation.{name}", size, unit))
            if self.uses_momentum:
                sig.append(Signal("est.h_wheels_B", 3, "N m s"))
        if self.determination is not None:
            sig += [Signal("det.q_BI", 4, "-", ("1", "2", "3", "4")), Signal("det.valid", 1, "-")]
        sig += [
            Signal("obc.r_I", 3, "m"),
            Signal("obc.sun_I", 3, "-"),
            Signal("obc.B_I", 3, "T"),
            Signal("obc.reset", 1, "-"),
        ]
        return tuple(sig)


def innovation_blocks(est) -> list[tuple[str, int, str]]:
    """``(measurement name, size, unit)`` of the stacked innovation vector, in the filter's order."""
    blocks = []
    q_size = 3 if isinstance(est, MEKF) else 4
    blocks += [(m.sensor, q_size, "-") for m in est.quaternions]
    blocks += [(f"{m.sensor}.{m.output}", 3, "-") for m in est.vectors]
    if isinstance(est, AEKF):
        blocks += [(m.sensor, 3, "rad/s") for m in est.rates]
    return blocks


def _fresh(t, period_s: float):
    """1.0 when ``t`` is (to 1e-6 of a period) a whole multiple of ``period_s``, else 0.0."""
    r = t / period_s
    return bk.where(bk.fabs(r - bk.floor(r + 0.5)) < 1e-6, 1.0, 0.0)


def filter_prior(spec: FlightSoftwareSpec, q0, second0):
    """Filter state at initialisation: attitude ``q0``, bias (MEKF) or rate (AEKF) ``second0`` [rad/s],
    with the scenario's initial sigmas: the filters' own ``initial_state`` (symbolic-capable)."""
    est, sa, s2 = spec.estimator, spec.initial_attitude_sigma_rad, spec.initial_second_sigma
    if isinstance(est, MEKF):
        return est.initial_state(q0, bias0=second0, sigma_attitude_rad=sa, sigma_bias_rad_s=s2)
    return est.initial_state(q0, omega0_BI_B=second0, sigma_attitude_rad=sa, sigma_rate_rad_s=s2)


def _attitude_covariance(est, q, P):
    """Body rotation-vector covariance (3 x 3) and the covariance of the second block (3 x 3)."""
    if isinstance(est, MEKF):
        return P[0:3, 0:3], P[3:6, 3:6]
    # q_true = q + dq, dq = 1/2 Xi(q) dtheta  =>  dtheta = 2 Xi(q)^T dq (M&C eq. 6.58 / Xi^T Xi = I3).
    Xi = xi_matrix(q)
    return 4.0 * bk.matmul(bk.transpose(Xi), bk.matmul(P[0:4, 0:4], Xi)), P[4:7, 4:7]


def _sigma3_deg(C):
    return _RAD2DEG * 3.0 * bk.vec(*[bk.sqrt(bk.fmax(C[i, i], 0.0)) for i in range(3)])


def _static_determination(spec: FlightSoftwareSpec, meas: dict, refs: dict):
    """``(q_BI, valid)`` from the sun (fine sensor, else coarse) and magnetometer pair, or None."""
    fine, coarse = spec.sensors_of(FineSunSensor), spec.sensors_of(CoarseSunSensors)
    mags = spec.sensors_of(Magnetometer)
    if spec.determination is None:
        return None
    mag = mags[0]
    v_mag = meas[f"{mag.name}.valid"]
    b_mag = bk.safe_normalize(meas[f"{mag.name}.B_B"])
    r_mag = bk.safe_normalize(refs["B_I"])
    # Sun: the fine sensor when it has the sun, else the photodiodes (seed 15: "aided by 10 photodiodes").
    b_sun, v_sun, sig_sun = 0.0, 0.0, 0.0
    chain = [(s, s.sigma_rad) for s in fine] + [(s, CSS_SIGMA_RAD) for s in coarse]
    for s, sig in reversed(chain):
        v = meas[f"{s.name}.valid"]
        b_sun = v * bk.safe_normalize(meas[f"{s.name}.sun_B"]) + (1.0 - v) * b_sun
        sig_sun = v * sig + (1.0 - v) * sig_sun
        v_sun = bk.fmax(v, v_sun)
    r_sun = bk.safe_normalize(refs["sun_I"])
    sep = bk.norm(bk.cross(b_sun, b_mag))
    valid = v_sun * v_mag * bk.where(sep >= float(np.sin(MIN_PAIR_ANGLE_RAD)), 1.0, 0.0)
    if spec.determination == "triad":
        q = triad(b_sun, b_mag, r_sun, r_mag)
    else:
        # Wahba weights 1/sigma^2 (M&C section 5.4), with the magnetometer's angular sigma of the filter model.
        sig_mag = _magnetometer_sigma(spec, mag, refs["B_I"])
        w_sun = 1.0 / bk.fmax(sig_sun, 1e-6) ** 2
        w_mag = 1.0 / sig_mag**2
        w = bk.vec(w_sun, w_mag) / (w_sun + w_mag)
        b = bk.transpose(bk.hstack(b_sun, b_mag))
        r = bk.transpose(bk.hstack(r_sun, r_mag))
        q = {"q_method": q_method, "quest": quest, "foam": foam}[spec.determination](b, r, w)
    return bk.asvector(q), valid


def wheel_momentum_inputs(source: WheelMomentumSource, speed, valid, omega_est_B, tau_cmd) -> dict:
    """AEKF propagation inputs from the tachometer and the wheel commands (numpy or CasADi).

    ``h_B = G_B h_w`` with ``h_w = J_w (Omega_meas + G_B^T omega_est)`` (the absolute axial momentum of
    the wheel state, Markley & Crassidis section 3.3.5, from the measured relative speed and the
    estimated body rate; seed eq. 59), zero while the tachometer is not valid; ``h_dot_B = G_B tau_cmd``
    (seed eq. 60, the commanded axial torques: the motor torque the flight software asks for, friction
    unmodelled on board).

    Returns
    -------
    ``{"h_B": [N m s], "h_dot_B": [N m]}``, the keys of :meth:`AEKF.step`'s ``inputs``.
    """
    G = np.asarray(source.G_B, dtype=float)
    h_w = source.J_rotor * (speed + bk.matmul(G.T, omega_est_B))
    return {"h_B": valid * cluster_momentum(G, h_w), "h_dot_B": cluster_torque(G, tau_cmd)}


def _magnetometer_sigma(spec, mag, B_ref):
    if spec.estimator is not None:
        for m in spec.estimator.vectors:
            if m.sensor == mag.name:
                return m.sigma(B_ref)
    return bk.sqrt(np.deg2rad(0.5) ** 2 + mag.sigma_T**2 / bk.fmax(bk.dot(B_ref, B_ref), 1e-300))


def fsw_function(spec: FlightSoftwareSpec) -> ca.Function:
    """``adcs_fsw(t, x_fsw, y) -> (x_fsw_next, u, logs)`` (see the module docstring)."""
    ny = sum(lay.sensor.output_size for lay in spec.layouts)
    t = ca.SX.sym("t")
    x = ca.SX.sym("x_fsw", spec.n_fsw)
    y = ca.SX.sym("y", ny)
    est = spec.estimator
    held = {spec.momentum.tachometer} if spec.momentum is not None else set()
    meas = {}
    for lay in spec.layouts:
        meas.update(_split(y, lay.keys))
        drives = (isinstance(est, MEKF) and lay.name == est.gyro) or lay.name in held
        if not drives:
            meas[f"{lay.name}.valid"] = meas[f"{lay.name}.valid"] * _fresh(t, lay.sensor.period_s)

    # Actuator commands: zeros until the control laws exist; the AEKF's h_dot_B reads them.
    u = ca.SX.zeros(spec.n_commands)
    obc = spec.obc.step(x[0:7], meas, t, spec.dt)
    logs, x_next = [], [obc.x_next]
    det = _static_determination(spec, meas, obc.refs)
    initialised = x[7 + spec.n_est]
    if est is not None:
        x_est = x[7 : 7 + spec.n_est]
        if det is not None:
            q_det, v_det = det
            init_now = (1.0 - initialised) * v_det
            gyros = spec.sensors_of(Gyro)
            if isinstance(est, MEKF) or not gyros:
                second0 = ca.SX.zeros(3)
            else:  # AEKF: rate prior from the gyro when it has a sample
                g = gyros[0]
                second0 = meas[f"{g.name}.valid"] * meas[f"{g.name}.omega_B"]
            x_est = bk.where(init_now > 0.5, filter_prior(spec, q_det, second0), x_est)
            init_next = bk.fmax(initialised, v_det)
        else:
            init_next = initialised
        meas_filter = meas
        if det is not None:
            # The samples that built the prior on the initialisation tick are not fused a second time.
            not_init = 1.0 - init_now
            used = spec.sensors_of(FineSunSensor) + spec.sensors_of(CoarseSunSensors) + spec.sensors_of(Magnetometer)
            meas_filter = dict(meas)
            for s in used:
                meas_filter[f"{s.name}.valid"] = not_init * meas[f"{s.name}.valid"]
        inputs = None
        if spec.uses_momentum:
            # The prior rate of this tick converts the relative speeds to absolute momentum (the
            # G^T omega part is ~1e-4 of J_w Omega at a momentum-wheel bias speed).
            src = spec.momentum
            inputs = wheel_momentum_inputs(
                src,
                meas[f"{src.tachometer}.speed"],
                meas[f"{src.tachometer}.valid"],
                x_est[4:7],
                u[src.command],
            )
        st = est.step(x_est, meas_filter, obc.refs, spec.dt, inputs=inputs)
        x_next.append(bk.where(init_next > 0.5, st.x_next, x_est))
        C_att, C_2 = _attitude_covariance(est, st.q_BI, st.P)
        logs += [st.q_BI, st.omega_BI_B, st.bias, _sigma3_deg(C_att), _sigma3_deg(C_2), init_next]
        if est.innovation_size:
            logs.append(st.innovation)
        if inputs is not None:
            logs.append(inputs["h_B"])
        x_next.append(init_next)
    else:
        x_next.append(initialised)
    if det is not None:
        logs += [det[0], det[1]]
    logs += [obc.refs["r_I"], obc.refs["sun_I"], obc.refs["B_I"], obc.reset]
    return ca.Function(
        "adcs_fsw",
        [t, x, y],
        [ca.vertcat(*x_next), u, ca.vertcat(*logs)],
        ["t", "x_fsw", "y"],
        ["x_fsw_next", "u", "logs"],
    )


def fsw_initial_state(spec: FlightSoftwareSpec, *, r0_I, v0_I, q_prior=None, second_prior=None) -> np.ndarray:
    """``x_fsw`` at ``t = 0``: the on-board propagator from ``r0_I``, ``v0_I`` and the filter.

    With ``q_prior`` the filter starts initialised at that attitude (no static determination
    available); otherwise it waits for the first valid determination (its state is a dummy until then).
    """
    x_obc = spec.obc.initial_state(r0_I, v0_I)
    if spec.estimator is None:
        return np.concatenate([x_obc, [0.0]])
    started = q_prior is not None
    q0 = np.asarray(q_prior if started else [0.0, 0.0, 0.0, 1.0], float)
    s0 = np.zeros(3) if second_prior is None else np.asarray(second_prior, float)
    x_est = np.asarray(bk.to_numpy(filter_prior(spec, q0, s0)), float).ravel()
    return np.concatenate([x_obc, x_est, [1.0 if started else 0.0]])


# ----------------------------------------------------------------------------- truth comparison
TRUTH_SIGNALS_EST = (
    Signal("est.error_angle", 1, "rad"),
    Signal("est.dtheta", 3, "rad"),
    Signal("est.bias_error", 3, "rad/s"),
)
TRUTH_SIGNALS_DET = (Signal("det.error_angle", 1, "rad"),)
TRUTH_SIGNALS_OBC = (
    Signal("obc.position_error", 1, "m"),
    Signal("obc.sun_angle_error", 1, "rad"),
    Signal("obc.B_angle_error", 1, "rad"),
    Signal("obc.B_magnitude_error", 1, "T"),
)


def truth_signals(spec: FlightSoftwareSpec) -> tuple[Signal, ...]:
    sig = TRUTH_SIGNALS_EST if spec.estimator is not None else ()
    sig += TRUTH_SIGNALS_DET if spec.determination is not None else ()
    return sig + TRUTH_SIGNALS_OBC


def error_rotation_vector(q_true, q_est):
    """Body rotation vector ``dtheta`` with ``q_true = dq(dtheta) (x) q_est`` (the MEKF's error) [rad]."""
    dq = quat_mul(q_true, quat_conj(q_est))
    s = bk.where(dq[3] < 0, -1.0, 1.0)
    v = s * bk.vec(dq[0], dq[1], dq[2])
    n = bk.norm(v)
    angle = 2.0 * bk.arctan2(n, bk.fabs(dq[3]))
    scale = bk.where(n < 1e-12, 2.0, angle / bk.fmax(n, 1e-12))
    return scale * v, angle


def truth_function(spec: FlightSoftwareSpec, *, nx_plant: int, n_logs: int, gyro_state: slice | None) -> ca.Function:
    """``adcs_truth(x_plant, env, x_sensors, logs) -> errors`` (columns :func:`truth_signals`)."""
    x = ca.SX.sym("x_plant", nx_plant)
    env = ca.SX.sym("env", ENV_SIZE)
    nxs = sum(lay.sensor.state_size for lay in spec.layouts)
    xs = ca.SX.sym("x_sensors", nxs)
    logs = ca.SX.sym("logs", n_logs)
    offs, i = {}, 0
    for s in spec.log_signals():
        offs[s.name] = slice(i, i + s.size)
        i += s.size
    if i != n_logs:
        raise EstimatorConfigError(f"flight-software log layout has {i} entries, the Function {n_logs}")
    q_true = x[0:4]
    out = []
    if spec.estimator is not None:
        dth, ang = error_rotation_vector(q_true, logs[offs["est.q_BI"]])
        bias_true = xs[gyro_state] if gyro_state is not None else ca.SX.zeros(3)
        out += [ang, dth, logs[offs["est.bias"]] - bias_true]
    if spec.determination is not None:
        out.append(error_rotation_vector(q_true, logs[offs["det.q_BI"]])[1])
    e = unpack_env(env)
    refs = {"r_I": logs[offs["obc.r_I"]], "sun_I": logs[offs["obc.sun_I"]], "B_I": logs[offs["obc.B_I"]]}
    err = reference_errors(refs, r_I=e["r_I"], sun_I=e["sun_I"], B_I=e["B_I"])
    out += [err["position_error"], err["sun_angle_error"], err["B_angle_error"], err["B_magnitude_error"]]
    return ca.Function(
        "adcs_truth", [x, env, xs, logs], [ca.vertcat(*out)], ["x_plant", "env", "x_sensors", "logs"], ["errors"]
    )
