"""A campaign's aggregate: mean, standard deviation and 95th percentile of every metric, the aggregate
real-time factor, and the PNG of the metric distributions."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from adcs_opt.sim.campaign_storage import dispersion_columns, metric_columns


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
    session's start (before any cluster starts) to its last finished run, as a run's real-time factor
    is its loop's; the shut-down, the summary and the plot after the last row are not in it (a last
    session that finished no run counts to ``now_unix_s``).
    """
    n = len(frame)
    completed = frame["completed"].fillna(False).astype(bool) if n else frame.get("completed")
    n_ok = int(completed.sum()) if n else 0
    wall = 0.0
    for k, start in enumerate(sessions):
        ends = frame.loc[frame["session"] == k, "finished_unix_s"] if n and "session" in frame else ()
        if len(ends):
            wall += max(0.0, float(ends.max()) - start)
        elif k == len(sessions) - 1:
            wall += max(0.0, now_unix_s - start)
    simulated = float(np.nansum(frame["simulated_s"].to_numpy(float))) if n and "simulated_s" in frame else 0.0
    ok = frame[completed] if n else frame
    summary = {
        "runs": n,
        "completed": n_ok,
        "failed": n - n_ok,
        "aggregate_real_time_factor": simulated / wall if wall > 0 else None,
        "simulated_s": simulated,
        "campaign_wall_time_s": wall,
        # The last session up to this summary, shut-down included (what the command took so far).
        "last_session_to_summary_s": max(0.0, now_unix_s - sessions[-1]) if sessions else None,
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
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4), useMathText=False)
        ax.tick_params(labelsize=8)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(varying) :]:
        ax.axis("off")
    failed = len(frame) - len(ok)
    title = f"Monte Carlo: {len(ok)} completed runs" + (f", {failed} failed (not shown)" if failed else "")
    if constant:
        shown = ", ".join(f"{c} = {ok[c].iloc[0]:.4g}" for c in constant)
        fig.text(0.5, 0.01, f"constant over the runs: {shown}", ha="center", fontsize=8, wrap=True)
    # Fixed margins in inches (two-line titles, short tick labels): tight_layout's text measurement
    # would take longer than the whole figure on a campaign of many metrics.
    width, height = fig.get_size_inches()
    fig.subplots_adjust(
        left=0.55 / width, right=1 - 0.2 / width, bottom=0.7 / height, top=1 - 0.95 / height, wspace=0.28, hspace=0.38
    )
    fig.suptitle(f"{title}   (solid black: mean, dashed red: 95th percentile)", fontsize=11, y=1 - 0.3 / height)
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
