"""The bone-end kernel: how far apart the two fragment end discs are at each step (see
:func:`gsfixator_core.checks.path_checks.bone_end_separation_mm`, whose docstring has the
model)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["end_separations"]


@njit(cache=True, nogil=True)
def _disc_into(
    centre: np.ndarray, normal: np.ndarray, radius: float, unit: np.ndarray, out: np.ndarray
) -> None:
    """The samples of a disc (centre, unit normal, radius) from those of the unit disc in its
    plane ``unit`` (S, 2): ``centre + radius (x e1 + y e2)``, ``e1 = n x h / |n x h|`` with
    ``h`` the x axis (the y axis where ``|n_x| >= 0.9``), ``e2 = n x e1``; ``out`` (S, 3)."""
    h0, h1, h2 = (1.0, 0.0, 0.0) if abs(normal[0]) < 0.9 else (0.0, 1.0, 0.0)
    n0, n1, n2 = normal[0], normal[1], normal[2]
    a0, a1, a2 = n1 * h2 - n2 * h1, n2 * h0 - n0 * h2, n0 * h1 - n1 * h0
    size = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    a0, a1, a2 = a0 / size, a1 / size, a2 / size
    b0, b1, b2 = n1 * a2 - n2 * a1, n2 * a0 - n0 * a2, n0 * a1 - n1 * a0
    for s in range(unit.shape[0]):
        x, y = unit[s, 0] * radius, unit[s, 1] * radius
        out[s, 0] = centre[0] + x * a0 + y * b0
        out[s, 1] = centre[1] + x * a1 + y * b1
        out[s, 2] = centre[2] + x * a2 + y * b2


@njit(cache=True, nogil=True)
def _lowest_over(
    points: np.ndarray, centre: np.ndarray, n0: float, n1: float, n2: float, radius: float
) -> float:
    """The least signed height of ``points`` (S, 3) above the face (``centre``, unit normal
    ``n`` out of the bone) of a cylinder of ``radius``, among the points over the face
    (+inf where none is)."""
    lowest = math.inf
    for s in range(points.shape[0]):
        r0 = points[s, 0] - centre[0]
        r1 = points[s, 1] - centre[1]
        r2 = points[s, 2] - centre[2]
        height = r0 * n0 + r1 * n1 + r2 * n2
        t0, t1, t2 = r0 - height * n0, r1 - height * n1, r2 - height * n2
        if math.sqrt(t0 * t0 + t1 * t1 + t2 * t2) <= radius and height < lowest:
            lowest = height
    return lowest


@njit(cache=True, nogil=True)
def end_separations(
    proximal_end: np.ndarray,
    proximal_axis: np.ndarray,
    distal_end: np.ndarray,
    distal_axis: np.ndarray,
    radius: float,
    unit: np.ndarray,
) -> np.ndarray:
    """The separation of the fragment end discs at N steps, mm: ends and unit axes (N, 3),
    the bone's radius, mm, and the unit disc's samples ``unit`` (S, 2). The least height of
    the distal samples over the proximal face (out of the proximal bone, along its axis) and of
    the proximal samples over the distal face (out of the distal bone, against its axis);
    where no sample lies over the other face, the least distance between the two discs'
    samples; NaN at a step with an input that is not finite."""
    n, samples = proximal_end.shape[0], unit.shape[0]
    out = np.empty(n)
    prox = np.empty((samples, 3))
    dist = np.empty((samples, 3))
    for q in range(n):
        k, d = proximal_axis[q], distal_axis[q]
        finite = True
        for i in range(3):
            finite = finite and math.isfinite(proximal_end[q, i] + distal_end[q, i] + k[i] + d[i])
        if not finite:  # no figure, as numpy's would be: never a separation that looks safe
            out[q] = math.nan
            continue
        _disc_into(proximal_end[q], k, radius, unit, prox)
        _disc_into(distal_end[q], d, radius, unit, dist)
        a = _lowest_over(dist, proximal_end[q], k[0], k[1], k[2], radius)
        b = _lowest_over(prox, distal_end[q], -d[0], -d[1], -d[2], radius)
        best = min(a, b)
        if best == math.inf:
            best2 = math.inf
            for i in range(samples):
                for j in range(samples):
                    g0 = prox[i, 0] - dist[j, 0]
                    g1 = prox[i, 1] - dist[j, 1]
                    g2 = prox[i, 2] - dist[j, 2]
                    best2 = min(best2, g0 * g0 + g1 * g1 + g2 * g2)
            best = math.sqrt(best2)
        out[q] = best
    return out
