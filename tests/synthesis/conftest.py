"""Scenarios shared by the synthesis tests (written to tmp files: they are small variants of the shipped ones)."""

from __future__ import annotations

import textwrap

import pytest

from adcs_opt.scenario.loader import load_scenario

BASE = """
[simulation]
duration_s = {duration}
step_s = 0.1
obc_period_s = 0.1
log_period_s = 1.0
seed = 3
epoch_utc = 2022-01-01T19:00:00Z

[orbit]
semi_major_axis_km = 6768.24
eccentricity = 0.0
inclination_deg = 51.64
raan_deg = 117.76
arg_perigee_deg = 34.8
mean_anomaly_deg = 60.0

[spacecraft]
mass_kg = 3.6
inertia_kg_m2 = {inertia}
parasitic_dipole_A_m2 = [0.0, 0.0, 0.0]

[initial_state]
q = [0.0, 0.0, 0.0, 1.0]
frame = "O"
omega_BI_B_rad_s = [0.0, -0.00113, 0.0]

[environment]
field_model = "igrf"

[disturbances]
gravity_gradient = true
residual_dipole = false
aero = false
srp = false
"""

WHEEL = """
[actuators.magnetorquers]
max_dipole_Am2 = 0.2

[actuators.wheels]
type = "single_y"
bias_speed_rpm = {bias_rpm}

[actuators.wheels.motor]
R_ohm = 5.0
L_H = 0.001
Kb_V_s_per_rad = 0.003
Ki_N_m_per_A = 0.003
J_rotor_kg_m2 = 2e-6
viscous_N_m_s = 0.0
coulomb_N_m = 0.0
max_voltage_V = 50.0
max_current_A = 1.0
max_speed_rpm = 8000.0
"""


def write_scenario(tmp_path, text: str, name: str = "synth"):
    path = tmp_path / f"{name}.toml"
    path.write_text(textwrap.dedent(text))
    return path


@pytest.fixture
def gg_wheel_scenario(tmp_path):
    """ORCASat orbit, gravity gradient only, magnetorquers and a frictionless biased Y wheel,
    an inertia with products of inertia (so every cross-coupling term is exercised)."""
    text = BASE.format(
        duration=60.0, inertia="[[0.03, 0.001, -0.0005], [0.001, 0.035, 0.0008], [-0.0005, 0.0008, 0.01]]"
    )
    text += WHEEL.format(bias_rpm=2000.0)
    return load_scenario(write_scenario(tmp_path, text))
