"""The compiled-code cache heals itself (issue 14, "Compile cache"): a damaged entry is detected by its
checksum before the dynamic loader sees it, deleted, rebuilt and warned about; a broken compiler warns
once and falls back to CasADi's VM; the folder has a size cap with least-recently-used eviction."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
import uuid
import warnings

import casadi as ca
import numpy as np
import pytest

from adcs_opt.sim import compile as cc

SCRIPT = textwrap.dedent(
    """
    import sys, warnings
    import casadi as ca
    from adcs_opt.sim.compile import NativeFunction
    warnings.simplefilter("default")
    x = ca.SX.sym("x", 3)
    f = ca.Function(sys.argv[1], [x], [ca.vertcat(ca.sin(x[0]), x[1] * x[2], ca.sumsqr(x))])
    print(NativeFunction(f)([0.5, 2.0, 3.0]).tolist())
    """
)


def _run(name, cache, **env):
    return subprocess.run(
        [sys.executable, "-c", SCRIPT, name],
        capture_output=True,
        text=True,
        env={**os.environ, "ADCS_OPT_CACHE": str(cache), **env},
        timeout=120,
    )


def _corrupt(so, how):
    data = so.read_bytes()
    if how == "truncated to half":  # was a bus error (exit 135) on the next run
        so.write_bytes(data[: len(data) // 2])
    elif how == "emptied":
        so.write_bytes(b"")
    elif how == "random bytes":
        so.write_bytes(np.random.default_rng(0).bytes(len(data)))
    elif how == "one byte flipped":
        i = len(data) // 3
        so.write_bytes(data[:i] + bytes([data[i] ^ 0xFF]) + data[i + 1 :])
    elif how == "checksum file removed":
        so.with_suffix(".sha256").unlink()


@pytest.mark.skipif(cc.compiler() is None, reason="no C compiler")
def test_damaged_entries_are_deleted_rebuilt_and_warned_about(tmp_path):
    name = f"cache_probe_{uuid.uuid4().hex[:8]}"
    first = _run(name, tmp_path)
    assert first.returncode == 0, first.stderr
    expected = first.stdout
    (so,) = (tmp_path / "compiled").glob(f"{name}_*.so")
    assert cc.entry_problem(so) is None
    for how in ("truncated to half", "emptied", "random bytes", "one byte flipped", "checksum file removed"):
        _corrupt(so, how)
        assert cc.entry_problem(so) is not None, how
        again = _run(name, tmp_path)
        assert again.returncode == 0, (how, again.returncode, again.stderr[-2000:])
        assert again.stdout == expected, how
        assert "CompileCacheWarning" in again.stderr and "deleting and rebuilding" in again.stderr, how
        assert cc.entry_problem(so) is None, how  # rebuilt and valid again
    quiet = _run(name, tmp_path)
    assert quiet.returncode == 0 and "Warning" not in quiet.stderr


def _fn(name):
    x = ca.SX.sym("x", 2)
    return ca.Function(name, [x], [2 * x])


def test_a_failing_compiler_warns_once_naming_it_and_falls_back(tmp_path, monkeypatch):
    monkeypatch.setenv("ADCS_OPT_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", "/bin/false")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        fns = [cc.native_or_vm(_fn(f"fallback_{i}_{uuid.uuid4().hex[:6]}")) for i in range(3)]
    assert all(isinstance(f, cc.VMFunction) for f in fns)
    np.testing.assert_allclose(fns[0]([1.0, 2.0]), [2.0, 4.0])
    msgs = [str(w.message) for w in caught if issubclass(w.category, cc.CompilerWarning)]
    assert len(msgs) == 1, msgs
    assert "/bin/false" in msgs[0] and "exit status 1" in msgs[0] and "virtual machine" in msgs[0]
    assert not list((tmp_path / "compiled").glob("*.so"))


def test_no_compiler_warns_too(tmp_path, monkeypatch):
    monkeypatch.setenv("ADCS_OPT_CACHE", str(tmp_path))
    monkeypatch.setattr(cc, "compiler", lambda: None)
    with pytest.warns(cc.CompilerWarning, match="no C compiler found"):
        assert isinstance(cc.native_or_vm(_fn("no_cc")), cc.VMFunction)


def test_no_warning_when_the_vm_is_asked_for(recwarn):
    cc.native_or_vm(_fn("asked_vm"), use_native=False)
    assert not [w for w in recwarn if issubclass(w.category, cc.CompilerWarning)]


def _entry(directory, name, size, age_s):
    so = directory / f"{name}.so"
    so.write_bytes(b"\0" * size)
    so.with_suffix(".sha256").write_text(f"{size} {'0' * 64}\n")
    t = time.time() - age_s
    os.utime(so, (t, t))
    return so


def test_eviction_removes_the_least_recently_used_entries_first(tmp_path):
    old = _entry(tmp_path, "old", 4000, 300)
    mid = _entry(tmp_path, "mid", 4000, 200)
    new = _entry(tmp_path, "new", 4000, 100)
    stale = tmp_path / ".x.so.123.tmp"
    stale.write_bytes(b"\0" * 10)
    os.utime(stale, (time.time() - 2 * cc.STALE_TEMP_S,) * 2)
    removed = cc.evict(tmp_path, limit_bytes=9000)
    assert removed == [old] and not old.exists() and not old.with_suffix(".sha256").exists()
    assert mid.exists() and new.exists() and not stale.exists()
    # The entry in use is kept even when it alone exceeds the cap.
    assert cc.evict(tmp_path, keep=mid, limit_bytes=1) == [new] and mid.exists()


@pytest.mark.skipif(cc.compiler() is None, reason="no C compiler")
def test_loading_an_entry_marks_it_used(tmp_path, monkeypatch):
    monkeypatch.setenv("ADCS_OPT_CACHE", str(tmp_path))
    fn = _fn(f"lru_{uuid.uuid4().hex[:6]}")
    so = cc._shared_library(fn, "-O0")
    os.utime(so, (1e9, 1e9))
    assert cc._shared_library(fn, "-O0") == so and so.stat().st_mtime > time.time() - 60


def test_cache_cap_from_the_environment(monkeypatch):
    monkeypatch.setenv(cc.CACHE_MAX_ENV, "50")
    assert cc.cache_limit_bytes() == 50_000_000
    monkeypatch.setenv(cc.CACHE_MAX_ENV, "lots")
    with pytest.warns(cc.CompileCacheWarning, match="ADCS_OPT_CACHE_MAX_MB"):
        assert cc.cache_limit_bytes() == int(cc.DEFAULT_CACHE_MAX_MB * 1e6)
    monkeypatch.delenv(cc.CACHE_MAX_ENV)
    assert cc.cache_limit_bytes() == int(cc.DEFAULT_CACHE_MAX_MB * 1e6)


def test_help_documents_the_cache_and_how_to_clear_it(capsys):
    from adcs_opt.cli import main

    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert "$ADCS_OPT_CACHE" in out and "rm -rf ~/.cache/adcs_opt/compiled" in out
    assert f"$ADCS_OPT_CACHE_MAX_MB (default {cc.DEFAULT_CACHE_MAX_MB:g})" in out


@pytest.mark.skipif(cc.compiler() is None, reason="no C compiler")
def test_native_flags_round_as_the_vm_does():
    """-march=native with -ffp-contract=off: no fused multiply-add changes a rounding (a*b + c where
    FMA and two roundings differ), so the library equals CasADi's VM bit for bit."""
    x = ca.SX.sym("x", 3)
    f = ca.Function(f"fma_probe_{uuid.uuid4().hex[:6]}", [x], [x[0] * x[1] + x[2], ca.sqrt(x[0]) * x[1] - x[2]])
    rng = np.random.default_rng(3)
    native = cc.NativeFunction(f)
    for v in rng.uniform(0.1, 10.0, (200, 3)):
        v[2] = -v[0] * v[1]  # the sum cancels: FMA would keep the product's low bits
        got = [float(np.ravel(o)[0]) for o in native(v)]
        want = [float(o) for o in f(v)]
        assert got == want


@pytest.mark.skipif(cc.compiler() is None, reason="no C compiler")
def test_only_entry_points_are_exported_and_helpers_are_direct_calls():
    """-fvisibility=hidden: CasADi's helpers (casadi_sq, casadi_fmax ...) are not in the dynamic symbol
    table, so they are called directly (inlined) instead of through the PLT; the entry points are, and the
    library still equals the VM bit for bit."""
    import ctypes

    x = ca.SX.sym("x", 2)
    f = ca.Function(f"visibility_probe_{uuid.uuid4().hex[:6]}", [x], [ca.fmax(x[0], x[1]) ** 2 + ca.fmin(x[0], 0.5)])
    so = cc._shared_library(f, cc.NATIVE_CFLAGS)
    lib = ctypes.CDLL(str(so))
    for entry in (f.name(), f"{f.name()}_work", f"{f.name()}_sparsity_in", f"{f.name()}_n_in"):
        assert hasattr(lib, entry), entry
    for helper in ("sq", "fmax", "fmin"):
        assert not hasattr(lib, f"{so.stem}_{helper}"), helper
    native = cc.NativeFunction(f)
    for v in np.random.default_rng(5).uniform(-2.0, 2.0, (100, 2)):
        assert float(np.ravel(native(v))[0]) == float(f(v))


@pytest.mark.skipif(cc.compiler() is None, reason="no C compiler")
def test_inlined_fmax_and_fmin_equal_libm_for_nan_and_signed_zeros():
    """casadi_fmax / casadi_fmin written out (no libm call) return what CasADi's VM returns, bit for bit:
    NaN operands, zeros of both signs (libm's fmax(0.0, -0.0) is -0.0 on x86-64, the VM's 0.0), equal
    and ordinary values."""
    x = ca.SX.sym("x", 2)
    f = ca.Function(f"minmax_probe_{uuid.uuid4().hex[:6]}", [x], [ca.fmax(x[0], x[1]), ca.fmin(x[0], x[1])])
    assert "fmax(x, y)" not in cc.inline_min_max(cc_source(f))
    native = cc.NativeFunction(f)
    special = [np.nan, 0.0, -0.0, 1.0, -1.0, np.inf, -np.inf, 2.5]
    for a in special:
        for b in special:
            got = [np.float64(np.ravel(o)[0]) for o in native([a, b])]
            want = [np.float64(o) for o in f([a, b])]
            assert [g.tobytes() for g in got] == [w.tobytes() for w in want], (a, b)


def cc_source(f) -> str:
    gen = ca.CodeGenerator("probe.c", {"with_header": False})
    gen.add(f)
    return gen.dump()


def test_a_compiler_without_march_native_gets_the_portable_flags(tmp_path, monkeypatch):
    if cc.compiler() is None:
        pytest.skip("no C compiler")
    real = cc.compiler()
    wrapper = tmp_path / "cc_no_native"
    wrapper.write_text(
        f'#!/bin/sh\nfor a in "$@"; do [ "$a" = "-march=native" ] && exit 1; done\nexec {real} "$@"\n', encoding="utf-8"
    )
    wrapper.chmod(0o755)
    monkeypatch.setenv("ADCS_OPT_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", str(wrapper))
    cc._takes_native_flags.cache_clear()
    with warnings.catch_warnings():
        warnings.simplefilter("error", cc.CompilerWarning)
        f = cc.NativeFunction(_fn(f"portable_{uuid.uuid4().hex[:6]}"))
    np.testing.assert_allclose(f([1.0, 2.0]), [2.0, 4.0])
    assert not cc._takes_native_flags(str(wrapper))
