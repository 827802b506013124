"""Synthesis timings on the cmg_pyramid_slew scenario: linearisation, LQR, LMI over the inertia
vertices, the QP steering law per step (numpy, and CasADi's compiled Function), best of N; the
optimal slew (CasADi Opti + IPOPT) against the scenario's SR law on the same slew model; the three
steering laws on the scenario's closed loop; ORCASat flown with the `synth magnetic` gains file.

    python benchmarks/bench_synthesis.py
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
import time
import tomllib
from pathlib import Path

import casadi as ca
import numpy as np

from adcs_opt.control.steering import qp_steering
from adcs_opt.models.actuators.cmg import cmg_jacobian
from adcs_opt.models.actuators.cmg_clusters import pyramid_cluster
from adcs_opt.scenario.loader import load_scenario
from adcs_opt.sim.setup import build_simulation
from adcs_opt.synthesis import gains as G
from adcs_opt.synthesis.linear_model import ErrorStateModel, linearization
from adcs_opt.synthesis.lmi import lmi_design
from adcs_opt.synthesis.optimal_slew import singularity_robust_slew, slew_problem_from_scenario, solve_optimal_slew
from adcs_opt.synthesis.steering_qp import qp_steering_reference


def ms(f, n):
    return f"{best(f, n) * 1e3:.3f} ms"


def best(f, n=5):
    ts = []
    for _ in range(n):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return min(ts)


def main():
    s = load_scenario("cmg_pyramid_slew")
    sim = build_simulation(s, compile=False)
    em = ErrorStateModel(sim.plant)
    t_lin = best(lambda: linearization(s, "inertial", sim=sim, model=em))
    nominal = G.torque_model(linearization(s, "inertial", sim=sim, model=em))
    J0 = nominal.J_plant
    verts = [
        G.torque_model(linearization(s, "inertial", sim=sim, model=em, J_B=Jv), J_law=J0)
        for Jv in G.inertia_vertices(J0, 0.2)
    ]
    lim = G.Limits(math.radians(10), math.radians(2), G.actuator_torque_limit(s))
    print(f"linearisation (plant Jacobians, 6 + device states): {t_lin * 1e3:.2f} ms")
    print(f"control.lqr (6 states): {best(lambda: G.lqr_design(nominal, lim), 20) * 1e3:.2f} ms")
    print(f"control.dlqr at 0.1 s (6 states): {best(lambda: G.lqr_design(nominal, lim, dt=0.1), 20) * 1e3:.2f} ms")
    print("LMI, 8 inertia vertices, cvxpy + Clarabel:", ms(lambda: lmi_design(verts, lim, decay_rate=0.1), 3))
    print(f"LMI, nominal only: {best(lambda: lmi_design([nominal], lim, decay_rate=0.1), 3) * 1e3:.1f} ms")
    g = pyramid_cluster(np.radians(54.7356), 1.0)
    J = np.asarray(cmg_jacobian(g, np.radians([-90, 0, 90, 0]) + 1e-3), float)
    b = np.array([0.3, 0.2, 0.1])
    Js, bs = ca.SX.sym("J", 3, 4), ca.SX.sym("b", 3)
    f = ca.Function("qp", [Js, bs], [qp_steering(Js, bs, rate_max=2.0)])
    print("steering QP per step, 40 FISTA iterations, numpy:", ms(lambda: qp_steering(J, b, rate_max=2.0), 50))
    print("steering QP per step, CasADi Function:", ms(lambda: f(J, b), 50), f"({f.n_instructions()} instructions)")
    print("steering QP per step, cvxpy + Clarabel:", ms(lambda: qp_steering_reference(J, b, rate_max=2.0), 5))
    optimal_slews(s)
    steering_closed_loop()
    magnetic_gains_file()


def _table(rows):
    print(
        f"  {'law':<44} {'slew [s]':>9} {'effort [rad^2/s]':>17} {'torque err RMS [mN m]':>22} "
        f"{'min m [-]':>9} {'peak rate [deg/s]':>18} {'solve [s]':>9}"
    )
    for r in rows:
        print(
            f"  {r['law']:<44} {r['slew_time_s']:9.3f} {r['effort_rad2_s']:17.3e} {r['torque_error_rms_mN_m']:22.2e} "
            f"{r['min_singularity']:9.3f} {r['max_rate_deg_s']:18.2f} {r.get('solve_s', float('nan')):9.2f}"
        )


def optimal_slews(s):
    """The shipped 30 deg slew about b3 and a 90 deg slew about b1, m_min = 0.5, 20 nodes, 4 RK4 sub-steps."""
    p30 = slew_problem_from_scenario(s, min_singularity=0.5)
    a = math.radians(90.0)
    p90 = dataclasses.replace(p30, q_target_BI=np.array([math.sin(a / 2), 0.0, 0.0, math.cos(a / 2)]))
    for label, p, effort in (("shipped slew, 30 deg about b3", p30, True), ("90 deg about b1", p90, False)):
        sr = singularity_robust_slew(p, s, duration_s=120.0)
        rows = [sr.row()]
        cases = [("time", p, {})] + ([("effort", p, {"duration_s": sr.slew_time_s})] if effort else [])
        if not effort:
            cases.append(("time", dataclasses.replace(p, min_singularity=0.0), {}))
        for obj, prob, kw in cases:
            o = solve_optimal_slew(prob, objective=obj, nodes=20, **kw)
            row = o.row()
            row["solve_s"] = o.solver["wall_time_s"]
            if prob.min_singularity == 0.0:
                row["law"] += ", no singularity bound"
            rows.append(row)
        print(f"optimal slew vs SR law, {label} (m_min = 0.5; SR: the scenario's law on the same model):")
        _table(rows)


def steering_closed_loop():
    """cmg_pyramid_slew (MEKF, gimbal speed loops, 10 Hz software) with [actuators.cmg] steering switched,
    from the shipped gimbal angles and from the pyramid's singular state."""
    for start in (None, [-90.0, 0.0, 90.0, 0.0]):
        _steering_case(start)


def _steering_case(start):
    from adcs_opt.scenario.loader import parse_scenario, scenario_text
    from adcs_opt.sim.engine import run
    from adcs_opt.sim.results import make_result

    where = "gimbals at 0" if start is None else f"gimbals at the singular state {start} deg"
    print(f"closed loop, cmg_pyramid_slew, steering switched, {where} (log at 0.1 s):")
    print(
        f"  {'steering':<20} {'within 0.5 deg from [s]':>24} {'final err [deg]':>15} {'min m [-]':>9} "
        f"{'peak rate [deg/s]':>18} {'torque err RMS [mN m]':>22} {'peak torque [mN m]':>19}"
    )
    for law in ("pseudo_inverse", "singularity_robust", "qp"):
        data = tomllib.loads(scenario_text("cmg_pyramid_slew"))
        data["simulation"]["log_period_s"] = 0.1
        data["actuators"]["cmg"]["steering"] = law
        if start is not None:
            data["actuators"]["cmg"]["initial_gimbal_angles_deg"] = start
        sc = parse_scenario(data, name=f"cmg_pyramid_slew_{law}")
        sim = build_simulation(sc)
        f = make_result(sim, run(sim)).frame
        t = f.index.to_numpy()
        err = np.degrees(f["pointing_error [rad]"].to_numpy())
        out = np.flatnonzero(err >= 0.5)
        settle = t[out[-1] + 1] if out.size else 0.0
        g = next(c for c in sc.built.components if c.name == "cmg").geometry
        d = f[[f"cmg.delta_{i} [rad]" for i in range(4)]].to_numpy()
        r = f[[f"alloc_cmg.delta_dot_cmd_{i} [rad/s]" for i in range(4)]].to_numpy()
        tau = f[[f"ctrl.tau_B_{x} [N m]" for x in "xyz"]].to_numpy()
        delivered = np.stack([-np.asarray(cmg_jacobian(g, d[k]), float) @ r[k] for k in range(t.size)])
        terr = np.linalg.norm(tau - delivered, axis=1)
        print(
            f"  {law:<20} {settle:24.1f} {err[-1]:15.4f} {f['alloc_cmg.singularity [-]'].min():9.3f} "
            f"{np.degrees(np.abs(r).max()):18.2f} {1e3 * np.sqrt(np.mean(terr**2)):22.2e} "
            f"{1e3 * np.abs(tau).max():19.3f}"
        )


def magnetic_gains_file():
    from adcs_opt.scenario.loader import load_scenario as load
    from adcs_opt.scenario.loader import scenario_text
    from adcs_opt.sim.engine import run
    from adcs_opt.sim.results import make_result
    from adcs_opt.synthesis.synth import synthesize, write_gains

    t0 = time.perf_counter()
    r = synthesize(load("orcasat"), "magnetic", simulate=False)
    t_synth = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        write_gains(r, Path(d) / "gains.toml")
        law = 'law = "magnetic_lqr"'
        text = scenario_text("orcasat").replace(law, law + '\ngains_file = "gains.toml"', 1)
        (Path(d) / "orcasat_synth.toml").write_text(text)
        sim = build_simulation(load(Path(d) / "orcasat_synth.toml"))
        row = make_result(sim, run(sim)).summary.iloc[0]
    print(
        f"synth magnetic on orcasat: {t_synth:.1f} s; flown from the gains file (three orbits): nominal from "
        f"{row['nominal_from_s']:.0f} s, mean pointing error {row['mean_pointing_error_deg']:.2f} deg "
        f"(p95 {row['p95_pointing_error_deg']:.2f} deg), averaged spectral radius "
        f"{r.linear_check['averaged_discrete_spectral_radius']:.6f}"
    )


if __name__ == "__main__":
    main()
