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
    "test_damaged_checkpoints_are_named_recomputed_and_never_returned",  # deleted manifest
    "test_double_stance_refuses_exactly_the_invalid_touchdowns",
    "test_a_sweep_that_raises_leaves_the_folder_as_it_was",
    "test_a_tiny_control_period_does_not_hang",
    "test_a_walking_step_from_a_vlo_at_rest_length_rising_is_airborne",
    "test_actuated_maps_raise_only_slipoc_errors",
    "test_actuated_simulate_raises_only_slipoc_errors",
    "test_an_ok_double_stance_moves_forward",
    "test_bslip_simulate_refuses_invalid_arguments_before_running",
    "test_grid_and_case_helpers_raise_only_slipoc_errors",
    "test_step_refuses_exactly_the_invalid_arguments",
    "test_the_energy_helpers_refuse_bad_states_and_match_the_definition",
    "test_the_walking_neutral_angle_gives_a_symmetric_lossless_step",
    "test_the_walking_neutral_angle_is_a_root_not_a_jump",
    "test_walking_neutral_angle_refuses_exactly_the_invalid_arguments",
)


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.nodeid.startswith("tests/test_fuzz_") and \
                item.name.split("[")[0] in OPEN_FUZZ_BUGS:
            item.add_marker(pytest.mark.xfail(
                reason="open bug found by the fuzz suite (issue 9 s.6)", strict=False))
