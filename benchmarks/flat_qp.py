"""Stance re-plan and flight-optimisation timings of Chen 2020's flat-output QP, one run.

Measures, on the seed's case (m = 80 kg, l0 = 1 m, k = 11 kN/m, target apex
1.02 m / 4.5 m/s), over a set of touchdown and mid-stance states:

1. a full stance re-plan (passive reference + QP build + solve), median and
   99th percentile, clarabel direct (structure built once, values updated)
   against cvxpy with Parameters (CLARABEL and OSQP), for N = 6 ... 12, with
   the closed-form and the integrated passive reference, and one or two
   linearisations of the input limits;
2. the flight optimisation (18)-(19) (scan + Brent over V_S);
3. a baseline written from the description of a public implementation
   (Danfoa/slip_control): degree-6 monomials in raw time, an 11-point
   Riemann-sum running cost, cvxpy + OSQP with a 50 ms time limit; compared
   for time and accuracy (its plan's exact cost and constraint residuals
   against ours) at the same sizes.

Targets on the clarabel direct path: re-plan p99 <= 1 ms, flight <= 20 ms.
"clarabel direct" is the QP's default (one linearisation of the input limits,
the 1 kHz path); the controller's default re-linearises once more. The load
average is recorded: on a shared machine the percentiles move with it.

Run: ``python benchmarks/flat_qp.py [--quick]``; writes
benchmarks/results/flat_qp.json.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
from pathlib import Path

import numpy as np

from slipoc.control.flat import SEED003, chen2020_touchdown, desired_takeoff
from slipoc.control.flight import FlightPlanner
from slipoc.models import actuated as M
from slipoc.ocp.basis import LegendreBasis, gauss_nodes
from slipoc.ocp.flat_qp import FlatQPOptions, StanceQP
from slipoc.ocp.passive_reference import ReferenceBuilder

P = (SEED003["m"], SEED003["k"], SEED003["l0"], SEED003["g"])
TARGET = desired_takeoff(*P, *SEED003["target_apex"])[0]
OUT = Path(__file__).parent / "results" / "flat_qp.json"


def states(n: int, seed: int = 1):
    """Touchdowns from disturbed apexes and a few mid-stance states (Chen 2020 x_s)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        h, v, d = rng.uniform(1.0, 1.5), rng.uniform(3.5, 5.5), rng.uniform(-0.04, 0.04)
        try:
            xs = chen2020_touchdown(h, v, d)
        except Exception:
            continue
        if np.all(np.isfinite(xs)):
            out.append(xs)
    return out


def pct(a, q):
    return float(np.percentile(np.asarray(a), q))


def time_replans(qp, xs_list, reps):
    t, fails = [], 0
    for xs in xs_list:  # warm-up (first build)
        qp.plan(xs)
    for _ in range(reps):
        for xs in xs_list:
            t0 = time.perf_counter()
            p = qp.plan(xs)
            t.append(time.perf_counter() - t0)
            fails += not p.ok
    return t, fails


class RiemannMonomialBaseline:
    """The public formulation, written anew: monomials, 11-point Riemann cost, cvxpy + OSQP.

    Same weights, reference, initial conditions and take-off constraints as
    ours; the cost is ``sum_k q |Phi(t_k) c - y_ref(t_k)|^2 dt`` on 11
    uniform points (t_k = k T / 10) plus the terminal cost.
    """

    def __init__(self, degree=6, n_points=11, time_limit=0.05):
        import cvxpy as cp

        self.n, self.npts, self.time_limit = degree + 1, n_points, time_limit
        n = self.n
        self.s = np.linspace(0.0, 1.0, n_points)
        self.refb = ReferenceBuilder(P, self.s, "closed_form")
        self.c = cp.Variable(2 * n)
        nr = 3 * 2 * n_points + 4
        self.A, self.b = cp.Parameter((nr, 2 * n)), cp.Parameter(nr)
        self.E, self.e = cp.Parameter((7, 2 * n)), cp.Parameter(7)
        self.G, self.h = cp.Parameter((1, 2 * n)), cp.Parameter(1)
        self.prob = cp.Problem(
            cp.Minimize(cp.sum_squares(self.A @ self.c - self.b)),
            [self.E @ self.c == self.e, self.G @ self.c <= self.h],
        )
        assert self.prob.is_dpp()
        self.flat0 = M.functions()["flat_from_state"]

    def phi(self, t, order):
        out = np.zeros((len(t), self.n))
        for i in range(order, self.n):
            out[:, i] = math.perm(i, order) * np.asarray(t) ** (i - order)
        return out

    def plan(self, xs, u0=(0.0, 0.0)):
        n = self.n
        ref = self.refb(xs)
        T = ref.T
        t = self.s * T
        dt = T / (self.npts - 1)
        q, Q = (1e3, 10.0, 1e-2), (1e2, 1e4, 1e4, 1e4)
        rows, rhs = [], []
        for i, r in enumerate((ref.y, ref.ydot, ref.yddot)):
            B = self.phi(t, i) * math.sqrt(q[i] * dt)
            for j in range(2):
                blk = np.zeros((self.npts, 2 * n))
                blk[:, j * n : (j + 1) * n] = B
                rows.append(blk)
                rhs.append(r[:, j] * math.sqrt(q[i] * dt))
        term = np.zeros((4, 2 * n))
        for k, (j, i) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
            term[k, j * n : (j + 1) * n] = math.sqrt(Q[k]) * self.phi([T], i)[0]
        rows.append(term)
        rhs.append(np.sqrt(Q) * TARGET)
        self.A.value, self.b.value = np.vstack(rows), np.concatenate(rhs)
        y0, yd0, ydd0 = (np.asarray(a).ravel() for a in self.flat0(xs, u0, P))
        E = np.zeros((7, 2 * n))
        for i in range(3):
            for j in range(2):
                E[2 * i + j, j * n : (j + 1) * n] = self.phi([0.0], i)[0]
        E[6, n:] = self.phi([T], 2)[0]
        self.E.value = E
        self.e.value = np.concatenate([y0, yd0, ydd0, [-P[3]]])
        G = np.zeros((1, 2 * n))
        G[0, n:] = -self.phi([T], 1)[0]
        self.G.value, self.h.value = G, np.array([-0.01])
        self.prob.solve(
            solver="OSQP", warm_start=True, time_limit=self.time_limit, eps_abs=1e-5, eps_rel=1e-5
        )
        c = None if self.c.value is None else np.asarray(self.c.value).reshape(2, n)
        return c, T, str(self.prob.status)


def true_cost(coef_fn, T, xs, n_nodes=60):
    """Exact running + terminal cost of a plan against the closed-form reference."""
    s, w = gauss_nodes(n_nodes)
    ref = ReferenceBuilder(P, s, "closed_form")(xs)
    q, Q = (1e3, 10.0, 1e-2), (1e2, 1e4, 1e4, 1e4)
    J = 0.0
    for i, r in enumerate((ref.y, ref.ydot, ref.yddot)):
        J += q[i] * T * np.sum(w[:, None] * (coef_fn(s * T, i) - r) ** 2)
    y, yd = coef_fn([T], 0)[0], coef_fn([T], 1)[0]
    J += float(np.sum(np.asarray(Q) * (np.array([y[0], yd[0], y[1], yd[1]]) - TARGET) ** 2))
    return J


def main(quick: bool = False):
    load0 = os.getloadavg()
    n_states, reps = (8, 5) if quick else (40, 25)
    xs_list = states(n_states)
    rows = []
    degrees = (6, 8, 10, 12)
    print(f"{'path':34s} {'N':>3s} {'median us':>10s} {'p99 us':>10s} {'fails':>5s}")
    for N in degrees:
        configs = [
            ("clarabel direct", dict(solver="clarabel")),
            (
                "clarabel direct, 2 linearisations",
                dict(solver="clarabel", linearization_iterations=2),
            ),
            (
                "cvxpy CLARABEL",
                dict(
                    solver="cvxpy",
                    cvxpy_solver="CLARABEL",
                    static_regularization=1e-7 if N >= 10 else None,
                ),
            ),
            ("cvxpy OSQP", dict(solver="cvxpy", cvxpy_solver="OSQP", tol=1e-6)),
        ]
        if N == 8:
            configs.append(
                ("clarabel direct, integrated ref.", dict(solver="clarabel", reference="integrate"))
            )
        for name, kw in configs:
            qp = StanceQP(P, TARGET, FlatQPOptions(degree=N, **kw))
            r = 2 if "integrate" in name or "cvxpy" in name else 1
            t, fails = time_replans(qp, xs_list, max(1, reps // (4 if r == 2 else 1)))
            rec = {
                "path": name,
                "degree": N,
                "median_s": pct(t, 50),
                "p99_s": pct(t, 99),
                "fails": fails,
                "samples": len(t),
            }
            rows.append(rec)
            print(
                f"{name:34s} {N:3d} {rec['median_s'] * 1e6:10.1f} {rec['p99_s'] * 1e6:10.1f} "
                f"{fails:5d}"
            )
    # Agreement of the two solver paths and accuracy of the references.
    agree = []
    for N in degrees:
        a = StanceQP(P, TARGET, FlatQPOptions(degree=N))
        b = StanceQP(P, TARGET, FlatQPOptions(degree=N, solver="cvxpy"))
        d = 0.0
        for xs in xs_list[:10]:
            pa, pb = a.plan(xs), b.plan(xs)
            if pa.ok and pb.ok:
                t = np.linspace(0, pa.T, 50)
                d = max(d, float(np.abs(pa.flat(t) - pb.flat(t)).max()))
        # The plain P = 2 R^T R form against the same cvxpy solution.
        c = StanceQP(P, TARGET, FlatQPOptions(degree=N, form="normal"))
        dn, dj, dj_ls = 0.0, 0.0, 0.0
        for xs in xs_list[:10]:
            pa, pb, pc = a.plan(xs), b.plan(xs), c.plan(xs)
            if pa.ok and pb.ok and pc.ok:
                t = np.linspace(0, pa.T, 50)
                dn = max(dn, float(np.abs(pc.flat(t) - pb.flat(t)).max()))
                dj = max(dj, abs(pc.objective - pb.objective) / pb.objective)
                dj_ls = max(dj_ls, abs(pa.objective - pb.objective) / pb.objective)
        agree.append(
            {
                "degree": N,
                "max_flat_difference_m": d,
                "normal_form_max_flat_difference_m": dn,
                "normal_form_objective_rel_error": dj,
                "least_squares_objective_rel_error": dj_ls,
            }
        )
    ref_acc = []
    s = gauss_nodes(13)[0]
    cf, ig = ReferenceBuilder(P, s, "closed_form"), ReferenceBuilder(P, s, "integrate")
    for xs in xs_list:
        a, b = cf(xs), ig(xs)
        if a.ok and b.ok:
            ref_acc.append(
                {
                    "dT_rel": abs(a.T - b.T) / b.T,
                    "dy_m": float(np.abs(a.y - b.y).max()),
                    "dydot": float(np.abs(a.ydot - b.ydot).max()),
                    "t_cf_s": a.wall_time,
                    "t_int_s": b.wall_time,
                }
            )
    # Flight optimisation.
    qp = StanceQP(P, TARGET, FlatQPOptions())
    fp = FlightPlanner(qp)
    rng = np.random.default_rng(3)
    tf = []
    for _ in range(10 if quick else 60):
        xf = np.array(
            [
                0.0,
                rng.uniform(3.5, 5.5),
                rng.uniform(1.0, 1.6),
                0.0,
                math.pi / 2 + rng.uniform(-0.6, 0.3),
            ]
        )
        p = fp.plan(xf)
        tf.append(p.wall_time)
    flight = {"median_s": pct(tf, 50), "p99_s": pct(tf, 99), "samples": len(tf)}
    print(
        f"flight optimisation: median {flight['median_s'] * 1e3:.2f} ms, "
        f"p99 {flight['p99_s'] * 1e3:.2f} ms"
    )
    # Baseline formulation.
    base = RiemannMonomialBaseline()
    ours = StanceQP(
        P, TARGET, FlatQPOptions(degree=6, limits="none", ground_force=False, takeoff_jerk=None)
    )
    tb, to, rel, eq_b, eq_o = [], [], [], [], []
    for r in range(max(1, reps // 5)):
        for xs in xs_list:
            t0 = time.perf_counter()
            c, T, st = base.plan(xs)
            tb.append(time.perf_counter() - t0)
            po = ours.plan(xs)
            to.append(po.timings["total"])
            if r == 0 and c is not None and po.ok:

                def fb(t, i, c=c):
                    return base.phi(t, i) @ c.T

                Jb, Jo = true_cost(fb, T, xs), true_cost(po.flat, po.T, xs)
                rel.append(Jb / Jo - 1.0)
                y0 = M.functions()["flat_from_state"](xs, [0, 0], P)
                eq_b.append(
                    max(
                        float(np.abs(fb([0.0], i)[0] - np.asarray(y0[i]).ravel()).max())
                        for i in range(3)
                    )
                )
                eq_o.append(
                    max(
                        float(np.abs(po.flat([0.0], i)[0] - np.asarray(y0[i]).ravel()).max())
                        for i in range(3)
                    )
                )
    baseline = {
        "baseline_median_s": pct(tb, 50),
        "baseline_p99_s": pct(tb, 99),
        "ours_median_s": pct(to, 50),
        "ours_p99_s": pct(to, 99),
        "cost_excess_median": float(np.median(rel)),
        "cost_excess_max": float(np.max(rel)),
        "initial_condition_residual_max_baseline": float(np.max(eq_b)),
        "initial_condition_residual_max_ours": float(np.max(eq_o)),
        "ours": "N = 6 Legendre, exact cost, clarabel direct, no limits",
    }
    print(
        f"baseline (monomials, Riemann, cvxpy+OSQP): median "
        f"{baseline['baseline_median_s'] * 1e3:.2f} ms vs ours "
        f"{baseline['ours_median_s'] * 1e3:.3f} ms; its exact cost is "
        f"{100 * baseline['cost_excess_median']:.2f}% (median) / "
        f"{100 * baseline['cost_excess_max']:.2f}% (max) above ours; initial-condition "
        f"residual {baseline['initial_condition_residual_max_baseline']:.2e} vs "
        f"{baseline['initial_condition_residual_max_ours']:.2e}"
    )
    cond = {
        "monomial_gram_cond_N6_T0.25": float(
            np.linalg.cond(
                __import__("slipoc.ocp.basis", fromlist=["MonomialBasis"])
                .MonomialBasis(6)
                .gram(0.25)
            )
        ),
        "legendre_gram_cond_N6_T0.25": float(np.linalg.cond(LegendreBasis(6).gram(0.25))),
    }
    out = {
        "machine": platform.platform(),
        "load_average_end": os.getloadavg(),
        "load_average_start": load0,
        "processor": platform.processor(),
        "python": platform.python_version(),
        "quick": quick,
        "states": len(xs_list),
        "replan": rows,
        "solver_agreement": agree,
        "flight": flight,
        "baseline": baseline,
        "reference_accuracy": {k: float(np.median([r[k] for r in ref_acc])) for k in ref_acc[0]},
        "conditioning": cond,
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(out, indent=1))
    print(
        json.dumps(
            {
                "solver_agreement": agree,
                "reference_accuracy": out["reference_accuracy"],
                "conditioning": cond,
            },
            indent=1,
        )
    )
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="few states and repetitions")
    main(ap.parse_args().quick)
