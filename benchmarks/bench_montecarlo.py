"""Monte Carlo campaign speed: serial vs a 2-worker LocalCluster, same runs, same rows.

The shipped ORCASat scenario (one orbit by default) with the dispersion table of the README's
"Monte Carlo campaigns" section appended (initial rates and attitude, inertia, gyro turn-on bias,
per-run noise seeds; with ``--magnetometer-bias`` also the magnetometer bias, which makes every run
compile its own closed loop), run as a campaign three times: in-process (``workers=1``), on a
``distributed.LocalCluster`` of ``--workers`` single-threaded processes, and with the default execution
(chosen by measurement: :func:`adcs_opt.sim.montecarlo.cluster_pays`). Prints, side by side, the
aggregate real-time factor of each (total simulated time over the campaign's wall time: from its
start, cluster start-up included, to its last finished run), the time to the summary (shut-down
included), their ratio, the split of a run's wall time between the engine and the rest
(build, summary), the peak resident memory of the campaign (the process tree: this process and its
dask workers, sampled every 0.1 s), and checks that both executions give identical rows.

    python benchmarks/bench_montecarlo.py [--runs 32] [--duration S] [--workers 2] [--batch-size K]
                                          [--magnetometer-bias]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import threading
from pathlib import Path

import numpy as np
import psutil

from adcs_opt.conventions import MU_EARTH_M3_S2
from adcs_opt.models.orbit import orbital_period
from adcs_opt.scenario import load_scenario, scenario_text
from adcs_opt.sim import montecarlo as mc
from adcs_opt.sim.engine import run
from adcs_opt.sim.setup import build_simulation

DISPERSIONS = """
[montecarlo]
seed = 2026

[montecarlo.initial_rate_deg_s]
distribution = "normal"
sigma = 2.0

[montecarlo.initial_attitude_deg]
distribution = "truncated_normal"
sigma = 10.0
bounds = [-30.0, 30.0]

[montecarlo.inertia_fraction]
distribution = "uniform"
bounds = [-0.05, 0.05]

[montecarlo.gyro_bias_deg_s]
distribution = "normal"
sigma = 0.1
"""
#: With --magnetometer-bias: this dispersion changes constants of the compiled loop (one compile per run).
MAGNETOMETER_BIAS = """
[montecarlo.magnetometer_bias_nT]
distribution = "normal"
sigma = 200.0
"""


class PeakRSS:
    """Peak resident set size [bytes] of this process and all its descendants, sampled in a thread."""

    def __init__(self, period_s: float = 0.1):
        self.period_s, self.peak_tree, self.peak_one = period_s, 0, 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._sample, daemon=True)

    def _sample(self) -> None:
        me = psutil.Process()
        while not self._stop.is_set():
            rss = []
            for p in [me, *me.children(recursive=True)]:
                try:
                    rss.append(p.memory_info().rss)
                except psutil.Error:  # a process that ended between listing and sampling
                    pass
            self.peak_tree = max(self.peak_tree, sum(rss))
            self.peak_one = max(self.peak_one, max(rss, default=0))
            self._stop.wait(self.period_s)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=32)
    ap.add_argument("--duration", type=float, default=None, help="simulated time per run [s] (default: one orbit)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--batch-size", type=int, default=None, help="runs per dask task (default: chosen by measurement)")
    ap.add_argument("--magnetometer-bias", action="store_true", help="also disperse the magnetometer bias")
    args = ap.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "orcasat_mc.toml"
        table = DISPERSIONS + (MAGNETOMETER_BIAS if args.magnetometer_bias else "")
        path.write_text(scenario_text("orcasat") + table, encoding="utf-8")
        scenario = load_scenario(path)
        if args.duration is None:  # one Keplerian orbit of the initial state (vis-viva)
            first = build_simulation(scenario)
            r, v = np.linalg.norm(first.r0_I), np.linalg.norm(first.v0_I)
            args.duration = float(round(orbital_period(1.0 / (2.0 / r - v * v / MU_EARTH_M3_S2))))
        # Outside every timing, so that the three start equal: the nominal closed loop compiled (or loaded
        # from the cache) by one nominal run, and a short campaign in this process and one on a cluster
        # (the imports of the row writer, the summary and dask, the shared build that later campaigns of
        # this process reuse).
        nominal = build_simulation(mc.with_duration(scenario, args.duration))
        run(nominal)
        mc.run_campaign(scenario, 2, Path(tmp) / "warm-up", workers=1, duration_s=args.duration)
        mc.run_campaign(scenario, 3, Path(tmp) / "warm-up-cluster", workers=args.workers, duration_s=args.duration)
        results = {}
        executions = (("serial", 1), (f"LocalCluster({args.workers})", args.workers), ("default (measured)", None))
        for label, workers in executions:
            with PeakRSS() as mem:
                res = mc.run_campaign(
                    scenario,
                    args.runs,
                    Path(tmp) / label,
                    workers=workers,
                    duration_s=args.duration,
                    batch_size=args.batch_size,
                )
            results[label] = (res, mem)

    dur = next(iter(results.values()))[0].frame["simulated_s"].iloc[0]
    extra = " + magnetometer bias" if args.magnetometer_bias else ""
    print(f"Monte Carlo, ORCASat + dispersions{extra}: {args.runs} runs of {dur:.0f} s, {args.workers} workers")
    print(
        f"{'execution':<18} {'wall [s]':>9} {'aggregate RTF':>14} {'to summary [s]':>15} {'failed':>7} "
        f"{'peak RSS tree [MB]':>19}"
    )
    for label, (res, mem) in results.items():
        s = res.summary
        print(
            f"{label:<18} {s['campaign_wall_time_s']:9.2f} {s['aggregate_real_time_factor']:13.0f}x "
            f"{s['last_session_to_summary_s']:15.2f} "
            f"{s['failed']:7d} {mem.peak_tree / 1e6:19.0f}"
        )
    (serial, _), (cluster, _), (default, _) = results.values()
    print(f"default execution chose: {default.summary['mode']}")
    ratio = cluster.summary["aggregate_real_time_factor"] / serial.summary["aggregate_real_time_factor"]
    print(f"ratio LocalCluster / serial: {ratio:.2f}")
    f = serial.frame
    engine, total = f["wall_time_s"].mean(), f["run_wall_time_s"].mean()
    print(
        f"per run (serial): {total:.3f} s, of which engine {engine:.3f} s ({engine / total:.0%}) and "
        f"build + summary {total - engine:.3f} s; LocalCluster overhead (start-up, pilot run, idle workers) "
        f"{cluster.summary['campaign_wall_time_s'] - cluster.frame['run_wall_time_s'].sum() / args.workers:.1f} s"
    )
    print(
        f"per run (LocalCluster): {cluster.frame['run_wall_time_s'].mean():.3f} s, of which engine "
        f"{cluster.frame['wall_time_s'].mean():.3f} s (longer than serial when other work shares the cores); "
        f"load average at the end {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores"
    )
    drop = [c for c in f if mc.is_timing_column(c)]
    same = all(serial.frame.drop(columns=drop).equals(r.frame.drop(columns=drop)) for r in (cluster, default))
    print(f"identical rows serial vs LocalCluster vs default: {same}")
    cs = cluster.summary
    print(f"dask task overhead {cs['task_overhead_s'] * 1e3:.1f} ms; runs per task used: {cs['batch_sizes']}")
    m = serial.summary["metrics"].get("mean_estimation_error_deg")
    if m:
        print(f"mean estimation error over the runs: mean {m['mean']:.3f} deg, std {m['std']:.3f}, p95 {m['p95']:.3f}")


if __name__ == "__main__":
    main()
