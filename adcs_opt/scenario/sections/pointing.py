"""The ``[guidance]`` and ``[control]`` tables: target attitude and control law of the flight software.

``[guidance]``
    ``mode`` = "none" | "inertial" | "nadir" ("none"). ``inertial`` holds ``target_q`` (a unit
    quaternion ``q_RI``, scalar last, ECI to target); ``nadir`` aligns the body with LVLH (o3
    nadir, o2 = -orbit normal) from the on-board orbit state.
``[control]``
    ``law`` = "none" | "quaternion_feedback" ("none"): the quaternion feedback of seed eq. 78-81
    (:class:`adcs_opt.fsw.control.QuaternionFeedback`), with ``natural_frequency_rad_s`` (0.05,
    range (0, 10]) and ``damping_ratio`` (0.9, range (0, 10]); its torque goes to the wheel cluster
    (minimum-norm distribution) or the CMG cluster (the ``[actuators.cmg]`` steering law).
    ``gains_file`` (optional): a gains file written by ``adcs-opt synth`` (path relative to the
    scenario file); its ``[gains]`` ``Kp_N_m`` and ``Kd_N_m_s`` (3 x 3) replace the gains of
    ``natural_frequency_rad_s`` / ``damping_ratio``.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from adcs_opt.scenario.errors import ScenarioError
from adcs_opt.scenario.reader import TableReader

GUIDANCE_MODES = ("none", "inertial", "nadir")
CONTROL_LAWS = ("none", "quaternion_feedback")


@dataclass(frozen=True)
class GuidanceConfig:
    mode: str = "none"
    target_q: np.ndarray | None = None  #: q_RI (inertial mode)


@dataclass(frozen=True)
class ControlConfig:
    law: str = "none"
    natural_frequency_rad_s: float = 0.05
    damping_ratio: float = 0.9
    gains_file: str | None = None  #: absolute path of the gains file, when given
    Kp: np.ndarray | None = None  #: (3, 3) [N m] from ``gains_file``
    Kd: np.ndarray | None = None  #: (3, 3) [N m s/rad] from ``gains_file``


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


def read_gains_file(key: str, path: str) -> tuple[np.ndarray, np.ndarray]:
    """``(Kp, Kd)`` of a gains file's ``[gains]`` table (``adcs-opt synth --out``); errors name ``key``."""
    try:
        data = tomllib.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ScenarioError(key, path, f"a readable gains TOML file written by 'adcs-opt synth' ({exc})") from None
    g = TableReader(data, path).table("gains")
    if g is None:
        raise ScenarioError(key, path, "the file has no [gains] table (write it with 'adcs-opt synth')")
    Kp, Kd = g.matrix("Kp_N_m", (3, 3)), g.matrix("Kd_N_m_s", (3, 3))
    return Kp, Kd


def parse_control(r: TableReader) -> ControlConfig:
    law = r.string("law", "none", choices=CONTROL_LAWS)
    wn = r.number("natural_frequency_rad_s", 0.05, gt=0, le=10.0)
    zeta = r.number("damping_ratio", 0.9, gt=0, le=10.0)
    gains_file, Kp, Kd = None, None, None
    if r.has("gains_file"):
        gains_file = str(Path(r.string("gains_file")).resolve())
        Kp, Kd = read_gains_file(r.key("gains_file"), gains_file)
    r.finish()
    return ControlConfig(law, wn, zeta, gains_file, Kp, Kd)
