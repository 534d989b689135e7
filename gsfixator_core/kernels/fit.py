"""The rigid-fit kernel: Kabsch's best rigid motion carrying a ring's joints onto measured
positions, for many sets at once (see :func:`gsfixator_core.geometry.frame.rigid_fit`)."""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["rigid_fits"]


@njit(cache=True, nogil=True)
def rigid_fits(local: np.ndarray, world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(p, R)`` minimising ``sum_j |p + R b_j - B_j|^2`` for each of N sets: ``local``
    (m, 3) the joints ``b_j`` in the ring's frame, ``world`` (N, m, 3) the positions ``B_j``,
    mm. The SVD ``U S V^T`` of the cross-covariance ``H`` of the centred sets gives
    ``R = V diag(1, 1, sign det(V U^T)) U^T`` (a sign of 0 taken as 1), ``p = mean(B) -
    R mean(b)``. Returns positions (N, 3), mm, and proper rotations (N, 3, 3)."""
    n, m = world.shape[0], world.shape[1]
    bc = np.zeros(3)
    for j in range(m):
        for a in range(3):
            bc[a] += local[j, a]
    bc /= m
    p = np.empty((n, 3))
    r = np.empty((n, 3, 3))
    h = np.empty((3, 3))
    wc = np.empty(3)
    for q in range(n):
        wc[:] = 0.0
        for j in range(m):
            for a in range(3):
                wc[a] += world[q, j, a]
        wc /= m
        for a in range(3):
            for b in range(3):
                acc = 0.0
                for j in range(m):
                    acc += (local[j, a] - bc[a]) * (world[q, j, b] - wc[b])
                h[a, b] = acc
        u, _, vt = np.linalg.svd(h)
        v = np.ascontiguousarray(vt.T)
        d = np.sign(np.linalg.det(v @ np.ascontiguousarray(u.T)))
        if d == 0.0:
            d = 1.0
        for a in range(3):
            for c in range(3):
                r[q, a, c] = v[a, 0] * u[c, 0] + v[a, 1] * u[c, 1] + d * v[a, 2] * u[c, 2]
            p[q, a] = wc[a] - (r[q, a, 0] * bc[0] + r[q, a, 1] * bc[1] + r[q, a, 2] * bc[2])
    return p, r
