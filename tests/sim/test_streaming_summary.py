"""The summary of a streamed run equals the in-memory one, with bounded memory (issue 14): exact
percentiles by histogram refinement against numpy, and the chunked summary against the whole frame."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adcs_opt.sim.results import summarise, summarise_chunks, summarise_parquet, summary_of
from adcs_opt.sim.streaming_stats import Moments, exact_percentiles


@pytest.mark.parametrize("trial", range(12))
def test_exact_percentiles_match_numpy_for_any_chunking(trial):
    rng = np.random.default_rng(trial)
    n = int(rng.integers(1, 4000))
    x = rng.standard_normal(n) * rng.uniform(0.1, 10)
    if trial % 3 == 0:
        x = np.round(x, 1)  # heavy ties
    if trial % 4 == 0:
        x[rng.integers(0, n, size=max(1, n // 10))] = np.nan
    chunks = np.array_split(x, int(rng.integers(1, 7)))
    qs = [0.0, 5.0, 50.0, 95.0, 100.0]
    # A collect limit of a few values forces several refinement passes.
    got = exact_percentiles(lambda: iter(chunks), qs, collect_limit=int(rng.integers(1, 40)))
    ref = np.nanpercentile(x, qs) if np.isfinite(x).any() else [math.nan] * 5
    np.testing.assert_array_equal(got, ref)
    strict = exact_percentiles(lambda: iter(chunks), [95.0], ignore_nan=False)[0]
    assert (math.isnan(strict) and np.isnan(x).any()) or strict == np.percentile(x, 95)


def test_moments_strict_and_nan_ignoring_means():
    m = Moments()
    for c in (np.array([1.0, 2.0]), np.array([np.nan, 3.0]), np.zeros(0)):
        m.add(c)
    assert m.mean == 2.0 and math.isnan(m.strict_mean) and m.hi == 3.0 and m.n == 3 and m.n_all == 4


@pytest.fixture(scope="module")
def orcasat_run():
    from adcs_opt.scenario.loader import load_scenario
    from adcs_opt.sim.engine import run
    from adcs_opt.sim.montecarlo import with_duration
    from adcs_opt.sim.results import to_frame
    from adcs_opt.sim.setup import build_simulation

    sim = build_simulation(with_duration(load_scenario("orcasat"), 6000.0))
    raw = run(sim)
    return sim, raw, to_frame(sim, raw)


def _same(a: dict, b: dict):
    assert set(a) == set(b)
    for k, v in a.items():
        w = b[k]
        if isinstance(v, float):
            assert (math.isnan(v) and math.isnan(w)) or v == pytest.approx(w, rel=1e-12, abs=0), k
        else:
            assert v == w, k


def test_chunked_and_streamed_summaries_equal_the_in_memory_one(orcasat_run, tmp_path):
    sim, raw, frame = orcasat_run
    whole = summarise(sim, raw, frame).iloc[0].to_dict()
    assert math.isfinite(whole["p95_pointing_error_deg"]) and math.isfinite(whole["detumble_time_s"])
    rng = np.random.default_rng(5)
    cuts = np.sort(rng.choice(np.arange(1, len(frame)), size=7, replace=False))
    parts = np.split(np.arange(len(frame)), cuts)
    chunked = summarise_chunks(sim, raw, lambda: (frame.iloc[p] for p in parts), list(frame.columns))
    _same(whole, chunked.iloc[0].to_dict())
    # The Parquet path (row groups of 500 rows) reads the summary's columns a row group at a time.
    path = tmp_path / "rows.parquet"
    frame.to_parquet(path, row_group_size=500)
    streamed = summarise_parquet(sim, raw, path).iloc[0].to_dict()
    _same(whole, streamed)


def test_summary_from_the_summary_columns_alone_equals_the_whole_frames(orcasat_run):
    """The campaign's row (:func:`summary_of`: no full frame) is the summary of the whole frame, exactly."""
    sim, raw, frame = orcasat_run
    whole = summarise(sim, raw, frame).iloc[0].to_dict()
    alone = summary_of(sim, raw).iloc[0].to_dict()
    assert set(alone) == set(whole)
    for k, v in whole.items():
        w = alone[k]
        assert (isinstance(v, float) and math.isnan(v) and math.isnan(w)) or v == w, k
