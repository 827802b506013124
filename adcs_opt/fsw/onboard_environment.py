"""The on-board computer block in the chain: GPS-reset propagator and on-board environment model.

Wraps :class:`adcs_opt.obc.OnboardComputer` (seed section 10). Publishes the ECI references
``ref.r_I``, ``ref.v_I``, ``ref.sun_I``, ``ref.B_I``, ``ref.nadir_I`` that determination,
estimation and guidance read, and logs ``obc.r_I``, ``obc.sun_I``, ``obc.B_I``, ``obc.reset``.
"""

from __future__ import annotations

import numpy as np

from adcs_opt.fsw.block import BlockStep, FswBlock, FswContext, FswInitialConditions
from adcs_opt.models.plant import Signal
from adcs_opt.obc import OnboardComputer

#: References published on the bus (``ref.<name>``).
REFERENCES = ("r_I", "v_I", "sun_I", "B_I", "nadir_I")
OBC_LOGS = (
    Signal("r_I", 3, "m"),
    Signal("sun_I", 3, "-"),
    Signal("B_I", 3, "T"),
    Signal("reset", 1, "-"),
)


class OnboardEnvironment(FswBlock):
    """On-board propagator + sun + truncated IGRF (:class:`~adcs_opt.obc.OnboardComputer`)."""

    name = "obc"
    stage = "obc"
    logs = OBC_LOGS

    def __init__(self, computer: OnboardComputer):
        self.computer = computer
        self.states = tuple(computer.states)

    def initial_state(self, init: FswInitialConditions) -> np.ndarray:
        return np.asarray(self.computer.initial_state(init.r_I, init.v_I), float)

    def step(self, ctx: FswContext, x) -> BlockStep:
        st = self.computer.step(x, ctx.group("meas"), ctx.t, ctx.dt)
        refs = st.refs
        return BlockStep(
            x_next=st.x_next,
            publish={f"ref.{k}": refs[k] for k in REFERENCES},
            logs={"r_I": refs["r_I"], "sun_I": refs["sun_I"], "B_I": refs["B_I"], "reset": st.reset},
        )
