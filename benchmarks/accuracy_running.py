"""Benchmark: Ankarali 2010 Table 2 and Fig. 2 for the running stance maps, with speed.

On Ankarali 2010's grid (94,248 strides, or ``--reduced`` for CI's 675): the exact
strides (slipoc's simulator on all cores) against the ``"geyer"``,
``"damped"`` and ``"improved"`` apex-to-apex maps evaluated in one batch.
Percentage errors ``PE = 100 |true - approx| / |true|`` (vectors: 2-norms) of

* liftoff position (x, y), * total energy at liftoff (spring included),
* apex height, * apex position (horizontal, x), * liftoff velocity (dx, dy),
* stance time,

with positions measured from the stride's starting apex (x = 0), the frame in
which Ankarali 2010's Table 2 is reproduced best (seeds/README.md). Strides are
counted where the exact stride completes (status "ok") and the map gives a
finite prediction. Prints the table beside the seed's figures, writes
``benchmarks/results/accuracy_running.json`` and ``accuracy_running_fig2.png``.

Status confusion in the same run (``confusion.py``): how often each map calls
a stride failed that the exact model completes, and the reverse.

Speed in the same run: per-stride cost of scipy ``solve_ivp`` (DOP853, events,
rtol 1e-10, atol 1e-12), slipoc's exact simulator, and each map through a
plain call, the single-call buffer path, and batched (``Function.map``),
interpreted and compiled.

Usage: ``python benchmarks/accuracy_running.py [--reduced] [--workers W]``
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))

from confusion import confusion, print_confusion  # noqa: E402
from oracles import cartesian_stride  # noqa: E402

import slipoc  # noqa: E402
from slipoc.codegen import FastCall, compile_function  # noqa: E402
from slipoc.grids import ankarali2010_grid  # noqa: E402
from slipoc.maps.running import apex_to_apex  # noqa: E402
from slipoc.rows import stride_row  # noqa: E402
from slipoc.sim.sweep import sweep  # noqa: E402

METHODS = ("geyer", "damped", "improved")
QUANTITIES = (
    "liftoff pos.",
    "total energy",
    "apex height",
    "apex pos.",
    "liftoff vel.",
    "stance time",
)
#: Ankarali 2010 Table 2: (mean, std, max) in percent.
SEED = {
    "geyer": [
        (3.25, 3.00, 21.37),
        (22.90, 20.49, 102.95),
        (29.79, 28.05, 170.07),
        (37.92, 34.23, 170.78),
        (45.52, 46.74, 291.20),
        (9.28, 8.35, 41.50),
    ],
    "damped": [
        (0.36, 0.44, 4.58),
        (0.05, 0.08, 1.44),
        (0.11, 0.36, 16.36),
        (0.28, 0.84, 29.26),
        (0.66, 1.98, 61.23),
        (0.20, 0.28, 3.23),
    ],
}


def _vectors(cases):
    """``params`` and ``inputs`` (slipoc.models.running.RunningParams, StrideInputs) of the
    cases, one column a case: k_d = k, r_lo = l0, flat ground, collapse at 0.05 l0."""
    n = len(cases["k"])
    params = np.vstack(
        [cases["m"], cases["k"], cases["l0"], cases["b"], cases["g"], 0.05 * cases["l0"]]
    )
    return params, np.vstack([cases["touchdown_angle"], cases["k"], cases["l0"], np.zeros(n)])


def map_predictions(method, cases):
    n = len(cases["k"])
    params, inputs = _vectors(cases)
    f = compile_function(apex_to_apex(method).map(n, "serial"))
    out = f(cases["apex_height"], cases["apex_speed"], params, inputs)
    names = apex_to_apex(method).name_out()
    return {k: np.array(v) for k, v in zip(names, out, strict=True)}


def map_statuses(method, cases):
    """Each case's status from the map's own classifier (``SLIP.stride(method=...)``)."""
    return np.array(
        [
            slipoc.SLIP(cases["m"][i], cases["k"][i], cases["l0"][i], cases["b"][i], cases["g"][i])
            .stride(
                cases["apex_height"][i],
                cases["apex_speed"][i],
                cases["touchdown_angle"][i],
                method=method,
            )
            .status
            for i in range(len(cases["k"]))
        ],
        dtype=object,
    )


def percentage_errors(rows, pred):
    lo, ap = pred["liftoff"], pred["apex"]

    def pe(true, approx):
        true = np.atleast_2d(true)
        approx = np.atleast_2d(approx)
        return 100 * np.linalg.norm(true - approx, axis=0) / np.linalg.norm(true, axis=0)

    return np.vstack(
        [
            pe(np.vstack([rows["liftoff_x"], rows["liftoff_y"]]), lo[1:3]),
            pe(rows["E_lo"], pred["E_lo"]),
            pe(rows["apex_y"], ap[2]),
            pe(rows["apex_x"], ap[1]),
            pe(np.vstack([rows["liftoff_dx"], rows["liftoff_dy"]]), lo[3:5]),
            pe(rows["stance_time"], lo[0] - pred["touchdown"][0]),
        ]
    )


def speed(cases, rows, n_sample=200):
    rng = np.random.default_rng(7)
    idx = rng.choice(np.flatnonzero(rows["status"] == "ok"), n_sample, replace=False)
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
        for i in idx
    ]
    out = {}
    t0 = time.perf_counter()
    for c in legs:
        cartesian_stride(*c, rtol=1e-10, atol=1e-12)
    out["solve_ivp DOP853"] = (time.perf_counter() - t0) / len(legs)
    t0 = time.perf_counter()
    for c in legs:
        slipoc.SLIP(*c[:5]).stride(*c[5:])
    out["slipoc exact"] = (time.perf_counter() - t0) / len(legs)
    n = len(cases["k"])
    params, inputs = _vectors(cases)
    args1 = [
        legs[0][5],
        legs[0][6],
        [legs[0][0], legs[0][1], legs[0][2], legs[0][3], legs[0][4], 0.05],
        [legs[0][7], legs[0][1], 1.0, 0.0],
    ]
    for method in METHODS:
        f = apex_to_apex(method)
        reps = 300
        t0 = time.perf_counter()
        for _ in range(reps):
            f(*args1)
        out[f"{method} plain call"] = (time.perf_counter() - t0) / reps
        for tag, g in (("interpreted", f), ("compiled", compile_function(f))):
            fc = FastCall(g)
            reps = 3000
            t0 = time.perf_counter()
            for _ in range(reps):
                fc(*args1)
            out[f"{method} buffer {tag}"] = (time.perf_counter() - t0) / reps
        for tag, g in (
            ("interpreted", f.map(n, "serial")),
            ("compiled", compile_function(f.map(n, "serial"))),
        ):
            a = (cases["apex_height"], cases["apex_speed"], params, inputs)
            g(*a)
            t0 = time.perf_counter()
            g(*a)
            out[f"{method} batched {tag}"] = (time.perf_counter() - t0) / n
    return out


def figure(cases, ok, errs, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    zetas = np.unique(cases["zeta0"])
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, q, title in ((axes[0], 3, "apex position"), (axes[1], 1, "total energy")):
        for j, method in enumerate(METHODS):
            mean = [np.nanmean(errs[method][q][ok & (cases["zeta0"] == z)]) for z in zetas]
            std = [np.nanstd(errs[method][q][ok & (cases["zeta0"] == z)]) for z in zetas]
            # One-sided bars: on a log axis "mean - sd" is often negative.
            ax.errorbar(
                zetas + 0.006 * (j - 1),
                mean,
                yerr=[np.zeros(len(std)), std],
                marker="o",
                capsize=3,
                label=method,
            )
        ax.set_yscale("log")
        ax.set_xlabel("damping ratio zeta0")
        ax.set_ylabel(f"PE of {title} [%]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.suptitle("Ankarali 2010 Fig. 2: mean prediction error against damping (bars: 1 sd)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reduced", action="store_true")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", default=str(HERE / "results" / "accuracy_running.json"))
    ap.add_argument("--no-speed", action="store_true")
    args = ap.parse_args(argv)
    cases = ankarali2010_grid(reduced=args.reduced, workers=args.workers)
    rows = sweep(
        stride_row,
        cases,
        workers=args.workers,
        chunk_size=1000,
        unit="strides",
        progress=not args.reduced,
    )
    ok_exact = rows["status"] == "ok"
    errs, stats, counted = {}, {}, {}
    for method in METHODS:
        pred = map_predictions(method, cases)
        e = percentage_errors(rows, pred)
        finite = np.all(np.isfinite(e), axis=0)
        ok = ok_exact & finite & (pred["flags"][1] > 0)
        errs[method] = e
        counted[method] = int(ok.sum())
        stats[method] = {
            q: {
                "mean": float(np.mean(e[i][ok])),
                "std": float(np.std(e[i][ok])),
                "max": float(np.max(e[i][ok])),
            }
            for i, q in enumerate(QUANTITIES)
        }
        if method == "damped":
            stats[method]["energy_correction_failed"] = int(
                np.sum(ok_exact & (pred["flags"][2] == 0))
            )
    ok_all = ok_exact & np.all([np.all(np.isfinite(errs[m]), axis=0) for m in METHODS], axis=0)
    print(
        f"\nseed000 Table 2 on {len(rows['status'])} strides "
        f"({int(ok_exact.sum())} exact strides complete; counted per method: {counted})"
    )
    cols = [
        c for m in METHODS for c in ([(m, "ours"), (m, "seed")] if m in SEED else [(m, "ours")])
    ]
    print(f"{'mean +- sd (max), %':<15}" + "".join(f"{m + ' ' + w:>23}" for m, w in cols))
    for i, q in enumerate(QUANTITIES):
        line = f"{q:<15}"
        for m, who in cols:
            mean, sd, mx = (
                (stats[m][q]["mean"], stats[m][q]["std"], stats[m][q]["max"])
                if who == "ours"
                else SEED[m][i]
            )
            line += f"{mean:>8.2f} +-{sd:>5.2f} ({mx:6.2f})"
        print(line)
    print(
        f"damped map: energy correction without real solution in "
        f"{stats['damped']['energy_correction_failed']} strides (uncorrected there)"
    )
    statuses = {m: confusion(rows["status"], map_statuses(m, cases)) for m in METHODS}
    print_confusion(statuses)
    fig_path = pathlib.Path(args.out).with_name("accuracy_running_fig2.png")
    fig_path.parent.mkdir(parents=True, exist_ok=True)
    figure(cases, ok_all, errs, fig_path)
    result = {
        "strides": len(rows["status"]),
        "exact_ok": int(ok_exact.sum()),
        "counted": counted,
        "stats": stats,
        "seed": SEED,
        "reduced": args.reduced,
        "status_confusion": statuses,
        "figure": str(fig_path.name),
    }
    if not args.no_speed:
        sp = speed(cases, rows)
        result["speed_s_per_stride"] = sp
        base = sp["solve_ivp DOP853"]
        print(f"\n{'per-stride cost':<32}{'us':>10}{'vs solve_ivp':>14}{'vs exact':>10}")
        for k, v in sp.items():
            print(f"{k:<32}{1e6 * v:>10.3f}{base / v:>13.0f}x{sp['slipoc exact'] / v:>9.0f}x")
    pathlib.Path(args.out).write_text(json.dumps(result, indent=1))
    return result


if __name__ == "__main__":
    main()
