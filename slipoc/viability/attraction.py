"""Regions of attraction: a closed loop run from every point of a grid of initial states.

The engine behind every "which states does the gait survive" map of the seeds
(Shahbazi 2017 Figs. 9-10, Chen 2020 Figs. 4-5). A grid point is a start (the
running SLIP's and the actuated SLIP's apex ``(apex_height, apex_speed)``; the
walking B-SLIP's VLO ``(vlo_height, vlo_speed or vlo_energy, vlo_vertical_speed)``),
optionally a plant parameter (``m, k, l0, b, g`` or ``damping_ratio``; the actuated
SLIP's ``m, k, l0, g``) and a fixed input (``touchdown_angle``,
``decompression_stiffness``; not on the actuated SLIP, which runs its controller's
law). From each, the closed loop
(the plant, a controller built by a picklable factory ``(plant) -> Controller``
(:mod:`slipoc.viability.controllers`), the disturbances) runs ``n_strides``
strides through :func:`slipoc.closed_loop.run_closed_loop` on the exact model,
and a criterion decides:

``"target"``
    every stride completes and the last apex (VLO) is within ``tolerance`` of the
    target, ``|y - y*| <= tol_y`` and ``|v - v*| <= tol_v`` (and ``|dy - dy*| <=
    tol_dy`` with a third tolerance, walking);
``"survive"``
    every stride completes (Shahbazi 2017 footnote 8: ``n`` steps in a row).

The grid runs through :func:`slipoc.sim.sweep.sweep` (local cores or a Dask
cluster, resumable), one case per grid point. Fixed inputs on a return *map*
(``plant="improved"``...) run the map's strides (:meth:`slipoc.SLIP.simulate`),
since the closed loop integrates the exact model only.
"""

from __future__ import annotations

import functools
import hashlib
import math
import numbers
import time
import types
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..actuated_slip import ActuatedSLIP
from ..bslip import BSLIP
from ..closed_loop import MeasurementNoise, TerrainPreview, run_closed_loop
from ..errors import InvalidParameterError
from ..sim.sweep import grid, read_case
from .controllers import DeadbeatFactory, FixedInputs, FlatQPFactory
from .transition import _axis, run_grid

CRITERIA = ("target", "survive")
#: The plant parameters a grid axis may vary (``damping_ratio``: b = 2 xi sqrt(m k)).
PLANT_AXES = ("m", "k", "l0", "b", "g", "damping_ratio")
#: The fixed inputs a grid axis may vary.
INPUT_AXES = ("touchdown_angle", "decompression_stiffness")

Measure = Callable[[Any, Any], Mapping[str, Any]]


_DESCRIBABLE = "a module-level class or function, or a functools.partial of one"


def _stable_repr(v: Any) -> str:
    """A complete description of ``v`` that is the same in every process: two settings that
    differ anywhere differ here (the sweep resumes from chunks of the same description, so
    a part left out would let one setting's rows stand for another's)."""
    if v is None or isinstance(v, (bool, int, float, complex, str, bytes, np.generic)):
        return repr(v)
    if isinstance(v, (tuple, list)):
        return f"{type(v).__name__}(" + ", ".join(_stable_repr(x) for x in v) + ")"
    if isinstance(v, (set, frozenset)):
        return "set(" + ", ".join(sorted(_stable_repr(x) for x in v)) + ")"
    if isinstance(v, Mapping):
        items = sorted((_stable_repr(k), _stable_repr(x)) for k, x in v.items())
        return "{" + ", ".join(f"{k}: {x}" for k, x in items) + "}"
    if isinstance(v, np.ndarray):  # repr elides arrays of over 1000 elements with "..."
        a = np.ascontiguousarray(v)
        digest = hashlib.sha256(a.tobytes()).hexdigest()
        return f"ndarray({a.dtype.str}, {a.shape}, sha256={digest})"
    if isinstance(v, functools.partial):
        kw = ", ".join(f"{k}={_stable_repr(x)}" for k, x in sorted(v.keywords.items()))
        return f"partial({_stable_repr(v.func)}, {_stable_repr(v.args)}, {{{kw}}})"
    if isinstance(v, (np.random.Generator, np.random.BitGenerator)):
        # (a disturbance restarts its generator from its seed, which is described)
        return f"{type(v).__module__}.{type(v).__qualname__}"
    if isinstance(v, (types.FunctionType, types.BuiltinFunctionType, types.MethodType, type)):
        name = f"{getattr(v, '__module__', '?')}.{v.__qualname__}"
        if isinstance(v, types.MethodType):  # a bound method: its instance is part of it
            return f"method({name}, {_stable_repr(v.__self__)})"
        if "<lambda>" in v.__qualname__ or "<locals>" in v.__qualname__:
            # its name does not say what it computes (a closure's cells, a lambda's body)
            raise InvalidParameterError(
                "controller", name, f"{_DESCRIBABLE} (the sweep's fingerprint names it)"
            )
        return name
    if type(v).__module__.split(".")[0] == "casadi":  # (its fields are a SWIG pointer)
        return f"casadi.{type(v).__name__}({v})"  # an expression's text, a Function's signature
    state = _fields_of(v)
    if state is None:
        text = repr(v)
        if " at 0x" in text:  # an address: neither stable nor a description of the value
            raise InvalidParameterError(
                "controller", text, f"{_DESCRIBABLE} (the sweep's fingerprint names it)"
            )
        return text
    body = ", ".join(f"{k}={_stable_repr(x)}" for k, x in state)
    return f"{type(v).__module__}.{type(v).__qualname__}({body})"


def _fields_of(v: Any) -> list[tuple[str, Any]] | None:
    """An instance's field values (its ``__dict__`` and ``__slots__``), None without any."""
    found: dict[str, Any] = dict(vars(v)) if hasattr(v, "__dict__") else {}
    slots: list[str] = []
    for c in type(v).__mro__:
        own = getattr(c, "__slots__", ())
        slots += [own] if isinstance(own, str) else list(own)
    for s in slots:
        if s not in ("__dict__", "__weakref__") and hasattr(v, s):
            found[s] = getattr(v, s)
    if not found and not hasattr(v, "__dict__") and not slots:
        return None
    return sorted(found.items())


@dataclass(frozen=True)
class Stable:
    """A row argument whose repr is the same in every process: the sweep's fingerprint reads
    the row's arguments by repr, and an address in it (a function's, an object's) would
    make a resumed sweep take its own chunks for another sweep's."""

    value: Any

    def __post_init__(self) -> None:
        _stable_repr(self.value)  # what cannot be described is refused before the sweep

    def __repr__(self) -> str:
        return _stable_repr(self.value)


def _plant_of(plant: Any, case: Mapping[str, Any]) -> Any:
    """The grid point's plant: ``plant`` with the case's parameter axes applied."""
    changes = {k: float(case[k]) for k in PLANT_AXES[:-1] if k in case}
    if "damping_ratio" in case:  # Shahbazi 2017's xi0 = b / (2 sqrt(m k))
        m, k = changes.get("m", plant.m), changes.get("k", plant.k)
        changes["b"] = 2.0 * float(case["damping_ratio"]) * math.sqrt(m * k)
    return plant.replace(**changes) if changes else plant


def _start(plant: Any, case: Mapping[str, Any]) -> tuple[float, ...]:
    """The grid point's start: an apex ``(y, v)``, or a VLO ``(y, v, dy)`` (NaN v: the energy
    level does not reach the height)."""
    if not isinstance(plant, BSLIP):
        c = read_case(case, ("apex_height", "apex_speed"))
        return (float(c["apex_height"]), float(c["apex_speed"]))
    y, dy = float(case["vlo_height"]), float(case.get("vlo_vertical_speed", 0.0))
    if "vlo_energy" in case:
        return (y, plant.level_speed(float(case["vlo_energy"]), y, dy), dy)
    return (y, float(case["vlo_speed"]), dy)


_NAMES = ("height", "speed", "vertical_speed")


def roa_row(
    case: Mapping[str, float],
    *,
    plant: Stable,
    controller: Stable,
    n_strides: int,
    target: tuple[float, ...] | str | None = None,
    disturbances: Stable | None = None,
    measure: Stable | None = None,
    method: str = "exact",
    stiffness_reset: bool = True,
) -> dict[str, Any]:
    """``n_strides`` strides of the closed loop from one grid point, as a sweep row.

    ``plant`` the base plant (parameter axes of ``case`` applied), ``controller`` its
    factory, ``target`` a state, ``"start"`` (the grid point's own start, Shahbazi 2017's
    ``s*``) or None; ``measure(run, controller)`` adds columns (``(None, None)`` for a
    start the energy level does not reach). The row: ``status`` (the first failure's,
    ``"ok"``, or ``"unreachable"``), ``strides`` completed, the last apex (VLO)
    ``final_height`` [m], ``final_speed`` [m/s] (``final_vertical_speed``), the errors
    from the target (``error_*``, NaN without one), ``wall_s`` the run's time [s].
    ``stiffness_reset=False``: a walker carries its updated stiffness over to the next
    step (:func:`~slipoc.closed_loop.run_closed_loop`'s).
    """
    v = int(case["variant"]) if "variant" in case else None

    def pick(x: Any) -> Any:  # the value of this case's variant (a tuple of them)
        return x if v is None else x[v]

    p = _plant_of(pick(plant.value), case)
    start = _start(p, case)
    tg: tuple[float, ...] | None = (
        start if target == "start" else None if target is None else tuple(map(float, target))
    )
    dims = len(start)
    row: dict[str, Any] = {"status": "unreachable", "strides": 0}
    row.update({f"final_{n}": math.nan for n in _NAMES[:dims]})
    row.update({f"error_{n}": math.nan for n in _NAMES[:dims]})
    row["wall_s"] = math.nan
    extra = measure.value if measure is not None else None
    if not math.isfinite(start[1]):
        row.update(extra(None, None) if extra else {})
        return row
    inputs = {k: float(case[k]) for k in INPUT_AXES if k in case}
    factory = pick(controller.value)
    if inputs:
        factory = FixedInputs(**{**vars(factory), **inputs})
    t0 = time.perf_counter()
    ctrl = None
    if method == "exact":
        ctrl = factory(p)
        dist = () if disturbances is None else pick(disturbances.value)
        goal = start if tg is None else tg
        cl = run_closed_loop(
            p, ctrl, start, goal, n_strides, disturbances=dist, stiffness_reset=stiffness_reset
        )
        run = cl.run
    else:  # a map plant with fixed inputs: the map's strides (the loop is exact only)
        u = factory(p).inputs
        kw = {"vlo_vertical_speed": start[2]} if dims == 3 else {}
        run = p.simulate(n_strides, start[0], start[1], lambda i, apex: u, method=method, **kw)
        cl = run
    last = run.events[-1]
    state = (last.y, last.dx, last.dy)[:dims]
    row.update(status=run.status, strides=run.n_completed, wall_s=time.perf_counter() - t0)
    row.update({f"final_{n}": float(v) for n, v in zip(_NAMES, state, strict=False)})
    if tg is not None:
        row.update({f"error_{n}": s - t for n, s, t in zip(_NAMES, state, tg, strict=False)})
    row.update(extra(cl, ctrl) if extra else {})
    return row


@dataclass(frozen=True)
class RegionOfAttraction:
    """The grid, each run's outcome and the criterion's verdict.

    ``inside`` (shape: the axes' lengths, in the order of ``axes``) marks the grid
    points that meet the criterion; ``columns`` holds the sweep's rows
    (:func:`roa_row`) and the grid's columns in grid order (the first axis slowest).
    ``heights`` and ``speeds`` are the start axes (``speeds`` empty on energy levels).
    """

    heights: np.ndarray
    speeds: np.ndarray
    inside: np.ndarray
    columns: dict
    criterion: str
    n_strides: int
    axes: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def fraction(self) -> float:
        """The share of grid points inside the region."""
        return float(self.inside.mean())

    def grid_of(self, name: str) -> np.ndarray:
        """The column ``name`` (a row key or an axis) shaped as the grid."""
        return np.asarray(self.columns[name]).reshape(self.inside.shape)


def _controller_of(
    controller: Any, touchdown_angle: Any, decompression_stiffness: Any
) -> tuple[Any, dict[str, np.ndarray]]:
    """The factory, and the fixed inputs given as axes (arrays), checked."""
    fixed = touchdown_angle is not None
    if (controller is None) == (not fixed):
        raise InvalidParameterError(
            "controller", controller, "either a controller or a fixed touchdown_angle, not both"
        )
    if not fixed:
        if decompression_stiffness is not None:
            raise InvalidParameterError(
                "decompression_stiffness", decompression_stiffness, "None with a controller"
            )
        if isinstance(controller, str):  # the shorthand: deadbeat control on this map
            return DeadbeatFactory(controller), {}
        if not callable(controller):
            raise InvalidParameterError(
                "controller", controller, "a map name or a picklable factory (plant) -> Controller"
            )
        return controller, {}
    axes: dict[str, np.ndarray] = {}
    scalars: dict[str, float | None] = {}
    for name, v in (
        ("touchdown_angle", touchdown_angle),
        ("decompression_stiffness", decompression_stiffness),
    ):
        if v is not None and np.ndim(v) > 0:
            axes[name] = _axis(name, v)
        else:
            scalars[name] = None if v is None else float(v)
    th = scalars.get("touchdown_angle", math.nan)
    return FixedInputs(math.nan if th is None else th, scalars.get("decompression_stiffness")), axes


def region_of_attraction(
    model: Any,
    heights: Any,
    speeds: Any = None,
    *,
    n_strides: int,
    criterion: str = "target",
    target: tuple[float, ...] | str | None = None,
    tolerance: tuple[float, ...] = (0.01, 0.01),
    controller: Any = None,
    touchdown_angle: Any = None,
    decompression_stiffness: Any = None,
    energies: Any = None,
    vertical_speeds: Any = None,
    parameters: Mapping[str, Any] | None = None,
    disturbances: Sequence[Any] = (),
    measure: Measure | None = None,
    plant: str = "exact",
    variants: Sequence[Variant] = (),
    stiffness_reset: bool = True,
    **sweep_options: Any,
) -> RegionOfAttraction:
    """Run the closed loop from every point of the grid and apply the criterion.

    Parameters
    ----------
    model : slipoc.SLIP, slipoc.BSLIP or slipoc.ActuatedSLIP
        The plant, integrated exactly; the grid's parameter axes replace its values. An
        ActuatedSLIP starts at the apex with its leg vertical and takes a controller
        factory (:class:`~.controllers.FlatQPFactory`).
    heights, speeds : increasing arrays
        Initial apex (VLO) heights [m] and speeds [m/s]; a walker's speeds may be
        replaced by ``energies`` [J] (the VLO energy levels, Shahbazi 2017 s.6: the
        speed follows from the level; a height the level does not reach is
        ``"unreachable"``) and given ``vertical_speeds`` [m/s] (default 0).
    controller : str or callable
        A picklable factory ``(plant) -> Controller`` (:mod:`.controllers`), or a map
        name, the shorthand of ``DeadbeatFactory(map)`` (Ankarali 2010 s.5.2).
    touchdown_angle, decompression_stiffness : float or increasing array
        Fixed inputs instead of a controller ([rad], [N/m], None: k); an array is a
        grid axis (Shahbazi 2017 footnote 8's constant-angle scan).
    target : state, "start" or None
        What the controller tracks and ``"target"`` measures; ``"start"``: each grid
        point's own start (Shahbazi 2017's choice).
    tolerance : (height [m], speed [m/s][, vertical speed [m/s]])
    parameters : mapping of plant parameter to increasing array
        Plant axes (:data:`PLANT_AXES`, e.g. ``{"damping_ratio": [0.05, 0.1]}``).
    disturbances : sequence of slipoc.closed_loop.Disturbance
        Applied in every run (:func:`~slipoc.closed_loop.run_closed_loop`).
    measure : callable, optional
        ``(ClosedLoopRun, controller) -> dict`` of extra columns (module level, picklable;
        the same keys for every row, also when called with ``(None, None)`` for an
        unreachable start; on a map plant ``(Run, None)``).
    plant : str
        The stride method of fixed inputs: ``"exact"`` (the closed loop) or a map.
    variants : sequence of Variant
        Closed loops compared on the same grid in one sweep (Chen 2020 Figs. 4-5: two
        controllers, two disturbances): each replaces the call's model, controller or
        disturbances; the grid gains a ``variant`` axis (the index, slowest).
    stiffness_reset : bool
        A walker only: False carries the stiffness set by the update (63) at a step's
        virtual bottom over to the following steps (Shahbazi 2017 Fig. 10's option;
        :func:`~slipoc.closed_loop.run_closed_loop`).

    The other keywords (``out``, ``workers``, ``scheduler``, ``chunk_size`` (default
    50), ``progress``) go to :func:`slipoc.sim.sweep.sweep`. The grid's order:
    variants, energies, heights, speeds, vertical speeds, the parameter axes, the input
    axes.
    """
    # (an np.integer too, as run_closed_loop takes: a count read from an array)
    if isinstance(n_strides, bool) or not isinstance(n_strides, numbers.Integral) or n_strides < 1:
        raise InvalidParameterError("n_strides", n_strides, "an integer >= 1")
    n_strides = int(n_strides)
    if criterion not in CRITERIA:
        raise InvalidParameterError("criterion", criterion, "one of " + ", ".join(CRITERIA))
    specs = list(variants) or [Variant()]
    if not all(isinstance(v, Variant) for v in specs):
        raise InvalidParameterError("variants", variants, "slipoc.viability.Variant objects")
    loops = [
        _loop(
            model if v.model is None else v.model,
            controller if v.controller is None else v.controller,
            touchdown_angle,
            decompression_stiffness,
            parameters,
            tuple(disturbances if v.disturbances is None else v.disturbances),
            plant,
        )
        for v in specs
    ]
    walking = isinstance(loops[0][0], BSLIP)
    if any(isinstance(lp[0], BSLIP) != walking for lp in loops):
        raise InvalidParameterError("variants", variants, "plants of one kind (apex or VLO starts)")
    input_axes = loops[0][3]
    if not isinstance(stiffness_reset, bool) or (not stiffness_reset and not walking):
        raise InvalidParameterError(
            "stiffness_reset", stiffness_reset, "True, or False with a slipoc.BSLIP"
        )
    # Only a carried stiffness is passed on: the default keeps the row (and so the
    # fingerprint of existing checkpoints) as it was.
    carry: dict[str, Any] = {} if stiffness_reset else {"stiffness_reset": False}
    if criterion == "target" and target is None:
        raise InvalidParameterError("target", target, "a target state for 'target'")
    if target is None and any(not isinstance(lp[1], FixedInputs) for lp in loops):
        raise InvalidParameterError("target", target, "a target state for the controller")
    dims = 3 if walking else 2
    # (``target != "start"`` first would compare an array elementwise)
    if target is not None and not (isinstance(target, str) and target == "start"):
        if isinstance(target, str) or np.ndim(target) != 1 or len(target) not in range(2, dims + 1):
            raise InvalidParameterError("target", target, f"'start' or {dims} numbers at most")
        try:
            target = tuple(float(t) for t in target)
        except (TypeError, ValueError):
            raise InvalidParameterError("target", target, "finite numbers") from None
        if not all(math.isfinite(t) for t in target):
            raise InvalidParameterError("target", target, "finite numbers")
    try:
        tol = tuple(float(t) for t in tolerance)
    except (TypeError, ValueError):  # a scalar, or not numbers
        raise InvalidParameterError(
            "tolerance", tolerance, f"2 to {dims} positive numbers"
        ) from None
    if len(tol) not in range(2, dims + 1) or not all(t > 0 for t in tol):
        raise InvalidParameterError("tolerance", tolerance, f"2 to {dims} positive numbers")
    if isinstance(target, tuple) and len(tol) > len(target):
        # a tolerance on a component the target leaves free compares with NaN: all outside
        raise InvalidParameterError(
            "tolerance", tolerance, f"at most as many numbers as the target ({len(target)})"
        )
    for lp in loops:
        _check_flat_target(lp[1], target)
    starts = _start_axes(walking, heights, speeds, energies, vertical_speeds)
    params = {k: _axis(f"parameters.{k}", v) for k, v in (parameters or {}).items()}
    bad = sorted(set(params) - set(PLANT_AXES))
    if bad:
        raise InvalidParameterError("parameters", bad, "plant parameters of " + str(PLANT_AXES))
    if variants:  # the slowest axis: each variant's grid is one block of the sweep
        starts = {"variant": np.arange(len(loops), dtype=float), **starts}
        picks: tuple[Any, ...] = tuple(zip(*(lp[:3] for lp in loops), strict=True))
        model_s, factory, dist_s = picks
    else:
        model_s, factory, dist_s = loops[0][:3]
    axes = {**starts, **params, **input_axes}
    row = functools.partial(
        roa_row,
        plant=Stable(model_s),
        controller=Stable(factory),
        n_strides=n_strides,
        target=target,
        disturbances=Stable(dist_s) if variants or dist_s else None,
        measure=None if measure is None else Stable(measure),
        method=plant,
        **carry,
    )
    cols = run_grid(row, grid(**axes), 50, {"unit": "runs", **sweep_options})
    ok = (cols["status"] == "ok") & (cols["strides"] == n_strides)
    if criterion == "target":
        for name, t in zip(_NAMES, tol, strict=False):
            ok &= np.abs(cols[f"error_{name}"]) <= t
    shape = tuple(len(a) for a in axes.values())
    h = axes["vlo_height" if walking else "apex_height"]
    v = axes.get("vlo_speed" if walking else "apex_speed", np.array([]))
    return RegionOfAttraction(h, v, ok.reshape(shape), cols, criterion, n_strides, axes)


@dataclass(frozen=True)
class Variant:
    """One closed loop of several compared on the same grid (:func:`region_of_attraction`'s
    ``variants``): its ``model``, ``controller`` (factory) and ``disturbances``; None takes
    the call's own."""

    model: Any = None
    controller: Any = None
    disturbances: Sequence[Any] | None = None


def _loop(
    model: Any,
    controller: Any,
    touchdown_angle: Any,
    decompression_stiffness: Any,
    parameters: Mapping[str, Any] | None,
    disturbances: tuple[Any, ...],
    plant: str,
) -> tuple[Any, Any, tuple[Any, ...], dict[str, np.ndarray]]:
    """One closed loop checked: ``(model, factory, disturbances, fixed-input axes)``."""
    if isinstance(model, str) or not callable(getattr(model, "replace", None)):
        raise InvalidParameterError(
            "model", model, "a slipoc.SLIP, a slipoc.BSLIP or a slipoc.ActuatedSLIP"
        )
    if isinstance(model, ActuatedSLIP):
        _check_actuated(controller, touchdown_angle, decompression_stiffness, parameters)
        _check_actuated_disturbances(disturbances)
    for d in disturbances:  # a disturbance that refuses the plant does so before the sweep
        d.plant(model)
    if isinstance(model, BSLIP) and decompression_stiffness is not None:
        raise InvalidParameterError(  # a walker's only input is its angle
            "decompression_stiffness", decompression_stiffness, "None for a walking plant"
        )
    factory, input_axes = _controller_of(controller, touchdown_angle, decompression_stiffness)
    if plant != "exact" and controller is not None:
        raise InvalidParameterError("plant", plant, "'exact' with a controller (the closed loop)")
    if plant != "exact" and plant not in getattr(model, "METHODS", ()):
        raise InvalidParameterError("plant", plant, f"one of {getattr(model, 'METHODS', ())}")
    if plant != "exact" and disturbances:
        raise InvalidParameterError("disturbances", disturbances, "none on a map plant")
    return model, factory, disturbances, input_axes


def _check_actuated(
    controller: Any,
    touchdown_angle: Any,
    decompression_stiffness: Any,
    parameters: Mapping[str, Any] | None,
) -> None:
    """An ActuatedSLIP runs the law its controller decides (Chen 2020 s.III: the swing and the
    stance QP), so it takes a controller factory and no fixed inputs; its leg has no damper."""
    for name, v in (
        ("touchdown_angle", touchdown_angle),
        ("decompression_stiffness", decompression_stiffness),
    ):
        if v is not None:
            raise InvalidParameterError(
                name, v, "None with an ActuatedSLIP (its controller's law drives it)"
            )
    if controller is None or isinstance(controller, str):
        raise InvalidParameterError(
            "controller", controller, "a factory of an ActuatedSLIP controller (FlatQPFactory)"
        )
    bad = sorted(set(parameters or {}) & {"b", "damping_ratio"})
    if bad:
        raise InvalidParameterError(
            "parameters", bad, "m, k, l0 or g with an ActuatedSLIP (its leg has no damper)"
        )


def _check_flat_target(factory: Any, target: Any) -> None:
    """The flat-QP controller steers to its options' ``target_apex`` whatever the loop's target
    is (Chen 2020 s.III-C), so another target would mark every run ``control_failed``."""
    if not isinstance(factory, FlatQPFactory):
        return
    aim = tuple(float(t) for t in factory.options.target_apex)
    # (the loop's own check, closed_loop.actuated, at 1e-12)
    if not isinstance(target, tuple) or not np.allclose(target, aim, rtol=0.0, atol=1e-12):
        raise InvalidParameterError(
            "target",
            target,
            f"{aim}: a FlatQPFactory's target is its options' target_apex",
        )


def _check_actuated_disturbances(disturbances: Sequence[Any]) -> None:
    """What :func:`slipoc.closed_loop.run_closed_loop` refuses with an ActuatedSLIP (flat
    ground; Chen 2020 s.IV-B's noise is on the speeds), refused before the sweep starts."""
    for d in disturbances:
        if isinstance(d, TerrainPreview):
            raise InvalidParameterError(
                "disturbances", "TerrainPreview", "none with an ActuatedSLIP (flat ground)"
            )
        if isinstance(d, MeasurementNoise) and d.height != 0.0:
            raise InvalidParameterError(
                "MeasurementNoise.height", d.height, "0 with an ActuatedSLIP (speeds only)"
            )


def _start_axes(
    walking: bool, heights: Any, speeds: Any, energies: Any, vertical_speeds: Any
) -> dict[str, np.ndarray]:
    """The start axes in grid order, checked (the running SLIP: heights x speeds)."""
    pre = "vlo" if walking else "apex"
    if not walking and (energies is not None or vertical_speeds is not None):
        what = "energies" if energies is not None else "vertical_speeds"
        raise InvalidParameterError(
            what, energies, "None for a running or actuated plant (apex starts)"
        )
    if (speeds is None) == (energies is None):
        raise InvalidParameterError("speeds", speeds, "either speeds or (walking) energies")
    axes = {} if energies is None else {"vlo_energy": _axis("energies", energies)}
    axes[f"{pre}_height"] = _axis("heights", heights)
    if speeds is not None:
        axes[f"{pre}_speed"] = _axis("speeds", speeds)
    if vertical_speeds is not None:
        axes["vlo_vertical_speed"] = _axis("vertical_speeds", vertical_speeds)
    return axes


__all__ = [
    "CRITERIA",
    "INPUT_AXES",
    "PLANT_AXES",
    "RegionOfAttraction",
    "Stable",
    "Variant",
    "region_of_attraction",
    "roa_row",
]
