"""The CSV copy of a streamed run's Parquet rows: exact values, NaN as empty fields, the time index first."""

from __future__ import annotations

import numpy as np
import pandas as pd

from adcs_opt.sim.output import write_csv_from_parquet


def test_csv_copy_reads_back_the_parquet_rows_exactly(tmp_path):
    rng = np.random.default_rng(3)
    values = rng.standard_normal((20_000, 4)) * np.array([1e-9, 1.0, 1e7, 1e-300])
    values[::7, 1] = np.nan
    values[5, 2] = -0.0
    frame = pd.DataFrame(values, columns=["a [T]", "b [-]", "c [m]", "d [N m]"])
    frame.index = pd.Index(np.arange(20_000) * 0.1, name="t [s]")
    frame.to_parquet(tmp_path / "r.parquet")
    n = write_csv_from_parquet(tmp_path / "r.parquet", tmp_path / "r.csv")
    assert n == 20_000
    back = pd.read_csv(tmp_path / "r.csv", index_col=0, float_precision="round_trip")
    assert back.index.name == "t [s]" and list(back.columns) == list(frame.columns)
    np.testing.assert_array_equal(back.index.to_numpy(), frame.index.to_numpy())
    np.testing.assert_array_equal(back.to_numpy(), frame.to_numpy())  # NaN in the same places
    assert (tmp_path / "r.csv").read_text().splitlines()[1].split(",")[2] == ""  # row 0's NaN


def test_csv_copy_of_no_rows_is_the_header(tmp_path):
    frame = pd.DataFrame({"a [T]": np.zeros(0)}, index=pd.Index(np.zeros(0), name="t [s]"))
    frame.to_parquet(tmp_path / "r.parquet")
    assert write_csv_from_parquet(tmp_path / "r.parquet", tmp_path / "r.csv") == 0
    back = pd.read_csv(tmp_path / "r.csv", index_col=0)
    assert back.index.name == "t [s]" and list(back.columns) == ["a [T]"] and len(back) == 0
