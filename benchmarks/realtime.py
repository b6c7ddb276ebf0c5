"""Benchmark: controller decisions as generated C against their Python paths, same run.

    python benchmarks/realtime.py            # table on stdout, JSON in benchmarks/results/
    python benchmarks/realtime.py --quick    # fewer decisions
    python benchmarks/realtime.py --quick --only ocp    # one row (or several)

Machines differ 3-5x in absolute speed, so what counts is the ratio measured in one
run; absolute times are context. Rows (more follow as controllers become Functions):

* deadbeat on the damped / Geyer map (Ankarali 2010 s.5.2): the graph of
  slipoc.control.deadbeat_function compiled to C and called through FastCall's input
  buffers (the model, box and tolerance written once, as a control loop would),
  against DeadbeatController.step (Python Newton around the compiled map), both
  warm-started with the previous decision on the same sequence of apexes and
  targets; the decisions are compared too (max input difference).
* walking touchdown-angle policy on the PB map (Shahbazi 2017 (61)): the graph of
  slipoc.control.walking_function against TouchdownPolicy.decide (a scan and scipy's
  bounded Brent around the compiled map) on random VLOs and targets; max angle
  difference and status agreement.
* the same policy with search="local" (slipoc.control.walking_local: a secant on the
  cost's slope from the previous decision, the scan where it fails) in C, against the
  Python scan path, on the VLOs of controlled walks (20 steps from perturbed starts): the
  C path warm-starts from its own previous decision as a control loop would; max angle
  difference to the scan, fallback fraction, map calls.
* walking stiffness update (Shahbazi 2017 (63)): the graph against EnergyRegulator at
  exact virtual bottoms of damped steps.
* flat stance QP re-plan, N = 8 (Chen 2020 (14)): the graph of slipoc.ocp.flat_qp_function
  (passive reference + the dual active-set QP of slipoc.ocp.qp_active) against StanceQP.plan
  with clarabel on Chen 2020's touchdowns (neutral angle +- 0.1 rad, speeds +- 20 %, re-plan
  inputs); max coefficient difference; the same graph with the interior-point QP
  (codegen_qp = "interior_point") timed in the same loop as context.
* flight touchdown-angle optimisation (Chen 2020 (18)-(19)): the graph of
  slipoc.control.flight_function (a 10-angle scan and scipy's bounded Brent search
  transcribed, each evaluation a stance-QP graph: the same QPs as the Python path)
  against FlightPlanner.plan (the scan and scipy's bounded Brent around clarabel QPs) on
  apex flight states; max touchdown-angle difference [rad] and status agreement.
* the N = 10 stride running OCP on the damped map (problems/running_ocp_speed_change.toml):
  the SQP + qrqp graph of slipoc.ocp.ocp_function compiled to C, warm from its last
  solution shifted by one stride, against RunningOCP.solve (IPOPT through Python, warm from
  its last solution) on the same receding sequence of measured apexes and targets; both the
  whole RunningOCP.solve and its IPOPT call alone are timed; max scaled input difference.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import platform
import time

import numpy as np

import slipoc
from slipoc.codegen import FastCall, compile_function
from slipoc.control import DeadbeatController
from slipoc.control.deadbeat_function import STATUS_CODES, deadbeat_function
from slipoc.control.walking import EnergyRegulator, TouchdownPolicy
from slipoc.control.walking_function import energy_regulator_function, touchdown_policy_function

HERE = pathlib.Path(__file__).parent


def _decisions(n: int, seed: int = 0):
    """Apexes and targets of a run whose target changes every few strides."""
    rng = np.random.default_rng(seed)
    apex = np.column_stack([rng.uniform(1.4, 1.8, n), rng.uniform(2.5, 4.0, n)])
    target = np.column_stack([rng.uniform(1.5, 1.75, n), rng.uniform(2.8, 3.8, n)])
    return apex, target


def _percentiles(times: list[float]) -> dict[str, float]:
    t = np.array(times) * 1e6
    return {"median_us": float(np.median(t)), "p99_us": float(np.percentile(t, 99))}


def deadbeat_row(method: str, n: int) -> dict:
    leg = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0, b=0.1 * 2 * math.sqrt(1500.0))
    python = DeadbeatController(leg, method)
    c_path = FastCall(compile_function(deadbeat_function(method)))
    apex, target = _decisions(n)
    params = leg.parameters.vector()
    first = python.step(apex[0], target[0])
    guess0 = [first.inputs["touchdown_angle"], first.inputs["decompression_stiffness"]]

    t_py, u_py = [], []
    python.reset()
    guess = guess0
    for x, xt in zip(apex, target, strict=True):
        t0 = time.perf_counter()
        s = python.step(x, xt, guess=guess)
        t_py.append(time.perf_counter() - t0)
        guess = [s.inputs["touchdown_angle"], s.inputs["decompression_stiffness"]]
        u_py.append(guess)

    # The C path as a control loop calls it: the model, box and tolerance written once into
    # the Function's input buffers; per decision the apex, the target and the warm start
    # (the previous decision, copied from the output buffer) and one call.
    for name, value in (("params", params), ("lower", python.lower), ("upper", python.upper)):
        c_path.input(name)[:] = value
    c_path.input("tol")[:] = 1e-9
    apex_in, target_in, inputs_in = (c_path.input(k) for k in ("apex", "target", "inputs"))
    inputs_in[:] = [guess0[0], guess0[1], leg.l0, 0.0]  # the warm start, l0, flat ground
    t_c, u_c, codes = [], [], []
    for x, xt in zip(apex, target, strict=True):
        t0 = time.perf_counter()
        apex_in[:] = x
        target_in[:] = xt
        out = c_path.call_inplace()
        inputs_in[:2] = out[0]
        t_c.append(time.perf_counter() - t0)
        u_c.append(out[0].copy())
        codes.append(int(out[1][0]))
    scale = np.array([1.0, python.upper[1]])
    diff = float(np.max(np.abs(np.array(u_py) - np.array(u_c)) / scale))
    return _row(
        f"deadbeat, {method} map",
        n,
        t_py,
        t_c,
        diff,
        None,
        ">= 20x faster than the Python path",
        {"ok_fraction_c": codes.count(STATUS_CODES["ok"]) / n},
    )


_PY = {"ok": 0, "at_bound": 1, "clipped": 1, "failed": 3}


def _best_of(decide, cases: list, repeats: int = 3) -> list[float]:
    """Each case decided ``repeats`` more times, its fastest time kept: on a loaded machine
    a call preempted by the scheduler costs a time slice (several ms), which sets the p99
    of any call longer than ~0.1 ms; the fastest of three is what the code itself takes."""
    best = []
    for case in cases:
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            decide(case)
            times.append(time.perf_counter() - t0)
        best.append(min(times))
    return best


def _preemption_free(decide_py, decide_c, cases: list) -> dict:
    """The p99 ratio over the per-case fastest of three runs of both paths (context)."""
    py, c = _percentiles(_best_of(decide_py, cases)), _percentiles(_best_of(decide_c, cases))
    return {
        "best_of_3": {"python": py, "c": c, "ratio_p99": py["p99_us"] / c["p99_us"]},
    }


def _row(decision, n, t_py, t_c, diff, same, target, extra=None):
    """One table row: both paths' percentiles, their ratios, the largest scaled input
    difference, the fraction of equal statuses (None: not compared) and ``extra``."""
    py, c = _percentiles(t_py), _percentiles(t_c)
    return {
        "decision": decision,
        "n": n,
        "python": py,
        "c": c,
        "ratio_median": py["median_us"] / c["median_us"],
        "ratio_p99": py["p99_us"] / c["p99_us"],
        "max_input_difference_scaled": diff,
        "same_status_fraction": same,
        "target": target,
        **(extra or {}),
    }


def policy_row(n: int) -> dict:
    walker = slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0)
    python = TouchdownPolicy(walker)
    c_path = FastCall(compile_function(touchdown_policy_function("pb")))
    rng = np.random.default_rng(3)
    vlo = np.column_stack([rng.uniform(0.94, 0.99, n), rng.uniform(0.8, 1.6, n), np.zeros(n)])
    tgt = np.column_stack([rng.uniform(0.95, 0.985, n), rng.uniform(0.9, 1.5, n), np.zeros(n)])
    bounds, mid = python.options.touchdown_angle_bounds, 0.5 * (python.lower + python.upper)
    params = walker.parameters.vector()  # the WalkingParams vector of the Function
    t_py, t_c, diff, same, evals = [], [], 0.0, 0, []
    for x, xt in zip(vlo, tgt, strict=True):
        t0 = time.perf_counter()
        d = python.decide(x, xt)
        t_py.append(time.perf_counter() - t0)
        prev = d.touchdown_angle if d.status != "failed" else mid
        t0 = time.perf_counter()
        out = c_path(x, xt, params, python.w, bounds, prev, python.options.xtol)
        t_c.append(time.perf_counter() - t0)
        diff = max(diff, abs(float(np.array(out[0]).ravel()[0]) - d.touchdown_angle))
        same += int(np.array(out[1]).ravel()[0]) == _PY[d.status]
        evals.append(d.evaluations)
    return _row(
        "walking policy (61), PB",
        n,
        t_py,
        t_c,
        diff,
        same / n,
        ">= 50x faster than the Python path",
        {"map_calls_median": float(np.median(evals))},
    )


def _walk_vlos(walker, n: int) -> list[tuple[np.ndarray, tuple]]:
    """(VLO, target) of controlled walks (the scan policy on the exact plant) from perturbed
    starts towards Shahbazi 2017's gaits, 20 steps each: the states a control loop sees."""
    from slipoc.control.walking import walk

    rng = np.random.default_rng(4)
    cases: list[tuple[np.ndarray, tuple]] = []
    while len(cases) < n:
        tgt = (float(rng.uniform(0.955, 0.97)), float(rng.uniform(1.0, 1.35)), 0.0)
        y0, dx0 = tgt[0] + rng.uniform(-0.01, 0.01), tgt[1] * rng.uniform(0.85, 1.15)
        run = walk(walker, 20, y0, dx0, target=tgt)
        cases += [(np.array([e.y, e.dx, e.dy]), tgt) for e in run.run.events[:-1]]
    return cases[:n]


def policy_local_row(n: int) -> dict:
    """The local search (TouchdownPolicyOptions(search="local")) in C, warm from its own
    previous decision, against the Python scan path on the VLOs of controlled walks."""
    from slipoc.control.walking import TouchdownPolicyOptions

    walker = slipoc.BSLIP(m=80.0, k=16500.0, l0=1.0)
    scan = TouchdownPolicy(walker)
    local_py = TouchdownPolicy(walker, TouchdownPolicyOptions(search="local"))
    c_path = FastCall(compile_function(touchdown_policy_function("pb", search="local")))
    cases = _walk_vlos(walker, n)
    bounds, xtol = scan.options.touchdown_angle_bounds, scan.options.xtol
    for name, value in (("params", walker.parameters.vector()), ("weights", scan.w)):
        c_path.input(name)[:] = value
    c_path.input("bounds")[:] = bounds
    c_path.input("xtol")[:] = xtol
    vlo_in, tgt_in, prev_in = (c_path.input(k) for k in ("vlo", "target", "previous"))
    prev_in[:] = -1.0  # outside the bounds: no previous decision, the scan decides first
    t_py: list[float] = []  # the Python scan path (the competitor)
    t_c: list[float] = []  # the local search in C
    t_lp: list[float] = []  # the local search in Python (context)
    t_fast: list[float] = []  # the C decisions the search made alone
    evals: list[int] = []
    diff = diff_fast = d_py = 0.0
    same = fallback = 0
    for x, xt in cases:
        t0 = time.perf_counter()
        d = scan.decide(x, xt)
        t_py.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        e = local_py.decide(x, xt)
        t_lp.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        vlo_in[:] = x
        tgt_in[:] = xt
        out = c_path.call_inplace()
        if out[1][0] < 3:  # ok or saturated: the next decision's warm start
            prev_in[:] = out[0]
        t_c.append(time.perf_counter() - t0)
        th, nev = float(out[0][0]), int(out[4][0])
        diff = max(diff, abs(th - d.touchdown_angle))
        d_py = max(d_py, abs(th - e.touchdown_angle))
        same += int(out[1][0]) == _PY[d.status]
        evals.append(nev)
        if nev > local_py.options.local_steps + 1:
            fallback += 1
        else:
            diff_fast = max(diff_fast, abs(th - d.touchdown_angle))
            t_fast.append(t_c[-1])
    return _row(
        "walking policy (61), PB, local search",
        n,
        t_py,
        t_c,
        diff,
        same / n,
        ">= 50x faster than the Python path",
        {
            "competitor": "TouchdownPolicy.decide, the scan (default)",
            "map_calls_median": float(np.median(evals)),
            "map_calls_mean": float(np.mean(evals)),
            "scan_fraction": fallback / n,  # the cold first decisions and the fallbacks
            "max_angle_difference_fast_path_rad": diff_fast,
            "max_angle_difference_python_local_rad": d_py,
            "python_local": _percentiles(t_lp),
            "c_search_alone": _percentiles(t_fast),
            "ratio_median_search_alone": float(np.median(t_py) / np.median(t_fast)),
            "xtol": xtol,
        },
    )


def regulator_row(n: int) -> dict:
    walker = slipoc.BSLIP(80.0, 16500.0, 1.0, b=2 * 0.1 * (80.0 * 16500.0) ** 0.5)
    python = EnergyRegulator(walker, target_energy=826.0)
    c_path = FastCall(compile_function(energy_regulator_function(1)))
    rng = np.random.default_rng(4)
    while len(python.decisions) < 8:  # exact virtual bottoms (each an exact step)
        walker.step(
            rng.uniform(0.95, 0.99),
            rng.uniform(1.0, 1.4),
            rng.uniform(0.3, 0.42),
            rng.uniform(0.2, 0.4),
            stiffness_update=python,
        )
    vbs = [d.virtual_bottom for d in python.decisions[:8]]
    p = walker.parameters.vector()  # the WalkingParams vector of the Function
    t_py, t_c, diff, same = [], [], 0.0, 0
    for i in range(n):
        vb = vbs[i % len(vbs)]
        x_f = vb.x + vb.y * math.tan(vb.extra["theta_f"])
        t0 = time.perf_counter()
        k = python(vb)
        t_py.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        out = c_path([vb.x, vb.y, vb.dx, vb.dy], x_f, p, 826.0, (python.k_lo, python.k_hi))
        t_c.append(time.perf_counter() - t0)
        diff = max(diff, abs(float(np.array(out[0]).ravel()[0]) - k) / walker.k)
        same += int(np.array(out[1]).ravel()[0]) == _PY[python.decisions[-1].status]
    return _row("walking stiffness update (63)", n, t_py, t_c, diff, same / n, "(no target)")


def stance_qp_row(n: int) -> dict:
    from slipoc.control.flat import CHEN2020, chen2020_touchdown, desired_takeoff
    from slipoc.ocp.flat_qp import FlatQPOptions, StanceQP
    from slipoc.ocp.flat_qp_function import flat_qp_function

    c = CHEN2020
    p = (c["m"], c["k"], c["l0"], c["g"])
    target = desired_takeoff(*p, *c["target_apex"])[0]
    python = StanceQP(p, target)
    c_path = FastCall(compile_function(flat_qp_function(python, STATUS_CODES)))
    # the interior-point QP in the same graph (FlatQPOptions.codegen_qp), context
    ipm = StanceQP(p, target, FlatQPOptions(codegen_qp="interior_point"))
    c_ipm = FastCall(compile_function(flat_qp_function(ipm, STATUS_CODES)))
    rng = np.random.default_rng(5)
    for fc in (c_path, c_ipm):
        fc.input("p")[:], fc.input("target")[:] = p, target  # once, as a control loop

    def caller(fc: FastCall):
        xs_in, u0_in = fc.input("xs"), fc.input("u0")

        def decide(case: tuple) -> list:
            xs_in[:], u0_in[:] = case
            return fc.call_inplace()

        return decide

    decide_c, decide_ipm = caller(c_path), caller(c_ipm)

    t_py, t_c, t_ipm, diff, same, cases = [], [], [], 0.0, 0, []
    for _ in range(n):
        xs = chen2020_touchdown(angle_offset=rng.uniform(-0.1, 0.1))
        xs *= [1.0, rng.uniform(0.8, 1.2), 1.0, rng.uniform(0.8, 1.2)]
        u0 = (rng.uniform(-0.03, 0.03), rng.uniform(-100.0, 100.0))
        cases.append((xs, u0))
        t0 = time.perf_counter()
        plan = python.plan(xs, u0)
        t_py.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        out = decide_c((xs, u0))
        t_c.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        decide_ipm((xs, u0))
        t_ipm.append(time.perf_counter() - t0)
        if plan.ok:
            diff = max(diff, float(np.max(np.abs(np.array(out[0]).ravel() - plan.coefs.ravel()))))
        same += (int(np.array(out[2]).ravel()[0]) == 0) == plan.ok
    return _row(
        "flat stance QP, N = 8",
        n,
        t_py,
        t_c,
        diff,
        same / n,
        "p99 >= 10x faster than clarabel direct; coefficients to 1e-6",
        {
            **_preemption_free(lambda case: python.plan(*case), decide_c, cases),
            "c_interior_point": _percentiles(t_ipm),
            "ratio_p99_interior_point": float(np.percentile(t_py, 99) / np.percentile(t_ipm, 99)),
        },
    )


def flight_row(n: int) -> dict:
    """Chen 2020 (18)-(19): slipoc.control.flight_function (a scan and scipy's bounded Brent
    transcribed, each evaluation a stance QP graph) compiled to C, against FlightPlanner.plan (the
    same search, each a clarabel QP), on apex flight states near the 4.5 m/s hop."""
    from slipoc.control.flat import CHEN2020, desired_takeoff
    from slipoc.control.flight import FlightPlanner
    from slipoc.control.flight_function import flight_function
    from slipoc.ocp.flat_qp import StanceQP

    c = CHEN2020
    p = (c["m"], c["k"], c["l0"], c["g"])
    target = desired_takeoff(*p, *c["target_apex"])[0]
    qp = StanceQP(p, target)
    python = FlightPlanner(qp)
    c_path = FastCall(compile_function(flight_function(qp)))
    rng = np.random.default_rng(11)
    c_path.input("params")[:], c_path.input("target")[:] = p, target  # once
    xf_in = c_path.input("xf")

    def decide_c(xf: np.ndarray) -> list:
        xf_in[:] = xf
        return c_path.call_inplace()

    t_py, t_c, diff, same, n_ok, cases = [], [], 0.0, 0, 0, []
    for _ in range(n):
        y, v = 1.02 * rng.uniform(0.95, 1.05), 4.5 * rng.uniform(0.9, 1.1)
        xf = np.array([0.0, v, y, 0.0, math.pi / 2 - 0.5 + rng.uniform(-0.1, 0.1)])
        cases.append(xf)
        t0 = time.perf_counter()
        plan = python.plan(xf)
        t_py.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        out = decide_c(xf)
        t_c.append(time.perf_counter() - t0)
        n_ok += plan.ok
        ok_c = int(np.array(out[4]).ravel()[0]) == STATUS_CODES["ok"]
        if plan.ok and ok_c:
            diff = max(diff, abs(float(np.array(out[0]).ravel()[0]) - plan.theta_f))
        same += ok_c == plan.ok
    return _row(
        "flight touchdown angle",
        n,
        t_py,
        t_c,
        diff,
        same / n,
        "p99 >= 10x faster than the Python path",
        {"ok_fraction_python": n_ok / n, **_preemption_free(python.plan, decide_c, cases)},
    )


def ocp_row(n: int) -> dict:
    """The N = 10 stride OCP on the damped map (problems/running_ocp_speed_change.toml's
    problem): slipoc.ocp.ocp_function's SQP + qrqp graph compiled to C, warm from its
    last solution shifted by one stride, against RunningOCP.solve (IPOPT through Python,
    warm from its last solution), on the same receding sequence of apexes and targets."""
    from slipoc.closed_loop.receding import _shift_map
    from slipoc.export.decisions import speed_change_ocp

    R = speed_change_ocp()
    N = R.N
    c_path = FastCall(compile_function(R.function))
    sx, sg = _shift_map(R.variables), _shift_map(R.constraints)
    rng = np.random.default_rng(13)

    def targets(k: int) -> np.ndarray:  # a slowly varying target, shifted one stride per decision
        i = np.arange(k + 1, k + N + 1)
        return np.column_stack(
            [1.6 + 0.03 * np.sin(2 * np.pi * i / 25), 3.5 + 0.5 * np.sin(2 * np.pi * i / 40)]
        )

    apex, warm = np.array([1.6, 3.0]), R.warm_start()
    t_c, u_c, codes, apexes = [], [], [], []
    for k in range(n):
        tg = targets(k)
        apexes.append(apex.copy())
        t0 = time.perf_counter()
        out = c_path(apex, tg.ravel(), np.zeros(N), *warm)
        t_c.append(time.perf_counter() - t0)
        codes.append(int(out[2].ravel()[0]))
        u_c.append(out[0].ravel().copy())
        x, lx, lg = (out[j].ravel().copy() for j in (5, 6, 7))
        warm = (x[sx], lx[sx], lg[sg])
        apex = out[1].ravel()[:2] + rng.uniform(-1, 1, 2) * [0.005, 0.02]  # measured next apex
    ocp = R.ocp
    ocp.solve(apexes[0], targets(0))  # the warm path's first solution (not timed)
    t_py, t_ipopt, same, diff = [], [], 0, 0.0
    scale = np.tile([1.0, R.ubx[1]], N)
    for k, a in enumerate(apexes):
        t0 = time.perf_counter()
        sol = ocp.solve(a, targets(k))
        t_py.append(time.perf_counter() - t0)
        t_ipopt.append(sol.timings["solve_s"])
        u = np.array([[v["touchdown_angle"], v["decompression_stiffness"]] for v in sol.inputs])
        c_ok = codes[k] in (STATUS_CODES["ok"], STATUS_CODES["saturated"])
        same += c_ok == (sol.status == "ok")
        if c_ok and sol.status == "ok":
            diff = max(diff, float(np.max(np.abs(u.ravel() - u_c[k]) / scale)))
    return _row(
        "OCP, N = 10, damped map, warm",
        n,
        t_py,
        t_c,
        diff,
        same / n,
        ">= 4x faster than IPOPT through Python",
        {
            "ipopt_call": _percentiles(t_ipopt),
            "ratio_median_ipopt_call": float(np.median(t_ipopt) / np.median(t_c)),
            "ratio_p99_ipopt_call": float(np.percentile(t_ipopt, 99) / np.percentile(t_c, 99)),
            "ok_fraction_c": codes.count(STATUS_CODES["ok"]) / n,
        },
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="200 decisions instead of 2000")
    ap.add_argument("--out", default=str(HERE / "results" / "realtime.json"))
    ap.add_argument(
        "--only",
        nargs="+",
        choices=("deadbeat", "policy", "regulator", "stance_qp", "flight", "ocp"),
        help="run only these rows",
    )
    args = ap.parse_args()
    n = 200 if args.quick else 2000
    makers = {
        "deadbeat": lambda: [deadbeat_row(m, n) for m in ("damped", "geyer")],
        "policy": lambda: [policy_row(n // 10), policy_local_row(n // 10)],
        "regulator": lambda: [regulator_row(n // 2)],
        "stance_qp": lambda: [stance_qp_row(n // 2)],
        "flight": lambda: [flight_row(n // 20)],
        "ocp": lambda: [ocp_row(n // 4)],
    }
    rows = [r for key in (args.only or list(makers)) for r in makers[key]()]
    w = max(26, *(len(r["decision"]) + 1 for r in rows))  # the longest name sets the column
    print(
        f"{'decision':<{w}}{'Python median':>15}{'C median':>11}{'ratio':>8}"
        f"{'Python p99':>12}{'C p99':>9}{'ratio':>8}{'max du':>10}"
    )
    for r in rows:
        print(
            f"{r['decision']:<{w}}{r['python']['median_us']:>12.1f} us"
            f"{r['c']['median_us']:>8.2f} us"
            f"{r['ratio_median']:>7.1f}x{r['python']['p99_us']:>9.1f} us{r['c']['p99_us']:>7.1f} us"
            f"{r['ratio_p99']:>7.1f}x{r['max_input_difference_scaled']:>10.1e}"
        )
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    doc = {"machine": platform.platform(), "rows": rows}
    tmp = out.with_suffix(".json.partial")
    tmp.write_text(json.dumps(doc, indent=2))
    tmp.replace(out)  # atomic: a reader never sees half a file
    for r in rows:
        if "best_of_3" in r:
            b = r["best_of_3"]
            print(
                f"  {r['decision']}: fastest of 3 per case, p99 Python {b['python']['p99_us']:.0f}"
                f" us, C {b['c']['p99_us']:.0f} us: {b['ratio_p99']:.1f}x"
            )
        if "c_interior_point" in r:
            ci = r["c_interior_point"]
            print(
                f"  {r['decision']}: with the interior-point QP {ci['median_us']:.1f} us median,"
                f" {ci['p99_us']:.1f} us p99 ({r['ratio_p99_interior_point']:.1f}x p99)"
            )
        if "ipopt_call" in r:
            ic = r["ipopt_call"]
            print(
                f"  {r['decision']}: the IPOPT call alone {ic['median_us']:.0f} us median, "
                f"{ic['p99_us']:.0f} us p99: C {r['ratio_median_ipopt_call']:.1f}x "
                f"({r['ratio_p99_ipopt_call']:.1f}x p99) faster"
            )
    print(f"\nwrote {out}")


if __name__ == "__main__":
    main()
