"""Synthesis tools: linearisation, LQR and other gain designs consuming the model Functions.

``adcs_opt.synthesis.linearize(scenario, operating_point="nadir" | "inertial")`` is the entry point
of every design here (:mod:`adcs_opt.synthesis.linearize`).
"""

from adcs_opt.synthesis.linearize import Linearization, LinearizationError, linearization, linearize

__all__ = ["Linearization", "LinearizationError", "linearization", "linearize"]
