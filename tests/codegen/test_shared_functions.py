"""Shared sub-functions of the flight software: one body in the generated C, the value of the inlined model.

* :func:`adcs_opt.backend.shared_function` on numbers runs the function as written; on symbols it is a
  never-inlined call whose value and derivatives equal the inlined expression's;
* the MEKF's vector update is emitted once and called per sensor; the on-board IGRF is one degree and a
  loop, bit-identical to the unrolled synthesis at every degree, and size-optimised one order mapped over
  the orders inside that loop, bit-identical to it; ``bk.take`` / ``bk.block`` on symbols equal numpy;
* the magnetic LQR's gain by its field polynomials and an LDL^T solve equals the Riccati formula;
* :func:`adcs_opt.backend.branch` runs one of two callables (an ``if`` in the C, each body once).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from adcs_opt import backend as bk
from adcs_opt.models.environment.igrf import igrf_ecef


@bk.shared_function("test_kernel")
def _kernel(a, b, *, k):
    return bk.sin(a) * k + bk.cross(a, b), bk.dot(a, b)


def test_shared_function_equals_the_inlined_expression_and_has_one_body():
    a, b = np.array([0.3, -1.2, 2.0]), np.array([1.0, 0.5, -0.25])
    x = ca.SX.sym("x", 3)
    y1, s1 = _kernel(x, 2.0 * x, k=3.0)
    y2, _ = _kernel(2.0 * x, x, k=3.0)
    called = ca.Function("called", [x], [y1 + y2, s1])
    inlined = ca.Function(
        "inlined", [x], [_kernel.__wrapped__(x, 2 * x, k=3.0)[0] + _kernel.__wrapped__(2 * x, x, k=3.0)[0]]
    )
    np.testing.assert_array_equal(np.asarray(called(a)[0]).ravel(), np.asarray(inlined(a)).ravel())
    np.testing.assert_allclose(_kernel(a, b, k=3.0)[0], np.sin(a) * 3.0 + np.cross(a, b), rtol=0, atol=0)
    # Derivatives flow through the call.
    J = ca.Function("J", [x], [ca.jacobian(y1 + y2, x)])(a)
    Ji = ca.Function("Ji", [x], [ca.jacobian(inlined(x), x)])(a)
    np.testing.assert_allclose(np.asarray(J), np.asarray(Ji), rtol=1e-14, atol=1e-15)
    cg = ca.CodeGenerator("called.c")
    cg.add(called)
    assert cg.dump().count("/* test_kernel_") == 1  # one body, two calls


@pytest.mark.parametrize("degree", [1, 2, 5, 10, 13])
def test_onboard_igrf_loop_equals_the_unrolled_synthesis(degree):
    r = ca.SX.sym("r", 3)
    f = ca.Function("f", [r], [igrf_ecef(r, 2026.2, degree=degree)])
    assert f.n_instructions() < 100  # a call to the loop, not the unrolled terms
    rng = np.random.default_rng(degree)
    points = [np.array([0.0, 0.0, 6.9e6]), np.array([0.0, 0.0, -7.2e6])]  # the poles
    points += [rng.standard_normal(3) * 7.0e6 for _ in range(20)]
    for p in points:
        np.testing.assert_allclose(
            np.asarray(f(p)).ravel(), igrf_ecef(p, 2026.2, degree=degree), rtol=4e-15, atol=1e-22
        )
    # Its derivative (the on-board model differentiated through the loop) against central differences.
    J = np.asarray(ca.Function("J", [r], [ca.jacobian(igrf_ecef(r, 2026.2, degree=degree), r)])(points[3]))
    h = 1.0
    fd = np.stack(
        [
            (igrf_ecef(points[3] + h * e, 2026.2, degree=degree) - igrf_ecef(points[3] - h * e, 2026.2, degree=degree))
            / (2 * h)
            for e in np.eye(3)
        ],
        axis=1,
    )
    np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-18)


@pytest.mark.parametrize("degree", [1, 2, 5, 10, 13])
def test_onboard_igrf_mapped_over_the_orders_equals_the_fold(degree):
    """Size-optimised: one order of the recursion traced on scalars and mapped (a loop in the degree
    loop), its recursion coefficients computed from (n, m): equal to the fold bit for bit."""
    r = ca.MX.sym("r", 3)
    fold = ca.Function("fold", [r], [igrf_ecef(r, 2026.2, degree=degree)])
    with bk.size_optimized():
        mapped = ca.Function("mapped", [r], [igrf_ecef(r, 2026.2, degree=degree)])
    assert not bk.optimizing_size()
    assert any(g.name() == f"igrf_order_{degree}" for g in mapped.find_functions())
    rng = np.random.default_rng(degree)
    points = [np.array([0.0, 0.0, 6.9e6]), np.array([0.0, 0.0, -7.2e6])]
    points += [rng.standard_normal(3) * 7.0e6 for _ in range(20)]
    for p in points:
        np.testing.assert_array_equal(np.asarray(mapped(p)), np.asarray(fold(p)))


def test_take_and_block_equal_numpy_on_casadi_symbols():
    A = np.arange(12.0).reshape(3, 4)
    idx = [0, 4, 5, 11, 2]
    S = ca.SX.sym("A", 3, 4)
    for sym in (S, ca.MX.sym("A", 3, 4)):
        f = ca.Function("f", [sym], [bk.take(sym, idx), bk.take(sym, idx[:4], (2, 2))])
        v, m = f(A)
        np.testing.assert_array_equal(np.asarray(v).ravel(), bk.take(A, idx))
        np.testing.assert_array_equal(np.asarray(m), bk.take(A, idx[:4], (2, 2)))
    np.testing.assert_array_equal(bk.take(A, idx), A.ravel(order="F")[idx])
    blocks = [[np.eye(2), np.ones((2, 1))], [np.zeros((1, 2)), 3.0 * np.ones((1, 1))]]
    X = ca.SX.sym("x")
    sym = bk.block([[X * np.eye(2), np.ones((2, 1))], [np.zeros((1, 2)), 3.0 * np.ones((1, 1))]])
    np.testing.assert_array_equal(np.asarray(ca.Function("b", [X], [sym])(1.0)), bk.block(blocks))


def test_solve_spd_equals_numpy_and_drops_structural_zeros():
    rng = np.random.default_rng(4)
    M = rng.standard_normal((5, 5))
    A = M @ M.T + 5.0 * np.eye(5)
    B = rng.standard_normal((5, 3))
    np.testing.assert_allclose(bk.solve_spd(A, B), np.linalg.solve(A, B), rtol=1e-13, atol=1e-14)
    a = ca.SX.sym("a", 4)
    # Block diagonal (a coupled 2 x 2 and two decoupled entries, as the dipole/wheel split of the LQR's H).
    A_sym = ca.SX.zeros(4, 4)
    A_sym[0, 0], A_sym[0, 1], A_sym[1, 0], A_sym[1, 1], A_sym[2, 2], A_sym[3, 3] = a[0], a[1], a[1], a[2], a[3], 2.0
    rhs = ca.DM(np.arange(28.0).reshape(4, 7))
    ops = ca.Function("s", [a], [bk.solve_spd(A_sym, rhs)]).n_instructions()
    assert ops < 0.75 * ca.Function("q", [a], [ca.solve(A_sym, rhs)]).n_instructions()  # 104 vs 153


def test_magnetic_lqr_gain_polynomials_equal_the_riccati_formula(orcasat_sim):
    ctrl = orcasat_sim.flight_software.block("ctrl")
    d = ctrl.design
    rng = np.random.default_rng(7)
    for _ in range(10):
        B = rng.standard_normal(3) * 3e-5
        Bd = d.Gamma @ np.asarray(d.input_matrix(B), float)
        K_ref = np.linalg.solve(d.R + Bd.T @ d.P @ Bd, Bd.T @ d.P @ d.A_d)
        K = np.asarray(ctrl.gain(B), float)
        assert np.max(np.abs(K - K_ref)) <= 1e-13 * np.max(np.abs(K_ref))


def test_the_mekf_vector_update_is_emitted_once(orcasat_sim, tmp_path):
    from adcs_opt.codegen.emit import emit_flight_software, measurement_signals, scenario_initial_state

    emit_flight_software(
        orcasat_sim.flight_software,
        tmp_path,
        measurements=measurement_signals(orcasat_sim.sensors),
        initial_state=scenario_initial_state(orcasat_sim),
    )
    text = (tmp_path / "adcs_fsw.c").read_text()
    assert len(orcasat_sim.flight_software.block("est").estimator.vectors) == 3
    assert text.count("/* mekf_vector_update_") == 1
    assert text.count("/* igrf_degree_step_") == 1


def _taken(x, y):
    return bk.sin(x) * y, x + y


def _skipped(x, y):
    return x, y


def _wrong_shape(x, y):
    return x[0:2], y


def test_a_branch_runs_one_callable_and_its_c_holds_each_once():
    x, y, flag = ca.SX.sym("x", 3), ca.SX.sym("y", 3), ca.SX.sym("flag")
    a1, b1 = bk.branch("probe_branch", flag, _taken, _skipped, x, y)
    a2, _ = bk.branch("probe_branch", flag, _taken, _skipped, y, x)  # same shapes: the same traced branch
    f = ca.Function("branch_user", [flag, x, y], [a1, b1, a2])
    xv, yv = np.array([0.3, -1.2, 2.0]), np.array([1.5, 0.5, -0.7])
    for fl in (0.0, 1.0):
        got = [np.asarray(o).ravel() for o in f(fl, xv, yv)]
        want = [
            *bk.branch("probe_branch", fl, _taken, _skipped, xv, yv),
            bk.branch("probe_branch", fl, _taken, _skipped, yv, xv)[0],
        ]
        for g, w in zip(got, want):
            np.testing.assert_array_equal(g, w)
    np.testing.assert_array_equal(bk.branch("probe_branch", 1.0, _taken, _skipped, xv, yv)[0], np.sin(xv) * yv)
    # Derivatives through the taken branch.
    jac = ca.Function("branch_jacobian", [flag, x, y], [ca.jacobian(a1, x)])
    np.testing.assert_allclose(np.asarray(jac(1.0, xv, yv)), np.diag(np.cos(xv) * yv), rtol=1e-14)
    np.testing.assert_array_equal(np.asarray(jac(0.0, xv, yv)), np.eye(3))
    gen = ca.CodeGenerator("branch_user.c")
    gen.add(f)
    text = gen.dump()
    assert text.count("/* probe_branch_taken:") == 1 and text.count("/* probe_branch_skipped:") == 1
    assert "sin(" not in text.split("/* branch_user:")[1]  # the caller does not inline the branch


def test_a_branch_with_unequal_shapes_is_refused():
    x, y, flag = ca.SX.sym("x", 3), ca.SX.sym("y", 3), ca.SX.sym("flag")
    with pytest.raises(ValueError, match="different shapes"):
        bk.branch("probe_bad_branch", flag, _wrong_shape, _skipped, x, y)
