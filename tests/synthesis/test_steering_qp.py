"""QP steering: the fixed-iteration flight law against cvxpy + Clarabel, limits, a stalling case."""

from __future__ import annotations

import casadi as ca
import numpy as np

from adcs_opt.control.steering import STEERING_LAWS, pseudo_inverse_steering, qp_steering, sr_weight
from adcs_opt.models.actuators.cmg import cmg_jacobian
from adcs_opt.models.actuators.cmg_clusters import pyramid_cluster
from adcs_opt.synthesis.steering_qp import qp_steering_reference, track_momentum

G = pyramid_cluster(np.radians(54.7356), 1.0)
SINGULAR = np.radians([-90.0, 0.0, 90.0, 0.0])


def test_qp_matches_clarabel_and_respects_the_box():
    rng = np.random.default_rng(4)
    for _ in range(20):
        d = rng.uniform(-np.pi, np.pi, 4)
        J = np.asarray(cmg_jacobian(G, d), float)
        b = rng.normal(size=3) * 2.0
        x = qp_steering(J, b, rate_max=G.rate_max, iterations=200)
        lam = float(sr_weight(J))
        ref = qp_steering_reference(J, b, rate_max=G.rate_max, lam=lam)
        assert np.max(np.abs(x)) <= G.rate_max + 1e-12
        cost_x, cost_ref = (np.sum((J @ v - b) ** 2) + lam * np.sum(v**2) for v in (x, ref))
        assert cost_x <= cost_ref + 1e-4 * np.sum(b**2)  # within 1e-4 of the command squared


def test_qp_numpy_casadi_parity():
    J = np.asarray(cmg_jacobian(G, SINGULAR + 0.01), float)
    b = np.array([0.3, -0.2, 0.1])
    Js, bs = ca.SX.sym("J", 3, 4), ca.SX.sym("b", 3)
    f = ca.Function("qp", [Js, bs], [STEERING_LAWS["qp"](Js, bs, 0.0, rate_max=2.0)])
    np.testing.assert_allclose(np.asarray(f(J, b)).ravel(), qp_steering(J, b, rate_max=2.0), atol=1e-12)


def test_qp_passes_where_the_pseudo_inverse_stalls():
    laws = {
        "pseudo_inverse": lambda J, b, t: pseudo_inverse_steering(J, b),
        "qp": lambda J, b, t: qp_steering(J, b, rate_max=G.rate_max),
    }
    res = track_momentum(G, laws, delta0=SINGULAR + 1e-4, h_dot_cmd=np.array([0.3, 0.3, 0.0]), duration_s=2.0)
    assert res["qp"]["max_rate_rad_s"] <= G.rate_max + 1e-12
    # the clipped pseudo-inverse turns near the singularity at full rate and delivers no net momentum
    assert res["pseudo_inverse"]["momentum_error_Nms"] > 0.8
    assert res["qp"]["momentum_error_Nms"] < 0.5 * res["pseudo_inverse"]["momentum_error_Nms"]
