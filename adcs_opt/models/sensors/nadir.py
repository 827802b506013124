"""Earth (nadir) sensor after seed eq. 27-29, modelled on the CubeSpace CubeSense nadir sensor.

The sensor measures the roll and pitch of its frame ``S`` (third axis = boresight) relative to the
nadir direction, offset by the horizon angles of eq. 28 and corrupted by white noise (eq. 27)::

    [phi_e, theta_e] = [phi, theta] + [beta_x0, beta_y0] + w_e,   w_e ~ N(0, sigma^2 I2)
    beta_x0 = beta_y0 = pi/2 - asin(R_E / (R_E + a))                        (eq. 28)

with ``phi = atan2(n_S,y, n_S,z)``, ``theta = -asin(n_S,x)`` the 3-2-1 roll and pitch that make the
third column of ``A_SO`` equal to the nadir unit vector ``n_S`` (eq. 29, whose OCR'd second
component ``sin(theta) sin(phi)`` is garbled; the 3-2-1 DCM of eq. 3 gives ``sin(phi) cos(theta)``,
used here). Like CubeSense, the sensor also returns the nadir vector: the known horizon offsets
(from the altitude ``a = |r| - R_E``) are removed and ``n_B = A_BS [-sin th, sin ph cos th, cos ph cos th]``.

A reading exists when the nadir lies within the half-cone ``fov_rad / 2`` about the boresight.
Defaults (plausible, not from a retrieved datasheet): sigma 0.2 deg / 3, field of view 130 deg,
boresight ``+b3`` (the seed's alternative architecture of section 17.1), 1 s period.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.conventions import R_EARTH_M
from adcs_opt.models.context import PlantContext
from adcs_opt.models.plant import Signal
from adcs_opt.models.sensors.base import Sensor, SensorSample, check_positive, check_vector3, sensor_frame_dcm
from adcs_opt.models.sensors.failures import FailureConfig, SensorParameterError


def horizon_offset(r_norm_m):
    """Horizon roll/pitch offset ``pi/2 - asin(R_E / |r|)`` of seed eq. 28 [rad] (``|r| = R_E + a``)."""
    return np.pi / 2 - bk.arcsin(R_EARTH_M / bk.fmax(r_norm_m, R_EARTH_M))


def nadir_from_roll_pitch(phi, theta):
    """Unit nadir vector in the sensor frame from roll and pitch (seed eq. 29, 3-2-1 form)."""
    return bk.vec(-bk.sin(theta), bk.sin(phi) * bk.cos(theta), bk.cos(phi) * bk.cos(theta))


@dataclass(frozen=True)
class NadirSensor(Sensor):
    """Earth sensor: roll/pitch with horizon offsets (eq. 27) and the nadir vector in body (eq. 29).

    Attributes
    ----------
    boresight_B : sensor boresight, body frame (unit).
    fov_rad : full cone angle within which the nadir must lie [rad].
    sigma_rad : 1-sigma noise on roll and on pitch [rad].
    """

    name: str = "nadir"
    period_s: float = 1.0
    boresight_B: tuple[float, float, float] = (0.0, 0.0, 1.0)
    fov_rad: float = np.deg2rad(130.0)
    sigma_rad: float = np.deg2rad(0.2) / 3.0
    failure: FailureConfig = field(default_factory=FailureConfig)
    #: electrical power [W] (estimate: a CubeSense-class Earth/horizon sensor; not from the catalogue)
    power_W: float = 0.15

    measurement_outputs = (Signal("nadir_B", 3, "-"), Signal("roll_pitch", 2, "rad", ("roll", "pitch")))
    own_noise_size = 2

    def __post_init__(self):
        self._check_common()
        check_vector3("NadirSensor.boresight_B", self.boresight_B, unit=True)
        if not (0 < self.fov_rad < np.pi):
            raise SensorParameterError(
                f"NadirSensor.fov_rad = {self.fov_rad!r}; allowed (0, pi) (roll/pitch are defined in one hemisphere)"
            )
        check_positive("NadirSensor.sigma_rad", self.sigma_rad, allow_zero=True)

    def measure(self, ctx: PlantContext, x_own, noise, t) -> SensorSample:
        A_SB = sensor_frame_dcm(self.boresight_B)
        r_norm = bk.norm(ctx.r_B)
        n_B = -ctx.r_B / bk.fmax(r_norm, R_EARTH_M)
        n_S = bk.matmul(A_SB, n_B)
        phi = bk.arctan2(n_S[1], n_S[2])
        theta = -bk.arcsin(bk.clip(n_S[0], -1.0, 1.0))
        beta = horizon_offset(r_norm)
        phi_e = phi + beta + self.sigma_rad * noise[0]
        theta_e = theta + beta + self.sigma_rad * noise[1]
        n_meas_B = bk.matmul(A_SB.T, nadir_from_roll_pitch(phi_e - beta, theta_e - beta))
        valid = bk.where(n_S[2] >= float(np.cos(self.fov_rad / 2)), 1.0, 0.0)
        return SensorSample(
            x_next=None,
            y={"nadir_B": valid * n_meas_B, "roll_pitch": valid * bk.vec(phi_e, theta_e), "valid": valid},
        )
