"""The truth environment on the RK4 stage grid, from evaluations on a fixed knot grid.

The orbit and the environment models (field, sun, eclipse, atmosphere) are evaluated at knots every
``environment_step_s`` of absolute time, in fixed segments of ``segment_s`` (each segment's orbit
propagated from the end of the previous one), and interpolated onto the grid a chunk needs: the
position by cubic Hermite interpolation on position and velocity (error ``h^4 n^4 r / 384``, 3e-8 m at
1 s in LEO), the velocity by its derivative, the other fields linearly (smooth on that scale; the
~20 s penumbra included). Because knots and segments are fixed in absolute time, the environment a
run sees does not depend on how the run is cut into chunks.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from adcs_opt.models.context import ENV_SLICES


def hermite(t, tk, y, dy):
    """Cubic Hermite interpolation of ``y`` (3, K) with derivative ``dy`` at increasing knots ``tk``:
    value and derivative at ``t`` (N,)."""
    i = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, tk.size - 2)
    hk = tk[i + 1] - tk[i]
    s = (t - tk[i]) / hk
    s2, s3 = s * s, s * s * s
    y0, y1, d0, d1 = y[:, i], y[:, i + 1], dy[:, i] * hk, dy[:, i + 1] * hk
    val = (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * d0 + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * d1
    der = ((6 * s2 - 6 * s) * y0 + (3 * s2 - 4 * s + 1) * d0 + (-6 * s2 + 6 * s) * y1 + (3 * s2 - 2 * s) * d1) / hk
    # On a knot the knot's own values (a non-finite next knot must not leak in through a zero weight).
    on_knot = s == 0.0
    return np.where(on_knot, y[:, i], val), np.where(on_knot, dy[:, i], der)


class EnvironmentKnots:
    """Knot evaluations of ``orbit`` and ``environment`` in absolute segments, interpolated on request.

    Parameters
    ----------
    orbit : ``t_s -> (r_I, v_I)``, continued from its previous call when called on increasing times.
    environment : ``(t_s, r_I, v_I) -> (ENV_SIZE, N)``.
    step_s : knot spacing [s].
    segment_s : segment length [s] (rounded to a whole number of knots).
    """

    def __init__(
        self,
        orbit: Callable,
        environment: Callable,
        *,
        step_s: float,
        segment_s: float = 3000.0,
    ):
        self.orbit, self.environment = orbit, environment
        self.step_s = float(step_s)
        self.knots_per_segment = max(2, int(round(segment_s / self.step_s)))
        self._segments: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
        self._next = 0  #: first segment not computed yet (segments are computed in order)
        #: segments kept behind the latest (40 x 3000 s: a run of that length reuses them all, ~30 MB)
        self.keep_segments = 40

    def _segment(self, j: int):
        if j not in self._segments:
            if j < self._next:  # an earlier segment again: start over from the epoch
                self._segments.clear()
                self._next = 0
            while self._next <= j:
                m = self._next
                tk = (m * self.knots_per_segment + np.arange(self.knots_per_segment + 1)) * self.step_s
                r, v = self.orbit(tk)
                env = np.asarray(self.environment(tk, r, v), dtype=float)
                self._segments[m] = (tk, r, v, env)
                self._next = m + 1
            for old in [k for k in self._segments if k < j - self.keep_segments]:
                del self._segments[old]  # memory stays bounded on long runs
        return self._segments[j]

    def rows(self, t_grid: np.ndarray) -> np.ndarray:
        """The environment as ``(N, ENV_SIZE)`` rows (C order), the layout of the compiled loop's
        environment windows: equal to ``self(t_grid).T``, built in place on the usual aligned grid."""
        tk, r, v, env_k = self._knots(t_grid)
        out = self._aligned(t_grid, tk, env_k, r, v, rows=True)
        return out if out is not None else np.ascontiguousarray(self(t_grid).T)

    def knot_rows(self, t_grid: np.ndarray):
        """The knots that cover the half-step grid ``t_grid`` as ``(K, ENV_SIZE)`` rows, for the native
        loop to interpolate itself: ``(knots, g0, P)`` with ``t_grid[i]`` at half step ``g0 + i`` of knot
        ``(g0 + i) // P`` (``P`` grid steps per knot interval), position and velocity from the orbit. None
        when the grid is not aligned with the knots (then :meth:`rows`)."""
        tk, r, v, env_k = self._knots(t_grid)
        aligned = self._alignment(t_grid, tk, whole_intervals=False)
        if aligned is None:
            return None
        P, k0 = aligned
        knots = np.array(env_k[:, k0:].T, order="C")
        knots[:, ENV_SLICES["r_I"]], knots[:, ENV_SLICES["v_I"]] = r[:, k0:].T, v[:, k0:].T
        return knots, 0, P

    def _knots(self, t_grid):
        span = self.knots_per_segment * self.step_s
        j0, j1 = int(np.floor(t_grid[0] / span)), int(np.floor(t_grid[-1] / span))
        if t_grid[-1] >= (j1 + 1) * span - 1e-9 * span:
            j1 += 1
        parts = [self._segment(j) for j in range(j0, j1 + 1)]
        # Adjacent segments share their boundary knot: keep it once.
        tk = np.concatenate([p[0][(1 if i else 0) :] for i, p in enumerate(parts)])
        r = np.concatenate([p[1][:, (1 if i else 0) :] for i, p in enumerate(parts)], axis=1)
        v = np.concatenate([p[2][:, (1 if i else 0) :] for i, p in enumerate(parts)], axis=1)
        env_k = np.concatenate([p[3][:, (1 if i else 0) :] for i, p in enumerate(parts)], axis=1)
        return tk, r, v, env_k

    def __call__(self, t_grid: np.ndarray) -> np.ndarray:
        """The environment ``(ENV_SIZE, N)`` at the increasing times ``t_grid`` [s]."""
        tk, r, v, env_k = self._knots(t_grid)
        fast = self._aligned(t_grid, tk, env_k, r, v)
        if fast is not None:
            return fast
        i = np.clip(np.searchsorted(tk, t_grid, side="right") - 1, 0, tk.size - 2)
        w = (t_grid - tk[i]) / (tk[i + 1] - tk[i])
        env = np.where(w == 0.0, env_k[:, i], env_k[:, i] * (1.0 - w) + env_k[:, i + 1] * w)
        env[ENV_SLICES["r_I"]], env[ENV_SLICES["v_I"]] = hermite(t_grid, tk, r, v)
        return env

    def _alignment(self, t_grid, tk, *, whole_intervals: bool):
        """``(P, k0)`` when the uniform grid ``t_grid`` starts on knot ``k0`` and ``P`` of its steps make
        one knot interval, the knots ``tk`` covering it (``whole_intervals``: ending on a knot too); else None."""
        dt = t_grid[1] - t_grid[0]
        P = int(round(self.step_s / dt))
        k0 = int(round((t_grid[0] - tk[0]) / self.step_s))
        n = t_grid.size - 1
        if (
            P < 1
            or abs(P * dt - self.step_s) > 1e-9 * self.step_s
            or abs(tk[k0] - t_grid[0]) > 1e-9 * max(1.0, self.step_s)
            or (whole_intervals and n % P)
            or k0 + (n + P - 1) // P >= tk.size
            or np.max(np.abs(t_grid - (t_grid[0] + dt * np.arange(t_grid.size)))) > 1e-6 * dt
        ):
            return None
        return P, k0

    def _aligned(self, t_grid, tk, env_k, r, v, *, rows: bool = False):
        """The same interpolation by broadcasting when the grid starts on a knot and a whole number
        ``p`` of its steps makes one knot interval (the usual case): no gather, ~3x faster.
        ``rows``: the ``(N, ENV_SIZE)`` layout, the same values."""
        aligned = self._alignment(t_grid, tk, whole_intervals=True)
        if aligned is None:
            return None
        p, k0 = aligned
        n_int = (t_grid.size - 1) // p
        s = np.arange(p) / p  # weights inside one knot interval (the knot itself first)
        if rows:
            return self._aligned_rows(s, p, k0, n_int, env_k, r, v)
        a, b = env_k[:, k0 : k0 + n_int], env_k[:, k0 + 1 : k0 + n_int + 1]
        env = np.empty((env_k.shape[0], t_grid.size))
        inner = a[:, :, None] * (1.0 - s) + b[:, :, None] * s
        inner[:, :, 0] = a  # on a knot: the knot's own values
        env[:, :-1] = inner.reshape(env_k.shape[0], -1)
        env[:, -1] = env_k[:, k0 + n_int]
        pos, vel = self._hermite_aligned(s, k0, n_int, r, v)
        env[ENV_SLICES["r_I"], :-1] = pos.reshape(3, -1)
        env[ENV_SLICES["v_I"], :-1] = vel.reshape(3, -1)
        env[ENV_SLICES["r_I"], -1] = r[:, k0 + n_int]
        env[ENV_SLICES["v_I"], -1] = v[:, k0 + n_int]
        return env

    def _aligned_rows(self, s, p, k0, n_int, env_k, r, v):
        """:meth:`_aligned` in the ``(N, ENV_SIZE)`` layout; the position and velocity channels are
        only Hermite-interpolated (not first linearly)."""
        n_env = env_k.shape[0]
        out = np.empty((n_int * p + 1, n_env))
        inner = out[:-1].reshape(n_int, p, n_env)
        rs, vs = ENV_SLICES["r_I"], ENV_SLICES["v_I"]
        lin = np.ones(n_env, bool)
        lin[rs], lin[vs] = False, False
        a, b = env_k[lin, k0 : k0 + n_int].T, env_k[lin, k0 + 1 : k0 + n_int + 1].T
        vals = a[:, None, :] * (1.0 - s)[None, :, None] + b[:, None, :] * s[None, :, None]
        vals[:, 0, :] = a  # on a knot: the knot's own values
        inner[:, :, lin] = vals
        pos, vel = self._hermite_aligned(s, k0, n_int, r, v)
        inner[:, :, rs] = pos.transpose(1, 2, 0)
        inner[:, :, vs] = vel.transpose(1, 2, 0)
        out[-1] = env_k[:, k0 + n_int]
        out[-1, rs], out[-1, vs] = r[:, k0 + n_int], v[:, k0 + n_int]
        return out

    def _hermite_aligned(self, s, k0, n_int, r, v):
        """Hermite position and velocity ``(3, n_int, p)`` on the aligned grid (knots exact)."""
        h = self.step_s
        s2, s3 = s * s, s * s * s
        basis = np.array([2 * s3 - 3 * s2 + 1, (s3 - 2 * s2 + s) * h, -2 * s3 + 3 * s2, (s3 - s2) * h])
        dbasis = np.array([(6 * s2 - 6 * s) / h, 3 * s2 - 4 * s + 1, (-6 * s2 + 6 * s) / h, 3 * s2 - 2 * s])
        y = np.stack(
            [r[:, k0 : k0 + n_int], v[:, k0 : k0 + n_int], r[:, k0 + 1 : k0 + n_int + 1], v[:, k0 + 1 : k0 + n_int + 1]]
        )
        dy = np.stack(
            [r[:, k0 : k0 + n_int], v[:, k0 : k0 + n_int], r[:, k0 + 1 : k0 + n_int + 1], v[:, k0 + 1 : k0 + n_int + 1]]
        )
        pos = np.einsum("jp,jcn->cnp", basis, y)
        vel = np.einsum("jp,jcn->cnp", dbasis, dy)
        pos[:, :, 0], vel[:, :, 0] = r[:, k0 : k0 + n_int], v[:, k0 : k0 + n_int]
        return pos, vel
