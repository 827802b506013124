"""On-board computer block (seed section 10): orbit propagator reset by GPS and the on-board
environment model that give the estimators their ECI reference vectors.

Per tick, :meth:`OnboardComputer.step`

1. resets the propagated state ``[r_I, v_I]`` to the GPS fix when a valid fix is available and at
   least ``gps_reset_interval_s`` have passed since the last reset (``bk.where``, branch-free);
2. evaluates the on-board environment at the (reset) position: the sun direction from the
   spacecraft (low-precision sun of :func:`adcs_opt.models.environment.sun_position_eci` at
   ``T_epoch + t / (86400 * 36525)`` Julian centuries since J2000, which float32 holds to seconds)
   and the IGRF field truncated to ``igrf_degree``
   (:func:`adcs_opt.models.environment.igrf_ecef`, with the IGRF coefficients frozen at the
   epoch's decimal year, rotated to ECI by the sidereal angle ``theta(t) = theta0 + theta_dot t``,
   ``theta0`` and ``theta_dot`` from the IAU-82 GMST of :func:`adcs_opt.models.frames.gmst_rad` at the
   epoch: the linear form differs from IAU-82 by < 1e-9 rad over a year), with the precession-nutation
   matrix ``A_TEME_I`` held at its epoch value (it turns by < 0.2 arcsec per day);
3. propagates ``[r_I, v_I]`` by ``dt`` with fixed-step RK4 of
   :func:`adcs_opt.models.orbit.two_body_j2_acceleration` (``n_substeps`` steps per tick).

Everything is written with :mod:`adcs_opt.backend`: the block runs on numpy and compiles to CasADi
(and C) like the estimators. :func:`reference_errors` compares the on-board references with the
truth environment for logging.
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass
from typing import Any

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.errors import AdcsOptError
from adcs_opt.models.environment import decimal_year, igrf_ecef
from adcs_opt.models.environment.sun import sun_position_centuries
from adcs_opt.models.frames import JD_J2000, dcm_teme_from_gcrs, ecef_to_eci, eci_to_ecef, gmst_rad, julian_date
from adcs_opt.models.orbit import two_body_j2_acceleration
from adcs_opt.models.plant import Signal

IGRF_DEGREE_MAX = 13
#: ``t_since_reset`` value meaning "no fix taken yet" (any interval, ``inf`` included, is capped below it).
_NEVER_RESET_S = 1e15
_INTERVAL_CAP_S = 1e14


class OnboardConfigError(AdcsOptError):
    """Invalid on-board computer parameter (names the field, the value and what is allowed)."""


@dataclass(frozen=True)
class OnboardConfig:
    """Parameters of the on-board computer block.

    Attributes
    ----------
    epoch_utc : scenario epoch (naive = UTC); simulation time ``t`` counts from it [s].
    igrf_degree : truncation degree of the on-board IGRF, 1..13.
    gps_reset_interval_s : minimum time between propagator resets from GPS fixes [s]; ``inf`` never resets.
    n_substeps : RK4 steps of the orbit propagator per on-board tick.
    """

    epoch_utc: _dt.datetime
    igrf_degree: int = 10
    gps_reset_interval_s: float = 60.0
    n_substeps: int = 1

    def __post_init__(self):
        if not isinstance(self.epoch_utc, _dt.datetime):
            raise OnboardConfigError(f"OnboardConfig.epoch_utc = {self.epoch_utc!r}; expected a datetime")
        if (
            isinstance(self.igrf_degree, bool)
            or not isinstance(self.igrf_degree, (int, np.integer))
            or not 1 <= self.igrf_degree <= IGRF_DEGREE_MAX
        ):
            raise OnboardConfigError(
                f"OnboardConfig.igrf_degree = {self.igrf_degree!r}; allowed: an integer 1..{IGRF_DEGREE_MAX}"
            )
        if not (self.gps_reset_interval_s > 0):
            raise OnboardConfigError(
                f"OnboardConfig.gps_reset_interval_s = {self.gps_reset_interval_s!r}; must be > 0 (inf: never)"
            )
        if (
            isinstance(self.n_substeps, bool)
            or not isinstance(self.n_substeps, (int, np.integer))
            or self.n_substeps < 1
        ):
            raise OnboardConfigError(f"OnboardConfig.n_substeps = {self.n_substeps!r}; must be an integer >= 1")


@dataclass
class OnboardStep:
    """One tick of the on-board computer.

    Attributes
    ----------
    x_next : propagated state ``[r_I (3), v_I (3), time since reset (1)]`` for the next tick.
    refs : ``{"r_I", "v_I", "sun_I", "B_I", "nadir_I"}`` on-board estimates at this tick (ECI; ``sun_I``
        and ``nadir_I`` unit vectors, ``B_I`` in [T]).
    reset : 1.0 if the state was reset from GPS at this tick, else 0.0.
    """

    x_next: Any
    refs: dict[str, Any]
    reset: Any


@bk.shared_function("onboard_orbit_rk4")
def rk4_orbit_step(r_I, v_I, *, h: float):
    """One RK4 step of ``r_dot = v``, ``v_dot = a_J2(r)`` over ``h`` [s] (one body in generated code)."""
    a = _j2_acceleration
    k1r, k1v = v_I, a(r_I)
    k2r, k2v = v_I + 0.5 * h * k1v, a(r_I + 0.5 * h * k1r)
    k3r, k3v = v_I + 0.5 * h * k2v, a(r_I + 0.5 * h * k2r)
    k4r, k4v = v_I + h * k3v, a(r_I + h * k3r)
    r_next = r_I + h / 6.0 * (k1r + 2 * k2r + 2 * k3r + k4r)
    v_next = v_I + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return r_next, v_next


_j2_acceleration = bk.shared_function("onboard_j2_acceleration")(two_body_j2_acceleration)


class OnboardComputer:
    """The on-board computer block: GPS-reset orbit propagator + on-board environment model."""

    states = (Signal("r_I_obc", 3, "m"), Signal("v_I_obc", 3, "m/s"), Signal("t_since_reset", 1, "s"))

    def __init__(self, config: OnboardConfig, *, gps: str = "gps"):
        self.config = config
        self.gps = gps
        self.jd_epoch = julian_date(config.epoch_utc)
        self.centuries_epoch = (self.jd_epoch - JD_J2000) / 36525.0
        self.decimal_year = decimal_year(config.epoch_utc)
        self.theta0 = float(gmst_rad(self.jd_epoch))
        self.A_TEME_I = dcm_teme_from_gcrs(self.jd_epoch)
        # Sidereal rate of the IAU-82 model at the epoch, central difference over one solar day, in
        # which the sidereal angle advances by one turn plus ~0.0172 rad [rad/s].
        d = float(gmst_rad(self.jd_epoch + 0.5)) - float(gmst_rad(self.jd_epoch - 0.5))
        self.theta_dot = (2 * np.pi + float(np.mod(d, 2 * np.pi))) / 86400.0

    def initial_state(self, r0_I, v0_I) -> np.ndarray:
        """State at ``t = 0`` from an a-priori position/velocity; the time since reset starts at the
        "never reset" value so that the first valid GPS fix always resets the propagator."""
        return np.concatenate([np.asarray(r0_I, float), np.asarray(v0_I, float), [_NEVER_RESET_S]])

    def sidereal_angle(self, t):
        """Greenwich sidereal angle at simulation time ``t`` [rad] (linearised IAU-82, see the module docstring)."""
        return self.theta0 + self.theta_dot * t

    def environment(self, r_I, t):
        """On-board ``sun_I`` (unit, from the spacecraft) and ``B_I`` [T] at ECI position ``r_I`` and time ``t``."""
        # Centuries since J2000 from the epoch's (a constant) plus t: float keeps seconds of it.
        r_sun = sun_position_centuries(self.centuries_epoch + t / (86400.0 * 36525.0))
        sun_I = r_sun - r_I
        sun_I = sun_I / bk.norm(sun_I)
        theta = self.sidereal_angle(t)
        r_E = eci_to_ecef(r_I, theta, A_TEME_I=self.A_TEME_I)
        B_E = igrf_ecef(r_E, self.decimal_year, degree=int(self.config.igrf_degree))
        return sun_I, ecef_to_eci(B_E, theta, A_TEME_I=self.A_TEME_I)

    def _environment_of(self, r_I, t, held_sun_I, held_B_I):
        return self.environment(r_I, t)

    def step(self, x_obc, meas: dict, t, dt: float, *, fresh=1.0, held=None) -> OnboardStep:
        """One tick at time ``t`` [s]: GPS reset, references, propagation by ``dt`` [s].

        ``meas`` holds ``"<gps>.r_I"``, ``"<gps>.v_I"`` and ``"<gps>.valid"`` (absent keys: no GPS).
        With ``held = (sun_I, B_I)`` the on-board environment model is evaluated only where ``fresh``
        (a flight software that needs the references only when a sample is fresh;
        :func:`adcs_opt.backend.branch`), and the references are ``held`` elsewhere.
        """
        r, v, since = x_obc[0:3], x_obc[3:6], x_obc[6]
        key = f"{self.gps}.valid"
        if key in meas:
            interval = min(self.config.gps_reset_interval_s, _INTERVAL_CAP_S)
            do_reset = bk.where((meas[key] > 0.5) * (since + 1e-9 >= interval), 1.0, 0.0)
            r = do_reset * meas[f"{self.gps}.r_I"] + (1.0 - do_reset) * r
            v = do_reset * meas[f"{self.gps}.v_I"] + (1.0 - do_reset) * v
            since = (1.0 - do_reset) * since
        else:
            do_reset = 0.0 * since
        if held is None:
            sun_I, B_I = self.environment(r, t)
        else:
            sun_I, B_I = bk.branch("onboard_environment", fresh, self._environment_of, _held_references, r, t, *held)
        refs = {"r_I": r, "v_I": v, "sun_I": sun_I, "B_I": B_I, "nadir_I": -r / bk.norm(r)}
        h = dt / self.config.n_substeps
        r_n, v_n = r, v
        for _ in range(self.config.n_substeps):
            r_n, v_n = rk4_orbit_step(r_n, v_n, h=h)
        since_next = bk.where(since >= _NEVER_RESET_S, _NEVER_RESET_S, since + dt)
        return OnboardStep(x_next=bk.concat(r_n, v_n, since_next), refs=refs, reset=do_reset)


def _held_references(r_I, t, held_sun_I, held_B_I):
    return held_sun_I, held_B_I


def reference_errors(refs: dict, *, r_I, sun_I, B_I) -> dict[str, Any]:
    """Errors of the on-board references against the truth (for logging).

    Returns ``position_error`` [m], ``sun_angle_error`` [rad], ``B_angle_error`` [rad] and
    ``B_magnitude_error`` [T] (numpy or CasADi).
    """

    def angle(a, b):
        return bk.arctan2(bk.norm(bk.cross(a, b)), bk.dot(a, b))

    return {
        "position_error": bk.norm(refs["r_I"] - r_I),
        "sun_angle_error": angle(refs["sun_I"], sun_I),
        "B_angle_error": angle(refs["B_I"], B_I),
        "B_magnitude_error": bk.norm(refs["B_I"]) - bk.norm(B_I),
    }
