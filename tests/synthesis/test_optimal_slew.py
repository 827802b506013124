"""Optimal CMG slews (CasADi Opti + IPOPT, multiple shooting) against the scenario's SR steering law."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from adcs_opt.models.attitude import attitude_error_angle
from adcs_opt.scenario.loader import load_scenario
from adcs_opt.synthesis.gains import SynthesisError
from adcs_opt.synthesis.optimal_slew import (
    replay,
    singularity_robust_slew,
    slew_problem_from_scenario,
    solve_optimal_slew,
)

M_MIN = 0.5


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("cmg_pyramid_slew")


@pytest.fixture(scope="module")
def slew_b1(scenario):
    """90 deg about b1 from the shipped scenario: the unbounded minimum-time slew passes m = 0.01."""
    p = slew_problem_from_scenario(scenario, min_singularity=M_MIN)
    a = np.radians(90.0)
    return dataclasses.replace(p, q_target_BI=np.array([np.sin(a / 2), 0.0, 0.0, np.cos(a / 2)]))


def _check_every_node(p, traj, nodes):
    F = p.rk4(traj.solver["rk4_steps"])
    dt = traj.t[1] - traj.t[0]
    assert traj.x.shape == (p.nx, nodes + 1) and traj.u.shape == (p.n_cmg, nodes)
    np.testing.assert_allclose(traj.x[:, 0], p.x0, atol=1e-9)
    for k in range(nodes):  # shooting defects, rate limit
        np.testing.assert_allclose(np.asarray(F(traj.x[:, k], traj.u[:, k], dt)).ravel(), traj.x[:, k + 1], atol=1e-7)
        assert np.max(np.abs(traj.u[:, k])) <= p.rate_max * (1 + 1e-7)
    for k in range(nodes + 1):  # singularity bound at every node
        assert p.singularity(traj.x[7:, k]) >= p.min_singularity - 1e-6
    assert np.degrees(attitude_error_angle(traj.x[0:4, -1], p.q_target_BI)) < 1e-5
    assert np.linalg.norm(traj.x[4:7, -1]) < 1e-8
    xf = replay(p, traj)  # the plan on a 10x finer grid
    assert np.degrees(attitude_error_angle(xf[0:4], p.q_target_BI)) < 1e-3


def test_minimum_time_slew_respects_every_constraint_and_beats_sr(scenario, slew_b1):
    sr = singularity_robust_slew(slew_b1, scenario, duration_s=120.0)
    opt = solve_optimal_slew(slew_b1, objective="time", nodes=20)
    _check_every_node(slew_b1, opt, 20)
    assert opt.slew_time_s < sr.slew_time_s
    # the bound is active: without it the minimum-time slew passes close to the singular surface
    free = solve_optimal_slew(dataclasses.replace(slew_b1, min_singularity=0.0), objective="time", nodes=20)
    assert free.min_singularity < 0.1 and free.slew_time_s < opt.slew_time_s
    assert opt.min_singularity == pytest.approx(M_MIN, abs=1e-5)


def test_minimum_effort_slew_beats_sr_on_the_shipped_slew(scenario):
    p = slew_problem_from_scenario(scenario, min_singularity=M_MIN)
    sr = singularity_robust_slew(p, scenario, duration_s=120.0)
    opt = solve_optimal_slew(p, objective="effort", nodes=20, duration_s=sr.slew_time_s)
    _check_every_node(p, opt, 20)
    assert opt.slew_time_s == pytest.approx(sr.slew_time_s)
    assert opt.effort_rad2_s < sr.effort_rad2_s


def test_bad_problems_name_the_field(scenario):
    p = slew_problem_from_scenario(scenario)
    with pytest.raises(SynthesisError, match="min_singularity"):
        dataclasses.replace(p, min_singularity=5.0)
    with pytest.raises(SynthesisError, match="duration_s"):
        solve_optimal_slew(p, objective="effort")
    with pytest.raises(SynthesisError, match="objective"):
        solve_optimal_slew(p, objective="fuel")
