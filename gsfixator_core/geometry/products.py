"""Products of stacks of 3 x 3 matrices (rotations, frames) and 3-vectors, broadcast.

``a @ b`` and ``a @ v`` for arrays of shape (..., 3, 3) and (..., 3), batch dimensions
broadcast as numpy's are. A stack of at least ``_COMPILED_FROM`` products is computed by
:mod:`gsfixator_core.kernels.products` (numpy's ``matmul`` costs a BLAS call per matrix of a
stack, 0.3 us; a thousand in the kernel cost about 50 us); smaller ones, where the kernel's
call would cost more than it saves, by numpy. The two agree to the rounding of three terms.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gsfixator_core import kernels

FloatArray = NDArray[np.float64]

__all__ = ["matrix_products", "matrix_vector_products"]


def _batch(a: tuple[int, ...], b: tuple[int, ...]) -> tuple[int, ...]:
    """The broadcast of two batch shapes (the common cases first: numpy's is slower)."""
    if a == b or not b:
        return a
    if not a:
        return b
    return tuple(np.broadcast_shapes(a, b))


#: Products in a stack from which the kernel computes them (below, numpy's matmul is as fast).
_COMPILED_FROM = 64


def _stacked(x: FloatArray, batch: tuple[int, ...], count: int, tail: int) -> FloatArray:
    """``x`` (..., 3[, 3]) as the kernels' C-ordered stack of ``count``, or of 1 when the
    whole batch shares it; ``tail`` is 2 for matrices, 1 for vectors."""
    own = x.shape[: x.ndim - tail]
    shape = x.shape[x.ndim - tail :]
    if own == batch:
        return kernels.plain(x, x.shape).reshape((count, *shape))
    if math.prod(own) == 1:
        return kernels.plain(x, x.shape).reshape((1, *shape))
    return kernels.plain(x, batch + shape).reshape((count, *shape))


def matrix_products(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """``a @ b`` of matrices (..., 3, 3) and (..., 3, 3), batch dimensions broadcast, shape
    (..., 3, 3)."""
    x = np.asarray(a, dtype=np.float64)
    y = np.asarray(b, dtype=np.float64)
    batch = _batch(x.shape[:-2], y.shape[:-2])
    count = math.prod(batch)
    if count < _COMPILED_FROM:
        small: FloatArray = x @ y
        return small
    out = kernels.matrix_products(_stacked(x, batch, count, 2), _stacked(y, batch, count, 2), count)
    result: FloatArray = out.reshape(batch + (3, 3))
    return result


def matrix_vector_products(a: ArrayLike, v: ArrayLike) -> FloatArray:
    """``a @ v`` of matrices (..., 3, 3) and vectors (..., 3), batch dimensions broadcast,
    shape (..., 3)."""
    x = np.asarray(a, dtype=np.float64)
    y = np.asarray(v, dtype=np.float64)
    batch = _batch(x.shape[:-2], y.shape[:-1])
    count = math.prod(batch)
    if count < _COMPILED_FROM:
        small: FloatArray = (x @ y[..., None])[..., 0]
        return small
    out = kernels.matrix_vector_products(
        _stacked(x, batch, count, 2), _stacked(y, batch, count, 1), count
    )
    result: FloatArray = out.reshape(batch + (3,))
    return result
