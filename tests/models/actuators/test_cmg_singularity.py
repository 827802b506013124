"""CMG singularity analysis: measure, singular direction, elliptic/hyperbolic classification, singular
surfaces (Wie 2004; Bedrossian 1990), checked against a published singular state, the envelope, and an
independent numerical search for null motion at constant momentum."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import least_squares

from adcs_opt.control import steering
from adcs_opt.models.actuators.cmg import CMGGeometryError, cmg_momentum, momentum_envelope_along, reduced_jacobian
from adcs_opt.models.actuators.cmg_clusters import PYRAMID_SKEW_RAD, pyramid_cluster, twin_cluster
from adcs_opt.models.actuators.cmg_singularity import (
    classify_singularity,
    saturation_point,
    singular_direction,
    singular_surface_point,
    singularity_measure,
)

DEG = np.pi / 180.0


def test_singularity_measure_is_reexported_by_the_steering_module():
    assert steering.singularity_measure is singularity_measure


def test_wie_internal_elliptic_singularity_of_the_pyramid():
    """The pyramid's well-known impassable internal singularity: delta = (-90, 0, 90, 0) deg with
    H = (2 cos(beta), 0, 0) h = (1.15, 0, 0) h at beta = 54.74 deg (Wie, Bailey & Heiberg 2001, JGCD 24(5);
    Wie 2004, JGCD 27(2)); elliptic, so null motion cannot leave it."""
    cl = pyramid_cluster()
    d = np.array([-90.0, 0.0, 90.0, 0.0]) * DEG
    assert cmg_momentum(cl, d) == pytest.approx([2 * math.cos(PYRAMID_SKEW_RAD), 0.0, 0.0], abs=1e-12)
    assert 2 * math.cos(PYRAMID_SKEW_RAD) == pytest.approx(1.1547, abs=1e-4)
    c = classify_singularity(cl, d)
    assert c.kind == "elliptic" and not c.external
    assert np.allclose(c.u_B, [1.0, 0.0, 0.0], atol=1e-12)
    assert float(singularity_measure(reduced_jacobian(cl, d))) < 1e-12
    # beta = 53.13 deg: H = (1.2, 0, 0) h
    assert cmg_momentum(pyramid_cluster(math.acos(0.6)), d)[0] == pytest.approx(1.2, abs=1e-12)


def test_saturation_surface_is_the_momentum_envelope_and_elliptic():
    cl = pyramid_cluster(h_Nms=0.8)
    rng = np.random.default_rng(3)
    for u in [np.array([0.0, 0.0, 1.0])] + list(rng.normal(size=(6, 3))):
        p = saturation_point(cl, u)
        u_hat = u / np.linalg.norm(u)
        assert np.allclose(cmg_momentum(cl, p.delta), p.H_B, atol=1e-12)
        assert p.H_B @ u_hat == pytest.approx(momentum_envelope_along(cl, u_hat), rel=1e-12)
        c = classify_singularity(cl, p.delta)
        assert c.kind == "elliptic" and c.external
        assert np.allclose(c.u_B, u_hat, atol=1e-8)
    # along z every gimbal is at 90 deg and |H| = 4 h sin(beta) (Wie 2008, section 7.3)
    p = saturation_point(cl, [0, 0, 1])
    assert np.allclose(p.delta, np.full(4, 90 * DEG))
    assert p.H_B[2] == pytest.approx(4 * 0.8 * math.sin(PYRAMID_SKEW_RAD))


def _null_motion_residual(cl, d0, eps):
    """min |H(d) - H(d0)| / h over |d - d0| = eps: ~0 when null motion leaves d0, O(eps^2) when it cannot."""
    H0 = cmg_momentum(cl, d0)
    best = np.inf
    rng = np.random.default_rng(0)
    for _ in range(12):
        v0 = rng.normal(size=d0.size)

        def f(v):
            return (cmg_momentum(cl, d0 + eps * v / np.linalg.norm(v)) - H0) / cl.h_nominal

        best = min(best, np.linalg.norm(least_squares(f, v0, xtol=1e-15, ftol=1e-15, gtol=1e-15).fun))
    return best


@pytest.mark.parametrize(
    "signs, u",
    [
        ((1, 1, 1, -1), (1.0, 0.0, 0.0)),  # Wie's elliptic internal singularity
        ((1, 1, 1, 1), (0.3, -0.5, 0.8)),  # saturation
        ((1, 1, 1, -1), (0.3, 0.5, 0.8)),
        ((1, -1, 1, -1), (1.0, 0.0, 0.0)),
        ((1, 1, -1, -1), (0.3, 0.5, 0.8)),
        ((-1, 1, 1, 1), (1.0, 0.0, 0.0)),
    ],
)
def test_classification_matches_an_independent_search_for_null_motion(signs, u):
    """Definition of the classes: null motion (gimbal motion at constant H) leaves a hyperbolic state and not
    an elliptic one. Searched numerically (scipy least squares on a sphere of radius eps in gimbal space)."""
    cl = pyramid_cluster()
    p = singular_surface_point(cl, u, signs)
    assert singular_direction(cl, p.delta).sigma_min < 1e-12
    c = classify_singularity(cl, p.delta)
    eps = 0.05
    res = _null_motion_residual(cl, p.delta, eps)
    if c.kind == "elliptic":
        assert res > 0.05 * eps**2
    else:
        assert c.kind == "hyperbolic"
        assert res < 1e-3 * eps**2


def test_nonsingular_and_degenerate_states_and_the_twin():
    cl = pyramid_cluster()
    c = classify_singularity(cl, np.zeros(4))  # the zero-momentum state has full rank
    assert c.kind == "nonsingular" and c.sigma_min > 0.5 and c.Q_eigenvalues.size == 0
    p = singular_surface_point(cl, [1.0, 1.0, 0.0], [1, -1, 1, -1])  # H = (-1.15, 1.15, 0): Q = 0
    assert classify_singularity(cl, p.delta).kind == "degenerate"
    tw = twin_cluster(h_Nms=0.5)  # 2-D torque space: saturated when both spins point along u
    s = saturation_point(tw, [1.0, 0.0, 0.0])
    assert np.allclose(s.H_B, [1.0, 0.0, 0.0], atol=1e-12)
    k = classify_singularity(tw, s.delta)
    assert k.kind == "elliptic" and k.external
    anti = singular_surface_point(tw, [1.0, 0.0, 0.0], [1, -1])  # spins opposed: H = 0, hyperbolic
    assert np.allclose(anti.H_B, 0.0, atol=1e-12)
    assert classify_singularity(tw, anti.delta).kind in ("hyperbolic", "degenerate")


def test_bad_input():
    cl = pyramid_cluster()
    with pytest.raises(CMGGeometryError, match="along gimbal axis 0"):
        singular_surface_point(cl, cl.gimbal_axes_B[:, 0])
    with pytest.raises(CMGGeometryError, match="signs"):
        singular_surface_point(cl, [1, 0, 0], [1, 0, 1, 1])
    with pytest.raises(CMGGeometryError, match=r"delta has shape \(3,\)"):
        singular_direction(cl, np.zeros(3))
