"""Numpy structured records that numba kernels read and write by field name.

The kernels' named state (the compensators', the GNNC's, the actuators', the slope
identifier's) is one record each; these are how a record is made, how it is handed to a
kernel (:func:`record`, :func:`kernel_argument`) and how one of its fields is an attribute
of the step object that owns it (:class:`field`, range-checked by :func:`check_range`).
"""

from __future__ import annotations

import math
import numbers

import numpy as np
from numba import config as numba_config

__all__ = ["record", "kernel_argument", "field_views", "field", "check_range"]


def record(dtype: np.dtype) -> np.ndarray:
    """A one-element array of ``dtype``, zeroed, for the kernels to read and write by field name.

    Under numba a plain structured array; in the plain-Python reference run
    (``NUMBA_DISABLE_JIT``) a ``recarray``, whose elements have the attribute access the
    kernels use. Every field is 8 bytes, so the record is also a row of float64 words
    (:func:`kernel_argument`).
    """
    array = np.zeros(1, dtype=dtype)
    return array.view(np.recarray) if numba_config.DISABLE_JIT else array


def kernel_argument(records: np.ndarray) -> np.ndarray:
    """What a kernel takes a :func:`record` as; the kernel views it back with
    ``words.view(DTYPE)[0]``.

    Under numba the record's float64 words: numba types a float64 array from its dispatch
    cache but a structured array anew on every call (~0.15–0.35 µs an argument). In the
    plain-Python run the recarray itself, whose ``view(DTYPE)`` stays a recarray.
    """
    return records if numba_config.DISABLE_JIT else records.view(np.float64)


def field_views(records: np.ndarray) -> dict[str, np.ndarray]:
    """One view per field of a :func:`record`, by field name: what a :class:`field` reads.

    A field read from its view is one ``item()``, as cheap as from a flat array (a field
    looked up in the record on each read costs ~0.07 µs more; the simulator reads the
    actuator's saturation every step).
    """
    return {name: records[name] for name in records.dtype.names}


def _bound(x: float) -> str:
    text = f"{x:g}"
    return text if float(text) == x else repr(x)


def check_range(name: str, value, low: float, high: float = math.inf, *,
                low_open: bool = False, high_open: bool = False, integer: bool = False,
                note: str = "") -> None:
    """Raise ValueError naming ``name``, the value and the range unless ``value`` is a real
    number (not a bool, not NaN) in the interval from ``low`` to ``high`` (each end included
    unless ``low_open``/``high_open``), and with ``integer`` a whole one.

    ``note`` is appended to the message (why the range is what it is)."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and not math.isnan(value)
    ok = (ok and (low < value if low_open else low <= value)
          and (value < high if high_open else value <= high))
    if not ok or (integer and not float(value).is_integer()):
        interval = (f"{'(' if low_open else '['}{_bound(low)}, "
                    f"{_bound(high)}{')' if high_open else ']'}")
        what = "is outside" if not ok else "is not an integer in"
        raise ValueError(f"{name} = {value!r} {what} {interval}{note}")


class field:
    """A field of the owner's kernel record, as an attribute (by default of the same name).

    The owner keeps the record's :func:`field_views` in its attribute ``_fields``, set in
    ``__init__`` (an instance attribute that nothing in the class shadows is the fastest to
    read); the record is then filled in place, never replaced. A read is the field's Python
    value: its view's ``item()`` (a float64 field's is a float), of type ``kind`` when that
    is not float. A write stores the value in the record, where the kernels see it on their
    next call; it is range-checked by :func:`check_range` when ``low`` is given (``kind``
    int: a whole number; a bool is not checked), and refused with an AttributeError when the
    field is ``fixed`` (the owner builds on it at construction and writes it to the record
    itself).

    Parameters
    ----------
    doc : str
        The attribute's docstring.
    low, high, low_open, high_open, note
        The range of :func:`check_range`; ``low`` None: unchecked.
    kind : type
        float, int or bool.
    fixed : bool
        Read-only.
    name : str, optional
        The field's name in the record, when it differs from the attribute's.
    """

    def __new__(cls, *args, kind: type = float, **kwargs):
        # the converting read in a subclass, so that a float's read is one item() (hot path)
        return super().__new__(_ConvertedField if kind is not float and cls is field else cls)

    def __init__(self, doc: str = "", *, low: float | None = None, high: float = math.inf,
                 low_open: bool = False, high_open: bool = False, kind: type = float,
                 fixed: bool = False, name: str | None = None, note: str = "") -> None:
        self.__doc__, self.name, self.attr = doc, name, name
        self.low, self.high, self.low_open, self.high_open = low, high, low_open, high_open
        self.kind, self.fixed, self.note = kind, fixed, note

    def __set_name__(self, owner: type, name: str) -> None:
        self.attr = name
        if self.name is None:
            self.name = name

    def __get__(self, obj, objtype=None):
        return self if obj is None else obj._fields[self.name].item()

    def __set__(self, obj, value) -> None:
        if self.fixed:
            raise AttributeError(f"{self.attr} is fixed at construction")
        if self.low is not None and self.kind is not bool:
            check_range(self.attr, value, self.low, self.high, low_open=self.low_open,
                        high_open=self.high_open, integer=self.kind is int, note=self.note)
        obj._fields[self.name][0] = value


class _ConvertedField(field):
    """A :class:`field` whose value is read as ``kind`` (an int or bool kept in the record)."""

    def __get__(self, obj, objtype=None):
        return self if obj is None else self.kind(obj._fields[self.name].item())
