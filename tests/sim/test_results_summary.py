"""A run never reports ``completed: true`` with a NaN figure (issue 14): the summary says why instead."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pandas as pd

from adcs_opt.sim.results import SimulationResult, non_finite_metrics, summarise


def _frame(n=5, est_error=np.nan):
    t = np.arange(n, dtype=float)
    cols = {f"omega_BI_B_{a} [rad/s]": np.full(n, 0.01) for a in "xyz"}
    cols["pointing_error_nadir [rad]"] = np.full(n, 0.1)
    cols.update({f"h_total_I_{a} [N m s]": np.full(n, 1e-4) for a in "xyz"})
    cols["est.error_angle [rad]"] = np.full(n, est_error)
    return pd.DataFrame(cols, index=pd.Index(t, name="t [s]"))


def _sim():
    return SimpleNamespace(metadata={"scenario": "x"})


def _raw(n=5, error=None):
    return SimpleNamespace(
        t_s=np.arange(n, dtype=float), wall_time_s=0.1, build_time_s=0.0, engine="compiled", error=error
    )


def test_a_nan_figure_marks_the_run_incomplete_and_names_the_figure():
    frame = _frame()
    row = summarise(_sim(), _raw(), frame).iloc[0]  # no valid estimate: a NaN mean error
    assert not row["completed"]
    assert "mean_estimation_error_deg" in row["incomplete_reason"]


def test_a_finite_run_is_complete_without_a_reason():
    row = summarise(_sim(), _raw(), _frame(est_error=0.01)).iloc[0]
    assert row["completed"] and row["incomplete_reason"] is None


def test_an_engine_error_is_kept_beside_the_nan_figures():
    row = summarise(_sim(), _raw(error="diverged at t = 3 s"), _frame(est_error=np.inf))
    reason = row.iloc[0]["incomplete_reason"]
    assert not row.iloc[0]["completed"] and reason.startswith("diverged at t = 3 s;") and "p95_estimation" in reason


def test_summary_json_never_says_completed_with_a_null_figure(tmp_path):
    frame = _frame()
    summary = summarise(_sim(), _raw(), frame)
    SimulationResult(frame=frame, summary=summary, error=summary["incomplete_reason"].iloc[0]).write(tmp_path)
    data = json.loads((tmp_path / "summary.json").read_text())
    assert data["mean_estimation_error_deg"] is None and data["completed"] is False
    assert "mean_estimation_error_deg" in data["error"]


def test_non_finite_metrics_ignores_booleans_strings_and_integers():
    assert non_finite_metrics({"a": 1, "b": True, "c": "x", "d": float("nan"), "e": np.float64(np.inf)}) == ["d", "e"]
