"""Motion of the fixator during the correction (Section 3).

The struts move from their mounting lengths to their corrected lengths; at every step the
distal ring takes the pose that direct kinematics gives, on the assembly mode continuous with
the mounting pose (docs/paper-readings.md, reading 13). This module follows that mode with guards:

* before any step is computed, the sign of the Jacobian determinant at the mounting and the
  corrected pose is compared: opposite signs mean that no continuous motion of the frame
  reaches the planned pose without crossing a singular configuration, and the plan is refused
  (docs/paper-readings.md, "Where the paper's premise fails");
* along the path the determinant never changes sign and Newton's correction stays small
  against the predicted motion (otherwise the step is subdivided; at the finest subdivision
  the plan is refused);
* the last step must land on the corrected pose of the inverse kinematics.

:func:`motion_along` then gives the fragment geometry of every step (:class:`Motion`,
eqs 65-74); :func:`ring_pose_from_distal_joints` is the paper's decomposition of a pose from
its joints (eqs 59-65).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from gsfixator_core import kernels
from gsfixator_core.errors import (
    CorrectionCrossesSingularityError,
    FixatorError,
    InvalidInputError,
    SingularConfigurationError,
    UnreachableLengthsError,
)
from gsfixator_core.geometry.frame import Frame
from gsfixator_core.geometry.rotation import (
    FloatArray,
    exp_so3,
    relative_rotation_vectors,
    rot_angles_rad,
)
from gsfixator_core.kinematics.forward import (
    condition_numbers_of,
    determinants_of,
    dimensionless_jacobian,
    jacobian,
    jacobian_determinant,
    solve_poses,
)
from gsfixator_core.kinematics.mounting import Mounting

__all__ = [
    "ARRIVAL_TOLERANCE_MM",
    "CONTINUATION_RATIO",
    "MIN_SUBSTEP_FRACTION",
    "ContinuedPoses",
    "Motion",
    "equal_strut_steps_mm",
    "follow_lengths",
    "follow_lengths_many",
    "motion_along",
    "motion_steps",
    "pose_distance_mm",
    "ring_pose_from_distal_joints",
]

#: The last step must be this close to the planned corrected pose, mm (rotation in mm at the
#: distal joint radius).
ARRIVAL_TOLERANCE_MM = 1e-6
#: Newton's correction after a tangent prediction may be at most this fraction of the
#: predicted motion for the new pose to count as the continuation of the old.
CONTINUATION_RATIO = 0.25
#: Finest subdivision of one step before the path is declared singular.
MIN_SUBSTEP_FRACTION = 2.0**-14


def equal_strut_steps_mm(initial_mm: ArrayLike, final_mm: ArrayLike, steps: int) -> FloatArray:
    """Strut lengths of the n equal steps, eqs 56-58, shape (n + 1, 6), mm.

    ``dL_j = L_js - L_j`` (eq 56), ``dS_j = dL_j / n`` (eq 57), ``L_ji = L_j + i dS_j``
    (eq 58), i = 0..n, computed as ``L_j + (i / n) dL_j``; row n equals ``final_mm`` exactly.

    Parameters
    ----------
    initial_mm, final_mm : array_like, shape (6,)
        ``L_j`` and ``L_js``, mm.
    steps : int
        ``n``.
    """
    if int(steps) != steps or steps < 1:
        raise InvalidInputError(
            f"the number of steps must be a positive integer, got {steps}",
            field="steps",
        )
    a = np.asarray(initial_mm, dtype=np.float64)
    b = np.asarray(final_mm, dtype=np.float64)
    s = np.arange(steps + 1, dtype=np.float64)[:, None] / steps
    out = a + s * (b - a)
    out[-1] = b
    return out


def pose_distance_mm(
    frame: Frame,
    position_a_mm: FloatArray,
    rotation_a: FloatArray,
    position_b_mm: FloatArray,
    rotation_b: FloatArray,
) -> FloatArray:
    """Largest displacement of a distal joint between two poses, shape (...), mm.

    Parameters
    ----------
    frame : Frame
    position_a_mm, position_b_mm : ndarray, shape (..., 3)
        ``GG1`` of the two poses, mm.
    rotation_a, rotation_b : ndarray, shape (..., 3, 3)
        ``[e_u e_v e_w]`` of the two poses.
    """
    a = frame.distal_joints_world_mm(position_a_mm, rotation_a)
    b = frame.distal_joints_world_mm(position_b_mm, rotation_b)
    return np.asarray(np.max(np.linalg.norm(a - b, axis=-1), axis=-1))


@dataclass(frozen=True, eq=False)
class ContinuedPoses:
    """The poses continuation finds along a sequence of strut lengths (:func:`follow_lengths`).

    Attributes
    ----------
    position_mm : ndarray, shape (n + 1, 3)
        ``GG1`` at each row of lengths, mm.
    rotation : ndarray, shape (n + 1, 3, 3)
        ``[e_u e_v e_w]`` at each row of lengths.
    jacobian_determinant : ndarray, shape (n + 1,)
        Determinant of the dimensionless Jacobian (see ``forward.jacobian_determinant``).
    dimensionless_jacobian : ndarray, shape (n + 1, 6, 6)
        ``forward.dimensionless_jacobian`` at every pose.
    """

    position_mm: FloatArray
    rotation: FloatArray
    jacobian_determinant: FloatArray
    dimensionless_jacobian: FloatArray


def _scaled_motion(frame: Frame, dp: FloatArray, dw: FloatArray) -> FloatArray:
    """Size of a small motion ``(dp, dw)`` in mm, the rotation counted at the joint radius."""
    dp = np.asarray(dp, dtype=np.float64)
    flat = kernels.scaled_motions(
        kernels.plain(dp, dp.shape).reshape(-1, 3),
        kernels.plain(dw, dp.shape).reshape(-1, 3),
        frame.distal_radius_mm,
    )
    out: FloatArray = flat.reshape(dp.shape[:-1])
    return out


def _tangent(frame: Frame, p: FloatArray, r: FloatArray, dl: FloatArray) -> FloatArray:
    """The first-order motion ``(dp, dw)`` (6,) that changes the strut lengths by ``dl``."""
    j = jacobian(frame, p, r)
    return np.asarray(np.linalg.solve(j, dl[..., None])[..., 0])


def _path_at(frame: Frame, p: FloatArray, r: FloatArray) -> ContinuedPoses:
    """The poses with their Jacobians' determinants."""
    j = dimensionless_jacobian(frame, p, r)
    return ContinuedPoses(p, r, determinants_of(j), j)


def _batch_paths(
    frame: Frame,
    lengths: list[FloatArray],
    p0: FloatArray,
    r0: FloatArray,
    p_end: FloatArray,
    r_end: FloatArray,
    sign0: float,
) -> list[ContinuedPoses | None]:
    """Each sequence of lengths solved at all its steps at once from interpolated guesses;
    ``None`` for a sequence not provably continuous. The sequences share every numpy call
    and kernel call (each pose and step is computed on its own, as it would be alone)."""
    if not lengths:
        return []
    sizes = [a.shape[0] for a in lengths]
    first = np.cumsum([0, *sizes[:-1]])
    every = np.concatenate(lengths)
    s = np.concatenate([np.linspace(0.0, 1.0, k) for k in sizes])
    w = relative_rotation_vectors(r0, r_end)
    guess_r = exp_so3(s[:, None] * w[None, :]) @ r0
    guess_p = p0 + s[:, None] * (p_end - p0)
    guess_p[first], guess_r[first] = p0, r0
    try:
        poses = solve_poses(frame, every, guess_p, guess_r, max_iterations=20)
    except UnreachableLengthsError:
        if len(lengths) == 1:
            return [None]
        # One sequence no pose holds: the others on their own.
        return [_batch_paths(frame, [a], p0, r0, p_end, r_end, sign0)[0] for a in lengths]
    p, r = poses.position_mm, poses.rotation
    path = _path_at(frame, p, r)
    # Steps: from each pose to the next within a sequence.
    step_from = np.concatenate(
        [f + np.arange(k - 1, dtype=np.int64) for f, k in zip(first, sizes, strict=True)]
    )
    step_to = step_from + 1
    # Each step must be what the tangent at its start predicts, to second order.
    jac = path.dimensionless_jacobian
    strays, singular = kernels.step_strays(
        kernels.plain(jac, jac.shape),
        kernels.plain(every, every.shape),
        p[step_to] - p[step_from],
        relative_rotation_vectors(r[step_from], r[step_to]),
        step_from,
        step_to,
        frame.distal_radius_mm,
        CONTINUATION_RATIO,
    )
    if singular:
        if len(lengths) == 1:
            return [None]
        return [_batch_paths(frame, [a], p0, r0, p_end, r_end, sign0)[0] for a in lengths]
    flips = np.sign(path.jacobian_determinant) != sign0
    out: list[ContinuedPoses | None] = []
    step_first = 0
    for f, k in zip(first, sizes, strict=True):
        pose = slice(int(f), int(f) + k)
        step = slice(step_first, step_first + k - 1)
        step_first += k - 1
        if flips[pose].any() or strays[step].any():
            out.append(None)
        else:
            out.append(
                ContinuedPoses(
                    p[pose],
                    r[pose],
                    path.jacobian_determinant[pose],
                    path.dimensionless_jacobian[pose],
                )
            )
    return out


def _sequential_path(
    frame: Frame, lengths: FloatArray, p0: FloatArray, r0: FloatArray, sign0: float, field: str
) -> ContinuedPoses:
    """Predictor-corrector continuation with adaptive subdivision of each step."""
    n = lengths.shape[0] - 1
    ps, rs = [p0], [r0]
    p, r = p0, r0
    for i in range(1, n + 1):
        start, target = lengths[i - 1], lengths[i]
        done, h = 0.0, 1.0
        while done < 1.0:
            h = min(h, 1.0 - done)
            goal = start + (done + h) * (target - start)
            accepted = False
            try:
                dl = goal - frame.strut_lengths_mm(p, r)
                d = _tangent(frame, p, r, dl)
                pp = p + d[:3]
                rp = exp_so3(d[3:]) @ r
                sol = solve_poses(frame, goal[None], pp[None], rp[None], max_iterations=12)
                pn, rn = sol.position_mm[0], sol.rotation[0]
                miss = _scaled_motion(frame, pn - pp, relative_rotation_vectors(rp, rn))
                size = _scaled_motion(frame, d[:3], d[3:])
                det = float(jacobian_determinant(frame, pn, rn))
                accepted = bool(miss <= 0.1 * size + 1e-9) and np.sign(det) == sign0
            except (UnreachableLengthsError, np.linalg.LinAlgError):
                accepted = False
            if accepted:
                p, r = pn, rn
                done += h
                h = min(1.0, 2.0 * h)
            else:
                h /= 2.0
                if h < MIN_SUBSTEP_FRACTION:
                    raise SingularConfigurationError(
                        f"between step {i - 1} and step {i} the frame passes through or next "
                        "to a singular configuration, where the struts no longer hold the "
                        "ring in one position; this correction cannot be delivered by this "
                        "frame as mounted",
                        field=field,
                        values={"step": float(i)},
                    )
        ps.append(p)
        rs.append(r)
    return _path_at(frame, np.array(ps), np.array(rs))


def follow_lengths(
    frame: Frame,
    lengths_mm: ArrayLike,
    start_position_mm: ArrayLike,
    start_rotation: ArrayLike,
    *,
    end_position_mm: ArrayLike | None = None,
    end_rotation: ArrayLike | None = None,
    stepwise: bool = False,
    field: str = "correction",
) -> ContinuedPoses:
    """Poses along a sequence of strut lengths, continuous with the start pose.

    The path is the assembly mode continuous with the start pose (docs/paper-readings.md, reading
    13). With an end pose, all steps are first solved at once from guesses interpolated between the
    start and the end; that result is taken only when every pose keeps the sign of the start's
    Jacobian determinant and every step is what the tangent at its start predicts. Otherwise, and
    always with ``stepwise``, each step is followed by predictor-corrector continuation (tangent
    prediction, Newton correction), subdivided where the correction is not small against the
    predicted motion or the determinant would change sign.

    Parameters
    ----------
    frame : Frame
    lengths_mm : array_like, shape (n + 1, 6)
        Row 0 must be the strut lengths of the start pose, mm.
    start_position_mm : array_like, shape (3,)
        ``GG1`` at row 0 (from inverse kinematics), mm.
    start_rotation : array_like, shape (3, 3)
        ``[e_u e_v e_w]`` at row 0.
    end_position_mm, end_rotation : array_like, optional
        The pose row n must reach (the corrected pose); when given it is checked up front
        (side of the singularity) and at the end (arrival).
    stepwise : bool
        Skip the all-steps-at-once solve: step by step continuation only.
    field : str
        The quantity errors name.

    Raises
    ------
    CorrectionCrossesSingularityError
        Start and end lie on opposite sides of a singularity, or the path arrives at another
        assembly mode than the planned end pose.
    SingularConfigurationError
        The path meets a singular configuration on the way.
    """
    (path,) = _follow(
        frame,
        [np.asarray(lengths_mm, dtype=np.float64)],
        start_position_mm,
        start_rotation,
        end_position_mm,
        end_rotation,
        stepwise=stepwise,
        field=field,
    )
    if isinstance(path, FixatorError):
        raise path
    return path


def follow_lengths_many(
    frame: Frame,
    lengths_mm: Sequence[FloatArray],
    start_position_mm: ArrayLike,
    start_rotation: ArrayLike,
    *,
    end_position_mm: ArrayLike,
    end_rotation: ArrayLike,
    field: str = "correction",
) -> list[ContinuedPoses | FixatorError]:
    """:func:`follow_lengths` of several sequences of strut lengths from the same start to the
    same end, their all-steps-at-once solves in one batch: the poses each would have alone,
    or the error it would raise (the errors of the start and end poses are raised).

    Parameters
    ----------
    lengths_mm : sequence of ndarray, each shape (n_i + 1, 6)
        Row 0 of each must be the strut lengths of the start pose, mm.
    """
    return _follow(
        frame,
        [np.asarray(a, dtype=np.float64) for a in lengths_mm],
        start_position_mm,
        start_rotation,
        end_position_mm,
        end_rotation,
        stepwise=False,
        field=field,
    )


def _follow(
    frame: Frame,
    lengths: list[FloatArray],
    start_position_mm: ArrayLike,
    start_rotation: ArrayLike,
    end_position_mm: ArrayLike | None,
    end_rotation: ArrayLike | None,
    *,
    stepwise: bool,
    field: str,
) -> list[ContinuedPoses | FixatorError]:
    """:func:`follow_lengths` of each sequence: its poses, or the error of its path."""
    p0 = np.asarray(start_position_mm, dtype=np.float64)
    r0 = np.asarray(start_rotation, dtype=np.float64)
    have_end = end_position_mm is not None and end_rotation is not None
    if have_end:
        pe = np.asarray(end_position_mm, dtype=np.float64)
        re = np.asarray(end_rotation, dtype=np.float64)
        det0, det_end = (
            float(v) for v in jacobian_determinant(frame, np.stack([p0, pe]), np.stack([r0, re]))
        )
    else:
        det0 = float(jacobian_determinant(frame, p0, r0))
    if det0 == 0.0 or not np.isfinite(det0):
        raise SingularConfigurationError(
            "the frame as mounted is in a singular configuration", field=field
        )
    sign0 = float(np.sign(det0))
    batch: list[ContinuedPoses | None] = [None] * len(lengths)
    if have_end:
        if np.sign(det_end) != sign0:
            raise CorrectionCrossesSingularityError(
                "the corrected position lies on the other side of a singular configuration "
                "of this frame from the mounting position: turning the struts from their "
                "mounting to their corrected lengths would not bring the ring to the "
                "planned position (the struts would end at the right lengths with the bone "
                "elsewhere). Re-mount the struts on other ring holes or plan in stages",
                field=field,
                values={
                    "jacobian_determinant_mounting": det0,
                    "jacobian_determinant_corrected": det_end,
                },
            )
        if not stepwise:
            batch = _batch_paths(frame, lengths, p0, r0, pe, re, sign0)
    out: list[ContinuedPoses | FixatorError] = []
    for sequence, found in zip(lengths, batch, strict=True):
        try:
            path = (
                _sequential_path(frame, sequence, p0, r0, sign0, field) if found is None else found
            )
        except SingularConfigurationError as error:
            out.append(error)
            continue
        if have_end:
            gap = float(pose_distance_mm(frame, path.position_mm[-1], path.rotation[-1], pe, re))
            if gap > ARRIVAL_TOLERANCE_MM:
                out.append(
                    CorrectionCrossesSingularityError(
                        "the struts reach their corrected lengths with the ring in another "
                        f"assembly position, {gap:.1f} mm from the planned one: the planned "
                        "correction is not reachable continuously with this frame as mounted",
                        field=field,
                        values={"arrival_gap_mm": gap},
                    )
                )
                continue
        out.append(path)
    return out


def ring_pose_from_distal_joints(
    frame: Frame, joints_mm: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Distal ring centre and rotation from B1, B2, B3 in ``Gxyz``, eqs 59-65.

    ``g1 = [B1 sin(2d3 + 2d1) + B2 sin 2d3 + B3 sin 2d1] / (4 cos d3 cos d1 sin(d3 + d1))`` (eqs
    59-61), ``e_u = (B1 - g1) / R1`` (eq 62), ``e_v = [(B2 - g1) cos 2d3 - (B3 - g1) cos 2d1] / (R1
    sin(2d3 + 2d1))`` (eq 63 with its typo corrected, docs/paper-readings.md, reading 10), ``e_w =
    e_u x e_v`` (eq 64).

    Parameters
    ----------
    frame : Frame
        A 3-3 frame.
    joints_mm : array_like, shape (..., 3, 3)
        B1, B2, B3 in ``Gxyz``, mm.

    Returns
    -------
    (position_mm, rotation) : ndarray (..., 3), ndarray (..., 3, 3)
    """
    ring = frame.distal_ring
    if ring is None:
        raise InvalidInputError("eqs 59-64 hold for the 3-3 frame only", field="frame")
    b = np.asarray(joints_mm, dtype=np.float64)
    d1, d3, r1 = ring.half_angle_1_rad, ring.half_angle_3_rad, ring.radius_mm
    den = 4.0 * np.cos(d3) * np.cos(d1) * np.sin(d3 + d1)
    g1 = (
        b[..., 0, :] * np.sin(2 * d3 + 2 * d1)
        + b[..., 1, :] * np.sin(2 * d3)
        + b[..., 2, :] * np.sin(2 * d1)
    ) / den
    e_u = (b[..., 0, :] - g1) / r1
    e_v = ((b[..., 1, :] - g1) * np.cos(2 * d3) - (b[..., 2, :] - g1) * np.cos(2 * d1)) / (
        r1 * np.sin(2 * d3 + 2 * d1)
    )
    e_w = np.cross(e_u, e_v)
    return g1, np.stack([e_u, e_v, e_w], axis=-1)


@dataclass(frozen=True, eq=False)
class Motion:
    """The distal ring and fragment at every step ``i = 0..n``.

    Attributes
    ----------
    lengths_mm : ndarray, shape (n + 1, 6)
        Strut lengths joint to joint (eq 58), mm.
    position_mm : ndarray, shape (n + 1, 3)
        ``g1_i``, the distal ring centre (eqs 59-61, 71), mm.
    rotation : ndarray, shape (n + 1, 3, 3)
        ``[e_u e_v e_w]_i`` (eq 65).
    rotation_deg : ndarray, shape (n + 1, 3)
        ``(gamma_i, eta_i, alpha_i)`` (eqs 66-68), deg.
    distal_joints_mm : ndarray, shape (n + 1, m, 3)
        The distal joints (B1..B3 of a 3-3 frame, six of a 6-6) in ``Gxyz`` (eqs 16-18), mm.
    distal_fragment_end_mm : ndarray, shape (n + 1, 3)
        ``G1'_i`` (eq 69), mm.
    fracture_opening_mm : ndarray, shape (n + 1, 3)
        ``KG1'_i`` (eq 11 rearranged), mm.
    jacobian_determinant : ndarray, shape (n + 1,)
        Of the dimensionless Jacobian; one sign along the whole path.
    dimensionless_jacobian : ndarray, shape (n + 1, 6, 6)
        ``forward.dimensionless_jacobian`` at every pose.
    """

    lengths_mm: FloatArray
    position_mm: FloatArray
    rotation: FloatArray
    rotation_deg: FloatArray
    distal_joints_mm: FloatArray
    distal_fragment_end_mm: FloatArray
    fracture_opening_mm: FloatArray
    jacobian_determinant: FloatArray
    dimensionless_jacobian: FloatArray

    @cached_property
    def condition_number(self) -> FloatArray:
        """Of the dimensionless Jacobian at every step, shape (n + 1,); grows without bound
        towards a singularity. Computed when first read: a planner weighs many candidate
        schedules and only the chosen one's are reported."""
        return condition_numbers_of(self.dimensionless_jacobian)


def motion_along(
    frame: Frame, mounting: Mounting, lengths_mm: FloatArray, poses: ContinuedPoses
) -> Motion:
    """Fragment geometry and diagnostics at every pose of a path (eqs 65-74).

    Parameters
    ----------
    frame : Frame
    mounting : Mounting
        The bone geometry the fragment ends follow from.
    lengths_mm : ndarray, shape (n + 1, 6)
        The strut lengths the poses have, mm.
    poses : ContinuedPoses
        From :func:`follow_lengths`.
    """
    p, r = poses.position_mm, poses.rotation
    return Motion(
        lengths_mm=np.asarray(lengths_mm, dtype=np.float64),
        position_mm=p,
        rotation=r,
        rotation_deg=np.degrees(rot_angles_rad(r)),
        distal_joints_mm=frame.distal_joints_world_mm(p, r),
        distal_fragment_end_mm=mounting.distal_fragment_end_mm(p, r),
        fracture_opening_mm=mounting.fracture_opening_mm(p, r),
        jacobian_determinant=poses.jacobian_determinant,
        dimensionless_jacobian=poses.dimensionless_jacobian,
    )


def motion_steps(motion: Motion, index: np.ndarray) -> Motion:
    """The steps ``index`` (increasing, step 0 and n among them) of a motion, in order: the
    schedule once the adjustments that change no reading are left out."""
    return Motion(
        **{f.name: getattr(motion, f.name)[index] for f in fields(Motion)},
    )
