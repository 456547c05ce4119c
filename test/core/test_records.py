"""records: a kernel record's field as a checked attribute (field, check_range, field_views)."""

import math

import numpy as np
import pytest

from hysteresis_control.core.records import check_range, field, field_views, record

DTYPE = np.dtype([("gain", "f8"), ("rate", "f8"), ("steps", "i8"), ("on", "i8"),
                  ("order", "i8"), ("u_low", "f8")])


class Owner:
    gain = field("a gain, > 0", low=0.0, low_open=True)
    rate = field("a share, in (0, 1)", low=0.0, high=1.0, low_open=True, high_open=True,
                 note=" (why)")
    steps = field("a count, >= 1", low=1, kind=int)
    on = field("a switch", kind=bool)
    order = field("fixed", kind=int, fixed=True)
    low = field("unchecked, a field of another name", name="u_low")

    def __init__(self):
        self._par = record(DTYPE)
        self._fields = field_views(self._par)


def test_a_field_reads_and_writes_the_record_by_name():
    o = Owner()
    o.gain, o.steps, o.on, o.low = 2.5, 3, True, -math.inf
    assert o._par[0]["gain"] == 2.5 and o._par[0]["steps"] == 3 and o._par[0]["on"] == 1
    assert o._par[0]["u_low"] == -math.inf
    assert (o.gain, o.steps, o.on, o.low) == (2.5, 3, True, -math.inf)
    assert type(o.gain) is float and type(o.steps) is int and type(o.on) is bool
    o._par[0]["order"] = 2          # as a kernel or the constructor writes it
    assert o.order == 2
    assert Owner.gain.__doc__ == "a gain, > 0"


@pytest.mark.parametrize("name, value, text", [
    ("gain", 0.0, "gain = 0.0 is outside (0, inf]"),
    ("gain", math.nan, "gain = nan is outside (0, inf]"),
    ("gain", True, "gain = True is outside (0, inf]"),
    ("gain", "1", "gain = '1' is outside (0, inf]"),
    ("rate", 1.0, "rate = 1.0 is outside (0, 1) (why)"),
    ("steps", 0, "steps = 0 is outside [1, inf]"),
    ("steps", 2.5, "steps = 2.5 is not an integer in [1, inf]"),
])
def test_a_value_outside_the_range_is_refused_naming_attribute_value_and_range(name, value, text):
    o = Owner()
    before = o._par.copy()
    with pytest.raises(ValueError) as info:
        setattr(o, name, value)
    assert str(info.value) == text
    assert o._par.tobytes() == before.tobytes()


def test_a_fixed_field_cannot_be_set():
    with pytest.raises(AttributeError, match="order is fixed at construction"):
        Owner().order = 3


def test_check_range_bounds_print_exactly():
    check_range("x", math.inf, 0.0)
    with pytest.raises(ValueError, match=r"x = 0.001 is outside \[0.0123456789, 0.5\]"):
        check_range("x", 1e-3, 0.0123456789, 0.5)
