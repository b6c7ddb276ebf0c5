"""Benchmark: the actuated hopper's closed loop in C against its Python paths, same run.

    python benchmarks/actuated_loop.py            # table on stdout, JSON in benchmarks/results/
    python benchmarks/actuated_loop.py --quick    # 5 strides, one repeat

Chen 2020's actuated SLIP under the flat-QP controller for 20 strides
(slipoc.export.actuated_loop_example: the stance QP (14) and the flight optimisation
(18)-(19) re-planned at 20 Hz, inputs held at 1 kHz), three ways, in one process:

* the C run (slipoc.sim.cstride_actuated, the library actuated_flat_loop.c links: the
  ZOH run and every decision in C), called from Python once per apex;
* the Python simulator (slipoc.sim.actuated.simulate) sampling the same generated
  Functions, compiled (the loop's reference: equal apexes);
* FlatController.run in the matching configuration (controller(): clarabel for every QP,
  scipy's Brent for the flight), today's Python controller.

Times are the best of the repeats (the machine is shared); the ratios are what counts.
Agreement: the largest apex difference (t, x, y, dx) against the Python simulator on the
same Functions, and against FlatController on the first four apexes and on all.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import time

import numpy as np

from slipoc.export import actuated_loop_example as E
from slipoc.sim import cstride_actuated as CA

HERE = pathlib.Path(__file__).parent


def _best(f, repeats: int):
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="5 strides, one repeat")
    args = ap.parse_args()
    n, repeats = (5, 1) if args.quick else (E.N_STRIDES, 3)
    s = E.setup(n)  # the controller, its laws as Functions, the settings: not timed

    def loop(backend: str) -> CA.ApexRun:
        return CA.run(s.laws, s.settings, s.xf0, n, backend=backend)

    loop("c"), loop("python")  # build and load the libraries first: not timed
    t_c, c_run = _best(lambda: loop("c"), repeats)
    t_py, py_run = _best(lambda: loop("python"), max(1, repeats - 1))
    c_rows, py_rows = c_run.apex[1:], py_run.apex[1:]
    ctl = E.controller()
    t_fc, ref = _best(lambda: ctl.run(E.start_state(ctl), n_strides=n), max(1, repeats - 1))
    a = np.array([[e["t"], e["x"], e["y"], e["dx"]] for e in ref.apex[1:]])
    m = min(len(a), len(c_rows))
    d_ref = np.abs(c_rows[:m, 0:4] - a[:m])
    d_py = float(np.max(np.abs(c_rows - py_rows)))
    rows = [
        ("C run (all decisions in C)", t_c),
        ("Python simulator, same Functions", t_py),
        ("FlatController (clarabel)", t_fc),
    ]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"{n} strides, {c_run.stats['samples']:.0f} samples, "
          f"{c_run.stats['stance_plans']:.0f} stance QPs, {c_run.stats['flight_plans']:.0f} "
          f"flight optimisations; load {load:.2f}, {os.cpu_count()} cores")  # fmt: skip
    print(f"{'path':36s} {'s / run':>9s} {'ms / stride':>12s} {'C faster':>9s}")
    for name, t in rows:
        print(f"{name:36s} {t:9.3f} {1e3 * t / n:12.2f} {t / t_c:8.1f}x")
    print(f"apex difference: C vs the Python simulator {d_py:.1e}; C vs FlatController "
          f"{d_ref[:4].max():.1e} on the first four apexes, {d_ref.max():.1e} on all")  # fmt: skip
    out = {
        "machine": platform.platform(),
        "cores": os.cpu_count(),
        "load": load,
        "strides": n,
        "repeats": repeats,
        "stats": c_run.stats,
        "seconds": {name: t for name, t in rows},
        "ratios_to_c": {name: t / t_c for name, t in rows},
        "apex_difference": {
            "python_same_functions": d_py,
            "flat_controller_first_four": float(d_ref[:4].max()),
            "flat_controller_all": float(d_ref.max()),
        },
    }
    res = HERE / "results"
    res.mkdir(exist_ok=True)
    name = "actuated_loop_quick.json" if args.quick else "actuated_loop.json"
    (res / name).write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
