"""Analytic stance maps and return maps as casadi Functions.

Running (seed000): ``"geyer"`` (Geyer et al. 2005), ``"damped"`` (seed000
(3)-(17)), ``"improved"`` (ours) in :mod:`.running_stance`; composed apex-to-apex
maps and the return map with Jacobians in :mod:`.running`; fixed points and
periodic gaits in :mod:`.fixed_points`. Walking (seed001): the AT-SLIP
equivalence, ``"um"`` and ``"pb"`` double-stance maps and the VLO return map.
"""
