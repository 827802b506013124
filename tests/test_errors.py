"""One base class for the package's input errors; the CLI catches it and nothing wider."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest

import adcs_opt
from adcs_opt.errors import AdcsOptError

#: Errors that are not bad input (a missing compiler, a diverging run): kept outside the hierarchy.
NOT_INPUT_ERRORS = {"CompilationError", "SimulationDiverged"}


def _package_error_classes():
    for info in pkgutil.walk_packages(adcs_opt.__path__, "adcs_opt."):
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if (
                inspect.isclass(obj)
                and issubclass(obj, Exception)
                and not issubclass(obj, Warning)
                and obj.__module__ == module.__name__
                and name not in NOT_INPUT_ERRORS
            ):
                yield module.__name__, name, obj


def test_every_package_error_derives_from_the_base_class_and_stays_importable():
    found = list(_package_error_classes())
    names = {name for _, name, _ in found}
    assert {
        "ScenarioError",
        "SensorParameterError",
        "EstimatorConfigError",
        "WheelGeometryError",
        "CMGGeometryError",
        "MagnetorquerParameterError",
        "MotorParameterError",
        "IgrfInputError",
        "OrbitError",
        "CatalogueError",
    } <= names
    for module, name, cls in found:
        assert issubclass(cls, AdcsOptError), f"{module}.{name}"
        assert issubclass(cls, ValueError), f"{module}.{name}"
    from adcs_opt.estimation.kalman import EstimatorConfigError
    from adcs_opt.models.actuators.wheels import WheelGeometryError
    from adcs_opt.models.sensors import SensorParameterError
    from adcs_opt.scenario import ScenarioError

    assert all(issubclass(c, AdcsOptError) for c in (EstimatorConfigError, WheelGeometryError, SensorParameterError))
    assert str(ScenarioError("a.b", 1, "must be > 2")) == "scenario key 'a.b': got 1; must be > 2"


def test_cli_reports_a_package_error_in_one_line(monkeypatch, capsys):
    from adcs_opt import cli
    from adcs_opt.models.sensors import SensorParameterError

    def bad(_name):
        raise SensorParameterError("Gyro.period_s: got -1; allowed: > 0")

    monkeypatch.setattr(cli, "load_scenario", bad)
    assert cli.main(["simulate", "orcasat", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.strip() == "adcs-opt: invalid input: Gyro.period_s: got -1; allowed: > 0"


def test_cli_does_not_hide_a_plain_value_error(monkeypatch):
    """A ValueError that is not the package's (a programming error) is not reported as bad input."""
    from adcs_opt import cli

    def broken(_name):
        raise ValueError("operands could not be broadcast together")

    monkeypatch.setattr(cli, "load_scenario", broken)
    with pytest.raises(ValueError, match="broadcast"):
        cli.main(["simulate", "orcasat", "--quiet"])
