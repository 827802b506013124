"""The [requirements] table: defaults, validation naming the key, and the check of a summary."""

import tomllib

import pytest

from adcs_opt.scenario.errors import ScenarioError
from adcs_opt.scenario.loader import parse_scenario, scenario_text
from adcs_opt.scenario.sections.requirements import RequirementsConfig


def _with(req):
    data = tomllib.loads(scenario_text("orcasat"))
    data["requirements"] = req
    return parse_scenario(data, name="req")


def test_defaults_and_values():
    assert _with({}).sections["requirements"] == RequirementsConfig(5.0, 1.0)
    cfg = _with({"max_mean_pointing_error_deg": 2.0}).sections["requirements"]
    assert cfg.max_mean_pointing_error_deg == 2.0 and cfg.max_mean_estimation_error_deg == 1.0
    assert cfg.met({"mean_pointing_error_deg": 1.9, "mean_estimation_error_deg": 0.5})
    assert not cfg.met({"mean_pointing_error_deg": 2.1, "mean_estimation_error_deg": 0.5})
    assert not cfg.met({"mean_pointing_error_deg": float("nan"), "mean_estimation_error_deg": 0.5})
    assert not cfg.met({"mean_estimation_error_deg": 0.5})


@pytest.mark.parametrize(
    ("req", "key"),
    [
        ({"max_mean_pointing_error_deg": 0.0}, "max_mean_pointing_error_deg"),
        ({"max_mean_estimation_error_deg": 200.0}, "max_mean_estimation_error_deg"),
        ({"max_mean_estimation_error_deg": "1"}, "max_mean_estimation_error_deg"),
        ({"max_p95_error_deg": 1.0}, "max_p95_error_deg"),
    ],
)
def test_bad_values_name_the_key(req, key):
    with pytest.raises(ScenarioError, match=key):
        _with(req)
