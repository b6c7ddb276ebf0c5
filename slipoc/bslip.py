"""``slipoc.BSLIP``: the bipedal SLIP for walking, Shahbazi 2017.

A step goes from a VLO (the mass above the stance foot, t = 0, x = 0, the
stance foot at x = 0) to the next VLO above the new stance foot. The touchdown
angle is the slipoc angle theta from the vertical (foot ahead positive);
Shahbazi 2017's alpha from the horizontal is ``pi/2 - theta``
(:func:`slipoc.conventions.alpha_from_theta`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, Literal, overload

import numpy as np

from ._common import SpringLeg, apply_control, chain, check_control, check_sequence, scan_roots
from .errors import InvalidParameterError
from .maps import walking as _maps
from .models.walking import StepInputs, WalkingParams, damping_ratio, vlo_energy
from .results import (
    EventState,
    Run,
    StepResult,
)
from .sim import walking as _exact
from .sim.walking_terrain import terrain_contact
from .validation import (
    check_bounded,
    check_choice,
    check_parameter,
    check_real,
)


def is_count(n: object) -> bool:
    """An integer >= 1 (a Python or numpy integer, not a bool)."""
    return not isinstance(n, bool) and isinstance(n, (int, np.integer)) and bool(n >= 1)


def _sequence(name: str, value: Any, n: int, allowed: str) -> list[Any]:
    """``value`` as a list of ``n`` entries (a tuple, list or 1-d array), else raise."""
    if isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray) and value.ndim == 1):
        if len(value) == n:
            return list(value)
    raise InvalidParameterError(name, value, allowed)


#: A neutral angle's residual |midpoint dy| must be below this fraction of the
#: speed scale ``v + sqrt(g l0)`` (roots refine to ~1e-13 of it, jumps are ~0.1).
_NEUTRAL_RESIDUAL = 1e-9


class BSLIP(SpringLeg):
    """Bipedal spring-loaded inverted pendulum with leg damping, Shahbazi 2017 (1).

    Parameters
    ----------
    m : float
        Mass [kg].
    k : float
        Stiffness of each leg [N/m] (Shahbazi 2017's k0).
    l0 : float
        Leg rest length [m] (Shahbazi 2017's l_rest).
    b : float, default 0
        Leg damping [N s/m] (b0); damping ratio ``xi0 = b / (2 sqrt(m k))``.
    g : float, default 9.81
        Gravity [m/s^2].
    collapse_length : float, optional
        Leg length below which a step fails with ``"leg_collapsed"`` (0.05 l0).
    rtol, atol : float
        Integrator tolerances (1e-10, 1e-12).

    Examples
    --------
    >>> w = BSLIP(m=80.0, k=20000.0, l0=1.0)
    >>> theta_n = w.neutral_angle(0.98, 1.0)
    >>> s = w.step(0.98, 1.0, theta_n)
    >>> s.status, abs(s.vlo_next.y - 0.98) < 1e-8
    ('ok', True)
    """

    METHODS = ("exact", "um", "pb")

    @property
    def damping_ratio(self) -> float:
        """b / (2 sqrt(m k)), computed without under- or overflow (:func:`damping_ratio`)."""
        return damping_ratio(self.b, self.m, self.k)

    @property
    def xi0(self) -> float:
        """Damping ratio b / (2 sqrt(m k)) (Shahbazi 2017 s.5.1)."""
        return self.damping_ratio

    @property
    def parameters(self) -> WalkingParams:
        """The model's physical parameters (m, k, l0, b, g, collapse_length) as one object
        (:class:`slipoc.models.walking.WalkingParams`; ``vector()`` in its ``NAMES`` order)."""
        return WalkingParams(self.m, self.k, self.l0, self.b, self.g, self.collapse_length)

    def step_inputs(
        self, touchdown_angle: float, stiffness_update: float | None = None
    ) -> StepInputs:
        """One step's inputs, validated as :meth:`step` validates them, defaults filled in.

        ``touchdown_angle`` [rad] in (0, pi/2) (Shahbazi 2017 (56)); ``stiffness_update``
        [N/m] in [1e-9, 1e9] (Shahbazi 2017 (63); default k, no update). A bad value
        raises :class:`~slipoc.InvalidParameterError` naming it. ``vector()`` is the
        ``inputs`` argument of the step map Functions (:mod:`slipoc.maps.walking`).

        >>> BSLIP(80.0, 20000.0, 1.0).step_inputs(0.23).vector().tolist()
        [0.23, 20000.0]
        """
        th = _touchdown_angle(touchdown_angle)
        k_up = (
            None
            if stiffness_update is None
            else check_parameter("stiffness_update", stiffness_update)
        )
        return StepInputs.of(self.parameters, th, k_up)

    def check_exact_damping(self, *stiffnesses: float | None) -> None:
        """Refuse a damping ratio the exact simulator cannot integrate (SpringLeg's).

        The ratio is :func:`damping_ratio`, finite for every ``m k`` (SpringLeg's
        ``sqrt(m k)`` divides by zero when ``m k`` underflows).
        """
        for k in (self.k, *stiffnesses):
            if (
                k is not None
                and not damping_ratio(self.b, self.m, k) <= self.MAX_EXACT_DAMPING_RATIO
            ):
                raise InvalidParameterError(
                    "damping ratio b / (2 sqrt(m k))",
                    damping_ratio(self.b, self.m, k),
                    f"<= {self.MAX_EXACT_DAMPING_RATIO:g} for the exact simulator (the damper "
                    "would make the leg a rigid strut, too stiff to integrate explicitly)",
                )

    def vlo_energy(
        self, vlo_height: float, vlo_speed: float, vlo_vertical_speed: float = 0.0
    ) -> float:
        """E_v = m (dx^2 + dy^2)/2 + k (l0 - y)^2/2 + m g y [J] (Shahbazi 2017 s.6.2).

        ``vlo_height`` [m], ``vlo_speed`` and ``vlo_vertical_speed`` [m/s]: finite
        real numbers in [-1e9, 1e9] (the numerical domain, docs/conventions.md;
        the formula itself is defined for every state). Raises
        :class:`InvalidParameterError` for anything else (NaN, infinities,
        non-numbers), and for a state whose energy is beyond the float range
        (no ``inf`` is returned).
        """
        y = check_bounded("vlo_height", vlo_height)
        dx = check_bounded("vlo_speed", vlo_speed)
        dy = check_bounded("vlo_vertical_speed", vlo_vertical_speed)
        e = vlo_energy(y, dx, dy, self.m, self.k, self.l0, self.g)
        if not math.isfinite(e):
            raise InvalidParameterError(
                "VLO state (vlo_height, vlo_speed, vlo_vertical_speed)",
                (y, dx, dy),
                "a state whose energy is a finite float (|E| < 1.8e308 J)",
            )
        return e

    def level_speed(
        self, energy: float, vlo_height: float, vlo_vertical_speed: float = 0.0
    ) -> float:
        """The forward VLO speed [m/s] at ``(vlo_height [m], vlo_vertical_speed [m/s])`` on
        the level ``E_v = energy`` [J]: the inverse of :meth:`vlo_energy` in ``dx >= 0``
        (Shahbazi 2017 s.6.2). NaN where the level holds no forward VLO there (no kinetic
        energy left for ``dx > 0``)."""
        e = check_real("energy", energy)
        rest = self.vlo_energy(vlo_height, 0.0, vlo_vertical_speed)
        sq = 2.0 * (e - rest) / self.m
        return math.sqrt(sq) if sq > 0 else math.nan

    def _kw(self) -> dict[str, Any]:
        return dict(collapse_length=self.collapse_length, tolerances=self.tolerances)

    def _check_vlo(
        self, vlo_height: float, vlo_speed: float, vlo_vertical_speed: float
    ) -> tuple[float, float, float]:
        return (
            check_real("vlo_height", vlo_height, self.collapse_length, self.l0, low_open=True),
            check_bounded("vlo_speed", vlo_speed, 0.0, low_open=True),
            check_bounded("vlo_vertical_speed", vlo_vertical_speed),
        )

    def step(
        self,
        vlo_height: float,
        vlo_speed: float,
        touchdown_angle: float,
        vlo_vertical_speed: float = 0.0,
        method: str = "exact",
        *,
        stiffness_update: float | Callable[[EventState], float] | None = None,
        dense: bool = False,
        max_phase_time: float | None = None,
        ground_height: float = 0.0,
        stance_ground_height: float = 0.0,
    ) -> StepResult:
        """One step from a VLO (t = 0, x = 0, stance foot at 0) to the next VLO.

        Parameters
        ----------
        vlo_height : float
            Height of the mass at the VLO [m] above the world ground y = 0, with
            ``vlo_height - stance_ground_height`` in (collapse_length, l0] (the
            stance leg is vertical with that length).
        vlo_speed : float
            Forward speed at the VLO [m/s], in (0, 1e9] (every dimensional input
            is in the numerical domain of docs/conventions.md: magnitude at most
            1e9 in SI units).
        touchdown_angle : float
            Swing-leg angle at touchdown [rad] from the vertical, in (0, pi/2);
            the swing leg touches down, fully stretched, when the mass first
            descends through ``y = l0 cos(theta)`` (Shahbazi 2017 (56)).
        vlo_vertical_speed : float, default 0
            Vertical speed at the VLO [m/s], in [-1e9, 1e9] (steps chain through it).
        stiffness_update : float or callable, optional
            The stiffness of both legs from the virtual bottom on [N/m], in
            [1e-9, 1e9] (Shahbazi 2017 (63)); a callable receives the virtual-bottom
            state, and an answer that is not a finite stiffness > 0 ends the
            step ``no_liftoff`` (exact method; the maps take numbers only).
        dense : bool
            Also return dense samples.
        max_phase_time : float, optional
            Time limit of each phase [s], in (0, 1e9] (default ``20 pi / omega + 5``
            with ``omega = max(sqrt(2 k / m), sqrt(g / l0))``).
        ground_height : float, default 0
            Ground height [m] under the landing fore foot, in [-1e9, 1e9]: the
            swing leg touches down when its tip reaches it,
            ``y = ground_height + l0 cos(theta)`` (Shahbazi 2017 (56) on that ground).
        stance_ground_height : float, default 0
            Ground height [m] under the stance (hind) foot, in [-1e9, 1e9]. Each leg's
            length is measured from its own foot point (Shahbazi 2017 (1) with the
            feet at ``(0, stance_ground_height)`` and ``(x_fore, ground_height)``);
            the virtual bottom is the closest approach to the feet's midpoint
            (docs/simulation.md). Different heights need ``method="exact"``; a fore
            foot's ground above the swing leg's tip at the VLO ends the step
            ``"no_touchdown"``. Every event's ``y`` is in the world frame.

        Returns
        -------
        StepResult
            Never raises for a gait failure: see ``result.status``.
        """
        check_choice("method", method, self.METHODS)
        hf = check_bounded("ground_height", ground_height)
        hh = check_bounded("stance_ground_height", stance_ground_height)
        if hh:  # the stance leg's length is the height above its own foot
            yw = check_bounded("vlo_height", vlo_height)
            y, v, vy = self._check_vlo(yw - hh, vlo_speed, vlo_vertical_speed)
            y = yw
        else:
            y, v, vy = self._check_vlo(vlo_height, vlo_speed, vlo_vertical_speed)
        th = _touchdown_angle(touchdown_angle)
        if stiffness_update is not None and not callable(stiffness_update):
            stiffness_update = check_parameter("stiffness_update", stiffness_update)
        if (hf or hh) and method != "exact":
            raise InvalidParameterError(
                "ground_height, stance_ground_height", (hf, hh),
                f"0 for method {method!r} (Shahbazi 2017's maps walk on level ground at 0)",
            )  # fmt: skip
        mpt = (
            None
            if max_phase_time is None
            else check_bounded("max_phase_time", max_phase_time, 0.0, low_open=True)
        )
        if method != "exact":  # Shahbazi 2017's analytic maps (slipoc.maps.walking)
            return _maps.map_step(self, method, y, v, th, vy, stiffness_update)
        self.check_exact_damping(None if callable(stiffness_update) else stiffness_update)
        return _exact.step(
            self.m,
            self.k,
            self.l0,
            self.b,
            self.g,
            y,
            v,
            th,
            vlo_vertical_speed=vy,
            stiffness_update=stiffness_update,
            max_phase_time=mpt,
            dense=dense,
            ground_heights=(hh, hf),
            **self._kw(),
        )

    def double_stance(
        self,
        state: EventState | Sequence[float],
        feet: tuple[float, float],
        method: str = "exact",
        *,
        stiffness_update: float | Callable[[EventState], float] | None = None,
        dense: bool = False,
    ) -> StepResult:
        """Shahbazi 2017's touchdown-to-liftoff map.

        ``state`` is the mass at touchdown, an :class:`EventState` or
        ``(x, y, dx, dy)`` [m, m/s]; ``feet = (x_hind, x_fore)`` [m] with
        ``x_hind < x_fore``; every entry a finite real number in [-1e9, 1e9].
        A valid touchdown has ``y > 0`` and both legs in ``(collapse_length, l0]``
        (to ``1e-9 l0``: a leg longer than its rest length would start in
        tension); anything else raises :class:`InvalidParameterError`.

        The result carries ``touchdown`` (t = 0), ``virtual_bottom``,
        ``midpoint`` and ``liftoff``. A valid touchdown can still fail at once:
        ``"backward"`` if ``dx < 0`` (or ``dx = 0`` with a backward net leg
        force, docs/conventions.md), ``"airborne"`` if the hind leg already
        pulls or unloads (no double stance), ``"fore_liftoff"`` if the fore leg
        does. An ``ok`` result passes
        :func:`slipoc.sim.walking.checked_double_stance`.
        """
        check_choice("method", method, self.METHODS)
        if isinstance(state, EventState):
            state = (state.x, state.y, state.dx, state.dy)
        state = _sequence("state", state, 4, "an EventState or (x, y, dx, dy)")
        s = [
            check_bounded(f"state.{n}", v)
            for n, v in zip(("x", "y", "dx", "dy"), state, strict=True)
        ]
        x_h, x_f = _sequence("feet", feet, 2, "a pair (x_hind, x_fore) [m]")
        x_h = check_bounded("feet[0]", x_h)
        x_f = check_bounded("feet[1]", x_f, x_h, low_open=True)
        check_real("state.y", s[1], 0.0, low_open=True)
        # At touchdown both legs are at most at rest length (the fore leg lands
        # stretched): a longer leg would start in tension, an invalid state.
        slack = _exact.LENGTH_SLACK * self.l0
        for name, foot in (("hind", x_h), ("fore", x_f)):
            length = math.hypot(s[0] - foot, s[1])
            if not self.collapse_length < length <= self.l0 + slack:
                raise InvalidParameterError(
                    f"{name} leg length at touchdown",
                    length,
                    f"in (collapse_length, l0] = ({self.collapse_length:g}, {self.l0:g}] m "
                    f"(state ({s[0]:g}, {s[1]:g}), feet ({x_h:g}, {x_f:g}))",
                )
        if stiffness_update is not None and not callable(stiffness_update):
            stiffness_update = check_parameter("stiffness_update", stiffness_update)
        if method != "exact":
            return _maps.map_double_stance(self, method, s, (x_h, x_f), stiffness_update)
        self.check_exact_damping(None if callable(stiffness_update) else stiffness_update)
        return _exact.double_stance_map(
            self.m,
            self.k,
            self.l0,
            self.b,
            self.g,
            s,
            (x_h, x_f),
            stiffness_update=stiffness_update,
            dense=dense,
            **self._kw(),
        )

    @overload
    def neutral_angle(
        self,
        vlo_height: float,
        vlo_speed: float,
        *,
        all_roots: Literal[False] = False,
        n_scan: int = 64,
        theta_max: float = 1.2,
    ) -> float: ...

    @overload
    def neutral_angle(
        self,
        vlo_height: float,
        vlo_speed: float,
        *,
        all_roots: Literal[True],
        n_scan: int = 64,
        theta_max: float = 1.2,
    ) -> list[float]: ...

    @overload
    def neutral_angle(
        self,
        vlo_height: float,
        vlo_speed: float,
        *,
        all_roots: bool,
        n_scan: int = 64,
        theta_max: float = 1.2,
    ) -> float | list[float]: ...

    def neutral_angle(
        self,
        vlo_height: float,
        vlo_speed: float,
        *,
        all_roots: bool = False,
        n_scan: int = 64,
        theta_max: float = 1.2,
    ) -> float | list[float]:
        """Touchdown angle [rad] of a symmetric step of the *lossless* walker.

        Symmetric: the mass crosses the feet's midpoint with ``dy = 0`` in
        double stance; by the mirror symmetry and time reversibility of the
        lossless DS the liftoff then mirrors the touchdown and the next VLO
        repeats the start. (Next VLO height equal to ``vlo_height`` alone has
        non-symmetric roots too, so it is not used.) Several symmetric angles
        may exist: the steepest (smallest theta, largest Shahbazi 2017 alpha) is
        returned, or all of them, in increasing theta, with ``all_roots``;
        ``nan``/``[]`` if none. The scan covers theta in
        ``(acos(vlo_height / l0), theta_max]``, where the swing leg can reach the
        ground below the VLO height. Shahbazi 2017's relative angle
        ``alpha_rel = alpha - alpha_n`` is ``theta_n - theta`` in slipoc's sign.

        Parameters
        ----------
        vlo_height, vlo_speed : float
            The VLO [m], [m/s], as for :meth:`step`.
        n_scan : int, default 64
            Scan points (an integer >= 2); each sign change of the midpoint's
            ``dy`` between two of them is refined by Brent's method.
        theta_max : float, default 1.2
            End of the scan [rad], in (0, pi/2).

        A refined sign change counts as a root only if the step there completes
        (``ok``) with ``|dy| <= 1e-9 (v + sqrt(g l0))`` at the midpoint: where the
        midpoint leaves double stance the residual jumps, and a jump is no root.
        """
        y, v, _ = self._check_vlo(vlo_height, vlo_speed, 0.0)
        if isinstance(n_scan, bool) or not isinstance(n_scan, (int, np.integer)) or n_scan < 2:
            raise InvalidParameterError("n_scan", n_scan, "an integer >= 2 (scan points)")
        theta_max = check_real(
            "theta_max", theta_max, 0.0, math.pi / 2, low_open=True, high_open=True
        )
        leg = self.lossless()
        lo = math.acos(min(1.0, y / self.l0)) + 1e-9
        # The residual's scale: a root is where |midpoint dy| is round-off of it.
        tol = _NEUTRAL_RESIDUAL * (v + math.sqrt(self.g * self.l0))

        def residual(th: float) -> float:
            r = leg.step(y, v, th)
            return r.midpoint.dy if r.midpoint is not None else math.nan

        def symmetric(th: float) -> bool:
            r = leg.step(y, v, th)
            return r.ok and r.midpoint is not None and abs(r.midpoint.dy) <= tol

        # A sign change of the residual is a root only if the residual vanishes
        # there and the step completes: where the midpoint leaves double stance
        # the residual jumps, and the bracket shrinks onto the jump instead.
        scan = scan_roots(residual, lo, theta_max, int(n_scan)) if theta_max > lo else []
        roots = sorted(th for th in scan if symmetric(th))
        if all_roots:
            return roots
        return roots[0] if roots else math.nan

    def simulate(
        self,
        n_steps: int,
        vlo_height: float,
        vlo_speed: float,
        control: Callable[[int, EventState], object] | float | Sequence,
        *,
        vlo_vertical_speed: float = 0.0,
        terrain: Sequence[float] | Callable[[float], float] | None = None,
        method: str = "exact",
        stop_on_failure: bool = True,
        dense: bool = False,
    ) -> Run:
        """Chain ``n_steps`` steps, choosing the inputs at each VLO.

        ``control(i, vlo)`` returns the touchdown angle [rad] or a dict with
        ``touchdown_angle`` and optionally ``stiffness_update`` (a stiffness or
        a callable of the virtual-bottom state, Shahbazi 2017 (63)). Each step's
        final stiffness carries over to the next step's stance leg unless
        the control sets it again.

        The start VLO (``vlo_height``, ``vlo_speed``, ``vlo_vertical_speed``, as
        for :meth:`step`), ``method``, ``n_steps`` (an integer >= 1) and a
        constant or sequence ``control`` are checked before the first step:
        :class:`InvalidParameterError`, not a ``"control_failed"`` run. What a
        callable control returns is checked per step (``"control_failed"``).

        ``terrain`` [m] (default level ground at 0), as :meth:`SLIP.simulate` takes it:
        ``terrain[i]`` is the ground height under the i-th step's landing fore foot (a
        1-D sequence of at least ``n_steps`` heights in [-1e9, 1e9]; the first stance
        foot stands at 0), or a callable ``h(x)`` of the world ``x`` [m] (the start
        VLO at ``x = 0``, its stance foot on ``h(0)``), where the swing leg's tip first
        reaches the terrain (:func:`slipoc.sim.walking_terrain.terrain_contact`). Each step's
        hind foot stands on the ground its fore foot landed on in the step before;
        ``vlo_height`` and every event's ``y`` are world heights. A callable that
        raises or returns a non-finite height at the start is an
        :class:`InvalidParameterError`, later it ends the run ``"no_touchdown"``
        naming it. Uneven ground needs ``method="exact"``.
        """
        walkers = [self]  # the walker of the next step: its stiffness carries over
        # Every argument is checked before the first step: a bad start is the
        # caller's error, not a "control_failed" run.
        check_choice("method", method, self.METHODS)
        heights, ground = _terrain(terrain, n_steps)
        if ground[0] != 0.0:  # the first stance leg's length is the height above h(0)
            yw = check_bounded("vlo_height", vlo_height)
            _, v, vy = self._check_vlo(yw - ground[0], vlo_speed, vlo_vertical_speed)
            y = yw
        else:
            y, v, vy = self._check_vlo(vlo_height, vlo_speed, vlo_vertical_speed)
        if method != "exact" and (callable(terrain) or any(h != 0.0 for h in heights or [])):
            raise InvalidParameterError(
                "terrain", terrain, f"None or zeros for method {method!r} (level ground at 0)"
            )
        if isinstance(control, np.ndarray) and control.ndim == 0:
            control = control.item()  # a number, as check_real reads a 0-d array
        if is_count(n_steps):
            check_control(control, int(n_steps), "step")

        def advance(
            i: int, vlo: EventState
        ) -> tuple[StepResult, dict[str, float], EventState | None]:
            walker = walkers[-1]
            u = apply_control(control, i, vlo, {"stiffness_update": None})
            hh, reason = ground[-1], ""
            hf: float | None = 0.0 if heights is None else heights[i]
            if vlo.y - hh > walker.l0:
                s = StepResult(status="airborne", reason="the VLO is above the leg length")
            else:
                th = _touchdown_angle(u["touchdown_angle"])
                if callable(terrain):
                    hf, reason = terrain_contact(
                        walker.m, walker.k, walker.l0, walker.b, walker.g, vlo.y, vlo.dx, th,
                        terrain, stance_ground=hh, vlo_vertical_speed=vlo.dy, x0=vlo.x,
                        **walker._kw(),
                    )  # fmt: skip
                if hf is None:
                    s = StepResult(status="no_touchdown", reason=reason, touchdown_angle=th)
                else:
                    s = walker.step(
                        vlo.y,
                        vlo.dx,
                        th,
                        vlo.dy,
                        method,
                        stiffness_update=u.get("stiffness_update"),
                        dense=dense,
                        **_grounds(hh, hf),
                    )
            if s.ok:
                ground.append(s.y_fore)
            if s.ok and s.stiffness_after_bottom != walker.k:
                walkers.append(walker.replace(k=s.stiffness_after_bottom))
            used = {
                "touchdown_angle": float(u["touchdown_angle"]),
                "stiffness": walker.k,
                "stiffness_after_bottom": s.stiffness_after_bottom,
            }
            if terrain is not None:
                used.update(stance_ground_height=hh, ground_height=math.nan if hf is None else hf)
            return s, used, s.vlo_next

        start = EventState(0.0, 0.0, y, v, vy)
        return chain(n_steps, start, advance, label="step", stop_on_failure=stop_on_failure)


def _grounds(hind: float, fore: float) -> dict[str, float]:
    """:meth:`BSLIP.step`'s ground arguments, none on level ground at 0 (the default)."""
    return {} if hind == fore == 0.0 else {"ground_height": fore, "stance_ground_height": hind}


def _terrain(terrain: object, n_steps: int) -> tuple[list[float] | None, list[float]]:
    """:meth:`BSLIP.simulate`'s terrain checked: (per-step heights or None, [start ground])."""
    if terrain is None:
        return None, [0.0]
    if callable(terrain):
        try:
            h0 = float(terrain(0.0))
        except Exception as exc:  # a user callable: its failure is named, not a traceback
            raise InvalidParameterError(
                "terrain", terrain, f"a callable h(x) [m] (terrain(0) raised {exc!r})"
            ) from exc
        return None, [check_bounded("terrain(0)", h0)]
    n = int(n_steps) if is_count(n_steps) else 1
    return check_sequence("terrain", terrain, n, "step"), [0.0]


def _touchdown_angle(value: float) -> float:
    """The swing leg's touchdown angle [rad], checked in (0, pi/2) (Shahbazi 2017 (56))."""
    return check_real("touchdown_angle", value, 0.0, math.pi / 2, low_open=True, high_open=True)
