"""GPS receiver: ECI position and velocity with white noise at a configured rate.

``r_meas = r_I + sigma_r n_r``, ``v_meas = v_I + sigma_v n_v`` (per axis, ECI). The receiver's own
frame conversions (ECEF/WGS84 solutions) are not modelled: the fix is delivered in the I frame the
on-board propagator uses. Defaults (plausible CubeSat receiver values, not a retrieved datasheet):
10 m and 0.1 m/s 1-sigma per axis, one fix per 1 s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from adcs_opt import backend as bk
from adcs_opt.models.context import PlantContext
from adcs_opt.models.plant import Signal
from adcs_opt.models.sensors.base import Sensor, SensorSample, check_positive
from adcs_opt.models.sensors.failures import FailureConfig


@dataclass(frozen=True)
class GPS(Sensor):
    """Position/velocity fix in ECI.

    Attributes
    ----------
    sigma_r_m : 1-sigma position noise per axis [m].
    sigma_v_m_s : 1-sigma velocity noise per axis [m/s].
    """

    name: str = "gps"
    period_s: float = 1.0
    sigma_r_m: float = 10.0
    sigma_v_m_s: float = 0.1
    failure: FailureConfig = field(default_factory=FailureConfig)
    #: electrical power [W] (estimate: a NovAtel OEM719-class receiver, ~0.9-1.2 W; not from the catalogue)
    power_W: float = 1.0

    measurement_outputs = (Signal("r_I", 3, "m"), Signal("v_I", 3, "m/s"))
    own_noise_size = 6

    def __post_init__(self):
        self._check_common()
        check_positive("GPS.sigma_r_m", self.sigma_r_m, allow_zero=True)
        check_positive("GPS.sigma_v_m_s", self.sigma_v_m_s, allow_zero=True)

    def measure(self, ctx: PlantContext, x_own, noise, t) -> SensorSample:
        r = ctx.env["r_I"] + self.sigma_r_m * bk.vec(noise[0], noise[1], noise[2])
        v = ctx.env["v_I"] + self.sigma_v_m_s * bk.vec(noise[3], noise[4], noise[5])
        return SensorSample(x_next=None, y={"r_I": r, "v_I": v, "valid": 1.0 + 0.0 * r[0]})
