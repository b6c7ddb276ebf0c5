"""Benchmark: region-of-attraction sweeps, locally and on a two-worker Dask LocalCluster.

A fixed-input closed loop (the lossless running SLIP of problems/viability_kernel.toml
at its periodic gait's touchdown angle, ``criterion = "survive"``) run from every
apex of an ``n x n`` grid for 8 strides each (issue 15: 100 x 100), with the
strides on three plants: the exact model through the C phase driver (the default),
the exact model through the Python event loop (``SLIPOC_SIM_BACKEND=python``,
slipoc.sim.engine; run in a child process of this one, since the backend is chosen
when a model's engine is built, and the child's LocalCluster workers inherit it),
and the ``improved`` stance map. For each, in the same run and under the same load,
it times:

* one local process (``workers=1``), the per-core reference;
* two local processes (``workers=2``);
* a ``dask.distributed.LocalCluster`` with two workers of one thread
  (``scheduler=``), the cluster's start-up not counted.

It reports the strides run per second, per second and core, and the scaling
efficiency ``rate(2 workers) / (2 rate(1 worker))``; the regions must agree
cell for cell between the backends. Prints a table and writes
``benchmarks/results/viability.json`` with the machine and the load average.

Usage: ``python benchmarks/viability.py [--reduced] [--n N] [--repeat R]`` (``--reduced``: a
20 x 20 grid, the smoke run; ``--repeat``: the fastest of R runs per row, the others
recorded too, for a shared machine). ``--plants`` picks among ``exact``, ``exact-python``
and ``improved`` (all three by default).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import subprocess
import sys
import tempfile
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


#: The plants: (label, the stride method, the exact model's backend or None).
PLANTS = {
    "exact": ("exact", "c"),
    "exact-python": ("exact", "python"),
    "improved": ("improved", None),
}


def _backend_is(plant: str) -> bool:
    """Whether this process runs ``plant``'s backend (the environment picks the exact one)."""
    want = PLANTS[plant][1]
    return want is None or (os.environ.get("SLIPOC_SIM_BACKEND") == "python") == (want == "python")


def _measure(plants, n, repeat=1):
    """The rows of ``plants`` in this process (and its cluster), all of the same backend."""
    from distributed import Client, LocalCluster

    leg = slipoc.SLIP(m=80.0, k=8200.0, l0=1.0, b=0.0)
    th = leg.periodic_gait(1.0, 5.0, method="exact").inputs["touchdown_angle"]
    ys, vs = np.linspace(0.9, 1.6, n), np.linspace(3.0, 7.0, n)
    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    client = Client(cluster)
    client.run(lambda: __import__("slipoc.viability"))  # import on the workers, untimed
    rows, regions = [], {}
    try:
        for plant in plants:
            method = PLANTS[plant][0]
            _run(leg, ys[:2], vs[:2], th, method, workers=1)  # build the Functions, untimed
            ref = None
            for label, cores, backend in (
                ("local, 1 process", 1, {"workers": 1}),
                ("local, 2 processes", 2, {"workers": 2}),
                ("LocalCluster, 2 workers", 2, {"scheduler": client}),
            ):
                # The best of `repeat` runs: on a shared machine the others' load only slows.
                walls = []
                for _ in range(repeat):
                    roa, wall, strides = _run(leg, ys, vs, th, method, **backend)
                    walls.append(wall)
                wall = min(walls)
                if ref is None:
                    ref = roa
                    regions[plant] = roa.inside.tolist()
                agree = bool(np.array_equal(roa.inside, ref.inside))
                rows.append(
                    {
                        "plant": plant,
                        "backend": label,
                        "cores": cores,
                        "grid": f"{n}x{n}",
                        "strides": strides,
                        "wall_s": wall,
                        "wall_s_runs": walls,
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
    return rows, regions


def _in_child(plants, n, repeat):
    """``_measure`` in a child process with the Python loop selected (SLIPOC_SIM_BACKEND)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / "rows.json"
        env = {**os.environ, "SLIPOC_SIM_BACKEND": "python"}
        cmd = [sys.executable, __file__, "--n", str(n), "--repeat", str(repeat)]
        cmd += ["--plants", *plants, "--rows", str(out)]
        subprocess.run(cmd, env=env, check=True)
        doc = json.loads(out.read_text())
    return doc["rows"], doc["regions"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reduced", action="store_true", help="a 20 x 20 grid (smoke run)")
    ap.add_argument("--n", type=int, default=100, help="grid points per axis")
    ap.add_argument("--plants", nargs="+", choices=list(PLANTS), default=list(PLANTS))
    ap.add_argument("--repeat", type=int, default=1, help="runs per row; the fastest counts")
    ap.add_argument("--out", default=str(HERE / "results" / "viability.json"))
    ap.add_argument("--rows", help=argparse.SUPPRESS)  # a child's rows, for its parent
    args = ap.parse_args(argv)
    n = 20 if args.reduced else args.n
    load_start = os.getloadavg()  # the machine is shared: the load says what the rates mean
    if args.rows:  # the child of _in_child: measure and hand the rows back
        rows, regions = _measure(args.plants, n, args.repeat)
        pathlib.Path(args.rows).write_text(json.dumps({"rows": rows, "regions": regions}))
        return
    here = [p for p in args.plants if _backend_is(p)]
    rows, regions = _measure(here, n, args.repeat) if here else ([], {})
    there = [p for p in args.plants if p not in here]
    if there:
        more, more_regions = _in_child(there, n, args.repeat)
        rows, regions = rows + more, {**regions, **more_regions}
    order = {p: i for i, p in enumerate(args.plants)}
    rows.sort(key=lambda r: order[r["plant"]])  # stable: the backends keep their order
    if "exact" in regions and "exact-python" in regions:
        c, py = np.array(regions["exact"]), np.array(regions["exact-python"])
        print(f"C driver and Python loop: regions agree on {np.mean(c == py):.2%} of the cells")
    print(
        f"{'plant':13} {'backend':25} {'strides':>8} {'wall [s]':>9} {'strides/s/core':>15} "
        f"{'efficiency':>10} agree"
    )
    for r in rows:
        eff = r.get("scaling_efficiency")
        print(
            f"{r['plant']:13} {r['backend']:25} {r['strides']:8d} {r['wall_s']:9.2f} "
            f"{r['strides_per_s_per_core']:15.0f} {'' if eff is None else f'{eff:10.2f}':>10} "
            f"{r['agrees_with_1_process']}"
        )
    doc = {
        "benchmark": "viability",
        "grid": f"{n}x{n}",
        "n_strides": N_STRIDES,
        "repeat": args.repeat,
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count()},
        "load_average_start": load_start,
        "load_average": os.getloadavg(),
        "rows": rows,
        "regions_agree_c_python": (
            float(np.mean(np.array(regions["exact"]) == np.array(regions["exact-python"])))
            if "exact" in regions and "exact-python" in regions
            else None
        ),
    }
    pathlib.Path(args.out).write_text(json.dumps(doc, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
