"""MEMS rate gyro: angle random walk, rate random walk bias (Farrenkopf model), saturation.

Discrete model over the sample period ``dt`` (Farrenkopf 1978; Markley & Crassidis eq. 4.31,
Crassidis 2006 "Sigma-point Kalman filtering for integrated GPS and inertial navigation")::

    omega_meas_k = omega_k + 1/2 (beta_{k+1} + beta_k) + sqrt(sigma_v^2/dt + sigma_u^2 dt/12) N_v
    beta_{k+1}   = beta_k + sigma_u sqrt(dt) N_u

``sigma_v`` is the angle random walk [rad/s^(1/2)], ``sigma_u`` the rate random walk [rad/s^(3/2)].
The bias ``beta`` is the sensor's discrete state, initialised from ``N(0, initial_bias_sigma^2)``
per axis (turn-on bias). Scale factor and misalignment act on the true rate; the output is clipped
to ``+-range_rad_s`` and quantised.

Defaults (plausible MEMS values of the ADXRS-class rate sensors used in CubeSat ADCS units such as
ORCASat's CubeSpace MEMS rate sensor, not taken from a retrieved datasheet): ARW 0.3 deg/sqrt(h)
(sigma_v = 8.7e-5 rad/s^0.5), RRW sigma_u = 3e-6 rad/s^1.5, turn-on bias 0.1 deg/s, range 300 deg/s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.models.context import PlantContext
from adcs_opt.models.plant import Signal
from adcs_opt.models.sensors.base import Sensor, SensorSample, check_positive, check_vector3, misalignment_dcm, quantize
from adcs_opt.models.sensors.failures import FailureConfig


@dataclass(frozen=True)
class Gyro(Sensor):
    """Three-axis rate gyro measuring ``omega_BI_B`` [rad/s] with a random-walk bias state.

    Attributes
    ----------
    sigma_v : angle random walk [rad/s^(1/2)].
    sigma_u : rate random walk [rad/s^(3/2)].
    initial_bias_sigma : 1-sigma of the initial bias per axis [rad/s].
    initial_bias : a given turn-on bias per axis [rad/s] (a Monte Carlo draw); None: drawn from
        ``N(0, initial_bias_sigma^2)`` with the run's generator.
    scale, misalignment_rad : scale-factor errors [-] and mounting rotation vector [rad].
    range_rad_s : saturation level per axis [rad/s].
    lsb_rad_s : quantisation step [rad/s] (0: none).
    """

    name: str = "gyro"
    period_s: float = 0.1
    sigma_v: float = np.deg2rad(0.3) / 60.0
    sigma_u: float = 3e-6
    initial_bias_sigma: float = np.deg2rad(0.1)
    initial_bias: tuple[float, float, float] | None = None
    scale: tuple[float, float, float] = (0.0, 0.0, 0.0)
    misalignment_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    range_rad_s: float = np.deg2rad(300.0)
    lsb_rad_s: float = 0.0
    failure: FailureConfig = field(default_factory=FailureConfig)
    #: electrical power [W] (estimate: three ADXRS453-class rate sensors, ~30 mW each; not from the catalogue)
    power_W: float = 0.1

    measurement_outputs = (Signal("omega_B", 3, "rad/s"),)
    own_states = (Signal("bias", 3, "rad/s"),)
    own_noise_size = 6

    def __post_init__(self):
        self._check_common()
        check_positive("Gyro.sigma_v", self.sigma_v, allow_zero=True)
        check_positive("Gyro.sigma_u", self.sigma_u, allow_zero=True)
        check_positive("Gyro.initial_bias_sigma", self.initial_bias_sigma, allow_zero=True)
        if self.initial_bias is not None:
            check_vector3("Gyro.initial_bias", self.initial_bias)
        check_vector3("Gyro.scale", self.scale)
        check_vector3("Gyro.misalignment_rad", self.misalignment_rad)
        check_positive("Gyro.range_rad_s", self.range_rad_s)
        check_positive("Gyro.lsb_rad_s", self.lsb_rad_s, allow_zero=True)

    @property
    def rate_noise_sigma(self) -> float:
        """Per-sample white rate noise ``sqrt(sigma_v^2/dt + sigma_u^2 dt/12)`` [rad/s]."""
        dt = self.period_s
        return float(np.sqrt(self.sigma_v**2 / dt + self.sigma_u**2 * dt / 12.0))

    def own_initial_state(self, rng: np.random.Generator) -> np.ndarray:
        draw = self.initial_bias_sigma * rng.standard_normal(3)  # drawn either way: the noise stream is unchanged
        return draw if self.initial_bias is None else np.array(self.initial_bias, dtype=float)

    def measure(self, ctx: PlantContext, x_own, noise, t) -> SensorSample:
        dt = self.period_s
        beta = x_own
        n_v = bk.vec(noise[0], noise[1], noise[2])
        n_u = bk.vec(noise[3], noise[4], noise[5])
        beta_next = beta + self.sigma_u * np.sqrt(dt) * n_u
        M = (np.eye(3) + np.diag(self.scale)) @ misalignment_dcm(self.misalignment_rad)
        w = bk.matmul(M, ctx.omega_BI_B) + 0.5 * (beta_next + beta) + self.rate_noise_sigma * n_v
        w = quantize(bk.clip(w, -self.range_rad_s, self.range_rad_s), self.lsb_rad_s)
        return SensorSample(x_next=beta_next, y={"omega_B": w, "valid": 1.0 + 0.0 * w[0]})
