"""``GaitOCP``: a composable hybrid OCP of a SLIP model over a sequence of strides.

The problem is stated the way it is written on paper (casadi.Opti, rockit)::

    ocp = GaitOCP(leg, ["exact"] * 3 + ["damped"] * 7, terrain=Steps(...), stones=[...])
    ocp.set_start(y=1.6, dx=3.0)
    y_ref = ocp.parameter(10, name="y_ref", value=1.6)
    ocp.add_objective(ca.sumsqr(stack(ocp.apex[1:], "y") - y_ref))
    ocp.subject_to(ocp.leg_force(0) <= 40 * leg.m * leg.g, name="force_limit")
    sol = ocp.solve()

The SLIP-specific work is done here: apex nodes 0..N (the start a parameter,
the rest decision variables tied to each stride's end by continuity, i.e.
multiple shooting over strides), per-stride inputs with bounds, each stride's
transcription (:mod:`.phases`: exact phases with free durations and guards,
or an analytic map), the ground under every touchdown from the terrain at the
foot's x (:mod:`.terrain`) and stepping stones and keep-out boxes. What is
model-specific (the node's fields, the inputs, the guess, the replay) comes
from the model's family (:mod:`.family`: the running SLIP, :mod:`.walking`:
the bipedal walker).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np
import numpy.typing as npt

from ...errors import InvalidParameterError
from .family import family_of
from .nlp import NLPParts
from .phases import StrideNodes
from .quantities import Handle, Handles, UnavailableQuantityError, UnknownQuantityError
from .settings import GaitOCPOptions
from .solution import GaitSolution, solve_nlp
from .stones import one_hot, solve_footholds, steps_of, stone_rows
from .terrain import Box, Flat, Steps, StrideHeights, Terrain, arc_height, as_terrain

if TYPE_CHECKING:
    from ...bslip import BSLIP
    from ...slip import SLIP

#: A bound of :meth:`GaitOCP.bounded`: a number, a parameter expression or None (none).
Bound = ca.SX | float | None
#: A mark of :meth:`GaitOCP.checkpoint`: the NLP's, and the number of cost terms.
Checkpoint = tuple[tuple[int, int, int, int], int]

_HAS_FORCE = "an exact stride has it"
_CMP = {ca.OP_LE: (-np.inf, 0.0), ca.OP_LT: (-np.inf, 0.0), ca.OP_EQ: (0.0, 0.0)}


class _Bounded:
    def __init__(self, lower: Bound, expr: ca.SX, upper: Bound) -> None:
        self.lower, self.expr, self.upper = lower, expr, upper


class GaitOCP:
    """N strides (or walking steps) of a SLIP model as one NLP, stated with named handles.

    Parameters
    ----------
    leg : slipoc.SLIP or slipoc.BSLIP
        The model (mass [kg], stiffness [N/m], rest length [m], damping [N s/m]).
    strides : int or sequence
        The stride count (each of ``options.transcription``) or one transcription
        per stride, mixable: running ``"exact"``, ``"geyer"``, ``"damped"``,
        ``"improved"`` (:class:`~.phases.ExactStride`, :class:`~.phases.MapStride`);
        walking ``"exact"``, ``"um"``, ``"pb"`` (:class:`~.walking.WalkingStep`,
        :class:`~.walking.WalkingMapStep`).
    terrain : None, float, Terrain or casadi.Function
        The ground height profile h(x) [m] (default flat at 0).
    stones : sequence of int or "auto", optional
        With a :class:`~.terrain.Steps` terrain: the stone (segment) index each
        stride's foot must land on (``stone_margin`` [m] inside its edges), a
        parameter (:meth:`assign_stones`); ``"auto"``: chosen by
        :meth:`solve_footholds` (:mod:`.stones`).
    options : GaitOCPOptions, optional; keywords override its fields.

    Handles (SX): ``apex[i]`` (i = 0..N; ``.t .x .y .dx .dy``), ``touchdown[i]``,
    ``bottom[i]``, ``liftoff[i]`` (also ``.r .theta .rdot .thetadot``),
    ``foot[i]`` (``.x .y``), ``inputs[i]`` (``.touchdown_angle`` [rad],
    ``.decompression_stiffness`` [N/m], ``.liftoff_length`` [m]),
    ``ground[i]`` [m], :meth:`duration`, :meth:`leg_force`, :meth:`ground_reaction`,
    :meth:`stance_times`. A walker's nodes are VLOs (``.dy`` a decision) and its
    inputs ``.touchdown_angle`` [rad] and ``.stiffness_update`` [N/m].

    Examples
    --------
    >>> import slipoc
    >>> from slipoc.ocp.gait import GaitOCP
    >>> leg = slipoc.SLIP(m=1.0, k=1500.0, l0=1.0, b=0.1 * 2 * 1500.0 ** 0.5)
    >>> ocp = GaitOCP(leg, 3)
    >>> ocp.set_start(y=1.6, dx=3.0)
    >>> ocp.add_objective((ocp.apex[3].dx - 3.5) ** 2)
    >>> sol = ocp.solve()
    >>> sol.status, round(float(sol.value(ocp.apex[3].dx)), 4)
    ('ok', 3.5)
    """

    def __init__(
        self,
        leg: SLIP | BSLIP,
        strides: Any,  # an int or a sequence of transcriptions, checked below
        *,
        terrain: Terrain | ca.Function | float | None = None,
        stones: Sequence[int] | str | None = None,
        stone_margin: float = 0.0,
        options: GaitOCPOptions | None = None,
        **settings: Any,
    ) -> None:
        unknown = sorted(set(settings) - set(GaitOCPOptions.__dataclass_fields__))
        if unknown:
            raise InvalidParameterError(unknown[0], settings[unknown[0]], "a GaitOCPOptions field")
        o = options or GaitOCPOptions()
        self.options = dataclasses.replace(o, **settings) if settings else o
        o = self.options
        self.family = family_of(leg)
        if isinstance(strides, (int, np.integer)) and not isinstance(strides, bool):
            if strides < 1:
                raise InvalidParameterError("strides", strides, "an integer >= 1 or a sequence")
            # A family with one transcription (the actuated SLIP) names its own default.
            default = getattr(self.family, "default_transcription", o.transcription)
            strides = [default] * int(strides)
        if isinstance(strides, str) or not hasattr(strides, "__len__") or len(strides) == 0:
            raise InvalidParameterError("strides", strides, "an integer >= 1 or a sequence")
        self.strides = [self.family.transcription(s, o) for s in strides]
        if hasattr(self.family, "check_strides"):
            self.family.check_strides(leg, o, self.strides)
        self.N = len(self.strides)
        self.leg = leg
        self.terrain: Terrain = as_terrain(terrain)
        self.family.check_terrain(self.terrain)
        self._leg = self.family.context(leg, o)
        self.nlp = NLPParts(shared=o.shared_phases)
        self._objective: list[tuple[str, ca.SX, bool]] = []  # (name, expr, least squares)
        self._last: GaitSolution | None = None
        self._solvers: dict[tuple[Any, ...], tuple[ca.Function, float]] = {}
        self._version = 0
        self._user_init: set[str] = set()
        self._stones = self._check_stones(stones, stone_margin)
        self._build()

    # -- structure ------------------------------------------------------------------------
    def _check_stones(self, stones: Sequence[int] | str | None, margin: float) -> list[int] | None:
        self.stone_margin = 0.0
        if stones is None:
            return None
        if not isinstance(self.terrain, Steps):
            raise InvalidParameterError("stones", stones, "given with a Steps terrain")
        if not (isinstance(margin, (int, float)) and math.isfinite(margin) and margin >= 0):
            raise InvalidParameterError("stone_margin", margin, "a finite number >= 0")
        self.stone_margin = float(margin)
        if isinstance(stones, str):
            if stones != "auto":
                raise InvalidParameterError("stones", stones, '"auto" or stone indices')
            return [0] * self.N  # chosen by solve_footholds
        return list(stones)

    def _build(self) -> None:
        nlp, fam = self.nlp, self.family
        fields = list(fam.node)
        start = nlp.parameter("start", 1 + len(fields), [0.0] + [fam.node[f][2] for f in fields])
        for name, sym in self.terrain.symbols.items():
            nlp.adopt(f"terrain.{name}", sym, self.terrain.values[name])
        if isinstance(self.terrain, StrideHeights) and self.terrain.values["h"].size != self.N:
            raise InvalidParameterError(
                "terrain", self.terrain.values["h"].tolist(), f"{self.N} heights (one per stride)"
            )
        self._start = start
        self._assignment = None
        if self._stones is not None:
            n = steps_of(self).n_stones
            self._assignment = nlp.parameter(
                "stones.assignment", self.N * n, one_hot(self._stones, self.N, n)
            )
        node0 = {f: start[1 + j] for j, f in enumerate(fields)}
        if self.options.free_start:  # a periodic-gait search: the start is a decision too
            node0 = {f: nlp.variable(f"apex[0].{f}", 1, *fam.node[f]) for f in fields}
        apex = [Handle("apex[0]", {"t": ca.SX(0), "x": start[0], "dy": ca.SX(0), **node0})]
        self._nodes: list[StrideNodes] = []
        inputs: list[Handle] = []
        ground: list[ca.SX] = []
        for i, tr in enumerate(self.strides):
            pre = f"stride[{i}]"
            uh = fam.inputs(nlp, pre, self._leg, inputs[-1] if inputs else None)
            h, needs_tie = self._ground(i)
            # A walker's hind foot stands on the last step's ground (the start's for the first).
            uh.context["ground_before"] = ground[-1] if ground else self._start_ground()
            # dh/dx of the ground under a foot at x [-] (0 where the ground is not h(x)).
            uh.context["ground_slope"] = self._slope if needs_tie else (lambda x: 0.0)
            nodes = tr.build(nlp, pre, self._leg, apex[i], uh, h)
            if needs_tie:  # the ground under the foot is the terrain there (h is a variable)
                nlp.constraint(f"{pre}.ground", h - self.terrain.height(nodes.foot_x))
            if self._assignment is not None:
                _, lo, hi = stone_rows(steps_of(self), self._assignment, i, self.stone_margin)
                nlp.constraint(
                    f"{pre}.foothold", ca.vertcat(nodes.foot_x - lo, hi - nodes.foot_x), 0, np.inf
                )
            node = {f: nlp.variable(f"apex[{i + 1}].{f}", 1, *fam.node[f]) for f in fields}
            nlp.constraint(
                f"{pre}.continuity", ca.vertcat(*(node[f] - nodes.end[f] for f in fields))
            )
            apex.append(
                Handle(
                    f"apex[{i + 1}]", {"t": nodes.end.t, "x": nodes.end.x, "dy": ca.SX(0), **node}
                )
            )
            self._nodes.append(nodes)
            inputs.append(uh)
            ground.append(h)
        self.apex = Handles("apex", apex)
        self.inputs = Handles("inputs", inputs)
        self.ground = Handles("ground", ground)
        self.touchdown = Handles("touchdown", [n.touchdown for n in self._nodes])
        self.bottom = Handles("bottom", [n.bottom for n in self._nodes])
        self.liftoff = Handles("liftoff", [n.liftoff for n in self._nodes])
        self.foot = Handles(
            "foot",
            [
                Handle(f"foot[{i}]", {"x": n.foot_x, "y": ground[i]})
                for i, n in enumerate(self._nodes)
            ],
        )

    def _ground(self, i: int) -> tuple[ca.SX, bool]:
        """The ground height under stride i's foot, and whether it must be tied to h(x)."""
        t = self.terrain
        if isinstance(t, StrideHeights):
            return t.at_stride(i), False
        if isinstance(t, Flat):
            return t.symbols["height"][0], False
        if self._assignment is not None:  # on its stone the ground is the stone's height
            return stone_rows(steps_of(self), self._assignment, i, 0.0)[0], False
        return self.nlp.variable(f"stride[{i}].ground_height", 1, -np.inf, np.inf, 0.0), True

    def _slope(self, x: ca.SX) -> ca.SX:
        """The terrain's slope dh/dx [-] at ``x`` (SX)."""
        X = ca.SX.sym("x")
        return ca.substitute(ca.jacobian(self.terrain.height(X), X), X, x)

    def _start_ground(self) -> ca.SX:
        """The ground under the start node (at its x), for a walker's first hind foot."""
        t = self.terrain
        if isinstance(t, Flat):
            return t.symbols["height"][0]
        if isinstance(t, StrideHeights):  # (not a function of x: a walker refuses it)
            return t.at_stride(0)
        return t.height(self._start[0])

    def _stride(self, i: int) -> int:
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not -self.N <= i < self.N:
            raise UnknownQuantityError(f"stride {i}", i, f"an index in [0, {self.N - 1}]")
        return int(i) % self.N

    # -- quantities -----------------------------------------------------------------------
    def duration(self, i: int, phase: str) -> ca.SX:
        """Duration [s] of ``phase`` of stride ``i`` (running: :data:`~.phases.PHASES`)."""
        n = self._nodes[self._stride(i)]
        if phase not in n.durations:
            raise UnknownQuantityError(f"duration {phase!r}", phase, f"one of {list(n.durations)}")
        return n.durations[phase]

    def leg_force(self, i: int, leg: str | None = None) -> ca.SX:
        """Axial leg force [N], ``k (l0 - r) - b rdot`` (Ankarali 2010 eq. (14)), along stance.

        Running: at the integration grid of compression then decompression (the
        liftoff state last). Walking (Shahbazi 2017 (1)): ``leg="hind"`` from the
        VLO through SS and DS to its liftoff, ``leg="fore"`` from touchdown
        through DS and SS to the next VLO, each ``3 n + 1`` phase grid points
        (the virtual bottom's with the updated stiffness); ``None``: both,
        hind then fore. An exact stride only: a map stride has no stance
        trajectory (:class:`UnavailableQuantityError`).
        """
        return self._stance(i, leg, 0, "leg_force")

    def _stance(self, i: int, leg: str | None, part: int, what: str) -> ca.SX:
        """One of a stride's stance series (0: force, 1: times, 2: leg angle), per leg."""
        j = self._stride(i)
        n = self._nodes[j]
        series = (n.leg_force, n.stance_times, n.extra.get("leg_angle"))[part]
        if series is None:
            raise UnavailableQuantityError(what, j, n.kind, _HAS_FORCE)
        legs = n.extra.get("legs", {})
        if leg is None:
            return series
        if leg not in legs:
            raise UnknownQuantityError(f"{what} leg", leg, f"None or one of {list(legs)}")
        return legs[leg][part]

    def ground_reaction(self, i: int, leg: str | None = None) -> Handle:
        """Ground reaction force on the foot's contact [N] along stance: ``.x``, ``.y``.

        The massless leg transmits only its axial force (Ankarali 2010 (14)), so
        the ground pushes the mass with ``F (-sin(theta), cos(theta))`` (theta
        from the vertical, foot ahead positive) at the :meth:`leg_force`
        samples (a walker's per ``leg``, as there); a friction cone is
        ``|x| <= mu y``. Exact strides only. An actuated stride's leg also
        carries the hip torque's normal force ``u2 / l`` (Chen 2020;
        :mod:`.actuated`), which its transcription adds.
        """
        F = self.leg_force(i, leg)
        extra = self._nodes[self._stride(i)].extra
        if "ground_reaction" in extra:
            fx, fy = extra["ground_reaction"]
            return Handle(f"ground_reaction[{i}]", {"x": fx, "y": fy})
        th = self._stance(i, leg, 2, "ground_reaction")
        return Handle(f"ground_reaction[{i}]", {"x": -F * ca.sin(th), "y": F * ca.cos(th)})

    def stance_times(self, i: int, leg: str | None = None) -> ca.SX:
        """Times [s] of the :meth:`leg_force` samples (exact strides only; ``leg`` as there)."""
        return self._stance(i, leg, 1, "stance_times")

    @property
    def kinds(self) -> list[str]:
        """Each stride's transcription (``"exact"``, ``"map:damped"``, ...)."""
        return [n.kind for n in self._nodes]

    # -- stating the problem --------------------------------------------------------------
    def parameter(
        self, shape: int = 1, *, name: str | None = None, value: npt.ArrayLike = 0.0
    ) -> ca.SX:
        """A new parameter (``shape`` entries), set with :meth:`set_value`; a solve input."""
        n = self._size(shape, "shape")
        self._version += 1
        return self.nlp.parameter(name or f"parameter[{len(self.nlp.parameters)}]", n, value)

    def variable(
        self,
        shape: int = 1,
        *,
        name: str | None = None,
        lower: npt.ArrayLike = -np.inf,
        upper: npt.ArrayLike = np.inf,
        init: npt.ArrayLike = 0.0,
    ) -> ca.SX:
        """A new decision variable (a slack, a shared parameter to optimise) with bounds."""
        n = self._size(shape, "shape")
        self._version += 1
        return self.nlp.variable(
            name or f"variable[{len(self.nlp.variables)}]", n, lower, upper, init
        )

    @staticmethod
    def _size(shape: int, what: str) -> int:
        if isinstance(shape, bool) or not isinstance(shape, (int, np.integer)) or shape < 1:
            raise InvalidParameterError(what, shape, "an integer >= 1")
        return int(shape)

    @staticmethod
    def _scatter(blocks: Any, idx: npt.NDArray[Any], value: npt.ArrayLike, what: str) -> list[str]:
        """Write ``value`` (or one number, broadcast) at the flat indices ``idx`` of the
        blocks (parameters or variables); each touched block gets a fresh value array.
        Returns the touched blocks' names."""
        v = np.asarray(value, dtype=float).ravel()
        if v.size == 1:
            v = np.full(idx.size, float(v[0]))
        if v.size != idx.size or not np.all(np.isfinite(v)):
            raise InvalidParameterError(what, value, f"{idx.size} finite numbers")
        touched: list[str] = []
        for blk in blocks:
            sel = (idx >= blk.start) & (idx < blk.start + blk.size)
            if np.any(sel):
                blk.value = blk.value.copy()
                blk.value[idx[sel] - blk.start] = v[sel]
                touched.append(blk.name)
        return touched

    def set_value(self, param: ca.SX, value: npt.ArrayLike) -> None:
        """Set a parameter's value (its entries broadcast from a number)."""
        self._scatter(self.nlp.parameters, self.nlp.parameter_indices(param), value, "set_value")

    def set_start(self, *, y: float, dx: float, x: float = 0.0, dy: float = 0.0) -> None:
        """The initial node: height [m] (world frame), speed [m/s] >= 0, position [m].

        ``dy`` [m/s]: the walker's VLO vertical speed (a running apex has none).
        """
        given = {"x": x, "y": y, "dx": dx, "dy": dy}
        for name, v in given.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InvalidParameterError(f"start.{name}", v, "a finite number")
        if y <= 0 or dx < 0:
            raise InvalidParameterError("start", (y, dx), "y > 0 and dx >= 0")
        fields = list(self.family.node)
        if dy != 0.0 and "dy" not in fields:
            raise InvalidParameterError("start.dy", dy, "0 (an apex has no vertical speed)")
        self.set_value(self._start, [x] + [given[f] for f in fields])
        if self.options.free_start:  # then the node is only the start's initial guess
            for blk in self.nlp.variables[: len(fields)]:
                f = blk.name.rpartition(".")[2]
                blk.value = np.clip([given[f]], blk.lower, blk.upper)

    @property
    def start(self) -> ca.SX:
        """The initial apex parameter ``(x, y, dx)`` (with ``free_start``: x, and the guess)."""
        return self._start

    def set_initial(self, var: ca.SX, value: npt.ArrayLike) -> None:
        """Initial guess of decision variables (``ocp.inputs[2].touchdown_angle``, ...)."""
        touched = self._scatter(self.nlp.variables, self.nlp.indices(var), value, "set_initial")
        self._user_init.update(touched)
        self._last = None  # the user's guess wins over the warm start

    def set_initial_from(self, solution: GaitSolution) -> None:
        """Seed the guess from another OCP's solution (:func:`.initial.initial_from`)."""
        from .initial import initial_from

        initial_from(self, solution)

    def bounded(self, lower: Bound, expr: ca.SX, upper: Bound) -> _Bounded:
        """``lower <= expr <= upper`` for :meth:`subject_to` (numbers, parameters or None)."""
        return _Bounded(lower, expr, upper)

    def subject_to(self, constraint: ca.SX | _Bounded, name: str | None = None) -> None:
        """Add ``a <= b``, ``a >= b``, ``a == b`` (elementwise) or :meth:`bounded` constraints.

        ``name`` (default ``constraint[k]``) labels the group in the solution's
        report; a group that cannot be a constraint of this OCP (a number, a
        symbol of another problem) is an :class:`~slipoc.InvalidParameterError`.
        """
        label = name or f"constraint[{len(self.nlp.constraints)}]"
        if isinstance(constraint, _Bounded):
            e = ca.vec(ca.SX(constraint.expr))
            # Each side may be a number, a parameter expression or None (unbounded there).
            rows = [e - b for b in (constraint.lower,) if b is not None]
            rows += [b - e for b in (constraint.upper,) if b is not None]
            if not rows or not all(isinstance(r, ca.SX) for r in rows):
                raise InvalidParameterError(label, "bounded(...)", "numbers or SX bounds")
            expr = ca.vertcat(*rows)
            lo, hi = np.zeros(expr.numel()), np.full(expr.numel(), np.inf)
        else:
            if not isinstance(constraint, ca.SX):
                raise InvalidParameterError(label, constraint, "a comparison of SX expressions")
            c = ca.vec(constraint)
            rows, lows, highs = [], [], []
            for j in range(int(c.numel())):
                el = c[j]
                op = next((k for k in _CMP if el.is_op(k)), None)
                if op is None:
                    raise InvalidParameterError(
                        label, str(el), "a comparison (<=, >=, ==) of expressions of this OCP"
                    )
                rows.append(el.dep(0) - el.dep(1))
                lows.append(_CMP[op][0])
                highs.append(_CMP[op][1])
            expr = ca.vertcat(*rows)
            lo, hi = np.array(lows), np.array(highs)
        self._check_expression(expr, label, need_variable=True)
        self.nlp.constraint(label, expr, lo, hi)
        self._version += 1

    def _check_expression(self, expr: ca.SX, label: str, need_variable: bool = False) -> None:
        try:
            ca.Function("check", [self.nlp.x, self.nlp.p, self.nlp.y], [expr])
        except RuntimeError:
            raise UnknownQuantityError(
                label, str(expr)[:80], "an expression of this OCP's handles and parameters"
            ) from None
        if need_variable and not ca.depends_on(ca.vec(expr), ca.vertcat(self.nlp.x, self.nlp.y)):
            raise InvalidParameterError(label, str(expr)[:80], "dependent on a decision variable")

    def add_objective(self, expr: ca.SX | float, name: str | None = None) -> None:
        """Add a scalar cost term (terms add up, as rockit's ``add_objective``)."""
        e = ca.SX(expr)
        label = name or f"objective[{len(self._objective)}]"
        if e.numel() != 1:
            raise InvalidParameterError(label, e.shape, "a scalar expression")
        self._check_expression(e, label)
        self._objective.append((label, e, False))
        self._version += 1

    def add_least_squares(
        self, residual: ca.SX, name: str | None = None, weight: float = 1.0
    ) -> None:
        """Add ``weight * sum(residual^2)``; Gauss-Newton-able (``hessian="gauss-newton"``)."""
        r = ca.vec(ca.SX(residual))
        label = name or f"objective[{len(self._objective)}]"
        if not (isinstance(weight, (int, float)) and math.isfinite(weight) and weight >= 0):
            raise InvalidParameterError(f"{label}.weight", weight, "a finite number >= 0")
        self._check_expression(r, label)
        self._objective.append((label, math.sqrt(weight) * r, True))
        self._version += 1

    def checkpoint(self) -> Checkpoint:
        """A mark of the problem as stated so far (:meth:`rollback` returns to it)."""
        return self.nlp.checkpoint(), len(self._objective)

    def rollback(self, mark: Checkpoint) -> None:
        """Drop every variable, parameter, constraint and cost term added since ``mark``."""
        self.nlp.rollback(mark[0])
        del self._objective[mark[1] :]
        self._version += 1

    def minimize(self, expr: ca.SX | float) -> None:
        """Replace every cost term by ``expr`` (as ``casadi.Opti.minimize``)."""
        self._objective = []
        self.add_objective(expr, "objective")

    def avoid(self, box: Box, after: int, name: str | None = None) -> None:
        """Keep the body over ``box`` in the flight after stride ``after``'s liftoff.

        The box lies between that liftoff and the next touchdown (or the last
        apex) in x, and the ballistic arc (Ankarali 2010 s.2, closed form,
        concave in x) is ``box.margin`` above ``box.top`` at both x-edges, so
        it is above the whole box.
        """
        if not isinstance(box, Box):
            raise InvalidParameterError("box", box, "a slipoc.ocp.gait.Box")
        i = self._stride(after)
        lo = self.liftoff[i]
        land = self.touchdown[i + 1].x if i + 1 < self.N else self.apex[self.N].x
        label = name or f"obstacle[{i}]"
        edges = [
            arc_height(lo.x, lo.y, lo.dx, lo.dy, self.leg.g, x) for x in (box.x_min, box.x_max)
        ]
        expr = ca.vertcat(
            box.x_min - lo.x, land - box.x_max, *(e - box.top - box.margin for e in edges)
        )
        self.nlp.constraint(label, expr, 0.0, np.inf)
        self._version += 1

    # -- solving --------------------------------------------------------------------------
    def solve(
        self,
        *,
        solver: str | None = None,
        warm_start: bool = True,
        solver_options: dict[str, Any] | None = None,
    ) -> GaitSolution:
        """Solve; a :class:`~.solution.GaitSolution` with the status (never a silent failure).

        ``solver``: ``"ipopt"`` (default) or ``"sqp"``; ``warm_start`` starts
        from the last solution (primal and dual) when the problem is unchanged.
        """
        return solve_nlp(self, solver or self.options.solver, warm_start, solver_options)

    def guess(self) -> np.ndarray:
        """The initial guess of every variable (:func:`.initial.forward_guess`)."""
        return self.family.guess(self)

    def assign_stones(self, stones: Sequence[int]) -> None:
        """Put stride i's foot on stone ``stones[i]`` (a parameter: no rebuild)."""
        if self._assignment is None:
            raise InvalidParameterError("stones", stones, "an OCP built with stones=")
        self._stones = list(stones)
        self.set_value(self._assignment, one_hot(self._stones, self.N, steps_of(self).n_stones))

    def _assignment_value(self) -> np.ndarray:
        blk = next(b for b in self.nlp.parameters if b.name == "stones.assignment")
        return blk.value.copy()

    def solve_footholds(self, k: int = 3) -> GaitSolution:
        """Choose the stones: the best of the ``k`` cheapest heuristic assignments (.stones)."""
        return solve_footholds(self, k)

    def to_function(
        self,
        name: str,
        inputs: Sequence[ca.SX],
        outputs: Sequence[ca.SX],
        *,
        solver: str | None = None,
        solver_options: dict[str, Any] | None = None,
    ) -> ca.Function:
        """A parametric solver Function (see :func:`.solution.parametric_function`);
        ``solver_options`` as :meth:`solve`'s."""
        from .solution import parametric_function

        solver = solver or self.options.solver
        return parametric_function(self, name, inputs, outputs, solver, solver_options)
