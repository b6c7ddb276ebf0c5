"""Receding horizon against deadbeat on the same disturbed runs of the exact model.

    python benchmarks/receding_horizon.py            # 5 seeds x 20 strides per scenario
    python benchmarks/receding_horizon.py --quick    # 2 seeds x 10 strides

Prints a table and writes benchmarks/results/receding_horizon.json and
receding_horizon.png.

The leg is Ankarali 2010's normalised damped SLIP (m = 1 kg, k = 1500 N/m, l0 = 1 m,
zeta0 = 0.1), from the apex (1.5 m, 2.5 m/s) to the target (1.6 m, 3.0 m/s).
Controllers, each through slipoc.closed_loop.run_closed_loop on the exact model:

* ``deadbeat``: DeadbeatController on the damped map (Ankarali 2010 s.5.2) via
  the Deadbeat adapter;
* ``rh3``: RecedingHorizon, N = 3 damped-map strides, no offset estimate;
* ``rh3_offset``: the same with the offset estimate (gain 0.5).

Scenarios (the same disturbance objects for every controller, noise seeded):
nominal; pushes of +0.5 m/s at apex 5 and -0.5 m/s at apex 10; a push of -2 m/s at
apex 5 (the deadbeat inverse saturates); a plant 5 %
stiffer and 30 % more damped than the plan; uniform noise (+-5 mm, +-0.05 m/s);
a terrain of 5-8 cm steps known 2 m ahead; everything at once. Reported per
controller and scenario: falls, RMS apex error after 3 settling strides, the
decision time (median, p99) and, for the receding horizon, the warm re-solve's
p99 against a cold solve of the same problem at the same apex (the forward
guess, zero multipliers; the guess's own time reported apart), in the same run.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
from pathlib import Path

import numpy as np

import slipoc
from slipoc.closed_loop import (
    ApexPush,
    Deadbeat,
    MeasurementNoise,
    ParameterMismatch,
    RecedingHorizon,
    TerrainPreview,
    run_closed_loop,
    summary,
)
from slipoc.ocp.gait import Steps

OUT = Path(__file__).resolve().parent / "results"
LEG = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0, b=0.1 * 2 * 1500.0**0.5)
START, TARGET, SETTLE = (1.5, 2.5), (1.6, 3.0), 3


def terrain() -> Steps:
    x, segs, h = 2.0, [(-5.0, 2.0, 0.0)], 0.0
    rng = np.random.default_rng(11)
    while x < 120:
        h = float(np.clip(h + rng.choice([-1, 1]) * rng.uniform(0.05, 0.08), -0.2, 0.2))
        segs.append((x, x + 4.0, h))
        x += 4.0
    return Steps(segs)


def scenarios(seed: int) -> dict:
    noise = MeasurementNoise(height=0.005, speed=0.05, seed=seed)
    return {
        "nominal": [],
        "push": [ApexPush({5: 0.5, 10: -0.5})],
        "big_push": [ApexPush({5: -2.0})],
        "mismatch": [ParameterMismatch(k=1.05, b=1.3)],
        "noise": [noise],
        "terrain": [TerrainPreview(terrain(), 2.0)],
        "all": [
            ApexPush({5: 0.5, 10: -0.5}),
            ParameterMismatch(k=1.05, b=1.3),
            TerrainPreview(terrain(), 2.0),
            MeasurementNoise(height=0.005, speed=0.05, seed=seed),
        ],
    }


def controllers() -> dict:
    return {
        "deadbeat": (Deadbeat(LEG, "damped"), 1),
        "rh3": (RecedingHorizon(LEG, horizon=3, compare_cold=True), 3),
        "rh3_offset": (RecedingHorizon(LEG, horizon=3, offset_gain=0.5, compare_cold=True), 3),
    }


def pct(a, q):
    a = np.asarray([v for v in a if v is not None])
    return float(np.percentile(a, q) * 1e3) if a.size else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    seeds, n = (2, 10) if args.quick else (5, 20)
    ctl = controllers()
    rows = []
    for name, (c, look) in ctl.items():
        for sc in scenarios(0):
            res, dec_t, warm, cold, cold_start = [], [], [], [], []
            for s in range(seeds if sc in ("noise", "all") else 1):
                cl = run_closed_loop(
                    LEG, c, START, TARGET, n, disturbances=scenarios(s)[sc], lookahead=look
                )
                res.append(summary(cl, SETTLE))
                dec_t += list(cl.decision_times())
                for d in cl.decisions:
                    if d.info.get("warm"):
                        warm.append(d.info["solve_s"])
                    if "cold_solve_s" in d.info:
                        cold.append(d.info["cold_solve_s"])
                        cold_start.append(d.info["cold_s"])
            rows.append(
                {
                    "controller": name,
                    "scenario": sc,
                    "runs": len(res),
                    "falls": sum(r["fell"] for r in res),
                    "not_ok_decisions": sum(
                        v for r in res for k, v in r["statuses"].items() if k != "ok"
                    ),
                    "rms_y_mm": 1e3 * float(np.nanmean([r["rms_error_y"] for r in res])),
                    "rms_dx_mm_s": 1e3 * float(np.nanmean([r["rms_error_dx"] for r in res])),
                    "decision_median_ms": pct(dec_t, 50),
                    "decision_p99_ms": pct(dec_t, 99),
                    "warm_p99_ms": pct(warm, 99),
                    "cold_p99_ms": pct(cold, 99),
                    "cold_with_guess_p99_ms": pct(cold_start, 99),
                }
            )
    keys = list(rows[0])
    fmt = "{:<11} {:<9} {:>4} {:>5} {:>6} {:>8} {:>11} {:>8} {:>8} {:>8} {:>8} {:>10}"
    print(fmt.format(*[k[:11] for k in keys]))
    for r in rows:
        print(
            fmt.format(
                *[
                    ("-" if v is None else f"{v:.3g}" if isinstance(v, float) else v)
                    for v in r.values()
                ]
            )
        )
    OUT.mkdir(exist_ok=True)
    doc = {
        "machine": {
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "load_average": list(os.getloadavg()),
        },
        "settings": {
            "leg": repr(LEG),
            "start": START,
            "target": TARGET,
            "strides": n,
            "seeds": seeds,
            "settle": SETTLE,
            "quick": args.quick,
        },
        "rows": rows,
    }
    (OUT / "receding_horizon.json").write_text(json.dumps(doc, indent=1))
    figure(rows)


def figure(rows) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scen = list(dict.fromkeys(r["scenario"] for r in rows))
    names = list(dict.fromkeys(r["controller"] for r in rows))
    fig, axs = plt.subplots(1, 2, figsize=(9, 3.4), constrained_layout=True)
    w = 0.8 / len(names)
    for j, name in enumerate(names):
        sel = [
            next(r for r in rows if r["controller"] == name and r["scenario"] == s) for s in scen
        ]
        x = np.arange(len(scen)) + j * w
        axs[0].bar(x, [r["rms_y_mm"] for r in sel], w, label=name)
        axs[1].bar(x, [r["rms_dx_mm_s"] for r in sel], w, label=name)
    for ax, lab in (
        (axs[0], "RMS apex height error [mm]"),
        (axs[1], "RMS apex speed error [mm/s]"),
    ):
        ax.set_xticks(np.arange(len(scen)) + 0.4 - w / 2, scen, rotation=30, fontsize=8)
        ax.set_ylabel(lab)
    axs[0].legend(fontsize=7)
    fig.suptitle(
        "exact model, closed loop: deadbeat vs receding horizon (N = 3, damped map)", fontsize=9
    )
    fig.savefig(OUT / "receding_horizon.png", dpi=120)


if __name__ == "__main__":
    main()
