"""A run does not import what it does not use: no matplotlib without plots, no python-control (the
shipped reaction-wheel slew takes its gains from wn and zeta; ORCASat synthesises its magnetic LQR at
load with SciPy's Riccati solver), no cvxpy, no dask."""

from __future__ import annotations

import subprocess
import sys

import pytest


@pytest.mark.parametrize("scenario", ["rw_pyramid_slew", "orcasat"])
def test_simulate_without_plots_imports_neither_matplotlib_nor_control(tmp_path, scenario):
    code = (
        "import sys\n"
        "from adcs_opt.cli import main\n"
        f"rc = main(['simulate', '{scenario}', '--duration', '2', '--no-plots', '--quiet', "
        f"'--out', r'{tmp_path}'])\n"
        "print(rc, [m for m in ('matplotlib', 'control', 'cvxpy', 'distributed') if m in sys.modules])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "0 []", out.stdout
