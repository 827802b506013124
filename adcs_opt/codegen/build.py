"""Build and inspect an emitted folder: the static library with any compiler, symbol and size checks.

* :func:`build_library` runs the emitted ``Makefile`` (``make CC=... CFLAGS=... lib``), or the same
  commands without ``make``, and returns the objects and the archive;
* :func:`undefined_symbols` / :func:`heap_symbols` / :func:`double_routines` read ``nm``: the library
  must call no allocator, and a float32 build no double-precision routine (libm's double functions,
  or the soft-float helpers ``__aeabi_d*``, ``__*df*`` a Cortex-M4F without a double FPU would link);
* :func:`section_sizes` is ``size``'s text / data / bss.
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from adcs_opt.codegen.csource import MATH_FUNCTIONS, CodegenError

#: Flags of the tests and the SIL build: strict C99, every warning an error.
STRICT_CFLAGS = "-std=c99 -Wall -Wextra -Werror -O2"
#: The Cortex-M4F float32 build of the footprint targets (Debian's gcc-arm-none-eabi).
M4F_CC = "arm-none-eabi-gcc"
M4F_CFLAGS = "-std=c99 -Wall -Wextra -Werror -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -Os"
HEAP_ROUTINES = frozenset({"malloc", "calloc", "realloc", "free", "aligned_alloc", "posix_memalign"})
_OBJECTS = ("adcs_fsw.o", "adcs_fsw_blocks.o")


@dataclass(frozen=True)
class BuiltLibrary:
    """The objects and archive of one build of an emitted folder."""

    directory: Path
    objects: tuple[Path, ...]
    archive: Path
    cc: str
    cflags: str


@dataclass(frozen=True)
class SectionSizes:
    text: int
    data: int
    bss: int


def _tool(cc: str, name: str) -> str:
    """The binutils tool of a compiler's target (``arm-none-eabi-gcc`` -> ``arm-none-eabi-nm``)."""
    base = Path(cc).name
    prefix = base[: -len("gcc")] if base.endswith("gcc") else ""
    return shutil.which(prefix + name) or shutil.which(name) or name


def _run(cmd: list[str], cwd: Path) -> None:
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if proc.returncode != 0:
        detail = (proc.stderr or proc.stdout).strip().splitlines()
        raise CodegenError(f"{' '.join(cmd[:3])} ... failed: {detail[0][:300] if detail else proc.returncode}")


def build_library(directory, *, cc: str = "gcc", cflags: str = STRICT_CFLAGS, use_make: bool = True) -> BuiltLibrary:
    """Compile the emitted folder's library (objects + ``libadcs_fsw.a``) with ``cc`` and ``cflags``."""
    d = Path(directory)
    if shutil.which(cc) is None:
        raise CodegenError(f"C compiler {cc!r} not found")
    for o in (*_OBJECTS, "libadcs_fsw.a"):
        (d / o).unlink(missing_ok=True)
    if use_make and shutil.which("make"):
        _run(["make", f"CC={cc}", f"CFLAGS={cflags}", f"AR={_tool(cc, 'ar')}", "lib"], d)
    else:
        for src in ("adcs_fsw.c", "adcs_fsw_blocks.c"):
            _run([cc, *shlex.split(cflags), "-c", src, "-o", src[:-2] + ".o"], d)
        _run([_tool(cc, "ar"), "rcs", "libadcs_fsw.a", *_OBJECTS], d)
    return BuiltLibrary(d, tuple(d / o for o in _OBJECTS), d / "libadcs_fsw.a", cc, cflags)


def undefined_symbols(obj, *, cc: str = "gcc") -> set[str]:
    """Symbols an object (or archive) needs from elsewhere (``nm -u``)."""
    out = subprocess.run([_tool(cc, "nm"), "-u", str(obj)], capture_output=True, text=True, check=True).stdout
    return {line.split()[-1] for line in out.splitlines() if line.strip() and not line.endswith(":")}


def heap_symbols(objects, *, cc: str = "gcc") -> set[str]:
    """Allocator routines referenced by the objects (must be empty)."""
    return set().union(*(undefined_symbols(o, cc=cc) & HEAP_ROUTINES for o in objects))


_SOFT_DOUBLE = re.compile(r"^__(aeabi_(d\w+|[filu]+2d|d2\w+|f2d)|\w*df\d?|extendsfdf2|truncdfsf2)$")


def double_routines(objects, *, cc: str = "gcc") -> set[str]:
    """Double-precision routines the objects call: libm double functions and soft-float helpers."""
    found = set()
    for o in objects:
        for sym in undefined_symbols(o, cc=cc):
            if sym in MATH_FUNCTIONS or _SOFT_DOUBLE.match(sym):
                found.add(sym)
    return found


def section_sizes(obj, *, cc: str = "gcc") -> SectionSizes:
    """``size`` (Berkeley format) of one object or executable."""
    out = subprocess.run([_tool(cc, "size"), str(obj)], capture_output=True, text=True, check=True).stdout
    fields = out.strip().splitlines()[-1].split()
    return SectionSizes(int(fields[0]), int(fields[1]), int(fields[2]))
