"""The continuation kernel: whether each step of a path of poses is the one its strut
lengths' tangent predicts (see :func:`gsfixator_core.kinematics.motion.follow_lengths_many`),
and the size of a small motion it is judged by."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from gsfixator_core.kernels.linear import back_substitute, eliminate

__all__ = ["scaled_motions", "step_strays"]


@njit(cache=True, nogil=True)
def _scaled(
    dp0: float, dp1: float, dp2: float, dw0: float, dw1: float, dw2: float, radius: float
) -> float:
    """``sqrt(|dp|^2 + rho^2 |dw|^2)``: a small motion's size, mm, its rotation ``dw`` (rad)
    counted at the distal joint radius ``rho``."""
    return math.sqrt(
        (dp0 * dp0 + dp1 * dp1 + dp2 * dp2)
        + (radius * radius) * (dw0 * dw0 + dw1 * dw1 + dw2 * dw2)
    )


@njit(cache=True, nogil=True)
def scaled_motions(dp: np.ndarray, dw: np.ndarray, radius: float) -> np.ndarray:
    """:func:`_scaled` of N motions ``dp`` (N, 3), mm, and ``dw`` (N, 3), rad, shape (N,)."""
    out = np.empty(dp.shape[0])
    for q in range(dp.shape[0]):
        out[q] = _scaled(dp[q, 0], dp[q, 1], dp[q, 2], dw[q, 0], dw[q, 1], dw[q, 2], radius)
    return out


@njit(cache=True, nogil=True)
def step_strays(
    jacobian: np.ndarray,
    lengths: np.ndarray,
    dp: np.ndarray,
    dw: np.ndarray,
    step_from: np.ndarray,
    step_to: np.ndarray,
    radius: float,
    ratio: float,
) -> tuple[np.ndarray, bool]:
    """Which steps stray from their tangent, and whether a Jacobian was singular.

    Step ``s`` goes from pose ``step_from[s]`` to ``step_to[s]`` (rows of the dimensionless
    Jacobians ``jacobian`` (M, 6, 6), rotation columns divided by ``radius``, and of the
    strut ``lengths`` (M, 6), mm); it moved by ``dp[s]`` (mm) and ``dw[s]`` (rad). The tangent
    predicts ``(dp, rho dw) = J^-1 dL`` at its start; the step strays where the miss (its
    motion less the prediction) is more than ``ratio`` times the prediction's size (plus
    1e-9 mm), both sized by :func:`_scaled`. Returns ``(strays (S,), singular)``; where a
    Jacobian is exactly singular no prediction exists and ``singular`` is true (the strays
    are then meaningless).
    """
    steps = step_from.shape[0]
    strays = np.zeros(steps, dtype=np.bool_)
    a = np.empty((6, 6))
    x = np.empty(6)
    for s in range(steps):
        i, k = step_from[s], step_to[s]
        a[:, :] = jacobian[i]
        for c in range(6):
            x[c] = lengths[k, c] - lengths[i, c]
        if eliminate(a, x) == 0:
            return strays, True
        back_substitute(a, x)
        w0, w1, w2 = x[3] / radius, x[4] / radius, x[5] / radius
        miss = _scaled(
            dp[s, 0] - x[0], dp[s, 1] - x[1], dp[s, 2] - x[2],
            dw[s, 0] - w0, dw[s, 1] - w1, dw[s, 2] - w2, radius,
        )  # fmt: skip
        size = _scaled(x[0], x[1], x[2], w0, w1, w2, radius)
        strays[s] = miss > ratio * size + 1e-9
    return strays, False
