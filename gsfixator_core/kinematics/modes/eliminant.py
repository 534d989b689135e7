"""The degree-16 eliminant of the direct kinematics of a 3-3 frame, and its real roots.

Elimination
-----------
With the chain of :mod:`gsfixator_core.kinematics.modes.chain`, ``R13(t1, t3) = Res_t2(P12, P23)``
(Bezout's formula for two quadratics, ``(a2 b0 - a0 b2)^2 - (a2 b1 - a1 b2)(a1 b0 - a0 b1)``)
has degree 4 in ``t1`` and in ``t3``; ``E(t1) = Res_t3(R13, P31)`` (6x6 Sylvester
determinant) has degree ``2 * 4 + 4 * 2 = 16`` in ``t1``. It is built by evaluation and
interpolation: ``E`` is evaluated on the 32 roots of unity and its coefficients are the FFT of
the values; those of degree 17-31 must come out at rounding level, which checks the
construction. The real roots are taken two ways, and the union kept: the nearly real
eigenvalues of the companion matrix of the coefficients, and the sign changes of
``E(t1) / (1 + t1^2)^8``, evaluated directly (the same resultants with
``(cos theta1, sin theta1, 1)`` in place of ``(1 - t1^2, 2 t1, 1 + t1^2)``) on a grid of
``theta1`` round the circle, cells where it comes close to zero without changing sign being
subdivided (close pairs of roots). The direct scan keeps its accuracy where the monomial
coefficients lose it (clusters of roots, roots far from ``|t1| = 1``, i.e. ``B1`` near
``theta1 = pi`` where the ring lies almost in the base plane). Every real root ``t1`` gives
``B1``; ``B2`` and ``B3`` follow from ``F12 = 0`` and ``F31 = 0`` (:func:`reconstruct`).

The coefficients of degree 17-31 and the imaginary parts are zero in exact arithmetic, so
they measure the rounding noise of the construction (machine epsilon times the size of the
terms that formed ``E``): their ratio to the largest coefficient tells whether ``E`` vanishes
identically (below ``DEGENERATE_SNR``, the Bricard configuration of
:mod:`gsfixator_core.kinematics.modes.sweep`) or has ill-conditioned roots (below
``NEAR_DEGENERATE_SNR``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from gsfixator_core import kernels
from gsfixator_core.geometry.rotation import FloatArray
from gsfixator_core.kinematics.modes.chain import (
    HALF_ANGLE_T,
    BoolArray,
    InexactArray,
    JointChain,
    branches,
    joint_triples,
    trig_rows,
)

__all__ = [
    "DEGENERATE_SNR",
    "NEAR_DEGENERATE_SNR",
    "bracketed_roots",
    "eliminant",
    "polynomial_roots",
    "reconstruct",
    "resultant",
    "scan_roots",
]

#: Number of points on the unit circle where the eliminant is evaluated (> 16).
_SAMPLES = 32
_DEGREE = 16

#: Signal-to-noise ratio of the eliminant's coefficients below which it counts as
#: identically zero (see :func:`eliminant`; ~1 in the Bricard configuration, 1e11-1e15 for
#: random frames, strongly scalene and tilted ones included).
DEGENERATE_SNR = 1e4
#: Below this the eliminant's roots may be ill conditioned: the sweep is run as well.
NEAR_DEGENERATE_SNR = 1e11

#: A companion-matrix root ``t1`` counts as nearly real when ``|Im t1| / (1 + |t1|^2)`` (half
#: the imaginary part of ``theta1``, to first order) is at most this.
_NEAR_REAL = 2e-2
#: Grid of the direct scan of the eliminant in theta1.
_SCAN_POINTS = 1024
#: Subdivision of a bracketing cell (points per level, levels).
_SUBDIVISION = 16
_LEVELS = 3
#: ``|F23|`` (scale squared) up to which a branch pair (theta2, theta3) reconstructed from a
#: root theta1 is a candidate (with any pair within 10x of the best).
_RECONSTRUCTION_RESIDUAL = 1e-3


def resultant(k23: FloatArray, a: InexactArray, g: InexactArray) -> InexactArray:
    """``Res_t3(Res_t2(P12, P23), P31)`` for batches of fixed ``t1``, shape (...) or (N, ...).

    ``a[..., k]`` is the coefficient of ``t2^k`` in ``P12`` and ``g[..., k]`` that of ``t3^k``
    in ``P31`` at each ``t1`` (shape (S, 3), or (N, S, 3) for N chains); ``k23`` holds
    ``P23``'s, ``k23[..., i, j]`` of ``t2^i t3^j`` (shape (3, 3), or (N, 3, 3)). ``R13``
    comes from Bezout's formula as a quartic in ``t3``, then the 6x6 Sylvester determinant
    with the quadratic ``P31`` (:func:`gsfixator_core.kernels.resultants`).
    """
    kind = np.result_type(a, g, np.float64)
    one = np.ndim(k23) == 2
    k = np.ascontiguousarray(np.asarray(k23, dtype=np.float64)[None] if one else k23)
    a3 = np.asarray(a, dtype=kind)
    batch = a3.shape[:-1]
    shape = (1, -1, 3) if one else (a3.shape[0], -1, 3)
    values = kernels.resultants(
        k,
        np.ascontiguousarray(a3.reshape(shape)),
        np.ascontiguousarray(np.asarray(g, dtype=kind).reshape(shape)),
    )
    out: InexactArray = values.reshape(batch)
    return out


def eliminant(chain: JointChain) -> tuple[FloatArray, float]:
    """Coefficients of ``E(t1)``, ascending, shape (17,), and their signal-to-noise ratio.

    ``E`` is evaluated at the ``_SAMPLES`` roots of unity and interpolated by FFT. Its
    coefficients of degree 17-31 and the imaginary parts of those of degree 0-16 are zero in
    exact arithmetic, so their largest magnitude measures the rounding noise; the ratio
    returned is ``max |coefficient| / noise``. It is ~1e12 or more for a generic frame, and of
    order 1 when ``E`` vanishes identically (the Bricard configuration): the coefficients are
    then rounding noise. Values that are not finite give ratio 0 (treated as degenerate).
    """
    n = _SAMPLES
    z = np.exp(2j * np.pi * np.arange(n) / n)
    m1 = np.stack([np.ones_like(z), z, z * z], axis=-1)  # (n, 3): 1, t1, t1^2
    values = resultant(chain.k23, m1 @ chain.k12, m1 @ chain.k31.T)
    if not np.all(np.isfinite(values)):
        return np.zeros(_DEGREE + 1), 0.0
    coefficients = np.fft.fft(values) / n
    low = coefficients[: _DEGREE + 1]
    noise = max(float(np.max(np.abs(coefficients[_DEGREE + 1 :]))), float(np.max(np.abs(low.imag))))
    signal = float(np.max(np.abs(low.real)))
    tiny = float(np.finfo(np.float64).tiny)
    snr = signal / max(noise, tiny) if signal > tiny else 0.0
    return np.array(low.real), snr


def _eliminant_on_circle(chain: JointChain, theta1: FloatArray) -> FloatArray:
    """``E(t1) / (1 + t1^2)^8`` at real ``t1 = tan(theta1 / 2)``, evaluated directly, (n,).

    ``P12 / (1 + t1^2)`` and ``P31 / (1 + t1^2)`` have ``(cos theta1, sin theta1, 1)`` in place
    of ``(1 - t1^2, 2 t1, 1 + t1^2)``; ``E`` is of degree 2 in ``R13`` (itself of degree 2 in
    ``P12``) and 4 in ``P31``, hence the power 8. A smooth, bounded, periodic function with
    the real roots of ``E`` as zeros.
    """
    w1 = trig_rows(theta1)
    a = w1 @ chain.m12 @ HALF_ANGLE_T  # coefficients of t2^k
    g = w1 @ (HALF_ANGLE_T.T @ chain.m31).T  # coefficients of t3^k
    return np.asarray(resultant(chain.k23, a, g).real)


def polynomial_roots(coefficients: FloatArray) -> FloatArray:
    """``theta1 = 2 atan(Re t1)`` of the nearly real companion-matrix roots of ``E``."""
    c = coefficients.copy()
    top = float(np.max(np.abs(c)))
    nz = np.nonzero(np.abs(c) > 1e-13 * top)[0]
    if nz.size == 0:
        return np.zeros(0)
    c = c[: nz[-1] + 1]  # a dropped leading coefficient is a root at t = infinity
    if c.size < 2:
        return np.zeros(0)
    roots = np.roots(c[::-1])
    roots = roots[np.isfinite(roots)]
    near_real = np.abs(roots.imag) <= _NEAR_REAL * (1.0 + np.abs(roots) ** 2)
    return np.asarray(2.0 * np.arctan(roots[near_real].real))


def scan_roots(chain: JointChain) -> FloatArray:
    """``theta1`` of the real roots of ``E``, from its direct evaluation round the circle."""
    n = _SCAN_POINTS
    x = -np.pi + 2.0 * np.pi * np.arange(n + 1) / n  # closed: x[n] = x[0] + 2 pi
    y = _eliminant_on_circle(chain, x)
    if not np.all(np.isfinite(y)):
        return np.zeros(0)
    scale = float(np.max(np.abs(y)))
    if scale == 0.0:
        return np.zeros(0)
    return bracketed_roots(
        lambda t: _eliminant_on_circle(chain, t), x, y, np.ones(n + 1, dtype=bool), 1e-9 * scale
    )


def bracketed_roots(
    fun: Callable[[FloatArray], FloatArray],
    x: FloatArray,
    y: FloatArray,
    ok: BoolArray,
    tangent: float,
) -> FloatArray:
    """Roots of a continuous function sampled at increasing ``x`` (values ``y``).

    A cell with a sign change brackets a root. A sample that is a local minimum of ``|y|``
    without a sign change may hide a close pair of roots: if the parabola through it and its
    neighbours comes at least halfway down to zero (or beyond), the two cells round it are
    kept too. Each kept cell is subdivided into ``_SUBDIVISION`` cells, ``_LEVELS`` times, the
    same tests applied (all cells of a level in one call of ``fun``); the roots are then
    interpolated linearly in the last cells, and a last-level minimum within ``tangent`` of
    zero is returned as a (tangential) root too. Samples with ``ok`` false are not used.
    """
    a, b, minimum = _suspect_cells(x[None], y[None], ok[None], tangent)
    u = np.linspace(0.0, 1.0, _SUBDIVISION + 1)
    for level in range(_LEVELS):
        if a.size == 0:
            break
        xs = a[:, None] + (b - a)[:, None] * u
        ys = np.asarray(fun(xs.ravel())).reshape(xs.shape)
        if level < _LEVELS - 1:
            a, b, minimum = _suspect_cells(xs, ys, np.isfinite(ys), tangent)
            continue
        rows, cols, is_min = _suspect_indices(xs, ys, np.isfinite(ys), tangent)
        roots = []
        ch = ~is_min
        ya, yb = ys[rows[ch], cols[ch]], ys[rows[ch], cols[ch] + 1]
        xa, xb = xs[rows[ch], cols[ch]], xs[rows[ch], cols[ch] + 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = np.where(ya != yb, ya / (ya - yb), 0.5)
        roots.append(xa + (xb - xa) * np.clip(lam, 0.0, 1.0))
        r_m, c_m = rows[is_min], cols[is_min]
        if r_m.size:
            trio = np.abs(np.stack([ys[r_m, c_m], ys[r_m, c_m + 1], ys[r_m, c_m + 2]], axis=-1))
            pick = c_m + np.argmin(trio, axis=-1)
            close = trio.min(axis=-1) <= tangent
            roots.append(xs[r_m[close], pick[close]])
        return np.concatenate(roots)
    return np.zeros(0)


def _suspect_indices(
    x: FloatArray, y: FloatArray, ok: BoolArray, tangent: float
) -> tuple[NDArray[np.intp], NDArray[np.intp], BoolArray]:
    """Cells of each row of ``x`` (n, m) that bracket a root (``[k, k + 1]``) or may hide a
    close pair (``[k, k + 2]``, a suspicious local minimum of ``|y|`` at ``k + 1``): row
    and column indices and whether each is of the second kind."""
    sy = np.sign(y)
    change = ok[:, :-1] & ok[:, 1:] & (sy[:, :-1] * sy[:, 1:] <= 0)
    rows_c, cols_c = np.nonzero(change)
    ay = np.abs(y)
    y0, y1, y2 = y[:, :-2], y[:, 1:-1], y[:, 2:]
    h0, h1 = x[:, 1:-1] - x[:, :-2], x[:, 2:] - x[:, 1:-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        # The parabola through the three samples: slope d1, half curvature c2 at the middle.
        d1 = ((y1 - y0) / h0 * h1 + (y2 - y1) / h1 * h0) / (h0 + h1)
        c2 = ((y2 - y1) / h1 - (y1 - y0) / h0) / (h0 + h1)
        vertex = y1 - d1 * d1 / (4.0 * c2)
        # Where c2 is 0 or a sample is not finite the product is NaN; those are masked below.
        suspicious = (sy[:, 1:-1] * vertex <= 0.5 * ay[:, 1:-1]) | (ay[:, 1:-1] <= tangent)
    minimum = (
        ok[:, :-2]
        & ok[:, 1:-1]
        & ok[:, 2:]
        & (ay[:, 1:-1] <= ay[:, :-2])
        & (ay[:, 1:-1] <= ay[:, 2:])
        & ~change[:, :-1]
        & ~change[:, 1:]
        & (c2 != 0.0)
        & suspicious
    )
    rows_m, cols_m = np.nonzero(minimum)
    rows = np.concatenate([rows_c, rows_m])
    cols = np.concatenate([cols_c, cols_m])
    is_min = np.concatenate([np.zeros(rows_c.size, bool), np.ones(rows_m.size, bool)])
    return rows, cols, is_min


def _suspect_cells(
    x: FloatArray, y: FloatArray, ok: BoolArray, tangent: float
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """The cells of :func:`_suspect_indices` as ends ``a``, ``b`` and the kind."""
    rows, cols, is_min = _suspect_indices(x, y, ok, tangent)
    a = x[rows, cols]
    b = x[rows, cols + np.where(is_min, 2, 1)]
    return a, b, is_min


def reconstruct(chain: JointChain, theta1: FloatArray) -> list[FloatArray]:
    """Joint triples (mm) for roots ``theta1`` of the eliminant.

    ``theta2`` and ``theta3`` come from ``F12 = 0`` and ``F31 = 0`` (two each); the pairs with
    ``|F23|`` within ``_RECONSTRUCTION_RESIDUAL`` (or 10x of the best pair) are kept. A root
    slightly off (rounding) may leave a discriminant just negative: the double root of the
    clipped equation is used then, which is what is wanted; Newton decides.
    """
    if theta1.size == 0:
        return []
    theta2, theta3, _, f23 = branches(chain, theta1)
    res = np.abs(f23).reshape(-1, 4)
    best = res.min(axis=1, keepdims=True)
    keep = res <= np.maximum(_RECONSTRUCTION_RESIDUAL, 10.0 * best)
    n_idx, combo = np.nonzero(keep)
    if n_idx.size == 0:
        return []
    i2, i3 = combo // 2, combo % 2
    triples = joint_triples(chain, theta1[n_idx], theta2[n_idx, i2], theta3[n_idx, i3])
    return list(triples)
