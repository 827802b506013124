"""LQR, LMI and quaternion-feedback gains on the linearised CMG slew scenario."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adcs_opt.scenario.loader import load_scenario
from adcs_opt.sim.setup import build_simulation
from adcs_opt.synthesis import gains as G
from adcs_opt.synthesis.linear_model import ErrorStateModel, linearization
from adcs_opt.synthesis.lmi import lmi_design


@pytest.fixture(scope="module")
def models():
    s = load_scenario("cmg_pyramid_slew")
    sim = build_simulation(s, compile=False)
    em = ErrorStateModel(sim.plant)
    nominal = G.torque_model(linearization(s, "inertial", sim=sim, model=em))
    J0 = nominal.J_plant
    verts = [
        G.torque_model(linearization(s, "inertial", sim=sim, model=em, J_B=Jv), J_law=J0)
        for Jv in G.inertia_vertices(J0, 0.2)
    ]
    limits = G.Limits(math.radians(10), math.radians(2), G.actuator_torque_limit(s))
    return s, nominal, verts, limits


def test_lqr_equals_riccati_solution(models):
    _, nominal, _, limits = models
    d = G.lqr_design(nominal, limits)
    Q, R = G.bryson_weights(limits)
    np.testing.assert_allclose(d.K, G.care_gain(nominal, Q, R), rtol=1e-9, atol=1e-12)


def test_discrete_lqr_tends_to_continuous(models):
    _, nominal, _, limits = models
    K = G.lqr_design(nominal, limits).K
    errs = [np.max(np.abs(G.lqr_design(nominal, limits, dt=dt).K - K)) / np.max(np.abs(K)) for dt in (0.1, 0.01, 1e-3)]
    assert errs[0] > errs[1] > errs[2] and errs[2] < 0.03, errs


def test_lmi_decays_at_every_vertex_and_nominal_lqr_does_not(models):
    _, nominal, verts, limits = models
    lqr = G.lqr_design(nominal, limits)
    # decay rate: the slowest pole of the nominal LQR, which the LQR itself then misses at some vertex
    alpha = -G.spectral_abscissa(nominal.closed_loop(lqr.K)) * 0.999
    design, cert = lmi_design(verts, limits, decay_rate=alpha)
    assert cert.max_decay_residual <= 1e-7 and cert.min_P_eigenvalue > 0
    assert cert.max_input_in_ellipsoid <= 1 + 1e-6
    for m in verts:
        assert G.spectral_abscissa(m.closed_loop(design.K)) <= -alpha + 1e-7
    assert max(G.spectral_abscissa(m.closed_loop(lqr.K)) for m in verts) > -alpha


def test_lmi_infeasible_names_the_constraint(models):
    _, _, verts, limits = models
    with pytest.raises(G.SynthesisError, match="constraint 'initial_set'.*solver status"):
        lmi_design(verts, limits, decay_rate=5.0)


def test_quaternion_pd_meets_wie_condition(models):
    _, nominal, verts, limits = models
    d = G.quaternion_pd_design(nominal, limits)
    k = d.weights["k"]
    np.testing.assert_allclose(d.Kp, k * nominal.J_law, rtol=1e-12)
    assert d.extra["Kd_min_eigenvalue"] > 0
    assert max(G.spectral_abscissa(m.closed_loop(d.K)) for m in verts) < 0
    # the command at the allowed error and rate stays within the torque limit
    z = limits.scale
    assert np.max(np.abs(d.K) @ z) <= limits.torque_N_m * (1 + 1e-9)


def test_synth_writes_a_gains_file_the_scenario_flies(tmp_path, models):
    from adcs_opt.synthesis.synth import synthesize, write_gains

    s = models[0]
    r = synthesize(s, "quaternion-pd", inertia_uncertainty=0.2, simulation_s=60.0)
    assert r.linear_check["stable"]
    assert r.simulation_check["flown"] and r.simulation_check["final_pointing_error_deg"] < 5.0
    write_gains(r, tmp_path / "gains.toml")
    import tomllib

    data = tomllib.loads((tmp_path / "gains.toml").read_text())
    np.testing.assert_allclose(data["gains"]["Kp_N_m"], r.design.Kp)
    assert data["gains"]["state_names"][:3] == ["q_e_x", "q_e_y", "q_e_z"]
    assert data["verification"]["simulation"]["flown"] is True


def test_cli_bad_option_exits_2(capsys):
    from adcs_opt.cli import main

    assert main(["synth", "lmi", "cmg_pyramid_slew", "--decay-rate", "-1", "--out", "g.toml"]) == 2
    assert "--decay-rate" in capsys.readouterr().err
