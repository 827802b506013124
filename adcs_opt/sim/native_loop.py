"""The compiled closed loop: the tick Functions in generated C and a fixed C driver that loops them.

CasADi generates the C of one tick (:meth:`adcs_opt.sim.loop.ClosedLoop.tick_functions`: a plain tick
and a logged tick); the driver below, appended to the same file, runs ``n_rows x log_every`` ticks
with the row count as a run-time argument. So the library holds one tick and a loop, its size does
not depend on the chunk or run length, one library serves every duration, and Python calls native
code once per chunk. The driver allocates nothing: the work arrays come from the caller.
"""

from __future__ import annotations

import ctypes

import casadi as ca
import numpy as np

from adcs_opt.models.context import ENV_SIZE, ENV_SLICES
from adcs_opt.sim.compile import NATIVE_CFLAGS, CompilationError, _shared_library
from adcs_opt.sim.noise import NoiseStream

# The knot interpolation in the driver takes position and velocity as the first six fields.
if (ENV_SLICES["r_I"], ENV_SLICES["v_I"]) != (slice(0, 3), slice(3, 6)):
    raise ImportError("the native loop's knot interpolation expects r_I, v_I as the first environment fields")

_DRIVER = r"""

/* The environment at half-step g of a chunk from the knot rows (K x {n_env}, one knot every P half
   steps of the grid, h_knot seconds apart): the knot itself where g falls on one, else linear in the
   fields and cubic Hermite in position (r) and velocity (v), the operations of
   adcs_opt.sim.environment_knots in their order (the same doubles). */
static void {name}_env_at(const casadi_real* knots, casadi_int g, casadi_int P, casadi_real h_knot,
    casadi_real* e) {{
  casadi_int j = g / P, m = g % P, c;
  const casadi_real* a = knots + j * {n_env};
  const casadi_real* b = a + {n_env};
  casadi_real s, s2, s3, b0, b1, b2, b3, d0, d1, d2, d3;
  if (m == 0) {{
    for (c = 0; c < {n_env}; ++c) e[c] = a[c];
    return;
  }}
  s = (casadi_real)m / (casadi_real)P;
  for (c = 6; c < {n_env}; ++c) e[c] = a[c] * (1.0 - s) + b[c] * s;
  s2 = s * s;
  s3 = s * s * s;
  b0 = 2 * s3 - 3 * s2 + 1;
  b1 = (s3 - 2 * s2 + s) * h_knot;
  b2 = -2 * s3 + 3 * s2;
  b3 = (s3 - s2) * h_knot;
  d0 = (6 * s2 - 6 * s) / h_knot;
  d1 = 3 * s2 - 4 * s + 1;
  d2 = (-6 * s2 + 6 * s) / h_knot;
  d3 = 3 * s2 - 2 * s;
  for (c = 0; c < 3; ++c) {{
    e[c] = b0 * a[c] + b1 * a[3 + c] + b2 * b[c] + b3 * b[3 + c];
    e[3 + c] = d0 * a[c] + d1 * a[3 + c] + d2 * b[c] + d3 * b[3 + c];
  }}
}}

/* Noise entry i is drawn on the ticks k with k % ratio[i] == 0 (adcs_opt.sim.noise.NoiseStream). */
static const casadi_int {name}_noise_ratio[{n_noise_decl}] = {{{noise_ratio}}};

/* Closed-loop chunk: row r is the logged tick r * log_every; acc is copied between ticks. Tick k's
   environment: with knots, interpolated here (one RK4 step per tick: half steps g0 + 2 k, + 1, + 2);
   else read at e3s + k * e3s_stride (the stage columns one after the other, stride n_e3s, or
   overlapping windows of the half-step grid). noise holds the chunk's draws, tick after tick the
   entries due on that tick (absolute tick acc0[0] + k); the others are 0. */
CASADI_SYMBOL_EXPORT int {name}(const casadi_real* acc0, const casadi_real* e3s, casadi_int e3s_stride,
    const casadi_real* knots, casadi_int g0, casadi_int P, casadi_real h_knot, const casadi_real* noise,
    const casadi_real* p, casadi_int n_rows, casadi_int log_every, casadi_real* acc_out, casadi_real* rows,
    casadi_int* iw, casadi_real* w) {{
  casadi_real env3[3 * {n_env}];
  const casadi_real* arg[{sz_arg}];
  casadi_real* res[{sz_res}];
  casadi_real a0[{n_acc}], a1[{n_acc}], nz[{n_noise_decl}];
  casadi_int phase[{n_noise_decl}];
  casadi_int r, j, i, st, k = 0;
  for (i = 0; i < {n_acc}; ++i) a0[i] = acc0[i];
  /* Countdown to each entry's next draw: no division per tick. */
  for (i = 0; i < {n_noise}; ++i) phase[i] = ((casadi_int)acc0[0]) % {name}_noise_ratio[i];
  for (r = 0; r < n_rows; ++r) {{
    for (j = 0; j < log_every; ++j, ++k) {{
      if (knots) {{
        for (st = 0; st < 3; ++st) {name}_env_at(knots, g0 + 2 * k + st, P, h_knot, env3 + st * {n_env});
        arg[1] = env3;
      }} else {{
        arg[1] = e3s + k * e3s_stride;
      }}
      arg[0] = a0;
      for (i = 0; i < {n_noise}; ++i) {{
        nz[i] = phase[i] == 0 ? *noise++ : 0.0;
        phase[i] = phase[i] + 1 == {name}_noise_ratio[i] ? 0 : phase[i] + 1;
      }}
      arg[2] = nz;
      arg[3] = p;
      res[0] = a1;
      if (j == 0) {{
        res[1] = rows + r * {n_row};
        if ({logged}(arg, res, iw, w, 0)) return 1;
      }} else {{
        if ({plain}(arg, res, iw, w, 0)) return 1;
      }}
      for (i = 0; i < {n_acc}; ++i) a0[i] = a1[i];
    }}
  }}
  for (i = 0; i < {n_acc}; ++i) acc_out[i] = a0[i];
  return 0;
}}

"""


def driver_fields(plain: ca.Function, logged: ca.Function, noise_ratio, *, name: str = "loop_chunk") -> dict:
    """The sizes and names the driver's C text is formatted with (also for drivers written beside it)."""
    ratio = [int(r) for r in noise_ratio]
    if len(ratio) != logged.size1_in(2) or min(ratio, default=1) < 1:
        raise ValueError(f"driver_source: noise_ratio {ratio} for {logged.size1_in(2)} noise entries")
    return {
        "noise_ratio": ", ".join(map(str, ratio)) or "1",
        "n_noise_decl": max(1, len(ratio)),
        "name": name,
        "plain": plain.name(),
        "logged": logged.name(),
        "sz_arg": max(plain.sz_arg(), logged.sz_arg()),
        "sz_res": max(plain.sz_res(), logged.sz_res()),
        "n_acc": logged.size1_in(0),
        "n_e3s": logged.size1_in(1),
        "n_noise": logged.size1_in(2),
        "n_row": logged.size1_out(1),
        "n_env": ENV_SIZE,
    }


def driver_source(plain: ca.Function, logged: ca.Function, noise_ratio, *, name: str = "loop_chunk") -> str:
    """C text of the chunk driver for the tick Functions ``plain`` and ``logged`` (same inputs), the
    noise entry ``i`` drawn every ``noise_ratio[i]`` ticks."""
    return _DRIVER.format(**driver_fields(plain, logged, noise_ratio, name=name))


class NativeLoop:
    """``(acc0, e3s, noise, p, rows, log_every) -> (acc_end, rows (n_row, rows))`` in one native call.

    ``noise`` is the chunk's flat draw stream of ``noise_stream`` (:class:`adcs_opt.sim.noise.NoiseStream`)
    from the accumulator's tick ``acc0[0]``; the loop scatters it into each tick's noise vector."""

    def __init__(
        self, plain: ca.Function, logged: ca.Function, noise_stream: NoiseStream, *, opt_level: str = NATIVE_CFLAGS
    ):
        self.n_acc, self.n_e3s = logged.size1_in(0), logged.size1_in(1)
        self.n_noise, self.n_p, self.n_row = logged.size1_in(2), logged.size1_in(3), logged.size1_out(1)
        self.noise_stream = noise_stream
        source = driver_source(plain, logged, noise_stream.ratio)
        so = _shared_library(logged, opt_level, extra=(plain,), extra_source=source)
        self.library = so
        self._lib = ctypes.CDLL(str(so))
        for f in (plain, logged):
            incref = getattr(self._lib, f"{f.name()}_incref", None)
            if incref is not None:
                incref()
        self._entry = self._lib.loop_chunk
        self._entry.restype = ctypes.c_int
        self._iw = np.zeros(max(plain.sz_iw(), logged.sz_iw(), 1), dtype=np.int64)
        self._w = np.zeros(max(plain.sz_w(), logged.sz_w(), 1), dtype=np.float64)

    def __call__(self, acc0, e3s, noise, p, rows: int, log_every: int, *, e3s_stride: int | None = None):
        """``e3s``: the ``(n_e3s, ticks)`` stage columns, or with ``e3s_stride`` a flat buffer whose
        tick ``k`` starts at ``k * e3s_stride`` (:func:`adcs_opt.sim.integrators.environment_windows`)."""
        ticks = rows * log_every
        if e3s_stride is None:
            e3s = np.asfortranarray(e3s, dtype=np.float64)
            e3s_stride, e3s_need = self.n_e3s, self.n_e3s * ticks
        else:
            e3s = np.ascontiguousarray(e3s, dtype=np.float64).ravel()
            e3s_need = (ticks - 1) * int(e3s_stride) + self.n_e3s
        if e3s.size < e3s_need:
            raise ValueError(f"NativeLoop: e3s has {e3s.size} values, needs {e3s_need}")
        return self._run(acc0, (e3s, int(e3s_stride), None, 0, 1, 1.0), noise, p, rows, log_every)

    def from_knots(
        self, acc0, knots, g0: int, half_steps_per_knot: int, knot_step_s: float, noise, p, rows, log_every, *, out=None
    ):
        """As a call, one RK4 step per tick, the environment interpolated in the native loop from
        ``knots`` (``(K, ENV_SIZE)`` rows, position and velocity in their own fields; tick ``k``'s stages at
        half steps ``g0 + 2 k .. + 2``, a knot every ``half_steps_per_knot`` half steps). ``out``: a
        C-contiguous ``(rows, n_row)`` array the rows are written into (returned transposed), else a new one."""
        if self.n_e3s != 3 * ENV_SIZE:
            raise ValueError("NativeLoop.from_knots: the loop takes more than one RK4 step per tick")
        knots = np.ascontiguousarray(knots, dtype=np.float64)
        end = g0 + 2 * rows * log_every
        last = end // half_steps_per_knot + (1 if end % half_steps_per_knot else 0)
        if knots.ndim != 2 or knots.shape[1] != ENV_SIZE or knots.shape[0] <= last:
            raise ValueError(f"NativeLoop.from_knots: knots of shape {knots.shape}, needs ({last + 1}+, {ENV_SIZE})")
        environment = (None, 0, knots, int(g0), int(half_steps_per_knot), float(knot_step_s))
        return self._run(acc0, environment, noise, p, rows, log_every, out=out)

    def _run(self, acc0, environment, noise, p, rows: int, log_every: int, out=None):
        """One native call; ``environment = (e3s, e3s_stride, knots, g0, P, h_knot)`` (None: absent)."""
        ticks = rows * log_every
        acc0 = np.ascontiguousarray(acc0, dtype=np.float64)
        noise = np.ascontiguousarray(noise, dtype=np.float64).reshape(-1)
        p = np.ascontiguousarray(p, dtype=np.float64)
        draws = self.noise_stream.count(int(acc0[0]), ticks) if acc0.size == self.n_acc else -1
        for got, want, what in (
            (acc0.size, self.n_acc, "acc0"),
            (noise.size, draws, "noise"),
            (p.size, self.n_p, "p"),
        ):
            if got != want:
                raise ValueError(f"NativeLoop: {what} has {got} values, needs {want}")
        e3s, stride, knots, g0, P, h_knot = environment
        acc_out = np.empty(self.n_acc)
        if out is None:
            out = np.empty((self.n_row, rows), order="F")
        elif out.shape != (rows, self.n_row) or out.dtype != np.float64 or not out.flags.c_contiguous:
            raise ValueError(f"NativeLoop: out must be a C-contiguous float64 ({rows}, {self.n_row}) array")
        else:
            out = out.T  # the same memory: (n_row, rows) in column order, as the driver writes it

        def ptr(a):
            return ctypes.c_void_p(None if a is None else a.ctypes.data)

        status = self._entry(
            ptr(acc0),
            ptr(e3s),
            ctypes.c_longlong(stride),
            ptr(knots),
            ctypes.c_longlong(g0),
            ctypes.c_longlong(P),
            ctypes.c_double(h_knot),
            ptr(noise),
            ptr(p),
            ctypes.c_longlong(rows),
            ctypes.c_longlong(log_every),
            ptr(acc_out),
            ptr(out),
            ptr(self._iw),
            ptr(self._w),
        )
        if status != 0:
            raise CompilationError(f"the compiled loop returned status {status}")
        return acc_out, out


class VMLoop:
    """CasADi's virtual machine on the rolled (``mapaccum``) chunk Function: the no-compiler path."""

    def __init__(self, loop):
        self.loop = loop
        self._fns: dict[tuple[int, int], ca.Function] = {}

    def __call__(self, acc0, e3s, noise, p, rows: int, log_every: int):
        key = (rows, log_every)
        if key not in self._fns:
            self._fns[key] = self.loop.chunk_function(rows, log_every)
        acc, out = self._fns[key](acc0, e3s, noise, p)
        return np.asarray(acc).ravel(), np.asarray(out)
