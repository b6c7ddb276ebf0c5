"""Periodic gaits of the running SLIP as families (issue 14).

* :mod:`.returnmap`: the apex return map as a function of a named parameter,
  with its Jacobians (automatic differentiation on the maps; on the exact
  stride its exact sensitivities through the events, :func:`exact_jacobian`,
  or finite differences);
* :mod:`.vlo`: the walking SLIP's exact VLO-to-VLO Jacobian (:func:`exact_vlo_jacobian`);
* :mod:`.actuated`: the actuated SLIP's (Chen 2020) exact apex-to-apex Jacobian in the
  apex, the inputs and the stance and flight laws' coefficients
  (:func:`exact_actuated_jacobian`);
* :mod:`.floquet`: fixed points and their Floquet multipliers, the lossless
  leg reduced to its fixed-energy map of apex height;
* :mod:`.continuation`: pseudo-arclength continuation of a fixed point along
  one parameter, with folds and stability changes marked (:class:`Branch`);
* :mod:`.walking`: periodic walking gaits of the bipedal SLIP (fixed points of the
  VLO-to-VLO step) and their Floquet multipliers, the lossless walker reduced to its
  fixed-energy map (:func:`walking_fixed_point`, :func:`walking_periodic_gait`), and
  their family along the touchdown angle (:func:`walking_branch`);
* :mod:`.region`: the self-stable region of the lossless SLIP in (angle of
  attack, stiffness) at a fixed energy (Seyfarth 2002), and its brute-force
  check on the exact model.

The package drives the facade :class:`slipoc.SLIP` (validated strides), so
it sits in the facade layer beside :mod:`slipoc.periodic` (README.md,
"Architecture").
"""

from __future__ import annotations

from .actuated import exact_actuated_jacobian
from .continuation import END_STATUSES, ENERGY, Branch, continue_branch, plot_branches
from .floquet import (
    FixedPoint,
    fixed_point,
    fixed_points_at_energy,
    is_lossless,
    no_gait,
    periodic_gait,
)
from .region import (
    SEYFARTH_ENERGY,
    SEYFARTH_MODEL,
    StableRegion,
    brute_force_stable,
    stable_region,
)
from .returnmap import PARAMETERS, MapValue, ReturnMap, exact_jacobian, return_map_jacobian
from .vlo import exact_vlo_jacobian
from .walking import WalkingGait, walking_branch, walking_fixed_point, walking_periodic_gait

__all__ = [
    "END_STATUSES",
    "ENERGY",
    "PARAMETERS",
    "SEYFARTH_ENERGY",
    "SEYFARTH_MODEL",
    "Branch",
    "FixedPoint",
    "MapValue",
    "ReturnMap",
    "StableRegion",
    "WalkingGait",
    "brute_force_stable",
    "continue_branch",
    "exact_actuated_jacobian",
    "exact_jacobian",
    "exact_vlo_jacobian",
    "fixed_point",
    "fixed_points_at_energy",
    "is_lossless",
    "no_gait",
    "periodic_gait",
    "plot_branches",
    "return_map_jacobian",
    "stable_region",
    "walking_branch",
    "walking_fixed_point",
    "walking_periodic_gait",
]
