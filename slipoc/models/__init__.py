"""Exact dynamics of the SLIP family as casadi SX: the one symbolic source.

Each module builds its expressions once (``functions()`` is cached) and hands
out casadi Functions with named inputs and outputs; simulation, analytic maps,
OCPs and generated C all start from these. Imports casadi only.
"""
