"""All real assembly modes of a 3-3 fixator: every pose of the distal ring for six strut lengths.

The paper (Section 3) takes the direct kinematics from its ref. [6] and says that for a set of
strut lengths "there are sixteen different positions of the points B1, B2, B3". Sixteen is the
number of complex solutions (the degree of the eliminant below); the number of real ones, the
poses a fixator can actually be assembled in, is what this module finds (NOTES.md, typo
item 8).

Geometry (paper eqs 19-29)
--------------------------
The proximal joints ``A1, A2, A3`` (eqs 24-26) lie in the base plane ``z = 0`` of ``Gxyz``; the
distal joints ``B1, B2, B3`` sit on the distal ring at ``G1B_j`` (eqs 19-21), forming the distal
triangle with sides ``b1 = B2B3``, ``b2 = B3B1``, ``b3 = B1B2`` (eqs 22-23). Eq 29 joins them by
the struts ``L1 = A1B1, L2 = A2B1, L3 = A2B2, L4 = A3B2, L5 = A3B3, L6 = A1B3``.

Two struts meet at each distal joint, so ``B_j`` hinges about a base edge:

* ``B1`` about ``A1A2`` (``L1, L2``), ``B2`` about ``A2A3`` (``L3, L4``), ``B3`` about ``A3A1``
  (``L5, L6``).

With the edge ``A_p A_q`` of length ``d``, unit vector ``e = (A_q - A_p) / d``, and struts
``L_a = |B_j A_p|``, ``L_b = |B_j A_q|``, the joint runs on the circle with centre
``C_j = A_p + x_j e``, ``x_j = (L_a^2 - L_b^2 + d^2) / (2 d)``, radius
``rho_j = sqrt(L_a^2 - x_j^2)``, in the plane normal to ``e``::

    B_j(theta_j) = C_j + rho_j (cos theta_j E1_j + sin theta_j E2_j),

where ``(E1_j, E2_j)`` is the outward in-plane normal of the edge and ``k``, both turned about
``e`` by a fixed irrational offset ``omega_j`` (``_THETA_OFFSETS_RAD``) so that no solution of a
symmetric frame sits at ``theta_j = pi`` (``t_j = infinity``). The struts cannot meet when
``|L_a - L_b| >= d`` or ``L_a + L_b <= d`` (``rho_j^2 <= 0``): :class:`UnreachableLengthsError`.

The distal triangle closes the chain. Each side is one distance constraint, bilinear in
``(cos theta_i, sin theta_i, 1)`` and ``(cos theta_j, sin theta_j, 1)``::

    F_ij = |B_i - B_j|^2 - b^2 = [c_i, s_i, 1] M_ij [c_j, s_j, 1]^T,
    M_ij[:2, :2] = -2 rho_i rho_j E_i^T E_j,   M_ij[:2, 2] = 2 rho_i E_i^T D,
    M_ij[2, :2] = -2 rho_j E_j^T D,            M_ij[2, 2] = |D|^2 + rho_i^2 + rho_j^2 - b^2,

``D = C_i - C_j``, ``E_j = [E1_j E2_j]``; ``b = b3`` for ``(1, 2)``, ``b1`` for ``(2, 3)``,
``b2`` for ``(3, 1)``. With ``t = tan(theta / 2)``, ``(1 + t^2)(c, s, 1) = (1 - t^2, 2t, 1 + t^2)``
and ``P_ij(t_i, t_j) = (1 + t_i^2)(1 + t_j^2) F_ij`` is biquadratic: P12(t1, t2), P23(t2, t3),
P31(t3, t1).

Elimination
-----------
``R13(t1, t3) = Res_t2(P12, P23)`` (Bezout's formula for two quadratics,
``(a2 b0 - a0 b2)^2 - (a2 b1 - a1 b2)(a1 b0 - a0 b1)``) has degree 4 in ``t1`` and in ``t3``;
``E(t1) = Res_t3(R13, P31)`` (6x6 Sylvester determinant) has degree ``2 * 4 + 4 * 2 = 16`` in
``t1``. It is built by evaluation and interpolation: ``E`` is evaluated on the 32 roots of
unity and its coefficients are the FFT of the values; those of degree 17-31 must come out at
rounding level, which checks the construction. The real roots are taken two ways, and the
union kept: the nearly real eigenvalues of the companion matrix of the coefficients, and the
sign changes of ``E(t1) / (1 + t1^2)^8``, evaluated directly (the same resultants with
``(cos theta1, sin theta1, 1)`` in place of ``(1 - t1^2, 2 t1, 1 + t1^2)``) on a grid of
``theta1`` round the circle, cells where it comes close to zero without changing sign being
subdivided (close pairs of roots). The direct scan keeps its accuracy where the monomial
coefficients lose it (clusters of roots, roots far from ``|t1| = 1``, i.e. ``B1`` near
``theta1 = pi`` where the ring lies almost in the base plane). Every real root ``t1`` gives
``B1``; ``B2`` and ``B3`` follow from ``F12 = 0`` and ``F31 = 0``, each linear in
``(cos, sin)`` of the unknown angle (two solutions each); the pairs satisfying ``F23 = 0`` are
kept, the pose is the least-squares (Kabsch) fit of the distal triangle to ``B1, B2, B3`` and
Newton (:func:`forward.solve_poses`) polishes it to 1e-10 mm. Poses closer than
``DUPLICATE_TOLERANCE_MM`` (every distal joint) are one mode.

The neutral trap (NOTES.md)
---------------------------
With equal equilateral rings, parallel and turned by 60 deg, ``L1 = L4, L2 = L5, L3 = L6``: the
struts and ring sides are the edges of a Bricard flexible octahedron and ``E(t1)`` vanishes
identically. This is detected from the coefficients themselves: those of degree 17-31 and
the imaginary parts are zero in exact arithmetic, so they measure the rounding noise of the
construction (machine epsilon times the size of the terms that formed ``E``); when the largest
coefficient is within ``DEGENERATE_SNR`` of that noise, ``E`` counts as identically zero
(``eliminant_degenerate = True``). The modes are then found by a 1-D sweep: ``theta1`` on a
fine grid, on each of the four branches ``(theta2 +-, theta3 +-)`` solving ``F12 = 0`` and
``F31 = 0`` exactly, the residual ``F23``; its sign changes (and close pairs of them, as
above) are refined by subdivision and polished by Newton. An interval on which ``F23`` stays
at rounding level is the one-parameter family of modes (``continuum = True``); it is not
returned (poses Newton reaches on it are recognised by the null vector of their Jacobian and
dropped), the isolated modes, the fixator's own pose among them, are. The sweep also backs up
the eliminant when that is nearly degenerate (signal-to-noise below ``NEAR_DEGENERATE_SNR``),
where its roots are ill conditioned; the union of both is returned then.

Counting modes in a batch
-------------------------
:func:`assembly_mode_counts` returns ``assembly_modes(frame, lengths).count`` for many length
sets at once (every step of a correction), mirror images included like the count itself. It
certifies each count from one eliminant per set, all sets together (numpy arrays with a
leading set axis), and hands a set to :func:`assembly_modes` only where it cannot:

* Without an angle offset on the first circle, the mirror image through the base plane maps
  ``t1`` to ``-t1``, so ``E(t1) = G(t1^2)`` with ``G`` of degree 8. ``G`` is interpolated on
  the 16th roots of unity (``E`` at ``t1 = exp(i pi k / 16)``, 16 Sylvester determinants a
  set); its coefficients of degree 9-15 and the imaginary parts measure the noise, as above.
  A signal-to-noise ratio below ``NEAR_DEGENERATE_SNR`` (where :func:`assembly_modes` would
  run the sweep) means fallback.
* The eight roots of ``G`` are the eigenvalues of stacked 8x8 companion matrices. Inclusion
  discs (Gerschgorin's theorem for a matrix with characteristic polynomial ``G``: radius
  ``8 |W_i|``, ``W_i`` the Weierstrass correction, bounded for every polynomial within 100
  times the measured noise of the computed one, :func:`_certified_roots`) certify the number
  of positive real roots: each positive real root's disc disjoint from the others and from 0
  (so that it holds exactly one root, real and positive), every other disc clear of
  ``[0, inf)``. Otherwise (near-double roots, a root with ``B1`` near the base plane whose
  ``u1`` is far from the unit circle): fallback.
* A positive root ``u1`` is the pair of modes ``phi1 = +-2 atan(sqrt(u1))``. The one with
  ``phi1 > 0`` is reconstructed (``theta2``, ``theta3`` as in :func:`_reconstruct`) and
  polished by Newton (one :func:`forward.solve_poses` call for all sets); it must converge,
  its own ``u1`` must lie in the disc of the root it came from, its dimensionless Jacobian
  have condition number at most ``_COUNT_CONDITION`` (so that no continuum test of
  :func:`assembly_modes` can drop it, and Newton's pose error is far below
  ``DUPLICATE_TOLERANCE_MM``), and ``B1`` of any two modes (mirror images included) must be
  ``_COUNT_DISTINCT`` of the scale apart. Otherwise: fallback.

The count is then twice the number of positive roots. In practice the fallback is taken by the
Bricard configuration and sets very near it (signal-to-noise below ``NEAR_DEGENERATE_SNR``),
by symmetric frames with multiple roots, by near-double modes and by sets no pose has
(:func:`assembly_modes` raises there); for ordinary fixator poses it is rare.

Mirror images
-------------
The base joints are coplanar, so reflecting a mode through ``z = 0`` (``p -> S p``,
``R -> S R S``, ``S = diag(1, 1, -1)``) gives another mode: the count is even. Only the modes
with the distal ring above the base (``z > 0``) are physical fixator poses; all are returned.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from gsfixator_core.errors import InvalidInputError, UnreachableLengthsError
from gsfixator_core.forward import (
    _cross,
    condition_numbers_of,
    dimensionless_jacobian,
    jacobian,
    solve_poses,
)
from gsfixator_core.frame import Frame
from gsfixator_core.rotation import FloatArray, exp_so3

InexactArray = NDArray[np.inexact[Any]]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]
ComplexArray = NDArray[np.complex128]

#: Modes whose distal joints all lie within this of each other are one mode, mm.
DUPLICATE_TOLERANCE_MM = 1e-6

#: A circle radius ``rho_j`` at or below this means the two struts cannot meet (they would
#: meet only on the line through their proximal joints), mm.
MIN_CIRCLE_RADIUS_MM = 1e-3

#: Offsets ``omega_j`` of the angle origins on the three circles, rad (not rational multiples
#: of pi, so that no root of a symmetric frame sits at ``t = tan(theta / 2) = infinity``).
_THETA_OFFSETS_RAD = (np.sqrt(2.0) - 1.0, (np.sqrt(5.0) - 1.0) / 2.0, np.sqrt(3.0) - 1.5)

#: Number of points on the unit circle where the eliminant is evaluated (> 16).
_SAMPLES = 32
_DEGREE = 16

#: Signal-to-noise ratio of the eliminant's coefficients below which it counts as
#: identically zero (see :func:`_eliminant`; ~1 in the Bricard configuration, 1e11-1e15 for
#: random frames, strongly scalene and tilted ones included).
DEGENERATE_SNR = 1e4
#: Below this the eliminant's roots may be ill conditioned: the sweep is run as well.
NEAR_DEGENERATE_SNR = 1e11

#: A companion-matrix root ``t1`` counts as nearly real when ``|Im t1| / (1 + |t1|^2)`` (half
#: the imaginary part of ``theta1``, to first order) is at most this.
_NEAR_REAL = 2e-2
#: Grid of the direct scan of the eliminant in theta1.
_SCAN_POINTS = 1024
#: Grid of the 1-D sweep in theta1, and the fewest samples in one window of it.
_SWEEP_POINTS = 4096
_WINDOW_POINTS = 65
#: Subdivision of a bracketing cell (points per level, levels).
_SUBDIVISION = 16
_LEVELS = 3
#: ``|F23|`` (scale squared) at or below which a local minimum of the sweep residual is a
#: Newton start even without a sign change (a tangential root).
_TANGENT_RESIDUAL = 1e-6
#: ``|F23|`` (scale squared) at or below which a sample lies on a continuum of modes, how many
#: consecutive samples make one and how much of theta1 (rad) they span at least.
_CONTINUUM_RESIDUAL = 1e-9
_CONTINUUM_RUN = 4
_CONTINUUM_MIN_SPAN_RAD = 1e-3
#: A mode whose Jacobian's smallest singular value is below this fraction of the largest is
#: tested for lying on a continuum, by displacing it this fraction of the frame size along
#: the null vector.
_CONTINUUM_SINGULAR = 1e-6
_CONTINUUM_STEP = 1e-3

#: ``|F23|`` (scale squared) up to which a branch pair (theta2, theta3) reconstructed from a
#: root theta1 is a candidate (with any pair within 10x of the best).
_RECONSTRUCTION_RESIDUAL = 1e-3
#: Candidates whose reconstructed pose misses the lengths by more than this fraction of the
#: frame scale are not handed to Newton.
_CANDIDATE_RELATIVE_RESIDUAL = 0.05

#: Newton iterations allowed to a batch of starts before the starts are polished one by one
#: with the full ``forward.MAX_ITERATIONS`` (see :func:`_newton`).
_QUICK_ITERATIONS = 12

#: The batched count (:func:`assembly_mode_counts`): angle offsets (none on the first circle,
#: so that the mirror image through the base plane is ``t1 -> -t1``), samples of the
#: eliminant ``G(u) = E(sqrt u)`` on the unit circle (> 8) and its degree.
_COUNT_OFFSETS_RAD = (0.0, _THETA_OFFSETS_RAD[1], _THETA_OFFSETS_RAD[2])
_COUNT_SAMPLES = 16
_COUNT_DEGREE = 8
#: Length sets handled in one batch (bounds the memory, ~10 kB a set).
_COUNT_CHUNK = 2048
#: Relative error of the coefficients of ``G`` assumed when the roots are certified
#: (:func:`_certified_roots`): ``_ROOT_NOISE_SAFETY / snr + _ROOT_NOISE_FLOOR``, and the factor
#: on the radii of the inclusion discs.
_ROOT_NOISE_SAFETY = 100.0
_ROOT_NOISE_FLOOR = 1e-14
_ROOT_DISC = 2.0
#: ``|F23|`` (scale squared) up to which a reconstructed start is handed to Newton; the slack
#: (relative) on a polished mode's ``u1`` lying in its root's inclusion disc; the largest
#: condition number of a mode's dimensionless Jacobian (``_on_continuum`` looks at none below
#: ``1 / _CONTINUUM_SINGULAR``); the least distance (fraction of the scale) between two modes.
_COUNT_F23 = 1e-2
_COUNT_ROOT_TOLERANCE = 1e-9
_COUNT_CONDITION = 1e5
_COUNT_DISTINCT = 1e-4

# (1 + t^2) (c, s, 1) = T @ (1, t, t^2).
_T = np.array([[1.0, 0.0, -1.0], [0.0, 2.0, 0.0], [1.0, 0.0, 1.0]])


@dataclass(frozen=True, eq=False)
class AssemblyModes:
    """The real assembly modes of a 3-3 frame for one set of strut lengths.

    Attributes
    ----------
    position_mm : ndarray, shape (k, 3)
        ``GG1`` of each mode, mm, sorted by z, then x, then y (ascending); each mode's mirror
        image through ``z = 0`` is also in the list.
    rotation : ndarray, shape (k, 3, 3)
        ``[e_u e_v e_w]`` of each mode.
    continuum : bool
        A one-parameter family of modes exists (the Bricard configuration of NOTES.md); its
        poses are not in the list, only the isolated modes.
    eliminant_degenerate : bool
        The degree-16 eliminant vanished identically (to rounding), so the modes came from
        the 1-D sweep.
    """

    position_mm: FloatArray
    rotation: FloatArray
    continuum: bool
    eliminant_degenerate: bool

    @property
    def count(self) -> int:
        """Number of isolated real modes returned."""
        return int(self.position_mm.shape[0])


@dataclass(frozen=True)
class _Chain:
    """The three circles of the distal joints and the three triangle constraints, in units
    of ``scale`` (all lengths divided by it).

    ``centres[j]``, ``radii[j]``, ``bases[j] = [E1_j E2_j]`` (3x2) describe the circle of
    ``B_{j+1}``; ``m12, m23, m31`` are the matrices ``M_ij`` of the module docstring and
    ``k12, k23, k31 = T^T M_ij T`` the coefficients of ``P_ij`` in monomials ``t_i^a t_j^b``.
    """

    scale: float
    centres: FloatArray
    radii: FloatArray
    bases: FloatArray
    m12: FloatArray
    m23: FloatArray
    m31: FloatArray
    k12: FloatArray
    k23: FloatArray
    k31: FloatArray


@dataclass(frozen=True)
class _Chains:
    """:class:`_Chain` for N length sets: the same fields with a leading axis N (``bases``,
    which depend on the frame only, without), and ``valid``: the two struts of every distal
    joint meet (where false, the other entries are finite but meaningless)."""

    scale: FloatArray
    centres: FloatArray
    radii: FloatArray
    bases: FloatArray
    m12: FloatArray
    m23: FloatArray
    m31: FloatArray
    k12: FloatArray
    k23: FloatArray
    k31: FloatArray
    valid: BoolArray

    def take(self, index: NDArray[np.intp]) -> _Chains:
        """The length sets ``index`` only."""
        return _Chains(
            self.scale[index],
            self.centres[index],
            self.radii[index],
            self.bases,
            self.m12[index],
            self.m23[index],
            self.m31[index],
            self.k12[index],
            self.k23[index],
            self.k31[index],
            self.valid[index],
        )

    def one(self, i: int) -> _Chain:
        """Length set ``i`` as a :class:`_Chain`."""
        return _Chain(
            float(self.scale[i]),
            self.centres[i],
            self.radii[i],
            self.bases,
            self.m12[i],
            self.m23[i],
            self.m31[i],
            self.k12[i],
            self.k23[i],
            self.k31[i],
        )


def assembly_modes(frame: Frame, lengths_mm: ArrayLike) -> AssemblyModes:
    """Every real assembly mode of a 3-3 frame for six strut lengths.

    Parameters
    ----------
    frame : Frame
        A 3-3 frame (:meth:`Frame.from_triangles`).
    lengths_mm : array_like, shape (6,)
        ``L1..L6`` joint to joint (eq 29), mm.

    Returns
    -------
    AssemblyModes
        The isolated modes, each polished by Newton to 1e-10 mm, duplicates removed, mirror
        images (``z < 0``) included.

    Raises
    ------
    InvalidInputError
        A 6-6 frame (``field="frame"``), or lengths that are not six positive finite numbers
        (``field="strut_lengths_mm"``).
    UnreachableLengthsError
        Two struts of one distal joint cannot meet (``|L_a - L_b| >= |A_p A_q|`` or
        ``L_a + L_b <= |A_p A_q|``), or the distal triangle fits the three joint circles
        nowhere (no mode at all and no continuum).
    """
    _check_frame(frame)
    lengths = np.asarray(lengths_mm, dtype=np.float64)
    if lengths.shape != (6,) or not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
        raise InvalidInputError(
            "six positive, finite strut lengths are needed", field="strut_lengths_mm"
        )
    chain = _build_chain(frame, lengths)

    coefficients, snr = _eliminant(chain)
    degenerate = snr < DEGENERATE_SNR
    candidates: list[FloatArray] = []
    continuum = False
    if not degenerate:
        theta1 = np.concatenate([_polynomial_roots(coefficients), _scan_roots(chain)])
        candidates.extend(_reconstruct(chain, theta1))
    if snr < NEAR_DEGENERATE_SNR:
        swept, continuum = _sweep(chain)
        candidates.extend(swept)

    position, rotation = _polish(frame, lengths, chain, candidates, continuum)
    if position.shape[0] == 0 and not continuum:
        raise UnreachableLengthsError(
            "no pose of the frame has these strut lengths: the distal triangle (sides "
            + ", ".join(f"{s:.6g}" for s in _distal_sides_mm(frame))
            + " mm) fits the three circles its joints can move on nowhere",
            field="strut_lengths_mm",
        )
    return AssemblyModes(position, rotation, continuum, degenerate)


def _check_frame(frame: Frame) -> None:
    if not frame.is_3_3:
        raise InvalidInputError(
            "assembly modes are enumerated for the 3-3 (triangle) frame only; this frame has "
            "six distinct joints on a ring",
            field="frame",
        )


# ---------------------------------------------------------------------------------------------
# Geometry


def _distal_sides_mm(frame: Frame) -> FloatArray:
    """``(b1, b2, b3) = (B2B3, B3B1, B1B2)`` from the distal joints (eqs 22-23)."""
    b = frame.distal_joints_mm
    return np.array(
        [
            np.linalg.norm(b[1] - b[2]),
            np.linalg.norm(b[2] - b[0]),
            np.linalg.norm(b[0] - b[1]),
        ]
    )


def _circle_struts(frame: Frame) -> list[tuple[int, int, int, int]]:
    """For each distal joint ``B_j``: its struts ``(ka, kb)`` and their proximal joints
    ``(p, q)`` (the hinge edge ``A_p A_q``)."""
    out = []
    for j in range(3):
        ka, kb = (k for k in range(6) if frame.strut_distal_index[k] == j)
        out.append((ka, kb, frame.strut_proximal_index[ka], frame.strut_proximal_index[kb]))
    return out


def _chains(frame: Frame, lengths: FloatArray, offsets: tuple[float, float, float]) -> _Chains:
    """The joint circles and ``M_ij`` of :class:`_Chain` for N length sets (N, 6) at once,
    with the angle offsets ``omega_j`` given; sets where two struts cannot meet are marked
    invalid (their entries are finite but meaningless)."""
    prox = frame.proximal_joints_mm
    sides = _distal_sides_mm(frame)
    ka, kb, ip, iq = (list(c) for c in zip(*_circle_struts(frame), strict=True))
    scale = np.maximum(lengths.max(axis=1), max(sides.max(), np.abs(prox).max()))
    # Frame only: hinge edges A_p A_q (unit e, length d) and the bases (E1_j, E2_j).
    edge = prox[iq] - prox[ip]
    d = np.sqrt((edge * edge).sum(axis=1))
    e = edge / d[:, None]
    normal = np.zeros((3, 3))  # e x k: outward in-plane normal of a counter-clockwise triangle
    normal[:, 0], normal[:, 1] = e[:, 1], -e[:, 0]
    normal /= np.sqrt((normal * normal).sum(axis=1))[:, None]
    cos_w, sin_w = np.cos(offsets)[:, None], np.sin(offsets)[:, None]
    k_hat = np.array([0.0, 0.0, 1.0])
    bases = np.stack([cos_w * normal + sin_w * k_hat, -sin_w * normal + cos_w * k_hat], axis=-1)
    # Per set: circle centres and radii (units of the scale).
    la, lb = lengths[:, ka], lengths[:, kb]
    x = (la * la - lb * lb + d * d) / (2.0 * d)
    rho2 = la * la - x * x
    ok = (la + lb > d) & (np.abs(la - lb) < d) & (rho2 > MIN_CIRCLE_RADIUS_MM**2)
    centres = (prox[ip] + x[..., None] * e) / scale[:, None, None]
    radii = np.sqrt(np.where(ok, rho2, 1.0)) / scale[:, None]
    # M_12, M_23, M_31 together: pairs (i, j) = (0, 1), (1, 2), (2, 0), sides b3, b1, b2.
    i, j = [0, 1, 2], [1, 2, 0]
    side = sides[[2, 0, 1]] / scale[:, None]
    dd = centres[:, i] - centres[:, j]  # (N, 3 pairs, 3)
    ri, rj = radii[:, i], radii[:, j]
    m = np.empty((lengths.shape[0], 3, 3, 3))
    m[..., :2, :2] = (-2.0 * ri * rj)[..., None, None] * np.einsum(
        "kai,kaj->kij", bases[i], bases[j]
    )
    m[..., :2, 2] = 2.0 * ri[..., None] * np.einsum("nka,kai->nki", dd, bases[i])
    m[..., 2, :2] = -2.0 * rj[..., None] * np.einsum("nka,kai->nki", dd, bases[j])
    m[..., 2, 2] = (dd * dd).sum(axis=-1) + ri**2 + rj**2 - side**2
    k = _T.T @ m @ _T
    return _Chains(
        scale,
        centres,
        radii,
        bases,
        m[:, 0],
        m[:, 1],
        m[:, 2],
        k[:, 0],
        k[:, 1],
        k[:, 2],
        ok.all(axis=1),
    )


def _build_chain(frame: Frame, lengths: FloatArray) -> _Chain:
    """The joint circles (centre ``C_j``, radius ``rho_j``, basis ``E_j``) and ``M_ij``."""
    chains = _chains(frame, lengths[None, :], _THETA_OFFSETS_RAD)
    if not chains.valid[0]:
        prox = frame.proximal_joints_mm
        for j, (ka, kb, p, q) in enumerate(_circle_struts(frame)):
            la, lb = float(lengths[ka]), float(lengths[kb])
            d = float(np.linalg.norm(prox[q] - prox[p]))
            x = (la * la - lb * lb + d * d) / (2.0 * d)
            rho2 = la * la - x * x
            if not (la + lb > d and abs(la - lb) < d) or rho2 <= MIN_CIRCLE_RADIUS_MM**2:
                raise UnreachableLengthsError(
                    f"struts L{ka + 1} = {la:.6g} mm and L{kb + 1} = {lb:.6g} mm cannot meet "
                    f"at distal joint B{j + 1}: their proximal joints A{p + 1} and A{q + 1} "
                    f"are {d:.6g} mm apart, and two struts meet (off the line through their "
                    f"joints) only if |L{ka + 1} - L{kb + 1}| ({abs(la - lb):.6g} mm) < "
                    f"{d:.6g} mm < L{ka + 1} + L{kb + 1} ({la + lb:.6g} mm)",
                    field="strut_lengths_mm",
                    values={
                        f"L{ka + 1}_mm": la,
                        f"L{kb + 1}_mm": lb,
                        f"A{p + 1}A{q + 1}_mm": d,
                    },
                )
    return chains.one(0)


def _joints(chain: _Chain, j: int, theta: FloatArray) -> FloatArray:
    """``B_j(theta)`` in units of the scale, shape (..., 3)."""
    c, s = np.cos(theta), np.sin(theta)
    e1, e2 = chain.bases[j][:, 0], chain.bases[j][:, 1]
    out: FloatArray = chain.centres[j] + chain.radii[j] * (c[..., None] * e1 + s[..., None] * e2)
    return out


# ---------------------------------------------------------------------------------------------
# The eliminant


# Products of quadratics: (a outer b) flattened @ _CONV gives the 5 coefficients (ascending).
_CONV = np.zeros((9, 5))
for _i in range(3):
    for _j in range(3):
        _CONV[3 * _i + _j, _i + _j] = 1.0
# The 6x6 Sylvester matrix of a quartic f and a quadratic g (ascending coefficients
# [f0..f4, g0..g2]), flattened: [f, g] @ _SYLVESTER. Rows 0-1: f (descending) shifted; rows
# 2-5: g (descending) shifted.
_SYLVESTER = np.zeros((8, 36))
for _i in range(2):
    for _k in range(5):
        _SYLVESTER[4 - _k, 6 * _i + _i + _k] = 1.0
for _i in range(4):
    for _k in range(3):
        _SYLVESTER[5 + 2 - _k, 6 * (2 + _i) + _i + _k] = 1.0


def _resultant(k23: FloatArray, a: InexactArray, g: InexactArray) -> InexactArray:
    """``Res_t3(Res_t2(P12, P23), P31)`` for batches of fixed ``t1``, shape (...).

    ``a[..., k]`` is the coefficient of ``t2^k`` in ``P12`` and ``g[..., k]`` that of ``t3^k``
    in ``P31`` at each ``t1``; ``k23`` (broadcast against ``a[..., None]``) holds ``P23``'s,
    ``k23[..., i, j]`` of ``t2^i t3^j``. ``R13`` comes from Bezout's formula as a quartic in
    ``t3``, then the 6x6 Sylvester determinant with the quadratic ``P31``.
    """
    b0, b1, b2 = k23[..., 0, :], k23[..., 1, :], k23[..., 2, :]
    a0, a1, a2 = a[..., 0, None], a[..., 1, None], a[..., 2, None]
    p = a2 * b0 - a0 * b2
    q = a2 * b1 - a1 * b2
    r = a1 * b0 - a0 * b1
    outer = p[..., :, None] * p[..., None, :] - q[..., :, None] * r[..., None, :]
    r13 = outer.reshape(outer.shape[:-2] + (9,)) @ _CONV  # R13 at t1, ascending in t3
    coefficients = np.empty(r13.shape[:-1] + (8,), dtype=np.result_type(r13, g))
    coefficients[..., :5] = r13
    coefficients[..., 5:] = g
    sylvester = (coefficients @ _SYLVESTER).reshape(r13.shape[:-1] + (6, 6))
    values: InexactArray = np.linalg.det(sylvester)
    return values


def _eliminant(chain: _Chain) -> tuple[FloatArray, float]:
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
    values = _resultant(chain.k23, m1 @ chain.k12, m1 @ chain.k31.T)
    if not np.all(np.isfinite(values)):
        return np.zeros(_DEGREE + 1), 0.0
    coefficients = np.fft.fft(values) / n
    low = coefficients[: _DEGREE + 1]
    noise = max(float(np.max(np.abs(coefficients[_DEGREE + 1 :]))), float(np.max(np.abs(low.imag))))
    signal = float(np.max(np.abs(low.real)))
    tiny = float(np.finfo(np.float64).tiny)
    snr = signal / max(noise, tiny) if signal > tiny else 0.0
    return np.array(low.real), snr


def _eliminant_on_circle(chain: _Chain, theta1: FloatArray) -> FloatArray:
    """``E(t1) / (1 + t1^2)^8`` at real ``t1 = tan(theta1 / 2)``, evaluated directly, (n,).

    ``P12 / (1 + t1^2)`` and ``P31 / (1 + t1^2)`` have ``(cos theta1, sin theta1, 1)`` in place
    of ``(1 - t1^2, 2 t1, 1 + t1^2)``; ``E`` is of degree 2 in ``R13`` (itself of degree 2 in
    ``P12``) and 4 in ``P31``, hence the power 8. A smooth, bounded, periodic function with
    the real roots of ``E`` as zeros.
    """
    w1 = _trig_rows(theta1)
    a = w1 @ chain.m12 @ _T  # coefficients of t2^k
    g = w1 @ (_T.T @ chain.m31).T  # coefficients of t3^k
    return np.asarray(_resultant(chain.k23, a, g).real)


def _polynomial_roots(coefficients: FloatArray) -> FloatArray:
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


def _scan_roots(chain: _Chain) -> FloatArray:
    """``theta1`` of the real roots of ``E``, from its direct evaluation round the circle."""
    n = _SCAN_POINTS
    x = -np.pi + 2.0 * np.pi * np.arange(n + 1) / n  # closed: x[n] = x[0] + 2 pi
    y = _eliminant_on_circle(chain, x)
    if not np.all(np.isfinite(y)):
        return np.zeros(0)
    scale = float(np.max(np.abs(y)))
    if scale == 0.0:
        return np.zeros(0)
    return _bracketed_roots(
        lambda t: _eliminant_on_circle(chain, t), x, y, np.ones(n + 1, dtype=bool), 1e-9 * scale
    )


def _bracketed_roots(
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


# ---------------------------------------------------------------------------------------------
# Branches: theta2, theta3 from theta1 through F12 = 0 and F31 = 0


def _trig_rows(x: FloatArray) -> FloatArray:
    """``(cos x, sin x, 1)``, shape (..., 3)."""
    # Filled in place: np.stack costs more than the arithmetic on small arrays. The cosine
    # and sine are taken of x itself (contiguous) and copied, as np.stack does.
    out = np.empty(np.shape(x) + (3,))
    out[..., 0] = np.cos(x)
    out[..., 1] = np.sin(x)
    out[..., 2] = 1.0
    return out


def _solve_trig(
    alpha: FloatArray, beta: FloatArray, gamma: FloatArray
) -> tuple[FloatArray, BoolArray]:
    """Both solutions of ``alpha cos x + beta sin x + gamma = 0`` and where they exist.

    Returns ``x`` of shape (..., 2) (``+`` and ``-`` branches) and the mask ``|gamma| <= h``,
    ``h = hypot(alpha, beta)``; where the mask is false ``x`` holds the nearest point (the
    double root of the clipped equation), never NaN.
    """
    h = np.hypot(alpha, beta)
    safe = np.where(h > 0, h, 1.0)
    ratio = -gamma / safe
    valid = (h > 0) & (np.abs(ratio) <= 1.0)
    base = np.arctan2(beta, alpha)
    # minimum(maximum()) is what np.clip computes, without its Python wrapper.
    half = np.arccos(np.minimum(np.maximum(ratio, -1.0), 1.0))
    out = np.empty(base.shape + (2,))
    np.add(base, half, out=out[..., 0])
    np.subtract(base, half, out=out[..., 1])
    return out, valid


def _branches(
    chain: _Chain, theta1: FloatArray
) -> tuple[FloatArray, FloatArray, BoolArray, FloatArray]:
    """For each ``theta1``: ``theta2`` (n, 2) solving ``F12 = 0``, ``theta3`` (n, 2) solving
    ``F31 = 0``, where both exist (n, 2, 2), and ``F23`` on the four branches, shape
    (n, 2, 2) (index ``[i2, i3]``), ``F23 = |B2 - B3|^2 - b1^2`` in units of the scale
    squared."""
    w1 = _trig_rows(theta1)
    row = w1 @ chain.m12  # F12 = row . (c2, s2, 1)
    theta2, ok2 = _solve_trig(row[..., 0], row[..., 1], row[..., 2])
    col = w1 @ chain.m31.T  # F31 = (c3, s3, 1) . col
    theta3, ok3 = _solve_trig(col[..., 0], col[..., 1], col[..., 2])
    w2 = _trig_rows(theta2)
    w3 = _trig_rows(theta3)
    f23 = np.einsum("...ia,ab,...jb->...ij", w2, chain.m23, w3)
    valid = np.broadcast_to((ok2 & ok3)[..., None, None], f23.shape)
    return theta2, theta3, valid, f23


def _joint_triples(
    chain: _Chain, theta1: FloatArray, theta2: FloatArray, theta3: FloatArray
) -> FloatArray:
    """``(B1, B2, B3)`` in mm for angle triples, shape (n, 3, 3)."""
    return chain.scale * np.stack(
        [_joints(chain, 0, theta1), _joints(chain, 1, theta2), _joints(chain, 2, theta3)],
        axis=-2,
    )


def _reconstruct(chain: _Chain, theta1: FloatArray) -> list[FloatArray]:
    """Joint triples (mm) for roots ``theta1`` of the eliminant.

    ``theta2`` and ``theta3`` come from ``F12 = 0`` and ``F31 = 0`` (two each); the pairs with
    ``|F23|`` within ``_RECONSTRUCTION_RESIDUAL`` (or 10x of the best pair) are kept. A root
    slightly off (rounding) may leave a discriminant just negative: the double root of the
    clipped equation is used then, which is what is wanted; Newton decides.
    """
    if theta1.size == 0:
        return []
    theta2, theta3, _, f23 = _branches(chain, theta1)
    res = np.abs(f23).reshape(-1, 4)
    best = res.min(axis=1, keepdims=True)
    keep = res <= np.maximum(_RECONSTRUCTION_RESIDUAL, 10.0 * best)
    n_idx, combo = np.nonzero(keep)
    if n_idx.size == 0:
        return []
    i2, i3 = combo // 2, combo % 2
    triples = _joint_triples(chain, theta1[n_idx], theta2[n_idx, i2], theta3[n_idx, i3])
    return list(triples)


# ---------------------------------------------------------------------------------------------
# The 1-D sweep (degenerate eliminant)


def _sweep(chain: _Chain) -> tuple[list[FloatArray], bool]:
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
    samples); the roots elsewhere are bracketed and refined by :func:`_bracketed_roots`.
    """
    grid = np.linspace(-np.pi, np.pi, _SWEEP_POINTS, endpoint=False)
    out: list[FloatArray] = []
    continuum = False

    def discriminant(x: float) -> float:
        return float(_discriminants(chain, np.array([x]))[0])

    for samples in _sweep_windows(chain, grid, discriminant):
        _, _, _, f23 = _branches(chain, samples)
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
                    return _branches(chain, x)[3][:, i2, i3]

                theta1 = _bracketed_roots(branch, samples, f, ok, _TANGENT_RESIDUAL)
                if theta1.size:
                    theta2, theta3, _, _ = _branches(chain, theta1)
                    out.extend(_joint_triples(chain, theta1, theta2[:, i2], theta3[:, i3]))
    return out, continuum


def _discriminants(chain: _Chain, theta1: FloatArray) -> FloatArray:
    """``min(h2^2 - gamma2^2, h3^2 - gamma3^2)``: >= 0 where ``theta2`` and ``theta3``
    exist for ``theta1`` (``F12 = 0``, ``F31 = 0`` as ``alpha cos + beta sin + gamma = 0``)."""
    w1 = _trig_rows(theta1)
    row = w1 @ chain.m12
    col = w1 @ chain.m31.T
    d2 = row[..., 0] ** 2 + row[..., 1] ** 2 - row[..., 2] ** 2
    d3 = col[..., 0] ** 2 + col[..., 1] ** 2 - col[..., 2] ** 2
    return np.asarray(np.minimum(d2, d3))


def _sweep_windows(
    chain: _Chain, grid: FloatArray, discriminant: Callable[[float], float]
) -> list[FloatArray]:
    """Sample points of each window of ``theta1`` where both branches exist (see _sweep)."""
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


# ---------------------------------------------------------------------------------------------
# Poses


def _kabsch(distal: FloatArray, world: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Rigid ``(p, R)`` minimising ``sum_j |p + R b_j - B_j|^2``, batched: ``world`` (n, 3, 3)
    gives ``p`` (n, 3) and ``R`` (n, 3, 3), a proper rotation."""
    bc = distal.mean(axis=0)
    wc = world.mean(axis=1)
    h = np.einsum("ja,njb->nab", distal - bc, world - wc[:, None, :])
    u, _, vt = np.linalg.svd(h)
    v = np.transpose(vt, (0, 2, 1))
    d = np.sign(np.linalg.det(v @ np.transpose(u, (0, 2, 1))))
    fix = np.ones((world.shape[0], 3))
    fix[:, 2] = np.where(d == 0, 1.0, d)
    r = np.einsum("nab,nb,ncb->nac", v, fix, u)
    p = wc - np.einsum("nab,b->na", r, bc)
    return p, r


def _polish(
    frame: Frame,
    lengths: FloatArray,
    chain: _Chain,
    candidates: list[FloatArray],
    drop_continuum: bool,
) -> tuple[FloatArray, FloatArray]:
    """Newton-polished, de-duplicated, sorted poses from candidate joint triples (mm).

    With ``drop_continuum``, poses on a one-parameter family of modes are dropped
    (:func:`_on_continuum`).
    """
    empty = (np.zeros((0, 3)), np.zeros((0, 3, 3)))
    if not candidates:
        return empty
    world = np.asarray(candidates, dtype=np.float64)
    world = world[np.all(np.isfinite(world), axis=(1, 2))]
    if world.shape[0] == 0:
        return empty
    p0, r0 = _kabsch(frame.distal_joints_mm, world)
    miss = np.max(np.abs(frame.strut_lengths_mm(p0, r0) - lengths), axis=-1)
    keep = miss <= _CANDIDATE_RELATIVE_RESIDUAL * chain.scale
    p0, r0, miss = p0[keep], r0[keep], miss[keep]
    # Near-duplicate starts (several roots of one mode) need one Newton run.
    first = _distinct(frame.distal_joints_world_mm(p0, r0), np.argsort(miss))
    p_all, r_all = _newton(frame, lengths, p0[first], r0[first])
    kept = _distinct(frame.distal_joints_world_mm(p_all, r_all), np.arange(p_all.shape[0]))
    if drop_continuum:
        kept = [k for k in kept if not _on_continuum(frame, lengths, p_all[k], r_all[k])]
    p_out, r_out = p_all[kept], r_all[kept]
    order = np.lexsort(
        (np.round(p_out[:, 1], 6), np.round(p_out[:, 0], 6), np.round(p_out[:, 2], 6))
    )
    return p_out[order], r_out[order]


def _distinct(joints: FloatArray, order: NDArray[np.intp]) -> list[int]:
    """Greedy de-duplication: the indices of ``order`` whose joint triple (``joints``,
    (n, 3, 3)) is farther than ``DUPLICATE_TOLERANCE_MM`` (at some joint) from that of every
    index kept before it."""
    gap = np.max(np.linalg.norm(joints[:, None] - joints[None, :], axis=-1), axis=-1)
    far = (gap > DUPLICATE_TOLERANCE_MM).tolist()
    kept: list[int] = []
    for k in order.tolist():
        row = far[k]
        if all(row[m] for m in kept):
            kept.append(k)
    return kept


def _newton(
    frame: Frame, lengths: FloatArray, p0: FloatArray, r0: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """:func:`forward.solve_poses` from each start; the converged poses only (finite)."""
    if p0.shape[0] == 0:
        return np.zeros((0, 3)), np.zeros((0, 3, 3))
    target = np.broadcast_to(lengths, (p0.shape[0], 6))
    try:
        # The starts are independent: if all converge within _QUICK_ITERATIONS, the poses
        # are those of the full iteration; a start that does not converge would keep the
        # whole batch iterating MAX_ITERATIONS times before it raises.
        poses = solve_poses(frame, target, p0, r0, max_iterations=_QUICK_ITERATIONS, field=None)
        p_all, r_all = poses.position_mm, poses.rotation
    except UnreachableLengthsError:
        # One start did not converge: the batch raises, so retry one by one.
        ps, rs = [], []
        for k in range(p0.shape[0]):
            try:
                one = solve_poses(
                    frame, target[k : k + 1], p0[k : k + 1], r0[k : k + 1], field=None
                )
            except UnreachableLengthsError:
                continue
            ps.append(one.position_mm[0])
            rs.append(one.rotation[0])
        if not ps:
            return np.zeros((0, 3)), np.zeros((0, 3, 3))
        p_all, r_all = np.asarray(ps), np.asarray(rs)
    good = np.all(np.isfinite(p_all), axis=1) & np.all(np.isfinite(r_all), axis=(1, 2))
    return p_all[good], r_all[good]


def _on_continuum(frame: Frame, lengths: FloatArray, p: FloatArray, r: FloatArray) -> bool:
    """Whether the mode ``(p, r)`` lies on a one-parameter family of modes.

    On such a family the 6x6 Jacobian (rotation columns divided by the distal radius
    ``rho``) is singular with the family's tangent as null vector. If its smallest singular
    value is below ``_CONTINUUM_SINGULAR`` of the largest, the pose is displaced along the
    null vector by ``_CONTINUUM_STEP`` times the frame size, both ways, and pulled back onto
    the solution set by minimum-norm Gauss-Newton steps (the pseudo-inverse; plain Newton
    stalls next to a singular set). Landing on an exact solution more than a tenth of the
    displacement away means a family; an isolated mode, even a singular (double) one, draws
    the iteration back to itself.
    """
    rho = frame.distal_radius_mm
    j = jacobian(frame, p, r).copy()
    j[:, 3:] /= rho
    _, s, vt = np.linalg.svd(j)
    if s[-1] > _CONTINUUM_SINGULAR * s[0]:
        return False
    delta = _CONTINUUM_STEP * float(np.max(lengths))
    v = vt[-1]
    here = frame.distal_joints_world_mm(p, r)
    for sign in (1.0, -1.0):
        q = p + sign * delta * v[:3]
        rq = exp_so3(sign * delta * v[3:] / rho) @ r
        for _ in range(40):
            residual = frame.strut_lengths_mm(q, rq) - lengths
            if np.max(np.abs(residual)) < 1e-9:
                break
            step = -np.linalg.pinv(jacobian(frame, q, rq), rcond=1e-12) @ residual
            q = q + step[:3]
            rq = exp_so3(step[3:]) @ rq
        residual = frame.strut_lengths_mm(q, rq) - lengths
        if not np.max(np.abs(residual)) < 1e-9:
            continue
        there = frame.distal_joints_world_mm(q, rq)
        if np.max(np.linalg.norm(there - here, axis=-1)) > 0.1 * delta:
            return True
    return False


# ---------------------------------------------------------------------------------------------
# Counting modes for many length sets at once


def assembly_mode_counts(frame: Frame, lengths_mm: ArrayLike) -> IntArray:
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
    _check_frame(frame)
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
    for start in range(0, lengths.shape[0], _COUNT_CHUNK):
        part = slice(start, start + _COUNT_CHUNK)
        counts[part], sure[part] = _batched_counts(frame, lengths[part])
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


def _batched_counts(frame: Frame, lengths: FloatArray) -> tuple[IntArray, BoolArray]:
    """The certified mode counts of N length sets (N, 6), and which are certified (the
    others are 0). See "Counting modes in a batch" in the module docstring."""
    n = lengths.shape[0]
    counts = np.zeros(n, dtype=np.int64)
    sure = np.zeros(n, dtype=bool)
    if n == 0:
        return counts, sure
    chains = _chains(frame, lengths, _COUNT_OFFSETS_RAD)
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
    p0, r0 = _rigid_fit(frame.distal_joints_mm, world)
    miss = np.abs(frame.strut_lengths_mm(p0, r0) - target).max(axis=-1)
    good &= miss <= _CANDIDATE_RELATIVE_RESIDUAL * chains.scale[cand]
    ok &= np.bincount(cand, weights=~good, minlength=n) == 0  # no Newton for a lost set
    sel = ok[cand]
    cand, root = cand[sel], root[sel]
    if cand.size == 0:
        return counts, sure
    p, r, good = _newton_each(frame, target[sel], p0[sel], r0[sel], cand)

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


def _even_eliminant(chains: _Chains) -> tuple[FloatArray, FloatArray]:
    """``G(u)``, ``E(t1) = G(t1^2)`` with no angle offset on the first circle: coefficients
    (N, 9) ascending, and their signal-to-noise ratio (N,) (as in :func:`_eliminant`).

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
    values = _resultant(chains.k23[:, None], a, g)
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
#: The subdiagonal of an 8x8 companion matrix, and its diagonal (a mask).
_SUBDIAGONAL = (np.arange(1, _COUNT_DEGREE), np.arange(_COUNT_DEGREE - 1))
_EYE = np.eye(_COUNT_DEGREE, dtype=bool)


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
    n, d = g.shape[0], _COUNT_DEGREE
    size = np.abs(g).max(axis=1)
    lead = g[:, d]
    eta = _ROOT_NOISE_SAFETY / np.maximum(snr, 1.0) + _ROOT_NOISE_FLOOR
    slack = eta * size
    ok = np.abs(lead) > 2.0 * slack
    lead = np.where(ok, lead, 1.0)
    companion = np.zeros((n, d, d))
    companion[:, 0, :] = -g[:, d - 1 :: -1] / lead[:, None]
    companion[:, _SUBDIAGONAL[0], _SUBDIAGONAL[1]] = 1.0
    companion = np.where(np.isfinite(companion), companion, 0.0)
    u = np.linalg.eigvals(companion).astype(np.complex128)
    eye = _EYE
    diff = u[:, :, None] - u[:, None, :]
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        value = np.zeros_like(u)
        for k in range(d, -1, -1):
            value = value * u + g[:, k, None]
        absu, spread = np.abs(u), np.ones(u.shape)
        for _ in range(d):
            spread = spread * absu + 1.0  # sum_k |u|^k
        product = np.where(eye, 1.0, np.abs(diff)).prod(axis=-1)
        lead_low = np.abs(lead) - slack
        weierstrass = (np.abs(value) + slack[:, None] * spread) / (lead_low[:, None] * product)
        radius = _ROOT_DISC * d * weierstrass
        positive = (u.imag == 0.0) & (u.real > 0.0)
        apart = radius[:, :, None] + radius[:, None, :] < np.abs(diff)
        isolated = (apart | eye | ~(positive[:, :, None] | positive[:, None, :])).all(axis=2)
        to_half_line = np.where(u.real > 0.0, np.abs(u.imag), np.abs(u))
        certain = np.where(positive, isolated & (radius < u.real), radius < to_half_line)
    ok &= certain.all(axis=1)
    return u, radius, ok


def _count_candidates(
    chains: _Chains, cand: NDArray[np.intp], phi1: FloatArray
) -> tuple[FloatArray, BoolArray]:
    """Joint triples (mm), shape (M, 3, 3), for roots ``phi1`` (M,) of length sets ``cand``
    (indices into ``chains``): ``theta2``, ``theta3`` from ``F12 = 0``, ``F31 = 0`` (as in
    :func:`_reconstruct`, the clipped double root where a discriminant is just negative), the
    branch pair with the least ``|F23|``; and whether that is at most ``_COUNT_F23``."""
    w1 = _trig_rows(phi1)
    row = np.einsum("mi,mij->mj", w1, chains.m12[cand])
    theta2, _ = _solve_trig(row[:, 0], row[:, 1], row[:, 2])
    col = np.einsum("mji,mi->mj", chains.m31[cand], w1)
    theta3, _ = _solve_trig(col[:, 0], col[:, 1], col[:, 2])
    w2 = _trig_rows(theta2)
    w3 = _trig_rows(theta3)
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


def _rigid_fit(distal: FloatArray, world: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Rigid ``(p, R)`` carrying the distal triangle ``distal`` (3, 3) onto nearly congruent
    joint triples ``world`` (n, 3, 3): the frames of the two triangles (first side, normal)
    matched, the centroids made to coincide. A Newton start (cheaper than :func:`_kabsch`)."""

    def frames(b: FloatArray) -> FloatArray:
        x = b[..., 1, :] - b[..., 0, :]
        z = _cross(x, b[..., 2, :] - b[..., 0, :])
        # np.linalg.norm's arithmetic (sqrt of the sum of squares) without its wrapper
        x = x / np.sqrt((x * x).sum(axis=-1, keepdims=True))
        z = z / np.sqrt((z * z).sum(axis=-1, keepdims=True))
        out = np.empty(x.shape + (3,))
        out[..., 0] = x
        out[..., 1] = _cross(z, x)
        out[..., 2] = z
        return out

    r = frames(world) @ frames(distal).T
    p = world.mean(axis=-2) - r @ distal.mean(axis=0)
    return p, r


def _well_conditioned(frame: Frame, p: FloatArray, r: FloatArray) -> BoolArray:
    """Whether the dimensionless Jacobian at each pose has condition number at most
    ``_COUNT_CONDITION``: first by ``s_min / s_max >= |det J| / |J|_F^6``, then exactly
    (:func:`forward.condition_numbers_of`) where that does not tell."""
    j = dimensionless_jacobian(frame, p, r)
    frobenius = (j * j).sum(axis=(-1, -2))
    good: BoolArray = np.asarray(np.abs(np.linalg.det(j)) >= frobenius**3 / _COUNT_CONDITION)
    unsure = np.nonzero(~good)[0]
    if unsure.size:
        good[unsure] = condition_numbers_of(j[unsure]) <= _COUNT_CONDITION
    return good


def _newton_each(
    frame: Frame,
    target: FloatArray,
    p0: FloatArray,
    r0: FloatArray,
    group: NDArray[np.intp],
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """:func:`forward.solve_poses` for all starts at once (see :func:`_newton`); if it fails,
    for each ``group`` (length set) on its own. Returns the poses and which converged."""
    try:
        poses = solve_poses(frame, target, p0, r0, max_iterations=_QUICK_ITERATIONS, field=None)
        return poses.position_mm, poses.rotation, np.ones(group.size, dtype=bool)
    except UnreachableLengthsError:
        pass
    p, r = p0.copy(), r0.copy()
    converged = np.zeros(group.size, dtype=bool)
    for k in np.unique(group):
        idx = np.nonzero(group == k)[0]
        try:
            poses = solve_poses(frame, target[idx], p0[idx], r0[idx], field=None)
        except UnreachableLengthsError:
            continue
        p[idx], r[idx], converged[idx] = poses.position_mm, poses.rotation, True
    return p, r, converged
