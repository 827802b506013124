"""The ``[power]`` table (seed section 11): solar panels for the power-availability analysis.

```toml
[[power.panels]]
normal = [1.0, 0.0, 0.0]     # outward normal, body frame
peak_power_W = 7.5           # full sun, normal incidence, 1 AU
```

Ranges accepted at load: ``normal`` a direction (norm 1e-6 .. 1e6, normalised); ``peak_power_W``
[0, 1e4].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adcs_opt.models.power import SolarArray
from adcs_opt.scenario.errors import ScenarioError
from adcs_opt.scenario.reader import TableReader


@dataclass(frozen=True)
class PowerConfig:
    normals_B: np.ndarray  #: (N, 3)
    peak_power_W: np.ndarray  #: (N,)


def parse_power(reader: TableReader) -> PowerConfig:
    panels = reader.tables("panels")
    if not panels:
        raise ScenarioError(reader.key("panels"), [], "give at least one [[power.panels]] with normal and peak_power_W")
    normals, peaks = [], []
    for p in panels:
        normals.append(p.vector("normal", 3, nonzero=True))
        peaks.append(p.number("peak_power_W", ge=0.0, le=1e4))
        p.finish()
    reader.finish()
    return PowerConfig(np.array(normals), np.array(peaks))


def build_power_components(config: PowerConfig) -> list:
    return [SolarArray(config.normals_B, config.peak_power_W)]
