"""The number of real assembly modes of a 3-3 frame for many sets of strut lengths at once.

Counting modes in a batch
-------------------------
:func:`assembly_mode_counts` returns ``assembly_modes(frame, lengths).count`` for many length
sets at once (every step of a correction), mirror images included like the count itself. It
certifies each count from one eliminant per set, all sets together (numpy arrays with a
leading set axis), and hands a set to :func:`assembly_modes` only where it cannot:

* Without an angle offset on the first circle, the mirror image through the base plane maps
  ``t1`` to ``-t1``, so ``E(t1) = G(t1^2)`` with ``G`` of degree 8. ``G`` is interpolated on
  the 16th roots of unity (``E`` at ``t1 = exp(i pi k / 16)``, 16 Sylvester determinants a
  set); its coefficients of degree 9-15 and the imaginary parts measure the noise, as for
  ``E``. A signal-to-noise ratio below ``NEAR_DEGENERATE_SNR`` (where :func:`assembly_modes`
  would run the sweep) means fallback.
* The eight roots of ``G`` are the eigenvalues of stacked 8x8 companion matrices. Inclusion
  discs (Gerschgorin's theorem for a matrix with characteristic polynomial ``G``: radius
  ``8 |W_i|``, ``W_i`` the Weierstrass correction, bounded for every polynomial within 100
  times the measured noise of the computed one, :func:`_certified_roots`) certify the number
  of positive real roots: each positive real root's disc disjoint from the others and from 0
  (so that it holds exactly one root, real and positive), every other disc clear of
  ``[0, inf)``. Otherwise (near-double roots, a root with ``B1`` near the base plane whose
  ``u1`` is far from the unit circle): fallback.
* A positive root ``u1`` is the pair of modes ``phi1 = +-2 atan(sqrt(u1))``. The one with
  ``phi1 > 0`` is reconstructed (``theta2``, ``theta3`` as in
  :func:`gsfixator_core.kinematics.modes.eliminant.reconstruct`) and polished by Newton (one
  :func:`forward.solve_poses` call for all sets); it must converge, its own ``u1`` must lie in
  the disc of the root it came from, its dimensionless Jacobian have condition number at most
  ``_COUNT_CONDITION`` (so that no continuum test of :func:`assembly_modes` can drop it, and
  Newton's pose error is far below ``DUPLICATE_TOLERANCE_MM``), and ``B1`` of any two modes
  (mirror images included) must be ``_COUNT_DISTINCT`` of the scale apart. Otherwise:
  fallback.

The count is then twice the number of positive roots. In practice the fallback is taken by the
Bricard configuration and sets very near it (signal-to-noise below ``NEAR_DEGENERATE_SNR``),
by symmetric frames with multiple roots, by near-double modes and by sets no pose has
(:func:`assembly_modes` raises there); for ordinary fixator poses it is rare.
"""

from __future__ import annotations

import threading

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gsfixator_core import kernels
from gsfixator_core.errors import InvalidInputError
from gsfixator_core.geometry.frame import Frame
from gsfixator_core.geometry.rotation import FloatArray
from gsfixator_core.kinematics.forward import (
    condition_numbers_of,
    determinants_of,
    dimensionless_jacobian,
    solve_poses_in_groups,
)
from gsfixator_core.kinematics.modes.chain import (
    THETA_OFFSETS_RAD,
    BoolArray,
    ComplexArray,
    IntArray,
    JointChains,
    build_chains,
    check_3_3_frame,
    solve_trig,
    trig_rows,
)
from gsfixator_core.kinematics.modes.eliminant import NEAR_DEGENERATE_SNR, resultant
from gsfixator_core.kinematics.modes.enumeration import (
    CANDIDATE_RELATIVE_RESIDUAL,
    QUICK_ITERATIONS,
    assembly_modes,
)

__all__ = ["COUNT_CHUNK", "assembly_mode_counts", "certified_mode_counts"]

#: The batched count (:func:`assembly_mode_counts`): angle offsets (none on the first circle,
#: so that the mirror image through the base plane is ``t1 -> -t1``), samples of the
#: eliminant ``G(u) = E(sqrt u)`` on the unit circle (> 8) and its degree.
_COUNT_OFFSETS_RAD = (0.0, THETA_OFFSETS_RAD[1], THETA_OFFSETS_RAD[2])
_COUNT_SAMPLES = 16
_COUNT_DEGREE = 8
#: Length sets handled in one batch by default (bounds the memory, ~10 kB a set).
COUNT_CHUNK = 2048
#: Relative error of the coefficients of ``G`` assumed when the roots are certified
#: (:func:`_certified_roots`): ``_ROOT_NOISE_SAFETY / snr + _ROOT_NOISE_FLOOR``, and the factor
#: on the radii of the inclusion discs.
_ROOT_NOISE_SAFETY = 100.0
_ROOT_NOISE_FLOOR = 1e-14
_ROOT_DISC = 2.0
#: ``|F23|`` (scale squared) up to which a reconstructed start is handed to Newton; the slack
#: (relative) on a polished mode's ``u1`` lying in its root's inclusion disc; the largest
#: condition number of a mode's dimensionless Jacobian (the continuum test of
#: :func:`assembly_modes` looks at none below ``1 / CONTINUUM_SINGULAR``); the least distance
#: (fraction of the scale) between two modes.
_COUNT_F23 = 1e-2
_COUNT_ROOT_TOLERANCE = 1e-9
_COUNT_CONDITION = 1e5
_COUNT_DISTINCT = 1e-4


def assembly_mode_counts(
    frame: Frame, lengths_mm: ArrayLike, *, chunk_size: int = COUNT_CHUNK
) -> IntArray:
    """The number of real assembly modes for each of N sets of strut lengths, batched.

    ``assembly_mode_counts(frame, lengths)[i]`` is ``assembly_modes(frame, lengths[i]).count``:
    the number of isolated real modes, **mirror images through the base plane included** (so
    it is even; half of them have the distal ring above the base), a continuum (the Bricard
    configuration) not counted. The sets are handled together (see "Counting modes in a
    batch" in the module docstring) at a small fraction of the cost of one
    :func:`assembly_modes` call per set; a set where the batched computation cannot certify
    its count is handed to :func:`assembly_modes` itself.

    Parameters
    ----------
    frame : Frame
        A 3-3 frame (:meth:`Frame.from_triangles`).
    lengths_mm : array_like, shape (N, 6)
        ``L1..L6`` of each set, mm (N may be 0).
    chunk_size : int
        Length sets handled in one batch (bounds the memory, ~10 kB a set); the counts do
        not depend on it.

    Returns
    -------
    ndarray of int, shape (N,)

    Raises
    ------
    InvalidInputError
        A 6-6 frame (``field="frame"``), or lengths that are not an (N, 6) array of positive
        finite numbers (``field="strut_lengths_mm"``).
    UnreachableLengthsError
        As :func:`assembly_modes`, for the first set (in order) that it raises for.
    """
    check_3_3_frame(frame)
    lengths = np.asarray(lengths_mm, dtype=np.float64)
    if (
        lengths.ndim != 2
        or lengths.shape[1] != 6
        or not np.all(np.isfinite(lengths))
        or np.any(lengths <= 0)
    ):
        raise InvalidInputError(
            "an (N, 6) array of positive, finite strut lengths is needed",
            field="strut_lengths_mm",
        )
    counts = np.zeros(lengths.shape[0], dtype=np.int64)
    sure = np.zeros(lengths.shape[0], dtype=bool)
    for start in range(0, lengths.shape[0], chunk_size):
        part = slice(start, start + chunk_size)
        counts[part], sure[part] = certified_mode_counts(frame, lengths[part])
    for i in np.nonzero(~sure)[0]:
        counts[i] = _fallback_count(frame, lengths[i])
    return counts


#: Counts the batch could not certify, by the exact bytes of frame and lengths (bounded).
_FALLBACK_CACHE: dict[bytes, int] = {}
_FALLBACK_CACHE_SIZE = 4096
_FALLBACK_LOCK = threading.Lock()


def _fallback_count(frame: Frame, lengths: FloatArray) -> int:
    """``assembly_modes(frame, lengths).count``, memoised on the exact bytes of the inputs.

    The sets the batch cannot certify are mostly the flexible-octahedron neutral pose (equal
    rings parallel at 60 deg), which every case 1 plan on such rings ends in and most case 2
    and 3 plans start from, at a few heights; its 1-D sweep costs ~10 ms. The count is a pure
    function of these bytes, so the cache cannot change it.
    """
    key = frame.proximal_joints_mm.tobytes() + frame.distal_joints_mm.tobytes() + lengths.tobytes()
    count = _FALLBACK_CACHE.get(key)
    if count is None:
        count = assembly_modes(frame, lengths).count
        with _FALLBACK_LOCK:  # the service plans on many threads
            if len(_FALLBACK_CACHE) >= _FALLBACK_CACHE_SIZE:
                _FALLBACK_CACHE.pop(next(iter(_FALLBACK_CACHE)))
            _FALLBACK_CACHE[key] = count
    return count


def certified_mode_counts(frame: Frame, lengths: FloatArray) -> tuple[IntArray, BoolArray]:
    """The mode counts of length sets that the batch can certify, without any fallback.

    See "Counting modes in a batch" in the module docstring.

    Parameters
    ----------
    frame : Frame
        A 3-3 frame.
    lengths : ndarray, shape (N, 6)
        ``L1..L6`` of each set, mm.

    Returns
    -------
    (counts, certified) : ndarray of int (N,), ndarray of bool (N,)
        Where ``certified`` is true, ``counts`` is ``assembly_modes(frame, lengths[i]).count``;
        elsewhere it is 0 and :func:`assembly_mode_counts` asks :func:`assembly_modes`.
    """
    n = lengths.shape[0]
    counts = np.zeros(n, dtype=np.int64)
    sure = np.zeros(n, dtype=bool)
    if n == 0:
        return counts, sure
    chains = build_chains(frame, lengths, _COUNT_OFFSETS_RAD)
    g, snr = _even_eliminant(chains)
    u, radius, roots_ok = _certified_roots(g, snr)
    positive = (u.imag == 0.0) & (u.real > 0.0)
    ok = chains.valid & (snr >= NEAR_DEGENERATE_SNR) & roots_ok & positive.any(axis=1)

    # Each positive root u1 = t1^2 gives the mode phi1 = 2 atan(sqrt(u1)) and its mirror image
    # -phi1 (exactly: the base joints lie in z = 0, and the mirror image of the distal
    # triangle is the triangle turned over), which is not polished separately. Candidate c:
    # set cand[c], root root[c].
    cand, root = np.nonzero(positive & ok[:, None])
    phi1 = 2.0 * np.arctan(np.sqrt(u[cand, root].real))
    world, good = _count_candidates(chains, cand, phi1)
    target = lengths[cand]
    # The chains' joints form the ring's own triangle (to the roots' rounding): its frame gives
    # the start exactly, without the least-squares fit (and its batched SVD) that the
    # enumeration of assembly_modes needs.
    p0, r0 = kernels.triangle_poses(
        kernels.plain(frame.distal_joints_mm, (3, 3)), kernels.plain(world, world.shape)
    )
    miss = np.abs(frame.strut_lengths_mm(p0, r0) - target).max(axis=-1)
    good &= miss <= CANDIDATE_RELATIVE_RESIDUAL * chains.scale[cand]
    ok &= np.bincount(cand, weights=~good, minlength=n) == 0  # no Newton for a lost set
    sel = ok[cand]
    cand, root = cand[sel], root[sel]
    if cand.size == 0:
        return counts, sure
    p, r, good = solve_poses_in_groups(
        frame, target[sel], p0[sel], r0[sel], cand, max_iterations_together=QUICK_ITERATIONS
    )

    # Each polished mode is the root it came from: its own u1 nearest to that root and in its
    # inclusion disc, phi1 > 0; and no continuum test of assembly_modes looks at it.
    b1 = frame.distal_joints_world_mm(p, r)[:, 0]
    local = (b1 / chains.scale[cand, None] - chains.centres[cand, 0]) / chains.radii[cand, 0, None]
    phi = np.arctan2(local @ chains.bases[0, :, 1], local @ chains.bases[0, :, 0])
    with np.errstate(over="ignore", invalid="ignore"):
        u_mode = np.tan(0.5 * phi) ** 2
        offset = np.abs(u_mode[:, None] - u[cand])
        own = offset[np.arange(cand.size), root]
        good &= np.argmin(offset, axis=1) == root
        good &= own <= radius[cand, root] + _COUNT_ROOT_TOLERANCE * (1.0 + u_mode)
    good &= phi > 0.0
    good &= _well_conditioned(frame, p, r)
    ok &= np.bincount(cand, weights=~good, minlength=n) == 0

    # Distinct modes: B1 of any two (mirror images included) farther apart than
    # _COUNT_DISTINCT of the scale, far more than DUPLICATE_TOLERANCE_MM.
    per_set = np.bincount(cand, minlength=n)
    width = int(per_set.max())
    slot = np.arange(cand.size) - np.searchsorted(cand, cand)
    angles = np.full((n, width), np.nan)
    angles[cand, slot] = phi
    angles = np.concatenate([angles, -angles], axis=1)
    chord = np.abs(np.sin(0.5 * (angles[:, :, None] - angles[:, None, :])))
    chord[:, np.arange(2 * width), np.arange(2 * width)] = np.inf
    with np.errstate(invalid="ignore"):
        nearest = np.where(np.isnan(chord), np.inf, chord).min(axis=(1, 2))
        closest = 2.0 * chains.radii[:, 0] * nearest
    ok &= closest > _COUNT_DISTINCT
    counts[ok] = 2 * per_set[ok]
    return counts, ok


def _even_eliminant(chains: JointChains) -> tuple[FloatArray, FloatArray]:
    """``G(u)``, ``E(t1) = G(t1^2)`` with no angle offset on the first circle: coefficients
    (N, 9) ascending, and their signal-to-noise ratio (N,) (as in :func:`eliminant`).

    ``E`` is evaluated at ``t1 = exp(i pi k / 16)``, ``k = 0..15``, so ``G`` at the 16th
    roots of unity, and interpolated by FFT. The coefficients of degree 9-15 and the imaginary
    parts are zero in exact arithmetic and measure the noise (all 16 values are computed,
    not half of them and their conjugates: the 16 noise samples then bound the error of the
    coefficients within a factor of about 2, 7 samples only within 5 or more). Sets with
    values that are not finite get ratio 0.
    """
    n = _COUNT_SAMPLES
    m1 = _COUNT_POWERS
    a = m1 @ chains.k12  # (N, n, 3)
    g = m1 @ np.swapaxes(chains.k31, -1, -2)
    values = resultant(chains.k23, a, g)
    finite = np.logical_and.reduce(np.isfinite(values), axis=1)
    values = np.where(finite[:, None], values, 0.0)
    coefficients = np.fft.fft(values, axis=1) / n
    low = coefficients[:, : _COUNT_DEGREE + 1]
    noise = np.maximum(
        np.abs(coefficients[:, _COUNT_DEGREE + 1 :]).max(axis=1),
        np.abs(low.imag).max(axis=1),
    )
    signal = np.abs(low.real).max(axis=1)
    tiny = float(np.finfo(np.float64).tiny)
    snr = np.where(finite & (signal > tiny), signal / np.maximum(noise, tiny), 0.0)
    return np.array(low.real), snr


#: ``(1, t1, t1^2)`` at the samples ``t1 = exp(i pi k / 16)`` of :func:`_even_eliminant`.
_COUNT_T = np.exp(1j * np.pi * np.arange(_COUNT_SAMPLES) / _COUNT_SAMPLES)
_COUNT_POWERS = np.stack([np.ones_like(_COUNT_T), _COUNT_T, _COUNT_T * _COUNT_T], axis=-1)


def _certified_roots(g: FloatArray, snr: FloatArray) -> tuple[ComplexArray, FloatArray, BoolArray]:
    """The eight roots of each ``G`` (N, 9) (companion eigenvalues), the radii of their
    inclusion discs and whether the number of positive real roots is certain.

    The coefficients of the exact ``G`` are taken to lie within ``eta max|g|`` of those
    computed, ``eta = _ROOT_NOISE_SAFETY / snr + _ROOT_NOISE_FLOOR``. For any such polynomial
    ``H`` and the computed roots ``z_i`` (distinct), Lagrange interpolation gives
    ``H(x) / h_8 = prod_j (x - z_j) + sum_i W_i prod_{j != i} (x - z_j)``,
    ``W_i = H(z_i) / (h_8 prod_{j != i} (z_i - z_j))``: the characteristic polynomial of
    ``diag(z) - W 1^T``. By Gerschgorin's theorem its roots lie in the discs
    ``|x - z_i + W_i| <= 7 |W_i|``, inside ``|x - z_i| <= 8 |W_i|``, and a disc disjoint
    from the others holds exactly one. ``|W_i| <= w_i = (|G(z_i)| + eta max|g| sum_k
    |z_i|^k) / ((|g_8| - eta max|g|) prod_{j != i} |z_i - z_j|)`` for every such ``H``. The
    count is certain when the disc of radius ``_ROOT_DISC * 8 w_i`` of each positive real
    ``z_i`` is disjoint from all the others and from 0 (it then holds exactly one root, real,
    as the disc is symmetric about the real axis and ``H`` real, and positive) and the disc of
    every other ``z_i`` misses the half-line ``[0, inf)``.
    """
    g = kernels.plain(g, g.shape)
    companion, ok, slack, lead = kernels.companion_matrices(
        g,
        kernels.plain(snr, snr.shape),
        _ROOT_NOISE_SAFETY,
        _ROOT_NOISE_FLOOR,
    )
    u = np.linalg.eigvals(companion).astype(np.complex128)
    radius, certain = kernels.root_discs(g, u, slack, lead, _ROOT_DISC)
    ok &= certain
    return u, radius, ok


def _count_candidates(
    chains: JointChains, cand: NDArray[np.intp], phi1: FloatArray
) -> tuple[FloatArray, BoolArray]:
    """Joint triples (mm), shape (M, 3, 3), for roots ``phi1`` (M,) of length sets ``cand``
    (indices into ``chains``): ``theta2``, ``theta3`` from ``F12 = 0``, ``F31 = 0`` (as in
    :func:`reconstruct`, the clipped double root where a discriminant is just negative), the
    branch pair with the least ``|F23|``; and whether that is at most ``_COUNT_F23``."""
    w1 = trig_rows(phi1)
    row = np.einsum("mi,mij->mj", w1, chains.m12[cand])
    theta2, _ = solve_trig(row[:, 0], row[:, 1], row[:, 2])
    col = np.einsum("mji,mi->mj", chains.m31[cand], w1)
    theta3, _ = solve_trig(col[:, 0], col[:, 1], col[:, 2])
    w2 = trig_rows(theta2)
    w3 = trig_rows(theta3)
    f23 = np.abs(np.einsum("mai,mij,mbj->mab", w2, chains.m23[cand], w3)).reshape(-1, 4)
    best = np.argmin(f23, axis=1)
    take = np.arange(cand.size)
    good = f23[take, best] <= _COUNT_F23
    angles = np.empty((cand.size, 3))
    angles[:, 0] = phi1
    angles[:, 1] = theta2[take, best // 2]
    angles[:, 2] = theta3[take, best % 2]
    c, s = np.cos(angles)[..., None], np.sin(angles)[..., None]
    e1, e2 = chains.bases[:, :, 0], chains.bases[:, :, 1]  # (3, 3): joint j, xyz
    local = chains.centres[cand] + chains.radii[cand][..., None] * (c * e1 + s * e2)
    world: FloatArray = chains.scale[cand][:, None, None] * local
    return world, good


def _well_conditioned(frame: Frame, p: FloatArray, r: FloatArray) -> BoolArray:
    """Whether the dimensionless Jacobian at each pose has condition number at most
    ``_COUNT_CONDITION``: first by ``s_min / s_max >= |det J| / |J|_F^6``, then exactly
    (:func:`forward.condition_numbers_of`) where that does not tell."""
    j = dimensionless_jacobian(frame, p, r)
    frobenius = (j * j).sum(axis=(-1, -2))
    good: BoolArray = np.asarray(np.abs(determinants_of(j)) >= frobenius**3 / _COUNT_CONDITION)
    unsure = np.nonzero(~good)[0]
    if unsure.size:
        good[unsure] = condition_numbers_of(j[unsure]) <= _COUNT_CONDITION
    return good
