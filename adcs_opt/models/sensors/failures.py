"""Sensor failure injection: a sensor stops, freezes or reads biased from a configured time.

The failure is part of the symbolic sensor model: the switch is ``bk.where(t >= fail_at_s, ...)``
on the simulation time, so one compiled sensor Function covers the healthy and the failed phase
(no Python branching on data). Modes:

``none``
    nominal behaviour.
``stop``
    from ``fail_at_s`` the validity flag is 0 and every measurement field reads 0.
``freeze``
    from ``fail_at_s`` every output (validity flag included) holds the last value produced before
    the failure. This needs one held copy of the outputs as a discrete sensor state.
``bias``
    from ``fail_at_s`` a constant offset ``bias`` is added to the sensor's primary measurement field
    (the first of its outputs, in that field's SI unit).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.errors import AdcsOptError

FAILURE_MODES = ("none", "stop", "freeze", "bias")


class SensorParameterError(AdcsOptError):
    """A sensor parameter is out of range; the message names the field, the value and what is allowed."""


@dataclass(frozen=True)
class FailureConfig:
    """When and how a sensor fails.

    Attributes
    ----------
    mode : one of ``none | stop | freeze | bias``.
    fail_at_s : simulation time of the failure [s] (ignored for ``none``).
    bias : offset added to the primary output in ``bias`` mode (SI unit of that output); its length
        must equal the size of the primary output (checked by the sensor).
    """

    mode: str = "none"
    fail_at_s: float = float("inf")
    bias: tuple[float, ...] = field(default_factory=tuple)

    def __post_init__(self):
        if self.mode not in FAILURE_MODES:
            raise SensorParameterError(f"failure.mode = {self.mode!r}; allowed: {list(FAILURE_MODES)}")
        if self.mode != "none" and not np.isfinite(self.fail_at_s):
            raise SensorParameterError(
                f"failure.fail_at_s = {self.fail_at_s!r}; a finite time [s] is needed for mode {self.mode!r}"
            )
        if not all(np.isfinite(b) for b in self.bias):
            raise SensorParameterError(f"failure.bias = {self.bias!r}; finite numbers are required")
        if self.mode == "bias" and len(self.bias) == 0:
            raise SensorParameterError("failure.bias = (); bias mode needs a non-empty offset vector")

    @property
    def needs_state(self) -> bool:
        """True if the failure mode keeps a held copy of the outputs as a sensor state."""
        return self.mode == "freeze"


def apply_failure(failure: FailureConfig, y: list, sizes: list[int], held, t):
    """Apply the failure to the nominal outputs.

    Parameters
    ----------
    failure : the failure description.
    y : nominal outputs, one expression per field, the last being the validity flag.
    sizes : sizes of the fields of ``y``.
    held : held outputs (the stacked fields of ``y``) for ``freeze`` mode, else None.
    t : simulation time [s].

    Returns
    -------
    (y_out, held_next) : the outputs after the failure switch and the next held copy (None unless
    ``freeze``).
    """
    if failure.mode == "none":
        return y, None
    failed = t >= failure.fail_at_s
    if failure.mode == "stop":
        out = [bk.where(failed, 0.0 * yi, yi) for yi in y]
        return out, None
    if failure.mode == "bias":
        if len(failure.bias) != sizes[0]:
            raise SensorParameterError(
                f"failure.bias has {len(failure.bias)} components; the primary output has {sizes[0]}"
            )
        offset = np.asarray(failure.bias, dtype=float)
        first = y[0] + bk.where(failed, 1.0, 0.0) * (offset if sizes[0] > 1 else float(offset[0]))
        return [first] + list(y[1:]), None
    # freeze
    stacked = bk.concat(*y)
    held_next = bk.where(failed, held, stacked)
    out, i = [], 0
    for n in sizes:
        h = held_next[i : i + n] if n > 1 else held_next[i]
        out.append(h)
        i += n
    return out, held_next
