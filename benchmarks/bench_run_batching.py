"""Campaign runs one at a time vs K runs in lockstep inside one native call: measure and choose.

A campaign's runs share the orbit, so they share the environment knots: K runs can advance tick by
tick inside one native call (the tick Functions called for each run in turn, the environment
interpolated once per tick for all K; what a CasADi ``map`` over runs would do), instead of one run
after another (:class:`adcs_opt.sim.native_loop.NativeLoop`, the campaign's way). This benchmark builds
the shipped ORCASat loop, appends a lockstep entry to the same driver (the same knot interpolation and
noise schedule), runs K dispersed runs (their own initial rates and noise streams) over one chunk both
ways, checks that every run's rows and final state are identical, and prints the best of ``--repeats``
passes, interleaved, with the ratio.

    python benchmarks/bench_run_batching.py [--runs 2 4 8] [--seconds 900] [--repeats 7]
"""

from __future__ import annotations

import argparse
import ctypes
import datetime as dt
import os
import platform
import time

import numpy as np

from adcs_opt.scenario import load_scenario
from adcs_opt.sim import engine
from adcs_opt.sim.compile import NATIVE_CFLAGS, _shared_library
from adcs_opt.sim.native_loop import NativeLoop, driver_fields, driver_source
from adcs_opt.sim.setup import build_simulation

MAX_RUNS = 16

# K runs per tick: the environment once, then each run's tick (its own state, noise and rows).
LOCKSTEP = r"""
CASADI_SYMBOL_EXPORT int loop_lockstep(casadi_int nb, const casadi_real* acc0, const casadi_real* knots,
    casadi_int g0, casadi_int P, casadi_real h_knot, const casadi_real* const* noise_b, const casadi_real* p,
    casadi_int n_rows, casadi_int log_every, casadi_real* acc_out, casadi_real* rows, casadi_int* iw,
    casadi_real* w) {{
  casadi_real env3[3 * {n_env}];
  const casadi_real* arg[{sz_arg}];
  casadi_real* res[{sz_res}];
  casadi_real a0[{max_runs}][{n_acc}], a1[{n_acc}], nz[{n_noise_decl}];
  const casadi_real* noise[{max_runs}];
  casadi_int phase[{n_noise_decl}];
  casadi_int r, j, i, st, b, k = 0;
  if (nb > {max_runs}) return 2;
  for (b = 0; b < nb; ++b) {{
    for (i = 0; i < {n_acc}; ++i) a0[b][i] = acc0[b * {n_acc} + i];
    noise[b] = noise_b[b];
  }}
  for (i = 0; i < {n_noise}; ++i) phase[i] = ((casadi_int)acc0[0]) % loop_chunk_noise_ratio[i];
  for (r = 0; r < n_rows; ++r) {{
    for (j = 0; j < log_every; ++j, ++k) {{
      for (st = 0; st < 3; ++st) loop_chunk_env_at(knots, g0 + 2 * k + st, P, h_knot, env3 + st * {n_env});
      for (b = 0; b < nb; ++b) {{
        for (i = 0; i < {n_noise}; ++i) nz[i] = phase[i] == 0 ? *noise[b]++ : 0.0;
        arg[0] = a0[b];
        arg[1] = env3;
        arg[2] = nz;
        arg[3] = p;
        res[0] = a1;
        if (j == 0) {{
          res[1] = rows + (b * n_rows + r) * {n_row};
          if ({logged}(arg, res, iw, w, 0)) return 1;
        }} else {{
          if ({plain}(arg, res, iw, w, 0)) return 1;
        }}
        for (i = 0; i < {n_acc}; ++i) a0[b][i] = a1[i];
      }}
      for (i = 0; i < {n_noise}; ++i) phase[i] = phase[i] + 1 == loop_chunk_noise_ratio[i] ? 0 : phase[i] + 1;
    }}
  }}
  for (b = 0; b < nb; ++b)
    for (i = 0; i < {n_acc}; ++i) acc_out[b * {n_acc} + i] = a0[b][i];
  return 0;
}}
"""


def _ptr(a):
    return ctypes.c_void_p(a.ctypes.data)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, nargs="+", default=[2, 4, 8], help=f"runs per native call (<= {MAX_RUNS})")
    ap.add_argument("--seconds", type=float, default=900.0, help="simulated time of the chunk [s]")
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    if max(args.runs) > MAX_RUNS or min(args.runs) < 1:
        ap.error(f"--runs: each between 1 and {MAX_RUNS}")

    sim = build_simulation(load_scenario("orcasat"))
    loop = sim.loop()
    plain, logged = loop.tick_functions()
    stream = loop.noise_stream
    single = NativeLoop(plain, logged, stream)
    sizes = {**driver_fields(plain, logged, stream.ratio), "max_runs": MAX_RUNS}
    source = driver_source(plain, logged, stream.ratio) + LOCKSTEP.format(**sizes)
    lockstep = ctypes.CDLL(str(_shared_library(logged, NATIVE_CFLAGS, extra=(plain,), extra_source=source)))
    lockstep.loop_lockstep.restype = ctypes.c_int
    iw = np.zeros(max(plain.sz_iw(), logged.sz_iw(), 1), dtype=np.int64)
    w = np.zeros(max(plain.sz_w(), logged.sz_w(), 1))

    T = sim.obc_period_s
    log_every = max(1, int(round(sim.log_period_s / T)))
    rows = max(1, int(round(args.seconds / (T * log_every))))
    ticks = rows * log_every
    env = engine.environment_source(sim)
    knots, g0, per_knot = env.knot_rows((sim.step_s / 2) * np.arange(2 * ticks + 1))
    knots = np.ascontiguousarray(knots)
    n_acc, n_row = sizes["n_acc"], sizes["n_row"]
    omega = slice(1 + 4, 1 + 7)  # the plant state after the tick counter: q_BI (4), then omega_BI_B

    print(f"run batching benchmark, {dt.date.today()}, {platform.machine()}, {os.cpu_count()} cores")
    print(f"  ORCASat loop, {ticks} ticks ({ticks * T:.0f} s) per run, best of {args.repeats} interleaved passes")
    print(f"{'runs':>5} {'one at a time [ms]':>19} {'lockstep [ms]':>14} {'lockstep / one at a time':>25}  rows")
    for K in args.runs:
        accs, noises = [], []
        for b in range(K):
            rng = np.random.default_rng(1000 + b)
            acc = engine._initial_accumulator(sim, loop, rng)
            acc[omega] += np.deg2rad(0.5) * rng.standard_normal(3)
            accs.append(acc)
            noises.append(stream.draw(rng, 0, ticks))

        def one_at_a_time(accs=accs, noises=noises, K=K):
            return [
                single.from_knots(accs[b], knots, g0, per_knot, env.step_s, noises[b], sim.plant.p0, rows, log_every)
                for b in range(K)
            ]

        def in_lockstep(accs=accs, noises=noises, K=K):
            acc0, acc_out = np.concatenate(accs), np.empty(K * n_acc)
            out = np.empty(K * rows * n_row)
            status = lockstep.loop_lockstep(
                ctypes.c_longlong(K),
                _ptr(acc0),
                _ptr(knots),
                ctypes.c_longlong(g0),
                ctypes.c_longlong(per_knot),
                ctypes.c_double(env.step_s),
                (ctypes.c_void_p * K)(*[n.ctypes.data for n in noises]),
                _ptr(sim.plant.p0),
                ctypes.c_longlong(rows),
                ctypes.c_longlong(log_every),
                _ptr(acc_out),
                _ptr(out),
                _ptr(iw),
                _ptr(w),
            )
            if status != 0:
                raise RuntimeError(f"lockstep loop returned {status}")
            return acc_out.reshape(K, n_acc), out.reshape(K, rows, n_row)

        ref = one_at_a_time()
        acc_b, rows_b = in_lockstep()
        same = all(np.array_equal(ref[b][0], acc_b[b]) and np.array_equal(ref[b][1].T, rows_b[b]) for b in range(K))
        best = {"one": np.inf, "lockstep": np.inf}
        for _ in range(args.repeats):
            for name, fn in (("one", one_at_a_time), ("lockstep", in_lockstep)):
                t0 = time.perf_counter()
                fn()
                best[name] = min(best[name], time.perf_counter() - t0)
        print(
            f"{K:5d} {best['one'] * 1e3:19.1f} {best['lockstep'] * 1e3:14.1f} "
            f"{best['one'] / best['lockstep']:24.2f}x  {'identical' if same else 'DIFFERENT'}"
        )
    print("(ratio > 1: lockstep faster)")


if __name__ == "__main__":
    main()
