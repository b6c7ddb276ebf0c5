"""Picklable controller factories for the region-of-attraction engine.

The engine (:func:`slipoc.viability.region_of_attraction`) builds the closed
loop of every grid point in a sweep worker, so it takes a *factory*: a
picklable callable ``(plant) -> Controller`` (:class:`slipoc.closed_loop.Controller`)
called with the grid point's plant (a :class:`slipoc.SLIP` or a
:class:`slipoc.BSLIP`, or any plant :func:`slipoc.closed_loop.run_closed_loop`
accepts). Any such callable works (a module-level function, a
:func:`functools.partial`, an instance); these are the ones slipoc's studies use:

:class:`FixedInputs`
    the same inputs every stride (the uncontrolled gait: a constant touchdown
    angle, Shahbazi 2017 footnote 8's scan, or the running SLIP's angle and k_d).
:class:`DeadbeatFactory`
    deadbeat apex control on a return map (Ankarali 2010 s.5.2,
    :class:`slipoc.closed_loop.Deadbeat`), one per process and plant.
:class:`WalkingPolicyFactory`
    Shahbazi 2017 s.6's touchdown-angle policy (61), and with ``regulator`` the
    stiffness update (63) regulating the energy of the first VLO of the run
    (Shahbazi 2017 s.6.2: ``E_v0`` is the initial VLO's energy).
:class:`FlatQPFactory`
    Chen 2020 s.III-C's flat-QP controller (:class:`slipoc.closed_loop.FlatQP`) of
    an :class:`slipoc.ActuatedSLIP` plant, its QPs built once per process and plant.
:class:`LinearDeadbeatFactory`
    Chen 2020 s.IV-A's baseline, the linearised deadbeat law
    (:class:`slipoc.closed_loop.LinearDeadbeat`), on the lossless SLIP plant.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..closed_loop import Deadbeat, Decision, FlatQP, LinearDeadbeat, Observation, WalkingPolicy
from ..control.deadbeat import DeadbeatOptions
from ..control.flat import FlatController, FlatControlOptions
from ..control.walking import EnergyRegulatorOptions, TouchdownPolicyOptions
from ..errors import InvalidParameterError
from ..results import EventState


class _Fixed:
    """A :class:`~slipoc.closed_loop.Controller` that decides the same inputs every stride."""

    name = "fixed_inputs"

    def __init__(self, inputs: dict[str, float]) -> None:
        self.inputs = inputs

    def reset(self) -> None:
        return None

    def decide(self, state: Observation, target: np.ndarray) -> Decision:
        return Decision(dict(self.inputs), "ok")


@dataclass(frozen=True)
class FixedInputs:
    """Factory of a controller with fixed inputs: ``touchdown_angle`` [rad] every stride and,
    for the running SLIP, ``decompression_stiffness`` k_d [N/m] (None: the plant's k).

    >>> import slipoc
    >>> c = FixedInputs(0.3)(slipoc.SLIP(80.0, 8200.0, 1.0))
    >>> c.inputs
    {'touchdown_angle': 0.3, 'decompression_stiffness': 8200.0}
    """

    touchdown_angle: float
    decompression_stiffness: float | None = None

    def __call__(self, plant: Any) -> _Fixed:
        from ..bslip import BSLIP

        u = {"touchdown_angle": float(self.touchdown_angle)}
        if not isinstance(plant, BSLIP):  # a walker's only input is its angle (Shahbazi 2017 s.6)
            kd = self.decompression_stiffness
            u["decompression_stiffness"] = float(plant.k if kd is None else kd)
        return _Fixed(u)


def _plant_key(plant: Any) -> tuple[Any, ...]:
    # What makes two plants the same model: their class, parameters and tolerances.
    return (type(plant), *sorted((k, repr(v)) for k, v in vars(plant).items()))


#: One controller per thread, factory and plant: building one compiles its map (builds
#: its QPs, its periodic gait). Per thread because a controller is mutable (reset and
#: decided on by one run at a time) and a Dask worker runs rows in several threads.
_CACHE: dict[tuple[Any, ...], Any] = {}
_LOCK = threading.Lock()


def _cached(key: tuple[Any, ...], build: Any) -> Any:
    """The controller of ``key`` built by ``build()`` once per thread of the process."""
    key = (threading.get_ident(), *key)
    with _LOCK:
        hit = _CACHE.get(key)
    if hit is not None:
        return hit
    made = build()  # (outside the lock: another thread's build need not wait for this one)
    with _LOCK:
        if len(_CACHE) >= 16:  # a sweep over a plant axis, many threads: keep it bounded
            _CACHE.clear()
        _CACHE[key] = made
    return made


@dataclass(frozen=True)
class DeadbeatFactory:
    """Factory of :class:`slipoc.closed_loop.Deadbeat` on the return map ``method``
    (Ankarali 2010 s.5.2), cached per process and plant (the loop resets it every run)."""

    method: str = "damped"
    options: DeadbeatOptions | None = None

    def __call__(self, plant: Any) -> Any:
        key = ("deadbeat", self.method, self.options, _plant_key(plant))
        return _cached(key, lambda: Deadbeat(plant, self.method, self.options))


class _StartEnergyPolicy:
    """(61) with (63) regulating the energy [J] of the first VLO it measures (Shahbazi 2017
    s.6.2): the regulated :class:`~slipoc.closed_loop.WalkingPolicy` is built at that VLO."""

    name = "walking_policy"

    def __init__(
        self, walker: Any, policy: TouchdownPolicyOptions, regulator: EnergyRegulatorOptions
    ) -> None:
        self.walker, self.policy, self.regulator = walker, policy, regulator
        self.inner: WalkingPolicy | None = None

    @property
    def stiffness_decisions(self) -> list[Any]:
        return [] if self.inner is None else self.inner.stiffness_decisions

    def reset(self) -> None:
        self.inner = None

    def decide(self, state: Observation, target: np.ndarray) -> Decision:
        if self.inner is None:
            v = state.apex
            e0 = self.walker.vlo_energy(v.y, v.dx, v.dy)
            self.inner = WalkingPolicy(
                self.walker, self.policy, target_energy=e0, regulator_options=self.regulator
            )
            self.inner.reset()
        return self.inner.decide(state, target)

    def stiffness_update(self, virtual_bottom: EventState, stiffness: float) -> float:
        """Shahbazi 2017 (63): ``k'`` [N/m] at the virtual bottom (``stiffness``: the step's k)."""
        assert self.inner is not None  # (the loop decides before it steps)
        return self.inner.stiffness_update(virtual_bottom, stiffness)


@dataclass(frozen=True)
class WalkingPolicyFactory:
    """Factory of Shahbazi 2017 s.6's walking controller for a :class:`slipoc.BSLIP` plant.

    ``policy``: the touchdown-angle policy (61)'s options; ``regulator``: with it,
    the stiffness update (63) at each virtual bottom, regulating the energy of the
    run's first VLO (Fig. 10); without it, (61) alone (Fig. 9).
    """

    policy: TouchdownPolicyOptions = field(default_factory=TouchdownPolicyOptions)
    regulator: EnergyRegulatorOptions | None = None

    def __call__(self, plant: Any) -> Any:
        if self.regulator is None:
            return WalkingPolicy(plant, self.policy)
        return _StartEnergyPolicy(plant, self.policy, self.regulator)


def _plant_of_type(plant: Any, kind: type, what: str) -> None:
    if not isinstance(plant, kind):
        raise InvalidParameterError("plant", plant, what)


@dataclass(frozen=True)
class FlatQPFactory:
    """Factory of Chen 2020 s.III-C's flat-QP controller (:class:`slipoc.closed_loop.FlatQP`)
    of an :class:`slipoc.ActuatedSLIP` plant, planning on that plant with ``options``.

    ``options.target_apex`` ``(height [m], speed [m/s])`` is the apex it steers to (the
    run's target must be it); ``options.noise`` must be 0 (noise is the loop's
    :class:`~slipoc.closed_loop.MeasurementNoise`). The :class:`FlatController` (its
    stance QP (14) and flight optimisation) is built once per process and plant; each
    call returns a fresh adapter on it (the loop resets it every run).
    """

    options: FlatControlOptions = field(default_factory=FlatControlOptions)

    def __call__(self, plant: Any) -> FlatQP:
        from ..actuated_slip import ActuatedSLIP

        _plant_of_type(plant, ActuatedSLIP, "a slipoc.ActuatedSLIP (Chen 2020's actuated leg)")
        key = ("flat_qp", self.options, _plant_key(plant))
        return FlatQP(_cached(key, lambda: FlatController(plant, self.options)))


@dataclass(frozen=True)
class LinearDeadbeatFactory:
    """Factory of Chen 2020 s.IV-A's baseline, the linearised deadbeat law
    (:class:`slipoc.closed_loop.LinearDeadbeat`, after Wensing & Orin 2013), of a
    :class:`slipoc.SLIP` plant: linearised about the periodic gait through each target of
    the lossless leg ``(m, k, l0, g)`` of the plant (its damping is a model error), each
    target's gait and linearisation built once per process and plant."""

    def __call__(self, plant: Any) -> LinearDeadbeat:
        from ..slip import SLIP

        _plant_of_type(plant, SLIP, "a slipoc.SLIP (the law is linearised about its gait)")
        key = ("linear_deadbeat", _plant_key(plant))
        return _cached(key, lambda: LinearDeadbeat(plant.m, plant.k, plant.l0, plant.g))


__all__ = [
    "FixedInputs",
    "DeadbeatFactory",
    "WalkingPolicyFactory",
    "FlatQPFactory",
    "LinearDeadbeatFactory",
]
