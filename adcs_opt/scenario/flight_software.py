"""The package's flight-software builders: scenario tables -> blocks of the on-board chain.

Registered in :data:`adcs_opt.scenario.resolve.FSW_BUILDERS`, in chain order:

1. :func:`attitude_knowledge` (``[sensors.*]``, ``[estimation]``, ``[obc]``): sample freshness, the
   on-board computer, static determination when the suite has a sun or nadir sensor and a
   magnetometer, the recursive filter;
2. :func:`modes` (``[modes]``): the mode manager;
3. :func:`guidance` (``[guidance]``);
4. :func:`control` (``[control]``): detumbling law, pointing law, momentum dumping;
5. :func:`allocation`: dipoles to the magnetorquers, torques to the wheel cluster or the CMG cluster.
"""

from __future__ import annotations

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.control.magnetic import bdot_gain_avanzini
from adcs_opt.conventions import R_EARTH_M
from adcs_opt.fsw.allocation import CMGSteering, MagnetorquerAllocation, WheelTorqueAllocation
from adcs_opt.fsw.control import MagneticLQR, QuaternionFeedback
from adcs_opt.fsw.determination import StaticDetermination, SunSource, nadir_source
from adcs_opt.fsw.detumble import MagneticDetumble, MomentumDump, WheelSpeedHold
from adcs_opt.fsw.estimation import FilterBlock, WheelMomentumSource
from adcs_opt.fsw.guidance import InertialTarget, NadirTarget
from adcs_opt.fsw.modes import ModeManager
from adcs_opt.fsw.onboard_environment import OnboardEnvironment
from adcs_opt.fsw.sensing import SampleFreshness
from adcs_opt.models.actuators.wheels import distribution_matrix
from adcs_opt.scenario.errors import ScenarioError
from adcs_opt.scenario.resolve import FswBuildContext, register_fsw_builder
from adcs_opt.scenario.sections.estimation import CSS_SIGMA_RAD, EstimationConfig, build_estimator
from adcs_opt.scenario.sections.obc import ObcConfig, build_obc
from adcs_opt.scenario.sections.pointing import ControlConfig, GuidanceConfig, ModesConfig
from adcs_opt.scenario.sections.sensors import TACHOMETER_KIND

_DEG = np.pi / 180.0


def _magnetometer_sigma(estimator, mag):
    """``B_I -> angular 1-sigma`` of the field direction: the filter's model when it fuses ``mag``."""
    if estimator is not None:
        for m in estimator.vectors:
            if m.sensor == mag.name:
                return m.sigma
    return lambda B_I: bk.sqrt((0.5 * _DEG) ** 2 + mag.sigma_T**2 / bk.fmax(bk.dot(B_I, B_I), 1e-300))


@register_fsw_builder
def attitude_knowledge(ctx: FswBuildContext):
    s = ctx.scenario.sections
    est_cfg: EstimationConfig = s.get("estimation", EstimationConfig())
    if not ctx.sensors:
        if "estimation" in s and est_cfg.filter != "none":
            raise ScenarioError(
                "estimation.filter",
                est_cfg.filter,
                "a filter needs sensors: add [sensors.*] tables or set filter = 'none'",
            )
        return []
    act = s.get("actuators")
    if est_cfg.filter == "aekf" and act is not None:
        if act.cmg is not None:
            raise ScenarioError(
                "estimation.filter",
                "aekf",
                "the AEKF's dynamics model needs the momentum stored in the CMGs, which depends on the gimbal "
                "angles and rotor speeds, and no CMG-rotor sensor is modelled (without it the filter would "
                "propagate without the w x h term): use filter = 'mekf'",
            )
        if act.wheels is not None and not ctx.sensors_of_kind(TACHOMETER_KIND):
            raise ScenarioError(
                "estimation.filter",
                "aekf",
                "the AEKF's dynamics model needs the momentum stored in the wheels (the w x h term): add a "
                "[sensors.wheel_tachometer], or use filter = 'mekf'",
            )
    sim = ctx.scenario.simulation
    estimator = build_estimator(est_cfg, ctx.sensors, J_B=ctx.scenario.spacecraft.inertia_B)
    gps = ctx.sensors_of_kind("gps")
    obc = build_obc(s.get("obc", ObcConfig()), epoch_utc=sim.epoch_utc, gps_name=gps[0].name if gps else "gps")
    suns = [SunSource(x.name, x.sigma_rad) for x in ctx.sensors_of_kind("fine_sun")]
    suns += [SunSource(x.name, CSS_SIGMA_RAD) for x in ctx.sensors_of_kind("coarse_sun")]
    # TRIAD takes any two directions: the nadir (Earth sensor) pairs with the field when no sun sensor is valid.
    suns += [nadir_source(x.name, x.sigma_rad) for x in ctx.sensors_of_kind("nadir")]
    mags = ctx.sensors_of_kind("magnetometer")
    det = None
    if suns and mags:
        det = StaticDetermination(
            est_cfg.determination,
            sources=tuple(suns),
            magnetometer=mags[0].name,
            magnetometer_sigma=_magnetometer_sigma(estimator, mags[0]),
        )
    if estimator is None and det is None:
        raise ScenarioError(
            "estimation.filter", "none", "without a filter the suite needs a sun or nadir sensor and a magnetometer"
        )
    tachs = ctx.sensors_of_kind(TACHOMETER_KIND)
    held = tuple(estimator.propagation_sensors()) if estimator is not None else ()
    held += tuple(t.name for t in tachs)
    blocks = [SampleFreshness({x.name: x.period_s for x in ctx.sensors}, held=held), OnboardEnvironment(obc)]
    if det is not None:
        blocks.append(det)
    if estimator is not None:
        momentum = None
        if tachs:
            wheels = tachs[0].wheels
            momentum = WheelMomentumSource(
                tachometer=tachs[0].name,
                G_B=np.asarray(wheels.geometry.G_B, float),
                J_rotor=float(wheels.motor.J_rotor),
                command=f"{wheels.name}.tau_cmd",
            )
        second = {"bias": est_cfg.initial_bias_sigma_rad_s, "rate": est_cfg.initial_rate_sigma_rad_s}
        blocks.append(
            FilterBlock(
                estimator,
                sigma_attitude_rad=est_cfg.initial_attitude_sigma_rad,
                sigma_second=second[estimator.second_prior_kind],
                determination_sensors=tuple(x.sensor for x in suns) + (mags[0].name,) if det is not None else (),
                start_from_truth=det is None,
                momentum=momentum,
            )
        )
    return blocks


@register_fsw_builder
def modes(ctx: FswBuildContext):
    cfg: ModesConfig | None = ctx.section("modes")
    if cfg is None:
        return []
    if not ctx.sensors:
        raise ScenarioError("modes", "[modes]", "the mode manager runs on board: it needs [sensors.*] tables")
    for name in cfg.safe_on_failure:
        if name not in ctx.sensor_kinds:
            raise ScenarioError(
                "modes.safe_on_failure", name, f"not a configured sensor; sensors: {sorted(ctx.sensor_kinds)}"
            )
    gyros = ctx.sensors_of_kind("gyro")
    if not gyros and not ctx.published_by("estimation"):
        raise ScenarioError("modes", "[modes]", "the mode manager needs a rate: fit a [sensors.gyro] or a filter")
    return [
        ModeManager(
            detumble_rate_rad_s=cfg.detumble_rate_rad_s,
            tumble_rate_rad_s=cfg.tumble_rate_rad_s,
            dwell_s=cfg.dwell_s,
            gyro=gyros[0].name if gyros else None,
            watched=cfg.safe_on_failure,
            failure_timeout_s=cfg.failure_timeout_s,
            initial_mode=cfg.initial_mode,
        )
    ]


@register_fsw_builder
def guidance(ctx: FswBuildContext):
    cfg: GuidanceConfig = ctx.section("guidance", GuidanceConfig())
    if cfg.mode == "none":
        return []
    if not ctx.published_by("obc"):
        raise ScenarioError("guidance.mode", cfg.mode, "guidance runs on board: it needs [sensors.*] tables")
    return [InertialTarget(cfg.target_q)] if cfg.mode == "inertial" else [NadirTarget()]


def _orbit_rate_and_inclination(scenario) -> tuple[float, float]:
    r, v = scenario_epoch_state(scenario)
    h = np.cross(r, v)
    return float(np.linalg.norm(h) / np.dot(r, r)), float(np.arccos(np.clip(h[2] / np.linalg.norm(h), -1, 1)))


def scenario_epoch_state(scenario):
    from adcs_opt.models.orbit import orbit_trajectory

    st = orbit_trajectory(scenario.orbit, np.array([0.0]), epoch_utc=scenario.simulation.epoch_utc)
    return st.r_I[:, 0], st.v_I[:, 0]


#: Dipole term of the main field [T] (IGRF-14 |g10| ~ 29.4 uT) for the classic B-dot's default gain.
_B_EQUATOR_T = 29.4e-6


def _detumble_block(ctx: FswBuildContext, cfg: ControlConfig):
    mags = ctx.sensors_of_kind("magnetometer")
    mtq = ctx.components.get("mtq")
    if mtq is None:
        raise ScenarioError("control.detumble_law", cfg.detumble_law, "needs [actuators.magnetorquers]")
    if not mags:
        raise ScenarioError("control.detumble_law", cfg.detumble_law, "needs a [sensors.magnetometer]")
    gyros = ctx.sensors_of_kind("gyro")
    if cfg.detumble_law == "omega_cross_b" and not gyros:
        raise ScenarioError("control.detumble_law", cfg.detumble_law, "the omega x B law needs a [sensors.gyro]")
    gain = cfg.detumble_gain
    if gain is None:
        # Avanzini & Giulietti (2012): k = 2 n (1 + sin xi_m) J_min, with the orbit inclination for xi_m
        # (the geomagnetic inclination differs from it by the dipole tilt, ~10 deg: stated approximation).
        n, inc = _orbit_rate_and_inclination(ctx.scenario)
        J_min = float(np.min(np.linalg.eigvalsh(ctx.scenario.spacecraft.inertia_B)))
        gain = bdot_gain_avanzini(n, inc, J_min)
        if cfg.detumble_law == "bdot":
            # Same damping for the classic law: torque ~ k |B|^2 omega, with the orbit-mean |B| of a dipole
            # (1.38 B_eq (R_E / r)^3 averaged over latitude at this inclination, to ~10 %).
            r, _ = scenario_epoch_state(ctx.scenario)
            B_mean = 1.38 * _B_EQUATOR_T * (R_EARTH_M / np.linalg.norm(r)) ** 3
            gain = gain / B_mean**2
    return MagneticDetumble(
        cfg.detumble_law,
        gain=gain,
        m_max=mtq.params.m_max,
        magnetometer=mags[0].name,
        mag_period_s=mags[0].period_s,
        gyro=gyros[0].name if gyros else None,
        bang_bang_width=cfg.bang_bang_width_T_s,
        torquer_off_s=cfg.torquer_off_s,
    )


@register_fsw_builder
def control(ctx: FswBuildContext):
    cfg: ControlConfig = ctx.section("control", ControlConfig())
    blocks = []
    if cfg.detumble_law != "none":
        blocks.append(_detumble_block(ctx, cfg))
    if cfg.law == "none":
        return blocks
    if not ctx.published_by("guidance"):
        raise ScenarioError("control.law", cfg.law, "a pointing law needs a target: set [guidance] mode")
    if not ctx.published_by("estimation"):
        raise ScenarioError("control.law", cfg.law, "a pointing law needs an attitude filter ([estimation] filter)")
    wheels, mtq = ctx.components.get("wheels"), ctx.components.get("mtq")
    tachs = ctx.sensors_of_kind(TACHOMETER_KIND)
    if cfg.law == "quaternion_feedback":
        blocks.append(
            QuaternionFeedback(
                ctx.scenario.spacecraft.inertia_B,
                natural_frequency_rad_s=cfg.natural_frequency_rad_s,
                damping_ratio=cfg.damping_ratio,
                Kp=cfg.Kp,  # [control] gains_file
                Kd=cfg.Kd,
            )
        )
    else:
        mags = ctx.sensors_of_kind("magnetometer")
        if mtq is None or not mags:
            raise ScenarioError(
                "control.law", cfg.law, "the magnetic LQR needs [actuators.magnetorquers] and a [sensors.magnetometer]"
            )
        if wheels is not None and not tachs:
            raise ScenarioError(
                "control.law", cfg.law, "the magnetic LQR's wheel momentum state needs a [sensors.wheel_tachometer]"
            )
        from adcs_opt.synthesis import magnetic as mag

        if cfg.magnetic_gains is not None:  # [control] gains_file: the design of 'adcs-opt synth magnetic'
            g = cfg.magnetic_gains
            try:
                design = mag.check_design(
                    mag.design_from_gains(**{f: getattr(g, f) for f in g.__dataclass_fields__}),
                    n_coils=mtq.params.axes_B.shape[1],
                    n_wheels=0 if wheels is None else wheels.geometry.G_B.shape[1],
                    period_s=ctx.scenario.simulation.obc_period_s,
                )
            except mag.MagneticDesignError as exc:
                raise ScenarioError("control.gains_file", cfg.gains_file, str(exc)) from None
        else:  # synthesised from the scenario's own plant (as the gimbal LQR is at build time)
            try:
                design = mag.averaged_magnetic_lqr(
                    mag.scenario_design_context(ctx.scenario, ctx.components.values()),
                    max_attitude_error_rad=cfg.max_attitude_error_rad,
                    max_rate_error_rad_s=cfg.max_rate_error_rad_s,
                    max_momentum_error_Nms=cfg.max_momentum_error_Nms,
                    max_dipole_Am2=mtq.params.m_max,
                    max_wheel_torque_Nm=cfg.max_wheel_torque_Nm,
                    wheels="wheels" if wheels is not None else None,
                )
            except mag.MagneticDesignError as exc:
                raise ScenarioError("control.law", cfg.law, str(exc)) from None
        blocks.append(
            MagneticLQR(
                design,
                magnetometer=mags[0].name,
                coil_axes_B=mtq.params.axes_B,
                tachometer=tachs[0].name if tachs else None,
                G_B=None if wheels is None else wheels.geometry.G_B,
                J_rotor=0.0 if wheels is None else wheels.motor.J_rotor,
            )
        )
        if wheels is not None and ctx.published_by("mode"):
            # Outside nominal mode the bias wheel is held at its speed (else friction stops it during
            # the detumble and the nominal law starts with a spin-up from rest).
            blocks.append(
                WheelSpeedHold(
                    tachometer=tachs[0].name,
                    bias_speed_rad_s=np.full(wheels.geometry.G_B.shape[1], wheels.options.initial_speed),
                    gain_per_s=0.2,
                    J_rotor=wheels.motor.J_rotor,
                    tau_max=cfg.max_wheel_torque_Nm,
                )
            )
    if cfg.desaturation_gain_per_s > 0:
        mags = ctx.sensors_of_kind("magnetometer")
        if wheels is None or mtq is None or not tachs or not mags:
            raise ScenarioError(
                "control.desaturation_gain_per_s",
                cfg.desaturation_gain_per_s,
                "desaturation needs [actuators.wheels], [actuators.magnetorquers], a magnetometer and a tachometer",
            )
        G = np.asarray(wheels.geometry.G_B, float)
        h0 = G @ np.asarray(wheels.initial_state(omega0_BI_B=np.zeros(3))[: G.shape[1]], float)
        blocks.append(
            MomentumDump(
                gain=cfg.desaturation_gain_per_s,
                magnetometer=mags[0].name,
                tachometer=tachs[0].name,
                G_B=G,
                J_rotor=wheels.motor.J_rotor,
                h_target_B=h0,
                m_max=mtq.params.m_max,
            )
        )
    return blocks


@register_fsw_builder
def allocation(ctx: FswBuildContext):
    laws = ctx.published_by("control")
    if not laws:
        return []
    cfg: ControlConfig = ctx.section("control", ControlConfig())
    wheels, cmg, mtq = ctx.components.get("wheels"), ctx.components.get("cmg"), ctx.components.get("mtq")
    out = []
    if mtq is not None and (cfg.detumble_law != "none" or cfg.law == "magnetic_lqr" or cfg.desaturation_gain_per_s > 0):
        out.append(MagnetorquerAllocation(mtq.params.axes_B, m_max=mtq.params.m_max, command=f"{mtq.name}.m_cmd"))
    if cfg.law == "magnetic_lqr":
        if wheels is not None:
            out.append(WheelTorqueAllocation(distribution_matrix(wheels.geometry), command=f"{wheels.name}.tau_cmd"))
        return out
    if cfg.law != "quaternion_feedback":
        return out
    if (wheels is None) == (cmg is None):
        raise ScenarioError(
            "control.law",
            cfg.law,
            "the control torque goes to one momentum-device cluster: fit exactly one of [actuators.wheels] "
            "and [actuators.cmg]",
        )
    if wheels is not None:
        return out + [WheelTorqueAllocation(distribution_matrix(wheels.geometry), command=f"{wheels.name}.tau_cmd")]
    encoders = ctx.sensors_of_kind("gimbal_encoder")
    if not encoders:
        raise ScenarioError(
            "sensors.gimbal_encoder", None, "a CMG steering law needs the gimbal angles: add [sensors.gimbal_encoder]"
        )
    c = ctx.scenario.sections["actuators"].cmg
    return out + [
        CMGSteering(
            cmg.geometry,
            law=c.steering,
            params=c.steering_params,
            encoder=encoders[0].name,
            command=f"{cmg.name}.delta_dot_cmd",
        )
    ]
