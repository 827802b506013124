"""Validated scenario dataclasses (SI units; converted from the TOML keys in :mod:`.loader`)."""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np


@dataclass(frozen=True)
class SimulationConfig:
    duration_s: float
    step_s: float
    obc_period_s: float
    seed: int
    epoch_utc: dt.datetime
    log_period_s: float
    #: spacing of the environment evaluations, interpolated onto the RK4 stage grid [s]
    environment_step_s: float = 1.0

    @property
    def substeps(self) -> int:
        """Plant steps per on-board computer period."""
        return int(round(self.obc_period_s / self.step_s))

    @property
    def n_ticks(self) -> int:
        """On-board computer periods in the run."""
        return int(np.ceil(self.duration_s / self.obc_period_s - 1e-9))


@dataclass(frozen=True)
class OrbitConfig:
    propagator: str  #: "j2" | "two_body" | "sgp4"
    semi_major_axis_m: float | None = None
    eccentricity: float | None = None
    inclination_rad: float | None = None
    raan_rad: float | None = None
    arg_perigee_rad: float | None = None
    mean_anomaly_rad: float | None = None
    tle_line1: str | None = None
    tle_line2: str | None = None


@dataclass(frozen=True)
class SpacecraftConfig:
    mass_kg: float
    inertia_B: np.ndarray  #: (3, 3) about the centre of mass, body frame [kg m^2]
    parasitic_dipole_B: np.ndarray  #: residual magnetic dipole [A m^2]


@dataclass(frozen=True)
class InitialStateConfig:
    q: np.ndarray  #: scalar-last unit quaternion, of B relative to ``frame``
    frame: str  #: "I" or "O"
    omega_BI_B: np.ndarray  #: [rad/s]


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: what :func:`adcs_opt.sim.setup.build_simulation` turns into a run."""

    name: str
    simulation: SimulationConfig
    orbit: OrbitConfig
    spacecraft: SpacecraftConfig
    initial_state: InitialStateConfig
    sections: dict[str, Any] = field(default_factory=dict)  #: configs of the optional model sections

    @cached_property
    def built(self):
        """The plant components, sensors and flight-software blocks, built once
        (:func:`adcs_opt.scenario.resolve.resolve_scenario`; a ``dataclasses.replace`` copy rebuilds)."""
        from adcs_opt.scenario.resolve import resolve_scenario

        return resolve_scenario(self)
