"""Cost and agreement of the return-map Jacobians, the cost of a continuation, and the
throughput of a region-of-attraction sweep.

    python benchmarks/analysis.py                 # all: ~30 s + the sweep (~4 min on 2 cores)
    python benchmarks/analysis.py --quick         # fewer repetitions, shorter branches, 20 x 20
    python benchmarks/analysis.py --only roa      # only the region-of-attraction sweep
    python benchmarks/analysis.py --only jacobians

Prints tables and writes benchmarks/results/analysis.json (Jacobians, continuation) and
benchmarks/results/viability.json (the sweep; not with ``--quick``).

* Region of attraction (``--only roa``; benchmarks/viability.py does the measuring, so
  that it can run itself again in a child process with the Python loop selected): the
  strides per second per core of a 100 x 100 grid, 8 strides each, for the exact model
  through the C phase driver and through the Python loop and for the improved map, on one
  and two local processes and on a two-worker Dask LocalCluster, with the scaling
  efficiency ``rate(2) / (2 rate(1))`` (the runs of a row: ``--repeat``, the fastest
  counts).

* Jacobian (slipoc.analysis.ReturnMap, dF/d apex and dF/d all four parameters,
  damped leg b = 40 N s/m at apex 1 m, 5 m/s): on ``"exact"`` the exact
  sensitivities through the events (``finite_differences=False``,
  slipoc.sim.running_jacobian) at rtol 1e-13 and at the default 1e-10, against
  central finite differences of the exact stride at rtol 1e-13 in the same run
  (cost ratio and agreement), the same differences at rtol 1e-10 (the noise the
  tight tolerance removes) and with a 4x step (truncation); the analytic maps'
  AD Jacobians, their cost and their distance to the exact one.
* Walking VLO-to-VLO Jacobian (slipoc.analysis.exact_vlo_jacobian, Shahbazi 2017's
  walker, 80 kg, 16 kN/m, VLO 0.97 m at 1.1 m/s, 0.25 rad, stiffness update 17 kN/m):
  the sensitivities through the events against central differences of the exact
  step in the VLO state and the two inputs (2 x 5 steps), both at rtol 1e-13.
* Actuated apex-to-apex Jacobian (slipoc.analysis.exact_actuated_jacobian, Chen 2020's
  hopper of problems/chen2020_fig6_run.toml, apex 1.02 m at 4.5 m/s, 0.45 rad; u1 and
  u2 held on three 0.07 s pieces of stance, a held swing rate), for each take-off
  condition: the sensitivities against central differences of the plain exact stride
  (``ActuatedSLIP.simulate`` to the next apex) in the apex, the touchdown angle, the six
  held inputs, the swing rate (and T_S when planned), both at rtol 1e-13.
* Continuation (slipoc.analysis.continue_branch): cost per branch point and map
  evaluations per point, on the lossless fixed-energy family along the
  touchdown angle (Seyfarth 2002's runner, 68 deg) and the damped 2-D family
  along the decompression stiffness, on ``"exact"`` (differences and
  sensitivities) and on a map.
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
import slipoc.analysis.returnmap as RM
from slipoc.analysis import PARAMETERS, ReturnMap, continue_branch, fixed_points_at_energy
from slipoc.analysis.floquet import periodic_gait
from slipoc.analysis.region import SEYFARTH_ENERGY

OUT = Path(__file__).resolve().parent / "results"
OUT_ROWS = ("apex_height", "apex_speed", "apex_x", "apex_t", "apex_theta")
DAMPED = slipoc.SLIP(m=80.0, k=20000.0, l0=1.0, b=40.0)
LOSSLESS = slipoc.SLIP(m=80.0, k=20000.0, l0=1.0)
X = (1.0, 5.0)
INPUTS = {"touchdown_angle": 0.38, "decompression_stiffness": 22000.0}


def rel(a, b) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def timed(f, n):
    f()
    t = time.perf_counter()
    for _ in range(n):
        out = f()
    return (time.perf_counter() - t) / n, out


def full(v):
    return np.hstack([v.A, v.P])


def jacobians(n: int) -> dict:
    exact = ReturnMap(DAMPED, "exact", finite_differences=True, **INPUTS)
    t_exact, ref = timed(lambda: exact(X, wrt=PARAMETERS), n)
    t_stride, _ = timed(lambda: exact.next_apex(X), n)
    loose = ReturnMap(DAMPED, "exact", finite_differences=True, **INPUTS)
    loose.leg = DAMPED  # the default rtol 1e-10, as a user's leg has it
    t_loose, v_loose = timed(lambda: loose(X, wrt=PARAMETERS), n)
    step = RM.FD_STEP
    try:
        RM.FD_STEP = 4 * step
        v4 = exact(X, wrt=PARAMETERS)
    finally:
        RM.FD_STEP = step
    sens = ReturnMap(DAMPED, "exact", finite_differences=False, **INPUTS)
    t_sens, v_sens = timed(lambda: sens(X, wrt=PARAMETERS), n)
    sens_loose = ReturnMap(DAMPED, "exact", finite_differences=False, **INPUTS)
    sens_loose.leg = DAMPED
    t_sens_loose, v_sens_loose = timed(lambda: sens_loose(X, wrt=PARAMETERS), n)
    out = {
        "exact_sensitivities_rtol1e-13": {
            "ms": t_sens * 1e3,
            "fd_over_sensitivities": t_exact / t_sens,
            "over_one_stride": t_sens / t_stride,
            "rel_to_fd_rtol1e-13": rel(full(v_sens), full(ref)),
        },
        "exact_sensitivities_rtol1e-10": {
            "ms": t_sens_loose * 1e3,
            "rel_to_fd_rtol1e-13": rel(full(v_sens_loose), full(ref)),
        },
        "exact_fd_rtol1e-13": {
            "ms": t_exact * 1e3,
            "strides": 13,
            "stride_ms": t_stride * 1e3,
            "rel_change_with_4x_step": rel(full(v4), full(ref)),
        },
        "exact_fd_rtol1e-10": {
            "ms": t_loose * 1e3,
            "rel_to_rtol1e-13": rel(full(v_loose), full(ref)),
        },
    }
    for method in ("geyer", "damped", "improved"):
        leg = LOSSLESS if method == "geyer" else DAMPED
        rm = ReturnMap(leg, method, **INPUTS)
        fd = ReturnMap(leg, method, finite_differences=True, **INPUTS)
        t_ad, v = timed(lambda rm=rm: rm(X, wrt=PARAMETERS), n)
        t_fd, w = timed(lambda fd=fd: fd(X, wrt=PARAMETERS), n)
        cols = [0, 1, 2, 3, 5] if method == "geyer" else list(range(6))  # geyer: no b
        out[method] = {
            "ad_ms": t_ad * 1e3,
            "fd_ms": t_fd * 1e3,
            "ad_vs_fd_rel": rel(full(v)[:, cols], full(w)[:, cols]),
            "A_rel_to_exact": rel(v.A, ref.A) if method != "geyer" else None,
        }
    return out


def walking(n: int) -> dict:
    from slipoc.analysis import exact_vlo_jacobian

    walker = slipoc.BSLIP(m=80.0, k=16000.0, l0=1.0, rtol=1e-13, atol=1e-15)
    x = (0.97, 1.1, 0.25)
    kup = 17000.0
    t_sens, sj = timed(lambda: exact_vlo_jacobian(walker, *x, stiffness_update=kup), n)
    t_step, _ = timed(lambda: walker.step(*x, stiffness_update=kup), n)
    # central differences in (vlo_height, vlo_speed, vlo_vertical_speed, theta, k')
    z0 = np.array([*x[:2], 0.0, x[2], kup])

    def vlo(z):
        e = walker.step(z[0], z[1], z[3], vlo_vertical_speed=z[2], stiffness_update=z[4])
        v = e.vlo_next
        return np.array([v.y, v.dx, v.dy])

    def fd():
        cols = []
        for j in range(5):
            h = 2e-6 * max(1.0, abs(z0[j]))
            e = np.zeros(5)
            e[j] = h
            cols.append((vlo(z0 + e) - vlo(z0 - e)) / (2 * h))
        return np.column_stack(cols)

    t_fd, J_fd = timed(fd, n)
    names = ("vlo_height", "vlo_speed", "vlo_vertical_speed", "touchdown_angle", "stiffness_update")
    J = sj.block(("vlo_height", "vlo_speed", "vlo_vertical_speed"), names)
    return {
        "sensitivities_ms": t_sens * 1e3,
        "fd_ms": t_fd * 1e3,
        "step_ms": t_step * 1e3,
        "fd_over_sensitivities": t_fd / t_sens,
        "rel_to_fd": rel(J, J_fd),
    }


def actuated(n: int) -> dict:
    from scipy.interpolate import PPoly

    from slipoc.actuated_slip import FlightState, PolynomialLaw
    from slipoc.analysis import exact_actuated_jacobian

    breaks = np.array([0.0, 0.07, 0.14, 1.0])
    # (apex_height, apex_speed, touchdown_angle, u1 x 3 [m], u2 x 3 [N m], w [rad/s], T_S [s])
    z0 = np.array([1.02, 4.5, 0.45, 0.01, -0.01, 0.015, 20.0, -10.0, 5.0, 0.2, 0.21])
    steps = np.array([1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-2, 1e-2, 1e-2, 1e-5, 1e-6])

    def control(z):
        u1, u2 = (PPoly(z[i : i + 3].reshape(1, 3), breaks) for i in (3, 6))
        return {"stance": PolynomialLaw([u1, u2], time="phase"), "flight": z[9]}

    names = ("apex_height", "apex_speed", "touchdown_angle")
    names += tuple(f"{u}[{i}][0]" for u in ("u1", "u2") for i in range(3)) + ("w[0][0]",)
    out = {}
    for takeoff in ("vertical_force", "axial_force", "planned"):
        leg = slipoc.ActuatedSLIP(80.0, 11000.0, 1.0, takeoff=takeoff, rtol=1e-13, atol=1e-15)
        planned = takeoff == "planned"
        cols = list(range(10)) + ([10] if planned else [])
        ts = z0[10] if planned else None

        def apex(z, ts=ts, leg=leg, planned=planned):
            r = leg.simulate(
                FlightState.apex(z[0], z[1], z[2]), control(z), 10.0, stop_at="apex",
                stance_time=z[10] if planned else ts,
            )  # fmt: skip
            e = r.final
            return np.array([e.y, e.dx, e.x, e.t, e.extra["theta"]])

        def fd(apex=apex, cols=cols):
            J = []
            for j in cols:
                e = np.zeros_like(z0)
                e[j] = steps[j]
                J.append((apex(z0 + e) - apex(z0 - e)) / (2 * steps[j]))
            return np.column_stack(J)

        def sens(leg=leg, ts=ts):
            return exact_actuated_jacobian(leg, *z0[:3], control(z0), stance_time=ts)

        t_sens, sj = timed(sens, n)
        t_fd, J_fd = timed(fd, n)
        t_run, _ = timed(lambda apex=apex: apex(z0), n)
        J = sj.block(OUT_ROWS, names + (("stance_time",) if planned else ()))
        out[takeoff] = {
            "sensitivities_ms": t_sens * 1e3,
            "fd_ms": t_fd * 1e3,
            "stride_ms": t_run * 1e3,
            "strides": 2 * len(cols),
            "tangents": len(sj.wrt),
            "segments": sj.segments,
            "fd_over_sensitivities": t_fd / t_sens,
            "rel_to_fd": rel(J, J_fd),
        }
    return out


def _branch_cost(rm, parameter, start, points) -> tuple[dict, object]:
    t = time.perf_counter()
    br = continue_branch(rm, parameter, start, max_points=points)
    dt = time.perf_counter() - t
    cost = {
        "points": len(br),
        "ms_per_point": dt / len(br) * 1e3,
        "evaluations_per_point": br.evaluations / len(br),
        "end": br.status,
    }
    return cost, br


def continuations(points: int) -> dict:
    out = {}
    for method, fd, tag in (("exact", True, ""), ("exact", False, "_sensitivities"),
                            ("geyer", False, "")):  # fmt: skip
        rm = ReturnMap(LOSSLESS, method, touchdown_angle=math.radians(22), finite_differences=fd)
        low = fixed_points_at_energy(rm, SEYFARTH_ENERGY)[0]
        cost, br = _branch_cost(rm, "touchdown_angle", low, points)
        cost["fold_alpha0_deg"] = [90 - math.degrees(v) for v in br.fold_values]
        out[f"lossless_touchdown_angle_{method}{tag}"] = cost
    for method in ("exact", "damped"):
        rm, start = periodic_gait(DAMPED, 1.0, 5.0, method)
        cost, _ = _branch_cost(rm, "decompression_stiffness", start, points)
        out[f"damped_decompression_stiffness_{method}"] = cost
    return out


def region_of_attraction_sweep(quick: bool, repeat: int) -> None:
    """The region-of-attraction throughput (benchmarks/viability.py's measurement)."""
    import tempfile

    import viability  # benchmarks/viability.py, beside this script

    if not quick:
        viability.main(["--repeat", str(repeat)])
        return
    # A smoke run must not replace the recorded 100 x 100 table.
    with tempfile.TemporaryDirectory() as tmp:
        viability.main(["--reduced", "--out", str(Path(tmp) / "viability.json")])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument(
        "--only", choices=("jacobians", "roa"), help="one part: Jacobians and continuation, or roa"
    )
    ap.add_argument(
        "--repeat", type=int, default=2, help="runs per row of the sweep; the fastest counts"
    )
    args = ap.parse_args()
    if args.only != "roa":
        jacobians_and_continuation(args.quick)
    if args.only != "jacobians":
        region_of_attraction_sweep(args.quick, args.repeat)


def jacobians_and_continuation(quick: bool) -> None:
    """The Jacobian and continuation tables, and benchmarks/results/analysis.json."""
    n, points = (5, 15) if quick else (30, 60)
    res = {
        "machine": platform.platform(),
        "python": platform.python_version(),
        "quick": quick,
        "jacobian": jacobians(n),
        "walking_jacobian": walking(n),
        "actuated_jacobian": actuated(n),
        "continuation": continuations(points),
    }
    OUT.mkdir(exist_ok=True)
    (OUT / "analysis.json").write_text(json.dumps(res, indent=2) + "\n")
    j = res["jacobian"]
    print("Jacobian dF/d(apex, touchdown_angle, k, b, k_d) at apex (1 m, 5 m/s), b = 40 N s/m")
    sv, sl = j["exact_sensitivities_rtol1e-13"], j["exact_sensitivities_rtol1e-10"]
    print(
        f"  exact, sensitivities at rtol 1e-13: {sv['ms']:.2f} ms "
        f"({sv['over_one_stride']:.1f} strides' time; FD / sensitivities = "
        f"{sv['fd_over_sensitivities']:.1f}x); differs from FD by {sv['rel_to_fd_rtol1e-13']:.1e}"
    )
    print(
        f"  exact, sensitivities at rtol 1e-10: {sl['ms']:.2f} ms; differs from FD at 1e-13 "
        f"by {sl['rel_to_fd_rtol1e-13']:.1e}"
    )
    e = j["exact_fd_rtol1e-13"]
    print(
        f"  exact, FD at rtol 1e-13: {e['ms']:.2f} ms ({e['strides']} strides of "
        f"{e['stride_ms']:.3f} ms); 4x step changes it by {e['rel_change_with_4x_step']:.1e}"
    )
    lo = j["exact_fd_rtol1e-10"]
    print(f"  exact, FD at rtol 1e-10: {lo['ms']:.2f} ms; differs by {lo['rel_to_rtol1e-13']:.1e}")
    for m in ("geyer", "damped", "improved"):
        r = j[m]
        vs = "" if r["A_rel_to_exact"] is None else f", A vs exact {r['A_rel_to_exact']:.1e}"
        print(
            f"  {m:9s} AD {r['ad_ms']:.3f} ms, FD {r['fd_ms']:.3f} ms, AD vs FD "
            f"{r['ad_vs_fd_rel']:.1e}{vs}"
        )
    w = res["walking_jacobian"]
    print(
        f"Walking VLO Jacobian at rtol 1e-13: sensitivities {w['sensitivities_ms']:.2f} ms, "
        f"FD (10 steps of {w['step_ms']:.2f} ms) {w['fd_ms']:.2f} ms "
        f"({w['fd_over_sensitivities']:.1f}x); differ by {w['rel_to_fd']:.1e}"
    )
    for takeoff, a in res["actuated_jacobian"].items():
        print(
            f"Actuated stride Jacobian ({takeoff}) at rtol 1e-13: sensitivities "
            f"{a['sensitivities_ms']:.2f} ms ({a['tangents']} tangents, {a['segments']} "
            f"segments), FD ({a['strides']} strides of {a['stride_ms']:.2f} ms) "
            f"{a['fd_ms']:.2f} ms ({a['fd_over_sensitivities']:.1f}x); "
            f"differ by {a['rel_to_fd']:.1e}"
        )
    print("Continuation")
    for name, r in res["continuation"].items():
        print(
            f"  {name:40s} {r['points']:3d} points, {r['ms_per_point']:.1f} ms/point, "
            f"{r['evaluations_per_point']:.1f} evaluations/point"
        )
    print(f"wrote {OUT / 'analysis.json'}")


if __name__ == "__main__":
    main()
