"""Gimbal encoder: the gimbal angles of an SGCMG cluster, with white noise and quantisation.

A CMG steering law needs the gimbal angles ``delta`` (its Jacobian depends on them); a gimbal
carries an angle encoder. The true angles come from the plant state
``PlantContext.extras["plant_state"]["<cmg>.delta"]`` (as for the wheel tachometer)::

    delta_meas_k = quantize(delta_k + sigma N_k, lsb)          N_k ~ N(0, I_N)

Defaults (plausible for a 16-bit absolute encoder, 360 deg / 2^16 = 0.0055 deg, not from a
retrieved datasheet): sigma 0.005 deg, LSB 0.0055 deg, 10 Hz.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from adcs_opt.models.context import PlantContext
from adcs_opt.models.plant import Signal
from adcs_opt.models.sensors.base import Sensor, SensorSample, check_positive, quantize
from adcs_opt.models.sensors.failures import FailureConfig, SensorParameterError
from adcs_opt.models.sensors.tachometer import PLANT_STATE_KEY

_DEG = np.pi / 180.0


@dataclass(frozen=True)
class GimbalEncoder(Sensor):
    """Gimbal angles ``delta`` [rad] of the ``n_gimbals`` gimbals of the plant state ``state_name``.

    Attributes
    ----------
    n_gimbals : number of gimbals of the cluster.
    state_name : plant state of the true angles (``"<cmg>.delta"``).
    sigma_rad, lsb_rad : white noise 1-sigma and quantisation step per gimbal [rad].
    """

    n_gimbals: int = 4
    state_name: str = "cmg.delta"
    name: str = "enc"
    period_s: float = 0.1
    sigma_rad: float = 0.005 * _DEG
    lsb_rad: float = 360.0 / 2**16 * _DEG
    failure: FailureConfig = field(default_factory=FailureConfig)
    #: electrical power [W]; 0: read by the CMG electronics, counted in the gimbal motor idle power
    power_W: float = 0.0

    def __post_init__(self):
        if not (isinstance(self.n_gimbals, int) and self.n_gimbals >= 1):
            raise SensorParameterError(f"GimbalEncoder.n_gimbals = {self.n_gimbals!r}; expected an integer >= 1")
        self._check_common()
        check_positive("GimbalEncoder.sigma_rad", self.sigma_rad, allow_zero=True)
        check_positive("GimbalEncoder.lsb_rad", self.lsb_rad, allow_zero=True)

    @property
    def measurement_outputs(self) -> tuple[Signal, ...]:  # type: ignore[override]
        return (Signal("delta", self.n_gimbals, "rad", tuple(str(i) for i in range(self.n_gimbals))),)

    @property
    def own_noise_size(self) -> int:  # type: ignore[override]
        return self.n_gimbals

    def measure(self, ctx: PlantContext, x_own, noise, t) -> SensorSample:
        state = ctx.extras.get(PLANT_STATE_KEY, {})
        if self.state_name not in state:
            raise SensorParameterError(
                f"GimbalEncoder {self.name!r} needs PlantContext.extras[{PLANT_STATE_KEY!r}][{self.state_name!r}]; "
                f"the context has {sorted(state)}"
            )
        n = self.n_gimbals
        y = quantize(state[self.state_name] + self.sigma_rad * noise[0:n], self.lsb_rad)
        return SensorSample(x_next=x_own, y={"delta": y, "valid": 1.0 + 0.0 * y[0]})
