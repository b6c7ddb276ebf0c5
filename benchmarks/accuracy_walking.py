"""Benchmark: Shahbazi 2017 Table 2 (UM and PB double-stance maps, UM walking step) and speed.

Sample (Shahbazi 2017 Table 1; m = 80 kg, l_rest = 1 m, g = 9.81, ydot_v = 0):

* base draws ``(y_v, xdot_v, k0)`` uniform in ``[0.85, 1] x [0.5, 2] x [10, 40] kN/m``
  (seeded); the lower end 0.85 covers ``l_rest sin(alpha)`` for every
  touchdown angle that occurs (alpha >= 58 deg);
* the neutral angle ``alpha_n`` is the steepest symmetric lossless step
  (:meth:`slipoc.BSLIP.neutral_angle`: the mass crosses the feet's midpoint
  with ``ydot = 0``); draws without one (~83%) are dropped (seeds/README.md);
* each remaining base gets the full grid ``alpha_rel`` (11 values in [-0.15,
  0.15]) x ``xi0`` (9 values in [0, 0.4]); ``alpha = alpha_n + alpha_rel``,
  i.e. ``theta = theta_n - alpha_rel``; runs with ``y_v < l_rest sin(alpha)``
  are outside Table 1's range and dropped.

Validity (Shahbazi 2017 s.5.1): (i) the exact step completes (status ``ok``: no
fall, backward motion, flight, or passing the fore foot in double stance);
(ii) ``E >= E_min`` with ``E_min = m g l sin(alpha) + k l^2 (1 - sin(alpha))^2 / 2``,
read on the *next* VLO (the condition is about the next touchdown; the
literal "starting VLO" count is reported too).

Errors (58)-(60) at liftoff (double stance, the maps started from the exact
touchdown state) or at the next VLO (whole step, from the VLO); (59)'s
normaliser is the range of the true speed over the column's valid runs.
Lossless columns use the ``xi0 = 0`` runs; the lossy UM column the ``xi0 > 0``
runs; the whole step all valid runs.

Speed, in the same run, on a sample of valid runs: slipoc's exact simulator,
scipy ``solve_ivp`` (DOP853 with events, rtol 1e-10, atol 1e-12), and each
map interpreted (a plain call), batched (``Function.map``), single-call
(``FastCall``, ``Function.buffer``) and, in the full run, compiled to C
(:func:`slipoc.codegen.compile_function`, through ``FastCall``); each time is the
fastest of several passes (the 2-core machine is shared). Newton counts:
the liftoff time of each count against the root of the same residual located by a dense scan and
``brentq`` (also checks that the root found is the first one).

Usage: ``python benchmarks/accuracy_walking.py [--reduced] [--workers W]``
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pathlib
import platform
import sys
import time

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import slipoc
from slipoc.codegen import FastCall, compilation_enabled, compile_function
from slipoc.maps import walking as WM
from slipoc.maps import walking_pb as PB
from slipoc.maps import walking_um as UM
from slipoc.rows import step_row
from slipoc.sim.sweep import sweep

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from confusion import confusion, print_confusion  # noqa: E402

M, L0, G = 80.0, 1.0, 9.81
SEED_TABLE2 = {  # Shahbazi 2017 Table 2: (mean, sd, max) per column and measure
    "ds_lossless_pb": {"e_p": (0.17, 0.78, 22.36), "e_pdot": (0.61, 1.09, 35.15), "e_E": (0, 0, 0)},
    "ds_lossless_um": {"e_p": (0.27, 0.37, 13.21), "e_pdot": (0.83, 1.39, 31.17), "e_E": (0, 0, 0)},
    "ds_lossy_um": {
        "e_p": (0.47, 0.58, 13.21),
        "e_pdot": (1.56, 1.79, 28.45),
        "e_E": (2.92, 1.50, 11.97),
    },
    "step_um": {
        "e_p": (0.71, 0.67, 17.59),
        "e_pdot": (1.05, 1.62, 22.86),
        "e_E": (0.06, 0.10, 8.85),
    },
}
SEED_COUNTS = {"valid_i": 70117, "valid_i_ii": 55593}


def map_statuses(method, cases, mask):
    """Each selected case's status from the map's own classifier (``BSLIP.step``)."""
    idx = np.flatnonzero(mask)
    return np.array(
        [
            slipoc.BSLIP(M, cases["k"][i], L0, cases["b"][i], G)
            .step(
                cases["vlo_height"][i],
                cases["vlo_speed"][i],
                cases["touchdown_angle"][i],
                method=method,
            )
            .status
            for i in idx
        ],
        dtype=object,
    )


def neutral_row(case):
    """Sweep row: the steepest lossless neutral angle of one base draw."""
    w = slipoc.BSLIP(M, case["k"], L0)
    return {"theta_n": w.neutral_angle(case["vlo_height"], case["vlo_speed"])}


def build_cases(n_draw, alpha_rel, xi0, workers, cache, seed=20240601):
    rng = np.random.default_rng(seed)
    base = {
        "vlo_height": rng.uniform(0.85, 1.0, n_draw),
        "vlo_speed": rng.uniform(0.5, 2.0, n_draw),
        "k": rng.uniform(10e3, 40e3, n_draw),
    }
    th_n = sweep(
        neutral_row,
        base,
        out=cache / "neutral",
        workers=workers,
        chunk_size=20,
        unit="neutral angles",
    )["theta_n"]
    ok = np.isfinite(th_n)
    idx = np.flatnonzero(ok)
    i, ar, xi = (a.ravel() for a in np.meshgrid(idx, alpha_rel, xi0, indexing="ij"))
    cases = {k: v[i] for k, v in base.items()}
    cases.update(
        theta_n=th_n[i],
        alpha_rel=ar,
        xi0=xi,
        touchdown_angle=th_n[i] - ar,
        m=np.full(i.size, M),
        l0=np.full(i.size, L0),
        g=np.full(i.size, G),
    )
    cases["b"] = 2 * xi * np.sqrt(M * cases["k"])
    inside = cases["vlo_height"] > L0 * np.cos(cases["touchdown_angle"])
    info = {
        "draws": n_draw,
        "with_neutral_angle": int(ok.sum()),
        "grid_runs": int(i.size),
        "outside_table1_range": int((~inside).sum()),
    }
    return {k: v[inside] for k, v in cases.items()}, info


def errors(true, approx, speed_range):
    """Shahbazi 2017 (58)-(60) in percent; ``true``/``approx`` have columns x, y, dx, dy, E."""
    e_p = 100 * np.hypot(true[0] - approx[0], true[1] - approx[1]) / np.hypot(true[0], true[1])
    e_v = 100 * np.hypot(true[2] - approx[2], true[3] - approx[3]) / speed_range
    e_E = 100 * np.abs(true[4] - approx[4]) / true[4]
    return {"e_p": e_p, "e_pdot": e_v, "e_E": e_E}


def summary(err, mask):
    out = {}
    for k, v in err.items():
        v = v[mask]
        bad = int(np.sum(~np.isfinite(v)))
        v = v[np.isfinite(v)]
        out[k] = (float(np.mean(v)), float(np.std(v)), float(np.max(v))) if v.size else (0, 0, 0)
        out[k + "_nonfinite"] = bad
    out["n"] = int(mask.sum())
    return out


def mapped(F, args, n):
    """Evaluate ``F`` on ``n`` columns at once (``Function.map``, serial)."""
    res = F.map(n)(*[np.atleast_2d(a) for a in args])
    return {name: np.array(r) for name, r in zip(F.name_out(), res, strict=True)}


def true_event(rows, name, e_key):
    return np.vstack(
        [rows[f"{name}_x"], rows[f"{name}_y"], rows[f"{name}_dx"], rows[f"{name}_dy"], rows[e_key]]
    )


def run_maps(rows, cases, valid):
    n = valid.size
    p = np.vstack([cases["m"], cases["k"], cases["l0"], cases["b"], cases["g"]])
    s_td = np.vstack(
        [rows["touchdown_x"], rows["touchdown_y"], rows["touchdown_dx"], rows["touchdown_dy"]]
    )
    s_td = np.where(np.isfinite(s_td), s_td, 0.0)
    x_f = np.where(np.isfinite(rows["x_fore"]), rows["x_fore"], 1.0)
    feet = np.vstack([np.zeros(n), x_f])
    params = np.vstack([p, 0.05 * p[2]])  # WalkingParams.NAMES
    ds_args = [s_td, feet, params, cases["k"][None, :]]
    p0 = params.copy()
    p0[3] = 0.0
    ds_args0 = [s_td, feet, p0, cases["k"][None, :]]
    step_args = [  # (vlo, params, inputs): WalkingParams and StepInputs vectors
        np.vstack([cases["vlo_height"], cases["vlo_speed"], np.zeros(n)]),
        params,
        np.vstack([cases["touchdown_angle"], cases["k"]]),
    ]
    maps = {
        "um": (UM.double_stance_function(), ds_args),
        "um_direct": (UM.double_stance_function(False), ds_args),
        "um_w1": (UM.double_stance_function(True, 1.0), ds_args),
        "pb": (PB.double_stance_function(), ds_args0),
        "pb_direct": (PB.double_stance_function(False), ds_args0),
        "step_um": (WM.return_map_function("um"), step_args),
        "step_pb": (WM.return_map_function("pb"), step_args),
    }
    return {k: mapped(F, a, n) for k, (F, a) in maps.items()}


def map_ok(o, step):
    """The map's own verdict (the flags :func:`slipoc.maps.walking.step_result` reads)."""
    if step:
        ok = (o["touchdown_found"][0] > 0) & (o["liftoff_found"][0] > 0) & (o["vlo_found"][0] > 0)
        ok &= (o["hind_loaded"][0] > 0) & (o["fore_loaded"][0] > 0)
        ok &= np.all(np.isfinite(o["s_vlo"]), axis=0) & (o["s_vlo"][2] > 0)
        return ok & (o["s_lo"][0] < o["x_f"][0])
    ok = (o["liftoff_found"][0] > 0) & (o["fore_loaded"][0] > 0)
    return ok & np.all(np.isfinite(o["s_lo"]), axis=0) & (o["s_lo"][2] > 0)


def table(rows, cases, out, valid):
    lossless = valid & (cases["xi0"] == 0)
    lossy = valid & (cases["xi0"] > 0)
    lo = true_event(rows, "liftoff", "E_lo")
    vn = true_event(rows, "vlo_next", "E_v_next")

    def approx(o, s, e):
        return np.vstack([o[s], o[e]])

    def rng(ev, mask):
        sp = np.hypot(ev[2], ev[3])[mask]
        return float(sp.max() - sp.min())

    cols, errs, masks = {}, {}, {}
    spec = {
        "ds_lossless_pb": ("pb", "s_lo", "E_lo", lo, lossless),
        "ds_lossless_um": ("um", "s_lo", "E_lo", lo, lossless),
        "ds_lossy_um": ("um", "s_lo", "E_lo", lo, lossy),
        "step_um": ("step_um", "s_vlo", "E_v_next", vn, valid),
        # ablations: the paper's single-sweep DS map, Shahbazi 2017 (29)'s literal weight, PB step
        "ds_lossless_pb_direct": ("pb_direct", "s_lo", "E_lo", lo, lossless),
        "ds_lossless_um_direct": ("um_direct", "s_lo", "E_lo", lo, lossless),
        "ds_lossy_um_direct": ("um_direct", "s_lo", "E_lo", lo, lossy),
        "ds_lossy_um_w1": ("um_w1", "s_lo", "E_lo", lo, lossy),
        "step_pb_lossless": ("step_pb", "s_vlo", "E_v_next", vn, lossless),
    }
    x_f = rows["x_fore"]
    for name, (key, s, e, ev, mask) in spec.items():
        ok = map_ok(out[key], key.startswith("step"))
        if not key.startswith("step"):
            ok &= out[key]["s_lo"][0] < x_f
        err = errors(ev, approx(out[key], s, e), rng(ev, mask))
        errs[name] = err
        cols[name] = summary(err, mask & ok)
        masks[name] = mask & ok
        cols[name]["map_failed"] = int(np.sum(mask & ~ok))  # valid exact runs the map fails
    return cols, errs, masks


def newton_study(rows, cases, valid, n_cases, counts=(1, 2, 3, 4, 6)):
    """Liftoff-time error of each Newton count against the first root of the same residual."""
    rng = np.random.default_rng(7)
    pick = rng.choice(np.flatnonzero(valid), size=min(n_cases, int(valid.sum())), replace=False)
    out = {}
    for cls, name in ((UM.UMPolar, "um"), (PB.PBPolar, "pb")):
        res_f = UM.residual_function(cls, UM.hind_force, 4)
        s, f, p, ku = ca.SX.sym("s", 4), ca.SX.sym("f", 2), ca.SX.sym("p", 5), ca.SX.sym("ku")
        per = {}
        for nn in counts:
            ex = UM.double_stance_expressions(cls, s, f, p, ku, True, UM.MOMENTUM, nn)
            keys = ("t_lo", "_lo_t0", "_lo_horizon", "_lo_args", "_lo_par", "_x_mid", "residual")
            F = ca.Function("f", [s, f, p, ku], [ex[k] for k in keys], {"cse": True})
            dt, res = [], []
            for i in pick:
                b = 0.0 if name == "pb" else cases["b"][i]
                pv = [M, cases["k"][i], L0, b, G]
                st = [rows[f"touchdown_{a}"][i] for a in ("x", "y", "dx", "dy")]
                t_lo, t0, hz, args, par, xm, r = (
                    np.array(v).ravel() for v in F(st, [0, rows["x_fore"][i]], pv, cases["k"][i])
                )

                def g(
                    t, res_f=res_f, xm=xm, args=args, par=par
                ):  # bound now: used in this iteration
                    return float(res_f(t, xm, args, par)[0])

                ts = np.linspace(0, hz[0], 4001)
                vals = np.array(
                    [
                        float(v)
                        for v in np.array(res_f.map(ts.size)(ts[None, :], xm, args, par)[0]).ravel()
                    ]
                )
                cross = np.flatnonzero((vals[:-1] > 0) & (vals[1:] <= 0))
                if cross.size == 0:
                    continue
                j = cross[0]
                t_star = brentq(g, ts[j], ts[j + 1], xtol=1e-15)
                dt.append(abs(t_lo[0] - t0[0] - t_star))
                res.append(abs(r[0]))
            dt = np.array(dt)
            # A later root than the first (the scan missed a narrow dip below zero) is not
            # a Newton error: count it apart and measure Newton on the others.
            miss = dt > 1e-6 * max(1, nn) if nn >= 3 else dt > 1e-3
            good = dt[~miss] if (~miss).any() else dt
            per[nn] = {
                "n": int(dt.size),
                "max_dt_s": float(good.max()),
                "median_dt_s": float(np.median(good)),
                "max_residual_N": float(max(np.array(res)[~miss]))
                if (~miss).any()
                else float(max(res)),
                "later_root": int(miss.sum()),
            }
        out[name] = per
    return out


# --- speed -----------------------------------------------------------------------------------
def _bslip_field(k, b, feet):
    def f(t, s):
        ax, ay = 0.0, -G
        for xf in feet:
            X = s[0] - xf
            ln = math.hypot(X, s[1])
            F = k * (L0 - ln) - b * (X * s[2] + s[1] * s[3]) / ln
            ax += F * X / ln / M
            ay += F * s[1] / ln / M
        return [s[2], s[3], ax, ay]

    return f


def scipy_double_stance(k, b, s_td, x_f):
    """B-SLIP double stance with solve_ivp (DOP853, events), touchdown -> hind liftoff."""

    def lift(t, s):
        ln = math.hypot(s[0], s[1])
        return k * (L0 - ln) - b * (s[0] * s[2] + s[1] * s[3]) / ln

    lift.terminal, lift.direction = True, -1
    sol = solve_ivp(
        _bslip_field(k, b, (0.0, x_f)),
        (0, 5),
        s_td,
        method="DOP853",
        events=lift,
        rtol=1e-10,
        atol=1e-12,
    )
    return sol.y_events[0][0]


def scipy_step(k, b, y_v, v, theta):
    """One walking step with solve_ivp (DOP853, events), VLO -> VLO."""
    tight = dict(method="DOP853", rtol=1e-10, atol=1e-12)
    y_td = L0 * math.cos(theta)

    def td(t, s):
        return s[1] - y_td

    td.terminal, td.direction = True, -1
    a = solve_ivp(_bslip_field(k, b, (0.0,)), (0, 5), [0, y_v, v, 0], events=td, **tight)
    s_td = a.y_events[0][0]
    x_f = s_td[0] + L0 * math.sin(theta)
    s_lo = scipy_double_stance(k, b, s_td, x_f)

    def vlo(t, s):
        return s[0] - x_f

    vlo.terminal, vlo.direction = True, 1
    c = solve_ivp(_bslip_field(k, b, (x_f,)), (0, 5), s_lo, events=vlo, **tight)
    return c.y_events[0][0]


def _per_call(fn, items, repeat=3):
    """Seconds per call: the fastest of ``repeat`` passes (the machine is shared)."""
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for it in items:
            fn(it)
        best = min(best, time.perf_counter() - t0)
    return best / len(items)


def speed(rows, cases, valid, n, compiled=False):
    rng = np.random.default_rng(11)
    pick = rng.choice(np.flatnonzero(valid), size=min(n, int(valid.sum())), replace=False)
    step_items, ds_items = [], []
    for i in pick:
        k, b = cases["k"][i], cases["b"][i]
        step_items.append(
            (k, b, cases["vlo_height"][i], cases["vlo_speed"][i], cases["touchdown_angle"][i])
        )
        ds_items.append(
            (k, b, [rows[f"touchdown_{a}"][i] for a in ("x", "y", "dx", "dy")], rows["x_fore"][i])
        )
    walkers = {}

    def walker(k, b):
        return walkers.setdefault((k, b), slipoc.BSLIP(M, k, L0, b))

    for it in step_items:
        walker(it[0], it[1])
    t = {"step": {}, "double_stance": {}}
    t["step"]["exact_slipoc"] = _per_call(lambda it: walker(it[0], it[1]).step(*it[2:]), step_items)
    t["step"]["solve_ivp_dop853"] = _per_call(lambda it: scipy_step(*it), step_items)
    t["double_stance"]["exact_slipoc"] = _per_call(
        lambda it: walker(it[0], it[1]).double_stance(it[2], (0.0, it[3])), ds_items
    )
    t["double_stance"]["solve_ivp_dop853"] = _per_call(
        lambda it: scipy_double_stance(it[0], it[1], it[2], it[3]), ds_items
    )
    fns = {
        "step_um": (WM.return_map_function("um"), "step"),
        "step_pb": (WM.return_map_function("pb"), "step"),
        "um": (UM.double_stance_function(), "double_stance"),
        "pb": (PB.double_stance_function(), "double_stance"),
    }
    for name, (F, kind) in fns.items():
        if kind == "step":
            items = [
                (
                    [it[2], it[3], 0.0],
                    [M, it[0], L0, 0.0 if name.endswith("pb") else it[1], G, 0.05 * L0],
                    [it[4], it[0]],
                )
                for it in step_items
            ]
        else:
            items = [
                (
                    it[2],
                    [0.0, it[3]],
                    [M, it[0], L0, 0.0 if name == "pb" else it[1], G, 0.05 * L0],
                    it[0],
                )
                for it in ds_items
            ]
        fc = FastCall(F)
        t[kind][f"{name}_interpreted"] = _per_call(lambda a, F=F: F(*a), items)
        t[kind][f"{name}_fastcall"] = _per_call(lambda a, fc=fc: fc(*a), items, repeat=5)
        if compiled and compilation_enabled():
            t0 = time.perf_counter()
            fcc = FastCall(compile_function(F))
            t.setdefault("compile_s", {})[name] = time.perf_counter() - t0
            t[kind][f"{name}_compiled_fastcall"] = _per_call(
                lambda a, fcc=fcc: fcc(*a), items, repeat=20
            )
        cols = [
            np.column_stack([np.ravel(np.asarray(a[j], dtype=float)) for a in items])
            for j in range(len(items[0]))
        ]
        Fm = F.map(len(items))
        t[kind][f"{name}_batched_map"] = _per_call(lambda c, Fm=Fm: Fm(*c), [cols], repeat=5) / len(
            items
        )
    comp = t.pop("compile_s", {})
    return (
        {kind: {k: v * 1e6 for k, v in d.items()} for kind, d in t.items()},
        int(pick.size),
        comp,
    )


# --- figures ---------------------------------------------------------------------------------
def figures(errs, masks, cases, out, fig_dir):
    """Shahbazi 2017 Figs. 5-8 from the valid runs each map completes (``masks``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def binned(ax, x, ys, labels, mask, edges, xlabel, ylabel):
        centers = 0.5 * (edges[1:] + edges[:-1])
        counts = np.histogram(x[mask], edges)[0]
        for y, lab in zip(ys, labels, strict=True):
            means = [
                np.nanmean(y[mask & (x >= a) & (x < b_)])
                if np.any(mask & (x >= a) & (x < b_))
                else np.nan
                for a, b_ in zip(edges[:-1], edges[1:], strict=True)
            ]
            ax.plot(centers, means, "o-", label=lab)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.legend(loc="upper left")
        ax2 = ax.twinx()
        ax2.bar(centers, counts, width=0.8 * (edges[1] - edges[0]), alpha=0.15, color="k")
        ax2.set_ylabel("valid runs")

    paths = []
    fig, ax = plt.subplots(figsize=(6, 4))
    e_pb, e_um = errs["ds_lossless_pb"], errs["ds_lossless_um"]
    binned(
        ax,
        cases["alpha_rel"],
        [e_pb["e_p"] + e_pb["e_pdot"], e_um["e_p"] + e_um["e_pdot"]],
        ["PB", "UM"],
        masks["ds_lossless_pb"] & masks["ds_lossless_um"],
        np.linspace(-0.165, 0.165, 12),
        "alpha_rel [rad]",
        "mean e_p + e_pdot [%]",
    )
    ax.set_title("Lossless double stance (cf. Shahbazi 2017 Fig. 5)")
    paths.append(fig_dir / "accuracy_walking_fig5.png")
    fig.tight_layout()
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    xi_edges = np.linspace(-0.025, 0.425, 10)
    fig, ax = plt.subplots(figsize=(6, 4))
    e = errs["ds_lossy_um"]
    binned(
        ax,
        cases["xi0"],
        [e["e_p"], e["e_pdot"], e["e_E"]],
        ["e_p", "e_pdot", "e_E"],
        masks["ds_lossy_um"],
        xi_edges,
        "xi0",
        "mean error [%]",
    )
    ax.set_title("Lossy double stance, UM (cf. Shahbazi 2017 Fig. 6)")
    paths.append(fig_dir / "accuracy_walking_fig6.png")
    fig.tight_layout()
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    fig, axs = plt.subplots(1, 2, figsize=(11, 4))
    e = errs["step_um"]
    valid = masks["step_um"]
    binned(axs[0], cases["xi0"], [e["e_p"]], ["e_p"], valid, xi_edges, "xi0", "mean e_p [%]")
    binned(
        axs[1], cases["xi0"], [e["e_pdot"]], ["e_pdot"], valid, xi_edges, "xi0", "mean e_pdot [%]"
    )
    fig.suptitle("VLO return map, UM (cf. Shahbazi 2017 Fig. 7)")
    paths.append(fig_dir / "accuracy_walking_fig7.png")
    fig.tight_layout()
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    comp = (out["step_um"]["r_rest"][0] - out["step_um"]["r_min"][0]) / out["step_um"]["r_rest"][0]
    fig, ax = plt.subplots(figsize=(6, 4))
    ok = valid & np.isfinite(comp)
    hi = np.nanpercentile(comp[ok], 99.5) if ok.any() else 0.1
    binned(
        ax,
        comp,
        [e["e_p"], e["e_pdot"]],
        ["e_p", "e_pdot"],
        ok,
        np.linspace(0, hi, 11),
        "max relative compression (r_rest - r_min)/r_rest",
        "mean error [%]",
    )
    ax.set_title("VLO return map vs compression (cf. Shahbazi 2017 Fig. 8)")
    paths.append(fig_dir / "accuracy_walking_fig8.png")
    fig.tight_layout()
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return [str(p) for p in paths]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reduced", action="store_true", help="CI size (~1%% of the runs)")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", default=str(HERE / "results" / "accuracy_walking.json"))
    ap.add_argument("--fig-dir", default=str(HERE / "results"))
    ap.add_argument(
        "--cache",
        default=None,
        help="folder of the resumable sweeps (results/.sweeps/accuracy_walking*)",
    )
    ap.add_argument("--speed-sample", type=int, default=None)
    ap.add_argument("--newton-sample", type=int, default=None)
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument(
        "--no-compile",
        action="store_true",
        help="skip the compiled-C timings (always skipped with --reduced)",
    )
    args = ap.parse_args(argv)
    red = args.reduced
    n_draw = 150 if red else 4800
    alpha_rel = np.linspace(-0.15, 0.15, 5 if red else 11)
    xi0 = np.linspace(0.0, 0.4, 5 if red else 9)
    cache = pathlib.Path(
        args.cache or HERE / "results" / ".sweeps" / f"accuracy_walking{'_reduced' if red else ''}"
    )
    t_all = time.perf_counter()
    t0 = time.perf_counter()
    cases, info = build_cases(n_draw, alpha_rel, xi0, args.workers, cache)
    t_neutral = time.perf_counter() - t0
    t0 = time.perf_counter()
    rows = sweep(
        step_row,
        cases,
        out=cache / "steps",
        workers=args.workers,
        chunk_size=500,
        unit="exact steps",
    )
    t_exact = time.perf_counter() - t0
    n = rows["status"].size
    ok_i = rows["status"] == "ok"
    valid_next = ok_i & (rows["E_v_next"] >= rows["E_min"])
    valid_start = ok_i & (rows["E_v"] >= rows["E_min"])
    valid = valid_next
    t0 = time.perf_counter()
    out = run_maps(rows, cases, valid)
    t_maps = time.perf_counter() - t0
    cols, errs, masks = table(rows, cases, out, valid)
    newton = newton_study(rows, cases, valid, args.newton_sample or (40 if red else 300))
    spd, n_speed, t_compile = speed(
        rows,
        cases,
        valid,
        args.speed_sample or (30 if red else 200),
        compiled=not args.no_compile and not red,
    )
    fig_dir = pathlib.Path(args.fig_dir)
    fig_dir.mkdir(parents=True, exist_ok=True)
    figs = figures(errs, masks, cases, out, fig_dir)
    statuses = {
        str(s): int(c) for s, c in zip(*np.unique(rows["status"], return_counts=True), strict=True)
    }
    everything, lossless = np.ones(n, dtype=bool), cases["xi0"] == 0
    status_confusion = {
        "um": confusion(rows["status"], map_statuses("um", cases, everything)),
        "pb (lossless)": confusion(rows["status"][lossless], map_statuses("pb", cases, lossless)),
    }
    result = {
        "sample": dict(
            info,
            evaluated_runs=int(n),
            reduced=red,
            alpha_rel=alpha_rel.tolist(),
            xi0=xi0.tolist(),
            y_v=[0.85, 1.0],
            xdot_v=[0.5, 2.0],
            k0=[1e4, 4e4],
        ),
        "counts": {
            "statuses": statuses,
            "valid_i": int(ok_i.sum()),
            "valid_i_ii_next_vlo": int(valid_next.sum()),
            "valid_i_ii_start_vlo": int(valid_start.sum()),
            "valid_lossless": int((valid & (cases["xi0"] == 0)).sum()),
            "valid_lossy": int((valid & (cases["xi0"] > 0)).sum()),
            "Shahbazi 2017": SEED_COUNTS,
        },
        "table2": cols,
        "seed001_table2": SEED_TABLE2,
        "newton": newton,
        "status_confusion": status_confusion,
        "speed_us": spd,
        "speed_sample": n_speed,
        "compile_time_s": t_compile,
        "ratios_exact_over_map": {
            kind: {k: d["exact_slipoc"] / v for k, v in d.items() if k != "exact_slipoc"}
            for kind, d in spd.items()
        },
        "ratios_solve_ivp_over_map": {
            kind: {k: d["solve_ivp_dop853"] / v for k, v in d.items() if k != "solve_ivp_dop853"}
            for kind, d in spd.items()
        },
        "timings_s": {
            "neutral_angles": t_neutral,
            "exact_sweep": t_exact,
            "maps": t_maps,
            "total": time.perf_counter() - t_all,
        },
        "settings": {
            "N_SCAN": UM.N_SCAN,
            "N_NEWTON": UM.N_NEWTON,
            "N_NEWTON_FIRST": UM.N_NEWTON_FIRST,
            "MOMENTUM": UM.MOMENTUM,
            "DS_HORIZON": UM.DS_HORIZON,
            "SS_HORIZON": WM.SS_HORIZON,
        },
        "figures": figs,
        "machine": {
            "python": platform.python_version(),
            "cpu_count": os.cpu_count(),
            "casadi": ca.__version__,
            "slipoc": slipoc.__version__,
        },
    }
    if not args.quiet:
        report(result)
    pathlib.Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    pathlib.Path(args.out).write_text(json.dumps(result, indent=1))
    return result


def report(r):
    c = r["counts"]
    print(
        f"\nseed001 Table 2 sample: {r['sample']['evaluated_runs']} runs "
        f"({r['sample']['with_neutral_angle']}/{r['sample']['draws']} draws with a neutral "
        f"angle; "
        f"{r['sample']['outside_table1_range']} grid runs outside Table 1's y_v range dropped)"
    )
    print(
        f"valid (i) {c['valid_i']} (Shahbazi 2017: 70,117); "
        f"(i)+(ii) next VLO {c['valid_i_ii_next_vlo']}, "
        f"starting VLO {c['valid_i_ii_start_vlo']} (Shahbazi 2017: 55,593); "
        f"statuses {c['statuses']}"
    )
    print(
        f"\n{'column':<24}{'n':>7}  {'measure':<8}{'ours mean/sd/max':>26}"
        f"{'Shahbazi 2017 mean/sd/max':>26}  map failed"
    )
    for name, col in r["table2"].items():
        seed = r["seed001_table2"].get(name)
        for k in ("e_p", "e_pdot", "e_E"):
            ours = "{:7.2f} {:6.2f} {:7.2f}".format(*col[k])
            ref = "{:7.2f} {:6.2f} {:7.2f}".format(*seed[k]) if seed else ""
            print(
                f"{name if k == 'e_p' else '':<24}{col['n'] if k == 'e_p' else '':>7}  "
                f"{k:<8}{ours:>26}{ref:>26}  {col['map_failed'] if k == 'e_p' else ''}"
            )
    print_confusion(r["status_confusion"])
    print("\nNewton steps (final liftoff search) vs the first root by dense scan + brentq:")
    for name, per in r["newton"].items():
        for nn, d in per.items():
            print(
                f"  {name} n_newton={nn}: n={d['n']} max|dt|={d['max_dt_s']:.2e} s "
                f"median={d['median_dt_s']:.2e} s max|residual|={d['max_residual_N']:.2e} N"
                f"  later root (scan missed the first): {d['later_root']}"
            )
    print(
        f"\nspeed (us per evaluation, {r['speed_sample']} valid runs; "
        f"ratios: exact slipoc / this, "
        f"solve_ivp / this):"
    )
    for kind, d in r["speed_us"].items():
        for k, v in d.items():
            r1 = r["ratios_exact_over_map"][kind].get(k)
            r2 = r["ratios_solve_ivp_over_map"][kind].get(k)
            print(
                f"  {kind:<14}{k:<28}{v:>10.1f}"
                + (f"{r1:>9.1f}x" if r1 else " " * 10)
                + (f"{r2:>9.1f}x" if r2 else "")
            )
    print(f"\ntimings: {r['timings_s']}")


if __name__ == "__main__":
    main()
