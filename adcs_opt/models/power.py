"""Power (seed section 11, Power Analysis block): solar panels, constant loads and a battery on one bus.

Each panel ``i`` has an outward normal ``n_i`` (body frame) and the electrical power ``P_i`` it
delivers in full sun at normal incidence at 1 AU; it delivers

    P_i * illumination * max(0, n_i . s_B) * (1 AU / d_sun)^2

(the cosine law of the seed; the shadow fraction from the eclipse model). The consumption side is
every component's ``Contribution.power_consumed_W``: the actuators' electrical power from their
models and the :class:`ConstantLoads` of the sensors and the on-board computer. :func:`build_plant
<adcs_opt.models.plant.build_plant>` sums the bus and hands the net power to the :class:`Battery`,
whose stored energy is a plant state integrated by the same RK4 as the attitude.
"""

from __future__ import annotations

import numpy as np

from adcs_opt import backend as bk
from adcs_opt.conventions import AU_M
from adcs_opt.errors import AdcsOptError
from adcs_opt.models.context import PlantContext
from adcs_opt.models.plant import Contribution, EnergyStore, PlantComponent, Signal


class SolarArrayError(AdcsOptError):
    """Invalid solar-array parameter."""


class PowerParameterError(AdcsOptError):
    """Invalid constant-load or battery parameter."""


class SolarArray(PlantComponent):
    """Solar panels fixed to the body; logs ``generated_power`` [W] (total) and ``panel_power`` per panel.

    Parameters
    ----------
    normals_B : (N, 3) outward panel normals, body frame (normalised here).
    peak_power_W : (N,) power of each panel in full sun at normal incidence, 1 AU [W].
    """

    def __init__(self, normals_B, peak_power_W, *, name: str = "solar_array"):
        n = np.asarray(normals_B, dtype=float)
        p = np.asarray(peak_power_W, dtype=float).ravel()
        if n.ndim != 2 or n.shape[1] != 3 or n.shape[0] < 1 or not np.all(np.isfinite(n)):
            raise SolarArrayError(f"SolarArray.normals_B: got shape {n.shape}; allowed: (N, 3) finite, N >= 1")
        if np.any(np.linalg.norm(n, axis=1) < 1e-9):
            raise SolarArrayError("SolarArray.normals_B: a normal is the zero vector; allowed: non-zero vectors")
        if p.shape != (n.shape[0],) or not np.all(np.isfinite(p)) or np.any(p < 0):
            raise SolarArrayError(
                f"SolarArray.peak_power_W: got {p.tolist()}; allowed: {n.shape[0]} finite values >= 0 [W]"
            )
        self.normals_B = n / np.linalg.norm(n, axis=1, keepdims=True)
        self.peak_power_W = p
        self.name = name
        self.outputs = (Signal("generated_power", 1, "W"), Signal("panel_power", n.shape[0], "W"))

    def evaluate(self, ctx: PlantContext, x, u, p) -> Contribution:
        scale = ctx.env["illumination"] * (AU_M / ctx.env["sun_distance"]) ** 2
        panels = [
            self.peak_power_W[i] * scale * bk.fmax(bk.dot(bk.vec(*self.normals_B[i]), ctx.sun_B), 0.0)
            for i in range(self.normals_B.shape[0])
        ]
        total = sum(panels)
        return Contribution(outputs={"generated_power": total, "panel_power": bk.vec(*panels)}, power_generated_W=total)


class ConstantLoads(PlantComponent):
    """Loads that draw a constant electrical power: the sensors and the on-board computer.

    Parameters
    ----------
    loads_W : ``{load name: power [W]}``, each finite and >= 0 (an empty dict is allowed).

    Logs ``load_power`` [W], one column per load (``loads.load_power_<name> [W]``).
    """

    def __init__(self, loads_W: dict[str, float], *, name: str = "loads"):
        values = {str(k): float(v) for k, v in loads_W.items()}
        bad = {k: v for k, v in values.items() if not (np.isfinite(v) and v >= 0)}
        if bad:
            raise PowerParameterError(f"ConstantLoads.loads_W: got {bad}; allowed: finite powers >= 0 [W]")
        self.loads_W = values
        self.name = name
        self.outputs = (Signal("load_power", len(values), "W", tuple(values)),) if values else ()

    def evaluate(self, ctx: PlantContext, x, u, p) -> Contribution:
        if not self.loads_W:
            return Contribution(power_consumed_W=0.0)
        values = list(self.loads_W.values())
        return Contribution(outputs={"load_power": bk.vec(*values)}, power_consumed_W=float(sum(values)))


def _smoothstep(x):
    """``3 x^2 - 2 x^3`` of ``x`` clipped to [0, 1]: 0 .. 1 with zero slope at both ends (C1)."""
    c = bk.clip(x, 0.0, 1.0)
    return c * c * (3.0 - 2.0 * c)


class Battery(EnergyStore):
    """A battery on the power bus: stored energy as a state, charge and discharge efficiencies, and
    state-of-charge limits.

    With the bus's net power ``P = generated - consumed`` split into surplus ``s = max(P, 0)`` and
    deficit ``d = max(-P, 0)`` (so ``s - d = P`` exactly), the battery accepts ``g_c s`` and serves
    ``g_d d``, where the gates ``g_c = smoothstep((soc_max - soc) / band)`` and
    ``g_d = smoothstep((soc - soc_min) / band)`` fall from 1 to 0 over the last ``band`` of state of
    charge before each limit (a C1 taper, like the constant-voltage phase of a charger):

        dE/dt = eta_c g_c s - g_d d / eta_d

    The rest is logged: ``loss_power = (1 - eta_c) g_c s + (1 / eta_d - 1) g_d d`` (conversion
    losses), ``curtailed_power = (1 - g_c) s`` (surplus the full battery cannot take, shunted by the
    regulator) and ``unserved_power = (1 - g_d) d`` (demand the empty battery cannot meet), so that

        generated - consumed = dE/dt + loss + curtailed - unserved

    holds identically. States: ``energy`` [J] and the energies generated, consumed, lost, curtailed
    and unserved since the start [J], integrated by the same RK4 step as ``energy``: the balance of
    the integrated energies then holds to round-off, not only to the integration error. Outputs:
    ``soc`` [-], ``charge_power`` (dE/dt), ``loss_power``, ``curtailed_power``, ``unserved_power`` [W].
    Since ``dE/dt`` vanishes as the state of charge reaches either limit, it never leaves
    ``[min_soc, max_soc]``, provided the plant step ``h`` is short against the taper: the gate's
    steepest slope is ``1.5 / band``, so RK4 follows it without overshoot while
    ``|P| h < 0.5 band E_full`` (``E_full = 3600 capacity_Wh``; 18 J for a 1 W h battery, i.e. 36 W
    at h = 0.5 s; 360 J for 20 W h).

    Parameters
    ----------
    capacity_Wh : usable capacity at state of charge 1 [W h], > 0.
    initial_soc : state of charge at t = 0 [-], in [min_soc, max_soc].
    min_soc, max_soc : state-of-charge limits [-], 0 <= min_soc < max_soc <= 1, at least 2 ``band`` apart.
    charge_efficiency, discharge_efficiency : ``eta_c``, ``eta_d`` in (0, 1].
    band : width of the taper before each limit [-], in (0, 0.5].
    """

    states = (
        Signal("energy", 1, "J"),
        Signal("energy_generated", 1, "J"),
        Signal("energy_consumed", 1, "J"),
        Signal("energy_lost", 1, "J"),
        Signal("energy_curtailed", 1, "J"),
        Signal("energy_unserved", 1, "J"),
    )
    outputs = (
        Signal("soc", 1, "-"),
        Signal("charge_power", 1, "W"),
        Signal("loss_power", 1, "W"),
        Signal("curtailed_power", 1, "W"),
        Signal("unserved_power", 1, "W"),
    )

    def __init__(
        self,
        *,
        capacity_Wh: float,
        initial_soc: float = 1.0,
        min_soc: float = 0.2,
        max_soc: float = 1.0,
        charge_efficiency: float = 0.95,
        discharge_efficiency: float = 0.95,
        band: float = 0.01,
        name: str = "battery",
    ):
        def check(field, value, ok, allowed):
            if not (np.isfinite(value) and ok):
                raise PowerParameterError(f"Battery.{field}: got {value!r}; allowed: {allowed}")

        check("capacity_Wh", capacity_Wh, capacity_Wh > 0, "> 0 [W h]")
        check("band", band, 0 < band <= 0.5, "(0, 0.5]")
        check("min_soc", min_soc, 0 <= min_soc < 1, "[0, 1)")
        check("max_soc", max_soc, 0 < max_soc <= 1, "(0, 1]")
        check("max_soc", max_soc, max_soc - min_soc >= 2 * band, f">= min_soc + {2 * band} (twice the taper band)")
        check(
            "initial_soc",
            initial_soc,
            min_soc <= initial_soc <= max_soc,
            f"[min_soc, max_soc] = [{min_soc}, {max_soc}]",
        )
        check("charge_efficiency", charge_efficiency, 0 < charge_efficiency <= 1, "(0, 1]")
        check("discharge_efficiency", discharge_efficiency, 0 < discharge_efficiency <= 1, "(0, 1]")
        self.capacity_J = 3600.0 * float(capacity_Wh)
        self.initial_soc, self.min_soc, self.max_soc = float(initial_soc), float(min_soc), float(max_soc)
        self.charge_efficiency, self.discharge_efficiency = float(charge_efficiency), float(discharge_efficiency)
        self.band = float(band)
        self.name = name

    def initial_state(self, *, omega0_BI_B=None) -> np.ndarray:
        return np.array([self.initial_soc * self.capacity_J, 0.0, 0.0, 0.0, 0.0, 0.0])

    def evaluate(self, ctx: PlantContext, x, u, p) -> Contribution:  # the bus is needed: see store_energy
        return Contribution()

    def store_energy(self, ctx: PlantContext, x, u, p, *, consumed_W, generated_W) -> Contribution:
        eta_c, eta_d = self.charge_efficiency, self.discharge_efficiency
        soc = x[0] / self.capacity_J
        net = generated_W - consumed_W
        surplus, deficit = bk.fmax(net, 0.0), bk.fmax(-net, 0.0)
        g_c = _smoothstep((self.max_soc - soc) / self.band)
        g_d = _smoothstep((soc - self.min_soc) / self.band)
        accepted, served = g_c * surplus, g_d * deficit
        e_dot = eta_c * accepted - served / eta_d
        loss = (1.0 - eta_c) * accepted + (1.0 / eta_d - 1.0) * served
        curtailed, unserved = surplus - accepted, deficit - served
        return Contribution(
            x_dot=bk.vec(e_dot, generated_W, consumed_W, loss, curtailed, unserved),
            outputs={
                "soc": soc,
                "charge_power": e_dot,
                "loss_power": loss,
                "curtailed_power": curtailed,
                "unserved_power": unserved,
            },
        )
