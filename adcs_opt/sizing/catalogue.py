"""Component catalogue: rows of ``adcs_opt/data/components.csv`` as frozen dataclasses.

Actuators (wheels, magnetorquers) and sensors (sun, nadir, magnetometer, gyro) share one table.
Empty cells (values not found in a public datasheet) load as None; :func:`wheel_motor` refuses a
part whose momentum, torque or speed is missing, naming the field. The ``estimated`` column names
the fields of a row that are estimates rather than datasheet values (the method is in ``source``);
a sensor's noise figure ``sigma`` is in the unit of the scenario key ``sigma_key`` that it fills
(``sigma_deg``, ``sigma_nT``, ``arw_deg_sqrt_h``, ...).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import pandas as pd

from adcs_opt.errors import AdcsOptError
from adcs_opt.models.actuators.motor import DCMotorParams, motor_from_datasheet

CATALOGUE_PATH = Path(__file__).resolve().parents[1] / "data" / "components.csv"


class CatalogueError(AdcsOptError):
    """A part is unknown or lacks a value needed by a model."""


@dataclass(frozen=True)
class ActuatorPart:
    """One catalogue row (SI units; None where the datasheet value was not found)."""

    part: str
    kind: str
    mass_kg: float | None
    h_max_Nms: float | None
    tau_max_Nm: float | None
    max_speed_rad_s: float | None
    peak_power_W: float | None
    idle_power_W: float | None
    dimensions_m: tuple[float | None, float | None, float | None]
    m_max_Am2: float | None
    source: str
    #: electrical power of a sensor [W] (actuators: ``idle_power_W`` / ``peak_power_W``)
    power_W: float | None = None
    #: a sensor's noise figure, in the unit of the scenario key ``sigma_key``
    sigma: float | None = None
    sigma_key: str | None = None
    #: names of the fields that are estimates, not datasheet values (the method is in ``source``)
    estimated: tuple[str, ...] = ()

    @property
    def is_estimated(self) -> bool:
        """True if any value of the row is an estimate."""
        return bool(self.estimated)


def _opt(v) -> float | None:
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)


def _text(v) -> str | None:
    return None if v is None or (isinstance(v, float) and math.isnan(v)) or str(v) == "" else str(v)


@lru_cache(maxsize=4)
def load_catalogue(path: str | None = None) -> dict[str, ActuatorPart]:
    """All parts by name, from ``components.csv`` (or ``path``)."""
    df = pd.read_csv(path or CATALOGUE_PATH)
    out = {}
    for r in df.to_dict("records"):
        rpm = _opt(r["max_speed_rpm"])
        out[r["part"]] = ActuatorPart(
            part=r["part"],
            kind=r["kind"],
            mass_kg=_opt(r["mass_kg"]),
            h_max_Nms=_opt(r["h_max_Nms"]),
            tau_max_Nm=_opt(r["tau_max_Nm"]),
            max_speed_rad_s=None if rpm is None else rpm * math.pi / 30.0,
            peak_power_W=_opt(r["peak_power_W"]),
            idle_power_W=_opt(r["idle_power_W"]),
            dimensions_m=tuple(
                None if _opt(r[k]) is None else _opt(r[k]) * 1e-3 for k in ("length_mm", "width_mm", "height_mm")
            ),
            m_max_Am2=_opt(r["m_max_Am2"]),
            source=r["source"],
            power_W=_opt(r.get("power_W")),
            sigma=_opt(r.get("sigma")),
            sigma_key=_text(r.get("sigma_key")),
            estimated=tuple((_text(r.get("estimated")) or "").split()),
        )
    return out


def get_part(name: str) -> ActuatorPart:
    """The catalogue row ``name``."""
    cat = load_catalogue()
    if name not in cat:
        raise CatalogueError(f"part {name!r} is not in the catalogue; known parts: {sorted(cat)}")
    return cat[name]


def wheel_motor(name: str, *, V_supply: float = 5.0) -> DCMotorParams:
    """Motor parameters of a catalogue wheel via :func:`~.motor.motor_from_datasheet`."""
    p = get_part(name)
    for field in ("h_max_Nms", "tau_max_Nm", "max_speed_rad_s"):
        if getattr(p, field) is None:
            raise CatalogueError(
                f"part {name!r}: {field} is not in the catalogue (datasheet value not found); "
                "give explicit motor parameters"
            )
    return motor_from_datasheet(
        h_max=p.h_max_Nms,
        tau_max=p.tau_max_Nm,
        omega_max=p.max_speed_rad_s,
        V_supply=V_supply,
        P_idle=p.idle_power_W or 0.0,
    )
