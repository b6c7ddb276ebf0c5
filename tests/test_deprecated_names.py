"""Renamed public names (internal paper labels -> first author and year) keep their old names
as deprecated aliases for one release: the same result, and a DeprecationWarning."""

import math

import pytest

from slipoc import conventions, grids
from slipoc.control import flat

RENAMED = [
    (conventions, "theta_to_seed000", "theta_to_ankarali2010", (0.3,)),
    (conventions, "theta_from_seed000", "theta_from_ankarali2010", (0.3,)),
    (conventions, "theta_to_seed003", "theta_to_chen2020", (0.3,)),
    (conventions, "theta_from_seed003", "theta_from_chen2020", (2.0,)),
    (grids, "seed000_size", "ankarali2010_size", (True,)),
    (flat, "seed003_touchdown", "chen2020_touchdown", ()),
]


@pytest.mark.parametrize("module,old,new,args", RENAMED, ids=[r[1] for r in RENAMED])
def test_an_old_name_warns_and_gives_the_new_names_result(module, old, new, args):
    with pytest.warns(DeprecationWarning, match=new):
        got = getattr(module, old)(*args)
    expected = getattr(module, new)(*args)
    assert got == pytest.approx(expected)
    assert old not in getattr(module, "__all__", ()) or new in module.__all__


def test_the_converters_are_what_the_conventions_say():
    assert conventions.theta_to_chen2020(0.0) == pytest.approx(math.pi / 2)
    assert conventions.theta_from_chen2020(conventions.theta_to_chen2020(0.2)) == pytest.approx(0.2)
    assert grids.ANKARALI2010_AXES is grids.SEED000_AXES
    assert grids.ankarali2010_size() == 94_248
