"""Wheel tachometer: each wheel's speed relative to the body, with white noise and quantisation.

The wheel state of :class:`~adcs_opt.models.actuators.wheels.WheelCluster` is the absolute axial
momentum ``h_w,i = J_w (Omega_i + g_i . omega_BI_B)`` (Markley & Crassidis section 3.3.5); the
tachometer (a Hall-sensor or back-EMF speed measurement in the wheel's driver) reads the relative
speed ``Omega = h_w / J_w - G_B^T omega_BI_B``, computed by the cluster's own
:meth:`~adcs_opt.models.actuators.wheels.WheelCluster.relative_speed` (the formula is written once)::

    Omega_meas_k = quantize(Omega_k + sigma N_k, lsb)          N_k ~ N(0, I_N)

The true wheel momentum comes from the plant state: the sensor Function of the on-board code puts
``PlantContext.extras["plant_state"] = {state signal name: expression}`` (names as in
``Plant.slices("state")``, e.g. ``"wheels.h_w"``) into the context it samples the sensors with.

Defaults (plausible for the speed read-out of a CubeSat wheel driver such as the CubeWheel's, not
taken from a retrieved datasheet): sigma 1 rpm, resolution 0.5 rpm, 10 Hz.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from adcs_opt.models.actuators.wheels import WheelCluster
from adcs_opt.models.context import PlantContext
from adcs_opt.models.plant import Signal
from adcs_opt.models.sensors.base import Sensor, SensorSample, check_positive, quantize
from adcs_opt.models.sensors.failures import FailureConfig, SensorParameterError

_RPM = np.pi / 30.0
#: Key of the true plant state in :attr:`PlantContext.extras` (``{state signal name: expression}``).
PLANT_STATE_KEY = "plant_state"


@dataclass(frozen=True)
class WheelTachometer(Sensor):
    """Relative speeds ``Omega`` [rad/s] of the wheels of one :class:`WheelCluster`.

    Attributes
    ----------
    wheels : the plant's wheel cluster (its geometry, rotor inertia and state name ``<name>.h_w``).
    sigma_rad_s : white noise 1-sigma per wheel and sample [rad/s].
    lsb_rad_s : quantisation step [rad/s] (0: none).
    """

    wheels: WheelCluster
    name: str = "tach"
    period_s: float = 0.1
    sigma_rad_s: float = 1.0 * _RPM
    lsb_rad_s: float = 0.5 * _RPM
    failure: FailureConfig = field(default_factory=FailureConfig)
    #: electrical power [W]; 0: read by the wheel electronics, counted in the motor idle power
    power_W: float = 0.0

    def __post_init__(self):
        if not isinstance(self.wheels, WheelCluster):
            raise SensorParameterError(f"WheelTachometer.wheels = {self.wheels!r}; expected a WheelCluster")
        self._check_common()
        check_positive("WheelTachometer.sigma_rad_s", self.sigma_rad_s, allow_zero=True)
        check_positive("WheelTachometer.lsb_rad_s", self.lsb_rad_s, allow_zero=True)

    @property
    def n_wheels(self) -> int:
        return self.wheels.n

    @property
    def measurement_outputs(self) -> tuple[Signal, ...]:  # type: ignore[override]
        # Wheel indices as labels (``speed_0 .. speed_{N-1}``), also for three wheels: not body axes.
        return (Signal("speed", self.n_wheels, "rad/s", tuple(str(i) for i in range(self.n_wheels))),)

    @property
    def own_noise_size(self) -> int:  # type: ignore[override]
        return self.n_wheels

    @property
    def state_name(self) -> str:
        """Name of the wheel-momentum state in the plant (``Plant.slices("state")`` key)."""
        return f"{self.wheels.name}.h_w"

    def true_speed(self, ctx: PlantContext):
        """Noise-free relative wheel speeds [rad/s] from the plant state in ``ctx.extras``."""
        state = ctx.extras.get(PLANT_STATE_KEY, {})
        if self.state_name not in state:
            raise SensorParameterError(
                f"WheelTachometer {self.name!r} needs PlantContext.extras[{PLANT_STATE_KEY!r}][{self.state_name!r}] "
                f"(the true wheel momentum); the context has {sorted(state)}"
            )
        return self.wheels.relative_speed(state[self.state_name], ctx.omega_BI_B)

    def measure(self, ctx: PlantContext, x_own, noise, t) -> SensorSample:
        n = self.n_wheels
        omega = self.true_speed(ctx) + self.sigma_rad_s * noise[0:n]
        y = quantize(omega, self.lsb_rad_s)
        return SensorSample(x_next=x_own, y={"speed": y, "valid": 1.0 + 0.0 * y[0]})
