"""The sensors as one CasADi Function of the true plant state (the simulator side of the ADCS area).

``adcs_sensors(t, x_plant, env, p, x_sensors, noise) -> (x_sensors_next, y)``: every configured sensor
sampled at once (``PlantContext.build`` with the plant's inertia from ``p``, and the whole plant state
by signal name in ``ctx.extras["plant_state"]``, e.g. ``"wheels.h_w"`` for the wheel tachometer); the
loop keeps the outputs of the sensors that are not due (:class:`SamplingSchedule`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from adcs_opt.fsw.sensing import SensorLayout
from adcs_opt.models.context import ENV_SIZE, PlantContext
from adcs_opt.models.plant import inertia_from_vector
from adcs_opt.models.sensors.tachometer import PLANT_STATE_KEY


def sensor_function(
    layouts: tuple[SensorLayout, ...], *, nx_plant: int, np_plant: int, state_slices: dict[str, slice] | None = None
) -> ca.Function:
    """``adcs_sensors(t, x_plant, env, p, x_sensors, noise) -> (x_sensors_next, y)``."""
    t = ca.SX.sym("t")
    x = ca.SX.sym("x_plant", nx_plant)
    env = ca.SX.sym("env", ENV_SIZE)
    p = ca.SX.sym("p", np_plant)
    nxs = sum(lay.sensor.state_size for lay in layouts)
    nn = sum(lay.sensor.noise_size for lay in layouts)
    xs = ca.SX.sym("x_sensors", nxs)
    noise = ca.SX.sym("noise", nn)
    ctx = PlantContext.build(t=t, q_BI=x[0:4], omega_BI_B=x[4:7], env_vector=env, J_B=inertia_from_vector(p[0:6]))
    ctx.extras[PLANT_STATE_KEY] = {name: x[sl] for name, sl in (state_slices or {}).items()}
    ys, xn = [], []
    for lay in layouts:
        smp = lay.sensor.sample(ctx, xs[lay.x], noise[lay.noise], t)
        ys.append(lay.sensor.output_vector(smp.y))
        if lay.sensor.state_size:
            xn.append(smp.x_next)
    x_next = ca.vertcat(*xn) if xn else ca.SX(0, 1)
    y = ca.vertcat(*ys) if ys else ca.SX(0, 1)
    return ca.Function(
        "adcs_sensors",
        [t, x, env, p, xs, noise],
        [x_next, y],
        ["t", "x_plant", "env", "p", "x_sensors", "noise"],
        ["x_sensors_next", "y"],
    )


def single_sensor_function(layout: SensorLayout, *, nx_plant: int, np_plant: int, state_slices=None) -> ca.Function:
    """``sensor_<name>(t, x_plant, env, p, x_sensor, noise) -> [x_sensor_next; y]`` of one sensor (the
    compiled loop samples each sensor only on the ticks it is due)."""
    f = sensor_function((_relayout(layout),), nx_plant=nx_plant, np_plant=np_plant, state_slices=state_slices)
    t, x, env, p = ca.SX.sym("t"), ca.SX.sym("x", nx_plant), ca.SX.sym("env", ENV_SIZE), ca.SX.sym("p", np_plant)
    xs = ca.SX.sym("xs", layout.sensor.state_size)
    nz = ca.SX.sym("noise", layout.sensor.noise_size)
    xn, y = f(t, x, env, p, xs, nz)
    return ca.Function(f"sensor_{layout.name}", [t, x, env, p, xs, nz], [ca.vertcat(xn, y)], {"cse": True})


def _relayout(layout: SensorLayout) -> SensorLayout:
    """The layout of one sensor on its own (its slices start at 0)."""
    s = layout.sensor
    y0 = layout.y.start
    keys = tuple((k, slice(sl.start - y0, sl.stop - y0)) for k, sl in layout.keys)
    return SensorLayout(s, slice(0, s.output_size), slice(0, s.state_size), slice(0, s.noise_size), keys)


def sensor_columns(layouts) -> list[str]:
    """``sensor.<name>.<output>[_<label>] [unit]`` for every entry of ``y``."""
    cols = []
    for lay in layouts:
        for sig in lay.sensor.outputs:
            cols += [f"sensor.{lay.name}.{c}" for c in sig.column_names()]
    return cols


@dataclass(frozen=True)
class SamplingSchedule:
    """Sensor ``i`` is due at ticks ``k`` with ``k % ratio[i] == 0`` (``ratio = period / T``)."""

    ratio: np.ndarray  #: (n_sensors,) integers
    y_owner: np.ndarray  #: (ny,) sensor index of every output entry
    x_owner: np.ndarray  #: (nxs,) sensor index of every state entry

    @classmethod
    def of(cls, layouts, obc_period_s: float) -> SamplingSchedule:
        ratio = np.array([int(round(lay.sensor.period_s / obc_period_s)) for lay in layouts], dtype=np.int64)
        y_owner = np.concatenate([np.full(lay.sensor.output_size, i) for i, lay in enumerate(layouts)] + [[]])
        x_owner = np.concatenate([np.full(lay.sensor.state_size, i) for i, lay in enumerate(layouts)] + [[]])
        return cls(ratio, y_owner.astype(int), x_owner.astype(int))

    def due(self, k: int) -> np.ndarray:
        return (k % self.ratio) == 0
