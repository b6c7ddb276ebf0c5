"""The ``slipoc codegen`` subcommand: export catalog Functions as a C library.

::

    slipoc codegen --list
    slipoc codegen NAME... --out DIR [--lib-name LIB] [--build] [--calls N]

Writes the sources, the documented ``<name>_rt.h`` wrappers, ``example.c``, a
Makefile and a CMakeLists.txt into DIR (:mod:`slipoc.codegen.library`).
``--build`` also runs ``make`` there and the example once, and checks its
output against the interpreted Functions (``expected.txt``) to 1e-12.

Exit codes: 0 done; 2 invalid input (unknown name, no name, bad folder) or
the build or check failed.
"""

from __future__ import annotations

import argparse
import subprocess
import sys


def add_subparser(subparsers) -> argparse.ArgumentParser:
    """Add ``codegen`` to ``subparsers`` (an ``add_subparsers()`` result) and return it."""
    p = subparsers.add_parser(
        "codegen", help="export maps and dynamics as a self-contained C library",
        description="Generate a C library (sources, documented headers, Makefile, "
                    "CMakeLists.txt, example.c) for the named Functions.")
    p.add_argument("names", nargs="*", metavar="NAME", help="catalog Function names "
                   "(see --list)")
    p.add_argument("--out", metavar="DIR", help="output folder (created)")
    p.add_argument("--list", action="store_true", help="list the exportable Functions")
    p.add_argument("--lib-name", default="slipoc_gen", help="library name (default slipoc_gen)")
    p.add_argument("--build", action="store_true",
                   help="also build with make, run the example and check it against Python")
    p.add_argument("--calls", type=int, default=100000, metavar="N",
                   help="calls per Function when --build runs the example (default 100000)")
    p.set_defaults(func=run)
    return p


def _list(out) -> int:
    from . import catalog

    width = max(len(n) for n in catalog.names())
    for n in catalog.names():
        f = catalog.get(n)
        sig = ", ".join(f"{f.name_in(i)}[{f.nnz_in(i)}]" for i in range(f.n_in()))
        print(f"{n:<{width}}  {catalog.entry(n).summary}\n{'':<{width}}  ({sig}) -> "
              f"{', '.join(f.name_out())}", file=out)
    return 0


def _check(lib, calls: int, out) -> int:
    """Build, run and compare with expected.txt; 0 when every value agrees to 1e-12."""
    import numpy as np

    from . import library

    library.build(lib.out)
    got, times = library.run_example(lib.out, calls, "inputs.txt")
    worst = 0.0
    for line in (lib.out / "expected.txt").read_text().splitlines():
        if line.startswith("#") or not line.strip():
            continue
        fn, name, i, v = line.split()
        ref, val = float(v), got[fn][name][int(i)]
        if np.isnan(ref) and np.isnan(val):
            continue
        worst = max(worst, abs(val - ref) / max(1.0, abs(ref)))
    for fn, ns in times.items():
        print(f"  {fn:<32} {ns / 1000:9.3f} us/call in C ({calls} calls)", file=out)
    ok = worst <= 1e-12
    print(f"C outputs vs interpreted casadi: max |diff| / max(1, |ref|) = {worst:.3g} "
          f"({'ok' if ok else 'FAILED'}, tolerance 1e-12)", file=out)
    return 0 if ok else 2


def run(args, out=None) -> int:
    """Run ``slipoc codegen`` with parsed ``args``; returns the exit code."""
    out = out or sys.stdout
    from . import catalog

    if args.list:
        return _list(out)
    if not args.names:
        print("slipoc codegen: give at least one NAME (see --list)", file=sys.stderr)
        return 2
    unknown = [n for n in args.names if n not in catalog.names()]
    if unknown:
        print(f"slipoc codegen: unknown Function(s) {', '.join(unknown)}; known: "
              f"{', '.join(catalog.names())}", file=sys.stderr)
        return 2
    if not args.out:
        print("slipoc codegen: --out DIR is required", file=sys.stderr)
        return 2
    from . import library

    try:
        lib = library.write_library(args.names, args.out, lib_name=args.lib_name)
    except (OSError, ValueError) as e:
        print(f"slipoc codegen: {e}", file=sys.stderr)
        return 2
    print(f"wrote {len(lib.files)} files to {lib.out}: {', '.join(lib.files)}", file=out)
    print(f"build: cd {lib.out} && make && ./example 1000000 inputs.txt", file=out)
    if args.build:
        try:
            return _check(lib, args.calls, out)
        except (OSError, RuntimeError, subprocess.CalledProcessError) as e:
            detail = getattr(e, "stderr", "") or str(e)
            print(f"slipoc codegen: build failed: {detail.strip()[:800]}", file=sys.stderr)
            return 2
    return 0


def main(argv=None) -> int:
    """Standalone entry point (``python -m slipoc.codegen.command``) until cli.py wires it."""
    parser = argparse.ArgumentParser(prog="slipoc")
    sub = parser.add_subparsers(dest="command", required=True)
    add_subparser(sub)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
