"""Software in the loop: the emitted C library in place of the Python flight software.

The SIL run (reference path, ``adcs_fsw_step`` through ctypes each tick) equals the default run
(compiled loop, Python flight software compiled by CasADi) to 1e-9 of each column's scale over one
orbit of ORCASat (5,554 s, 55,540 ticks; measured: identical rows). Also the command line:
``adcs-opt codegen`` and ``simulate --flight-software c``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from adcs_opt.cli import main
from adcs_opt.codegen.sil import sil_flight_software
from adcs_opt.sim.engine import run

SPAN_S = 5554.0  # one orbit of a = 6768.24 km


def _assert_rows_equal(a, b, columns, *, tol=1e-9):
    assert a.shape == b.shape
    scale = np.maximum(1.0, np.nanmax(np.abs(b), axis=0))
    diff = np.where(np.isnan(a) & np.isnan(b), 0.0, np.abs(a - b)) / scale
    worst = int(np.nanargmax(np.nanmax(diff, axis=0)))
    assert np.nanmax(diff) <= tol, (columns[worst], np.nanmax(diff))
    np.testing.assert_array_equal(np.isnan(a), np.isnan(b))


def test_sil_trajectory_equals_the_default_run(orcasat_sim):
    default = run(orcasat_sim, duration_s=SPAN_S)
    sil = run(
        dataclasses.replace(orcasat_sim, flight_software_library=sil_flight_software(orcasat_sim)), duration_s=SPAN_S
    )
    assert default.error is None and sil.error is None
    assert sil.engine == "reference" and default.engine == "compiled"
    assert sil.rows.shape[0] == int(SPAN_S) + 1
    _assert_rows_equal(sil.rows, default.rows, default.columns)


def test_sil_of_the_size_composition_equals_the_default_run(orcasat_sim):
    default = run(orcasat_sim, duration_s=SPAN_S)
    library = sil_flight_software(orcasat_sim, optimize="size")
    sil = run(dataclasses.replace(orcasat_sim, flight_software_library=library), duration_s=SPAN_S)
    assert sil.error is None and sil.engine == "reference"
    _assert_rows_equal(sil.rows, default.rows, default.columns)


def test_codegen_optimize_size_from_the_command_line(tmp_path, capsys):
    out = tmp_path / "fsw"
    assert main(["codegen", "orcasat", "--out", str(out), "--record", "0", "--float32", "--optimize", "size"]) == 0
    assert "(float32, optimized for size)" in capsys.readouterr().out
    assert "#define ADCS_FSW_OPTIMIZE_SIZE 1" in (out / "adcs_fsw.h").read_text()
    assert "--optimize size" in (out / "README.md").read_text()
    with pytest.raises(SystemExit) as exc:
        main(["codegen", "orcasat", "--out", str(out), "--optimize", "tiny"])
    assert exc.value.code == 2 and "--optimize" in capsys.readouterr().err


def test_cli_codegen_then_simulate_with_the_c_flight_software(tmp_path, capsys):
    out = tmp_path / "fsw"
    assert main(["codegen", "orcasat", "--out", str(out), "--record", "2"]) == 0
    for name in ("adcs_fsw.h", "adcs_fsw.c", "adcs_fsw_blocks.c", "Makefile", "CMakeLists.txt", "main.c", "README.md"):
        assert (out / name).exists(), name
    assert len((out / "recorded_inputs.csv").read_text().splitlines()) == 1 + 21
    assert "wrote 9 files" in capsys.readouterr().out
    res = tmp_path / "res"
    args = ["simulate", "orcasat", "--flight-software", "c", "--duration", "5", "--no-plots", "--quiet"]
    assert main([*args, "--out", str(res)]) == 0
    assert (res / "summary.json").exists()


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["codegen", "orcasat", "--out", "OUT", "--record", "-1"], "'--record': got -1.0"),
        (["codegen", "orcasat", "--out", "FILE"], "'--out'"),
        (["codegen", "nosuch", "--out", "OUT"], "'scenario': got 'nosuch'"),
        (["simulate", "passive_magnetic", "--flight-software", "c", "--duration", "1"], "'--flight-software'"),
    ],
)
def test_bad_input_prints_one_line_naming_the_option_and_exits_2(args, match, tmp_path, capsys):
    (tmp_path / "FILE").write_text("x")
    args = [str(tmp_path / a) if a in ("OUT", "FILE") else a for a in args]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and match in err, err


def test_unknown_flight_software_choice_is_rejected(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "orcasat", "--flight-software", "fortran"])
    assert exc.value.code == 2
    assert "--flight-software" in capsys.readouterr().err
