"""Benchmark: slipoc's running OCPs against rockit and the formulation they replace, same run.

    python benchmarks/ocp.py            # table on stdout, JSON in benchmarks/results/ocp.json
    python benchmarks/ocp.py --quick    # fewer repetitions
    python benchmarks/ocp.py --map-only # only the rockit row (seconds, not minutes)

Three rows, each measured side by side in one run:

1. **rockit.** The problem: the N = 10 speed change of problems/running_ocp_speed_change.toml
(Ankarali 2010's damped SLIP, m = 1 kg, k = 1500 N/m, zeta0 = 0.1; apex 1.6 m at 3 m/s, target
speed ramping to 4 m/s in 10 strides), the apex nodes linked by the damped apex return map
(Ankarali 2010 (3)-(17)), per stride the touchdown angle and the decompression stiffness in
their bounds, the tracking and effort cost of ``RunningOCP``, its three path constraints
(touchdown reachable, a flight after liftoff, the bottom above the collapse length).

rockit (the ``rockit-meco`` package, a benchmark-only dependency) states it as a discrete-time
OCP: ``set_next`` with the same SX map, ``expand=True``, the same IPOPT options and the same
initial guess (``RunningOCP``'s own cold start, the deadbeat controller on the map). The angle
rate cost needs the previous stride's angle, which rockit gets as one extra state. Both must
reach the same optimum (inputs and apexes to 1e-6); the figure is the ratio of the build + solve
times in the same run (machines differ 3-5x in absolute speed).

2. **Exact phases, N = 10.** The same speed change with every stride as exact phases (free
   compression and decompression durations, guards), stated on ``slipoc.ocp.gait.GaitOCP``
   against ``benchmarks/baselines/running_ocp_2026_12.py``, a frozen copy of the hand-packed
   ``RunningOCP`` it replaces (issue 11 asks for 2x). Both start from the damped map's
   solution; the optimum must agree to 1e-6. ``GaitOCP(shared_phases=True)`` (each phase one
   called Function instead of inlined SX) is timed too. The three are timed in turn, as many
   repetitions as the rockit row, and the medians of wall and CPU time are reported.

3. **Stepping stones.** 10 exact strides over three 0.3 m gaps centred where the default gait
   would step, stones chosen by the builder's heuristic (``stones="auto"``); the replay on the
   exact simulator must put every foot on its stone with a 1 mm margin.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import platform
import time
from types import SimpleNamespace

import casadi as ca
import numpy as np

import slipoc
from slipoc.maps import running as R
from slipoc.ocp import RunningOCP

HERE = pathlib.Path(__file__).parent
N = 10
APEX = (1.6, 3.0)
TARGET = np.array([(1.6, 3.0 + 0.1 * i) for i in range(1, N + 1)])
IPOPT = {
    "print_time": False,
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "ipopt.tol": 1e-10,
    "ipopt.constr_viol_tol": 1e-10,
    "ipopt.max_iter": 300,
}


def leg() -> slipoc.SLIP:
    return slipoc.SLIP(1.0, 1500.0, 1.0, 2 * 0.1 * math.sqrt(1500.0))


def slipoc_solve():
    """Build + solve with slipoc.ocp.RunningOCP (a fresh object: the build is timed)."""
    t0 = time.perf_counter()
    ocp = RunningOCP(leg(), N, "damped")
    sol = ocp.solve(APEX, TARGET, warm_start=False)
    total = time.perf_counter() - t0
    X = np.array([[a.y, a.dx] for a in sol.apex])
    U = np.array([[u["touchdown_angle"], u["decompression_stiffness"]] for u in sol.inputs])
    return {"status": sol.status, "total_s": total, "X": X, "U": U, "cost": sol.cost}


def rockit_solve(guess: np.ndarray):
    """The same OCP stated in rockit; ``guess`` is RunningOCP's cold-start vector."""
    import rockit

    t0 = time.perf_counter()
    s = leg()
    opts = RunningOCP(s, N, "damped").options
    bounds, w = opts.bounds.resolved(s), opts.weights
    a2a = R.apex_to_apex("damped")
    p = ca.DM(s.parameters.vector())
    clearance = 0.01 * s.l0

    ocp = rockit.Ocp(T=float(N))
    X = ocp.state(2)  # apex (height, speed)
    prev = ocp.state()  # the previous stride's touchdown angle (for the rate cost)
    U = ocp.control(2)  # (touchdown angle, decompression stiffness)
    tgt = ocp.parameter(2, grid="control", include_last=True)  # target of node i (0: start)
    rate_on = ocp.parameter(grid="control")  # 0 on stride 0: no angle before it
    out = a2a(X[0], X[1], p, ca.vertcat(U[0], U[1], s.l0, 0.0))
    td, bt, lo, ap, _, gap = out[:6]
    ocp.set_next(X, ca.vertcat(ap[2], ap[3]))
    ocp.set_next(prev, U[0])
    k = s.k
    ocp.add_objective(
        ocp.sum(w.height * (X[0] - tgt[0]) ** 2 + w.speed * (X[1] - tgt[1]) ** 2, include_last=True)
    )
    ocp.add_objective(
        ocp.sum(w.stiffness * ((U[1] - k) / k) ** 2 + w.angle_rate * rate_on * (U[0] - prev) ** 2)
    )
    ocp.subject_to(ocp.at_t0(X) == ca.DM(APEX))
    ocp.subject_to(ocp.at_t0(prev) == 0.0)
    ocp.subject_to(gap - clearance >= 0)
    ocp.subject_to(lo[4] >= 0)
    ocp.subject_to(bt[2] - s.collapse_length >= 0)
    ocp.subject_to(bounds.touchdown_angle[0] <= (U[0] <= bounds.touchdown_angle[1]))
    ocp.subject_to(bounds.stiffness[0] <= (U[1] <= bounds.stiffness[1]))
    ocp.subject_to(X[0] >= 1e-6, include_first=False)
    ocp.subject_to(X[1] >= 0, include_first=False)
    ocp.set_value(tgt, np.vstack([APEX, TARGET]).T)
    ocp.set_value(rate_on, np.r_[0.0, np.ones(N - 1)])
    Xg = guess[: 2 * (N + 1)].reshape(N + 1, 2)
    Ug = guess[2 * (N + 1) :].reshape(N, 2)
    ocp.set_initial(X, Xg.T)
    ocp.set_initial(U, Ug.T)
    ocp.set_initial(prev, np.r_[0.0, Ug[:, 0]])
    ocp.solver("ipopt", {**IPOPT, "expand": True})
    ocp.method(rockit.MultipleShooting(N=N))
    sol = ocp.solve()
    total = time.perf_counter() - t0
    _, Xs = sol.sample(X, grid="control")
    _, Us = sol.sample(U, grid="control")
    return {
        "status": sol.stats["return_status"],
        "total_s": total,
        "X": np.asarray(Xs),
        "U": np.asarray(Us)[:N],
        "cost": float(sol.value(ocp.objective)),
    }


def _track(ocp, s, targets):
    """RunningOCP's cost (OCPWeights' defaults) on the builder's handles."""
    w = (1.0, 1.0, 1e-4, 1e-4)
    for i, (y_ref, v_ref) in enumerate(targets):
        a, u = ocp.apex[i + 1], ocp.inputs[i]
        ocp.add_objective(w[0] * (a.y - y_ref) ** 2 + w[1] * (a.dx - v_ref) ** 2)
        ocp.add_objective(w[2] * ((u.decompression_stiffness - s.k) / s.k) ** 2)
        if i:
            ocp.add_objective(w[3] * (u.touchdown_angle - ocp.inputs[i - 1].touchdown_angle) ** 2)


def exact_row(reps: int = 1) -> dict:
    """The exact N = 10 row; ``reps`` interleaved repetitions of all three, medians.

    Each repetition times the frozen copy, then GaitOCP, then GaitOCP with shared phases,
    so load from other processes falls on all of them alike; wall and CPU (this process's
    time.process_time, less sensitive to that load) are both reported.
    """
    import sys

    from slipoc.ocp.gait import GaitOCP

    sys.path.insert(0, str(HERE))
    import baselines.running_ocp_2026_12 as frozen
    from baselines.running_ocp_2026_12 import RunningOCP as FrozenRunningOCP

    # The frozen copy calls the stride map in its layout of the time (before issue 10).
    frozen.R = SimpleNamespace(apex_to_apex=R.legacy_apex_to_apex)

    s = leg()
    out: dict = {"problem": "N = 10 exact phases, speed change 3 -> 4 m/s", "repetitions": reps}
    times: dict[str, list[tuple[float, float]]] = {"frozen": [], "gait": [], "shared": []}

    def timed(key: str, fn):
        t0, c0 = time.perf_counter(), time.process_time()
        res = fn()
        times[key].append((time.perf_counter() - t0, time.process_time() - c0))
        return res

    def gait(shared: bool):
        seed = GaitOCP(s, ["damped"] * N)
        seed.set_start(y=APEX[0], dx=APEX[1])
        _track(seed, s, TARGET)
        ocp = GaitOCP(s, ["exact"] * N, shared_phases=shared)
        ocp.set_start(y=APEX[0], dx=APEX[1])
        _track(ocp, s, TARGET)
        ocp.set_initial_from(seed.solve())
        return ocp.solve()

    sols = {}
    for _ in range(reps):
        ref = timed(
            "frozen",
            lambda: FrozenRunningOCP(s, N, "exact").solve(APEX, TARGET, warm_start=False),
        )
        for shared in (False, True):
            sols[shared] = timed("shared" if shared else "gait", lambda sh=shared: gait(sh))
    diffs = []
    for sol in sols.values():
        for u, r in zip(sol.inputs, ref.inputs, strict=True):
            diffs.append(abs(u["touchdown_angle"] - r["touchdown_angle"]))
            diffs.append(abs(u["decompression_stiffness"] - r["decompression_stiffness"]) / s.k)
        for a, b in zip(sol.apex, ref.apex, strict=True):
            diffs += [abs(a.y - b.y), abs(a.dx - b.dx)]
    wall = {k: median([w for w, _ in v]) for k, v in times.items()}
    cpu = {k: median([c for _, c in v]) for k, v in times.items()}
    out["frozen_running_ocp_s"], out["gait_ocp_s"] = wall["frozen"], wall["gait"]
    out["gait_ocp_shared_s"] = wall["shared"]
    out["cpu_s"] = cpu
    out["status"] = [ref.status] + [sol.status for sol in sols.values()]
    out["max_difference"] = float(max(diffs))
    out["ratio"] = out["frozen_running_ocp_s"] / out["gait_ocp_s"]
    out["ratio_shared"] = out["frozen_running_ocp_s"] / out["gait_ocp_shared_s"]
    out["ratio_cpu"] = cpu["frozen"] / cpu["gait"]
    out["ratio_shared_cpu"] = cpu["frozen"] / cpu["shared"]
    out["target"] = ">= 2x faster than the frozen RunningOCP"
    return out


def stones_row() -> dict:
    from slipoc.ocp.gait import GaitOCP, Steps, foot_positions

    s = leg()
    free = GaitOCP(s, ["exact"] * N)
    free.set_start(y=1.6, dx=3.0)
    _track(free, s, [(1.6, 3.0)] * N)
    feet = free.solve().sample("foot.x")
    gaps = (2, 5, 8)  # strides whose default foot falls into a gap
    edges, lo = [], -1.0
    for j in gaps:
        edges.append((lo, feet[j] - 0.15))
        lo = feet[j] + 0.15
    edges.append((lo, feet[-1] + 30.0))
    terrain = Steps([(a, b, 0.0) for a, b in edges])
    t0 = time.perf_counter()
    ocp = GaitOCP(s, ["exact"] * N, terrain=terrain, stones="auto", stone_margin=0.01)
    ocp.set_start(y=1.6, dx=3.0)
    _track(ocp, s, [(1.6, 3.0)] * N)
    sol = ocp.solve_footholds(k=3)
    t_solve = time.perf_counter() - t0
    run = sol.replay()
    x = foot_positions(run)
    inside = [
        edges[j][0] + 1e-3 <= xf <= edges[j][1] - 1e-3 for xf, j in zip(x, sol.stones, strict=True)
    ]
    return {
        "problem": "stepping stones: 10 exact strides, 3 gaps of 0.3 m",
        "status": sol.status,
        "stones": list(sol.stones),
        "replay_status": run.status,
        "feet_on_stones": int(sum(inside)),
        "feet": len(x),
        "solve_s": t_solve,
        "default_feet_in_gaps": int(sum(terrain.numeric(feet[j]) < -0.5 for j in gaps)),
    }


def median(xs):
    return float(np.median(xs))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 repetitions instead of 7")
    ap.add_argument("--out", default=str(HERE / "results" / "ocp.json"))
    ap.add_argument("--map-only", action="store_true", help="only the rockit comparison")
    args = ap.parse_args()
    reps = 3 if args.quick else 7
    s = leg()
    ocp = RunningOCP(s, N, "damped")
    guess = ocp._cold_start(
        np.asarray(APEX), TARGET, np.zeros(N), ocp.options.bounds.resolved(s), ocp.options.weights
    )
    slipoc_solve()  # warm the caches (compiled maps, casadi plugins) for both
    rockit_solve(guess)
    ours = [slipoc_solve() for _ in range(reps)]
    theirs = [rockit_solve(guess) for _ in range(reps)]
    a, b = ours[-1], theirs[-1]
    du = float(np.max(np.abs(a["U"] - b["U"]) / np.array([1.0, s.k])))
    dx = float(np.max(np.abs(a["X"] - b["X"])))
    row = {
        "problem": "N = 10 damped-map speed change 3 -> 4 m/s",
        "slipoc_build_solve_s": median([r["total_s"] for r in ours]),
        "rockit_build_solve_s": median([r["total_s"] for r in theirs]),
        "status": [a["status"], b["status"]],
        "cost": [a["cost"], b["cost"]],
        "max_input_difference_scaled": du,
        "max_apex_difference": dx,
        "same_optimum_1e-6": du < 1e-6 and dx < 1e-6,
        "repetitions": reps,
    }
    row["ratio_rockit_over_slipoc"] = row["rockit_build_solve_s"] / row["slipoc_build_solve_s"]
    print(f"{'problem':<44}{'slipoc':>10}{'rockit':>10}{'ratio':>8}{'max du':>10}{'max dX':>10}")
    print(
        f"{row['problem']:<44}{row['slipoc_build_solve_s'] * 1e3:>7.1f} ms"
        f"{row['rockit_build_solve_s'] * 1e3:>7.1f} ms{row['ratio_rockit_over_slipoc']:>7.2f}x"
        f"{du:>10.1e}{dx:>10.1e}"
    )
    print(f"statuses {row['status']}, costs {row['cost'][0]:.10g} / {row['cost'][1]:.10g}")
    rows = [row]
    if not args.map_only:
        ex = exact_row(reps)
        print(
            f"\n{ex['problem']} (medians of {reps}): frozen RunningOCP "
            f"{ex['frozen_running_ocp_s']:.1f} s, GaitOCP {ex['gait_ocp_s']:.1f} s "
            f"({ex['ratio']:.2f}x; CPU {ex['ratio_cpu']:.2f}x), shared phases "
            f"{ex['gait_ocp_shared_s']:.1f} s ({ex['ratio_shared']:.2f}x; CPU "
            f"{ex['ratio_shared_cpu']:.2f}x); statuses {ex['status']}, max difference "
            f"{ex['max_difference']:.1e}"
        )
        st = stones_row()
        print(
            f"{st['problem']}: {st['status']}, replay {st['replay_status']}, "
            f"{st['feet_on_stones']}/{st['feet']} feet on their stones (1 mm margin), "
            f"solve {st['solve_s']:.1f} s; the default gait puts {st['default_feet_in_gaps']} "
            "feet in the gaps"
        )
        rows += [ex, st]
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".json.partial")
    tmp.write_text(json.dumps({"machine": platform.platform(), "rows": rows}, indent=2))
    tmp.replace(out)
    print(f"\nwrote {out}")


if __name__ == "__main__":
    main()
