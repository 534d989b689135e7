"""The kernels of the assembly modes' eliminant: the joint chains of many length sets (see
:mod:`gsfixator_core.kinematics.modes.chain`) and ``Res_t3(Res_t2(P12, P23), P31)`` at many
fixed ``t1`` (see :mod:`gsfixator_core.kinematics.modes.eliminant`), each a 6 x 6 Sylvester
determinant."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from gsfixator_core.kernels.linear import determinant

__all__ = ["chain_matrices", "companion_matrices", "resultants", "root_discs"]


@njit(cache=True, nogil=True)
def resultants(k23: np.ndarray, a: np.ndarray, g: np.ndarray) -> np.ndarray:
    """``Res_t3(R13, P31)`` for N chains at S values of ``t1`` each, shape (N, S).

    ``k23`` (N, 3, 3), real: ``P23``'s coefficient of ``t2^i t3^j`` at ``[n, i, j]``;
    ``a`` (N, S, 3) and ``g`` (N, S, 3), real or complex (the same type): the coefficients of
    ``t2^k`` in ``P12`` and of ``t3^k`` in ``P31`` at each ``t1``. ``R13`` (a quartic in
    ``t3``) from Bezout's formula ``(a2 b0 - a0 b2)^2 - (a2 b1 - a1 b2)(a1 b0 - a0 b1)``, ``b_i``
    the ``t3`` coefficients of ``P23``'s ``t2^i`` term; then the determinant of the Sylvester
    matrix of ``R13`` and ``P31`` (rows 0-1 the quartic's coefficients highest first, shifted;
    rows 2-5 the quadratic's).
    """
    n, samples = a.shape[0], a.shape[1]
    out = np.empty((n, samples), dtype=a.dtype)
    p = np.empty(3, dtype=a.dtype)
    q = np.empty(3, dtype=a.dtype)
    r = np.empty(3, dtype=a.dtype)
    r13 = np.empty(5, dtype=a.dtype)
    m = np.empty((6, 6), dtype=a.dtype)
    scratch = np.empty(6, dtype=a.dtype)
    for c in range(n):
        for s in range(samples):
            a0, a1, a2 = a[c, s, 0], a[c, s, 1], a[c, s, 2]
            for j in range(3):
                b0, b1, b2 = k23[c, 0, j], k23[c, 1, j], k23[c, 2, j]
                p[j] = a2 * b0 - a0 * b2
                q[j] = a2 * b1 - a1 * b2
                r[j] = a1 * b0 - a0 * b1
            r13[:] = 0.0
            for i in range(3):
                for j in range(3):
                    r13[i + j] += p[i] * p[j] - q[i] * r[j]
            m[:, :] = 0.0
            for i in range(2):
                for k in range(5):
                    m[i, i + k] = r13[4 - k]
            for i in range(4):
                for k in range(3):
                    m[2 + i, i + k] = g[c, s, 2 - k]
            out[c, s] = determinant(m, scratch)
    return out


@njit(cache=True, nogil=True)
def chain_matrices(
    lengths: np.ndarray,
    strut_a: np.ndarray,
    strut_b: np.ndarray,
    edge_start: np.ndarray,
    edge_unit: np.ndarray,
    edge_length: np.ndarray,
    bases: np.ndarray,
    sides: np.ndarray,
    frame_scale: float,
    min_radius: float,
    half_angle: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The joint circles and triangle constraints of N length sets
    (:func:`gsfixator_core.kinematics.modes.chain.build_chains`, whose docstring has the
    equations).

    Parameters: ``lengths`` (N, 6), mm; for distal joint ``j``: its struts ``strut_a[j]``,
    ``strut_b[j]`` (int), the start ``A_p`` (3, 3), unit vector ``e`` (3, 3) and length ``d``
    (3,) of its hinge edge, mm, and its circle's basis ``[E1_j E2_j]`` ``bases`` (3, 3, 2); the
    triangle's sides of the pairs (1, 2), (2, 3), (3, 1) ``sides`` (3,), mm; the frame's own
    scale (largest side or joint coordinate), mm; the least circle radius, mm; ``T``
    ``half_angle`` (3, 3).

    Returns ``scale`` (N,), mm, ``centres`` (N, 3, 3) and ``radii`` (N, 3) in units of the
    scale, ``M_ij`` and ``T^T M_ij T`` (N, 3 pairs, 3, 3), and ``valid`` (N,): the two
    struts of every joint meet (elsewhere radius 1 is used, the rest finite but meaningless).
    """
    n = lengths.shape[0]
    scale = np.empty(n)
    centres = np.empty((n, 3, 3))
    radii = np.empty((n, 3))
    m = np.empty((n, 3, 3, 3))
    k = np.empty((n, 3, 3, 3))
    valid = np.ones(n, dtype=np.bool_)
    tm = np.empty((3, 3))
    dd = np.empty(3)
    for c in range(n):
        s = frame_scale
        for q in range(6):
            s = max(s, lengths[c, q])
        scale[c] = s
        for j in range(3):
            la, lb, d = lengths[c, strut_a[j]], lengths[c, strut_b[j]], edge_length[j]
            x = (la * la - lb * lb + d * d) / (2.0 * d)
            rho2 = la * la - x * x
            meet = (la + lb > d) and (abs(la - lb) < d) and (rho2 > min_radius * min_radius)
            if not meet:
                valid[c] = False
                rho2 = 1.0
            for i in range(3):
                centres[c, j, i] = (edge_start[j, i] + x * edge_unit[j, i]) / s
            radii[c, j] = math.sqrt(rho2) / s
        for t in range(3):
            i, j = t, (t + 1) % 3
            ri, rj = radii[c, i], radii[c, j]
            side = sides[t] / s
            for x in range(3):
                dd[x] = centres[c, i, x] - centres[c, j, x]
            for a in range(2):
                for b in range(2):
                    dot = 0.0
                    for x in range(3):
                        dot += bases[i, x, a] * bases[j, x, b]
                    m[c, t, a, b] = -2.0 * ri * rj * dot
                di, dj = 0.0, 0.0
                for x in range(3):
                    di += dd[x] * bases[i, x, a]
                    dj += dd[x] * bases[j, x, a]
                m[c, t, a, 2] = 2.0 * ri * di
                m[c, t, 2, a] = -2.0 * rj * dj
            m[c, t, 2, 2] = dd[0] * dd[0] + dd[1] * dd[1] + dd[2] * dd[2] + ri * ri + rj * rj
            m[c, t, 2, 2] -= side * side
            for a in range(3):
                for b in range(3):
                    acc = 0.0
                    for x in range(3):
                        acc += m[c, t, a, x] * half_angle[x, b]
                    tm[a, b] = acc
            for a in range(3):
                for b in range(3):
                    acc = 0.0
                    for x in range(3):
                        acc += half_angle[x, a] * tm[x, b]
                    k[c, t, a, b] = acc
    return scale, centres, radii, m, k, valid


@njit(cache=True, nogil=True)
def companion_matrices(
    g: np.ndarray, snr: np.ndarray, noise_safety: float, noise_floor: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The 8 x 8 companion matrices of N polynomials ``G`` (N, 9) (coefficients ascending)
    whose coefficients are known to within ``eta max|g|``, ``eta = noise_safety / max(snr,
    1) + noise_floor`` (see
    :mod:`gsfixator_core.kinematics.modes.count`).

    Returns the matrices (N, 8, 8) (first row ``-g[7::-1] / g8``, ones below the diagonal,
    entries that are not finite set to 0), whether ``|g8|`` is more than twice that slack
    (N,) (elsewhere ``g8`` is taken as 1), the slack (N,) and the leading coefficient used
    (N,)."""
    n, d = g.shape[0], g.shape[1] - 1
    companion = np.zeros((n, d, d))
    ok = np.empty(n, dtype=np.bool_)
    slack = np.empty(n)
    lead = np.empty(n)
    for c in range(n):
        size = 0.0
        for k in range(d + 1):
            a = abs(g[c, k])
            if a > size or a != a:  # a NaN, once met, stays (as numpy's max has it)
                size = a
        s = (noise_safety / max(snr[c], 1.0) + noise_floor) * size
        slack[c] = s
        ok[c] = abs(g[c, d]) > 2.0 * s
        top = g[c, d] if ok[c] else 1.0
        lead[c] = top
        for k in range(d):
            v = -g[c, d - 1 - k] / top
            companion[c, 0, k] = v if math.isfinite(v) else 0.0
        for k in range(1, d):
            companion[c, k, k - 1] = 1.0
    return companion, ok, slack, lead


@njit(cache=True, nogil=True, error_model="numpy")
def root_discs(
    g: np.ndarray, u: np.ndarray, slack: np.ndarray, lead: np.ndarray, disc_factor: float
) -> tuple[np.ndarray, np.ndarray]:
    """The inclusion discs of the computed roots ``u`` (N, 8) of polynomials ``G`` (N, 9),
    their coefficients within ``slack`` (N,) of the exact ones, leading coefficient ``lead``
    (N,), and whether the number of positive real roots is certain (N,).

    A disc's radius is ``disc_factor * 8 * w_i``, ``w_i = (|G(z_i)| + slack sum_k |z_i|^k) /
    ((|lead| - slack) prod_{j != i} |z_i - z_j|)`` (the bound of the Weierstrass correction,
    Gerschgorin's theorem; :mod:`gsfixator_core.kinematics.modes.count`
    has the argument). Certain: the disc of every positive real root (imaginary part exactly 0)
    is disjoint from the discs of the others and from 0, and every other disc misses the
    half-line ``[0, inf)``. Arithmetic that overflows gives inf or NaN, and no certainty.
    """
    n, d = u.shape[0], u.shape[1]
    radius = np.empty((n, d))
    certain = np.ones(n, dtype=np.bool_)
    for c in range(n):
        lead_low = abs(lead[c]) - slack[c]
        for i in range(d):
            z = u[c, i]
            value = 0.0 + 0.0j
            for k in range(d, -1, -1):
                value = value * z + g[c, k]
            size, spread = abs(z), 1.0
            for _ in range(d):
                spread = spread * size + 1.0
            product = 1.0
            for j in range(d):
                if j != i:
                    product *= abs(z - u[c, j])
            weierstrass = (abs(value) + slack[c] * spread) / (lead_low * product)
            radius[c, i] = disc_factor * d * weierstrass
        for i in range(d):
            z = u[c, i]
            positive = z.imag == 0.0 and z.real > 0.0
            if positive:
                sure = radius[c, i] < z.real
                for j in range(d):
                    if j != i and not radius[c, i] + radius[c, j] < abs(z - u[c, j]):
                        sure = False
            else:  # (its overlap with a positive root's disc fails that root)
                reach = abs(z.imag) if z.real > 0.0 else abs(z)
                sure = radius[c, i] < reach
            if not sure:
                certain[c] = False
    return radius, certain
