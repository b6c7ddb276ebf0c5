"""Analytic stance maps and return maps as casadi Functions.

Running (Ankarali 2010): ``"geyer"`` (Geyer et al. 2005), ``"damped"`` (Ankarali 2010
(3)-(17)), ``"improved"`` (ours) in :mod:`.running_stance`; composed apex-to-apex
maps and the return map with Jacobians in :mod:`.running` (their fixed points,
the periodic gaits, are searched through the facade: :mod:`slipoc.periodic`).
Walking (Shahbazi 2017): the AT-SLIP equivalence, ``"um"`` and ``"pb"`` double-stance
maps and the VLO return map.
"""
