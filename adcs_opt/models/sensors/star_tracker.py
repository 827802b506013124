"""Star tracker as a black box giving ``q_BI`` (seed section 8.2).

The true quaternion is corrupted by additive white noise and brute-force normalised::

    q_meas = normalise(q + 1/2 Xi(q) dtheta_B),   dtheta_B = A_BS [sc n1, sc n2, sa n3]

i.e. a small rotation error with 1-sigma ``sigma_cross_rad`` about the two cross-boresight axes and
``sigma_about_rad`` about the boresight (Markley & Crassidis eq. 6.23 relates the additive quaternion
error to the rotation vector). No solution (``valid = 0``, ``q_BI = 0``) when the sun is within
``sun_exclusion_rad`` of the boresight, when the Earth's limb is within ``earth_exclusion_rad`` of it
(the Earth disc has angular radius ``asin(R_E/|r|)``), or when ``|omega| > max_rate_rad_s``.

Defaults: a plausible CubeSat star tracker (not a retrieved datasheet): 0.01 deg cross-boresight,
0.05 deg about boresight (1 sigma), 45 deg sun and 20 deg Earth-limb exclusion, 1 deg/s maximum
rate, boresight ``-b3`` (zenith in nadir pointing), 1 s period.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.conventions import R_EARTH_M
from adcs_opt.models.attitude import xi_matrix
from adcs_opt.models.context import PlantContext
from adcs_opt.models.plant import Signal
from adcs_opt.models.sensors.base import Sensor, SensorSample, check_positive, check_vector3, sensor_frame_dcm
from adcs_opt.models.sensors.failures import FailureConfig, SensorParameterError


@dataclass(frozen=True)
class StarTracker(Sensor):
    """Quaternion sensor with cross/about-boresight noise, exclusion angles and a slew-rate limit.

    Attributes
    ----------
    boresight_B : boresight unit vector, body frame.
    sigma_cross_rad, sigma_about_rad : 1-sigma rotation noise across / about the boresight [rad].
    sun_exclusion_rad : minimum sun-boresight angle [rad].
    earth_exclusion_rad : minimum angle between boresight and the Earth's limb [rad].
    max_rate_rad_s : maximum body rate magnitude for a solution [rad/s].
    """

    name: str = "star_tracker"
    period_s: float = 1.0
    boresight_B: tuple[float, float, float] = (0.0, 0.0, -1.0)
    sigma_cross_rad: float = np.deg2rad(0.01)
    sigma_about_rad: float = np.deg2rad(0.05)
    sun_exclusion_rad: float = np.deg2rad(45.0)
    earth_exclusion_rad: float = np.deg2rad(20.0)
    max_rate_rad_s: float = np.deg2rad(1.0)
    failure: FailureConfig = field(default_factory=FailureConfig)
    #: electrical power [W] (estimate: a CubeSat star tracker, 0.3-1 W; not from the catalogue)
    power_W: float = 0.5

    measurement_outputs = (Signal("q_BI", 4, "-", ("1", "2", "3", "4")),)
    own_noise_size = 3

    def __post_init__(self):
        self._check_common()
        check_vector3("StarTracker.boresight_B", self.boresight_B, unit=True)
        check_positive("StarTracker.sigma_cross_rad", self.sigma_cross_rad, allow_zero=True)
        check_positive("StarTracker.sigma_about_rad", self.sigma_about_rad, allow_zero=True)
        for f in ("sun_exclusion_rad", "earth_exclusion_rad"):
            v = getattr(self, f)
            if not (0 <= v < np.pi):
                raise SensorParameterError(f"StarTracker.{f} = {v!r}; allowed [0, pi)")
        check_positive("StarTracker.max_rate_rad_s", self.max_rate_rad_s)

    def rotation_noise_covariance_B(self) -> np.ndarray:
        """Covariance of the body-frame rotation error ``dtheta_B`` [rad^2] (3 x 3)."""
        A_SB = sensor_frame_dcm(self.boresight_B)
        R_S = np.diag([self.sigma_cross_rad**2, self.sigma_cross_rad**2, self.sigma_about_rad**2])
        return A_SB.T @ R_S @ A_SB

    def measure(self, ctx: PlantContext, x_own, noise, t) -> SensorSample:
        A_BS = sensor_frame_dcm(self.boresight_B).T
        bore = np.asarray(A_BS[:, 2])
        dth_S = bk.vec(
            self.sigma_cross_rad * noise[0], self.sigma_cross_rad * noise[1], self.sigma_about_rad * noise[2]
        )
        dth_B = bk.matmul(A_BS, dth_S)
        q = ctx.q_BI
        q_meas = q + 0.5 * bk.matmul(xi_matrix(q), dth_B)
        q_meas = q_meas / bk.norm(q_meas)

        r_norm = bk.fmax(bk.norm(ctx.r_B), R_EARTH_M)
        nadir_B = -ctx.r_B / r_norm
        earth_radius_angle = bk.arcsin(R_EARTH_M / r_norm)
        earth_angle = bk.arccos(bk.clip(bk.dot(nadir_B, bore), -1.0, 1.0))
        sun_ok = bk.dot(ctx.sun_B, bore) <= float(np.cos(self.sun_exclusion_rad))
        earth_ok = earth_angle >= earth_radius_angle + self.earth_exclusion_rad
        rate_ok = bk.dot(ctx.omega_BI_B, ctx.omega_BI_B) <= self.max_rate_rad_s**2
        valid = bk.where(sun_ok, 1.0, 0.0) * bk.where(earth_ok, 1.0, 0.0) * bk.where(rate_ok, 1.0, 0.0)
        return SensorSample(x_next=None, y={"q_BI": valid * q_meas, "valid": valid})
