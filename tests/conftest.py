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
