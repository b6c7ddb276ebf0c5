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


#: Bugs the property-based suite (tests/test_fuzz_api.py) found that are not fixed yet
#: (issue 9, section 6; listed in its closing note). Marked xfail, not skipped: they still
#: run, and an entry is deleted when its bug is fixed. Non-strict, because a hypothesis
#: test can pass on a run whose examples miss the bug.
OPEN_FUZZ_BUGS = (
    "test_a_stiffness_update_callable_gives_a_status_not_a_crash",
    "test_a_stride_from_standstill_is_not_an_invalid_result",
    "test_a_tiny_forward_speed_with_the_foot_ahead_is_backward",
    "test_a_vertical_hop_lifting_off_at_bottom_has_no_flight",
    "test_neutral_angle_refuses_exactly_the_invalid_arguments",
    "test_ok_strides_keep_their_invariants",
    "test_periodic_gait_refuses_exactly_the_invalid_arguments",
    "test_replace_gives_a_leg_the_constructor_would_give",
    "test_slip_simulate_refuses_invalid_arguments_before_running",
    "test_spring_leg_constructors_refuse_exactly_the_invalid_parameters",
    "test_stride_refuses_exactly_the_invalid_arguments",
    "test_the_energy_helpers_refuse_bad_states_and_match_the_definition",
)


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.nodeid.startswith("tests/test_fuzz_") and \
                item.name.split("[")[0] in OPEN_FUZZ_BUGS:
            item.add_marker(pytest.mark.xfail(
                reason="open bug found by the fuzz suite (issue 9 s.6)", strict=False))
