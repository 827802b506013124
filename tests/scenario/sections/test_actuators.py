"""Scenario section [actuators]: parsing, unit conversion, errors, components built."""

import math

import numpy as np
import pytest

from adcs_opt.scenario.errors import ScenarioError
from adcs_opt.scenario.reader import TableReader
from adcs_opt.scenario.sections.actuators import build_actuator_components, parse_actuators

GIMBAL = {
    "R_ohm": 5.0,
    "L_H": 1e-3,
    "Kb_V_s_per_rad": 0.02,
    "Ki_N_m_per_A": 0.02,
    "J_rotor_kg_m2": 1e-6,
    "max_voltage_V": 5.0,
    "max_current_A": 0.5,
    "max_speed_rpm": 100.0,
}


def test_full_section_builds_components():
    data = {
        "magnetorquers": {"max_dipole_Am2": 0.15, "saturation": "smooth"},
        "wheels": {"type": "single_y", "part": "cubewheel_small", "bias_speed_rpm": 3000.0},
        "cmg": {
            "architecture": "pyramid",
            "skew_deg": 54.74,
            "h_Nms": 0.01,
            "steering": "singularity_passing",
            "gimbal_motor": GIMBAL,
        },
    }
    cfg = parse_actuators(TableReader(data, "actuators"))
    assert cfg.wheels.options.initial_speed == pytest.approx(3000 * math.pi / 30)
    assert cfg.cmg.skew_rad == pytest.approx(math.radians(54.74))
    comps = build_actuator_components(cfg)
    assert [c.name for c in comps] == ["mtq", "wheels", "cmg"]
    assert comps[0].params.m_max == 0.15 and comps[2].geometry.n_cmg == 4
    assert np.all(comps[1].geometry.G_B[:, 0] == [0, 1, 0])


@pytest.mark.parametrize(
    "data, key",
    [
        ({"wheels": {"type": "tetra"}}, "actuators.wheels.type"),
        ({"wheels": {"type": "pyramid", "spin_rpm": 1.0}}, "actuators.wheels.spin_rpm"),
        ({"wheels": {"type": "single_y", "part": "rw999"}}, "actuators.wheels.part"),
        ({"cmg": {"h_Nms": 0.01}}, "actuators.cmg.gimbal_motor"),
        ({"cmg": {"h_Nms": -1.0, "gimbal_motor": GIMBAL}}, "actuators.cmg.h_Nms"),
        ({"magnetorquers": {"axes": [[0, 0, 0]]}}, "actuators.magnetorquers.axes"),
    ],
)
def test_errors_name_the_key(data, key):
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
        parse_actuators(TableReader(data, "actuators"))
