"""The ``slipoc codegen`` subcommand: export catalog Functions as a C library.

::

    slipoc codegen --list
    slipoc codegen NAME... --out DIR [--lib-name LIB] [--build] [--calls N] [--force]
    slipoc codegen --loop PROGRAM --out DIR [--lib-name LIB] [--build] [--force]

Writes the sources, the documented ``<name>_rt.h`` wrappers, ``example.c``, a
Makefile and a CMakeLists.txt into DIR (:mod:`slipoc.export.library`).
``--build`` also runs ``make`` and the example once, and checks its output
against the interpreted Functions (``expected.txt``) to 1e-12. ``--loop`` writes one
of the closed-loop example programs (:data:`LOOPS`: a controller and its plant in C,
no Python) with the library it links, instead of named Functions; with ``--build``
the program is built and run once (its default strides), and must exit 0 without a
``FALL`` line. Everything is
written through one :class:`slipoc.transaction.OutputTransaction`: generated
and built in DIR's staging folder, moved into place only when all of it
succeeded, with a manifest; a DIR holding files slipoc did not write (your own
Makefile) is refused unless ``--force``.

Exit codes: 0 done; 2 invalid input (unknown name, no name, names with ``--loop``,
``--calls`` < 1,
an output folder refused or not writable) or the build or check failed
(nothing written); 130 interrupted.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, TextIO

if TYPE_CHECKING:
    from .library import Library

#: The closed-loop examples ``--loop`` writes: program -> (module of slipoc.export, its
#: writer, what it runs).
LOOPS = {
    "deadbeat_loop": (
        "loop_example",
        "write_loop_example",
        "the damped apex map under the generated deadbeat controller, 1,000 strides",
    ),
    "ocp_loop": (
        "ocp_loop_example",
        "write_ocp_loop_example",
        "the damped apex map under the generated N = 10 OCP, receding",
    ),
    "exact_deadbeat_loop": (
        "exact_loop_example",
        "write_exact_loop_example",
        "the exact running stride in C under the generated deadbeat controller, 1,000 strides",
    ),
    "actuated_flat_loop": (
        "actuated_loop_example",
        "write_actuated_loop_example",
        "Chen 2020's actuated SLIP (ZOH run in C) under the flat-QP controller, 20 strides",
    ),
}


def add_subparser(
    subparsers: argparse._SubParsersAction[argparse.ArgumentParser],
) -> argparse.ArgumentParser:
    """Add ``codegen`` to ``subparsers`` (an ``add_subparsers()`` result) and return it."""
    p = subparsers.add_parser(
        "codegen",
        help="export maps and dynamics as a self-contained C library",
        description="Generate a C library (sources, documented headers, Makefile, "
        "CMakeLists.txt, example.c) for the named Functions.",
    )
    p.add_argument("names", nargs="*", metavar="NAME", help="catalog Function names (see --list)")
    p.add_argument(
        "--out",
        metavar="DIR",
        help="output folder (created; refused if it holds "
        "files slipoc did not write, unless --force)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="write into --out even if it holds "
        "files slipoc did not write or another run's results",
    )
    p.add_argument("--list", action="store_true", help="list the exportable Functions")
    p.add_argument(
        "--loop",
        choices=sorted(LOOPS),
        metavar="PROGRAM",
        help="write a closed-loop example program instead of named Functions: "
        + "; ".join(f"{k} ({v[2]})" for k, v in LOOPS.items()),
    )
    p.add_argument("--lib-name", default="slipoc_gen", help="library name (default slipoc_gen)")
    p.add_argument(
        "--build",
        action="store_true",
        help="also build with make, run the example and check it against Python",
    )
    p.add_argument(
        "--calls",
        type=int,
        default=100000,
        metavar="N",
        help="calls per Function when --build runs the example (>= 1, default 100000)",
    )
    p.set_defaults(func=run)
    return p


def _list(out: TextIO) -> int:
    from . import catalog

    width = max(len(n) for n in catalog.names())
    for n in catalog.names():
        f = catalog.get(n)
        sig = ", ".join(f"{f.name_in(i)}[{f.nnz_in(i)}]" for i in range(f.n_in()))
        print(
            f"{n:<{width}}  {catalog.entry(n).summary}\n{'':<{width}}  ({sig}) -> "
            f"{', '.join(f.name_out())}",
            file=out,
        )
    return 0


def _check(lib: Library, calls: int, out: TextIO) -> int:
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
    print(
        f"C outputs vs interpreted casadi: max |diff| / max(1, |ref|) = {worst:.3g} "
        f"({'ok' if ok else 'FAILED'}, tolerance 1e-12)",
        file=out,
    )
    return 0 if ok else 2


def run(args: argparse.Namespace, out: TextIO | None = None) -> int:
    """Run ``slipoc codegen`` with parsed ``args``; returns the exit code.

    The files are generated (and with ``--build`` built and checked) in the
    output folder's staging area and moved into place only when all of that
    succeeded (:mod:`slipoc.transaction`); a folder holding files slipoc did
    not write (a user's own Makefile or example.c) or another run's results
    is refused unless ``--force``, before anything is generated.
    """
    out = out or sys.stdout
    from . import catalog

    if args.list:
        return _list(out)
    loop = getattr(args, "loop", None)
    if loop is not None and args.names:
        print("slipoc codegen: give NAMEs or --loop, not both", file=sys.stderr)
        return 2
    if loop is None and not args.names:
        print("slipoc codegen: give at least one NAME (see --list)", file=sys.stderr)
        return 2
    unknown = [n for n in args.names if n not in catalog.names()]
    if unknown:
        print(
            f"slipoc codegen: unknown Function(s) {', '.join(unknown)}; known: "
            f"{', '.join(catalog.names())}",
            file=sys.stderr,
        )
        return 2
    if args.out is None:
        print("slipoc codegen: --out DIR is required", file=sys.stderr)
        return 2
    if args.build and args.calls < 1:  # the example times N calls: 0 would time nothing
        print(f"slipoc codegen: --calls must be at least 1 (got {args.calls})", file=sys.stderr)
        return 2
    from ..errors import SlipocError
    from ..transaction import OutputTransaction, Owner
    from . import library

    tx = None
    try:
        tx = OutputTransaction(
            args.out,
            Owner("codegen", args.lib_name),  # refuses ""
            force=getattr(args, "force", False),
        )
        tx.open()
        # Generated and built in the staging folder (an absolute path, so the example
        # runs whatever the working directory and however --out was spelled).
        if loop is not None:
            lib = _write_loop(loop, tx.staging, args.lib_name)
            if args.build:
                code = _run_loop(lib, loop, out)
                if code:
                    return code
        else:
            lib = library.write_library(args.names, tx.staging, lib_name=args.lib_name)
            if args.build:
                code = _check(lib, args.calls, out)
                if code:
                    return code
        files = tx.commit()
    except KeyboardInterrupt:
        print(f"slipoc codegen: interrupted; nothing was written to {args.out}", file=sys.stderr)
        return 130
    except (RuntimeError, subprocess.CalledProcessError) as e:
        detail = getattr(e, "stderr", "") or str(e)
        print(
            f"slipoc codegen: build failed (nothing written to {args.out}): {detail.strip()[:800]}",
            file=sys.stderr,
        )
        return 2
    except (OSError, ValueError, SlipocError) as e:
        print(f"slipoc codegen: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    finally:
        if tx is not None:
            tx.abort()  # no-op after the commit
    print(f"wrote {len(files)} files to {args.out}: {', '.join(files)}", file=out)
    if loop is not None:
        print(f"build: cd {args.out} && make {loop} && ./{loop}", file=out)
    else:
        print(f"build: cd {args.out} && make && ./example 1000000 inputs.txt", file=out)
    return 0


def _write_loop(name: str, folder: os.PathLike[str], lib_name: str) -> Library:
    """The closed-loop example ``name`` (:data:`LOOPS`) with its library, in ``folder``."""
    import importlib

    module, writer, _ = LOOPS[name]
    write = getattr(importlib.import_module(f"{__package__}.{module}"), writer)
    lib: Library = write(folder, lib_name=lib_name)
    return lib


def _run_loop(lib: Library, name: str, out: TextIO) -> int:
    """Build the program ``name`` with make and run it once: 0 when it exits 0 and no
    stride fails (no ``FALL`` line), else 2."""
    from . import library

    library.build(lib.out, name)
    p = subprocess.run([str(lib.out / name)], capture_output=True, text=True, check=True)
    lines = p.stdout.splitlines()
    if any(line.startswith("FALL") for line in lines):
        print(f"slipoc codegen: {name} reported a failed stride", file=sys.stderr)
        return 2
    print(f"{name}: {len(lines)} lines, last: {lines[-1] if lines else ''}", file=out)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Standalone entry point (``python -m slipoc.export.command codegen ...``)."""
    parser = argparse.ArgumentParser(prog="slipoc")
    sub = parser.add_subparsers(dest="command", required=True)
    add_subparser(sub)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
