"""Results of a run: a pandas DataFrame (time index, units in column names), a one-row summary,
and their files (Parquet, CSV)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from adcs_opt.sim.engine import RawResult, Simulation
from adcs_opt.sim.onboard_report import estimation_summary
from adcs_opt.sim.truth import EST_ERROR_ANGLE, POINTING_ERROR

TIME_INDEX = "t [s]"


@dataclass
class SimulationResult:
    """Time history (``frame``), one-row ``summary`` and the run's error, if it stopped early."""

    frame: pd.DataFrame
    summary: pd.DataFrame
    error: str | None = None
    metadata: dict[str, Any] = field(default_factory=dict)

    def write(self, out_dir: str | Path) -> list[Path]:
        """Write ``results.parquet``, ``results.csv``, ``summary.csv`` and ``summary.json``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = [out / "results.parquet", out / "results.csv"]
        self.frame.to_parquet(paths[0])
        self.frame.to_csv(paths[1])
        return paths + write_summary(self.summary, out, error=self.error, metadata=self.metadata)


def write_summary(
    summary: pd.DataFrame,
    out_dir: str | Path,
    *,
    error: str | None,
    metadata: dict[str, Any] | None = None,
    extra: dict[str, Any] | None = None,
) -> list[Path]:
    """``summary.csv`` (the row) and ``summary.json`` (the row with non-finite figures as null, ``error``,
    ``extra`` and the scenario's ``metadata``) in ``out_dir``."""
    out = Path(out_dir)
    paths = [out / "summary.csv", out / "summary.json"]
    summary.to_csv(paths[0], index=False)
    row = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in summary.iloc[0].items()}
    row = {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in row.items()}
    doc = {**row, "error": error, **(extra or {}), **(metadata or {})}
    paths[1].write_text(json.dumps(doc, indent=2, default=str))
    return paths


def to_frame(sim: Simulation, raw: RawResult) -> pd.DataFrame:
    """Every state, command, plant output, logged environment field, on-board log, sensor output and
    truth comparison, by time (the loop's row columns, :attr:`adcs_opt.sim.loop.ClosedLoop.columns`)."""
    df = pd.DataFrame(raw.rows, columns=raw.columns)
    # An output that repeats a state under the same name (e.g. a wheel's momentum) is kept once.
    df = df.loc[:, ~df.columns.duplicated()]
    df.index = pd.Index(raw.t_s, name=TIME_INDEX)
    return df


#: Settle window after the switch to nominal mode before the pointing statistics start [s].
NOMINAL_SETTLE_S = 1800.0


def mode_summary(sim: Simulation, frame: pd.DataFrame) -> dict[str, Any]:
    """Mode and pointing figures: ``detumble_time_s`` (the first time from which the true rate stays
    below the mode manager's detumble threshold), ``nominal_from_s`` (the first tick in nominal mode),
    and over nominal mode from ``NOMINAL_SETTLE_S`` after that switch (half the remaining time of a
    shorter run): ``mean_pointing_error_deg`` and
    ``p95_pointing_error_deg`` (true body vs target frame) and ``mean_estimation_error_deg``. Without a
    mode manager the pointing statistics cover the whole run after the settle window. A figure whose
    event does not happen in the run (nominal mode never reached, the rate never settling) is absent."""
    out: dict[str, Any] = {}
    t = frame.index.to_numpy(float)
    nominal = np.ones(t.size, dtype=bool)
    start = 0.0
    if "mode [-]" in frame.columns:
        mode = frame["mode [-]"].to_numpy(float)
        nominal = np.abs(mode - 3.0) < 0.5
        if not nominal.any():  # never reached: no nominal-mode figures (a run may end in detumble)
            return out
        out["nominal_from_s"] = start = float(t[np.argmax(nominal)])
        fsw = sim.flight_software
        threshold = fsw.block("mode").detumble_rate if fsw is not None else None
        if threshold is not None:
            w = frame[[c for c in frame.columns if c.startswith("omega_BI_B_")]].to_numpy()
            fast = np.linalg.norm(w, axis=1) >= threshold
            last = np.flatnonzero(fast)
            if not last.size:
                out["detumble_time_s"] = 0.0
            elif last[-1] + 1 < t.size:
                out["detumble_time_s"] = float(t[last[-1] + 1])
    if POINTING_ERROR in frame.columns:
        # Settle window: NOMINAL_SETTLE_S, or half of what remains of a shorter run.
        settle = min(NOMINAL_SETTLE_S, 0.5 * (t[-1] - start))
        sel = nominal & (t >= start + settle)
        if sel.any():
            err = np.degrees(frame[POINTING_ERROR].to_numpy(float)[sel])
            out["mean_pointing_error_deg"] = float(np.nanmean(err))
            out["p95_pointing_error_deg"] = float(np.nanpercentile(err, 95))
            out["pointing_summary_from_s"] = float(t[sel][0])
            if EST_ERROR_ANGLE in frame.columns and "mode [-]" in frame.columns:
                e = np.degrees(frame[EST_ERROR_ANGLE].to_numpy(float)[sel])
                out["mean_estimation_error_deg"] = float(np.nanmean(e))
                out["p95_estimation_error_deg"] = float(np.nanpercentile(e, 95))
                out["estimation_summary_from_s"] = float(t[sel][0])
    return out


def non_finite_metrics(row: dict[str, Any]) -> list[str]:
    """Names of the numeric entries of a summary row that are NaN or infinite."""
    return [
        k
        for k, v in row.items()
        if isinstance(v, (float, np.floating)) and not isinstance(v, bool) and not np.isfinite(v)
    ]


def _power_summary(frame: pd.DataFrame) -> dict[str, float]:
    """Power figures (seed section 11) from the plant's bus totals and the battery's log.

    ``mean/peak_actuator_power_W``: the actuators' ``power`` outputs; ``mean/peak_consumed_power_W``
    and ``mean_generated_power_W``: the bus (actuators, sensors, on-board computer; panels);
    ``mean_power_balance_W``: generated - consumed; with a battery ``min_soc``, ``final_soc`` and
    the energies it could not store (``curtailed_energy_Wh``) or deliver (``unserved_energy_Wh``).
    """
    row: dict[str, float] = {}
    act_cols = [c for c in frame.columns if c.endswith(".power [W]")]
    if act_cols:
        actuators = frame[act_cols].sum(axis=1).to_numpy()
        row["mean_actuator_power_W"] = float(actuators.mean())
        row["peak_actuator_power_W"] = float(actuators.max())
    if "power_consumed [W]" in frame:
        consumed = frame["power_consumed [W]"].to_numpy()
        generated = frame["power_generated [W]"].to_numpy()
        row["mean_consumed_power_W"] = float(consumed.mean())
        row["peak_consumed_power_W"] = float(consumed.max())
        if any(c.endswith((".generated_power [W]", ".soc [-]")) for c in frame.columns):  # a [power] table
            row["mean_generated_power_W"] = float(generated.mean())
            row["mean_power_balance_W"] = float((generated - consumed).mean())
    for soc_col in [c for c in frame.columns if c.endswith(".soc [-]")][:1]:
        prefix = soc_col[: -len("soc [-]")]
        soc = frame[soc_col].to_numpy()
        row["min_soc"] = float(soc.min())
        row["final_soc"] = float(soc[-1])
        for name in ("curtailed", "unserved"):
            col = f"{prefix}energy_{name} [J]"
            if col in frame:
                row[f"{name}_energy_Wh"] = float(frame[col].iloc[-1]) / 3600.0
    return row


def summarise(sim: Simulation, raw: RawResult, frame: pd.DataFrame) -> pd.DataFrame:
    """One row of headline figures: duration, speed, pointing and rate statistics, invariants.

    ``completed`` is true only for a run that reached its end *and* whose every figure is finite: a
    NaN or infinite figure (a diverged filter, an estimate never initialised, a NaN state) sets it
    false, and ``incomplete_reason`` names the figures (for a run stopped early it is the engine's
    error). A complete run has ``incomplete_reason`` None.
    """
    # Duck-typed ``raw`` (tests pass a namespace): RawResult's newer fields are optional.
    simulated = raw.simulated_s if hasattr(raw, "simulated_s") else (float(raw.t_s[-1]) if len(raw.t_s) else 0.0)
    stopped = getattr(raw, "stopped", None)
    has_rows = len(frame) > 0
    row: dict[str, Any] = {
        "scenario": sim.metadata.get("scenario", ""),
        "simulated_s": simulated,
        "wall_time_s": raw.wall_time_s,
        "build_time_s": raw.build_time_s,
        "engine": raw.engine,
        "real_time_factor": simulated / raw.wall_time_s if has_rows and raw.wall_time_s > 0 else 0.0,
        "completed": raw.error is None and stopped is None,
    }
    if has_rows:
        w = frame[[c for c in frame.columns if c.startswith("omega_BI_B_")]].to_numpy()
        rate = np.linalg.norm(w, axis=1)
        row["final_rate_deg_s"] = float(np.degrees(rate[-1]))
        row["max_rate_deg_s"] = float(np.degrees(rate.max()))
        err = np.degrees(frame["pointing_error_nadir [rad]"].to_numpy())
        row["mean_pointing_error_nadir_deg"] = float(err.mean())
        row["p95_pointing_error_nadir_deg"] = float(np.percentile(err, 95))
        h = frame[[f"h_total_I_{a} [N m s]" for a in "xyz"]].to_numpy()
        h0 = np.linalg.norm(h[0])
        row["momentum_drift_rel"] = float(np.max(np.linalg.norm(h - h[0], axis=1)) / h0) if h0 > 0 else 0.0
        row.update(_power_summary(frame))
        if "env.illumination [-]" in frame:
            row["sunlit_fraction"] = float(frame["env.illumination [-]"].mean())
    if EST_ERROR_ANGLE in frame.columns and has_rows:
        s = estimation_summary(frame)
        row["mean_estimation_error_deg"] = s["mean_error_deg"]
        row["p95_estimation_error_deg"] = s["p95_error_deg"]
        row["estimation_summary_from_s"] = s["from_s"]
    if has_rows:
        row.update(mode_summary(sim, frame))
    row["incomplete_reason"] = raw.error or stopped
    bad = non_finite_metrics(row)
    if bad:
        row["completed"] = False
        reason = f"not finite: {', '.join(bad)} (a diverged state or filter, or no valid sample)"
        first = row["incomplete_reason"]
        row["incomplete_reason"] = f"{first}; {reason}" if first else reason
    return pd.DataFrame([row])


def summary_columns(columns: list[str]) -> list[str]:
    """The logged columns :func:`summarise` reads (rates, nadir and target pointing errors, momentum,
    power and battery, illumination, mode, estimation error and its initialisation flag): a summary
    of a streamed run reads only these from its Parquet file."""
    suffixes = (".power [W]", ".generated_power [W]", ".soc [-]", "energy_curtailed [J]", "energy_unserved [J]")
    names = (
        "pointing_error_nadir [rad]",
        "power_consumed [W]",
        "power_generated [W]",
        "env.illumination [-]",
        "mode [-]",
        "est.initialised [-]",
        POINTING_ERROR,
        EST_ERROR_ANGLE,
    )
    wanted = []
    for c in columns:
        if (c in names or c.startswith(("omega_BI_B_", "h_total_I_")) or c.endswith(suffixes)) and c not in wanted:
            wanted.append(c)
    return wanted


def summarise_parquet(sim: Simulation, raw: RawResult, path: str | Path) -> pd.DataFrame:
    """:func:`summarise` of a run whose rows were streamed to ``path`` (``run(..., keep_rows=False)``
    with :class:`adcs_opt.sim.output.ParquetRowWriter`), reading only :func:`summary_columns`."""
    import pyarrow.parquet as pq

    # Row group by row group into preallocated columns (no pre-buffering, no Arrow copy of the whole
    # columns): the memory is that of the summary's columns alone, 8 B per value.
    pf = pq.ParquetFile(path, pre_buffer=False)
    wanted = [c for c in summary_columns(pf.schema_arrow.names) if c != TIME_INDEX] + [TIME_INDEX]
    n = pf.metadata.num_rows
    data = {c: np.empty(n) for c in wanted}
    r = 0
    for i in range(pf.num_row_groups):
        table = pf.read_row_group(i, columns=wanted)
        k = table.num_rows
        for c in wanted:
            data[c][r : r + k] = table.column(c).to_numpy()
        r += k
    index = pd.Index(data.pop(TIME_INDEX), name=TIME_INDEX)
    frame = pd.DataFrame(data, index=index, copy=False)
    return summarise(sim, raw, frame)


def make_result(sim: Simulation, raw: RawResult) -> SimulationResult:
    """Frame and summary of a run; ``error`` is the engine's, or the summary's reason for an invalid run."""
    frame = to_frame(sim, raw)
    summary = summarise(sim, raw, frame)
    error = raw.error or summary["incomplete_reason"].iloc[0]
    return SimulationResult(frame=frame, summary=summary, error=error, metadata=dict(sim.metadata))
