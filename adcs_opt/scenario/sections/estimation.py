"""The ``[estimation]`` table: static determination method, recursive filter and its tuning; builder.

Keys (defaults):
``determination`` = "triad" | "q_method" | "quest" | "foam" ("triad", ORCASat); ``filter`` = "mekf" | "aekf" |
"none" ("mekf"); ``initial_attitude_sigma_deg`` (20); ``initial_bias_sigma_deg_s`` (0.1, MEKF);
``initial_rate_sigma_deg_s`` (0.5, AEKF); ``gyro_noise_scale`` (1.0: the filter assumes the gyro's
configured ARW/RRW times this factor); ``aekf_process_noise_rad_s2`` (1e-5, angular-acceleration
noise density [rad/s^(3/2)]); ``magnetometer_model_sigma_deg`` (0.5: reference-field model error
added to the magnetometer's own noise, for the truncated on-board IGRF).

Ranges accepted at load: ``initial_attitude_sigma_deg`` (0, 180]; ``initial_bias_sigma_deg_s``
(0, 10]; ``initial_rate_sigma_deg_s`` (0, 6000] (100 rad/s, the largest initial rate);
``gyro_noise_scale`` [1e-3, 1e3]; ``aekf_process_noise_rad_s2`` [0, 1];
``magnetometer_model_sigma_deg`` [0, 90].

The builder maps the configured sensors to measurements: fine and coarse sun sensors and the nadir
sensor give vector updates (references ``sun_I`` and ``nadir_I``), the magnetometer a vector update
(reference ``B_I``, its noise in tesla converted with the reference field strength), the star tracker
a quaternion update, the gyro drives the MEKF or gives the AEKF rate updates. The wheel tachometer
is no measurement update: it gives the AEKF's dynamics model the stored wheel momentum
(:func:`adcs_opt.fsw.estimation.wheel_momentum_inputs`); the loader requires it for AEKF + wheels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adcs_opt.estimation.aekf import AEKF
from adcs_opt.estimation.kalman import QuaternionMeasurement, RateMeasurement, VectorMeasurement
from adcs_opt.estimation.mekf import MEKF
from adcs_opt.models.sensors import (
    CoarseSunSensors,
    FineSunSensor,
    Gyro,
    Magnetometer,
    NadirSensor,
    Sensor,
    StarTracker,
)
from adcs_opt.scenario.errors import ScenarioError
from adcs_opt.scenario.reader import TableReader

_DEG = np.pi / 180.0
DETERMINATION_METHODS = ("triad", "q_method", "quest", "foam")
FILTERS = ("mekf", "aekf", "none")
#: Coarse sun sensor direction error assumed by the filters [rad] (plausible for a cosine array).
CSS_SIGMA_RAD = 5.0 * _DEG


@dataclass(frozen=True)
class EstimationConfig:
    """Parsed ``[estimation]`` table (SI units)."""

    determination: str = "triad"
    filter: str = "mekf"
    initial_attitude_sigma_rad: float = 20.0 * _DEG
    initial_bias_sigma_rad_s: float = 0.1 * _DEG
    initial_rate_sigma_rad_s: float = 0.5 * _DEG
    gyro_noise_scale: float = 1.0
    aekf_process_noise: float = 1e-5
    magnetometer_model_sigma_rad: float = 0.5 * _DEG


def parse_estimation(reader: TableReader) -> EstimationConfig:
    """Parse ``[estimation]``."""
    cfg = EstimationConfig(
        determination=reader.string("determination", "triad", choices=DETERMINATION_METHODS),
        filter=reader.string("filter", "mekf", choices=FILTERS),
        initial_attitude_sigma_rad=reader.number("initial_attitude_sigma_deg", 20.0, gt=0, le=180) * _DEG,
        initial_bias_sigma_rad_s=reader.number("initial_bias_sigma_deg_s", 0.1, gt=0, le=10) * _DEG,
        initial_rate_sigma_rad_s=reader.number("initial_rate_sigma_deg_s", 0.5, gt=0, le=6000) * _DEG,
        gyro_noise_scale=reader.number("gyro_noise_scale", 1.0, ge=1e-3, le=1e3),
        aekf_process_noise=reader.number("aekf_process_noise_rad_s2", 1e-5, ge=0, le=1),
        magnetometer_model_sigma_rad=reader.number("magnetometer_model_sigma_deg", 0.5, ge=0, le=90) * _DEG,
    )
    reader.finish()
    return cfg


#: What each sensor type gives the filters: ``(kind, builder(sensor, config) -> measurement)`` with kind
#: ``"vector" | "quaternion" | "rate"``. A new sensor that feeds the filters adds one row here.
MEASUREMENT_BUILDERS = {
    FineSunSensor: ("vector", lambda s, c: VectorMeasurement(s.name, "sun_B", "sun_I", s.sigma_rad)),
    CoarseSunSensors: ("vector", lambda s, c: VectorMeasurement(s.name, "sun_B", "sun_I", CSS_SIGMA_RAD)),
    # sigma_rad is per axis, as for the fine sun sensor (VectorMeasurement: R = sigma^2 I3).
    NadirSensor: ("vector", lambda s, c: VectorMeasurement(s.name, "nadir_B", "nadir_I", s.sigma_rad)),
    Magnetometer: (
        "vector",
        lambda s, c: VectorMeasurement(s.name, "B_B", "B_I", c.magnetometer_model_sigma_rad, sigma_abs=s.sigma_T),
    ),
    StarTracker: (
        "quaternion",
        lambda s, c: QuaternionMeasurement(s.name, tuple(map(tuple, s.rotation_noise_covariance_B()))),
    ),
    Gyro: ("rate", lambda s, c: RateMeasurement(s.name, c.gyro_noise_scale * s.rate_noise_sigma)),
}


def measurements_for(config: EstimationConfig, sensors: tuple[Sensor, ...]):
    """Vector, quaternion and rate measurement descriptions for the configured sensors (by
    :data:`MEASUREMENT_BUILDERS`), and the gyro (the last one) that drives a gyro-driven filter."""
    found: dict[str, list] = {"vector": [], "quaternion": [], "rate": []}
    gyro = None
    for s in sensors:
        entry = MEASUREMENT_BUILDERS.get(type(s))
        if entry is None:
            continue  # a sensor the filters do not fuse (GPS, tachometer, encoder)
        kind, build = entry
        found[kind].append(build(s, config))
        if kind == "rate":
            gyro = s
    return tuple(found["vector"]), tuple(found["quaternion"]), tuple(found["rate"]), gyro


def build_estimator(config: EstimationConfig, sensors: tuple[Sensor, ...], *, J_B) -> MEKF | AEKF | None:
    """The recursive filter for ``config.filter`` (None for ``"none"``)."""
    if config.filter == "none":
        return None
    vectors, quats, rates, gyro = measurements_for(config, sensors)
    if not vectors and not quats:
        raise ScenarioError(
            "estimation.filter",
            config.filter,
            "needs at least one attitude sensor (sun, magnetometer, nadir, star tracker)",
        )
    if config.filter == "mekf":
        if gyro is None:
            raise ScenarioError(
                "estimation.filter", "mekf", "the MEKF needs a [sensors.gyro]; use filter = 'aekf' without one"
            )
        k = config.gyro_noise_scale
        return MEKF(
            gyro=gyro.name, sigma_v=k * gyro.sigma_v, sigma_u=k * gyro.sigma_u, vectors=vectors, quaternions=quats
        )
    return AEKF(
        J_B=tuple(map(tuple, np.asarray(J_B, dtype=float))),
        sigma_w=config.aekf_process_noise,
        vectors=vectors,
        quaternions=quats,
        rates=rates,
    )
