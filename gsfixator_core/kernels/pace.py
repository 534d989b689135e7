"""The pace kernel: how far points travel day by day and run by run on a schedule's calendar
(see :func:`gsfixator_core.planning.pace.pace_of`)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["day_end_steps", "pace_figures"]


@njit(cache=True, nogil=True)
def _distance(a: np.ndarray, b: np.ndarray) -> float:
    """``|a - b|`` of two 3-vectors, its squares summed in order (as numpy's ``norm``)."""
    d0 = a[0] - b[0]
    d1 = a[1] - b[1]
    d2 = a[2] - b[2]
    return math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)


@njit(cache=True, nogil=True)
def _first_argmax(values: np.ndarray) -> np.ndarray:
    """Index of each column's largest value (the first of equals; a NaN counts as largest,
    as ``np.argmax`` has it), shape (P,)."""
    out = np.zeros(values.shape[1], dtype=np.int64)
    for c in range(values.shape[1]):
        best = values[0, c]
        if best != best:
            continue
        for i in range(1, values.shape[0]):
            v = values[i, c]
            if v != v:
                out[c] = i
                break
            if v > best:
                best = v
                out[c] = i
    return out


@njit(cache=True, nogil=True)
def day_end_steps(day: np.ndarray, first_day: int, count: int) -> np.ndarray:
    """The step each calendar day ends on, shape (count + 1,): index 0 is step 0 (before the
    first day), index ``d`` the last step on or before day ``first_day + d - 1`` (a day
    without one keeps the day before's); ``day`` (n + 1,) non-decreasing, step 0's
    ignored."""
    ends = np.zeros(count + 1, dtype=np.int64)
    step = 0
    for d in range(count):
        while step + 1 < day.shape[0] and day[step + 1] <= first_day + d:
            step += 1
        ends[d + 1] = step
    return ends


@njit(cache=True, nogil=True)
def pace_figures(
    paths: np.ndarray, day: np.ndarray, first_day: int, count: int, width: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The pace of points along ``paths`` (steps 0..n, (n + 1, P, 3), mm) on the calendar
    ``day`` (n + 1,; step 0's ignored, non-decreasing) of ``count`` days from ``first_day``,
    runs of ``width`` days: each point's travel on each day (count, P), its mean over each
    run of ``width`` consecutive days (count - width + 1, P), its whole travel run by run
    divided by ``count`` (P,), mm/day, and the index of each point's worst day and worst run
    (P,) (see :func:`gsfixator_core.planning.pace.pace_of`)."""
    points = paths.shape[1]
    ends = day_end_steps(day, first_day, count)
    speed = np.empty((count, points))
    for d in range(count):
        for q in range(points):
            speed[d, q] = _distance(paths[ends[d + 1], q], paths[ends[d], q])
    window = np.empty((count - width + 1, points))
    for d in range(count - width + 1):
        for q in range(points):
            window[d, q] = _distance(paths[ends[d + width], q], paths[ends[d], q]) / width
    mean = np.zeros(points)
    block = 0
    while block < count:
        last = min(block + width, count)
        for q in range(points):
            travel = _distance(paths[ends[last], q], paths[ends[block], q])
            mean[q] = travel if block == 0 else mean[q] + travel
        block = last
    for q in range(points):
        mean[q] = mean[q] / count
    return speed, window, mean, _first_argmax(speed), _first_argmax(window)
