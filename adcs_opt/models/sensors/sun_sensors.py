"""Fine (two-axis) and coarse (photodiode) sun sensors (seed section 8, ORCASat in section 15).

Default parameters
------------------
ORCASat carries a CubeSpace CubeSense sun sensor (180 deg field of view, boresight along ``-b3``,
seed section 15) aided by 10 photodiodes. CubeSpace's public brochure quotes an accuracy of about
0.2 deg (3 sigma) for CubeSense sun; the retrieved public pages did not give a number we could
check, so ``sigma_rad`` defaults to a plausible 0.2 deg / 3 per axis, stated as such. The coarse
sun sensor defaults (10 photodiodes, 1 % full-scale noise, 10-bit ADC) are plausible values, not a
datasheet.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.conventions import R_EARTH_M
from adcs_opt.models.context import PlantContext
from adcs_opt.models.plant import Signal
from adcs_opt.models.sensors.base import (
    Sensor,
    SensorSample,
    check_positive,
    check_vector3,
    misalignment_dcm,
    perturb_direction,
    quantize,
    safe_normalize,
)
from adcs_opt.models.sensors.failures import FailureConfig, SensorParameterError


@dataclass(frozen=True)
class FineSunSensor(Sensor):
    """Two-axis fine sun sensor: the sun direction in body components with two-axis angular noise.

    Model: the true ``sun_B`` is rotated by the mounting error, then tilted by ``sigma_rad * n1``
    and ``sigma_rad * n2`` about two axes perpendicular to it (:func:`perturb_direction`). A reading
    exists only when the spacecraft is lit (``illumination >= min_illumination``) and the sun lies
    within the half-cone ``fov_rad / 2`` about ``boresight_B``; otherwise ``valid = 0`` and
    ``sun_B = 0``.

    Attributes
    ----------
    name, period_s : sensor name and sample period [s].
    boresight_B : boresight unit vector, body frame (ORCASat: ``-b3``).
    fov_rad : full cone angle of the field of view [rad] (CubeSense: pi, i.e. 180 deg).
    sigma_rad : 1-sigma angular noise per axis [rad].
    misalignment_rad : mounting error as a rotation vector [rad].
    min_illumination : illumination fraction below which the sensor sees no sun [-].
    """

    name: str = "fss"
    period_s: float = 0.5
    boresight_B: tuple[float, float, float] = (0.0, 0.0, -1.0)
    fov_rad: float = np.pi
    sigma_rad: float = np.deg2rad(0.2) / 3.0
    misalignment_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    min_illumination: float = 0.5
    failure: FailureConfig = field(default_factory=FailureConfig)
    #: electrical power [W] (estimate: a digital fine sun sensor, ~10-100 mW; not from the catalogue)
    power_W: float = 0.05

    measurement_outputs = (Signal("sun_B", 3, "-"),)
    own_noise_size = 2

    def __post_init__(self):
        self._check_common()
        check_vector3("FineSunSensor.boresight_B", self.boresight_B, unit=True)
        check_vector3("FineSunSensor.misalignment_rad", self.misalignment_rad)
        if not (0 < self.fov_rad <= 2 * np.pi):
            raise SensorParameterError(f"FineSunSensor.fov_rad = {self.fov_rad!r}; allowed (0, 2 pi]")
        check_positive("FineSunSensor.sigma_rad", self.sigma_rad, allow_zero=True)
        if not (0 <= self.min_illumination <= 1):
            raise SensorParameterError(f"FineSunSensor.min_illumination = {self.min_illumination!r}; allowed [0, 1]")

    def measure(self, ctx: PlantContext, x_own, noise, t) -> SensorSample:
        bore = check_vector3("boresight_B", self.boresight_B, unit=True)
        s_true = bk.matmul(misalignment_dcm(self.misalignment_rad), ctx.sun_B)
        s_meas = perturb_direction(s_true, noise[0], noise[1], self.sigma_rad)
        in_fov = bk.dot(ctx.sun_B, bore) >= float(np.cos(self.fov_rad / 2))
        lit = ctx.env["illumination"] >= self.min_illumination
        valid = bk.where(in_fov, 1.0, 0.0) * bk.where(lit, 1.0, 0.0)
        return SensorSample(x_next=None, y={"sun_B": valid * s_meas, "valid": valid})


def default_photodiode_normals_B() -> np.ndarray:
    """Normals of 10 photodiodes (3 x 10): the six faces plus four canted 45 deg about -b3.

    A plausible layout for ORCASat's "10 photodiodes" (seed section 15), whose exact geometry is
    not given in the seed.
    """
    faces = [np.eye(3)[i] * s for i in range(3) for s in (1.0, -1.0)]
    c = np.sqrt(0.5)
    canted = [np.array([sx * c * c, sy * c * c, -c]) for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
    n = np.array(faces + canted).T
    return n / np.linalg.norm(n, axis=0)


@dataclass(frozen=True)
class CoarseSunSensors(Sensor):
    """Photodiodes on the faces: cosine response, Earth albedo, noise, saturation and quantisation.

    The current of photodiode ``i`` normalised by its full-sun normal-incidence value is

    ``I_i = illum max(0, n_i . s_B) + albedo_coefficient (R_E/|r|)^2 max(0, r_hat . sun_I) max(0, n_i . nadir_B)
    + sigma n_i``

    then clipped to ``[0, saturation]`` and quantised to ``lsb``. The albedo term is a point-source
    approximation (the sunlit Earth seen as one source along nadir, scaled by the solid-angle factor
    ``(R_E/|r|)^2`` and the cosine of the sub-satellite solar zenith angle), a simplification of the
    full albedo models of e.g. Bhanderi's thesis, stated as such. The sun direction estimate is the
    least-squares solution over the lit diodes (``I_i > lit_threshold``), ``s = (sum w_i n_i n_i^T +
    eps I)^-1 sum w_i I_i n_i``: exact for a cosine response whenever the lit diodes span 3-D (any
    direction with the default 10-diode layout); the small ``eps`` keeps it finite otherwise.
    ``valid`` requires ``illumination >= min_illumination`` and ``|s| > min_signal``.

    Attributes
    ----------
    normals_B : (3, n) unit photodiode normals, body frame.
    sigma : 1-sigma current noise as a fraction of full scale [-].
    saturation : saturation level, fraction of full scale [-].
    lsb : quantisation step, fraction of full scale [-] (0: none).
    albedo_coefficient : Earth's mean albedo (about 0.3; 0 disables the albedo term) [-].
    """

    name: str = "css"
    period_s: float = 0.5
    normals_B: tuple[tuple[float, ...], ...] = field(
        default_factory=lambda: tuple(map(tuple, default_photodiode_normals_B()))
    )
    sigma: float = 0.01
    saturation: float = 1.0
    lsb: float = 1.0 / 1023.0
    albedo_coefficient: float = 0.0
    min_illumination: float = 0.5
    min_signal: float = 0.1
    lit_threshold: float = 0.02
    failure: FailureConfig = field(default_factory=FailureConfig)
    #: electrical power [W] (estimate: photodiodes and their ADC channels; not from the catalogue)
    power_W: float = 0.01

    def __post_init__(self):
        n = np.asarray(self.normals_B, dtype=float)
        if n.ndim != 2 or n.shape[0] != 3 or n.shape[1] < 1 or not np.all(np.isfinite(n)):
            raise SensorParameterError(f"CoarseSunSensors.normals_B has shape {n.shape}; expected (3, n) finite")
        if np.any(np.linalg.norm(n, axis=0) < 1e-9):
            raise SensorParameterError("CoarseSunSensors.normals_B contains a zero vector; normals must be non-zero")
        check_positive("CoarseSunSensors.sigma", self.sigma, allow_zero=True)
        check_positive("CoarseSunSensors.saturation", self.saturation)
        check_positive("CoarseSunSensors.lsb", self.lsb, allow_zero=True)
        check_positive("CoarseSunSensors.albedo_coefficient", self.albedo_coefficient, allow_zero=True)
        check_positive("CoarseSunSensors.min_signal", self.min_signal, allow_zero=True)
        check_positive("CoarseSunSensors.lit_threshold", self.lit_threshold, allow_zero=True)
        self._check_common()

    @property
    def n_diodes(self) -> int:
        return int(np.asarray(self.normals_B).shape[1])

    def least_squares_sun(self, N: np.ndarray, currents: list, eps: float = 1e-6):
        """Unnormalised sun vector fitted to the lit diodes (weights 1 above ``lit_threshold``, else 0).

        Written with scalar products of numeric normals and (possibly symbolic) weights so that the
        3 x 3 normal equations are one small branch-free expression for CasADi.
        """
        w = [bk.where(c > self.lit_threshold, 1.0, 0.0) for c in currents]
        M = [
            [eps * (j == k) + sum(w[i] * N[j, i] * N[k, i] for i in range(N.shape[1])) for k in range(3)]
            for j in range(3)
        ]
        b = bk.vec(*[sum(w[i] * currents[i] * N[j, i] for i in range(N.shape[1])) for j in range(3)])
        return bk.solve(bk.mat(M), b)

    @property
    def measurement_outputs(self):  # type: ignore[override]
        return (Signal("currents", self.n_diodes, "-"), Signal("sun_B", 3, "-"))

    @property
    def own_noise_size(self) -> int:  # type: ignore[override]
        return self.n_diodes

    def measure(self, ctx: PlantContext, x_own, noise, t) -> SensorSample:
        N = np.asarray(self.normals_B, dtype=float)
        N = N / np.linalg.norm(N, axis=0)
        illum = ctx.env["illumination"]
        r_I = ctx.env["r_I"]
        r_norm = bk.fmax(bk.norm(r_I), R_EARTH_M)
        nadir_B = -ctx.r_B / r_norm
        earth_lit = bk.fmax(bk.dot(r_I, ctx.env["sun_I"]) / r_norm, 0.0)
        albedo = self.albedo_coefficient * (R_EARTH_M / r_norm) ** 2 * earth_lit
        currents = []
        for i in range(self.n_diodes):
            n_i = N[:, i]
            direct = illum * bk.fmax(bk.dot(ctx.sun_B, n_i), 0.0)
            refl = albedo * bk.fmax(bk.dot(nadir_B, n_i), 0.0)
            raw = direct + refl + self.sigma * noise[i]
            currents.append(quantize(bk.clip(raw, 0.0, self.saturation), self.lsb))
        I = bk.vec(*currents)
        s_raw = self.least_squares_sun(N, currents)
        strength = bk.norm(s_raw)
        valid = bk.where(illum >= self.min_illumination, 1.0, 0.0) * bk.where(strength > self.min_signal, 1.0, 0.0)
        return SensorSample(x_next=None, y={"currents": I, "sun_B": valid * safe_normalize(s_raw), "valid": valid})
