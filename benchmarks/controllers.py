"""Solve time per controller step and for the N = 10 running OCP (map and exact phases).

    python benchmarks/controllers.py            # ~1-2 min on 2 cores
    python benchmarks/controllers.py --quick    # fewer repetitions

Prints a table and writes benchmarks/results/controllers.json and controllers.png.

* Deadbeat step (slipoc.control.DeadbeatController.step): Newton on the return
  map through the fast single-call path (FastCall on the compiled map), per map;
  ``"exact"`` differentiates the integrated stride by central differences.
  Timed in closed loop on the exact model from Ankarali 2010 Fig. 3 states, so the
  warm start is the previous stride's decision, as in use. The competitor in
  the same run: the same Newton with the map called the plain way (numpy
  arguments to the casadi Function), to show what the single-call path buys.
* OCP (slipoc.ocp.RunningOCP, N = 10, speed change 3 -> 4 m/s): cold solves
  (a fresh guess from the deadbeat controller on the map) and warm re-solves
  (the last primal-dual solution, targets shifted as in receding-horizon use),
  for the damped map and for the exact phases. The target in the issue:
  <= 20 ms for the analytic N = 10 OCP.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import casadi as ca
import numpy as np

import slipoc
from slipoc.control import DeadbeatController
from slipoc.maps.running import return_map
from slipoc.ocp import RunningOCP

OUT = Path(__file__).resolve().parent / "results"


def stats(times) -> dict:
    t = np.asarray(times)
    return {
        "median_ms": float(np.median(t) * 1e3),
        "max_ms": float(np.max(t) * 1e3),
        "n": int(t.size),
    }


def deadbeat_steps(n_runs: int, rng) -> dict:
    out = {}
    for method in ("geyer", "damped", "improved", "exact"):
        times, iters = [], []
        for _ in range(n_runs if method != "exact" else max(3, n_runs // 4)):
            k = rng.uniform(1000, 2000)
            z = rng.uniform(0.0, 0.3)
            leg = slipoc.SLIP(1.0, k, 1.0, 2 * z * math.sqrt(k))
            c = DeadbeatController(leg, method)
            r = c.run(
                8,
                rng.uniform(1.5, 1.8),
                rng.uniform(1, 4),
                (rng.uniform(1.5, 1.8), rng.uniform(1, 4)),
            )
            times += [s.solve_time for s in r.steps[1:]]  # the first pays the neutral angle
            iters += [s.iterations for s in r.steps[1:]]
        out[method] = {**stats(times), "iterations_median": float(np.median(iters))}
    return out


def map_call_cost(n: int = 2000) -> dict:
    """One return-map evaluation (value + Jacobians): FastCall vs a plain casadi call."""
    from slipoc.codegen import FastCall, compile_function

    leg = slipoc.SLIP(1.0, 1500.0, 1.0, 2 * 0.1 * math.sqrt(1500.0))
    p = leg.parameters.vector()
    f = return_map("damped")
    fc = FastCall(compile_function(f))
    x, u = np.array([1.6, 3.0]), np.array([0.2, 2000.0, 1.0, 0.0])  # StrideInputs.NAMES
    t0 = time.perf_counter()
    for _ in range(n):
        fc(x, p, u)
    t_fast = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    for _ in range(n // 4):
        f(x, p, u)
    t_plain = (time.perf_counter() - t0) / (n // 4)
    return {
        "fastcall_compiled_us": t_fast * 1e6,
        "plain_call_interpreted_us": t_plain * 1e6,
        "ratio": t_plain / t_fast,
    }


def ocp_times(dynamics: str, reps: int) -> dict:
    leg = slipoc.SLIP(1.0, 1500.0, 1.0, 2 * 0.1 * math.sqrt(1500.0))
    N = 10
    ocp = RunningOCP(leg, N, dynamics)
    base = np.array([(1.6, 3.0 + 0.1 * i) for i in range(1, N + 1)])
    t0 = time.perf_counter()
    first = ocp.solve((1.6, 3.0), base, warm_start=False)
    first_total = time.perf_counter() - t0
    cold, warm, it_cold, it_warm, statuses = [], [], [], [], []
    for j in range(reps):
        tg = base + np.array([0.0, 0.02 * (j % 5)])
        s = ocp.solve((1.6, 3.0), tg, warm_start=False)
        cold.append(s.timings["solve_s"] if dynamics != "exact" else s.timings["total_s"])
        it_cold.append(s.iterations)
        statuses.append(s.status)
        ocp.solve((1.6, 3.0), tg)  # prime the warm start
        s = ocp.solve((1.6, 3.0), tg + np.array([0.0, 0.01]))
        warm.append(s.timings["solve_s"])
        it_warm.append(s.iterations)
        statuses.append(s.status)
    replay = ocp.replay(first)
    dev = max(
        max(abs(e.y - a.y), abs(e.dx - a.dx))
        for e, a in zip(replay.events, first.apex, strict=False)
    )
    return {
        "N": N,
        "build_s": first.timings["build_s"],
        "first_solve_total_s": first_total,
        "cold": {**stats(cold), "iterations_median": float(np.median(it_cold))},
        "warm": {**stats(warm), "iterations_median": float(np.median(it_warm))},
        "all_ok": all(s == "ok" for s in statuses),
        "exact_replay_max_deviation": dev,
        "note": (
            "cold = the IPOPT call from the deadbeat guess"
            if dynamics != "exact"
            else "cold = the damped-map seed solve plus the exact solve"
        ),
    }


def figure(res, path):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4), layout="constrained")
    a, b = fig.subplots(1, 2)
    names = list(res["deadbeat_step"])
    med = [res["deadbeat_step"][m]["median_ms"] for m in names]
    mx = [res["deadbeat_step"][m]["max_ms"] for m in names]
    xs = np.arange(len(names))
    a.bar(xs - 0.2, med, 0.4, label="median")
    a.bar(xs + 0.2, mx, 0.4, label="max")
    a.set_xticks(xs, names)
    a.set_yscale("log")
    a.set_ylabel("deadbeat step [ms]")
    a.set_title("deadbeat controller, per apex")
    a.legend()
    labels, med, mx = [], [], []
    for dyn in ("damped", "exact"):
        for mode in ("cold", "warm"):
            r = res["ocp"][dyn][mode]
            labels.append(f"{dyn}\n{mode}")
            med.append(r["median_ms"])
            mx.append(r["max_ms"])
    xs = np.arange(len(labels))
    b.bar(xs - 0.2, med, 0.4, label="median")
    b.bar(xs + 0.2, mx, 0.4, label="max")
    b.axhline(20, color="k", ls="--", lw=1, label="20 ms target (map)")
    b.set_xticks(xs, labels)
    b.set_yscale("log")
    b.set_ylabel("OCP solve [ms]")
    b.set_title("N = 10 running OCP (IPOPT)")
    b.legend()
    fig.savefig(path, dpi=120)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    res = {
        "machine": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "casadi": ca.__version__,
        "slipoc": slipoc.__version__,
    }
    res["map_call"] = map_call_cost()
    res["deadbeat_step"] = deadbeat_steps(8 if args.quick else 40, rng)
    res["ocp"] = {
        "damped": ocp_times("damped", 5 if args.quick else 20),
        "exact": ocp_times("exact", 2 if args.quick else 5),
    }
    print(
        f"return map + Jacobians, one call: FastCall on compiled C "
        f"{res['map_call']['fastcall_compiled_us']:.1f} us, plain casadi call "
        f"{res['map_call']['plain_call_interpreted_us']:.1f} us "
        f"({res['map_call']['ratio']:.1f}x)"
    )
    print(f"\n{'deadbeat step':<22}{'median [ms]':>12}{'max [ms]':>10}{'Newton its':>12}")
    for m, r in res["deadbeat_step"].items():
        print(f"{m:<22}{r['median_ms']:12.3f}{r['max_ms']:10.3f}{r['iterations_median']:12.1f}")
    print(f"\n{'N = 10 OCP':<22}{'median [ms]':>12}{'max [ms]':>10}{'IPOPT its':>12}")
    for dyn, r in res["ocp"].items():
        for mode in ("cold", "warm"):
            q = r[mode]
            print(
                f"{dyn + ' ' + mode:<22}{q['median_ms']:12.2f}{q['max_ms']:10.2f}"
                f"{q['iterations_median']:12.1f}"
            )
        print(
            f"{'':<4}build {r['build_s']:.2f} s, all ok: {r['all_ok']}, exact replay "
            f"deviation {r['exact_replay_max_deviation']:.2e}"
        )
    OUT.mkdir(exist_ok=True)
    (OUT / "controllers.json").write_text(json.dumps(res, indent=1) + "\n")
    figure(res, OUT / "controllers.png")
    print(f"\nwrote {OUT / 'controllers.json'} and controllers.png")


if __name__ == "__main__":
    main()
