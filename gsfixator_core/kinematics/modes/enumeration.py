"""Every real assembly mode of a 3-3 frame for one set of strut lengths.

The real roots of the eliminant (:mod:`gsfixator_core.kinematics.modes.eliminant`), or where it
vanishes the 1-D sweep (:mod:`gsfixator_core.kinematics.modes.sweep`), give joint triples ``B1, B2,
B3``; the pose of each is the least-squares (Kabsch) fit of the distal triangle to them
(:func:`gsfixator_core.geometry.frame.rigid_fit`), and Newton (:func:`forward.solve_poses`) polishes
it to 1e-10 mm. Poses closer than ``DUPLICATE_TOLERANCE_MM`` (every distal joint) are one mode.

Mirror images
-------------
The base joints are coplanar, so reflecting a mode through ``z = 0`` (``p -> S p``,
``R -> S R S``, ``S = diag(1, 1, -1)``) gives another mode: the count is even. Only the modes
with the distal ring above the base (``z > 0``) are physical fixator poses; all are returned.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gsfixator_core.errors import InvalidInputError, UnreachableLengthsError
from gsfixator_core.geometry.frame import Frame, rigid_fit
from gsfixator_core.geometry.rotation import FloatArray, exp_so3
from gsfixator_core.kinematics.forward import (
    dimensionless_jacobian,
    jacobian,
    solve_poses_in_groups,
)
from gsfixator_core.kinematics.modes.chain import (
    JointChain,
    build_chain,
    check_3_3_frame,
    distal_sides_mm,
)
from gsfixator_core.kinematics.modes.eliminant import (
    DEGENERATE_SNR,
    NEAR_DEGENERATE_SNR,
    eliminant,
    polynomial_roots,
    reconstruct,
    scan_roots,
)
from gsfixator_core.kinematics.modes.sweep import sweep

__all__ = [
    "CANDIDATE_RELATIVE_RESIDUAL",
    "CONTINUUM_SINGULAR",
    "DUPLICATE_TOLERANCE_MM",
    "QUICK_ITERATIONS",
    "AssemblyModes",
    "assembly_modes",
    "polish_candidates",
]

#: Modes whose distal joints all lie within this of each other are one mode, mm.
DUPLICATE_TOLERANCE_MM = 1e-6
#: Candidates whose reconstructed pose misses the lengths by more than this fraction of the
#: frame scale are not handed to Newton.
CANDIDATE_RELATIVE_RESIDUAL = 0.05
#: Newton iterations allowed to a batch of starts before the starts are polished one by one
#: with the full ``forward.MAX_ITERATIONS`` (:func:`forward.solve_poses_in_groups`).
QUICK_ITERATIONS = 12
#: A mode whose Jacobian's smallest singular value is below this fraction of the largest is
#: tested for lying on a continuum, by displacing it this fraction of the frame size along
#: the null vector.
CONTINUUM_SINGULAR = 1e-6
_CONTINUUM_STEP = 1e-3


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
        A one-parameter family of modes exists (the Bricard configuration of docs/paper-readings.md,
        "The neutral trap"); its poses are not in the list, only the isolated modes.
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
    check_3_3_frame(frame)
    lengths = np.asarray(lengths_mm, dtype=np.float64)
    if lengths.shape != (6,) or not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
        raise InvalidInputError(
            "six positive, finite strut lengths are needed", field="strut_lengths_mm"
        )
    chain = build_chain(frame, lengths)

    coefficients, snr = eliminant(chain)
    degenerate = snr < DEGENERATE_SNR
    candidates: list[FloatArray] = []
    continuum = False
    if not degenerate:
        theta1 = np.concatenate([polynomial_roots(coefficients), scan_roots(chain)])
        candidates.extend(reconstruct(chain, theta1))
    if snr < NEAR_DEGENERATE_SNR:
        swept, continuum = sweep(chain)
        candidates.extend(swept)

    position, rotation = polish_candidates(frame, lengths, chain, candidates, continuum)
    if position.shape[0] == 0 and not continuum:
        raise UnreachableLengthsError(
            "no pose of the frame has these strut lengths: the distal triangle (sides "
            + ", ".join(f"{s:.6g}" for s in distal_sides_mm(frame))
            + " mm) fits the three circles its joints can move on nowhere",
            field="strut_lengths_mm",
        )
    return AssemblyModes(position, rotation, continuum, degenerate)


def polish_candidates(
    frame: Frame,
    lengths: FloatArray,
    chain: JointChain,
    candidates: list[FloatArray],
    drop_continuum: bool,
) -> tuple[FloatArray, FloatArray]:
    """Newton-polished, de-duplicated, sorted poses from candidate joint triples.

    Parameters
    ----------
    frame : Frame
        A 3-3 frame.
    lengths : ndarray, shape (6,)
        The strut lengths, mm.
    chain : JointChain
        Its chain (:func:`gsfixator_core.kinematics.modes.chain.build_chain`), for the scale.
    candidates : list of ndarray, shape (3, 3) each
        Joint triples ``B1, B2, B3`` near modes (from the eliminant's roots or the sweep), mm.
    drop_continuum : bool
        Drop poses on a one-parameter family of modes (:func:`_on_continuum`).

    Returns
    -------
    (position_mm (k, 3), rotation (k, 3, 3))
        Sorted by z, then x, then y.
    """
    empty = (np.zeros((0, 3)), np.zeros((0, 3, 3)))
    if not candidates:
        return empty
    world = np.asarray(candidates, dtype=np.float64)
    world = world[np.all(np.isfinite(world), axis=(1, 2))]
    if world.shape[0] == 0:
        return empty
    p0, r0 = rigid_fit(frame.distal_joints_mm, world)
    miss = np.max(np.abs(frame.strut_lengths_mm(p0, r0) - lengths), axis=-1)
    keep = miss <= CANDIDATE_RELATIVE_RESIDUAL * chain.scale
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
    """Newton from each start (:func:`forward.solve_poses_in_groups`, each start its own
    group); the converged poses only (finite)."""
    if p0.shape[0] == 0:
        return np.zeros((0, 3)), np.zeros((0, 3, 3))
    target = np.broadcast_to(lengths, (p0.shape[0], 6))
    p_all, r_all, converged = solve_poses_in_groups(
        frame, target, p0, r0, np.arange(p0.shape[0]), max_iterations_together=QUICK_ITERATIONS
    )
    good = converged & np.all(np.isfinite(p_all), axis=1) & np.all(np.isfinite(r_all), axis=(1, 2))
    return p_all[good], r_all[good]


def _on_continuum(frame: Frame, lengths: FloatArray, p: FloatArray, r: FloatArray) -> bool:
    """Whether the mode ``(p, r)`` lies on a one-parameter family of modes.

    On such a family the 6x6 Jacobian (rotation columns divided by the distal radius
    ``rho``) is singular with the family's tangent as null vector. If its smallest singular
    value is below ``CONTINUUM_SINGULAR`` of the largest, the pose is displaced along the
    null vector by ``_CONTINUUM_STEP`` times the frame size, both ways, and pulled back onto
    the solution set by minimum-norm Gauss-Newton steps (the pseudo-inverse; plain Newton
    stalls next to a singular set). Landing on an exact solution more than a tenth of the
    displacement away means a family; an isolated mode, even a singular (double) one, draws
    the iteration back to itself.
    """
    rho = frame.distal_radius_mm
    _, s, vt = np.linalg.svd(dimensionless_jacobian(frame, p, r))
    if s[-1] > CONTINUUM_SINGULAR * s[0]:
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
