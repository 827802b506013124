"""Generated-C parity of the flight software (CONVENTIONS, fourth kind of test), its build and its checks.

* double: the C step equals CasADi's evaluation of ``FlightSoftware.function()`` on 1,301 recorded and
  random inputs to 1e-12 of each output's scale (measured: 0, the same operations in the same order);
* float32 (stated bound): on inputs whose time is exact in float (multiples of 0.5 s), every output
  within 0.03 of its scale, quaternions and the sun reference within 1e-4 and the commands within 1e-5
  of their scale (measured: 4.7e-3, the MEKF's gyro-bias estimate; 1.0e-5, 5e-6, 1.2e-5; 3.1e-6). The
  on-board sun model takes its time as centuries since J2000 from the epoch's (a Julian date of ~2.46e6
  days, as it used to, held 0.25 day in float: 0.04 deg of sun). At a time not exact in float (k * 0.1 s)
  the torquer duty cycle's tick-boundary test (1e-9 s tolerance) can flip, so those ticks are left out;
* no allocator in any object, no double routine in the float32 objects (``nm``), the Cortex-M4F
  float32 build when ``arm-none-eabi-gcc`` is installed;
* ``main.c`` on the shipped recorded inputs, CMake, each block's entry point, and a block without a C
  form named in the error;
* ``optimize="size"``: the same C checks against the simulator's Function, bit-equality in Python, a
  smaller M4F text than the speed build, the recorded run under the address and undefined-behaviour
  sanitizers (both builds), and the lean rewrite keeping exactly the result null tests a caller needs.
"""

from __future__ import annotations

import shutil
import subprocess

import casadi as ca
import numpy as np
import pytest
from codegen_harness import c_outputs, output_names, python_outputs

from adcs_opt.codegen import CodegenError
from adcs_opt.codegen.build import (
    M4F_CC,
    M4F_CFLAGS,
    build_library,
    double_routines,
    heap_symbols,
    section_sizes,
    undefined_symbols,
)
from adcs_opt.codegen.csource import MATH_FUNCTIONS, _results_maybe_null, float32_source, lean_source
from adcs_opt.codegen.emit import emit_flight_software, measurement_signals, record_run, scenario_initial_state
from adcs_opt.fsw.block import BlockStep, FlightSoftwareError, FswBlock
from adcs_opt.fsw.chain import FlightSoftware
from adcs_opt.scenario import load_scenario
from adcs_opt.sim.setup import build_simulation


def _relative(c, p):
    scale = np.maximum(np.max(np.abs(p), axis=0), 1e-300)
    return np.abs(c - p) / scale


@pytest.mark.parametrize("build", ["double_build", "size_double_build"])
def test_double_step_equals_casadi_on_recorded_and_random_inputs(build, inputs, request):
    """Both compositions against CasADi's evaluation of the simulator's Function (measured: 0)."""
    built = request.getfixturevalue(build)
    fsw = built.sim.flight_software
    assert inputs.t.size >= 1300
    p = python_outputs(fsw, inputs.t, inputs.x, inputs.y)
    c = c_outputs(built.library, inputs.t, inputs.x, inputs.y)
    assert np.all(np.isfinite(p))
    err = _relative(c, p)
    worst = int(np.argmax(err.max(axis=0)))
    assert err.max() < 1e-12, (output_names(fsw)[worst], err.max())
    # Both branches of the conditional ran: full ticks (fresh samples) and quiet ones.
    full = np.abs(inputs.t - np.round(inputs.t)) < 1e-9
    assert full.sum() > 100 and (~full).sum() > 100


@pytest.mark.parametrize("build", ["float_build", "size_float_build"])
def test_float32_step_within_the_stated_bound(build, inputs, request):
    built = request.getfixturevalue(build)
    fsw = built.sim.flight_software
    exact = np.abs(2.0 * inputs.t - np.round(2.0 * inputs.t)) < 1e-9
    t, x, y = np.round(2.0 * inputs.t[exact]) / 2.0, inputs.x[exact], inputs.y[exact]
    assert t.size >= 250
    p = python_outputs(fsw, t, x, y)
    c = c_outputs(built.library, t, x, y)
    names = output_names(fsw)
    err = _relative(c, p)
    worst = int(np.argmax(err.max(axis=0)))
    assert err.max() < 0.03, (names[worst], err.max())
    n_x = fsw.n_states
    for name, bound in (("est.q_BI", 1e-4), ("det.q_BI", 1e-4), ("obc.sun_I", 1e-4)):
        cols = [j for j, s in enumerate(names) if s == name and j >= n_x]
        if cols:
            assert np.abs(c[:, cols] - p[:, cols]).max() < bound, name
    u = slice(n_x, n_x + fsw.n_commands)
    assert err[:, u].max() < 1e-5


def test_objects_call_no_allocator_and_float32_no_double_routine(
    double_build, float_build, size_double_build, size_float_build
):
    for b in (double_build, float_build, size_double_build, size_float_build):
        assert heap_symbols(b.built.objects) == set()
    assert double_routines(float_build.built.objects) == set()
    assert double_routines(size_float_build.built.objects) == set()
    needed = set().union(*(undefined_symbols(o) for o in float_build.built.objects))
    assert needed & {m + "f" for m in MATH_FUNCTIONS}, needed  # the float versions are what is called
    # The double build does call double libm (the check detects it).
    assert double_routines(double_build.built.objects)


def test_float32_source_maps_literals_and_math():
    src = "a=sqrt(x)*2.5000000000000000e+00+fmax(y,1e-300); /* sqrt(2.) */ b=atan2(a,1.);"
    out = float32_source(src)
    assert "sqrtf(x)*2.5000000000000000e+00f" in out and "fmaxf(y,FLT_MIN)" in out
    assert "atan2f(a,1.f)" in out and "/* sqrt(2.) */" in out


def test_recorded_inputs_through_main_c(double_build):
    d = double_build.emitted.out_dir
    make = subprocess.run(
        ["make", "CC=gcc", "CFLAGS=-std=c99 -Wall -Wextra -Werror -O2 -fPIC", "run"],
        cwd=d,
        capture_output=True,
        text=True,
    )
    assert make.returncode == 0, make.stderr
    lines = dict(line.split(" ", 1) for line in make.stdout.splitlines() if line.startswith(("ticks", "max")))
    assert int(lines["ticks"]) == double_build.emitted.n_recorded == 301
    assert float(lines["max"].split()[2]) < 1e-12, lines


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake is not installed")
def test_cmake_builds_the_library_and_example(double_build, tmp_path):
    d = double_build.emitted.out_dir
    cfg = subprocess.run(
        ["cmake", "-S", str(d), "-B", str(tmp_path), "-DCMAKE_C_FLAGS=-Wall -Wextra -Werror -O1"],
        capture_output=True,
        text=True,
    )
    assert cfg.returncode == 0, cfg.stderr
    build = subprocess.run(["cmake", "--build", str(tmp_path)], capture_output=True, text=True)
    assert build.returncode == 0, build.stdout + build.stderr
    assert (tmp_path / "libadcs_fsw.a").exists() and (tmp_path / "adcs_fsw_example").exists()


@pytest.mark.skipif(shutil.which(M4F_CC) is None, reason="arm-none-eabi-gcc is not installed")
def test_cortex_m4f_float32_build(float_build, size_float_build, tmp_path):
    text = {}
    for name, b in (("speed", float_build), ("size", size_float_build)):
        d = tmp_path / f"m4f_{name}"
        shutil.copytree(b.emitted.out_dir, d)
        built = build_library(d, cc=M4F_CC, cflags=M4F_CFLAGS)
        assert heap_symbols(built.objects, cc=M4F_CC) == set()
        assert double_routines(built.objects, cc=M4F_CC) == set()
        text[name] = section_sizes(built.objects[0], cc=M4F_CC).text
    # The size composition is what its name says (measured: 35 % smaller; figures in the benchmark).
    assert 0 < text["size"] < 0.8 * text["speed"], text


def test_size_composition_equals_the_simulators_function(orcasat_sim, recorded):
    """``optimize="size"`` (MX, one program, looped kernels) against the simulator's SX Function, tick by
    tick along a recorded run from the initial state: equal bit for bit."""
    fsw = orcasat_sim.flight_software
    speed, size = fsw.function(), fsw.function(optimize="size")
    assert size.is_a("MXFunction") and not any(g.name().endswith("_quiet") for g in size.find_functions())
    t, y, _ = recorded
    xs = xz = scenario_initial_state(orcasat_sim)
    for k in range(t.size):
        a, b = speed(t[k], xs, y[k]), size(t[k], xz, y[k])
        for u, v in zip(a, b):
            np.testing.assert_array_equal(np.asarray(u), np.asarray(v))
        xs, xz = np.asarray(a[0]).ravel(), np.asarray(b[0]).ravel()


def _sanitizers_work(tmp_path) -> bool:
    probe = tmp_path / "probe.c"
    probe.write_text("int main(void) { return 0; }\n")
    flags = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all"]
    built = subprocess.run(["gcc", *flags, str(probe), "-o", str(tmp_path / "probe")], capture_output=True)
    return built.returncode == 0


@pytest.mark.parametrize("build", ["double_build", "size_double_build"])
def test_recorded_run_under_address_and_undefined_behaviour_sanitizers(build, request, tmp_path):
    """No null or out-of-bounds access on the recorded ticks: a call passes a null result pointer for an
    output nobody reads, so a write without its test would be undefined behaviour, which an optimiser
    may turn into deleted code rather than a crash."""
    if not _sanitizers_work(tmp_path):
        pytest.skip("gcc cannot link the address/undefined-behaviour sanitizers here")
    d = tmp_path / "asan"
    shutil.copytree(request.getfixturevalue(build).emitted.out_dir, d)
    cflags = "-std=c99 -O1 -g -fsanitize=address,undefined -fno-sanitize-recover=all"
    make = subprocess.run(
        ["make", "CC=gcc", f"CFLAGS={cflags}", f"LDFLAGS={cflags}", "run"], cwd=d, capture_output=True, text=True
    )
    assert make.returncode == 0, make.stdout[-2000:] + make.stderr[-2000:]
    assert "max relative difference 0.000e+00" in make.stdout


def test_result_pointers_a_call_may_pass_null_keep_their_test():
    src = (
        "/* inner:(i0)->(o0,o1) */\n"
        "static int casadi_f1(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {\n"
        "  if (res[0]!=0) res[0][0]=a0;\n  if (res[1]!=0) res[1][0]=a1;\n  return 0;\n}\n"
        "/* switch:(i0)->(o0,o1) */\n"
        "static int casadi_f2(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {\n"
        "  return casadi_f1(arg, res, iw, w, 0);\n}\n"
        "static int casadi_f0(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {\n"
        "  casadi_real **res1=res+3;\n  res1[0]=w+2;\n  res1[1]=0;\n"
        "  if (casadi_f2(arg1, res1, iw, w, 0)) return 1;\n  return 0;\n}\n"
    )
    assert _results_maybe_null(src) == {"casadi_f2": {1}, "casadi_f1": {1}}
    lean = lean_source(src, [])
    assert "  res[0][0]=a0;" in lean and "if (res[1]!=0) res[1][0]=a1;" in lean


def test_an_unknown_composition_is_named(orcasat_sim):
    with pytest.raises(FlightSoftwareError, match="optimize: got 'tiny'; allowed: 'speed', 'size'"):
        orcasat_sim.flight_software.function(optimize="tiny")
    with pytest.raises(FlightSoftwareError, match="optimize: got 'tiny'"):
        orcasat_sim.flight_software.block_functions(optimize="tiny")


def test_header_documents_every_signal_with_its_unit(double_build):
    fsw = double_build.sim.flight_software
    header = (double_build.emitted.out_dir / "adcs_fsw.h").read_text()
    readme = (double_build.emitted.out_dir / "README.md").read_text()
    signals = (
        list(measurement_signals(double_build.sim.sensors))
        + list(fsw.state_signals)
        + list(fsw.command_signals)
        + list(fsw.log_signals)
    )
    for s in signals:
        assert f"/* {s.name} [{s.unit}]" in header, s.name
        assert f"`{s.name}` | {s.size} | {s.unit} |" in readme, s.name
    assert "components in the body frame B" in header and f"#define ADCS_FSW_N_STATES {fsw.n_states}" in header
    for e in double_build.emitted.blocks:
        assert f"int {e.c_name}(" in header and f"`{e.c_name}`" in readme


@pytest.mark.parametrize("optimize", ["speed", "size"])
def test_block_functions_compose_to_the_full_tick(double_build, inputs, optimize):
    """Each composition's blocks, called one after the other, give the simulator's tick."""
    fsw = double_build.sim.flight_software
    blocks = fsw.block_functions(optimize=optimize)
    f = fsw.function()
    for k in [i for i in range(inputs.n_recorded) if abs(inputs.t[i] - round(inputs.t[i])) < 1e-9][:5]:
        t, x, y = inputs.t[k], inputs.x[k], inputs.y[k]
        bus, i = {}, 0
        for key, n in fsw.measurements:
            bus[f"meas.{key}"] = y[i : i + n]
            i += n
        i = 0
        for s in fsw.command_signals:
            bus[f"held.{s.name}"] = x[i : i + s.size]
            i += s.size
        x_next, logs = [], []
        for b, g in zip(fsw.blocks, blocks):
            xb = x[i : i + b.state_size]
            i += b.state_size
            names = [g.name_in(j) for j in range(g.n_in())]
            res = g.call({n: t if n == "t" else xb if n == "x" else bus[n] for n in names})
            for name, v in res.items():
                if name == "x_next":
                    x_next.append(np.asarray(v).ravel())
                elif not name.startswith("log."):
                    bus[name] = np.asarray(v).ravel()
            logs += [np.asarray(res[n]).ravel() for n in g.name_out() if n.startswith("log.")]
        full_x, _, full_logs = (np.asarray(o).ravel() for o in f(t, x, y))
        u = np.concatenate([bus.get(f"cmd.{s.name}", np.zeros(s.size)) for s in fsw.command_signals])
        np.testing.assert_allclose(np.concatenate([u, *x_next]), full_x, rtol=0, atol=1e-15)
        np.testing.assert_allclose(np.concatenate(logs), full_logs, rtol=0, atol=1e-15)


@pytest.mark.parametrize("build", ["double_build", "size_double_build"])
def test_c_block_entry_points_equal_casadi(build, request):
    """Each adcs_fsw_block_<name> against its CasADi Function on 20 random inputs; in the size build the
    entry points are the blocks as that build composes them (scalar blocks SX, the others MX)."""
    import ctypes

    built = request.getfixturevalue(build)
    lib = ctypes.CDLL(str(built.library.path))
    work = np.zeros(1 << 16)
    rng = np.random.default_rng(3)
    kinds = {e.function.is_a("MXFunction") for e in built.emitted.blocks}
    assert kinds == ({False} if build == "double_build" else {False, True}), kinds
    for e in built.emitted.blocks:
        g = e.function
        assert g.sz_w() < work.size
        fn = getattr(lib, e.c_name)
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.c_double] + [ctypes.c_void_p] * (len(e.inputs) - 1 + len(e.outputs) + 1)
        for _ in range(20):
            ins = [rng.uniform(0.2, 1.0, n) for _, _, n in e.inputs]
            ins[0] = np.array([float(rng.integers(0, 100))])
            outs = [np.empty(max(n, 1)) for _, _, n in e.outputs]
            status = fn(ins[0][0], *[a.ctypes.data for a in ins[1:]], *[o.ctypes.data for o in outs], work.ctypes.data)
            assert status == 0
            ref = g.call([ca.DM(a) for a in ins])
            for o, r, (_, c, _) in zip(outs, ref, e.outputs):
                r = np.asarray(r).ravel()
                np.testing.assert_allclose(o[: r.size], r, rtol=1e-12, atol=1e-300, err_msg=f"{e.block}.{c}")


class _NoC(FswBlock):
    name = "python_only"
    stage = "control"
    emits_c = False

    def step(self, ctx, x):
        return BlockStep()


def test_a_block_without_a_c_form_is_named(orcasat_sim, tmp_path):
    fsw = orcasat_sim.flight_software
    bad = FlightSoftware(
        blocks=fsw.blocks + (_NoC(),),
        measurements=fsw.measurements,
        command_signals=fsw.command_signals,
        dt=fsw.dt,
    )
    with pytest.raises(CodegenError, match=r"block 'python_only' \(_NoC, stage control\) cannot be emitted as C"):
        emit_flight_software(
            bad,
            tmp_path,
            measurements=measurement_signals(orcasat_sim.sensors),
            initial_state=scenario_initial_state(orcasat_sim),
        )
    assert not (tmp_path / "adcs_fsw.c").exists()


@pytest.mark.parametrize("scenario", ["rw_pyramid_slew", "cmg_pyramid_slew"])
@pytest.mark.parametrize("optimize", ["speed", "size"])
def test_other_shipped_scenarios_export_in_both_compositions(scenario, optimize, tmp_path):
    """Wheel and CMG pyramids (allocation and steering blocks): main.c reproduces the recorded outputs."""
    sim = build_simulation(load_scenario(scenario), compile=False)
    emit_flight_software(
        sim.flight_software,
        tmp_path,
        measurements=measurement_signals(sim.sensors),
        initial_state=scenario_initial_state(sim),
        optimize=optimize,
        recorded=record_run(sim, 5.0),
    )
    make = subprocess.run(
        ["make", "CC=gcc", "CFLAGS=-std=c99 -Wall -Wextra -Werror -O1", "run"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert make.returncode == 0, make.stderr[-2000:]
    assert "max relative difference 0.000e+00" in make.stdout, make.stdout[-500:]


def test_a_result_pointer_left_unset_or_of_an_unknown_callee_counts_as_null():
    head = "(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {\n"
    src = (
        "/* two:(i0)->(o0,o1) */\nstatic int casadi_f1" + head + "  return 0;\n}\n"
        "static int casadi_f3" + head + "  return 0;\n}\n"
        "static int casadi_f0" + head + "  casadi_real **res1=res+3;\n  res1[0]=w+2;\n"
        "  if (casadi_f1(arg1, res1, iw, w, 0)) return 1;\n  if (casadi_f3(arg1, res1, iw, w, 0)) return 1;\n"
        "  return 0;\n}\n"
    )
    assert _results_maybe_null(src) == {"casadi_f1": {1}, "casadi_f3": {-1}}
