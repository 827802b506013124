"""Closed loop: permanent magnet + two hysteresis rods damp a tumble and track the local field.

Case (our own, no published case fits a < 40 s test): ORCASat orbit and inertia (seed table 3:
a = 6768.24 km, i = 51.64 deg, J = diag(0.003, 0.007, 0.008) kg m^2), the CSSWE magnet (0.3 A m^2
along b1; Gerhardt & Palo 2010) and two HyMu-80 rods along b2 and b3 with the CSSWE apparent loop
(Hc = 12 A/m, Br = 0.004 T, Bs = 0.025 T), 95 mm long but 3 mm in diameter (9x the CSSWE rod volume).
CSSWE's 1 mm rods settle to 10 deg in 6.5 days from a faster tumble; 9x the dissipated energy per
cycle on a ~2.5x smaller inertia makes settling within ~a dozen orbits plausible. Initial tumble
3 deg/s about a random axis, IGRF-14 field from the scenario epoch 2022-01-01 19:00 UTC.
Stated result: after 8 orbits the magnet axis stays within 20 deg (mean < 10 deg) of the field and the rate
across the magnet axis is below 1 deg/s.
"""

from __future__ import annotations

import datetime as dt

import numpy as np

from adcs_opt.conventions import MU_EARTH_M3_S2
from adcs_opt.models.attitude import quat_to_dcm
from adcs_opt.models.environment import EnvironmentConfig, evaluate_environment
from adcs_opt.models.frames import julian_date, precession_dcm_MI
from adcs_opt.models.passive import HysteresisMaterial, HysteresisRod, PermanentMagnet
from adcs_opt.models.plant import build_plant
from adcs_opt.sim.integrators import rk4_multistep_function


def test_magnet_and_rods_damp_tumble_and_track_field():
    a, inc = 6768.24e3, np.deg2rad(51.64)
    n = np.sqrt(MU_EARTH_M3_S2 / a**3)
    period = 2 * np.pi / n
    h, orbits, chunk = 1.0, 10, 500
    steps = int(orbits * period / h) // chunk * chunk
    t = np.arange(2 * steps + 1) * h / 2
    u = n * t
    r = a * np.vstack([np.cos(u), np.sin(u) * np.cos(inc), np.sin(u) * np.sin(inc)])
    v = a * n * np.vstack([-np.sin(u), np.cos(u) * np.cos(inc), np.cos(u) * np.sin(inc)])
    # The case was set up with this orbit in the mean-of-date frame, I's definition until issue 15; I
    # is now the GCRS, so the orbit is rotated by the precession at the epoch (0.31 deg) to keep the
    # same orbit relative to the Earth, hence the same field history (unrotated, the ground track
    # moves by ~35 km and the settled mean angle from 9.0 to 10.3 deg: the tumble is chaotic).
    A_MI = np.asarray(precession_dcm_MI(julian_date(dt.datetime(2022, 1, 1, 19))))
    r, v = A_MI.T @ r, A_MI.T @ v
    env = evaluate_environment(
        t, r, v, epoch_utc=dt.datetime(2022, 1, 1, 19), config=EnvironmentConfig(sun=False, atmosphere="none")
    )
    vol = np.pi * 0.003**2 / 4 * 0.095
    mat = HysteresisMaterial(Hc=12.0, Br=0.004, Bs=0.025)
    comps = [
        PermanentMagnet([0.3, 0.0, 0.0]),
        HysteresisRod([0, 1, 0], volume_m3=vol, material=mat, name="rod_y"),
        HysteresisRod([0, 0, 1], volume_m3=vol, material=mat, name="rod_z"),
    ]
    rng = np.random.default_rng(1)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    plant = build_plant(
        comps, J_B=np.diag([0.003, 0.007, 0.008]), q0_BI=np.array([0, 0, 0, 1.0]), omega0_BI_B=np.deg2rad(3.0) * axis
    )
    sim = rk4_multistep_function(plant.dynamics, h, chunk)
    x = plant.x0
    tk, angle, rate = [], [], []
    for c in range(steps // chunk):
        x_end, traj = sim(c * chunk * h, x, np.zeros(0), env[:, 2 * c * chunk : 2 * (c + 1) * chunk + 1], plant.p0)
        traj = np.array(traj)
        x = np.array(x_end).ravel()
        x[0:4] /= np.linalg.norm(x[0:4])
        for k in range(0, chunk, 25):
            kk = c * chunk + k + 1
            b_B = quat_to_dcm(traj[0:4, k]) @ env[6:9, 2 * kk]
            tk.append(kk * h / period)
            angle.append(np.degrees(np.arccos(b_B[0] / np.linalg.norm(b_B))))
            rate.append(np.degrees(np.linalg.norm(traj[5:7, k])))
    tk, angle, rate = map(np.asarray, (tk, angle, rate))
    assert np.all(np.abs(x[7:9]) < 0.025)  # rod flux stays inside saturation
    first, settled = tk < 1.0, tk >= 8.0
    assert np.mean(angle[first]) > 45.0  # it starts far from the field
    assert np.max(angle[settled]) < 20.0, f"max angle after 8 orbits {np.max(angle[settled]):.1f} deg"
    assert np.mean(angle[settled]) < 10.0
    assert np.max(rate[settled]) < 1.0
    assert np.max(rate[first]) > 2.5
