import json
import pathlib

import pytest

DATA = pathlib.Path(__file__).parent / "data"


@pytest.fixture(scope="session")
def reference_strides():
    """Exact strides of an independent implementation (tests/data/README.md)."""
    return json.loads((DATA / "strides.json").read_text())["cases"]


@pytest.fixture(scope="session")
def reference_steps():
    """Exact walking steps of an independent implementation (tests/data/README.md)."""
    return json.loads((DATA / "walking_steps.json").read_text())["cases"]


@pytest.fixture(scope="session")
def solved_small(tmp_path_factory):
    """``solved_small(stem) -> (results.json as a dict, output folder)``: problems/STEM.toml
    run once per session through ``slipoc solve --small`` as a user runs it, checked "ok"."""
    from slipoc.cli import main

    done: dict = {}

    def solve(stem: str):
        if stem not in done:
            out = tmp_path_factory.mktemp(stem) / "out"
            problem = pathlib.Path(__file__).parents[1] / "problems" / f"{stem}.toml"
            code = main(["solve", str(problem), "--small", "--out", str(out), "--no-plot",
                         "--quiet"])  # fmt: skip
            doc = json.loads((out / "results.json").read_text())
            assert code == 0 and doc["status"] == "ok", doc["reason"]
            done[stem] = doc, out
        return done[stem]

    return solve


#: Bugs the property-based suite (tests/test_fuzz_api.py) found that are not fixed yet
#: (issue 9, section 6; listed in its closing note). Marked xfail, not skipped: they still
#: run, and an entry is deleted when its bug is fixed. Non-strict, because a hypothesis
#: test can pass on a run whose examples miss the bug.
OPEN_FUZZ_BUGS: tuple[str, ...] = ()


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.nodeid.startswith("tests/test_fuzz_") and item.name.split("[")[0] in OPEN_FUZZ_BUGS:
            item.add_marker(
                pytest.mark.xfail(
                    reason="open bug found by the fuzz suite (issue 9 s.6)", strict=False
                )
            )
