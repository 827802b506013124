"""The ADCS area in the simulation loop (seed Figure 2, sections 8-10): sensors, on-board computer
model and estimator, as the engine's :class:`~adcs_opt.sim.engine.OnboardSoftware`.

At every on-board computer tick ``t = k T`` the engine calls :meth:`AdcsSoftware.step`, which

1. samples the sensors that are due (``t`` a multiple of their ``period_s``; each draws
   ``rng.standard_normal(noise_size)``, in the order of the ``[sensors]`` kinds) through one
   compiled Function of the true plant state and environment; the others hold their last output;
2. runs the flight software (one compiled Function of the sensor outputs only): the on-board
   computer block, the static determination and the recursive filter
   (:mod:`adcs_opt.sim.onboard_fsw`);
3. compares with the truth for the logs (a third Function, outside the flight software);
4. returns the plant input: the commanded part from the flight software (zeros until the control
   laws of the next issue), the noise inputs left at zero for the engine to fill.

Filter initialisation (seed 15.1: "TRIAD ... initialise[s] a AEKF"): when the suite has a sun
sensor and a magnetometer, the filter starts at the first tick at which both are valid (and at
least 5 deg apart), from the static determination, with the ``[estimation]`` initial sigmas as
its covariance (gyro-bias prior zero for the MEKF; for the AEKF, the rate prior is the gyro reading
when a gyro exists, else zero). Until then ``est.initialised = 0`` and the estimate columns are
not meaningful (the error columns are NaN). A suite without that pair (a star tracker, a nadir
sensor with a magnetometer, ...) cannot determine the attitude statically: the filter then starts at
``t = 0`` from the truth perturbed by the initial sigmas (a draw of the run's generator: a rotation
of ``sigma_att * N(0, I3)`` and, for the AEKF, ``omega + sigma_rate * N(0, I3)``).

Without a GPS the on-board propagator starts from the true initial orbit state and is never reset.

With a ``[sensors.wheel_tachometer]`` the tachometer is bound to the plant's wheel cluster and the
AEKF propagates with the stored wheel momentum (:func:`wheel_momentum_source`,
:func:`adcs_opt.sim.onboard_fsw.wheel_momentum_inputs`), logged as ``est.h_wheels_B_x [N m s]``.

Log columns (one scheme, the engine's ``<block>.<signal>_<label> [unit]``):
``est.q_BI_1..4 [-]``, ``est.omega_BI_B_x [rad/s]``, ``est.bias_x [rad/s]``, ``est.sigma3_att_x [deg]``
(3-sigma of the body rotation-vector error), ``est.sigma3_bias_x [deg/s]`` (MEKF) or
``est.sigma3_rate_x [deg/s]`` (AEKF), ``est.initialised [-]``, ``est.innovation.<meas>_<i> [-]``,
``det.q_BI_1..4 [-]``, ``det.valid [-]``, ``obc.r_I_x [m]``, ``obc.sun_I_x [-]``, ``obc.B_I_x [T]``,
``obc.reset [-]``, ``sensor.<name>.<output>_<label> [unit]`` (e.g. ``sensor.mag.B_B_x [T]``,
``sensor.fss.valid [-]``), then the truth comparison ``est.error_angle [rad]``,
``est.dtheta_x [rad]`` (``q_true = dq(dtheta) (x) q_est``), ``est.bias_error_x [rad/s]``,
``det.error_angle [rad]``, ``obc.position_error [m]``, ``obc.sun_angle_error [rad]``,
``obc.B_angle_error [rad]``, ``obc.B_magnitude_error [T]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adcs_opt.estimation.mekf import MEKF
from adcs_opt.models.actuators.wheels import WheelCluster
from adcs_opt.models.attitude import quat_mul, rotation_vector_to_quat
from adcs_opt.models.orbit import orbit_trajectory
from adcs_opt.models.plant import Plant
from adcs_opt.models.sensors import CoarseSunSensors, FineSunSensor, Magnetometer, WheelTachometer
from adcs_opt.scenario.errors import ScenarioError
from adcs_opt.scenario.model import Scenario
from adcs_opt.scenario.sections.estimation import EstimationConfig, build_estimator
from adcs_opt.scenario.sections.obc import ObcConfig, build_obc
from adcs_opt.scenario.sections.sensors import SensorsConfig, build_sensors
from adcs_opt.sim.compile import native_or_vm
from adcs_opt.sim.onboard_fsw import (
    FlightSoftwareSpec,
    WheelMomentumSource,
    fsw_function,
    fsw_initial_state,
    sensor_columns,
    sensor_function,
    sensor_layouts,
    truth_function,
    truth_signals,
)
from adcs_opt.sim.onboard_report import estimation_summary, onboard_frame, plot_estimation


def _columns(signals) -> list[str]:
    cols = []
    for s in signals:
        cols += s.column_names()
    return cols


def _native(fn, compile: bool):
    """Native (ctypes) call of ``fn`` when a compiler is available, else CasADi's VM (same signature)."""
    return native_or_vm(fn, compile)


@dataclass(frozen=True)
class _Schedule:
    """Sampling schedule: sensor ``i`` is due at ticks ``k`` with ``k % ratio[i] == 0``."""

    ratio: np.ndarray  #: (n_sensors,) period / OBC period (integers)
    y_owner: np.ndarray  #: (ny,) sensor index of every output entry
    x_owner: np.ndarray  #: (nxs,) sensor index of every state entry


class AdcsSoftware:
    """Sensors + flight software + truth comparison at each on-board computer tick.

    ``x_obc`` (opaque to the engine) is ``[x_sensors, y_held, x_fsw]``. Build it with
    :func:`build_onboard`.
    """

    def __init__(
        self,
        spec: FlightSoftwareSpec,
        *,
        plant: Plant,
        obc_period_s: float,
        r0_I: np.ndarray,
        v0_I: np.ndarray,
        truth_prior: bool,
        compile: bool = True,
    ):
        self.spec = spec
        self.plant = plant
        self.T = float(obc_period_s)
        self.r0_I, self.v0_I = np.asarray(r0_I, float), np.asarray(v0_I, float)
        self.truth_prior = truth_prior
        layouts = spec.layouts
        self.layouts = layouts
        self.nxs = sum(lay.sensor.state_size for lay in layouts)
        self.ny = sum(lay.sensor.output_size for lay in layouts)
        self.nn = sum(lay.sensor.noise_size for lay in layouts)
        ratio = np.array([int(round(lay.sensor.period_s / self.T)) for lay in layouts], dtype=np.int64)
        y_owner = np.concatenate([np.full(lay.sensor.output_size, i) for i, lay in enumerate(layouts)]).astype(int)
        x_owner = np.concatenate([np.full(lay.sensor.state_size, i) for i, lay in enumerate(layouts)] + [[]]).astype(
            int
        )
        self.schedule = _Schedule(ratio, y_owner, x_owner)

        self.command_index = np.array(
            [
                i
                for s, sl in zip(plant.input_signals, plant.slices("input").values())
                if not s.noise
                for i in range(sl.start, sl.stop)
            ],
            dtype=int,
        )
        self._sensors = _native(
            sensor_function(layouts, nx_plant=plant.nx, np_plant=plant.p0.size, state_slices=plant.slices("state")),
            compile,
        )
        self._fsw = _native(fsw_function(spec), compile)
        log_sig = spec.log_signals()
        n_logs = sum(s.size for s in log_sig)
        gyro_state = None
        if isinstance(spec.estimator, MEKF):
            lay = next(lay for lay in layouts if lay.name == spec.estimator.gyro)
            gyro_state = slice(lay.x.start, lay.x.start + 3)
        self._truth = _native(truth_function(spec, nx_plant=plant.nx, n_logs=n_logs, gyro_state=gyro_state), compile)

        self.fsw_columns = _columns(log_sig)
        self.sensor_columns = sensor_columns(layouts)
        self.truth_columns = _columns(truth_signals(spec))
        self.log_columns = self.fsw_columns + self.sensor_columns + self.truth_columns
        self._nan_rules = self._nan_masks()

    # ------------------------------------------------------------------ engine protocol
    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        """``[x_sensors, y_held, x_fsw]`` at ``t = 0`` (sensor turn-on states, then the filter prior draw)."""
        xs = np.concatenate([lay.sensor.initial_state(rng) for lay in self.layouts] + [np.zeros(0)])
        q_prior = second = None
        if self.truth_prior and self.spec.estimator is not None:
            q_true, w_true = self.plant.x0[0:4], self.plant.x0[4:7]
            dth = self.spec.initial_attitude_sigma_rad * rng.standard_normal(3)
            q_prior = np.asarray(quat_mul(rotation_vector_to_quat(dth), q_true), float)
            if isinstance(self.spec.estimator, MEKF):
                second = np.zeros(3)
            else:
                second = w_true + self.spec.initial_second_sigma * rng.standard_normal(3)
        x_fsw = fsw_initial_state(self.spec, r0_I=self.r0_I, v0_I=self.v0_I, q_prior=q_prior, second_prior=second)
        return np.concatenate([xs, np.zeros(self.ny), x_fsw])

    def step(self, t, x_obc, x_plant, env, rng):
        """One tick: sample the due sensors, run the flight software, compare with the truth."""
        nxs, ny = self.nxs, self.ny
        xs, y_held, x_fsw = x_obc[:nxs], x_obc[nxs : nxs + ny], x_obc[nxs + ny :]
        k = int(round(t / self.T))
        due = (k % self.schedule.ratio) == 0
        noise = np.zeros(self.nn)
        for lay, d in zip(self.layouts, due):
            if d and lay.sensor.noise_size:
                noise[lay.noise] = rng.standard_normal(lay.sensor.noise_size)
        xs_new, y_new = self._sensors(t, x_plant, env, self.plant.p0, xs, noise)
        y = np.where(due[self.schedule.y_owner], y_new, y_held)
        xs_next = np.where(due[self.schedule.x_owner], xs_new, xs) if nxs else xs
        x_fsw_next, u_cmd, logs = self._fsw(t, x_fsw, y)
        errors = self._truth(x_plant, env, xs, logs)
        log = np.concatenate([logs, y, np.atleast_1d(errors)])
        for flag_col, cols in self._nan_rules:
            if log[flag_col] < 0.5:
                log[cols] = np.nan
        u = np.zeros(self.plant.nu)
        u[self.command_index] = u_cmd
        return np.concatenate([xs_next, y, x_fsw_next]), u, log

    def summary(self, frame) -> dict:
        """Headline figures for the run summary (:func:`estimation_summary`), empty without a filter."""
        if "est.error_angle [rad]" not in frame.columns:
            return {}
        s = estimation_summary(frame)
        return {
            "mean_estimation_error_deg": s["mean_error_deg"],
            "p95_estimation_error_deg": s["p95_error_deg"],
            "estimation_summary_from_s": s["from_s"],
        }

    # ------------------------------------------------------------------ helpers
    def _nan_masks(self):
        """(flag column, columns set to NaN when the flag is 0): errors of absent estimates."""
        idx = {c: i for i, c in enumerate(self.log_columns)}
        rules = []
        if "est.initialised [-]" in idx:
            est_err = [idx[c] for c in self.truth_columns if c.startswith("est.")]
            rules.append((idx["est.initialised [-]"], np.array(est_err, dtype=int)))
        if "det.valid [-]" in idx:
            rules.append((idx["det.valid [-]"], np.array([idx["det.error_angle [rad]"]], dtype=int)))
        return rules


def _check_periods(config: SensorsConfig, obc_period_s: float) -> None:
    pairs = list(zip(config.kinds, config.sensors))
    if config.tachometer is not None:
        pairs.append(("wheel_tachometer", config.tachometer))
    for kind, s in pairs:
        r = s.period_s / obc_period_s
        if round(r) < 1 or abs(r - round(r)) > 1e-9 * max(1.0, r):
            raise ScenarioError(
                f"sensors.{kind}.period_s",
                s.period_s,
                f"must be a whole multiple (>= 1) of simulation.obc_period_s = {obc_period_s} s "
                "(sensors are sampled at on-board computer ticks)",
            )


def wheel_momentum_source(plant: Plant, sensors) -> WheelMomentumSource | None:
    """Where the flight software finds the stored wheel momentum: the tachometer's speeds and the
    wheel cluster's ``tau_cmd`` slice in the command vector (None without a tachometer)."""
    tach = next((s for s in sensors if isinstance(s, WheelTachometer)), None)
    if tach is None:
        return None
    name, i = f"{tach.wheels.name}.tau_cmd", 0
    for sig in plant.input_signals:
        if sig.noise:
            continue
        if sig.name == name:
            return WheelMomentumSource(
                tachometer=tach.name,
                G_B=np.asarray(tach.wheels.geometry.G_B, float),
                J_rotor=float(tach.wheels.motor.J_rotor),
                command=slice(i, i + sig.size),
            )
        i += sig.size
    raise ScenarioError("sensors.wheel_tachometer", tach.name, f"the plant has no command input {name!r}")


def build_onboard(scenario: Scenario, plant: Plant, *, compile: bool = True) -> AdcsSoftware | None:
    """The ADCS area of a scenario, or None when it has no ``[sensors]`` table.

    ``[estimation]`` and ``[obc]`` default to their parsers' defaults when absent (MEKF + TRIAD,
    IGRF degree 10, GPS resets every 60 s). Raises :class:`ScenarioError` for a sensor period that
    is not a multiple of the on-board computer period, or a filter the sensors cannot drive.
    """
    sensors_cfg: SensorsConfig | None = scenario.sections.get("sensors")
    if sensors_cfg is None:
        return None
    sim = scenario.simulation
    _check_periods(sensors_cfg, sim.obc_period_s)
    wheels = next((c for c in plant.components if isinstance(c, WheelCluster)), None)
    sensors = build_sensors(sensors_cfg, wheels=wheels)
    est_cfg: EstimationConfig = scenario.sections.get("estimation", EstimationConfig())
    obc_cfg: ObcConfig = scenario.sections.get("obc", ObcConfig())
    estimator = build_estimator(est_cfg, sensors, J_B=scenario.spacecraft.inertia_B)
    gps = sensors_cfg.by_kind("gps")
    obc = build_obc(obc_cfg, epoch_utc=sim.epoch_utc, gps_name=gps.name if gps is not None else "gps")
    has_sun = any(isinstance(s, (FineSunSensor, CoarseSunSensors)) for s in sensors)
    has_mag = any(isinstance(s, Magnetometer) for s in sensors)
    determination = est_cfg.determination if has_sun and has_mag else None
    if estimator is None and determination is None:
        raise ScenarioError(
            "estimation.filter", "none", "without a filter the suite needs a sun sensor and a magnetometer"
        )
    second = est_cfg.initial_bias_sigma_rad_s if isinstance(estimator, MEKF) else est_cfg.initial_rate_sigma_rad_s
    spec = FlightSoftwareSpec(
        layouts=sensor_layouts(sensors),
        obc=obc,
        estimator=estimator,
        determination=determination,
        dt=sim.obc_period_s,
        n_commands=sum(s.size for s in plant.input_signals if not s.noise),
        initial_attitude_sigma_rad=est_cfg.initial_attitude_sigma_rad,
        initial_second_sigma=second,
        momentum=wheel_momentum_source(plant, sensors),
    )
    epoch_state = orbit_trajectory(scenario.orbit, np.array([0.0]), epoch_utc=sim.epoch_utc)
    r0, v0 = epoch_state.r_I[:, 0], epoch_state.v_I[:, 0]
    return AdcsSoftware(
        spec,
        plant=plant,
        obc_period_s=sim.obc_period_s,
        r0_I=r0,
        v0_I=v0,
        truth_prior=determination is None,
        compile=compile,
    )


__all__ = [
    "AdcsSoftware",
    "build_onboard",
    "wheel_momentum_source",
    "estimation_summary",
    "onboard_frame",
    "plot_estimation",
]
