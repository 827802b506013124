"""Closed-loop ORCASat simulation speed: the compiled loop against the per-tick reference path.

The shipped ORCASat scenario (IGRF-14, sun, eclipse, four disturbance torques, magnetorquers and the Y
wheel, magnetometer + fine and coarse sun sensors + gyro, TRIAD + MEKF at 10 Hz, logging at 1 Hz):

* the loop (one core) with ``--engine compiled`` (real-time factor of the loop, as summary.json reports
  it, build and compile apart): the shipped three-orbit run once as a fresh run (its environment knots
  computed in the loop) and best of ``repeats`` with the knots reused (as campaign runs do), and one
  orbit best of ``repeats`` (the headline figure); the per-tick reference path over ``reference_s``;
  their ratio, and the largest difference of their logged rows over that span (same seed, same noise);
* the whole command: ``adcs-opt simulate orcasat`` wall time, with and without plots (subprocess);
* memory: peak RSS of a 10-orbit ``adcs-opt simulate orcasat --no-plots`` (subprocess; the orbital
  period from the initial state by vis-viva).

    python benchmarks/bench_closed_loop.py [reference_s] [repeats]
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

from adcs_opt.scenario import load_scenario
from adcs_opt.sim.engine import run
from adcs_opt.sim.setup import build_simulation


def _command(args: list[str]) -> tuple[float, float]:
    """Wall time [s] and peak RSS [MB] of ``adcs-opt ARGS`` in a child process."""
    code = (
        "import resource, sys, time\n"
        "from adcs_opt.cli import main\n"
        "t0 = time.perf_counter()\n"
        f"rc = main({args!r})\n"
        "wall = time.perf_counter() - t0\n"
        "print('BENCH', rc, wall, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    line = next(x for x in out.stdout.splitlines() if x.startswith("BENCH"))
    _, rc, wall, rss = line.split()
    if rc != "0":
        raise SystemExit(f"adcs-opt {' '.join(args)} exited {rc}: {out.stderr[-500:]}")
    return float(wall), float(rss)


def _orbit_period_s(sim) -> float:
    """Keplerian period of the initial orbit state (vis-viva) [s]."""
    from adcs_opt.conventions import MU_EARTH_M3_S2 as MU_EARTH

    r, v = np.linalg.norm(sim.r0_I), np.linalg.norm(sim.v0_I)
    a = 1.0 / (2.0 / r - v * v / MU_EARTH)
    return 2.0 * np.pi * np.sqrt(a**3 / MU_EARTH)


def main(reference_s: float = 600.0, repeats: int = 5) -> None:
    sc = load_scenario("orcasat")
    sim = build_simulation(sc)
    orbit_s = _orbit_period_s(sim)
    run(sim, duration_s=1.0)  # compile (or load from the cache) outside the timing
    first = run(sim)  # the environment knots of the run are computed inside this loop
    warm = min((run(sim) for _ in range(repeats)), key=lambda r: r.wall_time_s)
    one = min((run(sim, duration_s=orbit_s) for _ in range(repeats)), key=lambda r: r.wall_time_s)
    ref_c = run(sim, duration_s=reference_s)
    ref = run(sim, duration_s=reference_s, engine="reference")
    for raw in (first, warm, one, ref_c, ref):
        if raw.error:
            raise SystemExit(f"run failed: {raw.error}")
    rtf_r = ref.t_s[-1] / ref.wall_time_s
    scale = np.maximum(1.0, np.nanmax(np.abs(ref.rows), axis=0))
    diff = np.nanmax(np.where(np.isnan(ref.rows), 0.0, np.abs(ref_c.rows - ref.rows)) / scale)
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.python_implementation()} "
        f"{platform.python_version()}; {time.strftime('%Y-%m-%d')}; load average {os.getloadavg()[0]:.2f}"
    )
    print(f"ORCASat closed loop, step {sim.step_s} s, OBC {sim.obc_period_s} s, log {sim.log_period_s} s, one core")
    print(f"{'path':62s} {'simulated [s]':>13s} {'loop wall [s]':>13s} {'real-time x':>12s}")
    rows = [
        ("compiled loop, shipped run, first (environment knots computed)", first),
        (f"compiled loop, shipped run, knots reused (best of {repeats})", warm),
        (f"compiled loop, one orbit, knots reused (best of {repeats})", one),
        ("reference per-tick path", ref),
    ]
    for label, r in rows:
        print(f"{label:62s} {r.t_s[-1]:13.0f} {r.wall_time_s:13.3f} {r.t_s[-1] / r.wall_time_s:12.0f}")
    print(
        f"compiled (first) / reference: {first.t_s[-1] / first.wall_time_s / rtf_r:.0f}x; "
        f"build + compile (cached) {first.build_time_s:.2f} s"
    )
    print(
        f"largest difference of the logged rows over {reference_s:.0f} s (relative to each column's scale): {diff:.1e}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        w_np, rss1 = _command(["simulate", "orcasat", "--quiet", "--no-plots", "--out", f"{tmp}/a"])
        w_p, _ = _command(["simulate", "orcasat", "--quiet", "--out", f"{tmp}/b"])
        w10, rss10 = _command(
            [
                "simulate",
                "orcasat",
                "--quiet",
                "--no-plots",
                "--duration",
                str(round(10 * orbit_s)),
                "--out",
                f"{tmp}/c",
            ]
        )
    print(
        f"whole command 'adcs-opt simulate orcasat': {w_p:.2f} s with plots, {w_np:.2f} s with --no-plots "
        f"(peak RSS {rss1:.0f} MB)"
    )
    print(f"10 orbits ({10 * orbit_s:.0f} s) --no-plots: {w10:.2f} s, peak RSS {rss10:.0f} MB")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 600.0, int(sys.argv[2]) if len(sys.argv) > 2 else 5)
