"""Scenario -> :class:`~adcs_opt.sim.engine.Simulation`: plant components, orbit, environment."""

from __future__ import annotations

import numpy as np

from adcs_opt.fsw.chain import FlightSoftware
from adcs_opt.fsw.sensing import measurement_keys, sensor_layouts
from adcs_opt.models.attitude import quat_mul
from adcs_opt.models.context import pack_env
from adcs_opt.models.frames import atmosphere_relative_velocity_I, lvlh_quat_OI
from adcs_opt.models.orbit import orbit_trajectory, propagate_orbit, propagate_sgp4
from adcs_opt.models.plant import PlantComponent, build_plant
from adcs_opt.scenario.model import OrbitConfig, Scenario
from adcs_opt.sim.engine import Simulation


class OrbitSource:
    """Samples the scenario's orbit on successive chunks of the time grid.

    Numerical propagation restarts from the end of the previous chunk, so a long run costs time
    proportional to its length (not to its square); a request that does not continue the previous
    chunk restarts from the epoch state. Increasing time grids are integrated by CVODES on the
    symbolic acceleration model (native, cached per relative grid); others by
    :func:`~adcs_opt.models.orbit.propagate_orbit` (DOP853): both at rtol 1e-11, 0.4 mm apart after 600 s.
    """

    def __init__(self, config: OrbitConfig, *, epoch_utc):
        self.config = config
        self.epoch_utc = epoch_utc
        epoch_state = orbit_trajectory(config, np.array([0.0]), epoch_utc=epoch_utc)
        self.r0, self.v0 = epoch_state.r_I[:, 0].copy(), epoch_state.v_I[:, 0].copy()
        self._restart = (0.0, self.r0, self.v0)
        self._integrators: dict = {}

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        """ECI position [m] and velocity [m/s] at the epoch."""
        return self.r0.copy(), self.v0.copy()

    def __call__(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t_s = np.asarray(t_s, dtype=float)
        if self.config.propagator == "sgp4":
            traj = propagate_sgp4(t_s, self.config.tle_line1, self.config.tle_line2, epoch_utc=self.epoch_utc)
            return traj.r_I, traj.v_I
        t0, r0, v0 = self._restart
        if t_s[0] < t0:
            t0, r0, v0 = 0.0, self.r0, self.v0
        if t_s.size > 1 and np.all(np.diff(t_s) > 0):
            r_I, v_I = self._native(t_s - t0, r0, v0)
        else:
            traj = propagate_orbit(t_s, r0, v0, model=self.config.propagator, t0_s=t0)
            r_I, v_I = traj.r_I, traj.v_I
        if t_s.size > 1 and t_s[-1] > t0:
            self._restart = (float(t_s[-1]), r_I[:, -1].copy(), v_I[:, -1].copy())
        return r_I, v_I

    def _native(self, dt_s: np.ndarray, r0, v0):
        """CVODES (SUNDIALS, through CasADi) on the same acceleration model, rtol 1e-11 as
        :func:`propagate_orbit`; the equations are autonomous, so one integrator serves every chunk
        with the same relative output grid (cached)."""
        import casadi as ca

        from adcs_opt.models.orbit import two_body_acceleration, two_body_j2_acceleration

        key = (dt_s.size, float(dt_s[0]), float(dt_s[-1]))
        F = self._integrators.get(key)
        if F is None:
            y = ca.SX.sym("y", 6)
            accel = two_body_j2_acceleration if self.config.propagator == "j2" else two_body_acceleration
            grid = np.asarray(dt_s, float)
            first = grid[0] <= 0.0
            F = (
                ca.integrator(
                    "orbit",
                    "cvodes",
                    {"x": y, "ode": ca.vertcat(y[3:], accel(y[:3]))},
                    0.0,
                    grid[1:] if first else grid,
                    {"abstol": 1e-6, "reltol": 1e-11, "max_num_steps": 100000},
                ),
                first,
            )
            self._integrators[key] = F
        integ, first = F
        X = np.asarray(integ(x0=np.concatenate([r0, v0]))["xf"])
        if first:
            X = np.hstack([np.concatenate([r0, v0])[:, None], X])
        return X[:3], X[3:]


def kinematic_environment(t_s, r_I, v_I) -> np.ndarray:
    """Environment with the orbit only (no field, sun, atmosphere): torque-free studies."""
    return pack_env(r_I=r_I, v_I=v_I, v_rel_I=atmosphere_relative_velocity_I(r_I, v_I))


def scenario_components(scenario: Scenario) -> list[PlantComponent]:
    """Plant components of every optional section of the scenario (``scenario.built``), in a fixed order."""
    return list(scenario.built.components)


def scenario_environment(scenario: Scenario):
    """``(t_s, r_I, v_I) -> env`` of the scenario: the full environment model when an
    ``[environment]`` table is present (or disturbances need it), else the orbit-only environment."""
    s = scenario.sections
    if "environment" not in s and not any(k in s for k in ("disturbances", "passive", "sensors")):
        return kinematic_environment
    from adcs_opt.models.environment import EnvironmentConfig, evaluate_environment

    config = s.get("environment", EnvironmentConfig())
    epoch = scenario.simulation.epoch_utc

    def environment(t_s, r_I, v_I):
        return evaluate_environment(t_s, r_I, v_I, epoch_utc=epoch, config=config)

    return environment


def initial_q_BI(scenario: Scenario, r0_I: np.ndarray, v0_I: np.ndarray) -> np.ndarray:
    """Initial ``q_BI``: given directly, or composed from ``q_BO`` and the LVLH frame at the epoch."""
    init = scenario.initial_state
    if init.frame == "I":
        return init.q.copy()
    return np.asarray(quat_mul(init.q, lvlh_quat_OI(r0_I, v0_I)), float)


def build_simulation(scenario: Scenario, *, compile: bool = True, engine: str = "compiled") -> Simulation:
    """Assemble the plant, sensors, flight software and run set-up of a validated scenario.

    Everything comes from ``scenario.built`` (built once, at load); ``engine`` is ``"compiled"`` (the
    whole loop native, one call per chunk) or ``"reference"`` (the per-tick path).
    """
    sim_cfg = scenario.simulation
    orbit = OrbitSource(scenario.orbit, epoch_utc=sim_cfg.epoch_utc)
    r0, v0 = orbit.initial_state()
    built = scenario.built
    plant = build_plant(
        built.components,
        J_B=scenario.spacecraft.inertia_B,
        q0_BI=initial_q_BI(scenario, r0, v0),
        omega0_BI_B=scenario.initial_state.omega_BI_B,
    )
    layouts = sensor_layouts(built.sensors)
    fsw = None
    gyro_bias = None
    if built.fsw_blocks:
        fsw = FlightSoftware(
            blocks=built.fsw_blocks,
            measurements=measurement_keys(layouts),
            command_signals=tuple(s for s in plant.input_signals if not s.noise),
            dt=sim_cfg.obc_period_s,
        )
        gyro_bias = _gyro_bias_state(fsw, layouts)
    return Simulation(
        plant=plant,
        step_s=sim_cfg.step_s,
        obc_period_s=sim_cfg.obc_period_s,
        duration_s=sim_cfg.duration_s,
        log_period_s=sim_cfg.log_period_s,
        seed=sim_cfg.seed,
        orbit=orbit,
        environment=scenario_environment(scenario),
        sensors=layouts,
        flight_software=fsw,
        r0_I=r0,
        v0_I=v0,
        gyro_bias_state=gyro_bias,
        compile=compile,
        engine=engine,
        environment_step_s=sim_cfg.environment_step_s,
        metadata={"scenario": scenario.name, "epoch_utc": sim_cfg.epoch_utc.isoformat()},
    )


def with_initial_conditions(
    sim: Simulation, scenario: Scenario, *, true_inertia_B=None, turn_on_states_of: Scenario | None = None
) -> Simulation:
    """``sim`` (built for a scenario of the same structure) with the initial attitude, body rate and
    seed of ``scenario``, and optionally a true inertia ``true_inertia_B`` [kg m^2] for the plant (the
    flight software keeps the inertia it was designed with): no rebuilding, the compiled loop and the
    environment are reused. The flight software, sensors and plant must otherwise be those ``scenario``
    would build; campaigns use it for dispersions of the initial conditions and the inertia. With
    ``turn_on_states_of`` the sensors' turn-on states (a gyro's initial bias) are those of that
    scenario's sensors, which must differ from ``sim``'s in nothing else."""
    import dataclasses

    from adcs_opt.models.plant import inertia_to_vector, plant_initial_state

    r0, v0 = sim.r0_I, sim.v0_I
    x0 = plant_initial_state(
        sim.plant.components, q0_BI=initial_q_BI(scenario, r0, v0), omega0_BI_B=scenario.initial_state.omega_BI_B
    )
    p0 = sim.plant.p0.copy()
    if true_inertia_B is not None:
        p0[0:6] = inertia_to_vector(true_inertia_B)
    plant = dataclasses.replace(sim.plant, x0=x0, p0=p0)
    initial_sensors = sim.initial_sensors
    cfg = None if turn_on_states_of is None else turn_on_states_of.sections.get("sensors")
    if cfg is not None:
        from adcs_opt.scenario.sections.sensors import build_sensors

        by_name = {c.name: c for c in sim.plant.components}
        own = {s.name: s for s in build_sensors(cfg, wheels=by_name.get("wheels"), cmg=by_name.get("cmg"))}
        initial_sensors = tuple(own[lay.sensor.name] for lay in sim.sensors)
    return dataclasses.replace(sim, plant=plant, seed=scenario.simulation.seed, initial_sensors=initial_sensors)


def _gyro_bias_state(fsw: FlightSoftware, layouts) -> slice | None:
    """Slice of the true bias of the gyro that drives the filter (its first sensor state), if any."""
    try:
        est = fsw.block("est").estimator
    except KeyError:
        return None
    names = est.propagation_sensors()
    lay = next((lay for lay in layouts if lay.name in names and lay.sensor.state_size >= 3), None)
    return None if lay is None else slice(lay.x.start, lay.x.start + 3)
