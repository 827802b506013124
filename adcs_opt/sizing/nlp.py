"""Continuous sizing: CasADi Opti + IPOPT chooses the wheel, the torquers and the attitude sensor class.

Design variables: the wheel's momentum capacity ``h_max`` and maximum torque ``tau_max``, the rated
dipole ``m_max`` of the torquers and the 1-sigma accuracy ``sigma_s`` of the attitude sensor (its
"class"); beside them, as NLP variables constrained by equalities, the averaged LQR's Riccati solution
``P`` and the stationary covariance ``S`` of the closed loop (:mod:`adcs_opt.sizing.loop_model`: the
Lyapunov equation inside the NLP). Minimise the mass (or ``mass_weight * mass / mass_ref +
power_weight * power / power_ref``) of the sized parts plus the fixed ones, subject to:

* pointing: ``sqrt((f_c sqrt(8/(3 pi)) sigma_c)^2 + e(sigma_s)^2) <= max_mean_pointing_error_deg``, with
  the control error ``sigma_c = sqrt(tr S_theta)``, the model factor ``f_c`` (1, or the ratio of the
  simulated to the predicted control error of the reference design, which the study measures), and the
  mean knowledge error ``e`` of the attitude sensor class (:class:`KnowledgeCurve`, from the covariance
  analysis of :mod:`adcs_opt.sizing.knowledge`): the knowledge error passes into the pointing at low
  frequency, the control error adds in quadrature;
* estimation: ``e(sigma_s) <= max_mean_estimation_error_deg``;
* detumble time from the initial rates (:mod:`adcs_opt.sizing.detumble_time`) ``<= max_detumble_time_s``;
* momentum storage: ``(1 - |f|) h_max >= H_cyclic + 3 sigma_dh`` (the headroom between the bias and the
  capacity holds the orbit's cyclic disturbance momentum about the wheel axis and the loop's 3-sigma);
* command authority: 3-sigma of every command (orbit-averaged) within its rating;
* the wheel's torque at most what catalogue wheels of that momentum give (``tau_max <= a h_max^b``);
* the bias momentum ``|f| h_max`` at least ``min_bias_momentum_Nms`` (the reference design's): the
  orbit-averaged model keeps roll and yaw stable at any bias, but the closed-loop simulation does not
  (the shipped ORCASat run at half its bias, -1,500 rpm: 1.5 deg mean pointing against 0.6 deg; the
  RW210 at -3,000 rpm stores half the momentum and misses by far, 30.9 deg over its sizing campaign), so
  the smallest bias simulated to work is a floor;
* power: fixed loads + sensor class + wheel idle + torquer ``(P_peak / 3) sum_i E[m_i^2] / m_max^2``
  ``<= max_mean_power_W`` (when the scenario sets a budget);
* the rated dipole at most the reference's: the averaged model predicts a smaller control error for a
  larger rating (a more aggressive LQR), the simulation the opposite beyond the flown 0.2 A m^2 (every
  design of the sizing study with the 1 A m^2 rods misses, 15-35 deg mean pointing), so the model is
  trusted below it only;
* every variable within the catalogue range its fit was made on, extended downwards by
  :data:`EXTRAPOLATION` (a part smaller than any catalogued one is the fit's extrapolation: stated in
  the output, where the optimum sits there).

Masses and powers come from :mod:`adcs_opt.sizing.fits`. The start is the reference design (the
scenario's own parts), with ``P`` and ``S`` from scipy's solvers; variables are scaled by it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from adcs_opt.errors import AdcsOptError
from adcs_opt.sizing.detumble_time import DetumbleCase, detumble_time_s
from adcs_opt.sizing.fits import CatalogueFits
from adcs_opt.sizing.knowledge import MAXWELL_MEAN_FACTOR
from adcs_opt.sizing.loop_model import (
    LoopModel,
    augmented_loop,
    discretised,
    input_gramian,
    loop_variances,
    lyapunov_residual,
    riccati_residual,
    sample_gains,
    solve_loop,
)

#: How far below the smallest catalogued capacity the NLP may go (factor on the fit's lower end).
EXTRAPOLATION = 10.0


class SizingError(AdcsOptError):
    """The sizing problem is ill-posed (names the field, the value and what is allowed)."""


@dataclass(frozen=True)
class KnowledgeCurve:
    """Mean knowledge error [deg] against the attitude sensor's 1-sigma [deg]: a quadratic in logs
    through covariance-analysis points (``sigmas_deg``, ``errors_deg``)."""

    sigmas_deg: tuple[float, ...]
    errors_deg: tuple[float, ...]
    coefficients: tuple[float, ...]

    @classmethod
    def fit(cls, sigmas_deg, errors_deg) -> KnowledgeCurve:
        x, y = np.log(np.asarray(sigmas_deg, float)), np.log(np.asarray(errors_deg, float))
        deg = min(2, len(x) - 1)
        return cls(tuple(map(float, sigmas_deg)), tuple(map(float, errors_deg)), tuple(np.polyfit(x, y, deg)))

    def __call__(self, sigma_deg):
        x = ca.log(sigma_deg) if isinstance(sigma_deg, (ca.MX, ca.SX)) else np.log(sigma_deg)
        y = 0.0
        for c in self.coefficients:
            y = y * x + c
        return ca.exp(y) if isinstance(y, (ca.MX, ca.SX)) else np.exp(y)


@dataclass(frozen=True)
class Requirements:
    """Limits of the sizing problem (the scenario's ``[requirements]``); None: not limited."""

    max_mean_pointing_error_deg: float
    max_mean_estimation_error_deg: float
    max_detumble_time_s: float | None = None
    max_mean_power_W: float | None = None


@dataclass(frozen=True)
class SizingProblem:
    """Everything the NLP needs (scenario-side models and catalogue fits)."""

    loop: LoopModel
    detumble: DetumbleCase
    fits: CatalogueFits
    knowledge: KnowledgeCurve
    requirements: Requirements
    fixed_mass_kg: float
    fixed_power_W: float
    reference: dict[str, float]
    control_error_factor: float = 1.0
    #: bias momentum floor [N m s] (the reference's; see the module docstring)
    min_bias_momentum_Nms: float = 0.0
    mass_weight: float = 1.0
    power_weight: float = 0.0


@dataclass
class ContinuousOptimum:
    """Result of :func:`solve_continuous`."""

    design: dict[str, float]
    predicted: dict[str, float]
    objective: float
    constraints: list[dict[str, Any]]
    status: str
    success: bool
    iterations: int
    reference_predicted: dict[str, float] = field(default_factory=dict)

    @property
    def active_constraints(self) -> list[str]:
        return [c["name"] for c in self.constraints if c["active"]]

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["active_constraints"] = self.active_constraints
        return d


def _check(problem: SizingProblem) -> None:
    for name in ("control_error_factor", "mass_weight", "power_weight", "fixed_mass_kg", "fixed_power_W"):
        v = getattr(problem, name)
        if not (math.isfinite(v) and v >= 0):
            raise SizingError(f"sizing.{name} = {v!r}; must be a finite number >= 0")
    if problem.mass_weight + problem.power_weight <= 0:
        raise SizingError("sizing: mass_weight + power_weight must be > 0")


def predict(problem: SizingProblem, design: dict[str, float]) -> dict[str, float]:
    """The models' figures of a fixed design (numeric: scipy's Riccati and Lyapunov solvers)."""
    h, tau, m, sig = (design[k] for k in ("h_max_Nms", "tau_max_Nm", "m_max_Am2", "sensor_sigma_deg"))
    sol = solve_loop(problem.loop, h_max=h, m_max=m, tau_max=tau)
    return _figures(problem, h, tau, m, sig, sol.sigma_control_rad, list(sol.input_rms), list(sol.sigma_dh_Nms))


def _mass_and_power(problem, h, m, sig, coil_mean_squares):
    """Mass [kg] and mean power [W] of a design by the fits (numeric or CasADi): fixed parts, wheel,
    torquers (``(P_peak / 3) sum_i E[m_i^2] / m_max^2``) and the attitude sensor class."""
    f = problem.fits
    mtq_power = f.mtq_peak_power(m) / 3.0 * sum(coil_mean_squares) / m**2
    power = problem.fixed_power_W + f.sensor_power(sig) + f.wheel_idle_power(h) + mtq_power
    mass = problem.fixed_mass_kg + f.wheel_mass(h) + f.mtq_mass(m) + f.sensor_mass(sig)
    return mass, power


def _figures(problem, h, tau, m, sig, sig_c, rms, sig_dh):
    """The predicted figures of a design from its loop solution (numeric)."""
    lp, f = problem.loop, problem.fits
    e = problem.knowledge(sig)
    ctrl_deg = problem.control_error_factor * MAXWELL_MEAN_FACTOR * sig_c * 180.0 / math.pi
    nc = lp.Bm.shape[2]
    mass, power = _mass_and_power(problem, h, m, sig, [r**2 for r in rms[:nc]])
    return {
        "mass_kg": mass,
        "mean_power_W": power,
        "mean_pointing_error_deg": math.hypot(ctrl_deg, e),
        "mean_estimation_error_deg": e,
        "control_error_deg": ctrl_deg,
        "detumble_time_s": detumble_time_s(problem.detumble, m),
        "momentum_margin_Nms": (1.0 - abs(lp.bias_fraction)) * h
        - float(lp.cyclic_momentum_Nms.max())
        - 3.0 * sig_dh[0],
        "torque_margin_Nm": f.wheel_torque(h) - tau,
        "wheel_torque_margin_Nm": tau - 3.0 * rms[nc],
    }


def solve_continuous(problem: SizingProblem, *, max_iter: int = 300) -> ContinuousOptimum:
    """The continuous optimum (module docstring); IPOPT's status says whether it reached a KKT point."""
    _check(problem)
    lp, f, req = problem.loop, problem.fits, problem.requirements
    ref = problem.reference
    ref_sol = solve_loop(lp, h_max=ref["h_max_Nms"], m_max=ref["m_max_Am2"], tau_max=ref["tau_max_Nm"])
    n, nz = lp.n, lp.n + 3
    opti = ca.Opti()
    # Scaled design variables (order 1 at the reference design); the sensor class in log space.
    xh, xt, xm = opti.variable(), opti.variable(), opti.variable()
    ls = opti.variable()
    h, tau, m = xh * ref["h_max_Nms"], xt * ref["tau_max_Nm"], xm * ref["m_max_Am2"]
    sig = ca.exp(ls)
    # P and S, symmetric, scaled by their reference diagonals.
    dP = np.sqrt(np.abs(np.diag(ref_sol.P)))
    dS = np.sqrt(np.abs(np.diag(ref_sol.S)))
    pv, Pt = _symmetric(opti, n)
    sv, St = _symmetric(opti, nz)
    P = ca.diag(dP) @ Pt @ ca.diag(dP)
    S = ca.diag(dS) @ St @ ca.diag(dS)
    A_d, Gamma = discretised(lp, h)
    G = input_gramian(lp, Gamma, m, tau)
    ric = riccati_residual(lp, P, A_d, G)
    gains, inputs = sample_gains(lp, P, A_d, Gamma, m, tau)
    F, W = augmented_loop(lp, A_d, Gamma, gains, inputs)
    lyap = lyapunov_residual(S, F, W)
    var_c, ms, var_dh = loop_variances(lp, S, gains)
    nc = lp.Bm.shape[2]
    e = problem.knowledge(sig)
    k_c = problem.control_error_factor * MAXWELL_MEAN_FACTOR * 180.0 / math.pi
    fig = dict(zip(("mass_kg", "mean_power_W"), _mass_and_power(problem, h, m, sig, ms[:nc])))
    opti.subject_to(_lower(ca.diag(1.0 / dP) @ ric @ ca.diag(1.0 / dP)) == 0)
    opti.subject_to(_lower(ca.diag(1.0 / dS) @ lyap @ ca.diag(1.0 / dS)) == 0)
    # (name, expression <= bound, scale, row): the figures squared where a root would be (smooth at 0).
    cons: list[tuple[str, Any, float, float, int]] = []

    def le(name, expr, bound, scale):
        cons.append((name, expr, bound, scale, opti.ng))
        opti.subject_to(expr / scale <= bound / scale)

    p_max, e_max = req.max_mean_pointing_error_deg, req.max_mean_estimation_error_deg
    le("pointing", k_c**2 * var_c + e**2, p_max**2, p_max**2)
    le("estimation", e, e_max, e_max)
    if req.max_detumble_time_s is not None:
        le("detumble_time", detumble_time_s(problem.detumble, m), req.max_detumble_time_s, req.max_detumble_time_s)
    if req.max_mean_power_W is not None:
        le("power", fig["mean_power_W"], req.max_mean_power_W, req.max_mean_power_W)
    headroom = (1.0 - abs(lp.bias_fraction)) * h - float(lp.cyclic_momentum_Nms.max())
    le("momentum_headroom", -headroom, 0.0, ref["h_max_Nms"])
    le("momentum_storage", 9.0 * var_dh[0] - headroom**2, 0.0, ref["h_max_Nms"] ** 2)
    le("wheel_torque_capacity", tau - f.wheel_torque(h), 0.0, ref["tau_max_Nm"])
    if problem.min_bias_momentum_Nms > 0:
        le("bias_momentum", problem.min_bias_momentum_Nms - abs(lp.bias_fraction) * h, 0.0, ref["h_max_Nms"])
    for i in range(nc):
        le(f"dipole_authority_{i}", 9.0 * ms[i] - m**2, 0.0, ref["m_max_Am2"] ** 2)
    le("wheel_torque_authority", 9.0 * ms[nc] - tau**2, 0.0, ref["tau_max_Nm"] ** 2)
    bounds = {
        "h_max_Nms": (xh, f.wheel_mass.x_range, ref["h_max_Nms"]),
        # At most the reference's dipole: the magnetic LQR's Bryson weight follows the rating, and above
        # the flown dipole the simulated loop degrades while the averaged model improves (module docstring).
        "m_max_Am2": (xm, (f.mtq_mass.x_range[0], min(f.mtq_mass.x_range[1], ref["m_max_Am2"])), ref["m_max_Am2"]),
    }
    for var, (lo, hi), scale in bounds.values():
        opti.subject_to(opti.bounded(lo / EXTRAPOLATION / scale, var, hi / scale))
    s_lo, s_hi = f.sensor_mass.x_range
    k_lo, k_hi = min(problem.knowledge.sigmas_deg), max(problem.knowledge.sigmas_deg)
    opti.subject_to(opti.bounded(math.log(max(s_lo, k_lo)), ls, math.log(min(s_hi, k_hi))))
    opti.subject_to(xt >= 1e-3)
    ref_fig = predict(problem, ref)
    obj = (
        problem.mass_weight * fig["mass_kg"] / ref_fig["mass_kg"]
        + problem.power_weight * fig["mean_power_W"] / ref_fig["mean_power_W"]
    )
    opti.minimize(obj)
    opti.set_initial(xh, 1.0)
    opti.set_initial(xt, 1.0)
    opti.set_initial(xm, 1.0)
    opti.set_initial(ls, math.log(min(max(ref["sensor_sigma_deg"], max(s_lo, k_lo)), min(s_hi, k_hi))))
    opti.set_initial(pv, _lower(ref_sol.P / np.outer(dP, dP)))
    opti.set_initial(sv, _lower(ref_sol.S / np.outer(dS, dS)))
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "max_iter": max_iter, "tol": 1e-8})
    try:
        sol = opti.solve()
        stats = sol.stats()
        value = sol.value
    except RuntimeError:
        stats = opti.stats()
        value = opti.debug.value
    status = str(stats.get("return_status", "unknown"))
    design = {
        "h_max_Nms": float(value(h)),
        "tau_max_Nm": float(value(tau)),
        "m_max_Am2": float(value(m)),
        "sensor_sigma_deg": float(value(sig)),
    }
    lam = np.asarray(value(opti.lam_g)).ravel() if status == "Solve_Succeeded" else None
    table = []
    for name, expr, bound, scale, row in cons:
        v = float(value(expr))
        slack = (bound - v) / scale
        mult = float(lam[row]) if lam is not None else None
        table.append(
            {
                "name": name,
                "value": v,
                "bound": bound,
                "slack_scaled": slack,
                "active": bool(abs(slack) < 1e-4 or (mult is not None and abs(mult) > 1e-6)),
                "multiplier": mult,
            }
        )
    predicted = predict(problem, design) if status == "Solve_Succeeded" else {}
    return ContinuousOptimum(
        design=design,
        predicted={k: float(v) for k, v in predicted.items() if v is not None},
        objective=float(value(obj)),
        constraints=table,
        status=status,
        success=status == "Solve_Succeeded",
        iterations=int(stats.get("iter_count", -1)),
        reference_predicted={k: float(v) for k, v in ref_fig.items() if v is not None},
    )


def _symmetric(opti, n):
    """An NLP vector of the ``n (n + 1) / 2`` lower-triangle entries and the symmetric matrix it fills."""
    v = opti.variable(n * (n + 1) // 2)
    idx = {}
    k = 0
    for j in range(n):
        for i in range(j, n):
            idx[(i, j)] = idx[(j, i)] = k
            k += 1
    rows = [ca.horzcat(*[v[idx[(i, j)]] for j in range(n)]) for i in range(n)]
    return v, ca.vertcat(*rows)


def _lower(M):
    """The lower-triangle entries of a symmetric matrix, column by column (numpy or CasADi)."""
    n = M.shape[0]
    entries = [M[i, j] for j in range(n) for i in range(j, n)]
    return ca.vertcat(*entries) if isinstance(M, (ca.MX, ca.SX)) else np.array(entries)
