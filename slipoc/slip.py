"""``slipoc.SLIP``: the damped monopedal SLIP (running), Ankarali 2010.

The user-facing object ties the model, the exact simulator and (with the maps
issue) the analytic stance maps together. Angles follow docs/conventions.md:
from the vertical, positive with the foot ahead of the hip.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Literal, overload

import casadi as ca

from ._common import (
    SpringLeg,
    apply_control,
    chain,
    check_control,
    check_sequence,
    scan_roots,
)
from ._deprecation import deprecated_alias
from .errors import InvalidParameterError
from .maps import running as _maps
from .models import running as _models
from .results import EventState, Run, StrideResult, checked
from .sim import running as _exact

if TYPE_CHECKING:  # (periodic imports the maps: imported where used)
    from .periodic import PeriodicGait
from .validation import (
    check_bounded,
    check_choice,
    check_count,
    check_parameter,
    check_positive,
    check_real,
)

_SOLVE_FOR = ("touchdown_angle", "decompression_stiffness")


def _touchdown_angle(value: object) -> float:
    """A touchdown angle [rad] in (-pi/2, pi/2) (docs/conventions.md, Angles)."""
    return check_real(
        "touchdown_angle", value, -math.pi / 2, math.pi / 2, low_open=True, high_open=True
    )


def _stiffness(value: object) -> float | None:
    """A decompression stiffness [N/m] in the numerical domain, or None (the default k)."""
    return None if value is None else check_parameter("decompression_stiffness", value)


class SLIP(SpringLeg):
    """Damped spring-loaded inverted pendulum for running, Ankarali 2010 (1)-(2).

    Parameters
    ----------
    m : float
        Mass [kg], in [1e-9, 1e9] (the numerical domain, docs/conventions.md).
    k : float
        Leg stiffness [N/m], in [1e-9, 1e9].
    l0 : float
        Leg rest length [m], in [1e-9, 1e9].
    b : float, default 0
        Leg damping [N s/m], finite and >= 0; the damping ratio is
        ``zeta0 = b / (2 sqrt(m k))`` (at most 1e4 for the exact simulator, below 1
        for the analytic maps).
    g : float, default 9.81
        Gravity [m/s^2], in [1e-9, 1e9].
    collapse_length : float, optional
        Leg length [m] below which the stride fails with ``"leg_collapsed"``
        (default 0.05 l0).
    rtol, atol : float
        Integrator tolerances of the exact method (defaults 1e-10, 1e-12).

    Examples
    --------
    >>> leg = SLIP(m=1.0, k=1000.0, l0=1.0, b=2.0)
    >>> s = leg.stride(apex_height=1.3, apex_speed=3.0, touchdown_angle=0.25)
    >>> s.status, round(s.apex.y, 3)
    ('ok', 1.419)
    """

    METHODS = ("exact", "geyer", "damped", "improved")

    @property
    def zeta0(self) -> float:
        """Damping ratio b / (2 sqrt(m k)) (Ankarali 2010 s.5.1)."""
        return self.damping_ratio

    def energy(self, height: float, speed: float, vertical_speed: float = 0.0) -> float:
        """Mechanical energy [J] of the mass in flight, y from the ground y = 0.

        ``E = m (speed^2 + vertical_speed^2) / 2 + m g height`` (docs/conventions.md,
        Energies); ``height`` [m], ``speed`` and ``vertical_speed`` [m/s] finite real
        numbers in [-1e9, 1e9] (the numerical domain).
        """
        state = (
            0.0,
            check_bounded("height", height),
            check_bounded("speed", speed),
            check_bounded("vertical_speed", vertical_speed),
        )
        return float(_models.mechanical_energy(state, self.parameters.vector(), 0.0))

    def _apex(self, apex_height: object, apex_speed: object) -> tuple[float, float]:
        """The start apex of every public method, checked: (0, 1e9] m and [0, 1e9] m/s."""
        return (
            check_bounded("apex_height", apex_height, 0.0, low_open=True),
            check_bounded("apex_speed", apex_speed, 0.0),
        )

    # -- one stride ------------------------------------------------------
    def stride(
        self,
        apex_height: float,
        apex_speed: float,
        touchdown_angle: float,
        method: str = "exact",
        *,
        decompression_stiffness: float | None = None,
        liftoff_length: float | None = None,
        ground_height: float = 0.0,
        dense: bool = False,
        max_stance_time: float | None = None,
    ) -> StrideResult:
        """One stride from an apex (t = 0, x = 0) to the next apex.

        Parameters
        ----------
        apex_height : float
            Height of the starting apex above the world ground y = 0 [m], in
            (0, 1e9] (every dimensional input is in the numerical domain of
            docs/conventions.md: magnitude at most 1e9 in SI units).
        apex_speed : float
            Horizontal speed at the apex [m/s], in [0, 1e9].
        touchdown_angle : float
            Leg angle at touchdown [rad], from the vertical, positive with the
            foot ahead of the hip; in (-pi/2, pi/2). Negative angles are
            legitimate strides.
        method : str
            ``"exact"`` (integration) or an analytic map: ``"geyer"`` (Geyer
            et al. 2005, damping ignored), ``"damped"`` (Ankarali 2010), ``"improved"``
            (ours; :mod:`slipoc.maps.running_stance`). The maps need an
            underdamped leg (``b < 2 sqrt(m k)`` and the same with k_d).
        decompression_stiffness : float, optional
            k_d [N/m] in [1e-9, 1e9], the stiffness from bottom to liftoff (default k): the
            energy input of the deadbeat controllers. Switching at bottom adds
            ``(k_d - k) (l0 - r_b)^2 / 2`` to the stored spring energy.
        liftoff_length : float, optional
            Commanded liftoff length r_lo [m] in (0, l0] (Ankarali 2010 (15)); liftoff
            happens at the first of leg force zero (Ankarali 2010 (14)) and r = r_lo.
        ground_height : float, default 0
            Ground height at this stride's touchdown [m] (terrain), in [-1e9, 1e9];
            the foot lands at y = ground_height.
        dense : bool
            Also return dense samples (``result.trajectory``), spaced at most
            ``tolerances.dense_dt`` apart; a stride that would need more than
            :data:`slipoc.sim.engine.MAX_DENSE_SAMPLES` ends ``too_many_samples``.
        max_stance_time : float, optional
            Stance time limit [s] in (0, 1e9] (default ``20 pi / sqrt(k / m) + 10``);
            reaching it ends the stride ``no_liftoff``.

        Returns
        -------
        StrideResult
            Never raises for a gait failure: see ``result.status``.
        """
        check_choice("method", method, self.METHODS)
        ya, va = self._apex(apex_height, apex_speed)
        kd = _stiffness(decompression_stiffness)
        inputs = self.stride_inputs(touchdown_angle, kd, liftoff_length, ground_height)
        mst = (
            None
            if max_stance_time is None
            else check_bounded("max_stance_time", max_stance_time, 0.0, low_open=True)
        )
        if method != "exact":
            self._check_underdamped(method, kd)
            return checked(_maps.stride(method, self.parameters, inputs, ya, va), self.l0)
        self.check_exact_damping(kd)
        return checked(
            _exact.stride(
                self.parameters,
                inputs,
                ya,
                va,
                max_stance_time=mst,
                tolerances=self.tolerances,
                dense=dense,
            ),
            self.l0,
        )

    @property
    def parameters(self) -> _models.RunningParams:
        """The model's physical parameters (m, k, l0, b, g, collapse_length) as one object.

        Its ``vector()`` is the ``params`` layout of the model's Functions
        (:data:`slipoc.models.running.RunningParams.NAMES`, units in ``UNITS``).
        """
        return _models.RunningParams(self.m, self.k, self.l0, self.b, self.g, self.collapse_length)

    def stride_inputs(
        self,
        touchdown_angle: float,
        decompression_stiffness: float | None = None,
        liftoff_length: float | None = None,
        ground_height: float = 0.0,
    ) -> _models.StrideInputs:
        """One stride's inputs, validated for this model, with its defaults filled in.

        ``touchdown_angle`` [rad] in (-pi/2, pi/2); ``decompression_stiffness`` k_d
        [N/m] in [1e-9, 1e9] (default k); ``liftoff_length`` r_lo [m] in
        (collapse_length, l0] (default l0, Ankarali 2010 (15)); ``ground_height`` [m]
        in [-1e9, 1e9]. A bad value raises :class:`~slipoc.InvalidParameterError`
        naming it (see :meth:`stride`).

        >>> SLIP(1.0, 1000.0, 1.0).stride_inputs(0.2).vector().tolist()
        [0.2, 1000.0, 1.0, 0.0]
        """
        th = _touchdown_angle(touchdown_angle)
        kd = _stiffness(decompression_stiffness)
        rlo = (
            None
            if liftoff_length is None
            else check_real(
                "liftoff_length", liftoff_length, self.collapse_length, self.l0, low_open=True
            )
        )
        hg = check_bounded("ground_height", ground_height)
        return _models.StrideInputs.of(self.parameters, th, kd, rlo, hg)

    def _check_underdamped(self, method: str, k_d: float | None = None) -> None:
        for name, k in (("zeta0", self.k), ("zeta0 with decompression_stiffness", k_d)):
            if k is not None and self.b >= 2.0 * math.sqrt(self.m * k):
                raise InvalidParameterError(
                    name,
                    self.b / (2.0 * math.sqrt(self.m * k)),
                    f"< 1 for method {method!r} (the analytic maps assume an underdamped leg)",
                )

    def stance_vector(self, liftoff_length: float | None = None) -> list[float]:
        """The exact stance dynamics' vector ``p = (m, k, l0, b, g, r_lo, r_min)``.

        What ``slipoc.models.running.functions()``'s ``rhs``, ``events`` and
        ``event_state`` (and the generated ``slip_stance_rhs``, ``slip_stance_events``)
        take: :attr:`parameters` with the liftoff length r_lo [m] (default l0) put in,
        by :func:`slipoc.models.running.stance_vector`. The maps take ``params`` and
        ``inputs`` instead.
        """
        r_lo = self.l0 if liftoff_length is None else liftoff_length
        return [float(v) for v in _models.stance_vector(self.parameters.vector(), r_lo)]

    #: Deprecated: the maps take ``parameters.vector()`` and ``stride_inputs(...).vector()``
    #: now; :meth:`stance_vector` is what this returned.
    params = deprecated_alias(stance_vector, "params")
    params.__doc__ = (
        "Deprecated alias of :meth:`stance_vector` (the maps now take ``params`` and "
        "``inputs``: :attr:`parameters` and :meth:`stride_inputs`)."
    )

    # -- the analytic maps as casadi Functions -----------------------------
    def stance_map(self, method: str = "damped", *, compiled: bool = False) -> ca.Function:
        """The stance map touchdown -> bottom -> liftoff as a ``casadi.Function``.

        Inputs ``xs_td`` = (r, theta, rdot, thetadot) at touchdown, ``params``
        (:attr:`parameters`' ``vector()``), ``inputs`` (a :meth:`stride_inputs`'
        ``vector()``; the stance uses its k_d and liftoff length); outputs ``t_b, xs_b,
        t_lo, xs_lo, by_force, liftoff_found, energy_corrected, E_damping, zeta_c,
        zeta_d`` (times from touchdown [s]). Symbolic in state and parameters: call ``.jacobian()``
        or generate C. ``compiled=True`` returns it compiled to C (cached).
        """
        from .codegen import compile_function
        from .maps.running_stance import stance_function

        check_choice("method", method, self.METHODS[1:])
        f = stance_function(method)
        return compile_function(f) if compiled else f

    def apex_map(self, method: str = "damped", *, compiled: bool = False) -> ca.Function:
        """The full apex-to-apex stride map as a ``casadi.Function``.

        Inputs ``apex_height`` [m], ``apex_speed`` [m/s], ``params``
        (:attr:`parameters`' ``vector()``) and ``inputs`` (a :meth:`stride_inputs`'
        ``vector()``); outputs the event vectors ``touchdown, bottom, liftoff, apex``
        (each t, x, y, dx, dy), ``foot_x``, ``gap``, the polar states and flags.
        """
        from .codegen import compile_function

        check_choice("method", method, self.METHODS[1:])
        f = _maps.apex_to_apex(method)
        return compile_function(f) if compiled else f

    def return_map(self, method: str = "damped", *, compiled: bool = False) -> ca.Function:
        """The Poincare map ``(y, v) -> (y', v')`` with Jacobians, as a ``casadi.Function``.

        Inputs ``apex`` (height [m], speed [m/s]), ``params`` (:attr:`parameters`'
        ``vector()``) and ``inputs`` (a :meth:`stride_inputs`' ``vector()``); outputs
        ``apex_next``, ``A`` (2x2, d next / d apex) and ``B`` (2x2, d next / d u with
        ``u`` = (touchdown angle [rad], k_d [N/m]), the first two inputs).

        >>> leg = SLIP(1.0, 1000.0, 1.0, 2.0)
        >>> f = leg.return_map()
        >>> nxt = f([1.3, 3.0], leg.parameters.vector(), leg.stride_inputs(0.25).vector())[0]
        >>> round(float(nxt[0]), 4) == round(leg.stride(1.3, 3.0, 0.25, "damped").apex.y, 4)
        True
        """
        from .codegen import compile_function

        check_choice("method", method, self.METHODS[1:])
        f = _maps.return_map(method)
        return compile_function(f) if compiled else f

    def periodic_gait(
        self,
        apex_height: float,
        apex_speed: float,
        method: str = "damped",
        *,
        touchdown_angle: float | None = None,
        decompression_stiffness: float | None = None,
        solve_for: Sequence[str] | None = None,
        tol: float = 1e-10,
        max_iter: int = 50,
    ) -> PeriodicGait:
        """Inputs that make the apex ``(apex_height, apex_speed)`` a fixed point.

        ``apex_height`` and ``apex_speed`` as in :meth:`stride`. ``solve_for``
        names the unknowns, a non-empty tuple or list of distinct names:
        ``("touchdown_angle",)`` (default for a lossless leg, where energy fixes
        the speed), ``("decompression_stiffness",)`` or ``("touchdown_angle",
        "decompression_stiffness")`` (default with damping: the stiffness switch
        supplies the lost energy). ``touchdown_angle`` [rad] in (-pi/2, pi/2)
        and ``decompression_stiffness`` [N/m] in [1e-9, 1e9] are the initial
        guesses (defaults: the neutral angle and k); ``tol`` > 0 the residual
        [m, m/s] to reach; ``max_iter`` an integer >= 0. Newton with the map's
        Jacobian; ``method="exact"`` refines on the exact model with
        finite-difference Jacobians. Returns a :class:`slipoc.periodic.PeriodicGait`
        (status, inputs, the return map's Jacobian and its eigenvalues).
        """
        from .periodic import periodic_inputs

        check_choice("method", method, self.METHODS)
        ya, va = self._apex(apex_height, apex_speed)
        th0 = None if touchdown_angle is None else _touchdown_angle(touchdown_angle)
        kd0 = _stiffness(decompression_stiffness) or self.k
        if solve_for is None:
            solve_for = _SOLVE_FOR[:1] if self.b == 0 else _SOLVE_FOR
        elif not (
            isinstance(solve_for, (tuple, list))
            and 0 < len(solve_for) == len(set(map(repr, solve_for)))
            and all(isinstance(n, str) and n in _SOLVE_FOR for n in solve_for)
        ):
            raise InvalidParameterError(
                "solve_for",
                solve_for,
                "a non-empty tuple or list of distinct names from "
                + ", ".join(map(repr, _SOLVE_FOR)),
            )
        tol = check_positive("tol", tol)
        max_iter = check_count("max_iter", max_iter, 0)
        if method != "exact":
            self._check_underdamped(method)
        if th0 is None:
            th0 = self.neutral_angle(ya, va)
        return periodic_inputs(self, ya, va, method, th0, kd0, tuple(solve_for), tol, max_iter)

    # -- the neutral angle ---------------------------------------------------
    @overload
    def neutral_angle(
        self,
        apex_height: float,
        apex_speed: float,
        ground_height: float = 0.0,
        *,
        all_roots: Literal[False] = False,
        n_scan: int = 16,
    ) -> float: ...

    @overload
    def neutral_angle(
        self,
        apex_height: float,
        apex_speed: float,
        ground_height: float = 0.0,
        *,
        all_roots: Literal[True],
        n_scan: int = 16,
    ) -> list[float]: ...

    @overload
    def neutral_angle(
        self,
        apex_height: float,
        apex_speed: float,
        ground_height: float = 0.0,
        *,
        all_roots: bool,
        n_scan: int = 16,
    ) -> float | list[float]: ...

    def neutral_angle(
        self,
        apex_height: float,
        apex_speed: float,
        ground_height: float = 0.0,
        *,
        all_roots: bool = False,
        n_scan: int = 16,
    ) -> float | list[float]:
        """Touchdown angle of a symmetric stance of the *lossless* leg [rad].

        Symmetric: the leg is vertical at maximum compression (theta_b = 0), so
        by time reversibility liftoff mirrors touchdown and the next apex
        repeats the start. Found by root-finding on the exact map of
        ``self.lossless()`` (damping is ignored on purpose: the seeds' relative
        touchdown angle is ``theta_td = theta_neutral + theta_rel`` with the
        neutral angle of the lossless model at the same apex, whatever b is).

        ``apex_height``, ``apex_speed`` and ``ground_height`` as in :meth:`stride`;
        ``n_scan`` (an integer >= 2) is the number of angles scanned for sign
        changes. Returns the root closest to the vertical (or all roots with
        ``all_roots=True``); ``nan`` (or ``[]``) if there is none.
        """
        ya, va = self._apex(apex_height, apex_speed)
        hg = check_bounded("ground_height", ground_height)
        n_scan = check_count("n_scan", n_scan, 2)
        leg = self.lossless()
        c = (ya - hg) / self.l0
        if c <= 0.0:
            return [] if all_roots else math.nan
        lo = 1e-6
        hi = math.pi / 2 - 1e-3 if c >= 1.0 else math.acos(c) - 1e-12
        # Touchdown must happen below the apex: theta in (acos(c), pi/2).
        if c < 1.0:
            lo, hi = math.acos(c) + 1e-9, math.pi / 2 - 1e-3

        def residual(th: float) -> float:
            inputs = _models.StrideInputs.of(leg.parameters, th, ground_height=hg)
            s = _exact.stride(leg.parameters, inputs, ya, va, tolerances=leg.tolerances)
            return s.bottom.theta if s.bottom is not None else math.nan

        roots = scan_roots(residual, lo, hi, n_scan)
        if all_roots:
            return roots
        return min(roots, key=abs) if roots else math.nan

    # -- many strides --------------------------------------------------------
    def simulate(
        self,
        n_strides: int,
        apex_height: float,
        apex_speed: float,
        control: Callable[[int, EventState], object] | float | Sequence,
        *,
        terrain: Sequence[float] | None = None,
        method: str = "exact",
        stop_on_failure: bool = True,
        dense: bool = False,
    ) -> Run:
        """Chain ``n_strides`` strides, choosing the inputs at each apex.

        ``control(i, apex)`` is called at the i-th apex (an :class:`EventState`
        in the world frame) and returns the touchdown angle [rad] or a dict
        with ``touchdown_angle`` and optionally ``decompression_stiffness`` and
        ``liftoff_length``. A constant or a per-stride sequence works too.
        ``terrain[i]`` is the ground height at the i-th touchdown (default 0).

        Every argument but the control is checked before the first stride
        (``InvalidParameterError``): ``n_strides`` an integer >= 1, the start
        apex as in :meth:`stride`, ``method``, and ``terrain`` a 1-D sequence of
        at least ``n_strides`` heights in [-1e9, 1e9] m. A control that gives an
        unusable input ends the run with status ``control_failed``, keeping the
        strides finished before it.
        """
        n = check_count("n_strides", n_strides)
        check_choice("method", method, self.METHODS)
        ya, va = self._apex(apex_height, apex_speed)
        heights = None if terrain is None else check_sequence("terrain", terrain, n, "stride")
        check_control(control, n, "stride")

        def advance(
            i: int, apex: EventState
        ) -> tuple[StrideResult, dict[str, float], EventState | None]:
            u = apply_control(
                control, i, apex, {"decompression_stiffness": None, "liftoff_length": None}
            )
            hg = 0.0 if heights is None else heights[i]
            s = self.stride(
                apex.y,
                apex.dx,
                u["touchdown_angle"],
                method,
                decompression_stiffness=u.get("decompression_stiffness"),
                liftoff_length=u.get("liftoff_length"),
                ground_height=hg,
                dense=dense,
            )
            used = {
                "touchdown_angle": float(u["touchdown_angle"]),
                "decompression_stiffness": s.inputs["decompression_stiffness"],
                "liftoff_length": s.inputs["liftoff_length"],
                "ground_height": hg,
            }
            return s, used, s.apex

        start = EventState(0.0, 0.0, ya, va, 0.0)
        return chain(n, start, advance, label="stride", stop_on_failure=stop_on_failure)
