"""The ``[obc]`` table: on-board computer parameters (seed section 10) and the builder.

Keys: ``igrf_degree`` (1..13, default 10), ``gps_reset_interval_s`` ((0, 1e8], default 60),
``never_reset`` (default false; true disables GPS resets), ``propagator_substeps`` (RK4 steps per
on-board tick, 1..1000, default 1), ``power_W`` (the computer's electrical power, a constant load of
the ``[power]`` analysis, [0, 100] W, default 0.4 W: an estimate for a CubeSat OBC such as the ISIS
iOBC or GomSpace NanoMind class, 0.2-0.5 W; not from the component catalogue).
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass

from adcs_opt.obc import OnboardComputer, OnboardConfig
from adcs_opt.scenario.reader import TableReader


@dataclass(frozen=True)
class ObcConfig:
    """Parsed ``[obc]`` table (SI units)."""

    igrf_degree: int = 10
    gps_reset_interval_s: float = 60.0
    propagator_substeps: int = 1
    power_W: float = 0.4  #: electrical power [W] (estimate, see the module docstring)


def parse_obc(reader: TableReader) -> ObcConfig:
    """Parse ``[obc]``; ``never_reset = true`` sets an infinite reset interval."""
    degree = reader.integer("igrf_degree", 10, ge=1, le=13)
    interval = reader.number("gps_reset_interval_s", 60.0, gt=0.0, le=1e8)
    if reader.boolean("never_reset", False):
        interval = float("inf")
    substeps = reader.integer("propagator_substeps", 1, ge=1, le=1000)
    power = reader.number("power_W", ObcConfig.power_W, ge=0.0, le=100.0)
    reader.finish()
    return ObcConfig(igrf_degree=degree, gps_reset_interval_s=interval, propagator_substeps=substeps, power_W=power)


def build_obc(config: ObcConfig, *, epoch_utc: _dt.datetime, gps_name: str = "gps") -> OnboardComputer:
    """The on-board computer block for a scenario epoch."""
    return OnboardComputer(
        OnboardConfig(
            epoch_utc=epoch_utc,
            igrf_degree=config.igrf_degree,
            gps_reset_interval_s=config.gps_reset_interval_s,
            n_substeps=config.propagator_substeps,
        ),
        gps=gps_name,
    )
