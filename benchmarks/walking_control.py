"""Per-step cost of Shahbazi 2017's walking controllers (61) and (63), against the plant step.

    python benchmarks/walking_control.py            # ~20 s
    python benchmarks/walking_control.py --quick

Prints a table and writes benchmarks/results/walking_control.json.

* (61) decision (slipoc.control.walking.TouchdownPolicy.decide) on the PB map
  (lossless) and on the regulated UM map (xi0 = 0.1), timed in closed loop on
  the exact model from Shahbazi 2017 Fig. 9 / Fig. 10 initial conditions. The
  competitor in the same run: the same decision with the map called the plain
  way (numpy arguments to the casadi Function), to show what the FastCall
  single-call path on the compiled map buys.
* One map evaluation through FastCall and through a plain call.
* (63) update (EnergyRegulator.__call__: H from the exact virtual bottom).
* One exact step of the plant (BSLIP.step(method="exact")), for scale.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

import slipoc
from slipoc.control.walking import EnergyRegulator, TouchdownPolicy, walk
from slipoc.control.walking_evaluation import level_speed

OUT = Path(__file__).resolve().parent / "results"


class _PlainCall:
    """The FastCall interface over a plain casadi call (numpy in, DM out): the competitor."""

    def __init__(self, f):
        self.f, self._out = f, None
        self._names = f.name_out()

    def __call__(self, *args):
        res = self.f(*[np.asarray(a, dtype=float) for a in args])
        self._out = {
            n: np.asarray(r, dtype=float).ravel() for n, r in zip(self._names, res, strict=True)
        }
        return [self._out[n] for n in self._names]

    def output(self, name):
        return self._out[name]


def _stats(xs):
    xs = np.asarray(xs) * 1e3
    return {
        "median_ms": float(np.median(xs)),
        "p90_ms": float(np.percentile(xs, 90)),
        "n": int(xs.size),
    }


def _decisions(walker, y, v, n_steps, opts, plain=False, regulate=False):
    pol = TouchdownPolicy(walker, opts)
    if plain:
        pol._fc = _PlainCall(pol._fc.function)
    reg = EnergyRegulator(walker, walker.vlo_energy(y, v)) if regulate else None
    run = walk(walker, n_steps, y, v, policy=pol, regulator=reg)
    return run, [d.solve_time for d in run.decisions], [s.solve_time for s in run.stiffness]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    n = 10 if args.quick else 50
    m, k, l0 = 80.0, 16500.0, 1.0
    w = slipoc.BSLIP(m, k, l0)
    wd = slipoc.BSLIP(m, k, l0, b=2 * 0.1 * math.sqrt(m * k))
    y9, y10 = 0.98, 0.96
    v9, v10 = level_speed(w, 806.0, y9), level_speed(wd, 806.0, y10)
    _decisions(w, y9, v9, 2, None)  # compile / load the libraries
    _decisions(wd, y10, v10, 2, None, regulate=True)
    rows = {}
    run, t_pb, _ = _decisions(w, y9, v9, n, None)
    rows["decision (61), PB map, FastCall compiled"] = _stats(t_pb)
    _, t_pb_plain, _ = _decisions(w, y9, v9, min(n, 10), None, plain=True)
    rows["decision (61), PB map, plain casadi call"] = _stats(t_pb_plain)
    run_d, t_reg, t_upd = _decisions(wd, y10, v10, n, None, regulate=True)
    rows["decision (61), regulated UM map, FastCall compiled"] = _stats(t_reg)
    rows["update (63), H from the exact virtual bottom"] = _stats(t_upd)
    evals = np.mean([d.evaluations for d in run.decisions])
    pol = TouchdownPolicy(w)
    plain = _PlainCall(pol._fc.function)
    reps = 200 if args.quick else 2000
    vlo, th = np.array([y9, v9, 0.0]), 0.24
    params, inputs = np.append(pol.p, 0.0), np.array([th, k])  # WalkingParams, StepInputs
    for label, call in (
        ("one PB map evaluation, FastCall", pol._fc),
        ("one PB map evaluation, plain call", plain),
    ):
        t0 = time.perf_counter()
        for _ in range(reps):
            call(vlo, params, inputs)
        rows[label] = {"median_ms": (time.perf_counter() - t0) / reps * 1e3, "n": reps}
    ts = []
    for _ in range(20 if args.quick else 100):
        t0 = time.perf_counter()
        w.step(y9, v9, 0.24)
        ts.append(time.perf_counter() - t0)
    rows["one exact plant step (BSLIP.step)"] = _stats(ts)
    doc = {
        "machine": platform.machine(),
        "python": platform.python_version(),
        "casadi": __import__("casadi").__version__,
        "steps": n,
        "map_evaluations_per_decision_mean": float(evals),
        "closed_loop_status": {"pb": run.status, "regulated": run_d.status},
        "speedup_fastcall_decision": rows["decision (61), PB map, plain casadi call"]["median_ms"]
        / rows["decision (61), PB map, FastCall compiled"]["median_ms"],
        "rows": rows,
    }
    print(f"{'what':<52} {'median [ms]':>12} {'p90 [ms]':>10}")
    for name, r in rows.items():
        print(f"{name:<52} {r['median_ms']:12.4f} {r.get('p90_ms', math.nan):10.4f}")
    print(
        f"map evaluations per decision: {evals:.1f}; FastCall speed-up of a decision: "
        f"{doc['speedup_fastcall_decision']:.1f}x"
    )
    OUT.mkdir(exist_ok=True)
    (OUT / "walking_control.json").write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main()
