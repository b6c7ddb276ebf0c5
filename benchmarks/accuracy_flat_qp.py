"""Accuracy: the flat stance QP's optimum against the full NLP on the exact dynamics.

    python benchmarks/accuracy_flat_qp.py            # table on stdout, JSON in benchmarks/results/
    python benchmarks/accuracy_flat_qp.py --quick    # the nominal touchdown and two others

Chen 2020's stance QP (14) approximates two things: the flat outputs are degree-N
polynomials and the input limits are linearised (slipoc.ocp.flat_qp). On the
touchdowns of Chen 2020 s.IV (the neutral angle of the 4.5 m/s hop +- 0.1 rad,
speeds +- 20 %), slipoc.ocp.flat_qp_nlp solves the same stance problem without
either (exact dynamics Chen 2020 (1), piecewise-linear inputs on 80 intervals, exact
limits) and both optima are measured by one rule (the trapezoid on 400 intervals of
the horizon, the NLP's trajectory integrated independently). Columns: the cost gap
(QP over NLP - 1), the take-off flat-state difference, and the input peaks against the
limits |u1| <= 0.1 m, |u2| <= 400 N m (the QP's true inputs by flatness, Chen 2020 (8),
on 801 points).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import platform

import numpy as np

from slipoc.control.flat import CHEN2020, chen2020_touchdown, desired_takeoff
from slipoc.ocp.flat_qp import StanceQP
from slipoc.ocp.flat_qp_nlp import compare_with_qp
from slipoc.progress import Progress

OUT = pathlib.Path(__file__).resolve().parent / "results"


def cases(quick: bool) -> list[tuple[float, float]]:
    """(speed factor, angle offset [rad]) of the touchdowns."""
    if quick:
        return [(1.0, 0.0), (1.1, 0.05), (0.9, -0.05)]
    return [(s, a) for s in (0.8, 0.9, 1.0, 1.1, 1.2) for a in (-0.1, -0.05, 0.0, 0.05, 0.1)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    c = CHEN2020
    p = (c["m"], c["k"], c["l0"], c["g"])
    y_a, v_a = c["target_apex"]
    qp = StanceQP(p, desired_takeoff(*p, y_a, v_a)[0])
    rows = []
    todo = cases(args.quick)
    with Progress(len(todo), "touchdowns") as bar:
        for speed, angle in todo:
            xs = chen2020_touchdown(y_a, v_a * speed, angle)
            r = compare_with_qp(qp, xs)
            r.update(speed_factor=speed, angle_offset=angle)
            if r["status_qp"] == "ok" and r["status_nlp"] == "ok":
                r["cost_gap"] = r["cost_qp_dense"] / r["cost_nlp_dense"] - 1.0
                r["takeoff_diff"] = float(
                    np.max(np.abs(np.subtract(r["takeoff_qp"], r["takeoff_nlp"])))
                )
            rows.append(r)
            bar.update()
    head = (
        f"{'speed':>6} {'angle':>6} {'QP':>4} {'NLP':>4} {'J_QP':>10} {'J_NLP':>10} "
        f"{'gap %':>7} {'TO diff':>9} {'u1 QP':>7} {'u1 NLP':>7} {'u2 QP':>7} {'u2 NLP':>7}"
    )
    print(head)
    for r in rows:
        ok = "cost_gap" in r
        print(
            f"{r['speed_factor']:6.2f} {r['angle_offset']:6.2f} {r['status_qp'][:4]:>4} "
            f"{r['status_nlp'][:4]:>4} {r['cost_qp_dense']:10.5f} {r['cost_nlp_dense']:10.5f} "
            + (f"{100 * r['cost_gap']:7.2f} {r['takeoff_diff']:9.2e} " if ok else " " * 18)
            + f"{r['peak_u1_qp']:7.4f} {r['peak_u1_nlp']:7.4f} "
            f"{r['peak_u2_qp']:7.1f} {r['peak_u2_nlp']:7.1f}"
        )
    solved = [r for r in rows if "cost_gap" in r]
    gaps = np.array([r["cost_gap"] for r in solved])
    over = [r for r in rows if r["peak_u1_qp"] > 0.1 + 1e-9 or r["peak_u2_qp"] > 400 + 1e-6]
    summary = {
        "cases": len(rows),
        "both_solved": len(solved),
        "cost_gap_median": float(np.median(gaps)) if gaps.size else None,
        "cost_gap_max": float(np.max(gaps)) if gaps.size else None,
        "takeoff_diff_max": max((r["takeoff_diff"] for r in solved), default=None),
        "qp_true_inputs_over_limits": len(over),
    }
    print(
        f"\n{summary['both_solved']}/{summary['cases']} solved by both; the QP's cost is "
        f"{100 * summary['cost_gap_median']:.2f} % above the NLP's (median), "
        f"{100 * summary['cost_gap_max']:.2f} % at most; take-off states within "
        f"{summary['takeoff_diff_max']:.1e}; the QP's true inputs exceed a limit in "
        f"{summary['qp_true_inputs_over_limits']} case(s)."
        if gaps.size
        else "\nno case solved by both"
    )
    OUT.mkdir(exist_ok=True)
    path = OUT / "accuracy_flat_qp.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(
        json.dumps({"machine": platform.platform(), "summary": summary, "rows": rows}, indent=1)
    )
    tmp.replace(path)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
