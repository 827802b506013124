"""Power (seed section 11): solar panels (cosine law, eclipse, distance), constant loads, the battery
on the plant's power bus (energy balance, state-of-charge limits), scenario keys and summary."""

from __future__ import annotations

import copy
import datetime as dt

import casadi as ca
import numpy as np
import pytest

from adcs_opt.conventions import AU_M
from adcs_opt.models.context import ENV_SIZE, PlantContext, pack_env
from adcs_opt.models.plant import build_plant
from adcs_opt.models.power import Battery, ConstantLoads, PowerParameterError, SolarArray, SolarArrayError
from adcs_opt.scenario import ScenarioError, parse_scenario
from adcs_opt.sim.engine import run
from adcs_opt.sim.results import make_result
from adcs_opt.sim.setup import build_simulation

FACES = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]]


def _power(sa, sun_B, *, illumination=1.0, distance=AU_M):
    env = pack_env(r_I=[7e6, 0, 0], sun_I=sun_B, illumination=illumination, sun_distance=distance)
    ctx = PlantContext.build(
        t=0.0, q_BI=np.array([0, 0, 0, 1.0]), omega_BI_B=np.zeros(3), env_vector=env, J_B=np.eye(3)
    )
    return sa.evaluate(ctx, None, None, None).outputs


def test_cosine_law_eclipse_and_distance():
    sa = SolarArray(FACES, [7.0, 7.0, 5.0, 5.0])
    s = np.array([np.cos(0.3), np.sin(0.3), 0.0])
    out = _power(sa, s)
    expected = 7.0 * np.cos(0.3) + 5.0 * np.sin(0.3)  # only the +x and +y faces see the sun
    assert float(out["generated_power"]) == pytest.approx(expected, rel=1e-14)
    np.testing.assert_allclose(out["panel_power"], [7.0 * np.cos(0.3), 0.0, 5.0 * np.sin(0.3), 0.0], rtol=1e-14)
    assert float(_power(sa, s, illumination=0.0)["generated_power"]) == 0.0
    assert float(_power(sa, s, illumination=0.4)["generated_power"]) == pytest.approx(0.4 * expected)
    assert float(_power(sa, s, distance=2 * AU_M)["generated_power"]) == pytest.approx(expected / 4)


def test_numpy_casadi_parity():
    sa = SolarArray(FACES, [7.0, 7.0, 5.0, 5.0])
    q, env = ca.SX.sym("q", 4), ca.SX.sym("env", ENV_SIZE)
    ctx = PlantContext.build(t=0.0, q_BI=q, omega_BI_B=ca.SX.zeros(3), env_vector=env, J_B=np.eye(3))
    f = ca.Function("p", [q, env], [sa.evaluate(ctx, None, None, None).outputs["generated_power"]])
    qv = np.array([0.1, -0.2, 0.3, 0.9]) / np.linalg.norm([0.1, -0.2, 0.3, 0.9])
    e = pack_env(r_I=[7e6, 0, 0], sun_I=[0.6, 0.0, 0.8], illumination=1.0)
    ctx_np = PlantContext.build(t=0.0, q_BI=qv, omega_BI_B=np.zeros(3), env_vector=e, J_B=np.eye(3))
    assert float(f(qv, e)) == pytest.approx(float(sa.evaluate(ctx_np, None, None, None).outputs["generated_power"]))


def test_parameter_errors():
    with pytest.raises(SolarArrayError, match="peak_power_W"):
        SolarArray(FACES, [1.0, 2.0])
    with pytest.raises(SolarArrayError, match="zero vector"):
        SolarArray([[0, 0, 0]], [1.0])


CUBE = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
ENERGY_STATES = ("generated", "consumed", "lost", "curtailed", "unserved")


def _scenario(*, duration_s=600.0, panels_W=2.0, battery=None, obc_W=0.5, gyro_W=0.2):
    """A 3U-like spacecraft in the ORCASat orbit (seed Table 3) tumbling slowly, with magnetorquers (no
    control law: zero command), a magnetometer and a gyro, six body-mounted panels and a battery. The
    run starts in sunlight; one orbit (5554 s) crosses the umbra."""
    power = {"battery": {"capacity_Wh": 20.0, "initial_soc": 0.8, **(battery or {})}}
    if panels_W is not None:
        power["panels"] = [{"normal": n, "peak_power_W": panels_W} for n in CUBE]
    return {
        "simulation": {
            "duration_s": duration_s,
            "step_s": 0.5,
            "obc_period_s": 1.0,
            "log_period_s": 10.0,
            "seed": 1,
            "epoch_utc": dt.datetime(2022, 1, 1, 19, tzinfo=dt.UTC),
        },
        "orbit": {
            "semi_major_axis_km": 6768.24,
            "eccentricity": 0.00005,
            "inclination_deg": 51.64,
            "raan_deg": 117.76,
            "arg_perigee_deg": 34.8,
            "mean_anomaly_deg": 60.0,
        },
        "spacecraft": {"mass_kg": 3.6, "inertia_kg_m2": [[0.003, 0, 0], [0, 0.007, 0], [0, 0, 0.008]]},
        "initial_state": {"q": [0, 0, 0, 1.0], "omega_BI_B_rad_s": [0.01, 0.02, 0.03]},
        "environment": {"field_model": "igrf"},
        "actuators": {"magnetorquers": {"max_dipole_Am2": 0.2}},
        "sensors": {"magnetometer": {"period_s": 1.0}, "gyro": {"period_s": 1.0, "power_W": gyro_W}},
        "obc": {"power_W": obc_W},
        "power": power,
    }


def _run(data):
    sim = build_simulation(parse_scenario(data, name="power"), compile=False)
    return make_result(sim, run(sim))


def _balance_residual_J(frame):
    """generated - consumed - (E - E0) - lost - curtailed + unserved at the last row [J], and its scale."""
    last, first = frame.iloc[-1], frame.iloc[0]
    e = {k: last[f"battery.energy_{k} [J]"] for k in ENERGY_STATES}
    stored = last["battery.energy [J]"] - first["battery.energy [J]"]
    residual = e["generated"] - e["consumed"] - stored - e["lost"] - e["curtailed"] + e["unserved"]
    return residual, max(e["generated"], e["consumed"], abs(stored))


def test_orbit_umbra_balance_and_summary():
    res = _run(_scenario(duration_s=5554.0))
    f, s = res.frame, res.summary.iloc[0]
    ill = f["env.illumination [-]"].to_numpy()
    umbra = ill == 0.0
    assert umbra.sum() > 100  # about 35 min of umbra in this orbit
    assert np.all(f["power_generated [W]"].to_numpy()[umbra] == 0.0)
    assert np.all(f["solar_array.generated_power [W]"].to_numpy()[umbra] == 0.0)
    assert f["power_generated [W]"].to_numpy()[~umbra].min() > 0.0  # six faces: always one lit in sunlight
    # Consumption: the actuators' electrical power from their models plus the sensors and the OBC.
    loads = f[["loads.load_power_mag [W]", "loads.load_power_gyro [W]", "loads.load_power_obc [W]"]].sum(axis=1)
    np.testing.assert_allclose(f["power_consumed [W]"], loads + f["mtq.power [W]"], rtol=1e-14)
    assert f["loads.load_power_mag [W]"].iloc[0] == 0.05 and f["loads.load_power_gyro [W]"].iloc[0] == 0.2
    # The balance of the integrated energies closes to round-off (all six energies share one RK4).
    residual, scale = _balance_residual_J(f)
    assert scale > 1e4 and abs(residual) < 1e-11 * scale
    # The instantaneous balance: generated - consumed = dE/dt + loss + curtailed - unserved.
    net = f["power_generated [W]"] - f["power_consumed [W]"]
    parts = f[[f"battery.{k}_power [W]" for k in ("charge", "loss", "curtailed")]].sum(axis=1)
    np.testing.assert_allclose(net, parts - f["battery.unserved_power [W]"], rtol=0, atol=1e-13)
    soc = f["battery.soc [-]"].to_numpy()
    assert np.all((soc >= 0.2) & (soc <= 1.0))
    assert soc[umbra].max() < soc.max()  # discharging in umbra
    for key in ("mean_consumed_power_W", "peak_consumed_power_W", "mean_generated_power_W", "min_soc", "final_soc"):
        assert np.isfinite(s[key]), key
    assert s["peak_consumed_power_W"] >= s["mean_consumed_power_W"] > 0
    assert s["mean_power_balance_W"] == pytest.approx(s["mean_generated_power_W"] - s["mean_consumed_power_W"])
    assert s["min_soc"] == pytest.approx(soc.min()) and s["completed"]
    assert s["curtailed_energy_Wh"] == 0.0 and s["unserved_energy_Wh"] == 0.0


def test_overcharge_is_curtailed_at_max_soc():
    # 1 W h, 72 J below the limit and up to ~3.5 W of surplus in sunlight: full within about half a
    # minute, then the surplus is shunted (logged as curtailed).
    battery = {"capacity_Wh": 1.0, "initial_soc": 0.88, "max_soc": 0.9}
    res = _run(_scenario(duration_s=300.0, panels_W=3.0, battery=battery))
    f, s = res.frame, res.summary.iloc[0]
    soc = f["battery.soc [-]"].to_numpy()
    assert soc.max() <= 0.9 and soc[-1] > 0.9 - 0.01  # inside the taper band below the limit, never above
    assert s["curtailed_energy_Wh"] > 0.5 * 200 / 3600 and s["unserved_energy_Wh"] == 0.0
    residual, scale = _balance_residual_J(f)
    assert abs(residual) < 1e-11 * scale


def test_overdischarge_is_unserved_at_min_soc():
    # No panels, a 5 W computer, 36 J above the lower limit: empty within seconds, then the demand
    # goes unserved (logged).
    battery = {"capacity_Wh": 1.0, "initial_soc": 0.21}
    res = _run(_scenario(duration_s=120.0, panels_W=None, obc_W=5.0, battery=battery))
    f, s = res.frame, res.summary.iloc[0]
    soc = f["battery.soc [-]"].to_numpy()
    assert soc.min() >= 0.2 and soc[-1] < 0.2 + 0.01
    assert s["unserved_energy_Wh"] > 5.0 * 60 / 3600 and s["curtailed_energy_Wh"] == 0.0
    assert s["mean_generated_power_W"] == 0.0
    residual, scale = _balance_residual_J(f)
    assert abs(residual) < 1e-11 * scale


@pytest.mark.parametrize("soc", [0.2, 0.203, 0.5, 0.895, 0.9])
@pytest.mark.parametrize("net_W", [-3.0, 0.0, 2.5])
def test_battery_instantaneous_balance_and_efficiencies(soc, net_W):
    b = Battery(
        capacity_Wh=1.0, initial_soc=0.5, min_soc=0.2, max_soc=0.9, charge_efficiency=0.9, discharge_efficiency=0.8
    )
    x = np.array([soc * b.capacity_J, 0, 0, 0, 0, 0])
    con = b.store_energy(None, x, None, None, consumed_W=4.0, generated_W=4.0 + net_W)
    o = con.outputs
    assert con.x_dot[1] == 4.0 + net_W and con.x_dot[2] == 4.0 and con.x_dot[0] == o["charge_power"]
    assert net_W == pytest.approx(
        o["charge_power"] + o["loss_power"] + o["curtailed_power"] - o["unserved_power"], abs=1e-15
    )
    if 0.21 <= soc <= 0.89:  # outside the taper bands: the efficiencies alone
        expected = 0.9 * net_W if net_W > 0 else net_W / 0.8
        assert o["charge_power"] == pytest.approx(expected) and o["curtailed_power"] == o["unserved_power"] == 0.0
    if soc == 0.9 and net_W > 0:
        assert o["charge_power"] == 0.0 and o["curtailed_power"] == net_W
    if soc == 0.2 and net_W < 0:
        assert o["charge_power"] == 0.0 and o["unserved_power"] == -net_W


def test_battery_numpy_casadi_parity():
    b = Battery(capacity_Wh=2.0, initial_soc=0.5)
    x, net = ca.SX.sym("x", 6), ca.SX.sym("net")
    con = b.store_energy(None, x, None, None, consumed_W=1.0, generated_W=1.0 + net)
    f = ca.Function("battery", [x, net], [con.x_dot])
    for soc, n in [(0.5, 2.0), (0.995, 1.0), (0.205, -1.5), (0.7, -0.3)]:
        xv = np.array([soc * b.capacity_J, 1, 2, 3, 4, 5.0])
        ref = b.store_energy(None, xv, None, None, consumed_W=1.0, generated_W=1.0 + n).x_dot
        np.testing.assert_allclose(np.asarray(f(xv, n)).ravel(), np.asarray(ref, float).ravel(), rtol=1e-14, atol=1e-15)


def test_model_parameter_errors():
    with pytest.raises(PowerParameterError, match="capacity_Wh"):
        Battery(capacity_Wh=0.0)
    with pytest.raises(PowerParameterError, match="initial_soc"):
        Battery(capacity_Wh=1.0, initial_soc=0.1, min_soc=0.2)
    with pytest.raises(PowerParameterError, match="max_soc"):
        Battery(capacity_Wh=1.0, min_soc=0.5, max_soc=0.51, initial_soc=0.5)
    with pytest.raises(PowerParameterError, match="discharge_efficiency"):
        Battery(capacity_Wh=1.0, discharge_efficiency=1.5)
    with pytest.raises(PowerParameterError, match="loads_W"):
        ConstantLoads({"obc": -0.1})


def test_one_energy_store_per_plant():
    with pytest.raises(ValueError, match="one energy store"):
        build_plant(
            [Battery(capacity_Wh=1.0, name="b1"), Battery(capacity_Wh=1.0, name="b2")],
            J_B=np.eye(3),
            q0_BI=[0, 0, 0, 1.0],
            omega0_BI_B=np.zeros(3),
        )


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (lambda d: d["power"]["battery"].update(capacity_Wh=0.0), r"power\.battery\.capacity_Wh"),
        (lambda d: d["power"]["battery"].update(initial_soc=0.1), r"power\.battery\.initial_soc"),
        (lambda d: d["power"]["battery"].update(min_soc=0.5, max_soc=0.4), r"power\.battery\.max_soc"),
        (lambda d: d["power"]["battery"].update(charge_efficiency=0.0), r"power\.battery\.charge_efficiency"),
        (lambda d: d["power"]["battery"].update(discharge_efficiency=1.1), r"power\.battery\.discharge_efficiency"),
        (lambda d: d["power"]["battery"].update(capacity=1.0), r"power\.battery\.capacity"),
        (lambda d: d["power"].update(panels=[], battery=None) or d["power"].pop("battery"), r"power\.panels"),
        (lambda d: d["sensors"]["gyro"].update(power_W=-1.0), r"sensors\.gyro\.power_W"),
        (lambda d: d["obc"].update(power_W=1e3), r"obc\.power_W"),
    ],
)
def test_scenario_errors_name_the_key(edit, key):
    data = copy.deepcopy(_scenario())
    edit(data)
    with pytest.raises(ScenarioError, match=key):
        parse_scenario(data)


def test_obc_default_power_without_obc_table():
    data = _scenario()
    data.pop("obc")
    built = parse_scenario(data).built
    assert built.component("loads").loads_W == {"mag": 0.05, "gyro": 0.2, "obc": 0.4}
