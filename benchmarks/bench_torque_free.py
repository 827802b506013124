"""Benchmark: torque-free ORCASat rigid body, one orbit at the 0.1 s RK4 step, engine vs scipy's solve_ivp.

Run: ``python benchmarks/bench_torque_free.py``. Prints the real-time factor (simulated / wall time) of

* the engine (``adcs_opt.sim.engine.run``, the compiled loop: one native call per chunk) on the scenario's
  rigid body alone (inertia, initial attitude and rates; no environment models, no on-board software),
  on-board period 1 s, logging at 1 s;
* the baseline: ``scipy.integrate.solve_ivp`` (RK45, rtol 1e-9, atol 1e-12) on a numpy right-hand side made
  of the same model functions (``quat_kinematics`` + ``angular_acceleration`` evaluated on numpy arrays);

and the final-state differences against each other and against a tight DOP853 reference, so that the speed
comparison is at equal (or known) accuracy. Build and compile time are excluded from the timings and printed.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_ivp

from adcs_opt.models.attitude import quat_kinematics
from adcs_opt.models.dynamics import angular_acceleration


def numpy_rhs(J_B: np.ndarray):
    """Right-hand side ``f(t, x)`` of the torque-free rigid body from the package's model functions."""
    tau0 = np.zeros(3)

    def f(t, x):
        q, w = x[0:4], x[4:7]
        return np.concatenate([quat_kinematics(q, w), angular_acceleration(w, J_B, tau_ext_B=tau0)])

    return f


def best_of(fn, repeats):
    """Smallest wall time of ``repeats`` calls [s], and the last result."""
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def quat_distance(a, b):
    """|q_a - q_b| up to the sign ambiguity of quaternions."""
    return min(np.linalg.norm(a - b), np.linalg.norm(a + b))


ORBIT_S = 5554.0


def main() -> None:
    import tomllib

    from adcs_opt.scenario import parse_scenario, scenario_text
    from adcs_opt.sim.engine import run
    from adcs_opt.sim.setup import build_simulation

    data = tomllib.loads(scenario_text("orcasat"))
    # Torque-free: the rigid body of the scenario only (its model sections are left out on purpose).
    data = {k: data[k] for k in ("simulation", "orbit", "spacecraft", "initial_state")}
    data["simulation"].update(duration_s=ORBIT_S, obc_period_s=1.0, log_period_s=1.0)
    scenario = parse_scenario(data, name="torque_free")
    sim = build_simulation(scenario)
    J = scenario.spacecraft.inertia_B
    x0 = sim.plant.x0
    n = int(round(ORBIT_S / sim.step_s))
    print(
        f"ORCASat torque-free rigid body: J = diag{np.diag(J).tolist()} kg m^2, w0 = {x0[4:7].tolist()} rad/s, "
        f"{ORBIT_S:.0f} s at h = {sim.step_s} s ({n} RK4 steps)"
    )
    t0 = time.perf_counter()
    run(sim, duration_s=10.0)  # compile (or load from the cache) outside the timing
    compile_s = time.perf_counter() - t0
    best = np.inf
    for _ in range(5):
        raw = run(sim)
        best = min(best, raw.wall_time_s)
    x_eng = raw.rows[-1, : sim.plant.nx]

    rhs = numpy_rhs(J)
    wall_ivp, sol = best_of(lambda: solve_ivp(rhs, (0.0, ORBIT_S), x0, method="RK45", rtol=1e-9, atol=1e-12), 1)
    x_ivp = sol.y[:, -1]
    ref = solve_ivp(rhs, (0.0, ORBIT_S), x0, method="DOP853", rtol=1e-13, atol=1e-15).y[:, -1]
    rtf_eng, rtf_ivp = ORBIT_S / best, ORBIT_S / wall_ivp
    print()
    print(f"{'path':52s} {'wall [s]':>10s} {'real-time x':>12s} {'vs solve_ivp':>13s}")
    print(f"{'engine: compiled loop (run)':52s} {best:10.4f} {rtf_eng:12.0f} {rtf_eng / rtf_ivp:12.1f}x")
    print(
        f"{'solve_ivp RK45 rtol 1e-9 atol 1e-12 (numpy rhs)':52s} {wall_ivp:10.4f} {rtf_ivp:12.0f} "
        f"{1.0:12.1f}x   ({sol.nfev} rhs evaluations)"
    )
    print(f"build + compile (excluded; cached on disk after the first run): {compile_s:.2f} s")
    print()
    print("final-state differences after one orbit  (|dq| up to sign, |dw| [rad/s])")
    for name, a, b in [
        ("engine vs solve_ivp RK45", x_eng, x_ivp),
        ("engine vs DOP853 reference", x_eng, ref),
        ("solve_ivp RK45 vs DOP853 reference", x_ivp, ref),
    ]:
        print(f"  {name:38s} |dq| = {quat_distance(a[:4], b[:4]):.2e}   |dw| = {np.linalg.norm(a[4:7] - b[4:7]):.2e}")


if __name__ == "__main__":
    main()
