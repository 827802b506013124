"""Reference frames: the inertial frame I (GCRS), the Earth-fixed frame E, the LVLH frame O.

Frame chain (IAU-76/FK5 reduction as in Vallado, *Fundamentals of Astrodynamics and Applications*,
4th ed., 2013, section 3.7, eq. 3-79 to 3-90)::

    r_MOD  = A_MI(t) r_I                         precession, IAU 1976 (Lieske 1977), eq. 3-87/3-88
    r_TOD  = A_TM(t) r_MOD                       nutation, IAU 1980 (106 terms), eq. 3-83 to 3-86
    r_TEME = R3(eq_eq) r_TOD                     eq_eq = dpsi cos(eps_bar), Vallado eq. 3-90 (SGP4's frame)
    r_E    = R3(theta_GMST) r_TEME               IAU-82 GMST, eq. 3-45/3-47 (= R3(GAST) r_TOD)

* ``I`` is the **GCRS**: J2000 mean equator and equinox (FK5 axes; the frame bias to the GCRS, 0.02
  arcsec, is neglected). The IAU-76/FK5 chain reproduces the IAU-2006/2000A one to ~0.05 arcsec
  (the model difference and the celestial-pole offsets are neglected; tested against ERFA).
* ``E`` is the pseudo-Earth-fixed frame (PEF): polar motion (<~ 0.5 arcsec, ~15 m at the Earth's
  surface) is neglected, and UT1 = UTC (|DUT1| < 0.9 s, i.e. < 14 arcsec of Earth rotation).
* The GMST applied to TEME equals the GAST applied to the true equator of date without the 1982
  kinematic terms of the equation of the equinoxes (< 0.003 arcsec).
* Time scales: precession and nutation take the TT Julian date; ``julian_date`` of a UTC epoch is
  used for them (TT - UTC = 69.184 s in 2017-2026 moves the precession by < 1e-4 arcsec).

The slow part of the chain, ``A_TEME_I = R3(eq_eq) A_TM A_MI``, changes by < 0.2 arcsec per day;
:func:`dcm_teme_from_gcrs` evaluates it (numpy) and :func:`teme_from_gcrs_along` evaluates it on a
time grid, once per 0.01 day (holding it over 864 s moves it by < 1e-3 arcsec). The fast part, the
sidereal rotation, works on numpy (batched ``(3, N)``) and CasADi symbols, so the on-board model can
hold ``A_TEME_I`` at its epoch value and rotate by a symbolic angle.

See :mod:`adcs_opt.conventions` for the frame letters.
"""

from __future__ import annotations

import datetime as _dt
import functools
from pathlib import Path

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.conventions import OMEGA_EARTH_RAD_S
from adcs_opt.models.attitude import dcm_to_quat

#: Julian date of J2000.0 (2000-01-01 12:00 TT) [days].
JD_J2000 = 2451545.0
_ARCSEC = np.pi / (180.0 * 3600.0)
_TWO_PI = 2.0 * np.pi


def lvlh_dcm_OI(r_I, v_I):
    """``A_OI`` mapping ECI components to LVLH components (rows are o1, o2, o3 in ECI).

    o3 = -r/|r| (nadir), o2 = -(r x v)/|r x v| (opposite the orbit angular momentum), o1 = o2 x o3
    (Markley & Crassidis eq. 2.77; seed section 2.2).
    """
    o3 = -r_I / bk.norm(r_I)
    hvec = bk.cross(r_I, v_I)
    o2 = -hvec / bk.norm(hvec)
    o1 = bk.cross(o2, o3)
    return bk.mat([[o1[0], o1[1], o1[2]], [o2[0], o2[1], o2[2]], [o3[0], o3[1], o3[2]]])


def lvlh_quat_OI(r_I, v_I):
    """Quaternion ``q_OI`` of :func:`lvlh_dcm_OI` (single instant)."""
    return dcm_to_quat(lvlh_dcm_OI(r_I, v_I))


def lvlh_rate_OI_O(r_I, v_I):
    """Angular velocity of O relative to I in O components [rad/s]: ``[0, -|r x v|/|r|^2, 0]``
    for a Keplerian orbit (instantaneous orbit rate about -o2)."""
    hvec = bk.cross(r_I, v_I)
    n = bk.norm(hvec) / bk.dot(r_I, r_I)
    return bk.vec(0.0 * n, -n, 0.0 * n)


def julian_date(dt) -> float:
    """Julian date (UTC) of a ``datetime`` (naive means UTC) [days]."""
    if dt.tzinfo is not None:
        dt = dt.astimezone(_dt.UTC).replace(tzinfo=None)
    j2000 = _dt.datetime(2000, 1, 1, 12, 0, 0)
    return JD_J2000 + (dt - j2000).total_seconds() / 86400.0


def gmst_rad(jd_ut1):
    """Greenwich mean sidereal angle, IAU-82 model (Vallado, 4th ed., eq. 3-47) [rad], in [0, 2 pi).

    ``jd_ut1`` is the UT1 Julian date (numpy scalar or array; UT1 = UTC is used in this package).
    """
    T = (np.asarray(jd_ut1, dtype=float) - JD_J2000) / 36525.0
    gmst_s = 67310.54841 + (876600.0 * 3600.0 + 8640184.812866) * T + 0.093104 * T**2 - 6.2e-6 * T**3
    return np.mod(np.deg2rad(np.mod(gmst_s, 86400.0) / 240.0), 2 * np.pi)


def _rot1(a):
    c, s = bk.cos(a), bk.sin(a)
    z, o = 0.0 * c, 1.0 + 0.0 * c
    return bk.mat([[o, z, z], [z, c, s], [z, -s, c]])


def _rot2(a):
    c, s = bk.cos(a), bk.sin(a)
    z, o = 0.0 * c, 1.0 + 0.0 * c
    return bk.mat([[c, z, -s], [z, o, z], [s, z, c]])


def _rot3(a):
    c, s = bk.cos(a), bk.sin(a)
    z, o = 0.0 * c, 1.0 + 0.0 * c
    return bk.mat([[c, s, z], [-s, c, z], [z, z, o]])


def precession_angles_iau76(jd_tt):
    """Precession angles ``(zeta, theta, z)`` [rad] of the IAU 1976 model (Lieske 1977; Vallado eq. 3-88).

    ``jd_tt`` is the TT Julian date: float, numpy array or CasADi symbol.
    """
    return precession_angles_iau76_centuries((jd_tt - JD_J2000) / 36525.0)


def precession_angles_iau76_centuries(T):
    """:func:`precession_angles_iau76` at ``T`` Julian centuries of TT since J2000 (a small number:
    single precision holds it to seconds, where a Julian date of ~2.46e6 days holds 0.25 day)."""
    zeta = (2306.2181 * T + 0.30188 * T * T + 0.017998 * T * T * T) * _ARCSEC
    theta = (2004.3109 * T - 0.42665 * T * T - 0.041833 * T * T * T) * _ARCSEC
    z = (2306.2181 * T + 1.09468 * T * T + 0.018203 * T * T * T) * _ARCSEC
    return zeta, theta, z


def precession_dcm_MI(jd_tt):
    """``A_MI = R3(-z) R2(theta) R3(-zeta)``: GCRS/J2000 components -> mean of date (Vallado eq. 3-89).

    Single epoch (float or CasADi symbol); the inverse of Vallado's ``[P]``.
    """
    zeta, theta, z = precession_angles_iau76(jd_tt)
    return bk.matmul(_rot3(-z), bk.matmul(_rot2(theta), _rot3(-zeta)))


def mean_obliquity_iau80(jd_tt):
    """Mean obliquity of the ecliptic ``eps_bar`` [rad], IAU 1980 (Vallado eq. 3-81)."""
    T = (jd_tt - JD_J2000) / 36525.0
    return (84381.448 - 46.8150 * T - 0.00059 * T * T + 0.001813 * T * T * T) * _ARCSEC


@functools.cache
def _nutation_table() -> np.ndarray:
    path = Path(__file__).resolve().parents[1] / "data" / "nutation_iau1980.csv"
    return np.loadtxt(path, delimiter=",", comments="#", skiprows=8, ndmin=2)


def nutation_iau80(jd_tt):
    """Nutation in longitude and obliquity ``(dpsi, deps)`` [rad], IAU 1980, all 106 terms.

    Vallado eq. 3-82 to 3-86 (Delaunay arguments in the form of SOFA ``nut80``; coefficients in
    ``adcs_opt/data/nutation_iau1980.csv``). ``jd_tt`` is a TT Julian date, float or numpy array
    (numpy only). Corrections from the IERS (celestial-pole offsets, ~0.05 arcsec) are not applied.
    """
    jd = np.asarray(jd_tt, dtype=float)
    T = (jd - JD_J2000) / 36525.0

    def arg(c0, c1, c2, c3, turns):
        return np.mod((c0 + (c1 + (c2 + c3 * T) * T) * T) * _ARCSEC + np.mod(turns * T, 1.0) * _TWO_PI, _TWO_PI)

    el = arg(485866.733, 715922.633, 31.310, 0.064, 1325.0)
    elp = arg(1287099.804, 1292581.224, -0.577, -0.012, 99.0)
    f = arg(335778.877, 295263.137, -13.257, 0.011, 1342.0)
    d = arg(1072261.307, 1105601.328, -6.891, 0.019, 1236.0)
    om = arg(450160.280, -482890.539, 7.455, 0.008, -5.0)
    tab = _nutation_table()
    fund = np.stack([el, elp, f, d, om], axis=-1)  # (..., 5)
    a = fund @ tab[:, :5].T  # (..., 106)
    Te = T[..., None]
    dpsi = np.sum((tab[:, 5] + tab[:, 6] * Te) * np.sin(a), axis=-1)
    deps = np.sum((tab[:, 7] + tab[:, 8] * Te) * np.cos(a), axis=-1)
    return dpsi * 1e-4 * _ARCSEC, deps * 1e-4 * _ARCSEC


def nutation_dcm_TM(jd_tt) -> np.ndarray:
    """``A_TM = R1(-eps) R3(-dpsi) R1(eps_bar)``: mean of date -> true of date (Vallado eq. 3-86), numpy."""
    dpsi, deps = nutation_iau80(float(jd_tt))
    eps_bar = float(mean_obliquity_iau80(float(jd_tt)))
    return _rot1(-(eps_bar + deps)) @ _rot3(-dpsi) @ _rot1(eps_bar)


def equation_of_equinoxes(jd_tt, *, kinematic_terms: bool = True):
    """Equation of the equinoxes ``dpsi cos(eps_bar)`` [rad], with the 1982 kinematic terms
    ``0.00264" sin(Om) + 0.000063" sin(2 Om)`` if ``kinematic_terms`` (Vallado eq. 3-79); TEME uses
    the form without them (Vallado eq. 3-90). numpy."""
    jd = np.asarray(jd_tt, dtype=float)
    dpsi, _ = nutation_iau80(jd)
    eq = dpsi * np.cos(mean_obliquity_iau80(jd))
    if kinematic_terms:
        T = (jd - JD_J2000) / 36525.0
        om = np.mod(
            (450160.280 + (-482890.539 + (7.455 + 0.008 * T) * T) * T) * _ARCSEC + np.mod(-5.0 * T, 1.0) * _TWO_PI,
            _TWO_PI,
        )
        eq = eq + (0.00264 * np.sin(om) + 0.000063 * np.sin(2.0 * om)) * _ARCSEC
    return eq


def gast_rad(jd_ut1, jd_tt=None):
    """Greenwich apparent sidereal angle ``GMST + eq_eq`` [rad] in [0, 2 pi) (Vallado eq. 3-79).

    ``jd_tt`` defaults to ``jd_ut1`` (the difference moves the equation of the equinoxes by < 1e-6 arcsec).
    """
    jd_tt = jd_ut1 if jd_tt is None else jd_tt
    return np.mod(gmst_rad(jd_ut1) + equation_of_equinoxes(jd_tt), _TWO_PI)


def dcm_teme_from_gcrs(jd_tt) -> np.ndarray:
    """``A_TEME_I = R3(eq_eq) A_TM A_MI`` (3 x 3): GCRS components -> TEME of date (numpy, one epoch).

    TEME is the frame of SGP4 output (Vallado et al. 2006, AIAA 2006-6753, section on TEME): true
    equator, mean equinox of date; ``eq_eq = dpsi cos(eps_bar)`` without kinematic terms (Vallado eq. 3-90).
    """
    jd = float(jd_tt)
    eq = float(equation_of_equinoxes(jd, kinematic_terms=False))
    return _rot3(eq) @ nutation_dcm_TM(jd) @ np.asarray(precession_dcm_MI(jd), dtype=float)


#: Bin of :func:`teme_from_gcrs_along` [days]: ``A_TEME_I`` is evaluated once per bin.
TEME_BIN_DAYS = 0.01


def teme_from_gcrs_along(jd_tt) -> np.ndarray:
    """``A_TEME_I`` along a time grid, ``(3, 3, N)`` for ``jd_tt`` (N,), evaluated once per 0.01 day.

    Holding the matrix over 864 s changes it by < 1e-3 arcsec (precession 0.14 arcsec/day, the
    fastest nutation terms < 0.1 arcsec/day).
    """
    jd = np.atleast_1d(np.asarray(jd_tt, dtype=float))
    bins = np.round(jd / TEME_BIN_DAYS)
    ub, inv = np.unique(bins, return_inverse=True)
    mats = np.stack([dcm_teme_from_gcrs(b * TEME_BIN_DAYS) for b in ub], axis=-1)
    return mats[:, :, inv.ravel()]


def _apply(A, r):
    """``A r`` for a (3, 3) matrix (numpy or CasADi) or a batch (3, 3, N) applied to (3, N) columns."""
    if not bk.is_symbolic(A, r) and np.ndim(A) == 3:
        return np.einsum("ijn,jn->in", A, np.asarray(r, dtype=float).reshape(3, -1))
    return bk.matmul(A, r)


def _apply_T(A, r):
    if not bk.is_symbolic(A, r) and np.ndim(A) == 3:
        return np.einsum("jin,jn->in", A, np.asarray(r, dtype=float).reshape(3, -1))
    return bk.matmul(bk.transpose(A), r)


def _sidereal(r, theta, sign):
    c, s = bk.cos(theta), bk.sin(theta)
    return bk.vec(c * r[0] + sign * s * r[1], -sign * s * r[0] + c * r[1], r[2])


def dcm_EI(theta_gmst, *, A_TEME_I):
    """``A_EI = R3(theta_GMST) A_TEME_I`` (3 x 3): GCRS components -> Earth-fixed (PEF).

    ``theta_gmst`` [rad] is a float or CasADi symbol; ``A_TEME_I`` from :func:`dcm_teme_from_gcrs`.
    """
    return bk.matmul(_rot3(theta_gmst), A_TEME_I)


def teme_to_ecef(r_TEME, theta_gmst):
    """Earth-fixed (PEF) components of a TEME vector: ``R3(theta_GMST) r_TEME`` (Vallado eq. 3-90).

    Batched: ``r (3, N)``, ``theta (N,)``; CasADi symbols too.
    """
    return _sidereal(r_TEME, theta_gmst, 1.0)


def ecef_to_teme(r_E, theta_gmst):
    """TEME components of an Earth-fixed vector (inverse of :func:`teme_to_ecef`)."""
    return _sidereal(r_E, theta_gmst, -1.0)


def eci_to_ecef(r_I, theta_gmst, *, A_TEME_I):
    """Earth-fixed (PEF) components of a GCRS vector: ``R3(theta_GMST) A_TEME_I r_I``.

    Parameters
    ----------
    r_I : (3,) or (3, N) GCRS components (numpy), or a CasADi (3, 1).
    theta_gmst : IAU-82 GMST [rad] (:func:`gmst_rad`), scalar or (N,), or a CasADi symbol.
    A_TEME_I : (3, 3) from :func:`dcm_teme_from_gcrs` or (3, 3, N) from :func:`teme_from_gcrs_along`.
    """
    return teme_to_ecef(_apply(A_TEME_I, r_I), theta_gmst)


def ecef_to_eci(r_E, theta_gmst, *, A_TEME_I):
    """GCRS components of an Earth-fixed vector (inverse of :func:`eci_to_ecef`)."""
    return _apply_T(A_TEME_I, ecef_to_teme(r_E, theta_gmst))


def teme_to_gcrs(r_TEME, jd_tt):
    """GCRS components of TEME vectors (SGP4 output) at TT Julian dates ``jd_tt`` (scalar or (N,)).

    ``r_I = A_TEME_I^T r_TEME`` (Vallado eq. 3-90 and AIAA 2006-6753); velocities transform the same
    way (the frames rotate relative to each other by < 1e-11 rad/s). numpy.
    """
    r = np.asarray(r_TEME, dtype=float)
    if np.ndim(jd_tt) == 0:
        return dcm_teme_from_gcrs(jd_tt).T @ r
    return _apply_T(teme_from_gcrs_along(jd_tt), r)


def earth_orientation(jd_utc):
    """``(theta_gmst, A_TEME_I)`` for UTC Julian dates (scalar, or (N,) with ``A`` (3, 3, N)).

    The pair every caller of :func:`eci_to_ecef` needs (UT1 = UTC, TT ~ UTC; module docstring).
    """
    if np.ndim(jd_utc) == 0:
        return gmst_rad(jd_utc), dcm_teme_from_gcrs(jd_utc)
    return gmst_rad(jd_utc), teme_from_gcrs_along(jd_utc)


def atmosphere_relative_velocity_I(r_I, v_I):
    """Velocity relative to an atmosphere co-rotating with the Earth, ECI [m/s]: ``v - w_E x r``.

    The Earth's rotation axis is taken as i3 of I: the pole of date is ~0.1 deg from the GCRS pole
    in the 2020s, an error below 1 m/s in a LEO relative velocity of ~7.5 km/s.
    """
    return bk.vec(v_I[0] + OMEGA_EARTH_RAD_S * r_I[1], v_I[1] - OMEGA_EARTH_RAD_S * r_I[0], v_I[2])
