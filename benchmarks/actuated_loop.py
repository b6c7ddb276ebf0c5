"""Benchmark: the actuated hopper's closed loop in C against its Python paths, same run.

    python benchmarks/actuated_loop.py            # table on stdout, JSON in benchmarks/results/
    python benchmarks/actuated_loop.py --quick    # 5 strides, one repeat
    python benchmarks/actuated_loop.py --batch    # 50 starts x 5 strides (--quick: 8 x 2)

Chen 2020's actuated SLIP under the flat-QP controller for 20 strides
(slipoc.export.actuated_loop_example: the stance QP (14) and the flight optimisation
(18)-(19) re-planned at 20 Hz, inputs held at 1 kHz), three ways, in one process:

* the C run (slipoc.sim.cstride_actuated, the library actuated_flat_loop.c links: the
  ZOH run and every decision in C), called from Python once per apex;
* the Python simulator (slipoc.sim.actuated.simulate) sampling the same generated
  Functions, compiled (the loop's reference: equal apexes);
* FlatController.run in the matching configuration (controller(): clarabel for every QP,
  scipy's Brent for the flight), today's Python controller.

``--batch``: 50 starts around Chen 2020's apex (heights 0.95-1.1 m, speeds 4-5 m/s, the
leg at the passive gait's touchdown angle) x 5 strides, three ways in one process: one call
of the C batch (slipoc.sim.cstride_actuated_batch.run_batch, slipoc_actuated_batch), the
one-start C run per case (cstride_actuated.run, one C call per apex) and FlatController.run
per case (clarabel); the batch must equal the per-case runs bit for bit.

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


def _write(name: str, out: dict) -> None:
    res = HERE / "results"
    res.mkdir(exist_ok=True)
    (res / name).write_text(json.dumps(out, indent=2) + "\n")


def _table(rows: list[tuple[str, float]], unit: str, strides: int, ratio: str) -> None:
    """The rows' times, per stride, and as ratios to the first row's."""
    print(f"{'path':36s} {unit:>9s} {'ms / stride':>12s} {ratio:>13s}")
    for name, t in rows:
        print(f"{name:36s} {t:9.3f} {1e3 * t / strides:12.2f} {t / rows[0][1]:12.2f}x")


def _load() -> float:
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")


def batch(quick: bool) -> None:
    """The ``--batch`` rows: the C batch against per-case C runs and FlatController."""
    from slipoc.actuated_slip import FlightState
    from slipoc.sim import cstride_actuated_batch as CB

    (nh, nv), n, repeats = ((4, 2), 2, 1) if quick else ((10, 5), 5, 3)
    s = E.setup(n)
    ctl = s.ctl
    theta = float(ctl.neutral_angle)
    grid = [(h, v) for h in np.linspace(0.95, 1.1, nh) for v in np.linspace(4.0, 5.0, nv)]
    starts = np.array([FlightState.apex(h, v, theta=theta).seed() for h, v in grid])
    load0 = _load()

    def one_call() -> CB.ActuatedBatch:
        return CB.run_batch(s.laws, s.settings, starts, n)

    def per_case() -> list[CA.ApexRun]:
        return [CA.run(s.laws, s.settings, x, n) for x in starts]

    one_call()  # build and load the library first: not timed
    t_b, out = _best(one_call, repeats)
    t_r, runs = _best(per_case, repeats)
    t_fc, refs = _best(
        lambda: [ctl.run(FlightState.apex(h, v, theta=theta), n_strides=n) for h, v in grid], 1
    )
    d_run = 0.0  # the batch against the per-case runs (bit for bit: 0)
    d_fc = np.zeros(len(grid))  # against FlatController (t, x, y, dx), the apexes both reach
    for i, r in enumerate(runs):
        k = int(out.n_apex[i])
        assert CA.STATUS_CODES[out.status[i]] == r.status and k == len(r.apex) - 1
        d_run = max(d_run, float(np.max(np.abs(out.apex[i, :k] - r.apex[1:]), initial=0.0)))
        a = np.array([[e["t"], e["x"], e["y"], e["dx"]] for e in refs[i].apex[1:]])
        m = min(len(a), k)
        if m:
            d_fc[i] = float(np.max(np.abs(out.apex[i, :m, 0:4] - a[:m])))
    close = int(np.count_nonzero(d_fc <= 1e-6))
    # A generated stance QP that fails keeps the previous plan (fallback=False) where
    # clarabel may solve: the cases with one are where the two part, if anywhere.
    failed = out.stat("stance_plans_failed") > 0
    parted_failed = int(np.count_nonzero(failed & (d_fc > 1e-6)))
    strides = int(out.n_apex.sum())
    seconds = {
        "C batch (one call)": t_b,
        "C run per case (one call per apex)": t_r,
        "FlatController per case (clarabel)": t_fc,
    }
    rows, load = list(seconds.items()), _load()
    print(f"{len(starts)} starts x {n} strides: {strides} apexes reached, "
          f"{np.count_nonzero(out.status == 0)} runs ok, {out.stat('samples').sum():.0f} "
          f"samples; load {load0:.2f} -> {load:.2f}, {os.cpu_count()} cores")  # fmt: skip
    _table(rows, "s / batch", max(strides, 1), "batch faster")
    print(f"apex difference: batch vs per-case runs {d_run:.1e}; vs FlatController: "
          f"{close} of {len(grid)} cases within 1e-6 (median {np.median(d_fc):.1e}, largest "
          f"{d_fc.max():.1e}); C stance QPs failed in {np.count_nonzero(failed)} cases, "
          f"{parted_failed} of the {len(grid) - close} that part")  # fmt: skip
    _write(
        "actuated_loop_batch_quick.json" if quick else "actuated_loop_batch.json",
        {
            "machine": platform.platform(),
            "cores": os.cpu_count(),
            "load": [load0, load],
            "starts": len(starts),
            "strides": n,
            "apexes_reached": strides,
            "runs_ok": int(np.count_nonzero(out.status == 0)),
            "status": {c: int(np.count_nonzero(out.status_names() == c)) for c in CA.STATUS_CODES},
            "repeats": repeats,
            "seconds": seconds,
            "ratios_to_batch": {name: t / t_b for name, t in rows},
            "apex_difference": {
                "per_case_runs": d_run,
                "flat_controller_largest": float(d_fc.max()),
                "flat_controller_median": float(np.median(d_fc)),
                "flat_controller_cases_within_1e-6": close,
                "cases_with_a_failed_c_stance_qp": int(np.count_nonzero(failed)),
                "of_those_parting_from_flat_controller": parted_failed,
                "flat_controller_by_case": {
                    f"{h:.4f} m, {v:.2f} m/s": d
                    for (h, v), d in zip(grid, d_fc.tolist(), strict=True)
                },
            },
        },
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="5 strides, one repeat")
    ap.add_argument("--batch", action="store_true", help="50 starts x 5 strides in one call")
    args = ap.parse_args()
    if args.batch:
        batch(args.quick)
        return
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
    load = _load()
    print(f"{n} strides, {c_run.stats['samples']:.0f} samples, "
          f"{c_run.stats['stance_plans']:.0f} stance QPs, {c_run.stats['flight_plans']:.0f} "
          f"flight optimisations; load {load:.2f}, {os.cpu_count()} cores")  # fmt: skip
    _table(rows, "s / run", n, "C faster")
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
    _write("actuated_loop_quick.json" if args.quick else "actuated_loop.json", out)


if __name__ == "__main__":
    main()
