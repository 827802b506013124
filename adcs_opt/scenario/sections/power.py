"""The ``[power]`` table (seed section 11): solar panels, a battery and the bus they share.

```toml
[[power.panels]]                 # one table per panel (optional with a [power.battery])
normal = [1.0, 0.0, 0.0]         # outward normal, body frame
peak_power_W = 7.5               # full sun, normal incidence, 1 AU [W], [0, 1e4]

[power.battery]                  # optional: no battery, the bus is only logged
capacity_Wh = 30.0               # usable capacity at state of charge 1 [W h], (0, 1e4]
initial_soc = 0.9                # state of charge at t = 0, [min_soc, max_soc]
min_soc = 0.2                    # lower limit (depth-of-discharge protection), [0, 1)
max_soc = 1.0                    # upper limit (charge termination), [min_soc + 0.02, 1]
charge_efficiency = 0.95         # fraction of a bus surplus stored, (0, 1]
discharge_efficiency = 0.95      # stored energy delivered to the bus per unit drawn, (0, 1]
```

Ranges accepted at load: ``normal`` a direction (norm 1e-6 .. 1e6, normalised); ``peak_power_W``
[0, 1e4]; ``capacity_Wh`` (0, 1e4] (required); ``min_soc`` [0, 1) (default 0.2); ``max_soc``
[min_soc + 0.02, 1] (default 1); ``initial_soc`` [min_soc, max_soc] (default max_soc);
``charge_efficiency``, ``discharge_efficiency`` (0, 1] (default 0.95). The limits lie at least two
taper bands apart: :class:`~adcs_opt.models.power.Battery` tapers charge and discharge over the last
0.01 of state of charge before each limit.

With a ``[power]`` table the plant also carries the constant loads of the sensors (each
``[sensors.<kind>].power_W``) and of the on-board computer (``[obc].power_W``, or its default when
there is no ``[obc]`` table: every spacecraft runs one); the actuators report their electrical power
from their models.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adcs_opt.models.power import Battery, ConstantLoads, SolarArray
from adcs_opt.scenario.errors import ScenarioError
from adcs_opt.scenario.reader import TableReader
from adcs_opt.scenario.sections.obc import ObcConfig

MAX_CAPACITY_WH = 1e4  #: largest battery capacity accepted [W h]
SOC_BAND = 0.01  #: taper band of the battery before each state-of-charge limit [-]


@dataclass(frozen=True)
class BatteryConfig:
    """Parsed ``[power.battery]``."""

    capacity_Wh: float
    initial_soc: float = 1.0
    min_soc: float = 0.2
    max_soc: float = 1.0
    charge_efficiency: float = 0.95
    discharge_efficiency: float = 0.95


@dataclass(frozen=True)
class PowerConfig:
    normals_B: np.ndarray  #: (N, 3), N >= 0
    peak_power_W: np.ndarray  #: (N,)
    battery: BatteryConfig | None = None


def _battery(r: TableReader) -> BatteryConfig:
    d = BatteryConfig(capacity_Wh=1.0)
    capacity = r.number("capacity_Wh", gt=0.0, le=MAX_CAPACITY_WH)
    lo = r.number("min_soc", d.min_soc, ge=0.0, lt=1.0)
    hi = r.number("max_soc", d.max_soc, ge=lo + 2 * SOC_BAND, le=1.0)
    soc0 = r.number("initial_soc", hi, ge=lo, le=hi)
    eta_c = r.number("charge_efficiency", d.charge_efficiency, gt=0.0, le=1.0)
    eta_d = r.number("discharge_efficiency", d.discharge_efficiency, gt=0.0, le=1.0)
    r.finish()
    return BatteryConfig(capacity, soc0, lo, hi, eta_c, eta_d)


def parse_power(reader: TableReader) -> PowerConfig:
    panels = reader.tables("panels")
    sub = reader.table("battery")
    battery = _battery(sub) if sub is not None else None
    if not panels and battery is None:
        raise ScenarioError(
            reader.key("panels"), [], "give at least one [[power.panels]] (normal, peak_power_W) or a [power.battery]"
        )
    normals, peaks = [], []
    for p in panels:
        normals.append(p.vector("normal", 3, nonzero=True))
        peaks.append(p.number("peak_power_W", ge=0.0, le=1e4))
        p.finish()
    reader.finish()
    return PowerConfig(np.array(normals).reshape(-1, 3), np.array(peaks, dtype=float), battery)


def power_loads(sections: dict) -> dict[str, float]:
    """``{name: power [W]}`` of the constant loads: every configured sensor, then the on-board computer
    (``obc``; its default power when the scenario has no ``[obc]`` table)."""
    loads: dict[str, float] = {}
    sensors = sections.get("sensors")
    if sensors is not None:
        loads.update({s.name: float(s.power_W) for s in sensors.sensors})
        for extra in (sensors.tachometer, sensors.encoder):
            if extra is not None:
                loads[extra.name] = float(extra.power_W)
    loads["obc"] = float(sections.get("obc", ObcConfig()).power_W)
    return loads


def build_power_components(config: PowerConfig, *, loads_W: dict[str, float] | None = None) -> list:
    """The power plant components: the solar array (if panels are given), the constant loads and the battery."""
    out: list = []
    if config.normals_B.shape[0]:
        out.append(SolarArray(config.normals_B, config.peak_power_W))
    if loads_W:
        out.append(ConstantLoads(loads_W))
    b = config.battery
    if b is not None:
        out.append(
            Battery(
                capacity_Wh=b.capacity_Wh,
                initial_soc=b.initial_soc,
                min_soc=b.min_soc,
                max_soc=b.max_soc,
                charge_efficiency=b.charge_efficiency,
                discharge_efficiency=b.discharge_efficiency,
                band=SOC_BAND,
            )
        )
    return out
