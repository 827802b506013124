"""Synthesis tools: linearisation, LQR and other gain designs consuming the model Functions.

``adcs_opt.synthesis.linearize(scenario, operating_point="nadir" | "inertial")`` is the entry point
of every design here (:mod:`adcs_opt.synthesis.linear_model`); gains in :mod:`~adcs_opt.synthesis.gains`
and :mod:`~adcs_opt.synthesis.lmi`, the ``synth`` command in :mod:`~adcs_opt.synthesis.synth`, CMG
steering in :mod:`~adcs_opt.synthesis.steering_qp` and :mod:`~adcs_opt.synthesis.optimal_slew`.
Names are imported on first use, so the command line does not load python-control or cvxpy
unless it synthesises something.
"""

from importlib import import_module

_EXPORTS = {
    "Linearization": "adcs_opt.synthesis.linear_model",
    "LinearizationError": "adcs_opt.synthesis.linear_model",
    "linearization": "adcs_opt.synthesis.linear_model",
    "linearize": "adcs_opt.synthesis.linear_model",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'adcs_opt.synthesis' has no attribute {name!r}")
