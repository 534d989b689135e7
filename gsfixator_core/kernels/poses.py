"""The pose kernels: the struts (eq 29), Rodrigues' formula, the Jacobian and damped Newton on
the strut lengths, on N poses a call, and the pose of a ring's joint triangle from their
positions (the assembly-mode count's Newton start; see :mod:`gsfixator_core.kernels`)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from gsfixator_core.kernels.linear import back_substitute, eliminate

__all__ = [
    "angle_rotations",
    "jacobians",
    "newton_poses",
    "rotation_logs",
    "rotation_matrices",
    "struts",
    "triangle_poses",
]

#: Newton backtracking halves a step at most this many times before the pose counts as stalled.
_HALVINGS = 12


@njit(cache=True, nogil=True)
def _struts_into(
    p: np.ndarray,
    r: np.ndarray,
    proximal: np.ndarray,
    distal: np.ndarray,
    arm: np.ndarray,
    v: np.ndarray,
    length: np.ndarray,
) -> None:
    """Eq 29 at one pose: arms ``R b_k``, strut vectors ``p + R b_k - a_k`` and lengths."""
    for k in range(proximal.shape[0]):
        s = 0.0
        for i in range(3):
            a_i = r[i, 0] * distal[k, 0] + r[i, 1] * distal[k, 1] + r[i, 2] * distal[k, 2]
            arm[k, i] = a_i
            v_i = p[i] + a_i - proximal[k, i]
            v[k, i] = v_i
            s += v_i * v_i
        length[k] = math.sqrt(s)


@njit(cache=True, nogil=True)
def struts(
    p: np.ndarray, r: np.ndarray, proximal: np.ndarray, distal: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq 29 at N poses ``p`` (N, 3), ``r`` (N, 3, 3) of the joints ``proximal`` ``a_k`` and
    ``distal`` ``b_k`` (m, 3), mm: arms (N, m, 3), vectors (N, m, 3), lengths (N, m)."""
    n, m = p.shape[0], proximal.shape[0]
    arm = np.empty((n, m, 3))
    v = np.empty((n, m, 3))
    length = np.empty((n, m))
    for q in range(n):
        _struts_into(p[q], r[q], proximal, distal, arm[q], v[q], length[q])
    return arm, v, length


@njit(cache=True, nogil=True)
def _rotation_into(x: float, y: float, z: float, out: np.ndarray) -> None:
    """Rodrigues' formula ``R = I + a [w]x + b [w]x^2``, ``a = sin(t) / t``,
    ``b = (1 - cos t) / t^2``, ``t = |w|``; below ``t = 1e-6`` rad the Taylor series
    ``a = 1 - t^2 / 6``, ``b = 1/2 - t^2 / 24`` keeps the precision ``sin(t) / t`` loses."""
    t2 = x * x + y * y + z * z
    if t2 < 1e-12:
        a = 1.0 - t2 / 6.0
        b = 0.5 - t2 / 24.0
    else:
        t = math.sqrt(t2)
        a = math.sin(t) / t
        b = (1.0 - math.cos(t)) / t2
    out[0, 0] = 1.0 + b * (x * x - t2)
    out[0, 1] = b * x * y - a * z
    out[0, 2] = b * x * z + a * y
    out[1, 0] = b * x * y + a * z
    out[1, 1] = 1.0 + b * (y * y - t2)
    out[1, 2] = b * y * z - a * x
    out[2, 0] = b * x * z - a * y
    out[2, 1] = b * y * z + a * x
    out[2, 2] = 1.0 + b * (z * z - t2)


@njit(cache=True, nogil=True)
def rotation_matrices(w: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) of rotation vectors ``w`` (N, 3), rad (Rodrigues)."""
    out = np.empty((w.shape[0], 3, 3))
    for q in range(w.shape[0]):
        _rotation_into(w[q, 0], w[q, 1], w[q, 2], out[q])
    return out


@njit(cache=True, nogil=True)
def angle_rotations(gamma: np.ndarray, eta: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Eq 7, ``Rz(alpha) Ry(eta) Rx(gamma)``, of N angle triples (N,) each, rad: (N, 3, 3)
    (see :func:`gsfixator_core.geometry.rotation.rot_matrix`)."""
    n = gamma.shape[0]
    out = np.empty((n, 3, 3))
    for q in range(n):
        cg, sg = math.cos(gamma[q]), math.sin(gamma[q])
        ce, se = math.cos(eta[q]), math.sin(eta[q])
        ca, sa = math.cos(alpha[q]), math.sin(alpha[q])
        out[q, 0, 0] = ca * ce
        out[q, 0, 1] = ca * se * sg - sa * cg
        out[q, 0, 2] = ca * se * cg + sa * sg
        out[q, 1, 0] = sa * ce
        out[q, 1, 1] = sa * se * sg + ca * cg
        out[q, 1, 2] = sa * se * cg - ca * sg
        out[q, 2, 0] = -se
        out[q, 2, 1] = ce * sg
        out[q, 2, 2] = ce * cg
    return out


@njit(cache=True, nogil=True)
def rotation_logs(rel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The log map of rotation matrices ``rel`` (N, 3, 3): rotation vectors (N, 3), rad, the
    angle ``t = acos((tr R - 1) / 2)`` in [0, pi] times the axis ``vee(R - R^T) / (2 sin t)``
    (below ``t = 1e-6`` rad the series ``1/2 + t^2 / 12`` for ``t / (2 sin t)``), and where
    ``t > pi - 1e-3`` (N,): there the antisymmetric part vanishes and the axis must come from
    the symmetric one (the caller's)."""
    n = rel.shape[0]
    out = np.empty((n, 3))
    near_pi = np.zeros(n, dtype=np.bool_)
    for q in range(n):
        m = rel[q]
        cos_t = min(max((m[0, 0] + m[1, 1] + m[2, 2] - 1.0) / 2.0, -1.0), 1.0)
        theta = math.acos(cos_t)
        scale = 0.5 + theta * theta / 12.0 if theta < 1e-6 else theta / (2.0 * math.sin(theta))
        out[q, 0] = scale * (m[2, 1] - m[1, 2])
        out[q, 1] = scale * (m[0, 2] - m[2, 0])
        out[q, 2] = scale * (m[1, 0] - m[0, 1])
        near_pi[q] = theta > math.pi - 1e-3
    return out, near_pi


@njit(cache=True, nogil=True)
def _jacobian_into(arm: np.ndarray, v: np.ndarray, length: np.ndarray, j: np.ndarray) -> None:
    """Row k ``[n_k, (R b_k) x n_k]`` of the Jacobian, ``n_k = v_k / L_k`` the unit strut."""
    for k in range(arm.shape[0]):
        n0 = v[k, 0] / length[k]
        n1 = v[k, 1] / length[k]
        n2 = v[k, 2] / length[k]
        j[k, 0] = n0
        j[k, 1] = n1
        j[k, 2] = n2
        j[k, 3] = arm[k, 1] * n2 - arm[k, 2] * n1
        j[k, 4] = arm[k, 2] * n0 - arm[k, 0] * n2
        j[k, 5] = arm[k, 0] * n1 - arm[k, 1] * n0


@njit(cache=True, nogil=True)
def jacobians(p: np.ndarray, r: np.ndarray, proximal: np.ndarray, distal: np.ndarray) -> np.ndarray:
    """Jacobians (N, m, 6) of the strut lengths by ``(p, w)`` at N poses (see
    :func:`gsfixator_core.kinematics.forward.jacobian`)."""
    n, m = p.shape[0], proximal.shape[0]
    arm = np.empty((m, 3))
    v = np.empty((m, 3))
    length = np.empty(m)
    out = np.empty((n, m, 6))
    for q in range(n):
        _struts_into(p[q], r[q], proximal, distal, arm, v, length)
        _jacobian_into(arm, v, length, out[q])
    return out


@njit(cache=True, nogil=True)
def _newton_step(j: np.ndarray, residual: np.ndarray, a: np.ndarray, x: np.ndarray) -> bool:
    """``x = -J^-1 r`` by Gaussian elimination with partial pivoting (what LAPACK's gesv
    does), ``a`` a scratch copy of ``J``; false (no step) when ``J`` is singular."""
    a[:, :] = j
    for i in range(j.shape[0]):
        x[i] = -residual[i]
    if eliminate(a, x) == 0:
        return False
    back_substitute(a, x)
    return True


@njit(cache=True, nogil=True)
def _newton_one(
    target: np.ndarray,
    p: np.ndarray,
    r: np.ndarray,
    proximal: np.ndarray,
    distal: np.ndarray,
    polish_mm: float,
    max_iterations: int,
    work: np.ndarray,
) -> tuple[int, float]:
    """Damped Newton on one pose, ``p`` and ``r`` updated in place: steps ``-J^-1 r``, each
    halved until the largest strut residual falls; stops below ``polish_mm``, at
    ``max_iterations``, at a strut of zero length (no direction: no step is defined), at an
    exactly singular Jacobian (a least-squares step there cost half the kernels' compile
    time for a case rounding all but never produces) or when
    no halving lowers the residual (the rounding floor). ``work`` is scratch space of
    ``27 m + 27`` floats. Returns the iterations taken and the largest residual left, mm."""
    m = proximal.shape[0]
    # Scratch arrays as views of one buffer: a pose allocates nothing.
    arm = work[0 : 3 * m].reshape((m, 3))
    v = work[3 * m : 6 * m].reshape((m, 3))
    arm_n = work[6 * m : 9 * m].reshape((m, 3))
    v_n = work[9 * m : 12 * m].reshape((m, 3))
    j = work[12 * m : 18 * m].reshape((m, 6))
    a = work[18 * m : 24 * m].reshape((m, 6))
    length = work[24 * m : 25 * m]
    length_n = work[25 * m : 26 * m]
    residual = work[26 * m : 27 * m]
    step = work[27 * m : 27 * m + 6]
    r_step = work[27 * m + 6 : 27 * m + 15].reshape((3, 3))
    r_n = work[27 * m + 15 : 27 * m + 24].reshape((3, 3))
    p_n = work[27 * m + 24 : 27 * m + 27]
    _struts_into(p, r, proximal, distal, arm, v, length)
    err = 0.0
    for k in range(m):
        residual[k] = length[k] - target[k]
        err = max(err, abs(residual[k]))
    iterations = 0
    while err >= polish_mm and iterations < max_iterations:
        if length.min() <= 0.0:
            break
        _jacobian_into(arm, v, length, j)
        if not _newton_step(j, residual, a, step):
            break  # an exactly singular Jacobian: no step is defined from here either
        scale = 1.0
        accepted = False
        err_n = err
        for _ in range(_HALVINGS):
            for i in range(3):
                p_n[i] = p[i] + scale * step[i]
            _rotation_into(scale * step[3], scale * step[4], scale * step[5], r_step)
            for i in range(3):
                for c in range(3):
                    r_n[i, c] = (
                        r_step[i, 0] * r[0, c] + r_step[i, 1] * r[1, c] + (r_step[i, 2] * r[2, c])
                    )
            _struts_into(p_n, r_n, proximal, distal, arm_n, v_n, length_n)
            err_n = 0.0
            for k in range(m):
                err_n = max(err_n, abs(length_n[k] - target[k]))
            if err_n < err:
                accepted = True
                break
            scale /= 2.0
        if not accepted:
            break
        p[:] = p_n
        r[:, :] = r_n
        arm[:, :] = arm_n
        v[:, :] = v_n
        length[:] = length_n
        for k in range(m):
            residual[k] = length[k] - target[k]
        err = err_n
        iterations += 1
    return iterations, err


@njit(cache=True, nogil=True)
def newton_poses(
    target: np.ndarray,
    p: np.ndarray,
    r: np.ndarray,
    proximal: np.ndarray,
    distal: np.ndarray,
    polish_mm: float,
    max_iterations: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_newton_one` on N poses from the guesses ``p`` (N, 3), ``r`` (N, 3, 3) to the
    lengths ``target`` (N, m), mm: poses, iterations (N,) and largest residuals (N,), mm."""
    n = target.shape[0]
    p_out = p.copy()
    r_out = r.copy()
    iterations = np.zeros(n, dtype=np.int64)
    err = np.empty(n)
    work = np.empty(27 * proximal.shape[0] + 27)
    for q in range(n):
        iterations[q], err[q] = _newton_one(
            target[q], p_out[q], r_out[q], proximal, distal, polish_mm, max_iterations, work
        )
    return p_out, r_out, iterations, err


@njit(cache=True, nogil=True, error_model="numpy")
def _triangle_frame(x: np.ndarray, out: np.ndarray) -> None:
    """The orthonormal frame of three points ``x`` (3, 3), as the columns of ``out``: the unit
    vector from the first point to the second, the unit normal of the triangle (right-handed
    from the first to the second to the third point), and their cross product between."""
    e = np.empty(3)
    w = np.empty(3)
    for i in range(3):
        e[i] = x[1, i] - x[0, i]
        w[i] = x[2, i] - x[0, i]
    ne = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    n0 = e[1] * w[2] - e[2] * w[1]
    n1 = e[2] * w[0] - e[0] * w[2]
    n2 = e[0] * w[1] - e[1] * w[0]
    nn = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    for i in range(3):
        out[i, 0] = e[i] / ne
    out[0, 2], out[1, 2], out[2, 2] = n0 / nn, n1 / nn, n2 / nn
    out[0, 1] = out[1, 2] * out[2, 0] - out[2, 2] * out[1, 0]
    out[1, 1] = out[2, 2] * out[0, 0] - out[0, 2] * out[2, 0]
    out[2, 1] = out[0, 2] * out[1, 0] - out[1, 2] * out[0, 0]


@njit(cache=True, nogil=True, error_model="numpy")
def triangle_poses(local: np.ndarray, world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The poses ``(p (N, 3), R (N, 3, 3))`` that carry three ring joints ``local`` (3, 3)
    onto each of ``world`` (N, 3, 3), mm, where the two triangles are congruent: ``R`` turns
    the frame of the local triangle onto that of the world one, and ``p`` carries the local
    centroid onto the world's. Exact for congruent triangles (what the chains of the
    assembly-mode count give, up to rounding); NaN for a degenerate one."""
    n = world.shape[0]
    p = np.empty((n, 3))
    r = np.empty((n, 3, 3))
    lf = np.empty((3, 3))
    wf = np.empty((3, 3))
    _triangle_frame(local, lf)
    lc = np.empty(3)
    for i in range(3):
        lc[i] = (local[0, i] + local[1, i] + local[2, i]) / 3.0
    for q in range(n):
        _triangle_frame(world[q], wf)
        for i in range(3):
            for j in range(3):
                r[q, i, j] = wf[i, 0] * lf[j, 0] + wf[i, 1] * lf[j, 1] + wf[i, 2] * lf[j, 2]
        for i in range(3):
            wc = (world[q, 0, i] + world[q, 1, i] + world[q, 2, i]) / 3.0
            p[q, i] = wc - (r[q, i, 0] * lc[0] + r[q, i, 1] * lc[1] + r[q, i, 2] * lc[2])
    return p, r
