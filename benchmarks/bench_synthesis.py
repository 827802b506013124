"""Synthesis timings on the cmg_pyramid_slew scenario: linearisation, LQR, LMI over the inertia
vertices, the QP steering law per step (numpy, and CasADi's compiled Function), best of N.

    python benchmarks/bench_synthesis.py
"""

from __future__ import annotations

import math
import time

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


if __name__ == "__main__":
    main()
