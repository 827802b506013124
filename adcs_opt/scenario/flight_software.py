"""The package's flight-software builders: scenario tables -> blocks of the on-board chain.

Registered in :data:`adcs_opt.scenario.resolve.FSW_BUILDERS`, in chain order:

1. :func:`attitude_knowledge` (``[sensors.*]``, ``[estimation]``, ``[obc]``): sample freshness, the
   on-board computer, static determination when the suite has a sun sensor and a magnetometer, the
   recursive filter;
2. :func:`guidance` (``[guidance]``);
3. :func:`control` (``[control]``);
4. :func:`allocation`: the control torque to the wheel cluster or the CMG cluster.
"""

from __future__ import annotations

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.fsw.allocation import CMGSteering, WheelTorqueAllocation
from adcs_opt.fsw.control import QuaternionFeedback
from adcs_opt.fsw.determination import StaticDetermination, SunSource
from adcs_opt.fsw.estimation import FilterBlock, WheelMomentumSource
from adcs_opt.fsw.guidance import InertialTarget, NadirTarget
from adcs_opt.fsw.onboard_environment import OnboardEnvironment
from adcs_opt.fsw.sensing import SampleFreshness
from adcs_opt.models.actuators.wheels import distribution_matrix
from adcs_opt.scenario.errors import ScenarioError
from adcs_opt.scenario.resolve import FswBuildContext, register_fsw_builder
from adcs_opt.scenario.sections.estimation import CSS_SIGMA_RAD, EstimationConfig, build_estimator
from adcs_opt.scenario.sections.obc import ObcConfig, build_obc
from adcs_opt.scenario.sections.pointing import ControlConfig, GuidanceConfig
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
    mags = ctx.sensors_of_kind("magnetometer")
    det = None
    if suns and mags:
        det = StaticDetermination(
            est_cfg.determination,
            sun_sources=tuple(suns),
            magnetometer=mags[0].name,
            magnetometer_sigma=_magnetometer_sigma(estimator, mags[0]),
        )
    if estimator is None and det is None:
        raise ScenarioError(
            "estimation.filter", "none", "without a filter the suite needs a sun sensor and a magnetometer"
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
def guidance(ctx: FswBuildContext):
    cfg: GuidanceConfig = ctx.section("guidance", GuidanceConfig())
    if cfg.mode == "none":
        return []
    if not ctx.published_by("obc"):
        raise ScenarioError("guidance.mode", cfg.mode, "guidance runs on board: it needs [sensors.*] tables")
    return [InertialTarget(cfg.target_q)] if cfg.mode == "inertial" else [NadirTarget()]


@register_fsw_builder
def control(ctx: FswBuildContext):
    cfg: ControlConfig = ctx.section("control", ControlConfig())
    if cfg.law == "none":
        return []
    if not ctx.published_by("guidance"):
        raise ScenarioError("control.law", cfg.law, "a pointing law needs a target: set [guidance] mode")
    if not ctx.published_by("estimation"):
        raise ScenarioError("control.law", cfg.law, "a pointing law needs an attitude filter ([estimation] filter)")
    return [
        QuaternionFeedback(
            ctx.scenario.spacecraft.inertia_B,
            natural_frequency_rad_s=cfg.natural_frequency_rad_s,
            damping_ratio=cfg.damping_ratio,
            Kp=getattr(cfg, "Kp", None),  # [control] gains_file
            Kd=getattr(cfg, "Kd", None),
        )
    ]


@register_fsw_builder
def allocation(ctx: FswBuildContext):
    laws = ctx.published_by("control")
    if not laws:
        return []
    wheels, cmg = ctx.components.get("wheels"), ctx.components.get("cmg")
    law = ctx.section("control").law
    if (wheels is None) == (cmg is None):
        raise ScenarioError(
            "control.law",
            law,
            "the control torque goes to one momentum-device cluster: fit exactly one of [actuators.wheels] "
            "and [actuators.cmg]",
        )
    if wheels is not None:
        return [WheelTorqueAllocation(distribution_matrix(wheels.geometry), command=f"{wheels.name}.tau_cmd")]
    encoders = ctx.sensors_of_kind("gimbal_encoder")
    if not encoders:
        raise ScenarioError(
            "sensors.gimbal_encoder", None, "a CMG steering law needs the gimbal angles: add [sensors.gimbal_encoder]"
        )
    cfg = ctx.scenario.sections["actuators"].cmg
    return [
        CMGSteering(
            cmg.geometry,
            law=cfg.steering,
            params=cfg.steering_params,
            encoder=encoders[0].name,
            command=f"{cmg.name}.delta_dot_cmd",
        )
    ]
