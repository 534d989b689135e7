"""Gaussian elimination with partial pivoting on one small square matrix, compiled.

The one implementation of the elimination the kernels use: the Newton step of the direct
kinematics solves ``J x = -r`` with it (what LAPACK's ``gesv`` does) and the eliminant of the
assembly modes takes its Sylvester determinants from it (what LAPACK's ``getrf`` gives
``numpy.linalg.det``). Real or complex, numba compiling each.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["back_substitute", "determinant", "determinants", "eliminate"]


@njit(cache=True, nogil=True)
def eliminate(a: np.ndarray, x: np.ndarray) -> int:
    """Reduce ``a`` (n, n) to upper triangular in place, rows swapped for the largest pivot of
    each column, the same row operations applied to ``x`` (n,). Returns the sign of the row
    permutation (+1 or -1), or 0 when a pivot is exactly zero (``a`` singular; ``a`` and ``x``
    are then left part reduced)."""
    size = a.shape[0]
    sign = 1
    for c in range(size):
        pivot = c
        for i in range(c + 1, size):
            if abs(a[i, c]) > abs(a[pivot, c]):
                pivot = i
        if a[pivot, c] == 0.0:
            return 0
        if pivot != c:
            sign = -sign
            for k in range(size):
                a[c, k], a[pivot, k] = a[pivot, k], a[c, k]
            x[c], x[pivot] = x[pivot], x[c]
        for i in range(c + 1, size):
            f = a[i, c] / a[c, c]
            for k in range(c + 1, size):
                a[i, k] -= f * a[c, k]
            x[i] -= f * x[c]
    return sign


@njit(cache=True, nogil=True)
def back_substitute(a: np.ndarray, x: np.ndarray) -> None:
    """Solve ``U y = x`` in place (``x`` becomes ``y``), ``U`` the upper triangle of ``a``
    as :func:`eliminate` leaves it."""
    size = a.shape[0]
    for i in range(size - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, size):
            s -= a[i, k] * x[k]
        x[i] = s / a[i, i]


@njit(cache=True, nogil=True)
def determinant(a: np.ndarray, scratch: np.ndarray) -> complex:
    """``det a`` of a square matrix, ``a`` overwritten (:func:`eliminate`; ``scratch`` (n,)
    of ``a``'s type is its unused right-hand side): the pivots' product, first to last, times
    the permutation's sign."""
    sign = eliminate(a, scratch)
    out: complex = a[0, 0] * 0.0
    if sign == 0:
        return out
    out += sign
    for i in range(a.shape[0]):
        out *= a[i, i]
    return out


@njit(cache=True, nogil=True)
def determinants(a: np.ndarray) -> np.ndarray:
    """``det a[q]`` of a stack (N, n, n) of real matrices (:func:`determinant`; ``a`` is not
    changed), shape (N,)."""
    n, size = a.shape[0], a.shape[1]
    out = np.empty(n)
    work = np.empty((size, size))
    scratch = np.empty(size)
    for q in range(n):
        work[:, :] = a[q]
        out[q] = determinant(work, scratch).real
    return out
