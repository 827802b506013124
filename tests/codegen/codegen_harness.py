"""Helpers of the generated-C tests: the Python and the C evaluations of the flight software."""

from __future__ import annotations

import numpy as np

from adcs_opt.codegen.sil import CFlightSoftware


def python_outputs(fsw, t, x, y) -> np.ndarray:
    """``[x_next, u, logs]`` per row from CasADi's evaluation of the flight-software Function."""
    f = fsw.function().map(t.size)
    out = f(t[None, :], x.T, y.T)
    return np.vstack([np.asarray(o) for o in out]).T


def c_outputs(lib: CFlightSoftware, t, x, y) -> np.ndarray:
    return np.array([np.concatenate(lib(t[i], x[i], y[i])) for i in range(t.size)])


def output_names(fsw) -> list[str]:
    sigs = list(fsw.state_signals) + list(fsw.command_signals) + list(fsw.log_signals)
    return [s.name for s in sigs for _ in range(s.size)]
