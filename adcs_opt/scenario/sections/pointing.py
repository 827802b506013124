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
"""

from __future__ import annotations

from dataclasses import dataclass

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


def parse_control(r: TableReader) -> ControlConfig:
    cfg = ControlConfig(
        law=r.string("law", "none", choices=CONTROL_LAWS),
        natural_frequency_rad_s=r.number("natural_frequency_rad_s", 0.05, gt=0, le=10.0),
        damping_ratio=r.number("damping_ratio", 0.9, gt=0, le=10.0),
    )
    r.finish()
    return cfg
