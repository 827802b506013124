"""Space environment: geomagnetic field (IGRF-14, tilted dipole), sun, eclipse, atmosphere, gravity gradient.

Every model is written once against :mod:`adcs_opt.backend` (numpy arrays and CasADi symbols);
:func:`evaluate_environment` evaluates them over a whole simulation grid (seed section 7).
"""

from adcs_opt.models.environment.atmosphere import SpaceWeather, atmosphere_density, nrlmsis_density
from adcs_opt.models.environment.dipole import dipole_ecef
from adcs_opt.models.environment.eclipse import (
    EclipseEvents,
    beta_angle,
    eclipse_events,
    eclipse_fraction,
    illumination_fraction,
    shadow_geometry,
)
from adcs_opt.models.environment.geodetic import ecef_to_geodetic, geodetic_to_ecef, ned_basis_E
from adcs_opt.models.environment.gravity import gravity_gradient_torque
from adcs_opt.models.environment.grid import EnvironmentConfig, evaluate_environment, magnetic_field_along_orbit
from adcs_opt.models.environment.igrf import (
    SphericalField,
    decimal_year,
    gauss_coefficients,
    igrf_ecef,
    igrf_eci,
    igrf_ned,
    igrf_spherical,
)
from adcs_opt.models.environment.sun import sun_position_eci

__all__ = [
    "EclipseEvents",
    "EnvironmentConfig",
    "SphericalField",
    "beta_angle",
    "eclipse_events",
    "eclipse_fraction",
    "igrf_spherical",
    "shadow_geometry",
    "SpaceWeather",
    "atmosphere_density",
    "decimal_year",
    "dipole_ecef",
    "ecef_to_geodetic",
    "evaluate_environment",
    "gauss_coefficients",
    "geodetic_to_ecef",
    "gravity_gradient_torque",
    "igrf_ecef",
    "igrf_eci",
    "igrf_ned",
    "illumination_fraction",
    "magnetic_field_along_orbit",
    "ned_basis_E",
    "nrlmsis_density",
    "sun_position_eci",
]
