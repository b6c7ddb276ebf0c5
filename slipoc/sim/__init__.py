"""Exact hybrid simulation with precise event location, and batch sweeps."""
