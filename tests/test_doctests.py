"""The public API's docstring examples run and print what they say."""

import doctest
import importlib

import pytest

MODULES = ["slipoc.slip", "slipoc.bslip", "slipoc.actuated_slip", "slipoc.codegen.fastcall",
           "slipoc.problem", "slipoc.validation"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0
