"""The 1-D sweep of ``theta1``: the modes where the eliminant vanishes identically.

The neutral trap (docs/paper-readings.md)
-----------------------------------------
With equal equilateral rings, parallel and turned by 60 deg, ``L1 = L4, L2 = L5, L3 = L6``: the
struts and ring sides are the edges of a Bricard flexible octahedron and ``E(t1)`` vanishes
identically. This is detected from the eliminant's coefficients themselves
(:func:`gsfixator_core.kinematics.modes.eliminant.eliminant`): when the largest is within
``DEGENERATE_SNR`` of their rounding noise, ``E`` counts as identically zero
(``eliminant_degenerate = True``). The modes are then found by a 1-D sweep: ``theta1`` on a
fine grid, on each of the four branches ``(theta2 +-, theta3 +-)`` solving ``F12 = 0`` and
``F31 = 0`` exactly, the residual ``F23``; its sign changes (and close pairs of them) are
refined by subdivision and polished by Newton. An interval on which ``F23`` stays at rounding
level is the one-parameter family of modes (``continuum = True``); it is not returned (poses
Newton reaches on it are recognised by the null vector of their Jacobian and dropped), the
isolated modes, the fixator's own pose among them, are. The sweep also backs up the eliminant
when that is nearly degenerate (signal-to-noise below ``NEAR_DEGENERATE_SNR``), where its
roots are ill conditioned; the union of both is returned then.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.optimize import brentq

from gsfixator_core.geometry.rotation import FloatArray
from gsfixator_core.kinematics.modes.chain import (
    BoolArray,
    JointChain,
    branches,
    joint_triples,
    trig_rows,
)
from gsfixator_core.kinematics.modes.eliminant import bracketed_roots

__all__ = ["sweep"]

#: Grid of the 1-D sweep in theta1, and the fewest samples in one window of it.
_SWEEP_POINTS = 4096
_WINDOW_POINTS = 65
#: ``|F23|`` (scale squared) at or below which a local minimum of the sweep residual is a
#: Newton start even without a sign change (a tangential root).
_TANGENT_RESIDUAL = 1e-6
#: ``|F23|`` (scale squared) at or below which a sample lies on a continuum of modes, how many
#: consecutive samples make one and how much of theta1 (rad) they span at least.
_CONTINUUM_RESIDUAL = 1e-9
_CONTINUUM_RUN = 4
_CONTINUUM_MIN_SPAN_RAD = 1e-3


def sweep(chain: JointChain) -> tuple[list[FloatArray], bool]:
    """Joint triples (mm) near every isolated mode, by a sweep of ``theta1``; and whether a
    continuum of modes was met.

    ``theta2`` and ``theta3`` exist where both discriminants ``h^2 - gamma^2`` of
    ``F12 = 0`` and ``F31 = 0`` are >= 0. The windows of ``theta1`` where they are (ends
    refined by Brent's method, windows narrower than the grid found from the local maxima of
    the smaller discriminant) are each sampled with at least ``_WINDOW_POINTS`` points, their
    ends included: there the ``+`` and ``-`` branches of ``theta2`` (or ``theta3``) join, so a
    root between the last sample and the junction still shows as a sign change. On each of
    the four branches ``F23`` is then examined: a run of ``_CONTINUUM_RUN`` samples with
    ``|F23| <= _CONTINUUM_RESIDUAL`` is a continuum and is masked out (with a margin of two
    samples); the roots elsewhere are bracketed and refined by :func:`bracketed_roots`.
    """
    grid = np.linspace(-np.pi, np.pi, _SWEEP_POINTS, endpoint=False)
    out: list[FloatArray] = []
    continuum = False

    def discriminant(x: float) -> float:
        return float(_discriminants(chain, np.array([x]))[0])

    for samples in _sweep_windows(chain, grid, discriminant):
        _, _, _, f23 = branches(chain, samples)
        for i2 in range(2):
            for i3 in range(2):
                f = f23[:, i2, i3]
                ok = np.ones(f.size, dtype=bool)
                run_mask = _long_runs(np.abs(f) <= _CONTINUUM_RESIDUAL, samples)
                if np.any(run_mask):
                    continuum = True
                    grown = run_mask.copy()
                    for shift in (1, 2):
                        grown[shift:] |= run_mask[:-shift]
                        grown[:-shift] |= run_mask[shift:]
                    ok &= ~grown

                def branch(x: FloatArray, i2: int = i2, i3: int = i3) -> FloatArray:
                    return branches(chain, x)[3][:, i2, i3]

                theta1 = bracketed_roots(branch, samples, f, ok, _TANGENT_RESIDUAL)
                if theta1.size:
                    theta2, theta3, _, _ = branches(chain, theta1)
                    out.extend(joint_triples(chain, theta1, theta2[:, i2], theta3[:, i3]))
    return out, continuum


def _discriminants(chain: JointChain, theta1: FloatArray) -> FloatArray:
    """``min(h2^2 - gamma2^2, h3^2 - gamma3^2)``: >= 0 where ``theta2`` and ``theta3``
    exist for ``theta1`` (``F12 = 0``, ``F31 = 0`` as ``alpha cos + beta sin + gamma = 0``)."""
    w1 = trig_rows(theta1)
    row = w1 @ chain.m12
    col = w1 @ chain.m31.T
    d2 = row[..., 0] ** 2 + row[..., 1] ** 2 - row[..., 2] ** 2
    d3 = col[..., 0] ** 2 + col[..., 1] ** 2 - col[..., 2] ** 2
    return np.asarray(np.minimum(d2, d3))


def _sweep_windows(
    chain: JointChain, grid: FloatArray, discriminant: Callable[[float], float]
) -> list[FloatArray]:
    """Sample points of each window of ``theta1`` where both branches exist (see sweep)."""
    n = grid.size
    step = float(grid[1] - grid[0])
    g = _discriminants(chain, grid)
    pos = g >= 0
    if np.all(pos):
        return [np.append(grid, grid[0] + 2.0 * np.pi)]
    windows: list[tuple[float, float]] = []
    # Runs of non-negative samples (cyclic), ends refined between samples.
    start = int(np.argmin(pos))  # a negative sample: no run wraps past it
    k = 0
    while k < n:
        if not pos[(start + k) % n]:
            k += 1
            continue
        j = k
        while j < n and pos[(start + j) % n]:
            j += 1
        a0 = float(grid[0]) + step * (start + k)  # unwrapped angles
        b0 = float(grid[0]) + step * (start + j - 1)
        a = float(brentq(discriminant, a0 - step, a0, xtol=1e-15))
        b = float(brentq(discriminant, b0, b0 + step, xtol=1e-15))
        windows.append((a, b))
        k = j
    # Windows narrower than the grid: a negative local maximum of g may hide one.
    prv, nxt = np.roll(g, 1), np.roll(g, -1)
    hidden = (~pos) & (g >= prv) & (g >= nxt)
    for idx in np.nonzero(hidden)[0]:
        lo, hi = float(grid[idx]) - step, float(grid[idx]) + step
        fine = np.linspace(lo, hi, 4 * _WINDOW_POINTS + 1)
        gf = _discriminants(chain, fine)
        peak = int(np.argmax(gf))
        if gf[peak] >= 0.0 and 0 < peak < fine.size - 1:
            a = float(brentq(discriminant, float(fine[0]), float(fine[peak]), xtol=1e-15))
            b = float(brentq(discriminant, float(fine[peak]), float(fine[-1]), xtol=1e-15))
            windows.append((a, b))
    out = []
    for a, b in windows:
        # Cosine spacing: samples crowd towards the ends, where the branches join with a
        # square-root behaviour, at about the grid step in the middle.
        m = max(_WINDOW_POINTS, int(np.ceil(0.5 * np.pi * (b - a) / step)) + 1)
        u = np.linspace(0.0, np.pi, m)
        out.append(a + (b - a) * 0.5 * (1.0 - np.cos(u)))
    return out


def _long_runs(mask: BoolArray, samples: FloatArray) -> BoolArray:
    """Elements of ``mask`` in a run of at least ``_CONTINUUM_RUN`` consecutive true values
    that spans at least ``_CONTINUUM_MIN_SPAN_RAD`` of ``theta1``."""
    out = np.zeros(mask.size, dtype=bool)
    k = 0
    while k < mask.size:
        if not mask[k]:
            k += 1
            continue
        j = k
        while j < mask.size and mask[j]:
            j += 1
        if j - k >= _CONTINUUM_RUN and samples[j - 1] - samples[k] >= _CONTINUUM_MIN_SPAN_RAD:
            out[k:j] = True
        k = j
    return out
