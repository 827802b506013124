"""The ``[guidance]``, ``[control]`` and ``[modes]`` tables: target, control laws and mode manager.

``[guidance]``
    ``mode`` = "none" | "inertial" | "nadir" ("none"). ``inertial`` holds ``target_q`` (a unit
    quaternion ``q_RI``, scalar last, ECI to target); ``nadir`` aligns the body with LVLH (o3
    nadir, o2 = -orbit normal) from the on-board orbit state.
``[control]``
    ``law`` = "none" | "quaternion_feedback" | "magnetic_lqr" ("none"): the pointing law.
    Quaternion feedback (seed eq. 78-81, :class:`adcs_opt.fsw.control.QuaternionFeedback`):
    ``natural_frequency_rad_s`` (0.05, range (0, 10]), ``damping_ratio`` (0.9, range (0, 10]); its
    torque goes to the wheel cluster or the CMG cluster (the ``[actuators.cmg]`` steering law).
    ``gains_file`` (optional): a gains file written by ``adcs-opt synth`` (path relative to the
    scenario file); its ``[gains]`` ``Kp_N_m`` and ``Kd_N_m_s`` (3 x 3) replace the gains of
    ``natural_frequency_rad_s`` / ``damping_ratio``.
    Magnetic LQR (ORCASat's nominal law, :mod:`adcs_opt.synthesis.magnetic`), Bryson weights from
    ``max_attitude_error_deg`` (5, (0, 90]), ``max_rate_error_deg_s`` (0.05, (0, 10]),
    ``max_momentum_error_Nms`` (1e-4, (0, 1]) and ``max_wheel_torque_Nm`` (2e-4, (0, 1]) with the
    magnetorquers' rated dipole; designed at load, or, with ``gains_file`` (written by ``adcs-opt synth
    magnetic``), read from the file's ``[gains]`` (``P``, ``R``, ``A_d``, ``Gamma``, ``input_matrix_B0``,
    ``input_matrix_dB``, ``h_wheel0_Nms``, ``period_s``, the state and input names; checked against the
    plant and the on-board period when the law is built).
    ``detumble_law`` = "none" | "bdot" | "bdot_bang_bang" | "bdot_fast" | "omega_cross_b" ("none"):
    the detumbling law (active in detumble mode; :mod:`adcs_opt.control.magnetic`), ``detumble_gain``
    (default: the Avanzini-Giulietti gain for bdot_fast and omega_cross_b [N m s]; that gain over the
    orbit-mean field squared for bdot [A m^2 s/T]; range (0, 1e6]), ``bang_bang_width_nT_s`` (3000,
    (0, 1e6]: below it the sign is linear, which keeps the field's own orbital rotation, ~0.1 uT/s,
    from driving the torquers at full dipole), ``torquer_off_s`` (0, [0, 60]: torquers off before
    each magnetometer sample).
    ``desaturation_gain_per_s`` (0 = off, [0, 10]): wheel momentum dumping in nominal mode, to the
    wheels' bias momentum.
``[modes]``
    the mode manager (:class:`adcs_opt.fsw.modes.ModeManager`): ``detumble_rate_deg_s`` (0.5,
    (0, 100]), ``tumble_rate_deg_s`` (2.0, (0, 100], above the detumble rate), ``dwell_s`` (30,
    [0, 1e5]), ``safe_on_failure`` (sensor names, []), ``failure_timeout_s`` (10, [0, 1e5]),
    ``initial_mode`` ("detumble" | "acquisition" | "nominal" | "safe").
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from adcs_opt.scenario.errors import MISSING, ScenarioError
from adcs_opt.scenario.reader import TableReader, check_vector

GUIDANCE_MODES = ("none", "inertial", "nadir")
CONTROL_LAWS = ("none", "quaternion_feedback", "magnetic_lqr")
DETUMBLE_LAWS = ("none", "bdot", "bdot_bang_bang", "bdot_fast", "omega_cross_b")
_DEG = math.pi / 180.0


@dataclass(frozen=True)
class GuidanceConfig:
    mode: str = "none"
    target_q: np.ndarray | None = None  #: q_RI (inertial mode)


@dataclass(frozen=True)
class ControlConfig:
    law: str = "none"
    natural_frequency_rad_s: float = 0.05
    damping_ratio: float = 0.9
    max_attitude_error_rad: float = 5.0 * _DEG
    max_rate_error_rad_s: float = 0.05 * _DEG
    max_momentum_error_Nms: float = 1e-4
    max_wheel_torque_Nm: float = 2e-4
    detumble_law: str = "none"
    detumble_gain: float | None = None
    bang_bang_width_T_s: float = 3000e-9
    torquer_off_s: float = 0.0
    desaturation_gain_per_s: float = 0.0
    gains_file: str | None = None  #: absolute path of the gains file, when given
    Kp: np.ndarray | None = None  #: (3, 3) [N m] from ``gains_file``
    Kd: np.ndarray | None = None  #: (3, 3) [N m s/rad] from ``gains_file``
    magnetic_gains: MagneticGains | None = None  #: law = "magnetic_lqr": the design from ``gains_file``


@dataclass(frozen=True)
class ModesConfig:
    detumble_rate_rad_s: float = 0.5 * _DEG
    tumble_rate_rad_s: float = 2.0 * _DEG
    dwell_s: float = 30.0
    safe_on_failure: tuple[str, ...] = ()
    failure_timeout_s: float = 10.0
    initial_mode: str = "detumble"


def parse_guidance(r: TableReader) -> GuidanceConfig:
    mode = r.string("mode", "none", choices=GUIDANCE_MODES)
    q = None
    if mode == "inertial":
        q = r.vector("target_q", 4)
        n = float(np.linalg.norm(q))
        if abs(n - 1.0) > 1e-6:
            raise ScenarioError(r.key("target_q"), q.tolist(), f"must be a unit quaternion (norm {n:.9g})")
        q = q / n
    r.finish()
    return GuidanceConfig(mode, q)


@dataclass(frozen=True)
class MagneticGains:
    """The orbit-averaged magnetic LQR read from a gains file (``adcs-opt synth magnetic``): what
    :func:`adcs_opt.synthesis.magnetic.lqr_command` needs, with the state and input names."""

    P: np.ndarray  #: (n, n) Riccati solution
    R: np.ndarray  #: (m, m) input weight
    A_d: np.ndarray  #: (n, n) ``exp(A T)``
    Gamma: np.ndarray  #: (n, n) ``int_0^T exp(A s) ds``
    input_matrix_B0: np.ndarray  #: (n, m) ``B(B_B) = B0 + sum_k B_B,k dB[k]``
    input_matrix_dB: np.ndarray  #: (3, n, m) [1/T]
    h_wheel0_Nms: np.ndarray  #: (N,) wheel momentum of the operating point [N m s]
    period_s: float  #: on-board period T of the design [s]
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]


def _gains_table(key: str, path: str) -> TableReader:
    try:
        data = tomllib.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ScenarioError(key, path, f"a readable gains TOML file written by 'adcs-opt synth' ({exc})") from None
    g = TableReader(data, path).table("gains")
    if g is None:
        raise ScenarioError(key, path, "the file has no [gains] table (write it with 'adcs-opt synth')")
    return g


def read_gains_file(key: str, path: str) -> tuple[np.ndarray, np.ndarray]:
    """``(Kp, Kd)`` of a gains file's ``[gains]`` table (``adcs-opt synth --out``); errors name ``key``."""
    g = _gains_table(key, path)
    if g.has("law") and g.string("law") != "quaternion_feedback":
        raise ScenarioError(key, path, f"the file holds gains for law = {g.string('law')!r}, not quaternion_feedback")
    Kp, Kd = g.matrix("Kp_N_m", (3, 3)), g.matrix("Kd_N_m_s", (3, 3))
    return Kp, Kd


def read_magnetic_gains_file(key: str, path: str) -> MagneticGains:
    """The :class:`MagneticGains` of a gains file written by ``adcs-opt synth magnetic``; shapes checked
    against each other here, against the plant when the law is built. Errors name ``key``."""
    g = _gains_table(key, path)
    if g.string("law", "") != "magnetic_lqr":
        raise ScenarioError(
            key, path, "law = 'magnetic_lqr' needs a gains file written by 'adcs-opt synth magnetic' ([gains] law)"
        )
    P, R = _square_matrix(g, "P"), _square_matrix(g, "R")
    n, m = P.shape[0], R.shape[0]
    A_d, Gamma, B0 = g.matrix("A_d", (n, n)), g.matrix("Gamma", (n, n)), g.matrix("input_matrix_B0", (n, m))
    dB_raw = g._get("input_matrix_dB", None)
    if not isinstance(dB_raw, list) or len(dB_raw) != 3:
        raise ScenarioError(g.key("input_matrix_dB"), dB_raw, f"expected 3 matrices of {n} x {m}")
    dB = np.stack([check_matrix(f"{g.key('input_matrix_dB')}[{k}]", dB_raw[k], (n, m)) for k in range(3)])
    h0 = g.vector("h_wheel0_Nms", n - 6) if n > 6 else np.zeros(0)
    names_x, names_u = g._get("state_names", []), g._get("input_names", [])
    if len(names_x) != n or len(names_u) != m:
        raise ScenarioError(g.key("state_names"), names_x, f"expected {n} state names and {m} input names")
    return MagneticGains(
        P=P,
        R=R,
        A_d=A_d,
        Gamma=Gamma,
        input_matrix_B0=B0,
        input_matrix_dB=dB,
        h_wheel0_Nms=h0,
        period_s=g.number("period_s", gt=0, le=1e4),
        state_names=tuple(names_x),
        input_names=tuple(names_u),
    )


def _square_matrix(g: TableReader, name: str) -> np.ndarray:
    v = g._get(name, MISSING)
    n = len(v) if isinstance(v, list) else 0
    if n == 0:
        raise ScenarioError(g.key(name), v, "expected a square matrix (a list of rows)")
    return check_matrix(g.key(name), v, (n, n))


def check_matrix(key: str, v, shape: tuple[int, int]) -> np.ndarray:
    rows, cols = shape
    if not isinstance(v, list) or len(v) != rows:
        raise ScenarioError(key, v, f"expected {rows} rows of {cols} numbers")
    return np.array([check_vector(f"{key}[{i}]", row, cols) for i, row in enumerate(v)])


def parse_control(r: TableReader) -> ControlConfig:
    d = ControlConfig()
    law = r.string("law", "none", choices=CONTROL_LAWS)
    gains_file, Kp, Kd, magnetic = None, None, None, None
    if r.has("gains_file"):
        gains_file = str(Path(r.string("gains_file")).resolve())
        if law == "magnetic_lqr":
            magnetic = read_magnetic_gains_file(r.key("gains_file"), gains_file)
        else:
            Kp, Kd = read_gains_file(r.key("gains_file"), gains_file)
    gain = r.number("detumble_gain", 0.0, ge=0, le=1e6) if r.has("detumble_gain") else None
    if gain == 0.0:
        raise ScenarioError(r.key("detumble_gain"), 0.0, "must be > 0 (omit the key for the default gain)")
    cfg = ControlConfig(
        law=law,
        natural_frequency_rad_s=r.number("natural_frequency_rad_s", d.natural_frequency_rad_s, gt=0, le=10.0),
        damping_ratio=r.number("damping_ratio", d.damping_ratio, gt=0, le=10.0),
        max_attitude_error_rad=r.number("max_attitude_error_deg", 5.0, gt=0, le=90.0) * _DEG,
        max_rate_error_rad_s=r.number("max_rate_error_deg_s", 0.05, gt=0, le=10.0) * _DEG,
        max_momentum_error_Nms=r.number("max_momentum_error_Nms", d.max_momentum_error_Nms, gt=0, le=1.0),
        max_wheel_torque_Nm=r.number("max_wheel_torque_Nm", d.max_wheel_torque_Nm, gt=0, le=1.0),
        detumble_law=r.string("detumble_law", "none", choices=DETUMBLE_LAWS),
        detumble_gain=gain,
        bang_bang_width_T_s=r.number("bang_bang_width_nT_s", 3000.0, gt=0, le=1e6) * 1e-9,
        torquer_off_s=r.number("torquer_off_s", 0.0, ge=0, le=60.0),
        desaturation_gain_per_s=r.number("desaturation_gain_per_s", 0.0, ge=0, le=10.0),
        gains_file=gains_file,
        Kp=Kp,
        Kd=Kd,
        magnetic_gains=magnetic,
    )
    r.finish()
    return cfg


def parse_modes(r: TableReader) -> ModesConfig:
    det = r.number("detumble_rate_deg_s", 0.5, gt=0, le=100.0)
    tum = r.number("tumble_rate_deg_s", 2.0, gt=0, le=100.0)
    if tum <= det:
        raise ScenarioError(r.key("tumble_rate_deg_s"), tum, f"must be above modes.detumble_rate_deg_s = {det}")
    names = r._get("safe_on_failure", [])
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ScenarioError(r.key("safe_on_failure"), names, "expected a list of sensor names")
    cfg = ModesConfig(
        detumble_rate_rad_s=det * _DEG,
        tumble_rate_rad_s=tum * _DEG,
        dwell_s=r.number("dwell_s", 30.0, ge=0, le=1e5),
        safe_on_failure=tuple(names),
        failure_timeout_s=r.number("failure_timeout_s", 10.0, ge=0, le=1e5),
        initial_mode=r.string("initial_mode", "detumble", choices=("detumble", "acquisition", "nominal", "safe")),
    )
    r.finish()
    return cfg
