"""Benchmark: generated C for the running maps, from C and from Python, against integration.

In one run, on random strides over Ankarali 2010's domain (``catalog.ankarali2010_cases``):

* **C**, per call: the example program of ``slipoc codegen`` (``-O3``), 10^6
  calls per Function in a loop with the preallocated ``*_rt`` wrapper; with
  ``valgrind`` installed also the instructions per call (callgrind, collection
  toggled on the Function's symbol);
* **Python**, per call: the plain call with numpy arguments and the buffer
  path (:class:`slipoc.codegen.FastCall`, arguments copied in, and
  ``call_inplace`` with inputs already in place), interpreted and compiled;
* **batch** throughput per stride: ``Function.map(n)`` serial and
  ``map(n, "thread", threads)``, interpreted and compiled;
* **per stride**, the exact alternatives: slipoc's exact simulator and scipy
  ``solve_ivp`` (DOP853 with events, rtol 1e-10, atol 1e-12: tests/oracles.py).

Targets (issue 4): damped stance map <= 1 us per call in C; apex return map
with its Jacobian <= 3 us; batched compiled evaluation >= 10,000x faster per
stride than ``solve_ivp``. Prints a table, writes ``benchmarks/results/codegen.json``.

Usage: ``python benchmarks/codegen.py [--calls N] [--batch N] [--strides N] [--threads T]``
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import casadi as ca
import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

from oracles import cartesian_stride  # noqa: E402

import slipoc  # noqa: E402
from slipoc.codegen import FastCall, compile_function, compiled_map, compiler  # noqa: E402
from slipoc.export import catalog, library  # noqa: E402

#: Timed in C and from Python; the first two carry the targets.
C_FUNCTIONS = (
    "slip_stance_damped",
    "slip_return_map_damped",
    "slip_apex_to_apex_damped",
    "slip_stance_geyer",
    "slip_stance_improved",
    "slip_return_map_improved",
    "slip_stance_rhs",
    "bslip_rhs",
)
PY_FUNCTIONS = ("slip_stance_damped", "slip_return_map_damped", "slip_apex_to_apex_damped")
STRIDE_MAP = "slip_apex_to_apex_damped"  # a whole stride, apex to apex: like-for-like
TARGETS = {
    "slip_stance_damped C [us]": 1.0,
    "slip_return_map_damped C [us]": 3.0,
    "batched compiled vs solve_ivp [x]": 1e4,
}


def per_call(fn, reps: int) -> float:
    """Best of three timings of ``reps`` calls, seconds per call (best: least disturbed)."""
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        best = min(best, (time.perf_counter() - t0) / reps)
    return best


def c_latency(workdir: pathlib.Path, calls: int) -> tuple[dict, dict]:
    """ns per call from the example (median of 3 runs), and callgrind instructions per call."""
    lib = library.write_library(C_FUNCTIONS, workdir / "lib")
    library.build(lib.out)
    runs = [library.run_example(lib.out, calls, "inputs.txt")[1] for _ in range(3)]
    ns = {n: statistics.median(r[n] for r in runs) for n in C_FUNCTIONS}
    instr = {}
    if shutil.which("valgrind"):
        for n in C_FUNCTIONS:
            out = workdir / f"cg_{n}.out"
            k = 1000
            subprocess.run(
                [
                    "valgrind",
                    "--tool=callgrind",
                    f"--toggle-collect={n}",
                    f"--callgrind-out-file={out}",
                    str(lib.out / "example"),
                    str(k),
                    "inputs.txt",
                ],
                cwd=lib.out,
                check=True,
                capture_output=True,
            )
            m = re.search(r"^summary:\s*(\d+)", out.read_text(), re.M)
            if m:
                instr[n] = int(m.group(1)) / k
    return ns, instr


def python_latency(name: str) -> dict:
    f = catalog.get(name)
    x = catalog.nominal(name)
    g = compile_function(f)
    out = {
        "plain interp.": per_call(lambda: f(*x), 2000),
        "plain compiled": per_call(lambda: g(*x), 2000),
    }
    for tag, h in (("interp.", f), ("compiled", g)):
        fc = FastCall(h)
        out[f"buffer {tag}"] = per_call(lambda fc=fc: fc(*x), 20000)
        fc(*x)
        out[f"in place {tag}"] = per_call(fc.call_inplace, 20000)
    return out


def batch_throughput(n: int, threads: int) -> dict:
    f = catalog.get(STRIDE_MAP)
    cols = catalog.sample(STRIDE_MAP, n, seed=3)
    args = [ca.DM(a) for a in cols]
    fns = {
        "map interpreted": f.map(n),
        "map compiled": compiled_map(f, n),
        f"map compiled, {threads} threads": compiled_map(f, n, "thread", threads),
    }
    out = {}
    for tag, h in fns.items():
        h.call(args)  # warm: first call allocates casadi's work memory
        reps = 3 if "interpreted" in tag else 20
        out[tag] = per_call(lambda h=h: h.call(args), reps) / n
        if "compiled" in tag:
            # Preallocated batch buffers: no DM conversion of the 20,000 columns.
            fc = FastCall(h)
            fc(*[c.ravel(order="F") for c in cols])
            out[tag + ", buffer"] = per_call(fc.call_inplace, reps) / n
    return out


def exact_per_stride(n: int) -> dict:
    c = catalog.ankarali2010_cases(np.random.default_rng(4), n)
    legs = [
        (
            c["p"][0, i],
            c["p"][1, i],
            c["p"][2, i],
            c["p"][3, i],
            c["p"][4, i],
            c["apex_height"][i],
            c["apex_speed"][i],
            c["touchdown_angle"][i],
        )
        for i in range(n)
    ]
    ok = [slipoc.SLIP(*a[:5]).stride(*a[5:]).ok for a in legs]
    legs = [
        a for a, good in zip(legs, ok, strict=True) if good
    ]  # the oracle assumes a complete stride
    t0 = time.perf_counter()
    for a in legs:
        slipoc.SLIP(*a[:5]).stride(*a[5:])
    t_exact = (time.perf_counter() - t0) / len(legs)
    t0 = time.perf_counter()
    for a in legs:
        cartesian_stride(*a, rtol=1e-10, atol=1e-12)
    t_ivp = (time.perf_counter() - t0) / len(legs)
    return {"slipoc exact": t_exact, "solve_ivp DOP853 + events": t_ivp, "strides": len(legs)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=1_000_000, help="C calls per Function")
    ap.add_argument("--batch", type=int, default=20_000, help="strides per batched call")
    ap.add_argument("--strides", type=int, default=100, help="strides for the exact methods")
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", default=str(HERE / "results" / "codegen.json"))
    args = ap.parse_args(argv)
    if compiler() is None:
        sys.exit("benchmarks/codegen.py needs a C compiler (set CC)")
    with tempfile.TemporaryDirectory(prefix="slipoc_bench_") as tmp:
        c_ns, c_instr = c_latency(pathlib.Path(tmp), args.calls)
    py = {n: python_latency(n) for n in PY_FUNCTIONS}
    batch = batch_throughput(args.batch, args.threads)
    exact = exact_per_stride(args.strides)

    print(f"\nper call in C (example program, {args.calls} calls, median of 3 runs)")
    print(f"{'function':<28}{'ns/call':>10}{'instr/call':>12}")
    for n in C_FUNCTIONS:
        ins = f"{c_instr[n]:>12.0f}" if n in c_instr else f"{'-':>12}"
        print(f"{n:<28}{c_ns[n]:>10.1f}{ins}")
    tags = list(next(iter(py.values())))
    print("\nper call from Python [us]")
    print(f"{'function':<26}" + "".join(f"{t:>18}" for t in tags))
    for n, d in py.items():
        print(f"{n:<26}" + "".join(f"{1e6 * d[t]:>18.3f}" for t in tags))
    ivp = exact["solve_ivp DOP853 + events"]
    rows = {
        **{k: v for k, v in exact.items() if k != "strides"},
        **batch,
        f"{STRIDE_MAP} buffer compiled": py[STRIDE_MAP]["buffer compiled"],
        f"{STRIDE_MAP} in C": 1e-9 * c_ns[STRIDE_MAP],
    }
    print(f"\nper stride ({exact['strides']} exact strides, batches of {args.batch})")
    print(f"{'method':<48}{'us/stride':>12}{'vs solve_ivp':>14}")
    for k, v in rows.items():
        print(f"{k:<48}{1e6 * v:>12.3f}{ivp / v:>13.0f}x")
    best_batch = min(v for k, v in batch.items() if "compiled" in k)
    measured = {
        "slip_stance_damped C [us]": c_ns["slip_stance_damped"] / 1000,
        "slip_return_map_damped C [us]": c_ns["slip_return_map_damped"] / 1000,
        "batched compiled vs solve_ivp [x]": ivp / best_batch,
    }
    print("\ntargets")
    met = {}
    for k, target in TARGETS.items():
        v = measured[k]
        met[k] = bool(v >= target) if k.endswith("[x]") else bool(v <= target)
        cmp = ">=" if k.endswith("[x]") else "<="
        print(f"  {k:<38}{v:>12.3f}  (target {cmp} {target:g}: {'met' if met[k] else 'MISSED'})")
    result = {
        "machine": {
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "casadi": ca.__version__,
            "compiler": compiler(),
            # Other work on the machine slows the thread rows most: keep it on record.
            "load_average_1min": os.getloadavg()[0],
        },
        "settings": vars(args),
        "c_ns_per_call": c_ns,
        "c_instructions_per_call": c_instr,
        "python_s_per_call": py,
        "batch_s_per_stride": batch,
        "exact_s_per_stride": exact,
        "per_stride_vs_solve_ivp": {k: ivp / v for k, v in rows.items()},
        "targets": {
            k: {"target": TARGETS[k], "measured": measured[k], "met": met[k]} for k in TARGETS
        },
    }
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1))
    print(f"\nwrote {out}")
    return result


if __name__ == "__main__":
    main()
