"""Benchmark: the C export of a scenario's flight software (``adcs-opt codegen``).

Run: ``python benchmarks/bench_codegen.py [scenario] [--reps N]`` (default orcasat, 200 passes).

Prints, on this machine:

* ns per ``adcs_fsw_step`` on x86-64 (gcc -O2, double and float32, ``--optimize speed`` and ``size``)
  over the recorded ticks of a 10 s run (the real mix: a full tick when a sensor sample is fresh, the
  quiet tick between), and the full and quiet ticks apart;
* ``size`` text / data / bss of the step object (``adcs_fsw.o``) and of the block entry points
  (``adcs_fsw_blocks.o``), x86-64 -O2 and, with gcc-arm-none-eabi, the Cortex-M4F (-mcpu=cortex-m4 -mthumb
  -mfloat-abi=hard -mfpu=fpv4-sp-d16 -Os) float32 and double builds, with the double-precision
  routines each M4F build calls (``nm``);
* the size lever: CasADi's C as generated vs the lean rewrite (:mod:`adcs_opt.codegen.csource`);
* what dominates: each block's Function alone (M4F float32 text, speed and size), the blocks of the
  target's wording (MEKF + LQR + magnetorquer allocation + modes) compiled together, and the size
  build's largest functions (``-fno-inline``);
* linked images (M4F float32, unused sections removed, newlib-nano): a program that calls the step, and
  one that calls only the target's blocks' entry points, split by the link map into the emitted code,
  newlib's libm and the rest.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from adcs_opt.codegen.build import (
    M4F_CC,
    M4F_CFLAGS,
    build_library,
    double_routines,
    heap_symbols,
    section_sizes,
)
from adcs_opt.codegen.csource import casadi_source, lean_source
from adcs_opt.codegen.emit import emit_flight_software, measurement_signals, record_run, scenario_initial_state
from adcs_opt.scenario import load_scenario
from adcs_opt.sim.setup import build_simulation

X86_CFLAGS = "-std=c99 -O2"
M4F_DOUBLE = M4F_CFLAGS.replace("-Wall -Wextra -Werror ", "")

TIMER_C = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "adcs_fsw.h"

static adcs_fsw_state x;
static adcs_fsw_measurements y;
static adcs_fsw_commands u;
static adcs_fsw_logs logs;
static adcs_fsw_work work;

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* argv: rows file (t, y per row, doubles), rows, passes, mode (0 all, 1 full ticks, 2 quiet ticks) */
int main(int argc, char **argv) {
  FILE *f = fopen(argv[1], "rb");
  int n = atoi(argv[2]), reps = atoi(argv[3]), mode = atoi(argv[4]), r, k, j, m = 0;
  double *rows = malloc(sizeof(double) * n * (1 + ADCS_FSW_N_MEASUREMENTS)), t0, best = 1e300, sink = 0;
  int *use = malloc(sizeof(int) * n);
  size_t want = (size_t)n * (1 + ADCS_FSW_N_MEASUREMENTS);
  if (!f || fread(rows, sizeof(double), want, f) != want) return 2;
  for (k = 0; k < n; ++k) {
    double t = rows[k * (1 + ADCS_FSW_N_MEASUREMENTS)];
    int full = (t - (double)(long)(t + 0.5)) < 1e-9 && (t - (double)(long)(t + 0.5)) > -1e-9;
    if (mode == 0 || (mode == 1 && full) || (mode == 2 && !full)) use[m++] = k;
  }
  adcs_fsw_init(&x);
  for (r = 0; r < 5; ++r) {
    double el;
    t0 = now();
    for (j = 0; j < reps; ++j)
      for (k = 0; k < m; ++k) {
        double *row = rows + use[k] * (1 + ADCS_FSW_N_MEASUREMENTS);
        adcs_real *py = (adcs_real *)&y;
        int i;
        for (i = 0; i < ADCS_FSW_N_MEASUREMENTS; ++i) py[i] = (adcs_real)row[1 + i];
        adcs_fsw_step((adcs_real)row[0], &x, &y, &u, &logs, &work);
        sink += ((adcs_real *)&u)[0];
      }
    el = (now() - t0) / ((double)reps * m);
    if (el < best) best = el;
  }
  printf("%.1f %d %g\n", best * 1e9, m, sink);
  return 0;
}
"""


def _emit(sim, directory: Path, *, float32: bool, recorded, optimize: str = "speed"):
    return emit_flight_software(
        sim.flight_software,
        directory,
        measurements=measurement_signals(sim.sensors),
        initial_state=scenario_initial_state(sim),
        float32=float32,
        optimize=optimize,
        title="benchmark build",
        recorded=recorded,
    )


def _time_steps(directory: Path, rows: np.ndarray, reps: int) -> dict[str, float]:
    build_library(directory, cc="gcc", cflags=X86_CFLAGS)
    (directory / "timer.c").write_text(TIMER_C)
    exe = directory / "timer"
    subprocess.run(
        ["gcc", *X86_CFLAGS.split(), "timer.c", "libadcs_fsw.a", "-lm", "-o", str(exe)], cwd=directory, check=True
    )
    rows_file = directory / "rows.bin"
    np.ascontiguousarray(rows, dtype=np.float64).tofile(rows_file)
    out = {}
    for mode, name in ((0, "mix"), (1, "full"), (2, "quiet")):
        res = subprocess.run([str(exe), str(rows_file), str(rows.shape[0]), str(reps), str(mode)], capture_output=True)
        out[name] = float(res.stdout.split()[0])
    return out


def _sizes(directory: Path, cc: str, cflags: str):
    built = build_library(directory, cc=cc, cflags=cflags)
    step, blocks = (section_sizes(o, cc=cc) for o in built.objects)
    return built, step, blocks


def _fmt(s) -> str:
    return f"text {s.text:>7,}  data {s.data:>5,}  bss {s.bss:>3,}"


def _raw_object(fn, directory: Path, *, cc: str, cflags: str, real: str, lean: bool, float32: bool):
    """Text of the step Function alone, CasADi's C as generated (lean=False) or rewritten."""
    src = casadi_source([fn], name="adcs_fsw", real=real, verbose=not lean)
    if lean:
        src = lean_source(src, [fn.name()], float32=float32)
        src += "\nint use_step(const casadi_real **a, casadi_real **r, casadi_int *iw, casadi_real *w) {\n"
        src += f"  return {fn.name()}_casadi(a, r, iw, w, 0);\n}}\n"
    path = directory / f"raw_{real}_{int(lean)}.c"
    path.write_text(src)
    obj = path.with_suffix(".o")
    subprocess.run([cc, *cflags.split(), "-c", str(path), "-o", str(obj)], check=True, capture_output=True)
    return section_sizes(obj, cc=cc).text, double_routines([obj], cc=cc)


def _m4f_float_text(fn, directory: Path) -> int:
    return _raw_object(fn, directory, cc=M4F_CC, cflags=M4F_DOUBLE, real="float", lean=True, float32=True)[0]


#: The blocks of the footprint target's wording (MEKF + LQR + magnetorquer allocation + modes).
SCOPE_CLASSES = ("FilterBlock", "MagneticLQR", "MagnetorquerAllocation", "ModeManager")


def _together(functions, directory: Path, *, cc: str, cflags: str, tag: str) -> int:
    """Text of several Functions emitted into one lean float32 unit (shared helpers and sub-Functions once)."""
    names = [g.name() for g in functions]
    src = lean_source(casadi_source(functions, name=f"scope_{tag}", real="float", verbose=False), names, float32=True)
    for n in names:
        src += f"\nint use_{n}(const casadi_real **a, casadi_real **r, casadi_int *iw, casadi_real *w) "
        src += f"{{ return {n}_casadi(a, r, iw, w, 0); }}\n"
    path = directory / f"scope_{tag}.c"
    path.write_text(src)
    obj = path.with_suffix(".o")
    subprocess.run([cc, *cflags.split(), "-c", str(path), "-o", str(obj)], check=True, capture_output=True)
    return section_sizes(obj, cc=cc).text


def _by_function(directory: Path, cc: str, cflags: str) -> list[tuple[int, str, str]]:
    """``(bytes, symbol, CasADi Function)`` of the emitted step built with -fno-inline, largest first."""
    obj = directory / "by_function.o"
    subprocess.run(
        [cc, *cflags.split(), "-fno-inline", "-c", str(directory / "adcs_fsw.c"), "-o", str(obj)],
        check=True,
        capture_output=True,
    )
    nm = cc.replace("gcc", "nm") if cc.endswith("gcc") else "nm"
    out = subprocess.run([nm, "--size-sort", "-S", str(obj)], capture_output=True, text=True, check=True).stdout
    lines = (directory / "adcs_fsw.c").read_text().splitlines()
    what = {}
    for i, line in enumerate(lines):
        if line.startswith("static int casadi_f") and i > 0:
            what["adcs_fsw_" + line.split()[2].split("(")[0].removeprefix("casadi_")] = lines[i - 1][3:].split(":")[0]
    rows = []
    for line in out.splitlines():
        _, size, _, sym = line.split()
        base = sym.split(".")[0]
        rows.append((int(size, 16), base, what.get(base, "(table)" if base[9:10] in "csxz" else "")))
    return sorted(rows, reverse=True)


#: Link flags of a bare-metal Cortex-M4F image: unused functions dropped, newlib-nano and its libm.
M4F_LINK = "-ffunction-sections -fdata-sections -Wl,--gc-sections --specs=nano.specs --specs=nosys.specs"


def _call_program(entries) -> str:
    """A main() that calls the given block entry points (or the step, ``entries=None``) once, so that a
    linked image keeps exactly what they need."""
    lines = ['#include "adcs_fsw.h"']
    if entries is None:
        lines += [
            "static adcs_fsw_state x; static adcs_fsw_measurements y; static adcs_fsw_commands u;",
            "static adcs_fsw_logs logs; static adcs_fsw_work work;",
            "int main(void) { adcs_fsw_init(&x); return adcs_fsw_step(0, &x, &y, &u, &logs, &work); }",
        ]
        return "\n".join(lines) + "\n"
    lines.append("static adcs_fsw_block_work work;")
    body = []
    for e in entries:
        args = ["0"]
        for _, c, n in list(e.inputs[1:]) + list(e.outputs):
            lines.append(f"static adcs_real {e.block}_{c}[{max(n, 1)}];")
            args.append(f"{e.block}_{c}")
        body.append(f"  r |= {e.c_name}({', '.join(args)}, &work);")
    lines += ["int main(void) {", "  int r = 0;", *body, "  return r;", "}"]
    return "\n".join(lines) + "\n"


_MAP_ENTRY = re.compile(r"^\s*(\.\S+)?\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S+\.o\)?)$")


def _linked_image(directory: Path, entries, tag: str) -> dict[str, int]:
    """Text bytes of a Cortex-M4F float32 image that calls ``entries`` (None: the step), linked with unused
    sections removed, from the link map: ``library`` (the emitted code kept), ``libm`` (newlib's float
    routines), ``other`` (start-up, the C library, main), ``total`` (``size`` of the image)."""
    src = "adcs_fsw.c" if entries is None else "adcs_fsw_blocks.c"
    (directory / f"image_{tag}.c").write_text(_call_program(entries))
    flags = [*M4F_CFLAGS.split(), "-ffunction-sections", "-fdata-sections"]
    for c, o in ((src, f"lib_{tag}.o"), (f"image_{tag}.c", f"image_{tag}.o")):
        subprocess.run([M4F_CC, *flags, "-c", c, "-o", o], cwd=directory, check=True, capture_output=True)
    elf, mapfile = f"image_{tag}.elf", directory / f"image_{tag}.map"
    link = [M4F_CC, *flags, *M4F_LINK.split(), f"-Wl,-Map={mapfile.name}", f"image_{tag}.o", f"lib_{tag}.o", "-lm"]
    subprocess.run([*link, "-o", elf], cwd=directory, check=True, capture_output=True)
    out = {"library": 0, "libm": 0, "other": 0}
    kept, name = False, None
    for line in mapfile.read_text().splitlines():
        if line.startswith("Linker script and memory map"):
            kept = True
        m = _MAP_ENTRY.match(line) if kept else None
        if m is None:
            name = line.split()[0] if kept and line.startswith(" .") and len(line.split()) == 1 else None
            continue
        section = m.group(1) or name
        name = None
        if not section or not section.startswith((".text", ".rodata")):
            continue
        size, where = int(m.group(3), 16), m.group(4)
        key = "library" if where == f"lib_{tag}.o" else "libm" if "libm.a(" in where else "other"
        out[key] += size
    out["total"] = section_sizes(directory / elf, cc=M4F_CC).text
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", nargs="?", default="orcasat")
    ap.add_argument("--reps", type=int, default=200)
    args = ap.parse_args()
    sim = build_simulation(load_scenario(args.scenario))
    fsw = sim.flight_software
    recorded = record_run(sim, 10.0)
    rows = np.column_stack([recorded[0], recorded[1]])
    have_arm = shutil.which(M4F_CC) is not None
    print(f"adcs-opt codegen benchmark, {dt.date.today()}, {platform.machine()} {platform.processor() or ''}".strip())
    print(f"  cpu: {_cpu()}; load average {os.getloadavg()[0]:.2f}; gcc {_version('gcc')}")
    f = fsw.function()
    print(
        f"  scenario {args.scenario}: blocks {[b.name for b in fsw.blocks]}; y {fsw.n_measurements}, "
        f"x {fsw.n_states}, u {fsw.n_commands}, logs {sum(s.size for s in fsw.log_signals)}; "
        f"work w {f.sz_w()} reals"
    )
    emitted_float = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for optimize, float32 in (("speed", False), ("speed", True), ("size", False), ("size", True)):
            d = tmp / f"{optimize}_{'float32' if float32 else 'double'}"
            emitted = _emit(sim, d, float32=float32, recorded=recorded, optimize=optimize)
            if float32:
                emitted_float[optimize] = emitted
            ns = _time_steps(d, rows, args.reps)
            _, step, blocks = _sizes(d, "gcc", X86_CFLAGS)
            label = f"{'float32' if float32 else 'double '}, --optimize {optimize}"
            print(
                f"x86-64 {label}: {ns['mix']:.0f} ns/step over the recorded ticks "
                f"(full tick {ns['full']:.0f} ns, quiet tick {ns['quiet']:.0f} ns); "
                f"work {emitted.function.sz_w()} reals"
            )
            print(f"    step   adcs_fsw.o        {_fmt(step)}")
            print(f"    blocks adcs_fsw_blocks.o {_fmt(blocks)}")
            if have_arm:
                flags = M4F_CFLAGS if float32 else M4F_DOUBLE
                built, step, blocks = _sizes(d, M4F_CC, flags)
                dbl = sorted(double_routines(built.objects[:1], cc=M4F_CC))
                heap = heap_symbols(built.objects, cc=M4F_CC)
                print(f"  Cortex-M4F {label} -Os:")
                print(f"    step   adcs_fsw.o        {_fmt(step)}")
                print(f"    blocks adcs_fsw_blocks.o {_fmt(blocks)}")
                print(f"    double routines called by the step: {dbl or 'none'}; allocator: {sorted(heap) or 'none'}")
        if have_arm:
            print("Size lever (the step alone, Cortex-M4F -Os, text bytes):")
            raw_d, dd = _raw_object(f, tmp, cc=M4F_CC, cflags=M4F_DOUBLE, real="double", lean=False, float32=False)
            raw_f, df = _raw_object(f, tmp, cc=M4F_CC, cflags=M4F_DOUBLE, real="float", lean=False, float32=False)
            lean_f, dl = _raw_object(f, tmp, cc=M4F_CC, cflags=M4F_DOUBLE, real="float", lean=True, float32=True)
            print(f"  CasADi as generated, double:                     {raw_d:>7,}  double routines {len(dd)}")
            print(f"  CasADi as generated, casadi_real=float:          {raw_f:>7,}  double routines {sorted(df)}")
            print(f"  lean rewrite + float literals and libm (emitted): {lean_f:>7,}  double routines {sorted(dl)}")
            print("What dominates (each block's Function alone, float32, Cortex-M4F -Os; text speed / size):")
            per_form = {o: fsw.block_functions(optimize=o) for o in ("speed", "size")}
            for k, b in enumerate(fsw.blocks):
                texts = [
                    _raw_object(
                        per_form[o][k], tmp, cc=M4F_CC, cflags=M4F_DOUBLE, real="float", lean=True, float32=True
                    )[0]
                    for o in ("speed", "size")
                ]
                print(f"  {b.name:<14} {type(b).__name__:<22} text {texts[0]:>7,} / {texts[1]:>7,}")
            scope = [k for k, b in enumerate(fsw.blocks) if type(b).__name__ in SCOPE_CLASSES]
            names = [fsw.blocks[k].name for k in scope]
            for o in ("speed", "size"):
                text = _together([per_form[o][k] for k in scope], tmp, cc=M4F_CC, cflags=M4F_DOUBLE, tag=o)
                print(
                    f"  MEKF + LQR + magnetorquer allocation + modes ({', '.join(names)}) together, {o}: text {text:,}"
                )
            print(f"Linked Cortex-M4F float32 images ({M4F_LINK}; text bytes from the link map):")
            for o in ("speed", "size"):
                d = tmp / f"{o}_float32"
                entries = [e for e in emitted_float[o].blocks if e.block in names]
                for what, ents in (("the step", None), (f"the blocks {', '.join(names)} only", entries)):
                    img = _linked_image(d, ents, "step" if ents is None else "scope")
                    print(
                        f"  {o:<5} {what:<44} emitted code {img['library']:>6,} + libm {img['libm']:>5,} "
                        f"+ start-up/libc/main {img['other']:>5,} = image text {img['total']:>6,}"
                    )
            print("By function, --optimize size, float32, Cortex-M4F -Os -fno-inline (bytes; 15 largest):")
            for size, name, what in _by_function(tmp / "size_float32", M4F_CC, M4F_DOUBLE)[:15]:
                print(f"  {size:>6,}  {name:<22} {what}")
        else:
            print("(arm-none-eabi-gcc not installed: apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)")


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip() + f" ({os.cpu_count()} cores)"
    except OSError:
        pass
    return platform.processor() or "unknown"


def _version(cc: str) -> str:
    out = subprocess.run([cc, "-dumpfullversion"], capture_output=True, text=True).stdout.strip()
    return out or "?"


if __name__ == "__main__":
    main()
