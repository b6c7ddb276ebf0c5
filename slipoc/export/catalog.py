"""Registry of the named casadi Functions that slipoc exports as C.

Each :class:`Entry` builds its Function from the model and map modules (one
symbolic source: nothing is re-derived here), names its model family (for the
units table, :mod:`slipoc.codegen.units`) and samples random inputs over the
seeds' domains (for the compiled-vs-interpreted checks, the benchmarks and
the example program's default inputs).

The catalog sits above ``models/``, ``maps/``, ``ocp/`` and ``control/``
(README.md, "Architecture"): it may build its Functions from any of them,
and the generic ``slipoc.codegen`` below never imports it. The model and map
modules are still imported inside the builders, when a Function is first
asked for. Later issues add their data functions (and controllers) with
:func:`register`.

>>> from slipoc.export import catalog
>>> f = catalog.get("slip_return_map_damped")
>>> f.name_out()
['apex_next', 'A', 'B']
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache

import casadi as ca
import numpy as np

from .._deprecation import deprecated_alias
from ..codegen.units import SLIP_INPUTS, UNITS, Arg, table


@dataclass(frozen=True)
class Entry:
    """One exportable Function.

    Parameters
    ----------
    name : str
        The Function's (and the C symbol's) name.
    family : str
        Model family, a key of :data:`slipoc.codegen.units.UNITS`.
    summary : str
        One line for ``slipoc codegen --list`` and the header.
    build : callable
        ``() -> casadi.Function`` (called once, cached).
    sample : callable
        ``(rng, n) -> list of arrays``, one ``(nnz_in(i), n)`` array per input.
    units : dict of str to Arg, optional
        This Function's own argument meanings, over the family's table.
    decision : bool
        A controller decision (a status code among its outputs, iterations as
        short-circuit branches): not differentiable, called one case at a time,
        and its size is that of the maps it calls, not of its own (MX) graph.
    """

    name: str
    family: str
    summary: str
    build: Callable[[], ca.Function]
    sample: Callable[[np.random.Generator, int], list]
    units: dict = field(default_factory=dict)
    decision: bool = False

    def args(self) -> dict[str, Arg]:
        """Meaning and units of every argument name (family table + overrides)."""
        return table(self.family, self.units)


_ENTRIES: dict[str, Entry] = {}


def register(entry: Entry, *, replace: bool = False) -> Entry:
    """Add ``entry`` to the catalog (``replace=True`` to overwrite a name)."""
    if entry.family not in UNITS:
        raise ValueError(f"unknown family {entry.family!r}; add it to codegen/units.py")
    if entry.name in _ENTRIES and not replace:
        raise ValueError(f"catalog entry {entry.name!r} exists")
    _ENTRIES[entry.name] = entry
    _built.cache_clear()
    return entry


def names() -> list[str]:
    """All catalog names, in registration order."""
    return list(_ENTRIES)


def entry(name: str) -> Entry:
    """The :class:`Entry` called ``name`` (``KeyError`` listing the names otherwise)."""
    try:
        return _ENTRIES[name]
    except KeyError:
        raise KeyError(f"no catalog Function {name!r}; known: {', '.join(_ENTRIES)}") from None


def dense_named(f: ca.Function, name: str) -> ca.Function:
    """``f`` under ``name`` with dense inputs and outputs (same expressions).

    The C interface then has one storage rule, column-major dense, documented
    once. ``f`` itself is returned when it already complies, so that a catalog
    Function is *the* Function of the Python API (same serialization, same
    cache key).
    """
    dense = all(f.sparsity_in(i).is_dense() for i in range(f.n_in())) and all(
        f.sparsity_out(i).is_dense() for i in range(f.n_out())
    )
    if dense and f.name() == name:
        return f
    if f.is_a("MXFunction"):
        mx = [ca.MX.sym(f.name_in(i), f.size1_in(i), f.size2_in(i)) for i in range(f.n_in())]
        outs_mx = [ca.densify(o) for o in f.call(mx)]
        return ca.Function(name, mx, outs_mx, f.name_in(), f.name_out())
    sx = [ca.SX.sym(f.name_in(i), f.size1_in(i), f.size2_in(i)) for i in range(f.n_in())]
    outs_sx = [ca.densify(o) for o in f.call(sx)]
    return ca.Function(name, sx, outs_sx, f.name_in(), f.name_out())


@cache
def _built(name: str) -> ca.Function:
    e = entry(name)
    return dense_named(e.build(), e.name)


def get(name: str) -> ca.Function:
    """The interpreted Function ``name`` (built once per process)."""
    return _built(name)


def sample(name: str, n: int, seed: int = 0) -> list[np.ndarray]:
    """``n`` random inputs of ``name`` over its domain: one ``(nnz_in, n)`` array per input."""
    rng = np.random.default_rng(seed)
    f = get(name)
    cols = entry(name).sample(rng, n)
    return [np.asarray(c, dtype=float).reshape(f.nnz_in(i), n) for i, c in enumerate(cols)]


def nominal(name: str) -> list[np.ndarray]:
    """One representative input point (the first sample of seed 0), as flat arrays."""
    return [c[:, 0].copy() for c in sample(name, 1, 0)]


# -- domains -----------------------------------------------------------------


@cache
def _geyer_bottom_angle() -> ca.Function:
    from ..maps.running import apex_to_apex

    f = apex_to_apex("geyer")
    i = f.name_out().index("xs_b")
    ya, va, th, p = ca.SX.sym("ya"), ca.SX.sym("va"), ca.SX.sym("th"), ca.SX.sym("p", 7)
    # p is the stance vector (m, k, l0, b, g, r_lo, r_min); k_d = k on flat ground.
    params, inputs = ca.vertcat(p[0], p[1], p[2], p[3], p[4], p[6]), ca.vertcat(th, p[1], p[5], 0)
    return ca.Function("geyer_theta_b", [ya, va, th, p], [f(ya, va, params, inputs)[i][1]])


def _neutral_estimate(ya: np.ndarray, va: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Touchdown angle with a vertical leg at the bottom, by the lossless Geyer map.

    A vectorised bisection: cheap, and within a few hundredths of a radian of
    the exact neutral angle on Ankarali 2010's domain, enough to centre samples
    ("near neutral") without integrating.
    """
    n = len(ya)
    fm = _geyer_bottom_angle().map(n)
    lo, hi = np.full(n, 0.02), np.full(n, 1.2)
    f_lo = np.array(fm(ya, va, lo, p)).ravel()
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        f_mid = np.array(fm(ya, va, mid, p)).ravel()
        left = np.sign(f_mid) == np.sign(f_lo)
        lo, f_lo = np.where(left, mid, lo), np.where(left, f_mid, f_lo)
        hi = np.where(left, hi, mid)
    return 0.5 * (lo + hi)


def ankarali2010_cases(rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
    """Random strides over Ankarali 2010's domain (m = l0 = 1): apex 1.15-1.75 m, 1-5 m/s,
    k 250-2000 N/m, zeta0 0-0.5, touchdown angle neutral -0.1..+0.15 rad."""
    m, l0, g = 1.0, 1.0, 9.81
    ya, va = rng.uniform(1.15, 1.75, n), rng.uniform(1.0, 5.0, n)
    k, zeta = rng.uniform(250.0, 2000.0, n), rng.uniform(0.0, 0.5, n)
    b = 2.0 * zeta * np.sqrt(m * k)
    one = np.ones(n)
    p = np.vstack([m * one, k, l0 * one, b, g * one, l0 * one, 0.05 * l0 * one])
    p0 = p.copy()
    p0[3] = 0.0
    th = _neutral_estimate(ya, va, p0) + rng.uniform(-0.1, 0.15, n)
    kd, hg = k * rng.uniform(1.0, 1.3, n), rng.uniform(-0.05, 0.05, n)
    return {
        "apex_height": ya,
        "apex_speed": va,
        "touchdown_angle": th,
        "p": p,  # the stance vector (models.running.stance_vector), for the rhs and events
        "k_d": kd,
        "ground_height": hg,
        # RunningParams and StrideInputs, one column a case (the maps' and controllers').
        "params": np.vstack([p[0], p[1], p[2], p[3], p[4], p[6]]),
        "inputs": np.vstack([th, kd, p[5], hg]),
    }


def _touchdown_states(c: dict[str, np.ndarray]) -> np.ndarray:
    from ..models import running as M

    n = len(c["k_d"])
    td = M.functions()["touchdown"].map(n)
    flat = c["inputs"].copy()
    flat[M.IN_GROUND_HEIGHT] = 0.0  # the stance states of touchdowns on flat ground
    return np.array(td(c["apex_height"], c["apex_speed"], c["params"], flat)[1])


def _slip_stance_sample(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    c = ankarali2010_cases(rng, n)
    return [_touchdown_states(c), c["params"], c["inputs"]]


def _slip_apex_sample(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    c = ankarali2010_cases(rng, n)
    return [c["apex_height"], c["apex_speed"], c["params"], c["inputs"]]


def _slip_return_sample(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    c = ankarali2010_cases(rng, n)
    return [np.vstack([c["apex_height"], c["apex_speed"]]), c["params"], c["inputs"]]


def _slip_state_sample(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    c = ankarali2010_cases(rng, n)
    xs = np.vstack(
        [
            rng.uniform(0.6, 1.0, n),
            rng.uniform(-0.6, 0.6, n),
            rng.uniform(-4.0, 4.0, n),
            rng.uniform(-6.0, -0.5, n),
        ]
    )
    return [xs, c["p"]]


def _bslip_sample(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Shahbazi 2017-like walking: m = 80 kg, k 15-30 kN/m, contact flags at random."""
    one = np.ones(n)
    k = rng.uniform(15000.0, 30000.0, n)
    b = 2.0 * rng.uniform(0.0, 0.1, n) * np.sqrt(80.0 * k)
    p = np.vstack(
        [
            80.0 * one,
            k,
            one,
            b,
            9.81 * one,
            0.0 * one,
            rng.uniform(0.3, 0.8, n),
            rng.integers(0, 2, n),
            rng.integers(0, 2, n),
            np.cos(rng.uniform(0.2, 0.4, n)),
            0.5 * one,
        ]
    )
    s = np.vstack(
        [
            rng.uniform(0.0, 0.6, n),
            rng.uniform(0.85, 1.0, n),
            rng.uniform(0.8, 1.5, n),
            rng.uniform(-0.3, 0.3, n),
        ]
    )
    return [s, p]


def _actuated_p(rng: np.random.Generator, n: int) -> np.ndarray:
    one = np.ones(n)
    return np.vstack([rng.uniform(10.0, 40.0, n), rng.uniform(5000.0, 20000.0, n), one, 9.81 * one])


def _actuated_stance_sample(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    xs = np.vstack(
        [
            rng.uniform(1.2, 1.9, n),
            rng.uniform(-3.0, -0.5, n),
            rng.uniform(0.8, 1.0, n),
            rng.uniform(-1.0, 1.0, n),
        ]
    )
    u = np.vstack([rng.uniform(-0.05, 0.05, n), rng.uniform(-20.0, 20.0, n)])
    return [xs, u, _actuated_p(rng, n)]


def _actuated_flight_sample(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    xf = np.vstack(
        [
            rng.uniform(0.0, 1.0, n),
            rng.uniform(1.0, 4.0, n),
            rng.uniform(0.9, 1.3, n),
            rng.uniform(-2.0, 2.0, n),
            rng.uniform(1.2, 1.9, n),
        ]
    )
    return [xf, rng.uniform(-5.0, 5.0, n), _actuated_p(rng, n)]


# -- builders -----------------------------------------------------------------


def _stance(method: str) -> Callable[[], ca.Function]:
    from ..maps.running_stance import stance_function

    return lambda: stance_function(method)


def _apex(method: str) -> Callable[[], ca.Function]:
    from ..maps.running import apex_to_apex

    return lambda: apex_to_apex(method)


def _return(method: str) -> Callable[[], ca.Function]:
    from ..maps.running import return_map

    return lambda: return_map(method)


def _model(module: str, key: str) -> Callable[[], ca.Function]:
    def build() -> ca.Function:
        from .. import models

        return getattr(models, module).functions()[key]

    return build


def _slip_rhs_jacobian() -> ca.Function:
    """``(xs, p) -> (xs_dot, A_x, B_p)``: the stance dynamics linearised (for controllers)."""
    f = _model("running", "rhs")()
    xs, p = ca.SX.sym("xs", 4), ca.SX.sym("p", 7)
    xd = f(xs, p)
    return ca.Function(
        "slip_stance_rhs_jacobian",
        [xs, p],
        [xd, ca.jacobian(xd, xs), ca.jacobian(xd, p)],
        ["xs", "p"],
        ["xs_dot", "A_x", "B_p"],
    )


_RETURN_UNITS = {"apex": Arg("apex state", (("height", "m"), ("speed", "m/s")))}


_U = (("touchdown_angle", "rad"), ("k_d", "N/m"))
_DEADBEAT_UNITS = {
    **_RETURN_UNITS,
    "target": Arg("target apex", (("height", "m"), ("speed", "m/s"))),
    "inputs": Arg(
        "the stride's inputs (slipoc.models.running.StrideInputs.vector()): touchdown angle "
        "and decompression stiffness are the warm start (the previous decision), liftoff "
        "length and ground height are kept",
        SLIP_INPUTS,
    ),
    "lower": Arg("input box, lower bounds", _U),
    "upper": Arg("input box, upper bounds", _U),
    "tol": Arg("tolerance on max |next apex - target|", (("tol", "m, m/s"),)),
    "status": Arg(
        "status code (0 ok, 1 saturated, 2 not_converged, 3 infeasible, 4 bad_input)",
        (("status", "1"),),
    ),
    "residual": Arg("max |predicted - target| at u", (("residual", "m, m/s"),)),
    "predicted": Arg("the map's next apex at u", (("height", "m"), ("speed", "m/s"))),
    "iterations": Arg("Newton iterations used", (("iterations", "1"),)),
}


def _deadbeat(method: str) -> Callable[[], ca.Function]:
    def build() -> ca.Function:
        from ..control.deadbeat_function import deadbeat_function

        return deadbeat_function(method)

    return build


def _deadbeat_sample(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Decisions over Ankarali 2010's domain: the default input box (0-1.2 rad, 0.5-5 k)."""
    c = ankarali2010_cases(rng, n)
    k = c["p"][1]
    return [
        np.vstack([c["apex_height"], c["apex_speed"]]),
        np.vstack([rng.uniform(1.15, 1.75, n), rng.uniform(1.0, 5.0, n)]),
        c["params"],
        c["inputs"],  # its touchdown angle and k_d: the warm start
        np.vstack([np.zeros(n), 0.5 * k]),
        np.vstack([np.full(n, 1.2), 5.0 * k]),
        np.full(n, 1e-9),
    ]


def _cart(what: str) -> Arg:
    return Arg(
        f"mass at {what} (x, y, dx, dy)", (("x", "m"), ("y", "m"), ("dx", "m/s"), ("dy", "m/s"))
    )


def _scalar(what: str, unit: str) -> Arg:
    return Arg(what, ((what.split()[0], unit),))


_WALK_UNITS = {
    "vlo": Arg(
        "VLO state (height, forward speed, vertical speed)",
        (("y", "m"), ("dx", "m/s"), ("dy", "m/s")),
    ),
    # params and inputs: the bslip family's (slipoc.codegen.units).
    "s_td": _cart("touchdown"),
    "s_vb": _cart("the virtual bottom"),
    "s_lo": _cart("liftoff"),
    "s_vlo": _cart("the next VLO"),
    "t_td": _scalar("t_td touchdown time", "s"),
    "t_vb": _scalar("t_vb virtual-bottom time", "s"),
    "t_lo": _scalar("t_lo liftoff time", "s"),
    "t_vlo": _scalar("t_vlo next-VLO time", "s"),
    "x_f": _scalar("x_f fore foot position", "m"),
    **{e: _scalar(f"{e} energy", "J") for e in ("E_v", "E_td", "E_lo", "E_v_next", "E_loss")},
    "r_min": _scalar("r_min smallest AT-SLIP leg length", "m"),
    "r_rest": _scalar("r_rest AT-SLIP rest length", "m"),
    **{
        f: _scalar(f"{f} flag", "0/1")
        for f in (
            "touchdown_found",
            "liftoff_found",
            "vlo_found",
            "vb_in_ds",
            "energy_ok",
            "fore_loaded",
            "hind_loaded",
        )
    },
    "residual": _scalar("residual of the last event root", "-"),
    "vlo_next": Arg("next VLO state", (("y", "m"), ("dx", "m/s"), ("dy", "m/s"))),
    "J": Arg(
        "Jacobian d vlo_next / d (y, dx, dy, touchdown_angle, stiffness_update), 3x5",
        tuple(
            (f"d{o}/d{i}", f"{ou} per {iu}" if ou != iu else "-")
            for i, iu in (
                ("y", "m"),
                ("dx", "m/s"),
                ("dy", "m/s"),
                ("touchdown_angle", "rad"),
                ("stiffness_update", "N/m"),
            )  # column-major: inputs outer
            for o, ou in (("y", "m"), ("dx", "m/s"), ("dy", "m/s"))
        ),
    ),
}


def _walking_sample(rng: np.random.Generator, n: int, lossless: bool) -> list[np.ndarray]:
    """Shahbazi 2017's domain near a symmetric gait: m = 80 kg, l0 = 1 m, k 10-40 kN/m."""
    one = np.ones(n)
    k = rng.uniform(10000.0, 40000.0, n)
    xi = np.zeros(n) if lossless else rng.uniform(0.0, 0.3, n)
    y = rng.uniform(0.95, 0.995, n)
    vlo = np.vstack([y, rng.uniform(0.6, 1.8, n), np.zeros(n)])
    theta = np.arccos(y) + rng.uniform(0.03, 0.15, n)
    params = np.vstack([80.0 * one, k, one, 2 * xi * np.sqrt(80.0 * k), 9.81 * one, 0.05 * one])
    inputs = np.vstack([theta, k * rng.uniform(0.95, 1.05, n)])  # StepInputs.NAMES
    return [vlo, params, inputs]


def _walking_sampler(lossless: bool) -> Callable[[np.random.Generator, int], list[np.ndarray]]:
    def sample(rng: np.random.Generator, n: int) -> list[np.ndarray]:
        return _walking_sample(rng, n, lossless)

    return sample


def _walking(method: str, jacobian: bool) -> Callable[[], ca.Function]:
    def build() -> ca.Function:
        from ..maps import walking

        return (
            walking.return_map_jacobian(method) if jacobian else walking.return_map_function(method)
        )

    return build


_VLO3 = (("y", "m"), ("dx", "m/s"), ("dy", "m/s"))
_POLICY_UNITS = {
    **_WALK_UNITS,
    "target": Arg("desired next VLO", _VLO3),
    "weights": Arg(
        "weights W of (61) on the next-VLO errors",
        (("w_y", "1/m"), ("w_dx", "s/m"), ("w_dy", "s/m")),
    ),
    "bounds": Arg(
        "touchdown angle interval (lo, hi] from the vertical", (("lo", "rad"), ("hi", "rad"))
    ),
    "previous": _scalar("previous angle, applied when every scanned angle fails", "rad"),
    "xtol": _scalar("xtol angle tolerance of the Brent search", "rad"),
    "touchdown_angle": _scalar("touchdown_angle from the vertical", "rad"),
    "status": _DEADBEAT_UNITS["status"],
    "residual": _scalar("residual |W (predicted - target)|", "-"),
    "predicted": Arg("the map's next VLO at the angle", _VLO3),
    "evaluations": _scalar("evaluations map calls", "1"),
}
_REGULATOR_UNITS = {
    **_WALK_UNITS,
    "s_b": _cart("the virtual bottom, hind foot at x = 0"),
    "target_energy": _scalar("target_energy E_v0 of (63)", "J"),
    "bounds": Arg("allowed updated stiffness", (("k_lo", "N/m"), ("k_hi", "N/m"))),
    "stiffness": _scalar("stiffness k' after the virtual bottom (63)", "N/m"),
    "status": _DEADBEAT_UNITS["status"],
    "residual": _scalar("residual |E_v0 - E_v| of the first prediction", "J"),
    "predicted_energy": _scalar("predicted_energy E_v of H (62)", "J"),
}


#: The local search's ``previous`` is its warm start too (walking_function docstring).
_POLICY_LOCAL_UNITS = {
    **_POLICY_UNITS,
    "previous": _scalar(
        "previous decision: the warm start of the search (outside the bounds: none, the "
        "scan decides), applied when every scanned angle fails",
        "rad",
    ),
}


def _walking_controller(kind: str) -> Callable[[], ca.Function]:
    def build() -> ca.Function:
        from ..control import walking_function as WF

        if kind == "policy":
            return WF.touchdown_policy_function("pb")
        if kind == "policy_local":
            return WF.touchdown_policy_function("pb", search="local")
        return WF.energy_regulator_function(1)

    return build


def _policy_sample(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Decisions of (61) on Shahbazi 2017's lossless domain, Shahbazi 2017's angle interval."""
    vlo, params, _ = _walking_sample(rng, n, True)
    target = np.vstack([rng.uniform(0.95, 0.99, n), rng.uniform(0.8, 1.6, n), np.zeros(n)])
    one = np.ones(n)
    return [
        vlo,
        target,
        params,
        np.vstack([one, one, one]),
        np.vstack([0 * one, np.radians(25.0) * one]),
        0.2 * one,
        1e-6 * one,
    ]


def _regulator_sample(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Symmetric-ish double-stance virtual bottoms, both legs compressed to 0.93-0.98 l0."""
    params = _walking_sample(rng, n, False)[1]
    x_f = rng.uniform(0.55, 0.7, n)
    x = x_f * rng.uniform(0.45, 0.55, n)
    y = np.sqrt(rng.uniform(0.93, 0.98, n) ** 2 - np.maximum(x, x_f - x) ** 2)
    s_b = np.vstack([x, y, rng.uniform(0.9, 1.3, n), rng.uniform(-0.1, 0.1, n)])
    k = params[1]
    return [s_b, x_f, params, rng.uniform(780.0, 860.0, n), np.vstack([0.5 * k, 10.0 * k])]


_QP_UNITS = {
    "u0": Arg("inputs applied at the planning instant", (("u1", "m"), ("u2", "N*m"))),
    "target": Arg(
        "desired take-off flat state",
        (("y1", "m"), ("y1dot", "m/s"), ("y2", "m"), ("y2dot", "m/s")),
    ),
    "coefs": Arg(
        "flat-output coefficients on [0, T], Legendre basis in t / T (y1's N + 1, then y2's)",
        tuple((f"{o}_c{i}", "m") for o in ("y1", "y2") for i in range(9)),
    ),
    "T": _scalar("T stance horizon (the passive stance time)", "s"),
    "status": _DEADBEAT_UNITS["status"],
    "residual": _scalar("residual KKT residual of the reduced QP", "-"),
    "objective": _scalar("objective |W c - b|^2 of (14)", "-"),
}


def _stance_qp() -> ca.Function:
    from ..control.deadbeat_function import STATUS_CODES
    from ..control.flat import SEED003, desired_takeoff
    from ..ocp.flat_qp import StanceQP
    from ..ocp.flat_qp_function import flat_qp_function

    c = SEED003
    p = (c["m"], c["k"], c["l0"], c["g"])
    return flat_qp_function(StanceQP(p, desired_takeoff(*p, *c["target_apex"])[0]), STATUS_CODES)


def _stance_qp_sample(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Chen 2020's touchdowns (neutral angle +- 0.1 rad, speeds +- 20 %) and its target."""
    from ..control.flat import SEED003, chen2020_touchdown, desired_takeoff

    c = SEED003
    p = np.array([c["m"], c["k"], c["l0"], c["g"]])
    xs = np.column_stack(
        [chen2020_touchdown(angle_offset=a) for a in rng.uniform(-0.1, 0.1, n)]
    ) * np.vstack([np.ones(n), rng.uniform(0.8, 1.2, n), np.ones(n), rng.uniform(0.8, 1.2, n)])
    u0 = np.vstack([rng.uniform(-0.03, 0.03, n), rng.uniform(-100.0, 100.0, n)])
    target = desired_takeoff(c["m"], c["k"], c["l0"], c["g"], *c["target_apex"])[0]
    return [xs, u0, np.tile(p[:, None], n), np.tile(target[:, None], n)]


def _register_builtin() -> None:
    from ..maps.running_stance import METHODS

    for method in METHODS:
        register(
            Entry(
                f"slip_stance_{method}",
                "slip",
                f"running stance map touchdown -> bottom -> liftoff ({method})",
                _stance(method),
                _slip_stance_sample,
            )
        )
    for method in METHODS:
        register(
            Entry(
                f"slip_apex_to_apex_{method}",
                "slip",
                f"running stride map apex -> touchdown, bottom, liftoff, apex ({method})",
                _apex(method),
                _slip_apex_sample,
            )
        )
    for method in METHODS:
        register(
            Entry(
                f"slip_return_map_{method}",
                "slip",
                f"apex return map (height, speed) -> next, with Jacobians A, B ({method})",
                _return(method),
                _slip_return_sample,
                _RETURN_UNITS,
            )
        )
    for method in METHODS:
        register(
            Entry(
                f"slip_deadbeat_{method}",
                "slip",
                f"deadbeat apex controller: projected Newton on the {method} return map "
                "(Ankarali 2010 s.5.2), inputs screened, status code",
                _deadbeat(method),
                _deadbeat_sample,
                _DEADBEAT_UNITS,
                decision=True,
            )
        )
    register(
        Entry(
            "slip_stance_rhs",
            "slip",
            "exact running stance dynamics (Ankarali 2010 (1)-(2))",
            _model("running", "rhs"),
            _slip_state_sample,
        )
    )
    register(
        Entry(
            "slip_stance_rhs_jacobian",
            "slip",
            "exact running stance dynamics with Jacobians d/dxs, d/dp",
            _slip_rhs_jacobian,
            _slip_state_sample,
        )
    )
    register(
        Entry(
            "slip_stance_events",
            "slip",
            "running stance event functions",
            _model("running", "events"),
            _slip_state_sample,
        )
    )
    register(
        Entry(
            "bslip_rhs",
            "bslip",
            "exact bipedal SLIP dynamics (Shahbazi 2017 (1))",
            _model("walking", "rhs"),
            _bslip_sample,
        )
    )
    register(
        Entry(
            "bslip_events",
            "bslip",
            "bipedal SLIP event functions",
            _model("walking", "events"),
            _bslip_sample,
        )
    )
    for method in ("um", "pb"):
        lossless = method == "pb"
        register(
            Entry(
                f"{method}_walking_step",
                "bslip",
                f"walking VLO -> VLO map with every event ({method})",
                _walking(method, False),
                _walking_sampler(lossless),
                _WALK_UNITS,
            )
        )
        register(
            Entry(
                f"{method}_walking_step_jacobian",
                "bslip",
                f"walking VLO return map and its Jacobian ({method})",
                _walking(method, True),
                _walking_sampler(lossless),
                _WALK_UNITS,
            )
        )
    register(
        Entry(
            "bslip_touchdown_policy_pb",
            "bslip",
            "walking touchdown-angle policy: scan + bounded Brent on the PB map "
            "(Shahbazi 2017 (61)), inputs screened, status code",
            _walking_controller("policy"),
            _policy_sample,
            _POLICY_UNITS,
            decision=True,
        )
    )
    register(
        Entry(
            "bslip_touchdown_policy_pb_local",
            "bslip",
            "walking touchdown-angle policy, local search: a safeguarded secant on the PB "
            "map's slope from the previous decision, scan + bounded Brent where it fails "
            "(Shahbazi 2017 (61)), inputs screened, status code",
            _walking_controller("policy_local"),
            _policy_sample,
            _POLICY_LOCAL_UNITS,
            decision=True,
        )
    )
    register(
        Entry(
            "bslip_energy_regulator_1",
            "bslip",
            "walking stiffness update at the virtual bottom (Shahbazi 2017 (63), E_v "
            "from H (62)), inputs screened, status code",
            _walking_controller("regulator"),
            _regulator_sample,
            _REGULATOR_UNITS,
            decision=True,
        )
    )
    register(
        Entry(
            "actuated_stance_qp_8",
            "actuated",
            "flat-output stance QP re-plan, N = 8 (Chen 2020 (14)): passive reference, "
            "interior-point QP, inputs screened, status code",
            _stance_qp,
            _stance_qp_sample,
            _QP_UNITS,
            decision=True,
        )
    )
    register(
        Entry(
            "actuated_stance_rhs",
            "actuated",
            "actuated SLIP stance dynamics (Chen 2020 (1))",
            _model("actuated", "stance_rhs"),
            _actuated_stance_sample,
        )
    )
    register(
        Entry(
            "actuated_flight_rhs",
            "actuated",
            "actuated SLIP flight dynamics with the swing leg",
            _model("actuated", "flight_rhs"),
            _actuated_flight_sample,
        )
    )


_register_builtin()

# The decisions that solve an optimisation (flight search, running OCP): their own module,
# which needs register() above (so it is imported here, at the end).
from . import decisions as _decisions  # noqa: E402

_decisions.register_builtin()

__all__ = [
    "Entry",
    "register",
    "names",
    "entry",
    "get",
    "sample",
    "nominal",
    "dense_named",
    "ankarali2010_cases",
    "seed000_cases",
]


#: Deprecated alias (the old name carried an internal label of Ankarali 2010).
seed000_cases = deprecated_alias(ankarali2010_cases, "seed000_cases")
