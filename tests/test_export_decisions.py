"""The catalog's optimisation decisions (slipoc.export.decisions): the flight touchdown-angle
search and the running OCP are exported by ``slipoc codegen`` with documented headers."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from slipoc.control.deadbeat_function import STATUS_CODES
from slipoc.control.flat import CHEN2020, desired_takeoff
from slipoc.control.flight import FlightPlanner
from slipoc.export import catalog
from slipoc.export.command import add_subparser, run
from slipoc.ocp.flat_qp import StanceQP

P = (CHEN2020["m"], CHEN2020["k"], CHEN2020["l0"], CHEN2020["g"])


def test_the_flight_entry_decides_as_the_python_planner():
    f = catalog.get("actuated_flight_plan")
    assert f.name_in() == ["xf", "params", "target"]
    assert catalog.entry("actuated_flight_plan").decision
    planner = FlightPlanner(StanceQP(P, desired_takeoff(*P, *CHEN2020["target_apex"])[0]))
    xf, p, target = catalog.sample("actuated_flight_plan", 4, seed=5)
    n_ok = 0
    for j in range(4):
        out = [float(v) for v in f(xf[:, j], p[:, j], target[:, j])]
        py = planner.plan(xf[:, j])
        assert out[4] == (STATUS_CODES["ok"] if py.ok else STATUS_CODES["infeasible"])
        if py.ok:  # golden-section steps for Brent: never worse beyond the search's tolerance
            n_ok += 1
            assert out[3] <= py.value * (1 + 1e-3) + 1e-9
    assert n_ok >= 2  # the sample is near the hop: most states are feasible
    bad = [float(v) for v in f(np.r_[xf[:4, 0], np.nan], p[:, 0], target[:, 0])]
    assert bad[4] == STATUS_CODES["bad_input"] and all(v == 0 for i, v in enumerate(bad) if i != 4)


def _parse(argv):
    ap = argparse.ArgumentParser(prog="slipoc")
    add_subparser(ap.add_subparsers(dest="command", required=True))
    return ap.parse_args(argv)


@pytest.mark.parametrize("name", ["actuated_flight_plan", "slip_ocp_damped_10"])
def test_slipoc_codegen_exports_the_decision_with_its_status_codes(tmp_path, name):
    assert run(_parse(["codegen", name, "--out", str(tmp_path / "o")])) == 0
    header = (tmp_path / "o" / f"{name}_rt.h").read_text()
    assert f"{name}_rt_eval" in header and "bad_input" in header
    assert f"{STATUS_CODES['bad_input']} bad_input" in header
    assert (tmp_path / "o" / f"{name}.c").stat().st_size > 0
