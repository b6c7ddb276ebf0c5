"""Viability kernels and regions of attraction of the running and walking SLIP, at scale.

:func:`transition_map` (the running SLIP's apex), :func:`walking_transition_map`
(the walking B-SLIP's VLO, Shahbazi 2017) and :func:`viability_kernel` (Heim
and Sproewitz 2019's state-action formulation, as in sheim/vibly),
:func:`region_of_attraction` (the engine: a closed loop of
:func:`slipoc.closed_loop.run_closed_loop`, with a controller factory of
:mod:`.controllers` or fixed inputs and disturbances, from every point of a grid
of initial states and plant parameters; ``variants=`` compares closed loops on one grid;
:mod:`.walking_roa` and :mod:`.flat_roa` run Shahbazi 2017 Figs. 9-10 and Chen 2020
Figs. 4-5 on it), and their figures. Every grid runs through
:func:`slipoc.sim.sweep.sweep`: all local cores by default, a Dask cluster with
``scheduler=``, resumable in an ``out`` folder.
"""

from __future__ import annotations

from .attraction import (
    CRITERIA,
    INPUT_AXES,
    PLANT_AXES,
    RegionOfAttraction,
    Variant,
    region_of_attraction,
    roa_row,
)
from .controllers import (
    DeadbeatFactory,
    FixedInputs,
    FlatQPFactory,
    LinearDeadbeatFactory,
    WalkingPolicyFactory,
)
from .figures import heat_map, kernel_figure, roa_figure, walking_kernel_figure
from .transition import (
    Kernel,
    TransitionMap,
    nearest_cell,
    transition_map,
    transition_row,
    viability_kernel,
)
from .walking import WalkingTransitionMap, walking_transition_map, walking_transition_row

__all__ = [
    "CRITERIA",
    "DeadbeatFactory",
    "FixedInputs",
    "FlatQPFactory",
    "LinearDeadbeatFactory",
    "Variant",
    "INPUT_AXES",
    "PLANT_AXES",
    "WalkingPolicyFactory",
    "Kernel",
    "RegionOfAttraction",
    "TransitionMap",
    "heat_map",
    "kernel_figure",
    "nearest_cell",
    "region_of_attraction",
    "roa_figure",
    "roa_row",
    "transition_map",
    "transition_row",
    "viability_kernel",
    "WalkingTransitionMap",
    "walking_kernel_figure",
    "walking_transition_map",
    "walking_transition_row",
]
