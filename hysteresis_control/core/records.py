"""Numpy structured records that numba kernels read and write by field name.

The kernels' named state (the compensators', the GNNC's, the slope identifier's) is one
record each; these are how a record is made and how it is handed to a kernel.
"""

from __future__ import annotations

import numpy as np
from numba import config as numba_config

__all__ = ["record", "kernel_argument"]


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
