"""Monte Carlo campaigns: dispersed runs of one scenario, serial or on dask.distributed.

Run ``i`` of a campaign draws its dispersed values (the scenario's ``[montecarlo]`` table,
:mod:`adcs_opt.scenario.sections.montecarlo`) from generators seeded by ``(campaign seed, i, quantity)``
(``numpy.random.SeedSequence`` spawn keys), so any run can be reproduced alone from its index, and
adding or removing one dispersion does not change the draws of the others. The dispersed values are
applied to the validated scenario (``dataclasses.replace`` on its frozen configs) and the run goes
through the public simulation API only: :func:`adcs_opt.sim.setup.build_simulation`,
:func:`adcs_opt.sim.engine.run`, :func:`adcs_opt.sim.results.make_result`.

A run is one row: ``run``, ``seed`` (its noise seed, ``simulation.seed``), one column per dispersed
value, every field of the run's summary, ``error`` (None for a completed run) and the timing columns
(:func:`is_timing_column`, the only ones that differ between two executions of the same run). A run that
raises, or whose summary says it did not complete, is a row with its error; the campaign goes on.

Each finished run is written at once as its own Parquet file ``DIR/runs.parquet/run-<index>.parquet``
(a temporary file renamed into place, so a killed process leaves no partial file); ``resume=True``
runs only the indices that have no file yet, so nothing is lost or repeated. The end of a campaign
writes ``DIR/summary.json`` (run counts, the aggregate real-time factor, mean / standard deviation /
95th percentile of every numeric metric) and ``DIR/distributions.png``.

Execution: in-process for one worker; otherwise a ``distributed.LocalCluster`` of worker processes
with one thread each, or an existing cluster by scheduler address. The native code of a run is
compiled once and cached on disk (``$ADCS_OPT_CACHE``, keyed by a hash of the Function), so runs that
share the compiled structure only load it: dispersions of the initial rates, attitude, inertia (a
plant parameter), gyro turn-on bias (a sensor state) and noise seed all do. On a cluster the first
run is a pilot, alone, so that the workers do not all compile the same code at once. A magnetometer-bias
dispersion changes constants inside the compiled closed loop, so each such run compiles its own (with
the compiled ORCASat loop: 3.5-4 s per run, against 0.5 s for one orbit once compiled). A run is
built afresh (``build_simulation``, about 0.015 s for ORCASat): the public API has no way to change the
initial state, inertia or sensor constants of a built simulation.

On a cluster, runs are sent in batches (one task: several runs, their rows returned together) whose
size :class:`BatchTuner` chooses from two measurements: the round-trip cost of a dask task (measured
at the start of the campaign, 5-15 ms on two local workers) and the mean wall time of the runs
finished so far; a batch keeps the task overhead under 1 % of its runs' time, and at most two tasks per
worker are in flight.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from adcs_opt.scenario.errors import ScenarioError
from adcs_opt.scenario.model import Scenario
from adcs_opt.scenario.sections.montecarlo import QUANTITIES, MonteCarloConfig

RUNS_DATASET = "runs.parquet"
CAMPAIGN_FILE = "campaign.json"
SUMMARY_FILE = "summary.json"
PLOT_FILE = "distributions.png"

#: Row columns that measure the execution rather than the run (they differ between two executions).
TIMING_COLUMNS = ("wall_time_s", "build_time_s", "real_time_factor", "run_wall_time_s", "session", "finished_unix_s")


def is_timing_column(name: str) -> bool:
    """A column that measures the execution (:data:`TIMING_COLUMNS`, or any ``*_time_s`` field a
    summary may add): excluded from the metrics and from run-to-run comparisons."""
    return name in TIMING_COLUMNS or name.endswith("_time_s")


#: Row columns that identify a run or report on it, not metrics.
ID_COLUMNS = ("run", "seed", "error", "scenario", "completed")

_NOISE_STREAM = 0  #: spawn-key stream of the noise seed (a quantity's stream: :func:`_quantity_stream`)
_AXES = "xyz"
_MAX_SEED = 2**63 - 1


# ---------------------------------------------------------------------------------------- draws
@dataclass(frozen=True)
class RunDraw:
    """The random draws of one run: its noise seed and, per dispersed quantity, its raw draw
    (offsets in the unit of the ``[montecarlo]`` sub-table's name)."""

    index: int
    seed: int
    draws: dict[str, np.ndarray] = field(default_factory=dict)


def montecarlo_config(scenario: Scenario) -> MonteCarloConfig:
    """The scenario's ``[montecarlo]`` table, or the default (per-run noise seeds only)."""
    return scenario.sections.get("montecarlo", MonteCarloConfig())


def campaign_seed(scenario: Scenario) -> int:
    cfg = montecarlo_config(scenario)
    return scenario.simulation.seed if cfg.seed is None else cfg.seed


def _generator(seed: int, index: int, stream: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index, stream)))


def _quantity_stream(name: str) -> int:
    """Spawn-key stream of a dispersed quantity: from its name, so that adding, removing or
    reordering quantities never changes the draws of the others."""
    return 1 + int.from_bytes(hashlib.sha256(name.encode()).digest()[:4], "little")


def draw_run(scenario: Scenario, index: int) -> RunDraw:
    """The draws of run ``index`` (a pure function of the scenario and the index)."""
    if index < 0:
        raise ValueError(f"run index must be >= 0, got {index}")
    cfg = montecarlo_config(scenario)
    seed = campaign_seed(scenario)
    if cfg.noise_seed == "per_run":
        noise_seed = int(_generator(seed, index, _NOISE_STREAM).integers(0, _MAX_SEED, endpoint=True))
    else:
        noise_seed = scenario.simulation.seed
    draws = {
        d.name: d.draw(_generator(seed, index, _quantity_stream(d.name)), QUANTITIES[d.name].size)
        for d in cfg.dispersions
    }
    return RunDraw(index=index, seed=noise_seed, draws=draws)


def _replace_sensor(sensors_cfg, kind: str, **changes):
    i = sensors_cfg.kinds.index(kind)
    sensor = dataclasses.replace(sensors_cfg.sensors[i], **changes)
    return dataclasses.replace(sensors_cfg, sensors=sensors_cfg.sensors[:i] + (sensor,) + sensors_cfg.sensors[i + 1 :])


def dispersed_scenario(scenario: Scenario, draw: RunDraw) -> tuple[Scenario, dict[str, float]]:
    """Apply ``draw`` to ``scenario``: the run's scenario and its dispersed values by column name.

    Raises :class:`ScenarioError` (key ``montecarlo.<quantity>``) when a drawn value leaves the
    loader's limits (a body rate above 100 rad/s, a non-physical inertia).
    """
    from adcs_opt.models.attitude import quat_mul, rotation_vector_to_quat
    from adcs_opt.scenario.loader import MAX_RATE_RAD_S, check_inertia

    values: dict[str, float] = {}
    sim_cfg = dataclasses.replace(scenario.simulation, seed=draw.seed)
    init, craft, sections = scenario.initial_state, scenario.spacecraft, dict(scenario.sections)
    d = draw.draws
    if "initial_rate_deg_s" in d:
        w = init.omega_BI_B + np.radians(d["initial_rate_deg_s"])
        if np.max(np.abs(w)) > MAX_RATE_RAD_S:
            raise ScenarioError(
                "montecarlo.initial_rate_deg_s", w.tolist(), f"dispersed rates must stay within {MAX_RATE_RAD_S} rad/s"
            )
        init = dataclasses.replace(init, omega_BI_B=w)
        values.update({f"initial_rate_{a} [deg/s]": float(v) for a, v in zip(_AXES, np.degrees(w))})
    if "initial_attitude_deg" in d:
        dq = np.asarray(rotation_vector_to_quat(np.radians(d["initial_attitude_deg"])), float)
        q = np.asarray(quat_mul(dq, init.q), float)  # A(dq q) = A(dq) A(q): a rotation of the body
        init = dataclasses.replace(init, q=q / np.linalg.norm(q))
        values.update({f"initial_attitude_{a} [deg]": float(v) for a, v in zip(_AXES, d["initial_attitude_deg"])})
        values["initial_attitude_angle [deg]"] = float(np.linalg.norm(d["initial_attitude_deg"]))
    if "inertia_fraction" in d:
        lam, R = np.linalg.eigh(craft.inertia_B)
        lam_new = lam * (1.0 + d["inertia_fraction"])
        J = R @ np.diag(lam_new) @ R.T
        J = check_inertia("montecarlo.inertia_fraction", 0.5 * (J + J.T))
        craft = dataclasses.replace(craft, inertia_B=J)
        values.update({f"inertia_{k + 1} [kg m^2]": float(v) for k, v in enumerate(lam_new)})
    if "magnetometer_bias_nT" in d:
        sensors = sections["sensors"]
        bias = np.asarray(sensors.by_kind("magnetometer").bias_T) + 1e-9 * d["magnetometer_bias_nT"]
        sections["sensors"] = _replace_sensor(sensors, "magnetometer", bias_T=tuple(float(b) for b in bias))
        values.update({f"magnetometer_bias_{a} [nT]": float(v) for a, v in zip(_AXES, 1e9 * bias)})
    if "gyro_bias_deg_s" in d:
        bias = np.radians(d["gyro_bias_deg_s"])
        sections["sensors"] = _replace_sensor(sections["sensors"], "gyro", initial_bias=tuple(float(b) for b in bias))
        values.update({f"gyro_bias_{a} [deg/s]": float(v) for a, v in zip(_AXES, d["gyro_bias_deg_s"])})
    run_scenario = dataclasses.replace(
        scenario, simulation=sim_cfg, initial_state=init, spacecraft=craft, sections=sections
    )
    return run_scenario, values


def with_duration(scenario: Scenario, duration_s: float | None) -> Scenario:
    """``scenario`` with another simulated duration (None: unchanged); checked like the loader's key."""
    if duration_s is None:
        return scenario
    obc = scenario.simulation.obc_period_s
    if not (math.isfinite(duration_s) and obc <= duration_s <= 1e8):
        raise ScenarioError("--duration", duration_s, f"must lie between one on-board period ({obc} s) and 1e8 s")
    return dataclasses.replace(scenario, simulation=dataclasses.replace(scenario.simulation, duration_s=duration_s))


# ---------------------------------------------------------------------------------------- one run
def _plain(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    return v


#: Simulations built in this process, by structure (what a run changes beyond its initial conditions and
#: seed): the runs of a campaign that disperse only those reuse the built plant, flight software, compiled
#: loop and environment (:func:`adcs_opt.sim.setup.with_initial_conditions`). A few entries at most.
_BUILT: dict[str, Any] = {}
_BUILT_MAX = 4


def _structure_key(scenario: Scenario) -> str:
    """Everything a built simulation depends on except ``[initial_state]`` and the seed."""
    sim_cfg = dataclasses.replace(scenario.simulation, seed=0)
    return repr((scenario.name, scenario.orbit, sim_cfg, scenario.spacecraft, scenario.sections))


def simulation_for(scenario: Scenario, *, nominal: Scenario | None = None):
    """A built simulation of ``scenario``: a reused one of the same structure with this scenario's
    initial conditions and seed, or a new build (identical results either way: tested).

    With ``nominal`` (the campaign's undispersed scenario) the flight software is built with the
    nominal spacecraft and ``scenario``'s inertia is the plant's *true* inertia: an inertia dispersion
    is then what the on-board software does not know, as in flight.
    """
    from adcs_opt.sim.setup import build_simulation, with_initial_conditions

    design = scenario if nominal is None else dataclasses.replace(scenario, spacecraft=nominal.spacecraft)
    key = _structure_key(design)
    base = _BUILT.get(key)
    if base is None:
        base = build_simulation(design)
        if len(_BUILT) >= _BUILT_MAX:
            _BUILT.pop(next(iter(_BUILT)))
        _BUILT[key] = base
    true_J = None if nominal is None else scenario.spacecraft.inertia_B
    return with_initial_conditions(base, scenario, true_inertia_B=true_J)


def run_one(scenario: Scenario, index: int) -> dict[str, Any]:
    """Run ``index`` of the campaign over ``scenario``: its row (never raises for a failing run)."""
    from adcs_opt.sim.engine import run
    from adcs_opt.sim.results import make_result

    t0 = time.perf_counter()
    draw = draw_run(scenario, index)
    row: dict[str, Any] = {"run": index, "seed": draw.seed}
    error = None
    try:
        run_scenario, values = dispersed_scenario(scenario, draw)
        row.update(values)
        sim = simulation_for(run_scenario, nominal=scenario)
        raw = run(sim)
        result = make_result(sim, raw)
        row.update({k: _plain(v) for k, v in result.summary.iloc[0].items()})
        if result.error is not None or not row.get("completed", False):
            error = result.error or "the run did not complete"
    except Exception as exc:  # noqa: BLE001 -- a failing run is recorded as a row; the campaign goes on
        error = f"{type(exc).__name__}: {exc}"
    row["completed"] = error is None
    row["error"] = error
    row["run_wall_time_s"] = time.perf_counter() - t0
    return row


def run_batch(scenario: Scenario, indices: Sequence[int]) -> list[dict[str, Any]]:
    """The rows of several runs (one dask task)."""
    return [run_one(scenario, i) for i in indices]


# ---------------------------------------------------------------------------------------- storage
def _part_path(dataset: Path, index: int) -> Path:
    return dataset / f"run-{index:07d}.parquet"


def write_row(dataset: Path, row: dict[str, Any]) -> Path:
    """Write one row as ``run-<index>.parquet`` in the dataset folder, atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    dataset.mkdir(parents=True, exist_ok=True)
    columns = {}
    for k, v in row.items():
        if k == "error" or v is None or isinstance(v, str):  # None: a text field without text (numbers are NaN)
            columns[k] = pa.array([v], type=pa.string())
        elif isinstance(v, bool):
            columns[k] = pa.array([v], type=pa.bool_())
        elif k in ("run", "seed", "session"):
            columns[k] = pa.array([int(v)], type=pa.int64())
        else:
            columns[k] = pa.array([float(v)], type=pa.float64())
    final = _part_path(dataset, int(row["run"]))
    tmp = dataset / f".{final.name}.{os.getpid()}.tmp"  # a leading dot: ignored by Parquet readers
    pq.write_table(pa.table(columns), tmp)
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, final)
    return final


def _write_json(path: Path, data: dict) -> None:
    """Write JSON atomically (temporary file + rename): a killed process leaves the old file or the new."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data, indent=2, default=str))
    os.replace(tmp, path)


def completed_indices(out_dir: str | Path) -> set[int]:
    """Run indices that have a row in ``DIR/runs.parquet``."""
    dataset = Path(out_dir) / RUNS_DATASET
    if not dataset.is_dir():
        return set()
    return {int(p.stem.split("-")[1]) for p in dataset.glob("run-*.parquet")}


def read_runs(out_dir: str | Path):
    """All rows of a campaign as a DataFrame sorted by run index (columns may differ between part
    files, e.g. a run that failed before its summary: they are united, missing values NaN)."""
    import pandas as pd
    import pyarrow.parquet as pq

    dataset = Path(out_dir) / RUNS_DATASET
    parts = sorted(dataset.glob("run-*.parquet")) if dataset.is_dir() else []
    if not parts:
        return pd.DataFrame(columns=["run", "seed", "error"])
    frames = [pq.read_table(p).to_pandas() for p in parts]
    return pd.concat(frames, ignore_index=True).sort_values("run").reset_index(drop=True)


def metric_columns(frame) -> list[str]:
    """Numeric columns that are run results (not identifiers, timing or dispersed values)."""
    return [
        c
        for c in frame.columns
        if c not in ID_COLUMNS and not is_timing_column(c) and not _is_dispersion_column(c) and _numeric(frame[c])
    ]


def dispersion_columns(frame) -> list[str]:
    return [c for c in frame.columns if _is_dispersion_column(c)]


_DISPERSION_PREFIXES = ("initial_rate_", "initial_attitude_", "inertia_", "magnetometer_bias_", "gyro_bias_")


def _is_dispersion_column(c: str) -> bool:
    return c.startswith(_DISPERSION_PREFIXES) and "[" in c


def _numeric(series) -> bool:
    import pandas as pd

    return pd.api.types.is_numeric_dtype(series) and not pd.api.types.is_bool_dtype(series)


# ---------------------------------------------------------------------------------------- campaign
@dataclass
class CampaignResult:
    """What :func:`run_campaign` did: the rows, the summary written to ``summary.json``, the files."""

    frame: Any
    summary: dict[str, Any]
    paths: list[Path]
    interrupted: bool = False


def _fingerprint(source_text: str, duration_s: float | None) -> str:
    return hashlib.sha256(f"{source_text}\n--duration={duration_s!r}".encode()).hexdigest()


def _stats(values: np.ndarray) -> dict[str, float | None]:
    v = values[np.isfinite(values)]
    if v.size == 0:
        return {"mean": None, "std": None, "p95": None, "min": None, "max": None, "n": 0}
    return {
        "mean": float(v.mean()),
        "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,
        "p95": float(np.percentile(v, 95)),
        "min": float(v.min()),
        "max": float(v.max()),
        "n": int(v.size),
    }


def summarise_campaign(frame, *, sessions: list[float], now_unix_s: float, extra: dict | None = None) -> dict:
    """Campaign summary: counts, aggregate real-time factor, statistics of every numeric metric.

    The aggregate real-time factor is the simulated time of every run over the campaign's wall time:
    the sum over sessions (a run of the command, resumed ones included) of the time from the
    session's start to its last finished run (to ``now_unix_s`` for the last session).
    """
    n = len(frame)
    completed = frame["completed"].fillna(False).astype(bool) if n else frame.get("completed")
    n_ok = int(completed.sum()) if n else 0
    wall = 0.0
    for k, start in enumerate(sessions):
        if k == len(sessions) - 1:
            wall += max(0.0, now_unix_s - start)
        elif n and "session" in frame:
            ends = frame.loc[frame["session"] == k, "finished_unix_s"]
            if len(ends):
                wall += max(0.0, float(ends.max()) - start)
    simulated = float(np.nansum(frame["simulated_s"].to_numpy(float))) if n and "simulated_s" in frame else 0.0
    ok = frame[completed] if n else frame
    summary = {
        "runs": n,
        "completed": n_ok,
        "failed": n - n_ok,
        "aggregate_real_time_factor": simulated / wall if wall > 0 else None,
        "simulated_s": simulated,
        "campaign_wall_time_s": wall,
        "sessions": len(sessions),
        **(extra or {}),
        "metrics": {c: _stats(ok[c].to_numpy(float)) for c in metric_columns(frame)} if n else {},
        "dispersions": {c: _stats(frame[c].to_numpy(float)) for c in dispersion_columns(frame)} if n else {},
        "failures": (
            {int(r): str(e) for r, e in zip(frame.loc[~completed, "run"], frame.loc[~completed, "error"])} if n else {}
        ),
    }
    return summary


def _varies(v: np.ndarray) -> bool:
    """More than rounding differences between the finite values."""
    v = v[np.isfinite(v)]
    return v.size > 1 and float(np.ptp(v)) > 1e-9 * max(float(np.max(np.abs(v))), 1e-300)


def plot_distributions(frame, path: str | Path) -> Path | None:
    """Histograms of the numeric metrics of the completed runs (mean and 95th percentile marked)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = frame[frame["completed"].fillna(False).astype(bool)] if len(frame) else frame
    cols = [c for c in metric_columns(frame) if np.isfinite(ok[c].to_numpy(float)).any()] if len(ok) else []
    varying = [c for c in cols if _varies(ok[c].to_numpy(float))]
    constant = [c for c in cols if c not in varying]
    if not varying:
        return None
    from matplotlib.ticker import MaxNLocator

    ncols = min(3, len(varying))
    nrows = math.ceil(len(varying) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.4 * ncols, 3.1 * nrows + 0.9), squeeze=False)
    for ax, c in zip(axes.flat, varying):
        v = ok[c].to_numpy(float)
        v = v[np.isfinite(v)]
        ax.hist(v, bins=min(30, max(5, int(np.sqrt(v.size)) + 1)), color="#4c72b0", alpha=0.85, edgecolor="white")
        mean, p95 = float(v.mean()), float(np.percentile(v, 95))
        ax.axvline(mean, color="k", lw=1.4)
        ax.axvline(p95, color="#c44e52", lw=1.4, ls="--")
        ax.set_title(f"{c}\nmean {mean:.4g}, std {v.std(ddof=1) if v.size > 1 else 0.0:.3g}, p95 {p95:.4g}", fontsize=9)
        ax.set_ylabel("runs", fontsize=9)
        ax.xaxis.set_major_locator(MaxNLocator(nbins=5))
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4), useMathText=True)
        ax.tick_params(labelsize=8)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(varying) :]:
        ax.axis("off")
    failed = len(frame) - len(ok)
    title = f"Monte Carlo: {len(ok)} completed runs" + (f", {failed} failed (not shown)" if failed else "")
    fig.suptitle(f"{title}   (solid black: mean, dashed red: 95th percentile)", fontsize=11)
    if constant:
        shown = ", ".join(f"{c} = {ok[c].iloc[0]:.4g}" for c in constant)
        fig.text(0.5, 0.01, f"constant over the runs: {shown}", ha="center", fontsize=8, wrap=True)
    fig.tight_layout(rect=(0, 0.035, 1, 0.97))
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _execute_serial(scenario: Scenario, indices: Iterable[int], on_row: Callable[[dict], None]) -> None:
    for i in indices:
        on_row(run_one(scenario, i))


def _noop(i: int) -> int:
    return i


def measure_task_overhead(client, n_tasks: int = 40) -> float:
    """Round-trip cost of one dask task on ``client``'s cluster [s] (no-op tasks, all workers busy)."""
    from distributed import wait

    wait(client.submit(_noop, -1, pure=False))
    t0 = time.perf_counter()
    wait([client.submit(_noop, i, pure=False) for i in range(n_tasks)])
    n_workers = max(1, len(client.scheduler_info()["workers"]))
    return (time.perf_counter() - t0) * n_workers / n_tasks


@dataclass
class BatchTuner:
    """Runs per dask task, chosen from measurements: the task overhead (measured once) and the mean
    wall time of the runs finished so far. A batch is as small as keeps the overhead below
    ``overhead_fraction`` of its runs' time, and never so large that fewer than two batches per
    worker remain (load balance at the end). ``fixed`` overrides the choice."""

    task_overhead_s: float
    n_workers: int
    fixed: int | None = None
    overhead_fraction: float = 0.01
    run_times_s: list[float] = field(default_factory=list)
    sizes: list[int] = field(default_factory=list)

    def observe(self, rows: list[dict]) -> None:
        self.run_times_s += [r["run_wall_time_s"] for r in rows if "run_wall_time_s" in r]

    def size(self, remaining: int) -> int:
        if self.fixed is not None:
            k = self.fixed
        elif not self.run_times_s:
            k = 1  # nothing measured yet
        else:
            mean_run = max(float(np.mean(self.run_times_s)), 1e-6)
            k = math.ceil(self.task_overhead_s / (self.overhead_fraction * mean_run))
            k = max(1, min(k, remaining // (2 * self.n_workers)))
        k = max(1, min(k, remaining))
        self.sizes.append(k)
        return k


def _execute_dask(
    scenario: Scenario, todo: list[int], client, on_row: Callable[[dict], None], tuner: BatchTuner
) -> None:
    """Feed the runs to the cluster: a pilot run alone, then at most two tasks per worker in flight
    (a killed campaign loses only those), each task a batch sized by ``tuner``; rows are handed to
    ``on_row`` as their task finishes."""
    from distributed import as_completed

    handle = client.scatter(scenario, broadcast=True)
    queue = list(todo)
    in_flight: dict[str, list[int]] = {}
    pending = as_completed()

    def submit() -> None:
        k = tuner.size(len(queue))
        batch = queue[:k]
        del queue[:k]
        fut = client.submit(run_batch, handle, batch, pure=False)
        in_flight[fut.key] = batch
        pending.add(fut)

    submit()  # the pilot: it compiles (or loads) the shared native code before the other runs start
    for fut in pending:
        batch = in_flight.pop(fut.key)
        try:
            rows = fut.result()
        except Exception as exc:  # noqa: BLE001 -- e.g. KilledWorker: the run crashed its worker repeatedly
            rows = [
                {
                    "run": i,
                    "seed": draw_run(scenario, i).seed,
                    "completed": False,
                    "error": f"{type(exc).__name__}: {exc}",
                }
                for i in batch
            ]
        tuner.observe(rows)
        for row in rows:
            on_row(row)
        while queue and len(in_flight) < 2 * tuner.n_workers:
            submit()


@contextlib.contextmanager
def _sigint_ignored():
    """Ignore SIGINT inside the block (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def run_campaign(
    scenario: Scenario,
    runs: int,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: bool = False,
    batch_size: int | None = None,
    source_text: str | None = None,
    duration_s: float | None = None,
) -> CampaignResult:
    """Run runs ``0 .. runs-1`` of ``scenario``'s campaign (those without a row yet when ``resume``).

    Parameters
    ----------
    scenario : the validated scenario (its ``[montecarlo]`` table gives the dispersions).
    runs : number of runs of the campaign.
    out_dir : folder of ``runs.parquet/``, ``campaign.json``, ``summary.json``, ``distributions.png``.
    workers : 1: serial, in this process; W > 1: a LocalCluster of W single-threaded worker
        processes (default: the number of cores). Ignored with ``scheduler``.
    scheduler : address of an existing dask scheduler (its workers must share ``out_dir``'s cache
        and have adcs_opt installed); rows are written by this process.
    resume : continue the campaign in ``out_dir``; without it a folder holding runs is refused.
    batch_size : runs per dask task; None (default): chosen by :class:`BatchTuner` from the measured
        task overhead and run times.
    source_text : the scenario's TOML text, fingerprinting the campaign so that ``resume`` refuses
        another scenario (default: the scenario's repr).
    duration_s : overrides ``simulation.duration_s`` of every run.
    """
    if not isinstance(runs, int) or isinstance(runs, bool) or not 1 <= runs <= 10**7:
        raise ScenarioError("--runs", runs, "must be a whole number of runs between 1 and 10^7")
    workers = default_workers() if workers is None else workers
    if not isinstance(workers, int) or isinstance(workers, bool) or not 1 <= workers <= 1024:
        raise ScenarioError("--workers", workers, "must be a whole number between 1 and 1024 (1: serial)")
    if batch_size is not None and (not isinstance(batch_size, int) or batch_size < 1):
        raise ValueError(f"batch_size must be a positive integer, got {batch_size!r}")
    scenario = with_duration(scenario, duration_s)
    out = Path(out_dir)
    fingerprint = _fingerprint(source_text if source_text is not None else repr(scenario), duration_s)
    campaign_path = out / CAMPAIGN_FILE
    done = completed_indices(out)
    if done:  # a campaign.json without runs (a session that never started a run) is simply started afresh
        if not resume:
            raise ScenarioError(
                "--out", str(out), "holds a campaign already: pass --resume to continue it, or choose another folder"
            )
        previous = json.loads(campaign_path.read_text()) if campaign_path.exists() else None
        if previous is not None and previous.get("fingerprint") != fingerprint:
            raise ScenarioError(
                "--resume",
                str(out),
                "the campaign there was run with another scenario or --duration: resume it with the same ones",
            )
        sessions = list(previous["sessions"]) if previous is not None else []
    else:
        sessions = []
    out.mkdir(parents=True, exist_ok=True)
    dataset = out / RUNS_DATASET
    for stale in [*out.glob(".*.tmp"), *(dataset.glob(".*.tmp") if dataset.is_dir() else ())]:
        stale.unlink()  # a temporary file of a killed session: its run has no row and runs again
    session = len(sessions)
    sessions.append(time.time())
    mode = "scheduler" if scheduler else ("serial" if workers == 1 else "local_cluster")
    _write_json(
        campaign_path,
        {
            "scenario": scenario.name,
            "fingerprint": fingerprint,
            "duration_s": scenario.simulation.duration_s,
            "campaign_seed": campaign_seed(scenario),
            "sessions": sessions,
        },
    )
    todo = [i for i in range(runs) if i not in done]

    from tqdm.auto import tqdm

    bar = tqdm(total=runs, initial=runs - len(todo), unit="run", desc="runs", disable=not progress, file=sys.stderr)
    failed = 0

    def on_row(row: dict) -> None:
        nonlocal failed
        row["session"] = session
        row["finished_unix_s"] = time.time()
        write_row(dataset, row)
        failed += 0 if row.get("completed") else 1
        bar.update(1)
        if failed:
            bar.set_postfix(failed=failed)

    interrupted = False
    cluster = client = tuner = None
    try:
        if todo:
            if mode == "serial":
                _execute_serial(scenario, todo, on_row)
            else:
                import logging

                from distributed import Client, LocalCluster

                if mode == "scheduler":
                    try:
                        client = Client(scheduler, timeout=20)
                    except (OSError, TimeoutError, ValueError) as exc:
                        raise ScenarioError(
                            "--scheduler", scheduler, f"no dask scheduler answered there ({type(exc).__name__}: {exc})"
                        ) from None
                else:
                    cluster = LocalCluster(
                        n_workers=workers,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address=None,
                        silence_logs=logging.ERROR,
                    )
                    client = Client(cluster)
                n_workers = max(1, len(client.scheduler_info()["workers"]))
                tuner = BatchTuner(measure_task_overhead(client), n_workers, fixed=batch_size)
                _execute_dask(scenario, todo, client, on_row, tuner)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
        with _sigint_ignored():  # a second Ctrl-C must not cut the clean-up and the summary short
            for part in (client, cluster):
                if part is not None:
                    # Workers interrupted with us (Ctrl-C reaches the whole process group) may be gone.
                    with contextlib.suppress(OSError, RuntimeError, TimeoutError):
                        part.close()
    frame = read_runs(out)
    summary = summarise_campaign(
        frame,
        sessions=sessions,
        now_unix_s=time.time(),
        extra={
            "scenario": scenario.name,
            "requested_runs": runs,
            "mode": mode,
            "workers": None if mode == "scheduler" else workers,
            "task_overhead_s": tuner.task_overhead_s if tuner is not None else None,
            "batch_sizes": sorted(set(tuner.sizes)) if tuner is not None else None,
            "interrupted": interrupted,
        },
    )
    paths = [dataset, campaign_path, out / SUMMARY_FILE]
    _write_json(paths[2], summary)
    png = plot_distributions(frame, out / PLOT_FILE) if len(frame) else None
    if png is not None:
        paths.append(png)
    return CampaignResult(frame=frame, summary=summary, paths=paths, interrupted=interrupted)


# ---------------------------------------------------------------------------------------- command
def main_from_args(args) -> int:
    """``adcs-opt montecarlo``: parsed command-line options -> exit status (0, also when runs failed:
    they are rows with their error; 130 when interrupted, resumable). Raises :class:`ScenarioError`
    for bad input (exit 2)."""
    from adcs_opt.scenario import list_scenarios, load_scenario, scenario_text

    if args.duration is not None and not (math.isfinite(args.duration) and 0 < args.duration < 1e8):
        raise ScenarioError("--duration", args.duration, "must be a positive number of seconds below 1e8")
    if not 1 <= args.runs <= 10**7:
        raise ScenarioError("--runs", args.runs, "must be a whole number of runs between 1 and 10^7")
    if args.workers is not None and not 1 <= args.workers <= 1024:
        raise ScenarioError("--workers", args.workers, "must be a whole number between 1 and 1024 (1: serial)")
    scenario = load_scenario(args.scenario)
    source = Path(args.scenario)
    if source.suffix == ".toml" or source.exists():
        text = source.read_text(encoding="utf-8")
    elif args.scenario in list_scenarios():
        text = scenario_text(args.scenario)
    else:
        text = repr(scenario)
    out = args.out if args.out is not None else Path("results") / f"{scenario.name}_montecarlo"
    result = run_campaign(
        scenario,
        args.runs,
        out,
        workers=args.workers,
        scheduler=args.scheduler,
        resume=args.resume,
        progress=not args.quiet,
        source_text=text,
        duration_s=args.duration,
    )
    s = result.summary
    rtf = s["aggregate_real_time_factor"]
    print(
        f"{s['runs']} runs ({s['failed']} failed) of {s['simulated_s'] / max(s['runs'], 1):.0f} s each; "
        f"aggregate {rtf:.0f}x real time; wrote {out}"
        if rtf is not None
        else f"{s['runs']} runs ({s['failed']} failed); wrote {out}"
    )
    for key in ("mean_estimation_error_deg", "p95_estimation_error_deg", "mean_pointing_error_nadir_deg"):
        m = s["metrics"].get(key)
        if m and m["mean"] is not None:
            print(f"  {key}: mean {m['mean']:.4g}, std {m['std']:.4g}, p95 {m['p95']:.4g}")
    if result.interrupted:
        print(
            f"adcs-opt: interrupted after {s['runs']} of {args.runs} runs; continue with --resume --out {out}",
            file=sys.stderr,
        )
        return 130
    if s["failed"]:  # failures are results of the campaign (rows with their error), not an error of the command
        print(f"adcs-opt: {s['failed']} run(s) failed; their errors are in {out / SUMMARY_FILE}", file=sys.stderr)
    return 0
