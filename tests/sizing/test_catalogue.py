"""Catalogue loader: published CubeWheel Small values, missing values refused by name."""

import pytest

from adcs_opt.sizing.catalogue import CatalogueError, get_part, wheel_motor


def test_cubewheel_small_datasheet_values():
    p = get_part("cubewheel_small")  # CubeSpace CW0017 ICD (see data/SOURCES.md)
    assert (p.mass_kg, p.h_max_Nms, p.tau_max_Nm) == (0.060, 0.00177, 0.00023)
    m = wheel_motor("cubewheel_small")
    assert m.h_max == pytest.approx(0.00177) and m.tau_max == pytest.approx(0.00023)


def test_missing_values_and_unknown_parts():
    with pytest.raises(CatalogueError, match="h_max_Nms"):
        wheel_motor("cubesense_sun")  # a sensor row: no momentum capacity
    with pytest.raises(CatalogueError, match="not in the catalogue"):
        get_part("rw999")


def test_rw210_estimated_row_names_its_method():
    p = get_part("rw210")
    assert p.mass_kg == 0.021  # seed Table 5
    assert p.is_estimated and "h_max_Nms" in p.estimated and "mass_kg" not in p.estimated
    assert "ESTIMATED" in p.source and "r^(5/3)" in p.source
    assert wheel_motor("rw210").h_max == pytest.approx(p.h_max_Nms)


def test_sensor_rows_carry_mass_power_and_noise():
    sun, nadir = get_part("cubesense_sun"), get_part("cubesense_nadir")
    assert sun.mass_kg == nadir.mass_kg == 0.030  # seed Table 4 (-30 g) and section 18 (same mass)
    assert sun.sigma_key == "sigma_deg" and sun.sigma > 0 and sun.power_W > 0
    assert get_part("cubespace_magnetometer").sigma_key == "sigma_nT"
