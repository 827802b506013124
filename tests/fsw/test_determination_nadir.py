"""Static determination from the nadir + magnetometer pair (seed 17.1's Earth-sensor architecture).

TRIAD takes any two directions: the Earth sensor's ``nadir_B`` against the on-board ``ref.nadir_I``
with the field. Uncontrolled at 0.01 rad/s for 120 s; the nadir sensor's 0.2 deg (3-sigma) noise
and the field's 50 nT over ~40 uT (0.07 deg) bound TRIAD's error to well under 1 deg.
"""

from __future__ import annotations

import tomllib

import numpy as np

from adcs_opt.scenario.loader import parse_scenario, scenario_text
from adcs_opt.sim import engine
from adcs_opt.sim.results import make_result
from adcs_opt.sim.setup import build_simulation


def _nadir_scenario():
    data = tomllib.loads(scenario_text("orcasat"))
    for section in ("modes", "guidance", "control", "power"):
        data.pop(section, None)
    data["actuators"]["wheels"]["bias_speed_rpm"] = 0.0
    data["simulation"].update(duration_s=120.0, obc_period_s=1.0)
    # Nadir pointing at the start so that the Earth sensor (+b3, 130 deg field of view) sees the Earth.
    data["initial_state"].update(q=[0.0, 0.0, 0.0, 1.0], frame="O", omega_BI_B_rad_s=[0.0, -0.00113, 0.0])
    sensors = data["sensors"]
    del sensors["fine_sun"], sensors["coarse_sun"]
    sensors["gyro"]["period_s"] = sensors["wheel_tachometer"]["period_s"] = 1.0
    sensors["nadir"] = {"period_s": 1.0, "boresight": [0.0, 0.0, 1.0]}
    return parse_scenario(data, name="nadir_mag")


def test_triad_pairs_the_nadir_with_the_field():
    sim = build_simulation(_nadir_scenario())
    det = sim.flight_software.block("det")
    assert [(s.sensor, s.output, s.reference) for s in det.sources] == [("nadir", "nadir_B", "nadir_I")]
    df = make_result(sim, engine.run(sim)).frame
    assert (df["det.valid [-]"] == 1.0).all()
    err = np.rad2deg(df["det.error_angle [rad]"].to_numpy())
    assert np.all(np.isfinite(err)) and err.max() < 1.0, err.max()
    assert df["est.initialised [-]"].iloc[0] == 1.0
