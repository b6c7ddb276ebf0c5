"""The running SLIP's apex return map as a function of a named parameter or input.

The return map ``F(x; q)`` sends an apex ``x = (height [m], speed [m/s])`` to
the next one (the apex event of Ankarali 2010 s.2 as the Poincare section); ``q`` holds
the parameters a gait family is continued along (:data:`PARAMETERS`):

* ``touchdown_angle`` [rad] (from the vertical, docs/conventions.md; Seyfarth
  2002's angle of attack is ``pi/2 - touchdown_angle``),
* ``k`` [N/m], the leg stiffness (compression),
* ``b`` [N s/m], the leg damping,
* ``decompression_stiffness`` [N/m], ``k_d`` from bottom to liftoff (Ankarali
  2010's energy input); ``None`` ties it to ``k`` (then d/dk includes d/dk_d).

Jacobians ``A = dF/dx`` and ``P = dF/dq``:

* on an analytic map (``"geyer"``, ``"damped"``, ``"improved"``) by automatic
  differentiation of :func:`slipoc.maps.running.return_map`'s graph;
* on ``"exact"`` by the exact sensitivities of the stride
  (``finite_differences=False``; :func:`exact_jacobian`: forward sensitivities of
  the integrated stance phases plus the implicit-function derivatives of the
  touchdown, bottom, liftoff and apex times, :mod:`slipoc.sim.running_jacobian`;
  docs/analysis.md), or by central differences of the exact stride
  (``finite_differences=True``), run at a tight
  tolerance (rtol 1e-13: at the default 1e-10 the differences carry ~1e-6 noise).
  The two agree to ~1e-8 relative away from the domain's edges
  (tests/test_exact_jacobian.py); the sensitivities cost about one stride, the
  differences ``1 + 2 (2 + len(wrt))``.

Every value comes from the validated facade (:meth:`slipoc.SLIP.stride`): a
stride that fails (no touchdown, no flight, ...) or inputs the model refuses
(an overdamped leg on a map) give a :class:`MapValue` with ``ok = False`` and a
reason, never a smooth value from beyond the map's physical domain.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from ..codegen import FastCall
from ..errors import InvalidParameterError
from ..maps import running as _maps
from ..results import checked
from ..sim.running_jacobian import StrideJacobian, stride_jacobian
from ..slip import SLIP
from ..validation import check_bounded, check_choice

#: The parameters a return map is differentiated and continued along, in the order of ``q``.
PARAMETERS = ("touchdown_angle", "k", "b", "decompression_stiffness")

#: The tolerance the exact strides of the finite differences run at.
FD_RTOL = 1e-13
FD_ATOL = 1e-15
#: Relative central-difference step: with stride noise ~1e-13 the error is
#: ~ noise / h + h^2 ~ 1e-8 of the scale.
FD_STEP = 1e-5


def check_parameter(name: str) -> str:
    """``name`` if it is one of :data:`PARAMETERS`, else :class:`InvalidParameterError`."""
    if name not in PARAMETERS:
        raise InvalidParameterError("parameter", name, f"one of {', '.join(PARAMETERS)}")
    return name


@cache
def _map_function(method: str) -> ca.Function:
    """``(x, q, r) -> (next, A, P)`` with ``r = (m, l0, g, r_lo, r_min)``.

    :func:`slipoc.maps.running.return_map` called on symbols, so the Jacobian
    in ``k`` and ``b`` (parameters there) comes from the same graph.
    """
    x, q, r = ca.SX.sym("apex", 2), ca.SX.sym("q", 4), ca.SX.sym("r", 5)
    params = ca.vertcat(r[0], q[1], r[1], q[2], r[2], r[4])  # RunningParams.NAMES
    inputs = ca.vertcat(q[0], q[3], r[3], 0.0)  # StrideInputs.NAMES, flat ground
    nxt = _maps.return_map(method)(x, params, inputs)[0]
    return ca.Function(
        f"slip_family_map_{method}",
        [x, q, r],
        [nxt, ca.densify(ca.jacobian(nxt, x)), ca.densify(ca.jacobian(nxt, q))],
        ["apex", "q", "r"],
        ["apex_next", "A", "P"],
    )


@cache
def _fast(method: str) -> FastCall:
    return FastCall(_map_function(method))


@dataclass
class MapValue:
    """One evaluation: ``next`` apex (height, speed), ``A`` (2x2), ``P`` (2 x len(wrt)).

    ``ok`` is False when the stride fails or the model refuses the inputs;
    ``reason`` says why and the arrays are NaN.
    """

    ok: bool
    reason: str
    next: np.ndarray
    A: np.ndarray = field(default_factory=lambda: np.full((2, 2), np.nan))
    P: np.ndarray = field(default_factory=lambda: np.full((2, 0), np.nan))


class ReturnMap:
    """The apex return map of ``leg`` with the parameters of :data:`PARAMETERS`.

    Parameters
    ----------
    leg : SLIP
        The model; its ``k`` and ``b`` are the defaults of the parameters.
    method : str
        ``"exact"`` or an analytic map (:attr:`slipoc.SLIP.METHODS`).
    touchdown_angle : float
        Default touchdown angle [rad].
    decompression_stiffness : float, optional
        Default ``k_d`` [N/m]; ``None`` ties it to ``k``.
    finite_differences : bool, optional
        Differentiate by central differences of the strides (on ``"exact"``, at
        rtol 1e-13). The default, False, takes the exact sensitivities on
        ``"exact"`` and automatic differentiation on a map. The differences are
        off by up to 2% where the apex nears the touchdown height (their step meets
        the ``sqrt`` of the falling time); see docs/analysis.md, "Exact return-map
        Jacobians".
    """

    def __init__(
        self,
        leg: SLIP,
        method: str = "exact",
        *,
        touchdown_angle: float,
        decompression_stiffness: float | None = None,
        finite_differences: bool = False,
    ) -> None:
        if not isinstance(leg, SLIP):
            raise InvalidParameterError("leg", leg, "a slipoc.SLIP")
        self.method = check_choice("method", method, SLIP.METHODS)
        self.leg = leg
        self.finite_differences = bool(finite_differences)
        if method == "exact" and leg.tolerances.rtol > FD_RTOL:
            self.leg = SLIP(
                leg.m,
                leg.k,
                leg.l0,
                leg.b,
                leg.g,
                collapse_length=leg.collapse_length,
                rtol=FD_RTOL,
                atol=FD_ATOL,
            )
        self.defaults = {
            "touchdown_angle": float(touchdown_angle),
            "k": leg.k,
            "b": leg.b,
            "decompression_stiffness": decompression_stiffness,
        }

    # -- values ----------------------------------------------------------------------
    def values(self, changes: Mapping[str, float | None] | None = None) -> dict[str, Any]:
        """The parameter values with ``changes`` applied (names checked)."""
        v = dict(self.defaults)
        for name, value in (changes or {}).items():
            v[check_parameter(name)] = value
        return v

    def _scale(self, name: str, v: Mapping) -> float:
        """The size a parameter's finite-difference step is relative to."""
        if name == "touchdown_angle":
            return 1.0
        if name == "b":
            return math.sqrt(self.leg.m * v["k"])  # b / sqrt(m k) is twice the damping ratio
        kd = v["decompression_stiffness"]
        return float(v["k"] if kd is None or name == "k" else kd)

    def next_apex(
        self, x: Sequence[float] | np.ndarray, changes: Mapping | None = None
    ) -> MapValue:
        """The next apex from the validated stride (no derivatives)."""
        v = self.values(changes)
        try:
            leg = self.leg.replace(k=v["k"], b=v["b"])
            s = leg.stride(
                float(x[0]),
                float(x[1]),
                v["touchdown_angle"],
                self.method,
                decompression_stiffness=v["decompression_stiffness"],
            )
        except InvalidParameterError as err:
            return MapValue(False, f"the model refuses the inputs: {err}", np.full(2, np.nan))
        if not s.ok:
            return MapValue(False, f"stride {s.status}: {s.reason}", np.full(2, np.nan))
        assert s.apex is not None  # (an ok stride has its apex: results.checked)
        return MapValue(True, "", np.array([s.apex.y, s.apex.dx]))

    def __call__(
        self,
        apex: Sequence[float] | np.ndarray,
        changes: Mapping | None = None,
        wrt: Sequence[str] = (),
    ) -> MapValue:
        """Next apex with ``A = dF/dx`` and ``P = dF/d(wrt)``."""
        wrt = tuple(check_parameter(n) for n in wrt)
        x = np.asarray(apex, dtype=float)
        if self.method == "exact" and not self.finite_differences:
            return self._sensitivities(x, self.values(changes), wrt)
        val = self.next_apex(x, changes)
        if not val.ok:
            val.P = np.full((2, len(wrt)), np.nan)
            return val
        v = self.values(changes)
        failed: list[str] = []
        if self.finite_differences:
            val.A, val.P = self._fd(x, v, wrt, val, failed)
        else:
            val.A, val.P = self._ad(x, v, wrt)
            if v["b"] == 0 and "b" in wrt:
                # At exactly b = 0 the maps' graphs take a lossless branch whose b-derivative
                # is not the b -> 0+ limit (0.4% off on "damped"): the one-sided difference is.
                j = wrt.index("b")
                val.P[:, j] = self._fd(x, v, ("b",), val, failed)[1][:, 0]
        if not (np.all(np.isfinite(val.A)) and np.all(np.isfinite(val.P))):
            why = f" ({failed[0]})" if failed else ""
            val.ok, val.reason = False, f"a derivative is not finite: a neighbouring stride{why}"
        return val

    def _sensitivities(self, x: np.ndarray, v: dict[str, Any], wrt: tuple[str, ...]) -> MapValue:
        """The exact stride and its exact Jacobians (:func:`exact_jacobian`), in one pass."""
        kd = v["decompression_stiffness"]
        try:
            leg = self.leg.replace(k=v["k"], b=v["b"])
            sj = exact_jacobian(
                leg, float(x[0]), float(x[1]), v["touchdown_angle"], decompression_stiffness=kd
            )
        except InvalidParameterError as err:
            return MapValue(
                False,
                f"the model refuses the inputs: {err}",
                np.full(2, np.nan),
                P=np.full((2, len(wrt)), np.nan),
            )
        s = sj.result
        if not s.ok:
            return MapValue(
                False,
                f"stride {s.status}: {s.reason}",
                np.full(2, np.nan),
                P=np.full((2, len(wrt)), np.nan),
            )
        assert s.apex is not None  # (an ok stride has its apex: results.checked)
        rows = ("apex_height", "apex_speed")
        A = sj.block(rows, rows)
        P = sj.block(rows, wrt)
        if kd is None and "k" in wrt:  # k_d follows k
            P[:, wrt.index("k")] += sj.block(rows, ("decompression_stiffness",))[:, 0]
        val = MapValue(True, "", np.array([s.apex.y, s.apex.dx]), A, P)
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(P))):
            val.ok, val.reason = False, "a derivative is not finite"
        return val

    def _ad(
        self, x: np.ndarray, v: dict[str, Any], wrt: tuple[str, ...]
    ) -> tuple[np.ndarray, np.ndarray]:
        kd = v["decompression_stiffness"]
        tied = kd is None
        q = [v["touchdown_angle"], v["k"], v["b"], v["k"] if tied else kd]
        leg = self.leg
        r = [leg.m, leg.l0, leg.g, leg.l0, leg.collapse_length]
        _, A, P = _fast(self.method)(x, q, r)
        A = A.reshape(2, 2, order="F").copy()
        P = P.reshape(2, 4, order="F").copy()
        if tied:
            P[:, 1] += P[:, 3]  # k_d follows k
        return A, P[:, [PARAMETERS.index(n) for n in wrt]]

    def _fd(
        self,
        x: np.ndarray,
        v: dict[str, Any],
        wrt: tuple[str, ...],
        centre: MapValue,
        failed: list[str],
    ) -> tuple[np.ndarray, np.ndarray]:
        """Central differences of the strides (one-sided at ``b = 0``); ``failed`` collects
        the reasons of neighbouring strides that fail."""

        def nxt(xx: np.ndarray, vv: Mapping[str, Any]) -> np.ndarray:
            val = self.next_apex(xx, vv)
            if not val.ok:
                failed.append(val.reason)
            return val.next

        A = np.empty((2, 2))
        for j, s in enumerate((self.leg.l0, math.sqrt(self.leg.g * self.leg.l0))):
            h = FD_STEP * s
            e = np.zeros(2)
            e[j] = h
            A[:, j] = (nxt(x + e, v) - nxt(x - e, v)) / (2 * h)
        P = np.empty((2, len(wrt)))
        for j, name in enumerate(wrt):
            h = FD_STEP * self._scale(name, v)
            base = v[name]
            if name == "decompression_stiffness" and base is None:
                base = v["k"]

            def at(value: float, name: str = name) -> np.ndarray:
                return nxt(x, {**v, name: value})

            if name == "b" and base - h < 0:
                # b >= 0: the second-order one-sided formula
                P[:, j] = (-3 * centre.next + 4 * at(base + h) - at(base + 2 * h)) / (2 * h)
            else:
                P[:, j] = (at(base + h) - at(base - h)) / (2 * h)
        return A, P


def exact_jacobian(
    leg: SLIP,
    apex_height: float,
    apex_speed: float,
    touchdown_angle: float,
    *,
    decompression_stiffness: float | None = None,
    liftoff_length: float | None = None,
    ground_height: float = 0.0,
) -> StrideJacobian:
    """The exact stride of ``leg`` and its Jacobian through the events, validated.

    The arguments and their checks are :meth:`slipoc.SLIP.stride`'s (method
    ``"exact"``, the leg's tolerances; a bad value raises
    :class:`~slipoc.InvalidParameterError`). Returns a
    :class:`~slipoc.sim.running_jacobian.StrideJacobian`: the stride (``result``)
    and ``J``, the derivatives of the next apex's height [m], speed [m/s], position
    [m] and time [s] (:data:`~slipoc.sim.running_jacobian.OUTPUTS`) with respect to
    the start apex, every stride input and every model parameter
    (:data:`~slipoc.sim.running_jacobian.WRT`), NaN when the stride fails.
    """
    ya = check_bounded("apex_height", apex_height, 0.0, low_open=True)
    va = check_bounded("apex_speed", apex_speed, 0.0)
    inputs = leg.stride_inputs(
        touchdown_angle, decompression_stiffness, liftoff_length, ground_height
    )
    leg.check_exact_damping(inputs.decompression_stiffness)
    out = stride_jacobian(leg.parameters, inputs, ya, va, tolerances=leg.tolerances)
    out.result = checked(out.result, leg.l0)
    return out


def return_map_jacobian(
    leg: SLIP,
    state: Sequence[float] | np.ndarray,
    inputs: Mapping[str, float | None],
    method: str = "exact",
    *,
    wrt: Sequence[str] = (),
) -> MapValue:
    """The return map and its Jacobians at apex ``state`` = (height [m], speed [m/s]).

    ``inputs`` gives ``touchdown_angle`` [rad] and optionally ``k``, ``b``,
    ``decompression_stiffness``; ``wrt`` names the parameters of ``P``. On
    ``"exact"`` the derivatives are the exact sensitivities of the stride at rtol
    1e-13 (:func:`exact_jacobian`); on a map, automatic differentiation.
    """
    if "touchdown_angle" not in inputs:
        raise InvalidParameterError("inputs", dict(inputs), "a mapping with touchdown_angle")
    rm = ReturnMap(
        leg,
        method,
        touchdown_angle=float(inputs["touchdown_angle"]),  # type: ignore[arg-type]
        decompression_stiffness=inputs.get("decompression_stiffness"),
        finite_differences=False,
    )
    return rm(state, dict(inputs), wrt)


__all__ = [
    "PARAMETERS",
    "MapValue",
    "ReturnMap",
    "exact_jacobian",
    "return_map_jacobian",
    "check_parameter",
]
