"""A self-contained C library of catalog Functions, with an example program.

:func:`write_library` writes, into one folder:

* ``<name>.c`` / ``<name>.h`` per Function: casadi's generated code
  (``CodeGenerator`` with ``with_header``), plain C99 plus ``<math.h>``;
* ``<name>_rt.h``: the documented real-time wrapper. Every input and output
  (meaning, layout, unit of each element) is listed in its comment, and a
  struct holds the input and output arrays *and* the work arrays casadi
  needs, sized at compile time from the generated ``*_SZ_*`` constants, so
  that ``<name>_rt_eval`` neither allocates nor makes a system call;
  ``<name>_rt_init`` / ``_rt_free`` do the ``incref``/``checkout`` and
  ``release``/``decref`` once, outside the loop;
* ``example.c``: reads inputs (or uses the built-in nominal point), calls each
  Function ``N`` times in a loop, prints the outputs with ``%.17g`` and the
  time per call;
* ``Makefile`` (static and shared library, example) and ``CMakeLists.txt``;
* ``inputs.txt`` (the nominal inputs) and ``expected.txt`` (the interpreted
  Function's outputs there), so a build can be checked without Python.

The C interface is dense and column-major throughout (the catalog densifies).
"""

from __future__ import annotations

import os
import pathlib
import re
import subprocess
import textwrap
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import numpy.typing as npt

from ..codegen.compile import compiler, generate_source
from ..codegen.units import describe
from . import catalog

#: Flat float arrays (a Function's inputs or outputs, column-major).
FloatArray = npt.NDArray[np.float64]

#: The casadi version, named in the generated headers. casadi sets ``__version__`` when
#: imported; its stubs do not declare it (older casadi has no stubs: then unused).
_CASADI_VERSION: str = ca.__version__  # type: ignore[attr-defined, unused-ignore]

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass
class Library:
    """What :func:`write_library` wrote: the folder, the Functions, the files."""

    out: pathlib.Path
    lib_name: str
    names: list[str]
    files: list[str] = field(default_factory=list)


def _cident(s: str) -> str:
    if not _IDENT.match(s):
        raise ValueError(f"{s!r} is not a C identifier (rename the Function argument)")
    return s


def _shape(f: ca.Function, i: int, out: bool) -> tuple[int, int]:
    return (f.size1_out(i), f.size2_out(i)) if out else (f.size1_in(i), f.size2_in(i))


def _fmt(v: float) -> str:
    return (
        repr(float(v))
        if np.isfinite(v)
        else ("NAN" if np.isnan(v) else ("INFINITY" if v > 0 else "-INFINITY"))
    )


def _wrapped(lines: list[str]) -> list[str]:
    """The first (description) line wrapped to the header's width, continuation indented."""
    head = textwrap.wrap(lines[0], 90, subsequent_indent="    ")
    return ["  " + s for s in head + lines[1:]]


def argument_doc(name: str) -> list[str]:
    """The header's documentation lines for every input and output of ``name``."""
    f = catalog.get(name)
    args = catalog.entry(name).args()
    lines = ["Inputs (SI units; dense, column-major):"]
    for i in range(f.n_in()):
        lines += _wrapped(describe(args, f.name_in(i), _shape(f, i, False)))
    lines.append("Outputs:")
    for i in range(f.n_out()):
        lines += _wrapped(describe(args, f.name_out(i), _shape(f, i, True)))
    return lines


def wrapper_header(name: str) -> str:
    """Text of ``<name>_rt.h``: documented, preallocated, allocation-free calls."""
    f = catalog.get(name)
    e = catalog.entry(name)
    up = name.upper()  # our macros; casadi's are <name>_SZ_* (name as given)
    outs_ = f.name_out()
    note = (
        (
            " *\n * A stride the map cannot complete is a result, not an error: liftoff_found "
            "(or flags[1]) = 0\n * and NaN liftoff quantities; gap < 0: no touchdown. "
            "Check them before use.\n"
        )
        if ("liftoff_found" in outs_ or "flags" in outs_)
        else ""
    )
    doc = "\n".join(f" *   {s}" if s else " *" for s in argument_doc(name))
    ins = "\n".join(
        f"  casadi_real {_cident(f.name_in(i))}[{max(f.nnz_in(i), 1)}];" for i in range(f.n_in())
    )
    outs = "\n".join(
        f"  casadi_real {_cident(f.name_out(i))}[{max(f.nnz_out(i), 1)}];" for i in range(f.n_out())
    )
    wire = "\n".join(
        [f"  d->arg[{i}] = d->in.{f.name_in(i)};" for i in range(f.n_in())]
        + [f"  d->res[{i}] = d->out.{f.name_out(i)};" for i in range(f.n_out())]
    )
    return f"""/* {name}_rt.h: allocation-free calls of {name} (slipoc, casadi {_CASADI_VERSION}).
 *
 * {e.summary}.
 *
{doc}
 *
 * Use (C or C++; one {name}_rt per thread, e.g. static or on the stack):
 *
 *   static {name}_rt d;
 *   if ({name}_rt_init(&d) != 0) {{ ... }}  -- once, before the control loop
 *   d.in.{f.name_in(0)}[0] = ...;  -- fill the inputs (layout above)
 *   if ({name}_rt_eval(&d) != 0) {{ ... }}  -- each cycle: no allocation, no system call
 *   ... d.out.{f.name_out(0)}[0] ...  -- read the outputs
 *   {name}_rt_free(&d);  -- once, at shutdown
{note} */
#ifndef {up}_RT_H
#define {up}_RT_H

#include "{name}.h"

#ifdef __cplusplus
extern "C" {{
#endif

/* casadi's work sizes; a zero size still gets one element (C has no empty arrays). */
#define {up}_RT_SZ_ARG ({name}_SZ_ARG > 0 ? {name}_SZ_ARG : 1)
#define {up}_RT_SZ_RES ({name}_SZ_RES > 0 ? {name}_SZ_RES : 1)
#define {up}_RT_SZ_IW ({name}_SZ_IW > 0 ? {name}_SZ_IW : 1)
#define {up}_RT_SZ_W ({name}_SZ_W > 0 ? {name}_SZ_W : 1)

typedef struct {{
{ins}
}} {name}_in_t;

typedef struct {{
{outs}
}} {name}_out_t;

typedef struct {{
  {name}_in_t in;    /* inputs, filled by the caller */
  {name}_out_t out;  /* outputs, written by {name}_rt_eval */
  const casadi_real* arg[{up}_RT_SZ_ARG];
  casadi_real* res[{up}_RT_SZ_RES];
  casadi_int iw[{up}_RT_SZ_IW];
  casadi_real w[{up}_RT_SZ_W];
  int mem;
}} {name}_rt;

/* Check the work sizes, take a memory slot, point arg/res at in/out. 0 on success. */
static inline int {name}_rt_init({name}_rt* d) {{
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  if ({name}_work(&sz_arg, &sz_res, &sz_iw, &sz_w) != 0) return 1;
  if (sz_arg > {up}_RT_SZ_ARG || sz_res > {up}_RT_SZ_RES || sz_iw > {up}_RT_SZ_IW ||
      sz_w > {up}_RT_SZ_W) return 2;
  {name}_incref();
  d->mem = {name}_checkout();
  if (d->mem < 0) {{ {name}_decref(); return 3; }}
{wire}
  return 0;
}}

/* One evaluation: reads d->in, writes d->out. 0 on success. */
static inline int {name}_rt_eval({name}_rt* d) {{
  return {name}(d->arg, d->res, d->iw, d->w, d->mem);
}}

static inline void {name}_rt_free({name}_rt* d) {{
  {name}_release(d->mem);
  {name}_decref();
}}

#ifdef __cplusplus
}} /* extern "C" */
#endif

#endif /* {up}_RT_H */
"""


def _example_block(name: str) -> str:
    f = catalog.get(name)
    x0 = catalog.nominal(name)
    defaults, reads, prints = [], [], []
    for i in range(f.n_in()):
        a = f.name_in(i)
        vals = ", ".join(_fmt(v) for v in x0[i])
        defaults.append(
            f"    static const casadi_real {a}0[{f.nnz_in(i)}] = {{{vals}}};\n"
            f"    memcpy(d.in.{a}, {a}0, sizeof {a}0);"
        )
        reads.append(
            f"    if (read_values(in, d.in.{a}, {f.nnz_in(i)})) "
            f'{{ fprintf(stderr, "{name}: bad input {a}\\n"); return 1; }}'
        )
    for i in range(f.n_out()):
        a = f.name_out(i)
        prints.append(
            f"  for (i = 0; i < {f.nnz_out(i)}; ++i) "
            f'printf("OUT {name} {a} %ld %.17g\\n", i, (double)d.out.{a}[i]);'
        )
    return f"""
static int run_{name}(long n_calls, FILE* in) {{
  static {name}_rt d;  /* static storage: nothing on the heap, nothing per call */
  long i;
  double t0, t1;
  if ({name}_rt_init(&d) != 0) {{ fprintf(stderr, "{name}: init failed\\n"); return 1; }}
  if (in) {{
{chr(10).join(reads)}
  }} else {{
{chr(10).join(defaults)}
  }}
  t0 = now_s();
  for (i = 0; i < n_calls; ++i) {{
    if ({name}_rt_eval(&d) != 0) {{ fprintf(stderr, "{name}: eval failed\\n"); return 1; }}
  }}
  t1 = now_s();
{chr(10).join(prints)}
  printf("TIME {name} %ld %.3f\\n", n_calls, n_calls > 0 ? 1e9 * (t1 - t0) / n_calls : 0.0);
  {name}_rt_free(&d);
  return 0;
}}
"""


def example_source(names: list[str]) -> str:
    """Text of ``example.c`` calling every Function of the library in a loop."""
    incs = "\n".join(f'#include "{n}_rt.h"' for n in names)
    calls = "\n".join(f"  if (run_{n}(n_calls, in)) status = 1;" for n in names)
    return f"""/* example.c: call each slipoc Function N times, print outputs and time per call.
 *
 *   ./example [N [INPUTS]]     N calls each (default 1000000); INPUTS a file of
 *                              numbers ('-' for stdin; '#' starts a comment):
 *                              every input of every Function, in the order of
 *                              inputs.txt. Without INPUTS the built-in nominal
 *                              point (the same as inputs.txt) is used.
 *
 * Output lines: "OUT <function> <output> <index> <value>" (%.17g) and
 * "TIME <function> <N> <nanoseconds per call>".
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
{incs}

static double now_s(void) {{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}}

/* Read n numbers, skipping '#' comments. 0 on success. */
static int read_values(FILE* in, casadi_real* x, long n) {{
  long k = 0;
  while (k < n) {{
    int c = fgetc(in);
    if (c == EOF) return 1;
    if (c == '#') {{ while (c != '\\n' && c != EOF) c = fgetc(in); continue; }}
    if (c == ' ' || c == '\\t' || c == '\\n' || c == '\\r') continue;
    ungetc(c, in);
    {{ double v; if (fscanf(in, "%lf", &v) != 1) return 1; x[k++] = (casadi_real)v; }}
  }}
  return 0;
}}
{"".join(_example_block(n) for n in names)}
int main(int argc, char** argv) {{
  long n_calls = argc > 1 ? atol(argv[1]) : 1000000L;
  FILE* in = NULL;
  int status = 0;
  if (argc > 2) {{
    in = strcmp(argv[2], "-") == 0 ? stdin : fopen(argv[2], "r");
    if (!in) {{ fprintf(stderr, "cannot open %s\\n", argv[2]); return 2; }}
  }}
{calls}
  if (in && in != stdin) fclose(in);
  return status;
}}
"""


def makefile(lib: str, names: list[str]) -> str:
    srcs = " ".join(f"{n}.c" for n in names)
    return f"""# Build lib{lib}.a, lib{lib}.so and the example: make [CC=gcc] [CFLAGS="-O3 -fPIC"]
CC ?= cc
CFLAGS ?= -O3 -fPIC
LDLIBS = -lm
SRCS = {srcs}
OBJS = $(SRCS:.c=.o)

all: lib{lib}.a lib{lib}.so example

lib{lib}.a: $(OBJS)
\t$(AR) rcs $@ $(OBJS)

lib{lib}.so: $(OBJS)
\t$(CC) -shared -o $@ $(OBJS) $(LDLIBS)

example: example.o lib{lib}.a
\t$(CC) $(CFLAGS) -o $@ example.o lib{lib}.a $(LDLIBS)

%.o: %.c *.h
\t$(CC) $(CFLAGS) -c -o $@ $<

run: example
\t./example 1000000 inputs.txt

clean:
\trm -f $(OBJS) example.o example lib{lib}.a lib{lib}.so

.PHONY: all run clean
"""


def cmakelists(lib: str, names: list[str]) -> str:
    srcs = " ".join(f"{n}.c" for n in names)
    return f"""# The slipoc-generated library {lib} and its example.
# Standalone: cmake -S . -B build && cmake --build build
# In a project: add_subdirectory(path/to/this) and target_link_libraries(app PRIVATE {lib})
cmake_minimum_required(VERSION 3.10)
project({lib} C)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_library({lib} {srcs})
set_target_properties({lib} PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories({lib} PUBLIC ${{CMAKE_CURRENT_SOURCE_DIR}})
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options({lib} PRIVATE -O3)
endif()
if(UNIX)
  target_link_libraries({lib} PUBLIC m)
endif()
add_executable({lib}_example example.c)
set_target_properties({lib}_example PROPERTIES OUTPUT_NAME example)
target_link_libraries({lib}_example PRIVATE {lib})
"""


def inputs_text(names: list[str], values: dict[str, Sequence[npt.ArrayLike]] | None = None) -> str:
    """An INPUTS file for ``example``: per Function, every input's values in order."""
    lines = []
    for n in names:
        f = catalog.get(n)
        x = (values or {}).get(n) or catalog.nominal(n)
        lines.append(f"# {n}")
        for i in range(f.n_in()):
            v = np.asarray(x[i], dtype=float).ravel(order="F")
            lines.append(f"# {f.name_in(i)}\n" + " ".join(f"{a:.17g}" for a in v))
    return "\n".join(lines) + "\n"


def evaluate(name: str, inputs: Sequence[npt.ArrayLike]) -> dict[str, FloatArray]:
    """The interpreted Function's outputs at ``inputs``, flat column-major, by name."""
    f = catalog.get(name)
    out = f.call(
        [
            ca.DM(np.asarray(x, dtype=float).reshape(f.size1_in(i), f.size2_in(i), order="F"))
            for i, x in enumerate(inputs)
        ]
    )
    return {f.name_out(i): np.array(o).ravel(order="F") for i, o in enumerate(out)}


def write_library(
    names: Iterable[str], out: str | os.PathLike[str], *, lib_name: str = "slipoc_gen"
) -> Library:
    """Write the C library of catalog Functions ``names`` into the folder ``out``.

    Returns a :class:`Library`; build it with ``make`` (or CMake) in ``out``.
    """
    names = list(dict.fromkeys(names))
    if not names:
        raise ValueError("no Function names given")
    for n in names:
        catalog.entry(n)  # KeyError with the known names
    _cident(lib_name)
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lib = Library(out, lib_name, names)
    expected = []
    for n in names:
        generate_source(catalog.get(n), out, with_header=True)
        (out / f"{n}_rt.h").write_text(wrapper_header(n))
        lib.files += [f"{n}.c", f"{n}.h", f"{n}_rt.h"]
        expected += [
            f"{n} {k} {i} {v:.17g}"
            for k, vals in evaluate(n, catalog.nominal(n)).items()
            for i, v in enumerate(vals)
        ]
    files = {
        "example.c": example_source(names),
        "Makefile": makefile(lib_name, names),
        "CMakeLists.txt": cmakelists(lib_name, names),
        "inputs.txt": inputs_text(names),
        "expected.txt": "# interpreted casadi outputs at inputs.txt: function output "
        "index value\n" + "\n".join(expected) + "\n",
    }
    for fname, text in files.items():
        (out / fname).write_text(text)
        lib.files.append(fname)
    return lib


def build(
    out: str | os.PathLike[str], target: str = "all", *, cc: str | None = None
) -> subprocess.CompletedProcess[str]:
    """Run ``make target`` in ``out`` with slipoc's compiler (raises on failure)."""
    cc = cc or compiler()
    if cc is None:
        raise RuntimeError("no C compiler found (set CC)")
    return subprocess.run(
        ["make", "-s", f"CC={cc}", target], cwd=out, check=True, capture_output=True, text=True
    )


def parse_example_output(
    text: str,
) -> tuple[dict[str, dict[str, FloatArray]], dict[str, float]]:
    """``({function: {output: values}}, {function: ns_per_call})`` from ``example``'s stdout."""
    outs: dict[str, dict[str, list[float]]] = {}
    times: dict[str, float] = {}
    for line in text.splitlines():
        parts = line.split()
        if parts[:1] == ["OUT"]:
            vals = outs.setdefault(parts[1], {}).setdefault(parts[2], [])
            vals.append(float(parts[4]))
        elif parts[:1] == ["TIME"]:
            times[parts[1]] = float(parts[3])
    return ({f: {k: np.array(v) for k, v in d.items()} for f, d in outs.items()}, times)


def run_example(
    out: str | os.PathLike[str], n_calls: int = 1, inputs: str | None = None
) -> tuple[dict[str, dict[str, FloatArray]], dict[str, float]]:
    """Run the built example (``inputs`` a file name) and parse its output."""
    # Absolute: the program runs with cwd=out, where a relative path would not resolve.
    args = [str((pathlib.Path(out) / "example").resolve()), str(n_calls)] + (
        [inputs] if inputs else []
    )
    p = subprocess.run(args, check=True, capture_output=True, text=True, cwd=out)
    return parse_example_output(p.stdout)
