"""Terrain as a function of x, stepping stones and keep-out boxes for gait OCPs.

The ground under a touchdown is the terrain's height at that foot's x, so the
OCP decides where to step. Every terrain gives the height as an SX expression
of x (``height(x)``) built from its own fixed-size parameters (``symbols``:
the points or segments, so a parametric solver can take new terrain without a
rebuild), and as numbers (``numeric(x)``) for the replay on the exact model.

Kinds: :class:`Flat`, :class:`PiecewiseLinear` (continuous, through points,
constant beyond the ends), :class:`Steps` (piecewise constant segments with
gaps between them: the stepping stones), :class:`FunctionTerrain` (a user
casadi Function of x) and :class:`StrideHeights` (one height per stride, as
today's ``RunningOCP`` takes it: not a function of x).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import numpy.typing as npt

from ...errors import InvalidParameterError


def _finite(name: str, v: npt.ArrayLike, n: int | None = None) -> np.ndarray:
    a = np.asarray(v, dtype=float).ravel()
    if not np.all(np.isfinite(a)) or (n is not None and a.size != n) or a.size == 0:
        raise InvalidParameterError(name, v, f"{n or 'one or more'} finite numbers")
    return a


class Terrain:
    """Base: a ground height profile ``h(x)`` [m] over the horizontal position x [m]."""

    #: True when the ground under stride i does not depend on where the foot lands.
    by_stride = False

    def __init__(self, **values: np.ndarray) -> None:
        self.values = {k: np.asarray(v, dtype=float) for k, v in values.items()}
        self.symbols = {k: ca.SX.sym(f"terrain.{k}", v.size) for k, v in self.values.items()}

    def height(self, x: ca.SX) -> ca.SX:
        """The height [m] at ``x`` as SX, in terms of :attr:`symbols`."""
        raise NotImplementedError

    def function(self) -> ca.Function:
        x = ca.SX.sym("x")
        return ca.Function("terrain", [x, *self.symbols.values()], [self.height(x)])

    def numeric(self, x: float, values: dict[str, np.ndarray] | None = None) -> float:
        """The height at ``x`` with the given (default: the declared) parameter values."""
        vals = {**self.values, **(values or {})}
        return float(self.function()(x, *(vals[k] for k in self.symbols)))


class Flat(Terrain):
    """Level ground at ``height`` [m]."""

    def __init__(self, height: float = 0.0) -> None:
        super().__init__(height=_finite("height", height, 1))

    def height(self, x: ca.SX) -> ca.SX:
        return self.symbols["height"][0] + 0 * x


class PiecewiseLinear(Terrain):
    """Linear between ``points`` ``[(x, h), ...]`` (x increasing), constant beyond the ends.

    Written as ``h_0 + sum_j (s_j - s_(j-1)) max(0, x - x_j)`` with the slopes
    ``s_j`` of the segments (0 outside), so it is exact and continuous.
    """

    def __init__(self, points: npt.ArrayLike) -> None:
        a = np.asarray(points, dtype=float)
        if a.ndim != 2 or a.shape[1] != 2 or a.shape[0] < 2 or not np.all(np.isfinite(a)):
            raise InvalidParameterError("points", points, "two or more finite (x, h) pairs")
        if np.any(np.diff(a[:, 0]) <= 0):
            raise InvalidParameterError("points", points, "x strictly increasing")
        super().__init__(x=a[:, 0], h=a[:, 1])

    def height(self, x: ca.SX) -> ca.SX:
        xs, hs = self.symbols["x"], self.symbols["h"]
        n = xs.numel()
        slopes = [0] + [(hs[j + 1] - hs[j]) / (xs[j + 1] - xs[j]) for j in range(n - 1)] + [0]
        out = hs[0]
        for j in range(n):
            out = out + (slopes[j + 1] - slopes[j]) * ca.fmax(0, x - xs[j])
        return out


class Steps(Terrain):
    """Piecewise constant segments ``[(x_start, x_end, height), ...]`` with gaps between.

    The segments are the stepping stones (increasing, not overlapping); in a
    gap the ground is ``gap_height`` [m] below the lowest segment (a hole a
    foot would fall into). The height is a step function of x, so a foot is
    kept on a stone by a foothold constraint (``GaitOCP(stones=...)``), under
    which the ground is the stone's height and the NLP stays smooth.
    """

    def __init__(self, segments: npt.ArrayLike, gap_depth: float = 1.0) -> None:
        a = np.asarray(segments, dtype=float)
        if a.ndim != 2 or a.shape[1] != 3 or a.shape[0] < 1 or not np.all(np.isfinite(a)):
            raise InvalidParameterError(
                "segments", segments, "one or more finite (x_start, x_end, height) triples"
            )
        if np.any(a[:, 1] <= a[:, 0]) or np.any(a[1:, 0] < a[:-1, 1]):
            raise InvalidParameterError(
                "segments", segments, "x_start < x_end, increasing and not overlapping"
            )
        if not (math.isfinite(gap_depth) and gap_depth > 0):
            raise InvalidParameterError("gap_depth", gap_depth, "a finite number > 0")
        self.gap_depth = float(gap_depth)
        super().__init__(start=a[:, 0], end=a[:, 1], h=a[:, 2])

    @property
    def n_stones(self) -> int:
        return int(self.values["h"].size)

    def stone(self, j: int) -> tuple[ca.SX, ca.SX, ca.SX]:
        """``(x_start, x_end, height)`` of stone ``j`` as SX (parameters)."""
        if (
            isinstance(j, bool)
            or not isinstance(j, (int, np.integer))
            or not (0 <= j < self.n_stones)
        ):
            raise InvalidParameterError("stone", j, f"an index in [0, {self.n_stones - 1}]")
        s = self.symbols
        return s["start"][int(j)], s["end"][int(j)], s["h"][int(j)]

    def height(self, x: ca.SX) -> ca.SX:
        s = self.symbols
        low = ca.mmin(s["h"]) - self.gap_depth
        out = low
        for j in range(self.n_stones):
            inside = ca.logic_and(x >= s["start"][j], x <= s["end"][j])
            out = ca.if_else(inside, s["h"][j], out)
        return out


class FunctionTerrain(Terrain):
    """A user casadi Function ``h = f(x)`` (scalar in, scalar out) [m]."""

    def __init__(self, f: ca.Function) -> None:
        if not isinstance(f, ca.Function) or f.n_in() != 1 or f.n_out() != 1:
            raise InvalidParameterError("terrain", f, "a casadi Function of one input x")
        if f.size1_in(0) * f.size2_in(0) != 1 or f.size1_out(0) * f.size2_out(0) != 1:
            raise InvalidParameterError("terrain", f, "a scalar function of a scalar x")
        self.f = f
        super().__init__()

    def height(self, x: ca.SX) -> ca.SX:
        return self.f(x)


class StrideHeights(Terrain):
    """One ground height per stride index [m] (today's ``RunningOCP`` terrain), not h(x)."""

    by_stride = True

    def __init__(self, heights: npt.ArrayLike) -> None:
        super().__init__(h=_finite("terrain", heights))

    def at_stride(self, i: int) -> ca.SX:
        return self.symbols["h"][i]

    def height(self, x: ca.SX) -> ca.SX:  # not a function of x; the replay uses at_stride's values
        raise InvalidParameterError("terrain", "StrideHeights", "a height profile over x")


def as_terrain(spec: Terrain | ca.Function | float | None) -> Terrain:
    """A terrain from ``None`` (flat at 0), a number (flat), a Terrain or a casadi Function."""
    if spec is None:
        return Flat(0.0)
    if isinstance(spec, Terrain):
        return spec
    if isinstance(spec, ca.Function):
        return FunctionTerrain(spec)
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        return Flat(float(spec))
    raise InvalidParameterError(
        "terrain",
        spec,
        "None, a number, a Terrain (Flat, PiecewiseLinear, Steps, ...) or a Function",
    )


@dataclass(frozen=True)
class Box:
    """A keep-out box ``[x_min, x_max] x [ground, top]`` the body must pass over [m].

    Assigned to the flight that follows stride ``after``'s liftoff
    (:meth:`GaitOCP.avoid`): the box lies between that liftoff and the next
    touchdown in x, and the ballistic arc, concave in x, is at least
    ``margin`` above ``top`` at both x-edges, hence over the whole box.
    """

    x_min: float
    x_max: float
    top: float
    margin: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x_min", "x_max", "top", "margin"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InvalidParameterError(f"box.{name}", v, "a finite number")
        if self.x_max <= self.x_min or self.margin < 0:
            raise InvalidParameterError("box", self, "x_min < x_max and margin >= 0")


def arc_height(
    liftoff_x: ca.SX, liftoff_y: ca.SX, dx: ca.SX, dy: ca.SX, g: float, x: float
) -> ca.SX:
    """Height of the ballistic arc from a liftoff state at horizontal position ``x`` [m].

    ``y(x) = y_lo + dy tau - g tau^2 / 2`` with ``tau = (x - x_lo) / dx``
    (closed-form flight, Ankarali 2010 s.2); concave in x for ``dx > 0``.
    """
    tau = (x - liftoff_x) / dx
    return liftoff_y + dy * tau - 0.5 * g * tau**2
