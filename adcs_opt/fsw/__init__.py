"""The on-board software as a chain of blocks with one protocol (seed Figure 2, ADCS area).

sensing -> obc -> determination -> estimation -> guidance -> control -> allocation; see
:mod:`adcs_opt.fsw.block` for the protocol and the bus, :mod:`adcs_opt.fsw.chain` for the Function.
"""

from adcs_opt.fsw.block import STAGES, BlockStep, FlightSoftwareError, FswBlock, FswContext, FswInitialConditions
from adcs_opt.fsw.chain import FlightSoftware

__all__ = [
    "STAGES",
    "BlockStep",
    "FlightSoftware",
    "FlightSoftwareError",
    "FswBlock",
    "FswContext",
    "FswInitialConditions",
]
