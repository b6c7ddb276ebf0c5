"""Options of :class:`~slipoc.ocp.gait.GaitOCP` and its solvers (one declaration each).

IPOPT is the default; ``solver = "sqp"`` is casadi's ``sqpmethod`` with the
``qrqp`` QP solver, for warm re-solves from a nearby primal-dual point, with
the exact Hessian (convexified, since qrqp needs a positive semidefinite
one) or the Gauss-Newton Hessian of the least-squares objective terms.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ...models.inputs import ChosenInputs, InputBounds
from ...options import Count, Flag, Number, Range, Schema, Text, documented, field_of, param
from ..multiple_shooting import RunningOCPOptions

SOLVERS = ("ipopt", "sqp")
HESSIANS = ("exact", "gauss-newton")


@documented
@dataclass(frozen=True, kw_only=True)
class GaitOCPOptions(Schema):
    """Settings of a gait OCP: transcription defaults, guards and the solver."""

    transcription: str = param(
        'Stride transcription when the strides are given as a count: "exact", "geyer", '
        '"damped" or "improved".',
        Text(("exact", "geyer", "damped", "improved")),
        "damped",
    )
    steps_per_phase: int = param("Fixed integration steps per exact stance phase.", Count(400), 16)
    integrator: str = param(
        "Fixed step inside the graph for exact phases.", Text(("dop853", "rk4")), "dop853"
    )
    free_liftoff_length: bool = field_of(RunningOCPOptions, "free_liftoff_length")
    shared_phases: bool = param(
        "Keep each exact phase as a call of one casadi Function (MX graph) instead of "
        "inlining it (SX graph): the solver is built much faster, each iteration is slower.",
        Flag(),
        False,
    )
    free_start: bool = param(
        "Make the initial apex height and speed decisions (periodic-gait searches); the "
        "start's x stays a parameter.",
        Flag(),
        False,
    )
    clearance: float = param(
        "Least apex height above the touchdown height, as a fraction of l0 (keeps the "
        "descent time sqrt(2 gap / g) differentiable).",
        Number(0.0, 0.5),
        0.01,
    )
    phase_time: tuple = param(
        "Bounds of a free phase duration.", Range(Number(0.0, low_open=True)), (1e-4, 2.0), unit="s"
    )
    bounds: InputBounds = field_of(ChosenInputs, "bounds")
    solver: str = param('"ipopt" or "sqp" (sqpmethod with qrqp).', Text(SOLVERS), "ipopt")
    hessian: str = param(
        'SQP Hessian: "exact" (eigenvalues reflected to be positive definite) or "gauss-newton" '
        "(least-squares objective terms only; the fast choice for warm re-solves).",
        Text(HESSIANS),
        "exact",
    )
    max_iter: int = param("Iteration limit of the solver.", Count(100000), 300)
    tol: float = param(
        "Solver tolerance (IPOPT tol; SQP tol_pr and tol_du).", Number(0.0, low_open=True), 1e-10
    )
    feasibility_tol: float = param(
        'Largest constraint violation a solution called "ok" may have.',
        Number(0.0, low_open=True),
        1e-6,
    )


def nlpsol_options(
    o: GaitOCPOptions, solver: str, warm: bool, extra: dict | None
) -> dict[str, Any]:
    """casadi ``nlpsol`` options for ``solver`` (a warm IPOPT start trusts the given point)."""
    if solver == "ipopt":
        opts: dict[str, Any] = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.tol": o.tol,
            "ipopt.constr_viol_tol": o.tol,
            "ipopt.max_iter": o.max_iter,
        }
        if warm:
            opts.update(
                {
                    "ipopt.warm_start_init_point": "yes",
                    "ipopt.mu_init": 1e-6,
                    "ipopt.warm_start_bound_push": 1e-9,
                    "ipopt.warm_start_mult_bound_push": 1e-9,
                    "ipopt.warm_start_slack_bound_push": 1e-9,
                }
            )
        for key, val in (extra or {}).items():
            opts[key if "." in key or key in ("print_time", "expand") else "ipopt." + key] = val
        return opts
    opts = {
        "qpsol": "qrqp",
        "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False},
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
        "print_time": False,
        "max_iter": o.max_iter,
        "tol_pr": max(o.tol, 1e-12),
        "tol_du": max(o.tol, 1e-12),
        "error_on_fail": False,
    }
    if o.hessian == "exact":  # qrqp needs a convex QP; reflecting negative eigenvalues
        opts["convexify_strategy"] = "eigen-reflect"  # converged where "regularize" stalled
    opts.update(extra or {})
    if opts.get("convexify_strategy") == "none":  # an exact Hessian qrqp takes as it is
        del opts["convexify_strategy"]
    return opts
