"""Benchmark: region-of-attraction sweeps, locally and on a two-worker Dask LocalCluster.

A fixed-input closed loop (the lossless running SLIP of problems/viability_kernel.toml
at its periodic gait's touchdown angle, ``criterion = "survive"``) run from every
apex of an ``n x n`` grid for 8 strides each (issue 15: 100 x 100), with the
strides on the exact model and on the ``improved`` stance map. For each, in the
same run and under the same load, it times:

* one local process (``workers=1``), the per-core reference;
* two local processes (``workers=2``);
* a ``dask.distributed.LocalCluster`` with two workers of one thread
  (``scheduler=``), the cluster's start-up not counted.

It reports the strides run per second, per second and core, and the scaling
efficiency ``rate(2 workers) / (2 rate(1 worker))``; the regions must agree
cell for cell between the backends. Prints a table and writes
``benchmarks/results/viability.json`` with the machine and the load average.

Usage: ``python benchmarks/viability.py [--reduced] [--n N]`` (``--reduced``: a
20 x 20 grid, the smoke run).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import time

import numpy as np

import slipoc
from slipoc.viability import region_of_attraction

HERE = pathlib.Path(__file__).resolve().parent
N_STRIDES = 8


def _run(leg, ys, vs, th, plant, **backend):
    t0 = time.perf_counter()
    roa = region_of_attraction(
        leg,
        ys,
        vs,
        n_strides=N_STRIDES,
        criterion="survive",
        touchdown_angle=th,
        plant=plant,
        chunk_size=100,
        progress=False,
        **backend,
    )
    wall = time.perf_counter() - t0
    strides = int(np.sum(roa.columns["strides"]))
    # A failed stride was run too: count it, so both backends count the same work.
    strides += int(np.sum(roa.columns["status"] != "ok"))
    return roa, wall, strides


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reduced", action="store_true", help="a 20 x 20 grid (smoke run)")
    ap.add_argument("--n", type=int, default=100, help="grid points per axis")
    ap.add_argument("--out", default=str(HERE / "results" / "viability.json"))
    args = ap.parse_args(argv)
    n = 20 if args.reduced else args.n

    from distributed import Client, LocalCluster

    leg = slipoc.SLIP(m=80.0, k=8200.0, l0=1.0, b=0.0)
    th = leg.periodic_gait(1.0, 5.0, method="exact").inputs["touchdown_angle"]
    ys, vs = np.linspace(0.9, 1.6, n), np.linspace(3.0, 7.0, n)
    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    client = Client(cluster)
    client.run(lambda: __import__("slipoc.viability"))  # import on the workers, untimed
    rows = []
    try:
        for plant in ("exact", "improved"):
            _run(leg, ys[:2], vs[:2], th, plant, workers=1)  # build the Functions, untimed
            ref = None
            for label, cores, backend in (
                ("local, 1 process", 1, {"workers": 1}),
                ("local, 2 processes", 2, {"workers": 2}),
                ("LocalCluster, 2 workers", 2, {"scheduler": client}),
            ):
                roa, wall, strides = _run(leg, ys, vs, th, plant, **backend)
                if ref is None:
                    ref = roa
                agree = bool(np.array_equal(roa.inside, ref.inside))
                rows.append(
                    {
                        "plant": plant,
                        "backend": label,
                        "cores": cores,
                        "grid": f"{n}x{n}",
                        "strides": strides,
                        "wall_s": wall,
                        "strides_per_s": strides / wall,
                        "strides_per_s_per_core": strides / wall / cores,
                        "inside_fraction": roa.fraction,
                        "agrees_with_1_process": agree,
                    }
                )
            one = rows[-3]["strides_per_s"]
            for r in rows[-2:]:
                r["scaling_efficiency"] = r["strides_per_s"] / (2 * one)
    finally:
        client.close()
        cluster.close()
    print(
        f"{'plant':9} {'backend':25} {'strides':>8} {'wall [s]':>9} {'strides/s/core':>15} "
        f"{'efficiency':>10} agree"
    )
    for r in rows:
        eff = r.get("scaling_efficiency")
        print(
            f"{r['plant']:9} {r['backend']:25} {r['strides']:8d} {r['wall_s']:9.2f} "
            f"{r['strides_per_s_per_core']:15.0f} {'' if eff is None else f'{eff:10.2f}':>10} "
            f"{r['agrees_with_1_process']}"
        )
    doc = {
        "benchmark": "viability",
        "grid": f"{n}x{n}",
        "n_strides": N_STRIDES,
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count()},
        "load_average": os.getloadavg(),
        "rows": rows,
    }
    pathlib.Path(args.out).write_text(json.dumps(doc, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
