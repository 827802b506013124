"""The sizing models against independent solvers, closed forms and the closed-loop simulation."""

import math

import numpy as np
import pytest

import adcs_opt.studies.orcasat as orcasat
from adcs_opt.sizing.design_space import design_data
from adcs_opt.sizing.detumble_time import detumble_case, detumble_time_s
from adcs_opt.sizing.fits import fit_power_law
from adcs_opt.sizing.knowledge import knowledge_covariance
from adcs_opt.sizing.loop_model import (
    augmented_loop,
    discretised,
    input_gramian,
    loop_model,
    lyapunov_residual,
    riccati_residual,
    sample_gains,
    solve_loop,
)
from adcs_opt.sizing.pareto import non_dominated
from adcs_opt.sizing.selection import best_design, prune

REFERENCE = {
    "wheel": "cubewheel_small",
    "magnetorquer": "mtq_default",
    "sun_sensor": "cubesense_sun",
    "coarse_sun_sensor": "photodiodes_10",
    "magnetometer": "cubespace_magnetometer",
    "gyro": "mems_gyro",
}


@pytest.fixture(scope="module")
def base():
    data, _ = orcasat.load_study_data()
    return data


@pytest.fixture(scope="module")
def reference_scenario(base):
    from adcs_opt.scenario.loader import parse_scenario

    return parse_scenario(design_data(base, REFERENCE), name="sizing_reference")


def test_pareto_filter_on_a_constructed_set():
    pts = np.array([[1, 5], [2, 3], [3, 1], [2, 4], [4, 4], [3, 1], [np.nan, 0.0], [1, 6]])
    # (2,4) is dominated by (2,3); (4,4) by (2,3); (1,6) by (1,5); the NaN row never; equal rows both kept.
    assert non_dominated(pts).tolist() == [True, True, True, False, False, True, False, False]


def test_power_law_fit_recovers_a_known_law():
    x = np.geomspace(1e-3, 1e-1, 6)
    law = fit_power_law("t", [(f"p{i}", xi, 3.0 * xi**0.7) for i, xi in enumerate(x)], x_label="x", y_label="y")
    assert law.a == pytest.approx(3.0) and law.b == pytest.approx(0.7) and law.r2 == pytest.approx(1.0)


def test_discrete_selection_finds_the_brute_force_best():
    # A small catalogue: 3 wheels x 3 torquers x 2 sensors with synthetic masses and figures; the answer
    # (the lightest feasible design) is computed by brute force over every combination.
    rng = np.random.default_rng(3)
    wheels, mtqs, sens = ["w1", "w2", "w3"], ["m1", "m2", "m3"], ["s1", "s2"]
    mass = {p: float(rng.uniform(10, 100)) for p in wheels + mtqs + sens}
    err = {p: float(rng.uniform(0.2, 2.0)) for p in wheels + mtqs + sens}
    designs = [{"wheel": w, "magnetorquer": m, "sensor": s} for w in wheels for m in mtqs for s in sens]

    def evaluate(d):
        return {
            "mass_g": sum(mass[p] for p in d.values()),
            "mean_power_W": 1.0,
            "mean_pointing_error_deg": sum(err[p] for p in d.values()),
        }

    limit = 3.5
    rows = [
        {**d, **evaluate(d), "meets_requirements": evaluate(d)["mean_pointing_error_deg"] <= limit} for d in designs
    ]
    brute = min((r for r in rows if r["meets_requirements"]), key=lambda r: r["mass_g"])
    kept = prune(designs, evaluate, lambda p: p["mean_pointing_error_deg"] <= 1.5 * limit)
    assert len(kept) < len(designs) or all(r["mean_pointing_error_deg"] <= 1.5 * limit for r in rows)
    evaluated = [{**d, **p, "meets_requirements": p["mean_pointing_error_deg"] <= limit} for d, p in kept]
    assert best_design(evaluated)["mass_g"] == brute["mass_g"]
    assert [p["mass_g"] for _, p in kept] == sorted(p["mass_g"] for _, p in kept)


def test_loop_model_equations_vanish_at_scipys_solution(reference_scenario):
    lp = loop_model(reference_scenario)
    h, m, tau = 0.00177, 0.2, 2e-4
    sol = solve_loop(lp, h_max=h, m_max=m, tau_max=tau)
    A_d, Gamma = discretised(lp, h)
    G = input_gramian(lp, Gamma, m, tau)
    # The Gramian-form Riccati residual (the NLP's equality) is zero at scipy's input-matrix-form solution.
    res = riccati_residual(lp, sol.P, A_d, G)
    assert np.max(np.abs(res)) < 1e-7 * np.max(np.abs(sol.P))
    gains, inputs = sample_gains(lp, sol.P, A_d, Gamma, m, tau)
    F, W = augmented_loop(lp, A_d, Gamma, gains, inputs)
    assert np.max(np.abs(lyapunov_residual(sol.S, F, W))) < 1e-9 * np.max(np.abs(sol.S))
    assert sol.spectral_radius < 1.0
    # The series discretisation against scipy's matrix exponential.
    from scipy.linalg import expm

    A = lp.A0 + (lp.bias_fraction * h / lp.h0_ref[0]) * lp.A1
    assert np.allclose(A_d, expm(A * lp.period_s), rtol=0, atol=1e-12)
    # More dipole: smaller control error (monotone).
    assert solve_loop(lp, h_max=h, m_max=0.4, tau_max=tau).sigma_control_rad < sol.sigma_control_rad


def test_knowledge_prediction_against_the_simulated_architectures(base):
    # The filter's own covariance along nadir pointing predicts the Monte Carlo means of the ORCASat study
    # (README: baseline 0.58 deg, magnetometer only 1.99 deg, nadir 0.07 deg): conservative, same order.
    simulated = {"baseline": 0.58, "magnetometer_only": 1.99, "nadir_magnetometer": 0.07}
    for name, sim in simulated.items():
        sc = orcasat.architecture_scenario(base, orcasat.architecture(name))
        pred = knowledge_covariance(sc).mean_error_deg
        assert sim <= pred <= 2.0 * sim, (name, pred, sim)


def test_detumble_closed_form_against_the_simulation(reference_scenario):
    from adcs_opt.sim.engine import run
    from adcs_opt.sim.montecarlo import with_duration
    from adcs_opt.sim.results import make_result
    from adcs_opt.sim.setup import build_simulation

    case = detumble_case(reference_scenario, mean_field_T=3.17e-5)
    predicted = float(detumble_time_s(case, 0.2))
    sim = build_simulation(with_duration(reference_scenario, 4000.0))
    measured = float(make_result(sim, run(sim)).summary["detumble_time_s"].iloc[0])
    # Unsaturated (0.2 A m^2 is above the dipole the law needs): t = 3 J / (2 k) ln(w0 / w_thr) + dwell.
    assert math.isfinite(measured) and abs(predicted - measured) < 0.2 * measured, (predicted, measured)


def test_undominated_keeps_the_predicted_front_with_a_pointing_margin():
    from adcs_opt.sizing.selection import undominated

    def pair(m, p, e):
        return ({"id": f"{m}-{p}-{e}"}, {"mass_g": m, "mean_power_W": p, "mean_pointing_error_deg": e})

    kept = [pair(100, 1.0, 1.0), pair(120, 1.0, 0.9), pair(120, 1.1, 1.0), pair(130, 1.2, 2.0), pair(150, 0.9, 2.0)]
    ids = [d["id"] for d, _ in kept]
    # (120, 1.1, 1.0) and (130, 1.2, 2.0) are dominated by the first design.
    assert [d["id"] for d, _ in undominated(kept)] == [ids[0], ids[1], ids[4]]
    # A pointing margin of 1.5 keeps (120, 1.1, 1.0) (1.5 x 1.0 > 1.0), not (130, 1.2, 2.0) (1.5 <= 2.0).
    assert [d["id"] for d, _ in undominated(kept, margin=1.5)] == [ids[0], ids[1], ids[2], ids[4]]
    assert len(undominated(kept, margin=3.0)) == 5
