"""Arrays that start on a cache line, for the SIMD lanes' buffers.

A row of L lanes is 64 bytes (8 doubles, 16 floats). NumPy aligns an array to 16 bytes only,
so a lanes row usually straddles two cache lines and every 32-byte vector load or store of
the lanes function may split: on AVX2 that costs the lanes about a quarter of their speed
(``modelgen bench speed``). Starting the block on a 64-byte boundary keeps every row whole.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["CACHE_LINE", "aligned_empty"]

#: Bytes per cache line on the machines the lanes target (x86-64, AArch64).
CACHE_LINE = 64


def aligned_empty(shape: tuple[int, ...], dtype: type = np.float64) -> NDArray[np.float64]:
    """An uninitialised C-contiguous array whose first element starts a cache line.

    Parameters
    ----------
    shape : tuple of int
    dtype : numpy dtype
        Its item size must divide :data:`CACHE_LINE`.

    Returns
    -------
    numpy.ndarray
        ``shape``, a view into a slightly larger block (its ``base``).
    """
    item = np.dtype(dtype).itemsize
    count = math.prod(shape)
    block = np.empty(count + CACHE_LINE // item, dtype=dtype)
    start = (-block.ctypes.data % CACHE_LINE) // item
    return block[start:start + count].reshape(shape)
