"""The comparisons the tests of the C batch kernels share (tests/test_cstride.py, the running
stride; tests/test_cstride_walking.py, the walking step): a batch of C results against the
Python chain's, value by value, and a Python result against another, field by field.

The C follows the Python statement by statement: the codes must be equal and the values
within :data:`MAXULP` ulps (in practice they are bitwise equal), NaN where the other has NaN.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from slipoc.codegen.compile import compilation_enabled
from slipoc.errors import InvalidParameterError
from slipoc.sim.sweep import sweep

MAXULP = 4
#: The mark of the tests of a C kernel.
NEEDS_COMPILER = pytest.mark.skipif(not compilation_enabled(), reason="needs a C compiler")


def assert_same(a, b, codes: Sequence[str], values: Sequence[str]) -> None:
    """Every code field of ``codes`` equal; every value of ``values`` within MAXULP ulps,
    NaN where the other has NaN."""
    for f in codes:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    for f in values:
        x, y = getattr(a, f), getattr(b, f)
        np.testing.assert_array_equal(np.isnan(x), np.isnan(y), err_msg=f)
        ok = ~np.isnan(x)
        np.testing.assert_array_max_ulp(x[ok], y[ok], maxulp=MAXULP)


def same_value(a, b) -> bool:
    """Equal values, dict by dict (in the same key order), NaN equal to NaN."""
    if isinstance(a, dict):
        return isinstance(b, dict) and list(a) == list(b) and all(same_value(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(map(same_value, a, b))
    if isinstance(a, (float, np.floating)) and isinstance(b, (float, np.floating)):
        return a == b or (math.isnan(a) and math.isnan(b))
    return type(a) is type(b) and a == b


def assert_rows_equal(a: dict, b: dict) -> None:
    """Two sweeps' columns: the same names and dtypes, floats within MAXULP ulps (NaN where
    the other has NaN), the others equal."""
    assert list(a) == list(b)
    for key in a:
        assert a[key].dtype == b[key].dtype, key
        if a[key].dtype.kind == "f":
            np.testing.assert_array_max_ulp(
                np.nan_to_num(a[key]), np.nan_to_num(b[key]), maxulp=MAXULP
            )
            np.testing.assert_array_equal(np.isnan(a[key]), np.isnan(b[key]), err_msg=key)
        else:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def assert_threads_agree(batch: Callable, cases: np.ndarray, calls: int, same: Callable) -> None:
    """``calls`` batches of ``cases`` on 4 threads at once give the batch of one thread:
    ctypes releases the GIL and the C keeps no static state."""
    ref = batch(cases)
    with ThreadPoolExecutor(4) as pool:
        outs = list(pool.map(lambda _: batch(cases), range(calls)))
    for out in outs:
        same(out, ref)


def assert_bad_input(lib, batch: Callable, case: np.ndarray, column: str, value: float) -> None:
    """A case outside the domain is status ``bad_input`` with no events in the unchecked
    C (``lib.run``) and the named error of its row in the checked batch."""
    out = lib.run(case)
    assert out.status_names()[0] == "bad_input", (column, value)
    assert np.isnan(out.events).all()
    with pytest.raises(InvalidParameterError, match=r"cases\[0\]"):
        batch(case)


def assert_sweep_error_is_the_rows(columns: Callable, row: Callable, cols: dict, name: str) -> None:
    """A bad case (in column ``name``) of a sweep through the chunk form (``columns``, the
    C kernel) raises the named error the per-case rows (``row``, Python) raise."""
    with pytest.raises(InvalidParameterError, match=name) as c:
        columns(cols)
    with pytest.raises(InvalidParameterError, match=name) as py:
        sweep(row, cols, workers=1, progress=False, backend="python")
    assert str(c.value) == str(py.value)
