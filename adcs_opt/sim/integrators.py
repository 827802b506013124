"""Fixed-step RK4 of the plant Function, as CasADi Functions (built once, evaluated many times).

The environment is sampled on a half-step grid: step ``k`` over ``[t_k, t_k + h]`` uses the
environment at ``t_k``, ``t_k + h/2`` and ``t_k + h`` (classical RK4 stages; Butcher 1987).
"""

from __future__ import annotations

import casadi as ca

from adcs_opt.models.context import ENV_SIZE


def rk4_step_function(
    dynamics: ca.Function, h: float, *, normalize_quaternion: bool = True, name: str = "rk4_step"
) -> ca.Function:
    """``(t, x, u, env3, p) -> x_next``: one RK4 step of ``dynamics(t, x, u, env, p)``.

    ``env3`` is the ``(ENV_SIZE, 3)`` matrix of environment columns at ``t``, ``t + h/2``, ``t + h``.
    With ``normalize_quaternion`` (the default) the attitude quaternion ``x[0:4]`` is projected back
    onto the unit sphere after every step: RK4 alone lets ``|q|`` drift by O(h^4) per unit time.
    """
    nx = dynamics.size1_in(1)
    nu = dynamics.size1_in(2)
    npar = dynamics.size1_in(4)
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", nx)
    u = ca.SX.sym("u", nu)
    env3 = ca.SX.sym("env3", ENV_SIZE, 3)
    p = ca.SX.sym("p", npar)
    e0, eh, e1 = env3[:, 0], env3[:, 1], env3[:, 2]
    k1 = dynamics(t, x, u, e0, p)
    k2 = dynamics(t + h / 2, x + h / 2 * k1, u, eh, p)
    k3 = dynamics(t + h / 2, x + h / 2 * k2, u, eh, p)
    k4 = dynamics(t + h, x + h * k3, u, e1, p)
    x_next = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    if normalize_quaternion:
        q = x_next[0:4]
        x_next = ca.vertcat(q / ca.norm_2(q), x_next[4:])
    # Common-subexpression elimination merges what the four stages share (the inertia's factorisation
    # from p, environment-only terms): ~14 % fewer operations, the same values.
    return ca.Function(name, [t, x, u, env3, p], [x_next], ["t", "x", "u", "env3", "p"], ["x_next"], {"cse": True})


def _rk4_accumulator(dynamics: ca.Function, h: float, normalize_quaternion: bool, name: str) -> ca.Function:
    """One RK4 step in accumulator form for ``mapaccum``:
    ``([x; t_k], [env(t_k); env(t_k+h/2); env(t_k+h)], u, p) -> [x_next; t_k + h]``. Time is carried in
    the accumulator (not a table of step times), so a rolled loop's code has the same size for any length."""
    step = rk4_step_function(dynamics, h, normalize_quaternion=normalize_quaternion)
    nx, nu, npar = dynamics.size1_in(1), dynamics.size1_in(2), dynamics.size1_in(4)
    xa = ca.SX.sym("x", nx + 1)
    e3 = ca.SX.sym("e3", 3 * ENV_SIZE)
    ua = ca.SX.sym("u", nu)
    pa = ca.SX.sym("p", npar)
    env3 = ca.horzcat(e3[0:ENV_SIZE], e3[ENV_SIZE : 2 * ENV_SIZE], e3[2 * ENV_SIZE :])
    tk = xa[nx]
    return ca.Function(name, [xa, e3, ua, pa], [ca.vertcat(step(tk, xa[:nx], ua, env3, pa), tk + h)], {"cse": True})


def rk4_multistep_function(
    dynamics: ca.Function, h: float, n_steps: int, *, normalize_quaternion: bool = True, name: str = "rk4_multistep"
) -> ca.Function:
    """``(t0, x0, u, env, p) -> (x_end, x_traj)``: ``n_steps`` RK4 steps with ``u`` held (ZOH).

    ``env`` is ``(ENV_SIZE, 2 n_steps + 1)``: the half-step grid from ``t0`` to ``t0 + n_steps h``.
    ``x_traj`` is ``(nx, n_steps)``, the state after each step. Rolled with ``mapaccum`` so that the
    Function graph stays small for any ``n_steps``.
    """
    nx, nu, npar = dynamics.size1_in(1), dynamics.size1_in(2), dynamics.size1_in(4)
    rolled = _rk4_accumulator(dynamics, h, normalize_quaternion, "acc").mapaccum("rolled", n_steps, [0], [0])

    t0 = ca.MX.sym("t0")
    x0 = ca.MX.sym("x0", nx)
    u = ca.MX.sym("u", nu)
    env = ca.MX.sym("env", ENV_SIZE, 2 * n_steps + 1)
    p = ca.MX.sym("p", npar)
    # Three strided slices (one MX node each, whatever n_steps): stage columns of every step.
    e3s = ca.vertcat(env[:, 0 : 2 * n_steps : 2], env[:, 1 : 2 * n_steps : 2], env[:, 2 : 2 * n_steps + 1 : 2])
    traj = rolled(ca.vertcat(x0, t0), e3s, ca.repmat(u, 1, n_steps), ca.repmat(p, 1, n_steps))[:nx, :]
    return ca.Function(
        name, [t0, x0, u, env, p], [traj[:, -1], traj], ["t0", "x0", "u", "env", "p"], ["x_end", "x_traj"]
    )


def rk4_zoh_function(
    dynamics: ca.Function, h: float, n_steps: int, *, normalize_quaternion: bool = True, name: str = "rk4_zoh"
) -> ca.Function:
    """``(t0, x0, u, e3s, p) -> x_end``: ``n_steps`` RK4 steps with ``u`` held (ZOH).

    ``e3s`` is ``(3 ENV_SIZE, n_steps)``: column ``j`` stacks the environment at the three stage
    times of step ``j`` (``t_j``, ``t_j + h/2``, ``t_j + h``), arranged by the caller, so the Function
    holds one step and a loop (``mapaccum``) and no index table: its generated code has the same size
    for any ``n_steps``. Time is carried in the accumulator.
    """
    nx, nu, npar = dynamics.size1_in(1), dynamics.size1_in(2), dynamics.size1_in(4)
    acc = _rk4_accumulator(dynamics, h, normalize_quaternion, "rk4_acc")
    t0 = ca.MX.sym("t0")
    x0 = ca.MX.sym("x0", nx)
    u = ca.MX.sym("u", nu)
    e3s = ca.MX.sym("e3s", 3 * ENV_SIZE, n_steps)
    p = ca.MX.sym("p", npar)
    if n_steps == 1:
        x_end = acc(ca.vertcat(x0, t0), e3s, u, p)[:nx]
    else:
        rolled = acc.mapaccum(f"{name}_steps", n_steps, [0], [0])
        x_end = rolled(ca.vertcat(x0, t0), e3s, ca.repmat(u, 1, n_steps), ca.repmat(p, 1, n_steps))[:nx, -1]
    return ca.Function(name, [t0, x0, u, e3s, p], [x_end], ["t0", "x0", "u", "e3s", "p"], ["x_end"])


def stage_environment(env_grid, steps_per_tick: int, n_ticks: int):
    """Arrange a half-step environment grid ``(ENV_SIZE, 2 S n + 1)`` into the per-tick stage
    columns ``(3 ENV_SIZE S, n)`` of :func:`rk4_zoh_function` (S steps per tick, n ticks)."""
    import numpy as np

    s, m = steps_per_tick, n_ticks
    g = 2 * (np.arange(m)[:, None] * s + np.arange(s)[None, :])  # (m, s) first column of each step
    stages = np.stack([env_grid[:, g], env_grid[:, g + 1], env_grid[:, g + 2]], axis=1)  # (ENV, 3, m, s)
    return np.asfortranarray(stages.transpose(0, 1, 3, 2).reshape(3 * ENV_SIZE * s, m, order="F"))


def environment_windows(env_rows):
    """The half-step grid as ``(2 n + 1, ENV_SIZE)`` rows, flattened: tick ``k``'s stage column (one RK4
    step per tick: the environment at ``t_k``, ``t_k + h/2``, ``t_k + h``) is the ``3 ENV_SIZE`` values
    from ``2 k ENV_SIZE``, so consecutive ticks' windows overlap and no staging copy is made.
    Returns ``(buffer, stride)`` for :class:`~adcs_opt.sim.native_loop.NativeLoop`."""
    import numpy as np

    return np.ascontiguousarray(env_rows).ravel(), 2 * ENV_SIZE
