"""Three-axis magnetometer: scale factor, misalignment, bias, white noise, saturation, quantisation.

Measurement model (Markley & Crassidis section 4.1 / Springmann's magnetometer calibration form)::

    B_meas = Q( clip( (I + diag(scale)) A_mis B_B + bias + sigma n , +-range ) )

Defaults model ORCASat's CubeSpace fluxgate magnetometer. No datasheet value could be retrieved
from the public pages searched, so these are plausible values for a CubeSat fluxgate, stated as
such: 50 nT noise (1 sigma per axis), 5 nT LSB, +-100 uT range, no bias or scale error.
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
class Magnetometer(Sensor):
    """Three-axis magnetometer giving ``B_B`` [T] in body components.

    Attributes
    ----------
    sigma_T : white noise 1-sigma per axis [T].
    bias_T : constant bias, body frame [T].
    scale : scale-factor errors per axis [-] (0: perfect).
    misalignment_rad : mounting error rotation vector [rad].
    range_T : saturation level per axis [T].
    lsb_T : quantisation step [T] (0: none).
    """

    name: str = "mag"
    period_s: float = 0.5
    sigma_T: float = 50e-9
    bias_T: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale: tuple[float, float, float] = (0.0, 0.0, 0.0)
    misalignment_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    range_T: float = 100e-6
    lsb_T: float = 5e-9
    failure: FailureConfig = field(default_factory=FailureConfig)
    #: electrical power [W] (estimate: an RM3100-class magneto-inductive sensor with its driver; not from the
    #: catalogue)
    power_W: float = 0.05

    measurement_outputs = (Signal("B_B", 3, "T"),)
    own_noise_size = 3

    def __post_init__(self):
        self._check_common()
        check_positive("Magnetometer.sigma_T", self.sigma_T, allow_zero=True)
        check_vector3("Magnetometer.bias_T", self.bias_T)
        check_vector3("Magnetometer.scale", self.scale)
        check_vector3("Magnetometer.misalignment_rad", self.misalignment_rad)
        check_positive("Magnetometer.range_T", self.range_T)
        check_positive("Magnetometer.lsb_T", self.lsb_T, allow_zero=True)

    def measurement_matrix(self) -> np.ndarray:
        """``(I + diag(scale)) A_mis`` (numpy, evaluated once)."""
        return (np.eye(3) + np.diag(self.scale)) @ misalignment_dcm(self.misalignment_rad)

    def measure(self, ctx: PlantContext, x_own, noise, t) -> SensorSample:
        B = bk.matmul(self.measurement_matrix(), ctx.B_B) + np.asarray(self.bias_T)
        B = B + self.sigma_T * bk.vec(noise[0], noise[1], noise[2])
        B = quantize(bk.clip(B, -self.range_T, self.range_T), self.lsb_T)
        return SensorSample(x_next=None, y={"B_B": B, "valid": 1.0 + 0.0 * B[0]})
