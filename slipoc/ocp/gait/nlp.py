"""The NLP under a gait OCP: named variables, parameters and constraint groups.

Everything a transcription or a user adds goes through one :class:`NLPParts`,
which keeps for each entry its name, its SX symbol or expression and its
bounds, so the solution can report every named constraint's value and
multiplier and the builder never packs a vector by hand.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import numpy.typing as npt

from ...errors import InvalidParameterError


@dataclass
class Block:
    """A named block of variables, parameters or constraints (``size`` entries at ``start``)."""

    name: str
    expr: ca.SX
    lower: np.ndarray
    upper: np.ndarray
    start: int = 0
    value: np.ndarray = field(default_factory=lambda: np.zeros(0))  # initial guess / value

    @property
    def size(self) -> int:
        return int(self.expr.numel())


def _broadcast(name: str, v: npt.ArrayLike, n: int) -> np.ndarray:
    a = np.asarray(v, dtype=float).ravel()
    if a.size == 1:
        a = np.full(n, float(a[0]))
    if a.size != n:
        raise InvalidParameterError(name, f"<{a.size} values>", f"a number or {n} values")
    if np.any(np.isnan(a)):
        raise InvalidParameterError(name, a.tolist(), "numbers (not NaN)")
    return a


class NLPParts:
    """Variables, parameters and constraint groups, each block named and unique."""

    def __init__(self, shared: bool = False) -> None:
        #: Keep each call of a phase Function as a call (``shared``) instead of inlining it:
        #: casadi then builds one derivative per Function, not one per stride.
        self.shared = shared
        self.calls: list[tuple[ca.Function, list[ca.SX], ca.SX]] = []
        self.variables: list[Block] = []
        self.parameters: list[Block] = []
        self.constraints: list[Block] = []
        self._names: set[str] = set()
        self._nx = self._np = self._ng = 0

    def _unique(self, name: str) -> str:
        base, n = name, 1
        while name in self._names:
            n += 1
            name = f"{base}#{n}"
        self._names.add(name)
        return name

    def variable(
        self,
        name: str,
        n: int = 1,
        lower: npt.ArrayLike = -np.inf,
        upper: npt.ArrayLike = np.inf,
        init: npt.ArrayLike = 0.0,
    ) -> ca.SX:
        """A new decision variable block of ``n`` entries with box bounds and a guess."""
        name = self._unique(name)
        s = ca.SX.sym(name, n)
        lo, hi = _broadcast(name + " lower", lower, n), _broadcast(name + " upper", upper, n)
        b = Block(name, s, lo, hi, self._nx, np.clip(_broadcast(name, init, n), lo, hi))
        self.variables.append(b)
        self._nx += n
        return s

    def parameter(self, name: str, n: int = 1, value: npt.ArrayLike = 0.0) -> ca.SX:
        name = self._unique(name)
        s = ca.SX.sym(name, n)
        v = _broadcast(name, value, n)
        self.parameters.append(Block(name, s, v, v, self._np, v))
        self._np += n
        return s

    def adopt(self, name: str, sym: ca.SX, value: npt.ArrayLike) -> ca.SX:
        """Register an existing symbol (a terrain's points) as a parameter block."""
        n = int(sym.numel())
        v = _broadcast(self._unique(name), value, n)
        self.parameters.append(Block(name, sym, v, v, self._np, v))
        self._np += n
        return sym

    def constraint(
        self,
        name: str,
        expr: ca.SX | float,
        lower: npt.ArrayLike = 0.0,
        upper: npt.ArrayLike = 0.0,
    ) -> Block:
        """``lower <= expr <= upper`` elementwise (equal bounds: an equality)."""
        e = ca.vec(ca.SX(expr))
        n = int(e.numel())
        lo, hi = _broadcast(name + " lower", lower, n), _broadcast(name + " upper", upper, n)
        if np.any(lo > hi):
            raise InvalidParameterError(name, (lo.tolist(), hi.tolist()), "lower <= upper")
        b = Block(self._unique(name), e, lo, hi, self._ng)
        self.constraints.append(b)
        self._ng += n
        return b

    def checkpoint(self) -> tuple[int, int, int, int]:
        return len(self.variables), len(self.parameters), len(self.constraints), len(self._names)

    def rollback(self, mark: tuple[int, int, int, int]) -> None:
        """Drop every block added since ``mark`` (a failed batch of additions)."""
        nv, npar, nc, _ = mark
        for blocks, n in ((self.variables, nv), (self.parameters, npar), (self.constraints, nc)):
            for b in blocks[n:]:
                self._names.discard(b.name)
            del blocks[n:]
        self._nx = sum(b.size for b in self.variables)
        self._np = sum(b.size for b in self.parameters)
        self._ng = sum(b.size for b in self.constraints)

    def call(self, name: str, fn: ca.Function, *args: ca.SX) -> ca.SX:
        """``fn(*args)`` (one output): inlined, or with ``shared`` a placeholder for the call."""
        if not self.shared:
            return fn(*args)
        y = ca.SX.sym(self._unique(f"call.{name}"), fn.size1_out(0), fn.size2_out(0))
        self.calls.append((fn, [ca.SX(a) for a in args], y))
        return y

    @property
    def y(self) -> ca.SX:
        """The placeholders of every kept call, stacked (empty when inlined)."""
        return ca.vertcat(*(ca.vec(y) for _, _, y in self.calls)) if self.calls else ca.SX(0, 1)

    def function(self, name: str, outputs: Sequence[ca.SX]) -> ca.Function:
        """``(x, p) -> outputs``: SX when inlined; with kept calls, an MX Function over them."""
        outs = [ca.SX(o) for o in outputs]
        if not self.calls:
            return ca.Function(name, [self.x, self.p], outs)
        X, P = ca.MX.sym("x", self._nx), ca.MX.sym("p", self._np)
        ys_sx: list[ca.SX] = []
        ys_mx: list[ca.MX] = []
        for fn, args, y in self.calls:  # in order: a call's input may use an earlier call
            prev = ca.vertcat(*(ca.vec(v) for v in ys_sx)) if ys_sx else ca.SX(0, 1)
            fin = ca.Function("call_in", [self.x, self.p, prev], args)
            prev_mx = ca.vertcat(*(ca.vec(v) for v in ys_mx)) if ys_mx else ca.MX(0, 1)
            ys_mx.append(fn.call(fin.call([X, P, prev_mx]))[0])
            ys_sx.append(y)
        f = ca.Function(name + "_sx", [self.x, self.p, self.y], outs)
        return ca.Function(name, [X, P], f.call([X, P, ca.vertcat(*(ca.vec(v) for v in ys_mx))]))

    # -- stacked vectors -----------------------------------------------------------------
    @property
    def x(self) -> ca.SX:
        return ca.vertcat(*(b.expr for b in self.variables))

    @property
    def p(self) -> ca.SX:
        return ca.vertcat(*(b.expr for b in self.parameters)) if self.parameters else ca.SX(0, 1)

    @property
    def g(self) -> ca.SX:
        return ca.vertcat(*(b.expr for b in self.constraints)) if self.constraints else ca.SX(0, 1)

    def stacked(self, blocks: list[Block], attr: str) -> np.ndarray:
        parts = [getattr(b, attr) for b in blocks]
        return np.concatenate(parts) if parts else np.zeros(0)

    def indices(self, sym: ca.SX, what: str = "set_initial") -> np.ndarray:
        """Positions in ``x`` of the entries of ``sym``, each a pure decision variable."""
        sym = ca.vec(ca.SX(sym))
        bad = [str(sym[j]) for j in range(int(sym.numel())) if not sym[j].is_symbolic()]
        if bad:
            raise InvalidParameterError(what, bad[0], "a decision variable (not an expression)")
        jac = np.array(ca.evalf(ca.jacobian(sym, self.x)))
        rows = np.flatnonzero(np.abs(jac).sum(axis=1) != 1.0)
        if rows.size:
            raise InvalidParameterError(what, str(sym[int(rows[0])]), "a variable of this OCP")
        return np.argmax(np.abs(jac), axis=1)

    def parameter_indices(self, sym: ca.SX, what: str = "set_value") -> np.ndarray:
        """Positions in ``p`` of the entries of ``sym``, each a parameter of this OCP."""
        sym = ca.vec(ca.SX(sym))
        if not all(sym[j].is_symbolic() for j in range(int(sym.numel()))) or not self._np:
            raise InvalidParameterError(what, str(sym), "a parameter of this OCP")
        jac = np.array(ca.evalf(ca.jacobian(sym, self.p)))
        if np.any(np.abs(jac).sum(axis=1) != 1.0):
            raise InvalidParameterError(what, str(sym), "a parameter of this OCP")
        return np.argmax(np.abs(jac), axis=1)
