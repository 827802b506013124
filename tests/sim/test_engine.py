"""The simulation engine: chunking, logging, native vs VM evaluation, and no lost results on failure."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from adcs_opt.scenario import parse_scenario
from adcs_opt.sim.engine import run
from adcs_opt.sim.setup import build_simulation

TORQUE_FREE = {
    "simulation": {
        "duration_s": 120.0,
        "step_s": 0.1,
        "obc_period_s": 1.0,
        "seed": 3,
        "epoch_utc": "2022-01-01T19:00:00Z",
    },
    "orbit": {
        "semi_major_axis_km": 6768.24,
        "eccentricity": 5e-5,
        "inclination_deg": 51.64,
        "raan_deg": 117.76,
        "arg_perigee_deg": 34.8,
        "mean_anomaly_deg": 60.0,
    },
    "spacecraft": {"mass_kg": 3.6, "inertia_kg_m2": [[0.003, 0, 0], [0, 0.007, 0], [0, 0, 0.008]]},
    "initial_state": {"q": [0, 0, 0, 1], "omega_BI_B_rad_s": [0.2, 0.2, 0.2]},
}


@pytest.fixture(scope="module")
def sim():
    return build_simulation(parse_scenario(TORQUE_FREE, name="torque_free"))


def test_chunk_boundaries_do_not_change_the_result(sim):
    a = run(sim)
    b = run(dataclasses.replace(sim, chunk_s=7.0))
    assert a.error is None and b.error is None
    np.testing.assert_allclose(a.rows, b.rows, rtol=1e-12, atol=1e-12)
    assert a.t_s[-1] == pytest.approx(120.0) and a.t_s.size == 121


def test_native_and_vm_agree(sim):
    a = run(sim, duration_s=30.0)
    b = run(dataclasses.replace(sim, compile=False), duration_s=30.0)
    np.testing.assert_allclose(a.rows, b.rows, rtol=1e-12, atol=1e-13)


def test_log_period_decimates_without_changing_values(sim):
    full = run(sim, duration_s=40.0)
    every4 = run(dataclasses.replace(sim, log_period_s=4.0), duration_s=40.0)
    assert every4.t_s.tolist() == full.t_s[::4].tolist()
    np.testing.assert_array_equal(every4.rows, full.rows[::4])


def test_a_failure_part_way_keeps_every_tick_already_computed(sim):
    def poisoned_environment(t_s, r_I, v_I):
        env = sim.environment(t_s, r_I, v_I)
        env[:, t_s > 50.0] = np.nan
        return env

    broken = dataclasses.replace(sim, environment=poisoned_environment, chunk_s=10.0)
    raw = run(broken)
    assert raw.error is not None and "not finite" in raw.error
    good = run(sim)
    assert raw.t_s.size == 50 and raw.t_s[-1] == 49.0  # the chunks before the failure
    np.testing.assert_allclose(raw.rows, good.rows[:50], rtol=1e-12, atol=0)  # orbit restarts per chunk
