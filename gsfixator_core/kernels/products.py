"""Products of stacks of 3 x 3 matrices and 3-vectors, compiled.

numpy's ``matmul`` hands each 3 x 3 product of a stack to BLAS, about 0.3 us a product: a
thousand poses' rotations composed cost 0.3 ms, and the Monte Carlo's measurements of a plan
need several of those. Here a product is nine sums of three terms, in order.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["matrix_products", "matrix_vector_products"]


@njit(cache=True, nogil=True)
def matrix_products(a: np.ndarray, b: np.ndarray, count: int) -> np.ndarray:
    """``a[q] @ b[q]`` for ``q < count``: ``a`` and ``b`` (count or 1, 3, 3), a stack of one
    used for every ``q``; shape (count, 3, 3)."""
    step_a = 1 if a.shape[0] > 1 else 0
    step_b = 1 if b.shape[0] > 1 else 0
    out = np.empty((count, 3, 3))
    for q in range(count):
        qa, qb = q * step_a, q * step_b
        for i in range(3):
            x0, x1, x2 = a[qa, i, 0], a[qa, i, 1], a[qa, i, 2]
            for j in range(3):
                out[q, i, j] = x0 * b[qb, 0, j] + x1 * b[qb, 1, j] + x2 * b[qb, 2, j]
    return out


@njit(cache=True, nogil=True)
def matrix_vector_products(a: np.ndarray, v: np.ndarray, count: int) -> np.ndarray:
    """``a[q] @ v[q]`` for ``q < count``: ``a`` (count or 1, 3, 3), ``v`` (count or 1, 3), a
    stack of one used for every ``q``; shape (count, 3)."""
    step_a = 1 if a.shape[0] > 1 else 0
    step_v = 1 if v.shape[0] > 1 else 0
    out = np.empty((count, 3))
    for q in range(count):
        qa, qv = q * step_a, q * step_v
        y0, y1, y2 = v[qv, 0], v[qv, 1], v[qv, 2]
        for i in range(3):
            out[q, i] = a[qa, i, 0] * y0 + a[qa, i, 1] * y1 + a[qa, i, 2] * y2
    return out
