"""adcs_opt: CubeSat ADCS design from one symbolic model (simulation, optimisation, C export).

The entry points most scripts need are importable from here; the README's "Python API" section lists
them with their units. Frames: ``I`` is the GCRS (J2000 axes), ``E`` Earth-fixed, ``B`` body;
quaternions are scalar last with ``A(q_BI)`` mapping I components to B components.
"""

from adcs_opt.estimation import AttitudeSolution, foam, q_method, quest, triad, weights_from_sigmas
from adcs_opt.models.actuators.cmg import cmg_jacobian, cmg_momentum, momentum_envelope_along
from adcs_opt.models.actuators.cmg_clusters import box90_cluster, pyramid_cluster, scissored_pair_cluster, twin_cluster
from adcs_opt.models.actuators.cmg_singularity import (
    classify_singularity,
    saturation_point,
    singular_direction,
    singular_surface_point,
    singularity_measure,
)
from adcs_opt.models.attitude import (
    attitude_error_angle,
    dcm_to_euler321,
    dcm_to_quat,
    euler321_to_dcm,
    quat_conj,
    quat_inv,
    quat_kinematics,
    quat_mul,
    quat_mul_hamilton,
    quat_normalize,
    quat_to_dcm,
)
from adcs_opt.models.environment import (
    atmosphere_density,
    beta_angle,
    decimal_year,
    eclipse_events,
    eclipse_fraction,
    gravity_gradient_torque,
    igrf_ecef,
    igrf_ned,
    igrf_spherical,
    illumination_fraction,
    sun_position_eci,
)
from adcs_opt.models.frames import (
    earth_orientation,
    ecef_to_eci,
    eci_to_ecef,
    gmst_rad,
    julian_date,
    lvlh_dcm_OI,
    teme_to_gcrs,
)
from adcs_opt.models.orbit import (
    apsidal_rate_j2,
    eci_to_kepler,
    kepler_to_eci,
    mean_anomaly_rate_j2,
    mean_to_true_anomaly,
    nodal_regression_rate_j2,
    orbital_period,
    propagate_orbit,
    propagate_sgp4,
    true_to_mean_anomaly,
)
from adcs_opt.scenario import load_scenario
from adcs_opt.sim.propagation import AttitudeTrajectory, propagate_attitude

__version__ = "0.1.0"

__all__ = [
    "AttitudeSolution",
    "AttitudeTrajectory",
    "apsidal_rate_j2",
    "atmosphere_density",
    "attitude_error_angle",
    "beta_angle",
    "box90_cluster",
    "classify_singularity",
    "cmg_jacobian",
    "cmg_momentum",
    "dcm_to_euler321",
    "dcm_to_quat",
    "decimal_year",
    "earth_orientation",
    "ecef_to_eci",
    "eci_to_ecef",
    "eci_to_kepler",
    "eclipse_events",
    "eclipse_fraction",
    "euler321_to_dcm",
    "foam",
    "gmst_rad",
    "gravity_gradient_torque",
    "igrf_ecef",
    "igrf_ned",
    "igrf_spherical",
    "illumination_fraction",
    "julian_date",
    "kepler_to_eci",
    "load_scenario",
    "lvlh_dcm_OI",
    "mean_anomaly_rate_j2",
    "mean_to_true_anomaly",
    "momentum_envelope_along",
    "nodal_regression_rate_j2",
    "orbital_period",
    "propagate_attitude",
    "propagate_orbit",
    "propagate_sgp4",
    "pyramid_cluster",
    "q_method",
    "quat_conj",
    "quat_inv",
    "quat_kinematics",
    "quat_mul",
    "quat_mul_hamilton",
    "quat_normalize",
    "quat_to_dcm",
    "quest",
    "saturation_point",
    "scissored_pair_cluster",
    "singular_direction",
    "singular_surface_point",
    "singularity_measure",
    "sun_position_eci",
    "teme_to_gcrs",
    "triad",
    "true_to_mean_anomaly",
    "twin_cluster",
    "weights_from_sigmas",
]
