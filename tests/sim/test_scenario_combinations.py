"""Every optional section builds into a plant and runs: wheel and CMG clusters, passive devices,
sensor suites and both filters. Each run must complete with finite states; torque-free variants
must conserve the total angular momentum in ECI."""

from __future__ import annotations

import copy
import tomllib

import numpy as np
import pytest

from adcs_opt.scenario import parse_scenario, scenario_text
from adcs_opt.sim.engine import run
from adcs_opt.sim.results import make_result
from adcs_opt.sim.setup import build_simulation

BASE = tomllib.loads(scenario_text("orcasat"))
for _table in ("modes", "guidance", "control"):  # open loop: each case adds the devices it exercises
    BASE.pop(_table, None)
GIMBAL_MOTOR = {
    "R_ohm": 5.0,
    "Kb_V_s_per_rad": 0.01,
    "Ki_N_m_per_A": 0.01,
    "J_rotor_kg_m2": 1e-6,
    "max_voltage_V": 5.0,
    "max_current_A": 0.5,
    "max_speed_rpm": 100.0,
}


def _scenario(edit, *, name):
    data = copy.deepcopy(BASE)
    edit(data)
    return parse_scenario(data, name=name)


def _torque_free(d):
    for k in ("disturbances", "sensors", "estimation", "obc"):
        d.pop(k, None)


def _wheels(kind):
    def edit(d):
        _torque_free(d)
        d["actuators"] = {"wheels": {"type": kind, "part": "cubewheel_small", "bias_speed_rpm": 2000.0}}

    return edit


def _cmg(arch):
    def edit(d):
        _torque_free(d)
        d["simulation"].update(duration_s=2.0, step_s=0.002, obc_period_s=0.01, log_period_s=0.01)
        d["actuators"] = {"cmg": {"architecture": arch, "h_Nms": 0.005, "gimbal_motor": dict(GIMBAL_MOTOR)}}

    return edit


@pytest.mark.parametrize(
    "edit, name",
    [
        (_wheels("single_y"), "single_y"),
        (_wheels("orthogonal_3"), "orthogonal_3"),
        (_wheels("pyramid"), "pyramid"),
        (_cmg("pyramid"), "cmg_pyramid"),
        (_cmg("box90"), "cmg_box90"),
        (_cmg("twin"), "cmg_twin"),
        (_cmg("scissored_pair"), "cmg_scissored"),
    ],
)
def test_momentum_devices_conserve_total_momentum(edit, name):
    # CasADi's VM: these runs are short, and each plant would otherwise be compiled once.
    sim = build_simulation(_scenario(edit, name=name), compile=False)
    raw = run(sim, duration_s=min(sim.duration_s, 60.0))
    assert raw.error is None
    res = make_result(sim, raw)
    h = res.frame[[f"h_total_I_{a} [N m s]" for a in "xyz"]].to_numpy()
    assert np.all(np.isfinite(res.frame.to_numpy()))
    drift = np.max(np.linalg.norm(h - h[0], axis=1)) / np.linalg.norm(h[0])
    # RK4 truncation at the 0.1 s step with 2000 rpm bias wheels on a 20 deg/s tumble: ~3e-8 over 60 s
    # (the 1e-8-per-orbit requirement is met at the controller test's conditions, tests/models/actuators).
    assert drift < 1e-7, drift


def _passive(d):
    d.pop("sensors"), d.pop("estimation"), d.pop("obc"), d.pop("actuators")
    d["passive"] = {
        "deploy_duration_s": 20.0,
        "booms": [{"direction": [0, 0, 1], "length_m": 0.5, "rod_mass_kg": 0.02, "tip_mass_kg": 0.05}],
        "magnet": {"dipole_A_m2": [0.3, 0.0, 0.0]},
        "hysteresis_rods": [{"axis": [0, 1, 0]}, {"axis": [0, 0, 1]}],
    }


def _panels(d):
    _passive(d)
    d["passive"] = {"aero_panels": {"aperture_deg": 20.0, "deploy_start_s": 5.0, "deploy_duration_s": 10.0}}


def _star_tracker_aekf(d):
    d.pop("actuators")  # the AEKF does not yet receive stored wheel momentum (a load error with wheels)
    d["sensors"] = {
        "star_tracker": {"period_s": 1.0},
        "gyro": {"period_s": 0.1},
        "nadir": {"period_s": 1.0},
        "gps": {"period_s": 1.0},
    }
    d["estimation"] = {"filter": "aekf", "determination": "quest"}


def _failures(d):
    d["sensors"]["magnetometer"].update(failure_mode="freeze", fail_at_s=10.0)
    d["sensors"]["fine_sun"].update(failure_mode="bias", fail_at_s=5.0, failure_bias=[0.01, 0.0, 0.0])
    d["estimation"]["determination"] = "foam"  # FOAM initialises the filter in this variant


@pytest.mark.parametrize(
    "edit, name", [(_passive, "passive"), (_panels, "panels"), (_star_tracker_aekf, "st_aekf"), (_failures, "failures")]
)
def test_sections_build_and_run(edit, name):
    sim = build_simulation(_scenario(edit, name=name), compile=False)
    raw = run(sim, duration_s=30.0)
    assert raw.error is None
    res = make_result(sim, raw)
    assert res.summary.iloc[0]["completed"]
    x = res.frame[[c for c in res.frame.columns if c.startswith(("q_BI", "omega_BI_B"))]].to_numpy()
    assert np.all(np.isfinite(x))


def test_wheel_initial_speed_is_relative_to_the_tumbling_body():
    """Wheel states are absolute momenta; the configured bias speed is relative to the body at t = 0."""

    def edit(d):
        _torque_free(d)
        d["actuators"] = {"wheels": {"type": "orthogonal_3", "part": "cubewheel_small", "bias_speed_rpm": 1000.0}}

    sim = build_simulation(_scenario(edit, name="bias"), compile=False)
    raw = run(sim, duration_s=1.0)
    res = make_result(sim, raw)
    speeds = res.frame[[c for c in res.frame.columns if c.startswith("wheels.speed")]].iloc[0].to_numpy()
    np.testing.assert_allclose(speeds, 1000.0 * 2 * np.pi / 60, rtol=1e-12)
