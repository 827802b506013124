"""Shared fixtures: the shipped ORCASat flight software emitted once per session (double and float32,
for speed and ``--optimize size``),
built with the system gcc in strict C99 (``-std=c99 -Wall -Wextra -Werror -O2``, plus ``-fPIC`` so the
same objects also load through ctypes), and the test inputs.

Inputs (1,301 per build): the 301 ticks of a recorded 30 s run (its sensor outputs, and the states the
Python chain reaches on them from the initial state), and 1,000 random ones: a recorded tick's state
and time with the sensor outputs perturbed by 0.1 % (normal, relative) and every ``valid`` flag drawn
0 or 1, so both the full and the quiet tick, every measurement update and its gating are exercised.
"""

from __future__ import annotations

import subprocess
from dataclasses import dataclass

import numpy as np
import pytest

from adcs_opt.codegen.build import STRICT_CFLAGS, BuiltLibrary, build_library
from adcs_opt.codegen.emit import (
    EmittedSoftware,
    emit_flight_software,
    measurement_signals,
    record_run,
    scenario_initial_state,
)
from adcs_opt.codegen.sil import CFlightSoftware
from adcs_opt.scenario import load_scenario
from adcs_opt.sim.setup import build_simulation

RECORD_S = 30.0
N_RANDOM = 1000


@dataclass
class Emitted:
    sim: object
    emitted: EmittedSoftware
    built: BuiltLibrary
    library: CFlightSoftware


@pytest.fixture(scope="session")
def orcasat_sim():
    return build_simulation(load_scenario("orcasat"))


@pytest.fixture(scope="session")
def recorded(orcasat_sim):
    return record_run(orcasat_sim, RECORD_S)


def _emit(sim, recorded, directory, *, float32: bool, optimize: str = "speed") -> Emitted:
    fsw = sim.flight_software
    emitted = emit_flight_software(
        fsw,
        directory,
        measurements=measurement_signals(sim.sensors),
        initial_state=scenario_initial_state(sim),
        float32=float32,
        optimize=optimize,
        title="orcasat test build",
        recorded=recorded,
    )
    built = build_library(directory, cc="gcc", cflags=STRICT_CFLAGS + " -fPIC")
    so = directory / "libadcs_fsw.so"
    subprocess.run(["gcc", "-shared", *map(str, built.objects), "-o", str(so), "-lm"], check=True)
    lib = CFlightSoftware(
        so,
        n_states=fsw.n_states,
        n_measurements=fsw.n_measurements,
        n_commands=fsw.n_commands,
        n_logs=sum(s.size for s in fsw.log_signals),
        float32=float32,
    )
    return Emitted(sim, emitted, built, lib)


@pytest.fixture(scope="session")
def double_build(orcasat_sim, recorded, tmp_path_factory):
    return _emit(orcasat_sim, recorded, tmp_path_factory.mktemp("fsw_double"), float32=False)


@pytest.fixture(scope="session")
def float_build(orcasat_sim, recorded, tmp_path_factory):
    return _emit(orcasat_sim, recorded, tmp_path_factory.mktemp("fsw_float32"), float32=True)


@pytest.fixture(scope="session")
def size_double_build(orcasat_sim, recorded, tmp_path_factory):
    """``--optimize size``, double."""
    return _emit(orcasat_sim, recorded, tmp_path_factory.mktemp("fsw_size_double"), float32=False, optimize="size")


@pytest.fixture(scope="session")
def size_float_build(orcasat_sim, recorded, tmp_path_factory):
    """``--optimize size``, float32."""
    return _emit(orcasat_sim, recorded, tmp_path_factory.mktemp("fsw_size_float32"), float32=True, optimize="size")


@dataclass
class Inputs:
    t: np.ndarray  #: (N,)
    x: np.ndarray  #: (N, n_states)
    y: np.ndarray  #: (N, n_measurements)
    n_recorded: int


@pytest.fixture(scope="session")
def inputs(orcasat_sim, recorded) -> Inputs:
    fsw = orcasat_sim.flight_software
    f = fsw.function()
    t, y, _ = recorded
    x = np.empty((t.size, fsw.n_states))
    xk = scenario_initial_state(orcasat_sim)
    for k in range(t.size):
        x[k] = xk
        xk = np.asarray(f(t[k], xk, y[k])[0]).ravel()
    rng = np.random.default_rng(12)
    ks = rng.integers(0, t.size, N_RANDOM)
    y_rand = y[ks] * (1.0 + 1e-3 * rng.standard_normal((N_RANDOM, fsw.n_measurements)))
    offsets = np.cumsum([0] + [n for _, n in fsw.measurements])
    for (key, _), i0 in zip(fsw.measurements, offsets):
        if key.endswith(".valid"):
            y_rand[:, i0] = rng.integers(0, 2, N_RANDOM)
    return Inputs(
        t=np.concatenate([t, t[ks]]),
        x=np.vstack([x, x[ks]]),
        y=np.vstack([y, y_rand]),
        n_recorded=t.size,
    )
