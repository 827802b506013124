"""The one written statement of adcs_opt's conventions. Every module follows it.

Quaternions (Markley & Crassidis, *Fundamentals of Spacecraft Attitude Determination and
Control*, 2014, ch. 2; seed sections 3-4)
    * Scalar last: ``q = [q1, q2, q3, q4]`` with vector part ``q[0:3]`` and scalar ``q[3]``.
    * ``q_BI`` rotates frame I onto frame B; its attitude matrix ``A(q_BI) = A_BI`` maps
      **inertial components to body components**: ``v_B = A_BI v_I``.
    * The product ``quat_mul(q, p) = q (x) p`` (M&C eq. 2.82) composes like matrices:
      ``A(q (x) p) = A(q) A(p)``, so ``q_CI = q_CB (x) q_BI``. The seed's eq. 8 product
      ``q (.) p`` (Hamilton's order, ``quat_mul_hamilton``) satisfies ``q (.) p = p (x) q``.
    * Kinematics ``q_dot = 1/2 Omega(w) q = 1/2 Xi(q) w`` with ``w = omega_BI_B`` (seed eq. 12-13).
    * Conversion to scalar-first or other conventions happens only at I/O boundaries
      (``adcs_opt.models.attitude.to_scalar_first`` / ``from_scalar_first``).

Frames (letters used in every name, e.g. ``omega_BI_B`` = rate of B w.r.t. I, in B components)
    * ``I``: Earth-centred inertial, the GCRS (J2000 mean equator and equinox; FK5 axes, the 0.02
      arcsec frame bias neglected), as used by star trackers, SPICE and most published examples.
    * ``E``: Earth-centred Earth-fixed (pseudo-Earth-fixed): rotated from I by the IAU-76 precession,
      the IAU-80 nutation and the IAU-82 sidereal angle (Vallado's FK5 reduction; polar motion
      neglected). :mod:`adcs_opt.models.frames` states the chain and its accuracy; SGP4's TEME
      output is converted into I there.
    * ``O``: LVLH / orbit frame of seed 2.2: o3 towards nadir, o2 opposite the orbit angular
      momentum, o1 = o2 x o3 (along the velocity for a circular orbit).
    * ``B``: body frame, principal axes of the ORCASat scenario; aligned with O in nominal pointing.
    * ``N``: local geodetic North-East-Down (WGS84) for geomagnetic field components.

Units
    SI and radians everywhere inside the package ([m], [s], [kg], [N m], [T], [A m^2], [rad/s]).
    Non-SI units appear only in scenario keys whose names say so (``inclination_deg``,
    ``semi_major_axis_km``) and are converted in :mod:`adcs_opt.scenario`.

Time
    Simulation time ``t`` [s] counts from the scenario epoch (UTC). UT1 = UTC (|DUT1| < 0.9 s).
"""

from __future__ import annotations

#: Index of the scalar part of a quaternion.
QUAT_SCALAR_INDEX = 3

# Physical constants (WGS84 / EGM96 values, Vallado, *Fundamentals of Astrodynamics*, 4th ed.)
MU_EARTH_M3_S2 = 3.986004418e14  #: Earth gravitational parameter [m^3/s^2]
R_EARTH_M = 6378137.0  #: WGS84 equatorial radius [m]
J2_EARTH = 1.08262668e-3  #: Earth J2 zonal coefficient [-]
F_EARTH = 1.0 / 298.257223563  #: WGS84 flattening [-]
OMEGA_EARTH_RAD_S = 7.292115146706979e-5  #: Earth rotation rate [rad/s]
MU0 = 1.25663706212e-6  #: vacuum permeability [N/A^2]
AU_M = 149597870700.0  #: astronomical unit [m]
R_SUN_M = 6.957e8  #: solar radius (IAU 2015 nominal) [m]
SOLAR_FLUX_W_M2 = 1361.0  #: total solar irradiance at 1 AU [W/m^2]
SPEED_OF_LIGHT_M_S = 299792458.0  #: [m/s]
