"""Benchmark: the exact simulator on Ankarali 2010's 94,248-stride grid.

Prints a table and writes ``benchmarks/results/exact_grid.json``:

* counts by status over the full grid, and its wall time on all cores
  (target <= 30 s on the 2-core reference machine), through the batch C stride
  (``sweep(..., backend="c")``, :mod:`slipoc.sim.cstride`) and, in the same run,
  through today's per-case stride (``backend="python"``, the stride chained in Python
  over the C phase driver, ``running.STRIDE_BACKEND = "python"``): ratio and whether
  the status counts and every row are identical;
* on a sample of the grid, in the same run: scipy ``solve_ivp`` (DOP853 with
  events, rtol = 1e-10, atol = 1e-12, stance in Cartesian coordinates, flight
  in closed form like ours) against slipoc at its default setting (rtol =
  1e-10, atol = 1e-12): per-stride time (one process each) and agreement with
  the shared reference strides and with a tight solve_ivp (rtol = 1e-13); the
  batch C stride (one call for the whole sample) against the per-case Python stride
  and against solve_ivp at equal accuracy (its rtol tightened until its error
  against the tight solve_ivp is at most slipoc's). Sample times are the best of 3
  runs each (the machine is shared);
* the walking step (Shahbazi 2017, VLO to VLO, :mod:`slipoc.sim.cstride_walking`) on a
  sample of completed steps of seed001's domain (VLO height 0.85-1 m, speed 0.5-2 m/s,
  k 10-40 kN/m, xi0 0-0.4, half with a stiffness update (63)), in the same run: the batch
  C step (one call), ``BSLIP.step`` per case (the whole step in C), the step chained in
  Python over the C phase driver and all in Python, and ``solve_ivp`` (DOP853, events,
  :func:`oracles.cartesian_step`) at rtol 1e-10 and at equal accuracy (next-VLO error
  against a tight solve_ivp); and ``step_row`` over all the drawn cases (one process),
  batch C against per case in Python, rows identical.

Usage: ``python benchmarks/exact_grid.py [--reduced] [--sample N] [--walk-sample N]
[--workers W]``
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import pathlib
import platform
import sys
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))  # the independent Cartesian integration

from oracles import cartesian_step, cartesian_stride  # noqa: E402

import slipoc  # noqa: E402
from slipoc.grids import ankarali2010_grid  # noqa: E402
from slipoc.rows import step_row, stride_row  # noqa: E402
from slipoc.sim import running as sim_running  # noqa: E402
from slipoc.sim import walking as sim_walking  # noqa: E402
from slipoc.sim.cstride import stride_batch  # noqa: E402
from slipoc.sim.cstride_walking import step_batch  # noqa: E402
from slipoc.sim.sweep import sweep  # noqa: E402

APEX = ("t", "x", "y", "dx")


def _err(ours, ref_apex, ref_lo):
    e = max(abs(getattr(ours.apex, a) - ref_apex[a]) for a in APEX)
    return max(
        e, max(abs(getattr(ours.liftoff, a) - ref_lo[a]) for a in ("t", "x", "y", "dx", "dy"))
    )


def timed(fn, n, repeat=3):
    """``(result, seconds per stride)``: the best of ``repeat`` runs of ``fn()`` over ``n``
    strides (the machine is shared: the best run is the one least disturbed)."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best / n


def three_backends(module, flag, per_case, n):
    """``per_case()`` timed (:func:`timed`) three ways in one run: the whole stride or step in
    C (the default), chained in Python over the C phase driver (``module.<flag> =
    "python"``), and with the phase loop in Python too. Returns the three results and times."""
    ours, t_ours = timed(per_case, n)
    setattr(module, flag, "python")
    chained, t_chain = timed(per_case, n)
    stepper = module._kit()["stepper"]
    backend, stepper.backend = stepper.backend, "python"
    in_python, t_python = timed(per_case, n)
    stepper.backend = backend
    setattr(module, flag, "c")
    return (ours, chained, in_python), (t_ours, t_chain, t_python)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reduced", action="store_true", help="the CI grid (~0.7%%)")
    ap.add_argument("--sample", type=int, default=300, help="strides timed against solve_ivp")
    ap.add_argument("--walk-sample", type=int, default=300, help="walking steps timed")
    ap.add_argument(
        "--walking-only",
        action="store_true",
        help="run the walking row only, into the existing JSON (the running rows kept)",
    )
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", default=str(HERE / "results" / "exact_grid.json"))
    args = ap.parse_args(argv)
    if args.walking_only:
        out = pathlib.Path(args.out)
        result = json.loads(out.read_text()) if out.exists() else {}
        result["walking"] = walking_sample(args.walk_sample)
        print_walking(result["walking"])
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(result, indent=1))
        return result

    t0 = time.perf_counter()
    cases = ankarali2010_grid(reduced=args.reduced, workers=args.workers)
    t_neutral = time.perf_counter() - t0
    t0 = time.perf_counter()
    rows = sweep(stride_row, cases, workers=args.workers, chunk_size=1000, unit="strides")
    t_grid = time.perf_counter() - t0
    n = len(rows["status"])
    counts = collections.Counter(str(s) for s in rows["status"])
    # Today's Python loop: stride_row per case, its stride chained in Python over the C
    # phase driver (the forked workers inherit the switch).
    sim_running.STRIDE_BACKEND = "python"
    t0 = time.perf_counter()
    rows_py = sweep(
        stride_row, cases, workers=args.workers, chunk_size=1000, unit="strides", backend="python"
    )
    t_grid_py = time.perf_counter() - t0
    sim_running.STRIDE_BACKEND = "c"
    counts_py = collections.Counter(str(s) for s in rows_py["status"])
    rows_identical = all(
        np.array_equal(rows[k], rows_py[k], equal_nan=rows[k].dtype.kind == "f") for k in rows
    )

    # Sample: the same strides through both integrators, one process each.
    rng = np.random.default_rng(12345)
    ok_idx = np.flatnonzero(rows["status"] == "ok")
    pick = rng.choice(ok_idx, size=min(args.sample, ok_idx.size), replace=False)
    legs = [
        (
            cases["m"][i],
            cases["k"][i],
            cases["l0"][i],
            cases["b"][i],
            cases["g"][i],
            cases["apex_height"][i],
            cases["apex_speed"][i],
            cases["touchdown_angle"][i],
        )
        for i in pick
    ]
    n_legs = len(legs)

    def per_case():
        return [slipoc.SLIP(*c[:5]).stride(*c[5:]) for c in legs]

    # SLIP.stride per case: the whole stride in C (slipoc.sim.cstride), one call a stride;
    # the same strides chained in Python over the C phase driver (the previous default),
    # and with the phase loop in Python too (same run).
    backend = sim_running._kit()["stepper"].backend  # the phase loop's default, recorded
    runs, times = three_backends(sim_running, "STRIDE_BACKEND", per_case, n_legs)
    (ours, chained, in_python), (t_ours, t_chain, t_python_loop) = runs, times
    same = all(
        a.status == b.status == c.status and a.apex.dx == b.apex.dx == c.apex.dx
        for a, b, c in zip(ours, in_python, chained, strict=True)
    )
    theirs, t_scipy = timed(
        lambda: [cartesian_stride(*c, rtol=1e-10, atol=1e-12) for c in legs], n_legs
    )
    tight = [cartesian_stride(*c, rtol=1e-13, atol=1e-15) for c in legs]
    err_ours = max(_err(o, r["apex"], r["liftoff"]) for o, r in zip(ours, tight, strict=True))

    def apex_err(strides):
        return max(
            max(abs(t["apex"][a] - r["apex"][a]) for a in APEX)
            for t, r in zip(strides, tight, strict=True)
        )

    err_scipy = apex_err(theirs)
    # The batch C stride on the same sample, one call (the library is already loaded).
    batch = np.array(
        [[c[5], c[6], *c[:5], 0.05 * c[2], c[7], c[1], c[2], 0.0] for c in legs], dtype=float
    )
    out, t_batch = timed(lambda: stride_batch(batch), n_legs)
    apex_c = out.record("apex")
    batch_same = bool(np.all(out.status == 0)) and all(
        apex_c[j, 3] == o.apex.dx and apex_c[j, 2] == o.apex.y for j, o in enumerate(ours)
    )
    # solve_ivp at equal accuracy: the first rtol whose apex error is at most slipoc's.
    for rtol_eq in (1e-10, 3e-11, 1e-11, 3e-12, 1e-12, 3e-13):
        eq, t_scipy_eq = timed(
            lambda r=rtol_eq: [cartesian_stride(*c, rtol=r, atol=r * 1e-2) for c in legs], n_legs
        )
        err_eq = apex_err(eq)
        if err_eq <= err_ours:
            break

    ref = json.loads((HERE.parent / "tests" / "data" / "strides.json").read_text())["cases"]
    ref_err_ours = ref_err_scipy = 0.0
    for case in ref:
        i, e = case["inputs"], case["exact"]
        ra = {a: e["apex"][b] for a, b in zip(APEX, ("t", "x", "y", "xdot"), strict=True)}
        rl = {
            a: e["liftoff"][b]
            for a, b in zip(
                ("t", "x", "y", "dx", "dy"), ("t", "x", "y", "xdot", "ydot"), strict=True
            )
        }
        s = slipoc.SLIP(i["m"], i["k"], i["l0"], i["b"], i["g"]).stride(
            i["y_a"], i["xdot_a"], i["theta_td"]
        )
        ref_err_ours = max(ref_err_ours, _err(s, ra, rl))
        c = cartesian_stride(
            i["m"],
            i["k"],
            i["l0"],
            i["b"],
            i["g"],
            i["y_a"],
            i["xdot_a"],
            i["theta_td"],
            rtol=1e-10,
            atol=1e-12,
        )
        ref_err_scipy = max(ref_err_scipy, max(abs(c["apex"][a] - ra[a]) for a in APEX))

    result = {
        "grid": {
            "strides": n,
            "reduced": args.reduced,
            "wall_time_s": t_grid,
            "neutral_angles_s": t_neutral,
            "strides_per_s": n / t_grid,
            "workers": args.workers or __import__("os").cpu_count(),
            "counts": dict(counts),
            "mean_steps": float(np.mean(rows["steps"])),
            "python_stride_wall_time_s": t_grid_py,
            "c_batch_speedup": t_grid_py / t_grid,
            "counts_identical": counts == counts_py,
            "rows_identical": rows_identical,
        },
        "sample": {
            "n": len(legs),
            "slipoc_ms_per_stride": 1e3 * t_ours,
            "slipoc_backend": backend,
            "slipoc_python_chain_c_driver_ms_per_stride": 1e3 * t_chain,
            "slipoc_python_loop_ms_per_stride": 1e3 * t_python_loop,
            "c_stride_speedup_vs_python_chain": t_chain / t_ours,
            "c_stride_speedup_vs_python_loop": t_python_loop / t_ours,
            "c_identical_to_python": same,
            "solve_ivp_ms_per_stride": 1e3 * t_scipy,
            "ratio": t_scipy / t_ours,
            "max_error_vs_tight_slipoc": err_ours,
            "max_error_vs_tight_solve_ivp": err_scipy,
            "max_error_vs_reference_slipoc": ref_err_ours,
            "max_error_vs_reference_solve_ivp": ref_err_scipy,
            "c_batch_ms_per_stride": 1e3 * t_batch,
            "c_batch_identical": batch_same,
            "c_batch_speedup_vs_per_case_c_stride": t_ours / t_batch,
            "c_batch_speedup_vs_python_chain": t_chain / t_batch,
            "solve_ivp_equal_accuracy_rtol": rtol_eq,
            "solve_ivp_equal_accuracy_ms_per_stride": 1e3 * t_scipy_eq,
            "solve_ivp_equal_accuracy_max_error": err_eq,
            "c_batch_ratio_vs_solve_ivp_equal_accuracy": t_scipy_eq / t_batch,
        },
        "walking": walking_sample(args.walk_sample),
        "machine": {
            "python": platform.python_version(),
            "cpu_count": __import__("os").cpu_count(),
            "slipoc": slipoc.__version__,
        },
    }
    print(
        f"\nseed000 grid: {n} strides in {t_grid:.1f} s ({n / t_grid:,.0f} strides/s, "
        f"neutral angles {t_neutral:.1f} s)"
    )
    print(
        f"  per-case Python stride (backend='python'): {t_grid_py:.1f} s; batch C "
        f"{t_grid_py / t_grid:.1f}x faster; counts identical: {counts == counts_py}, rows "
        f"identical: {rows_identical}"
    )
    print(f"{'status':<16}{'count':>8}")
    for k, v in sorted(counts.items(), key=lambda kv: -kv[1]):
        print(f"{k:<16}{v:>8}")
    print(f"\nsample of {len(legs)} strides, one process:")
    print(f"{'integrator':<34}{'ms/stride':>10}{'max err vs tight':>18}{'max err vs ref':>16}")
    print(
        f"{'slipoc exact (rtol 1e-10)':<34}{1e3 * t_ours:>10.3f}{err_ours:>18.2e}"
        f"{ref_err_ours:>16.2e}"
    )
    print(
        f"{'solve_ivp DOP853 (rtol 1e-10)':<34}{1e3 * t_scipy:>10.3f}{err_scipy:>18.2e}"
        f"{ref_err_scipy:>16.2e}"
    )
    print(f"ratio solve_ivp / slipoc: {t_scipy / t_ours:.1f}x")
    print(
        f"SLIP.stride per case, whole stride in C: {1e3 * t_ours:.3f} ms/stride; chained in "
        f"Python over the C phase driver {1e3 * t_chain:.3f} ms ({t_chain / t_ours:.1f}x), "
        f"all in Python {1e3 * t_python_loop:.3f} ms ({t_python_loop / t_ours:.1f}x); "
        f"identical results: {same}"
    )
    print(
        f"batch C stride (one call): {1e3 * t_batch:.4f} ms/stride, "
        f"{t_chain / t_batch:.1f}x the Python chain, {t_ours / t_batch:.1f}x SLIP.stride per "
        f"case, identical: {batch_same}; solve_ivp at "
        f"equal accuracy (rtol {rtol_eq:g}, err {err_eq:.2e} <= {err_ours:.2e}): "
        f"{1e3 * t_scipy_eq:.3f} ms/stride, ratio {t_scipy_eq / t_batch:.0f}x"
    )
    print_walking(result["walking"])
    pathlib.Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    pathlib.Path(args.out).write_text(json.dumps(result, indent=1))
    return result


def print_walking(wk):
    """The walking row's table."""
    print(f"\nwalking steps (seed001's domain), sample of {wk['n']} completed steps:")
    print(f"{'path':<44}{'ms/step':>10}{'ratio':>9}")
    for label, key in (
        ("batch C step (one call)", "c_batch_ms_per_step"),
        ("BSLIP.step per case (step in C)", "c_step_ms_per_step"),
        ("Python chain over the C phase driver", "python_chain_ms_per_step"),
        ("all in Python", "python_loop_ms_per_step"),
        ("solve_ivp DOP853 (rtol 1e-10)", "solve_ivp_ms_per_step"),
        (f"solve_ivp at equal accuracy (rtol {wk['solve_ivp_equal_accuracy_rtol']:g})",
         "solve_ivp_equal_accuracy_ms_per_step"),
    ):  # fmt: skip
        print(f"{label:<44}{wk[key]:>10.4f}{wk[key] / wk['c_batch_ms_per_step']:>8.1f}x")
    print(
        f"next-VLO error vs tight solve_ivp: slipoc {wk['max_error_vs_tight_slipoc']:.2e}, "
        f"solve_ivp at equal accuracy {wk['solve_ivp_equal_accuracy_max_error']:.2e}; "
        f"identical results (batch, per case, Python chain, all Python): {wk['c_identical']}"
    )
    print(
        f"step_row over {wk['sweep_cases']} drawn cases, one process: batch C "
        f"{wk['sweep_c_s']:.2f} s, per case in Python {wk['sweep_python_s']:.2f} s "
        f"({wk['sweep_speedup']:.1f}x), rows identical: {wk['sweep_rows_identical']}; "
        f"load average {wk['load_average']:.1f}"
    )


VLO = ("t", "x", "y", "dx")


def walking_cases(n, seed=20240601):
    """``n`` walking cases of seed001's domain (benchmarks/accuracy_walking.py's draws, with
    touchdown angles drawn around the lossless neutral range instead of solved for),
    in :data:`slipoc.sim.cstride_walking.CASE_COLUMNS` order."""
    rng = np.random.default_rng(seed)
    m, l0 = np.full(n, 80.0), np.ones(n)
    k = rng.uniform(10e3, 40e3, n)
    b = 2 * rng.uniform(0.0, 0.4, n) * np.sqrt(m * k)
    ku = np.where(rng.random(n) < 0.5, np.nan, k * rng.uniform(0.9, 1.1, n))
    y, v, th = rng.uniform(0.85, 1.0, n), rng.uniform(0.5, 2.0, n), rng.uniform(0.1, 0.5, n)
    flat = np.zeros(n)  # level ground at 0
    return np.column_stack(
        [y, v, np.zeros(n), m, k, l0, b, np.full(n, 9.81), 0.05 * l0, th, ku, flat, flat]
    )


def walking_sample(n_sample):
    """The walking step's row of the table (see the module docstring)."""
    cases = walking_cases(max(10 * n_sample, 1000))
    cols = ("vlo_height", "vlo_speed", "vlo_vertical_speed", "m", "k", "l0", "b", "g")
    sweep_cases = {c: cases[:, j] for j, c in enumerate(cols)}
    sweep_cases["touchdown_angle"] = cases[:, 9]
    t0 = time.perf_counter()
    rows = sweep(step_row, sweep_cases, workers=1, progress=False, chunk_size=len(cases))
    t_sweep_c = time.perf_counter() - t0
    sim_walking.STEP_BACKEND = "python"
    t0 = time.perf_counter()
    rows_py = sweep(step_row, sweep_cases, workers=1, progress=False, backend="python")
    t_sweep_py = time.perf_counter() - t0
    sim_walking.STEP_BACKEND = "c"
    rows_same = all(
        np.array_equal(rows[k], rows_py[k], equal_nan=rows[k].dtype.kind == "f") for k in rows
    )
    # The sample: completed steps whose virtual bottom comes before the liftoff (the
    # oracle's phase order).
    out = step_batch(cases)
    vb, lo = out.value("virtual_bottom", "t"), out.value("liftoff", "t")
    ok = np.flatnonzero((out.status == 0) & (vb < lo))
    pick = cases[np.random.default_rng(1).choice(ok, min(n_sample, ok.size), replace=False)]
    n = len(pick)
    legs = [(r[3:8], r[0], r[1], r[9], None if np.isnan(r[10]) else r[10]) for r in pick.tolist()]

    def per_case():
        return [slipoc.BSLIP(*p).step(y, v, th, stiffness_update=ku) for p, y, v, th, ku in legs]

    batch, t_batch = timed(lambda: step_batch(pick), n)
    runs, times = three_backends(sim_walking, "STEP_BACKEND", per_case, n)
    (ours, chained, in_python), (t_step, t_chain, t_loop) = runs, times
    nx = batch.record("vlo_next")
    same = all(
        a.vlo_next.dx == b.vlo_next.dx == c.vlo_next.dx == nx[j, 3]
        and a.vlo_next.t == b.vlo_next.t == nx[j, 0]
        for j, (a, b, c) in enumerate(zip(ours, chained, in_python, strict=True))
    )

    def oracle(rtol, atol):
        return [cartesian_step(*p, y, v, th, k_after=ku, rtol=rtol, atol=atol)
                for p, y, v, th, ku in legs]  # fmt: skip

    tight = oracle(1e-13, 1e-15)

    def vlo_err(steps):
        return max(
            max(abs(s["vlo_next"][a] - r["vlo_next"][a]) for a in VLO)
            for s, r in zip(steps, tight, strict=True)
        )

    err_ours = max(
        max(abs(getattr(s.vlo_next, a) - r["vlo_next"][a]) for a in VLO)
        for s, r in zip(ours, tight, strict=True)
    )
    theirs, t_scipy = timed(lambda: oracle(1e-10, 1e-12), n)
    for rtol_eq in (1e-10, 3e-11, 1e-11, 3e-12, 1e-12, 3e-13):
        eq, t_scipy_eq = timed(lambda r=rtol_eq: oracle(r, r * 1e-2), n)
        err_eq = vlo_err(eq)
        if err_eq <= err_ours:
            break
    return {
        "load_average": os.getloadavg()[0],
        "n": n,
        "updated": sum(ku is not None for *_, ku in legs),
        "c_batch_ms_per_step": 1e3 * t_batch,
        "c_step_ms_per_step": 1e3 * t_step,
        "python_chain_ms_per_step": 1e3 * t_chain,
        "python_loop_ms_per_step": 1e3 * t_loop,
        "c_identical": same,
        "c_batch_speedup_vs_python_chain": t_chain / t_batch,
        "c_batch_speedup_vs_python_loop": t_loop / t_batch,
        "c_step_speedup_vs_python_chain": t_chain / t_step,
        "solve_ivp_ms_per_step": 1e3 * t_scipy,
        "max_error_vs_tight_slipoc": err_ours,
        "max_error_vs_tight_solve_ivp": vlo_err(theirs),
        "solve_ivp_equal_accuracy_rtol": rtol_eq,
        "solve_ivp_equal_accuracy_ms_per_step": 1e3 * t_scipy_eq,
        "solve_ivp_equal_accuracy_max_error": err_eq,
        "c_batch_ratio_vs_solve_ivp_equal_accuracy": t_scipy_eq / t_batch,
        "sweep_cases": len(cases),
        "sweep_c_s": t_sweep_c,
        "sweep_python_s": t_sweep_py,
        "sweep_speedup": t_sweep_py / t_sweep_c,
        "sweep_rows_identical": rows_same,
        "sweep_counts": dict(collections.Counter(str(s) for s in rows["status"])),
    }


if __name__ == "__main__":
    main()
