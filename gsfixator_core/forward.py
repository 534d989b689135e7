"""Direct kinematics: the distal ring pose from six strut lengths, by Newton's method.

The unknowns are the pose ``(p, R)`` (``p = GG1`` in mm, ``R = [e_u e_v e_w]``). The residual
of strut k is ``|p + R b_k - a_k| - L_k`` (eq 29). A Newton step solves ``J [dp, dw] = -r`` and
updates ``p <- p + dp``, ``R <- exp(dw) R``, so R stays a rotation to rounding. Row k of the
analytic Jacobian is ``[n_k, (R b_k) x n_k]`` with ``n_k`` the unit strut vector. Iteration
stops when every strut is within ``tolerance_mm`` (default 1e-10 mm) of its length.

Newton converges to the assembly mode nearest its starting pose; choosing that start is the
job of :mod:`gsfixator_core.motion` (continuation) and :mod:`gsfixator_core.modes`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gsfixator_core.errors import UnreachableLengthsError
from gsfixator_core.frame import Frame
from gsfixator_core.rotation import FloatArray, cross, exp_so3, exp_so3_one

__all__ = [
    "MAX_ITERATIONS",
    "TOLERANCE_MM",
    "Poses",
    "condition_number",
    "condition_numbers_of",
    "dimensionless_jacobian",
    "jacobian",
    "jacobian_determinant",
    "solve_pose",
    "solve_poses",
    "solve_poses_in_groups",
]

#: Newton stops when every strut length is within this of its target, mm.
TOLERANCE_MM = 1e-10
MAX_ITERATIONS = 60


@dataclass(frozen=True, eq=False)
class Poses:
    """Distal ring poses, batched.

    Attributes
    ----------
    position_mm : ndarray, shape (N, 3)
        ``GG1``, the distal ring centre in ``Gxyz``, mm.
    rotation : ndarray, shape (N, 3, 3)
        ``[e_u e_v e_w]`` of the distal ring in ``Gxyz``.
    iterations : ndarray of int, shape (N,)
        Newton iterations each pose took (0 for a pose not found by Newton).
    """

    position_mm: FloatArray
    rotation: FloatArray
    iterations: np.ndarray


def _jacobian_of(arm: FloatArray, v: FloatArray, length: FloatArray) -> FloatArray:
    """The Jacobian of :func:`jacobian` from the arms, strut vectors and lengths at a pose
    (:meth:`Frame.struts`)."""
    n = v / length[..., None]
    out = np.empty(n.shape[:-1] + (6,))
    out[..., :3] = n
    out[..., 3:] = cross(arm, n)
    return out


def jacobian(frame: Frame, position_mm: ArrayLike, rotation: ArrayLike) -> FloatArray:
    """Derivative of the six strut lengths by ``(p, w)``, shape (..., 6, 6).

    Row k is ``[n_k, (R b_k) x n_k]``, ``n_k`` the unit vector of strut k. Columns 0-2 are
    mm/mm (translation of ``G1``), columns 3-5 mm/rad (rotation vector ``w`` about ``G1`` in
    ``Gxyz``, ``R <- exp(w) R``).

    Parameters
    ----------
    frame : Frame
    position_mm : array_like, shape (..., 3)
        ``GG1``, mm.
    rotation : array_like, shape (..., 3, 3)
        ``[e_u e_v e_w]``.
    """
    return _jacobian_of(*frame.struts(position_mm, rotation))


def dimensionless_jacobian(frame: Frame, position_mm: ArrayLike, rotation: ArrayLike) -> FloatArray:
    """The Jacobian with its rotation columns divided by the distal joint radius ``rho``, so
    that both halves are mm/mm, shape (..., 6, 6)."""
    j = jacobian(frame, position_mm, rotation)
    j[..., 3:] /= frame.distal_radius_mm
    return j


def condition_numbers_of(j: FloatArray) -> FloatArray:
    """2-norm condition numbers of (dimensionless) Jacobians, shape (...)."""
    # Eigenvalues of J^T J are the squared singular values; batched eigvalsh is several times
    # faster than batched svd on 6x6 matrices and exact enough for condition numbers < 1e6.
    ev = np.linalg.eigvalsh(np.swapaxes(j, -1, -2) @ j)
    lo, hi = ev[..., 0], ev[..., -1]
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = np.sqrt(hi / lo)
    return np.asarray(np.where(lo > hi * 1e-24, cond, np.inf), dtype=np.float64)


def condition_number(frame: Frame, position_mm: ArrayLike, rotation: ArrayLike) -> FloatArray:
    """2-norm condition number of the dimensionless Jacobian, shape (...).

    The rotation columns are multiplied by ``1 / rho`` (``rho`` the distal joint radius) so
    both halves are mm/mm; 1 is ideal and it grows without bound at a singular
    configuration.
    """
    return condition_numbers_of(dimensionless_jacobian(frame, position_mm, rotation))


def jacobian_determinant(frame: Frame, position_mm: ArrayLike, rotation: ArrayLike) -> FloatArray:
    """Determinant of the dimensionless Jacobian, shape (...). Its sign marks the side of a
    singularity (docs/paper-readings.md, "Where the paper's premise fails")."""
    j = dimensionless_jacobian(frame, position_mm, rotation)
    return np.asarray(np.linalg.det(j), dtype=np.float64)


def _newton_steps(j: FloatArray, residual: FloatArray) -> FloatArray:
    """Newton steps ``-J^-1 r`` of a batch, shape (..., 6)."""
    try:
        step: FloatArray = np.asarray(
            -np.linalg.solve(j, residual[..., None])[..., 0], dtype=np.float64
        )
        return step
    except np.linalg.LinAlgError:
        # One singular system in the batch: least squares for all keeps the others exact.
        ls: FloatArray = -np.einsum("...ij,...j->...i", np.linalg.pinv(j), residual)
        return ls


def _solve_one(
    frame: Frame,
    target: FloatArray,
    p: FloatArray,
    r: FloatArray,
    polish_mm: float,
    max_iterations: int,
) -> tuple[FloatArray, FloatArray, int, float]:
    """The same damped Newton as ``solve_poses`` for one pose, without the batch bookkeeping
    (which costs more than the arithmetic when there is one pose)."""
    arm, v, length = frame.struts(p, r)
    res = length - target
    err = float(np.abs(res).max())
    iterations = 0
    j = np.empty((6, 6))
    while err >= polish_mm and iterations < max_iterations:
        if length.min() <= 0.0:
            break  # a strut of zero length has no direction: no step is defined from here
        n = v / length[:, None]
        j[:, :3] = n
        j[:, 3:] = cross(arm, n)
        try:
            step = np.linalg.solve(j, -res)
        except np.linalg.LinAlgError:
            step = -np.linalg.pinv(j) @ res
        scale = 1.0
        for _halving in range(12):
            pn = p + scale * step[:3]
            rn = exp_so3_one(scale * step[3:]) @ r
            armn, vn, ln = frame.struts(pn, rn)
            resn = ln - target
            errn = float(np.abs(resn).max())
            if errn < err:
                break
            scale /= 2.0
        else:
            break  # rounding floor: no step lowers the residual any more
        p, r, arm, v, length, res, err = pn, rn, armn, vn, ln, resn, errn
        iterations += 1
    return p, r, iterations, err


def solve_poses(
    frame: Frame,
    lengths_mm: ArrayLike,
    position_guess_mm: ArrayLike,
    rotation_guess: ArrayLike,
    *,
    tolerance_mm: float = TOLERANCE_MM,
    max_iterations: int = MAX_ITERATIONS,
    field: str | None = "strut_lengths_mm",
) -> Poses:
    """Poses with the given strut lengths, by damped Newton from the guesses, batched.

    Parameters
    ----------
    frame : Frame
    lengths_mm : array_like, shape (N, 6)
        Target strut lengths joint to joint, mm.
    position_guess_mm : array_like, shape (N, 3)
        Starting ring centres, mm.
    rotation_guess : array_like, shape (N, 3, 3)
        Starting ring rotations.
    tolerance_mm : float
        Stop when ``max_k |L_k(pose) - L_k| < tolerance_mm``.

    Returns
    -------
    Poses

    Raises
    ------
    UnreachableLengthsError
        When Newton does not reach the tolerance for some length set (lengths no pose
        satisfies, or a start too far from any pose).
    """
    target = np.atleast_2d(np.asarray(lengths_mm, dtype=np.float64))
    p = np.array(np.broadcast_to(position_guess_mm, (target.shape[0], 3)), dtype=np.float64)
    r = np.array(np.broadcast_to(rotation_guess, (target.shape[0], 3, 3)), dtype=np.float64)
    # Iterate past the tolerance until rounding stalls the residual: one more quadratic step
    # takes the pose error from cond(J) * tolerance down to rounding.
    polish_mm = tolerance_mm * 1e-3
    if target.shape[0] == 1:
        p1, r1, its, e1 = _solve_one(frame, target[0], p[0], r[0], polish_mm, max_iterations)
        if e1 >= tolerance_mm:
            raise _unreachable(e1, 0, field)
        return Poses(p1[None], r1[None], np.array([its]))
    n = target.shape[0]
    iterations = np.zeros(n, dtype=np.int64)
    # The arms, strut vectors and lengths at the accepted poses are kept: the Jacobian there
    # is built from them instead of recomputing them.
    arm, v, length = frame.struts(p, r)
    residual = length - target
    err = np.abs(residual).max(axis=-1)
    # A pose with a strut of zero length has no Jacobian (the strut has no direction): it is
    # left where it is, and its residual is reported.
    active = (err >= polish_mm) & (length.min(axis=-1) > 0.0)
    for _ in range(max_iterations):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        everyone = idx.size == n  # no gather or scatter needed (the common case)
        if everyone:
            pa, ra, arm_a, v_a, length_a = p, r, arm, v, length
            res, err_a, target_a = residual, err, target
        else:
            pa, ra, arm_a, v_a, length_a = p[idx], r[idx], arm[idx], v[idx], length[idx]
            res, err_a, target_a = residual[idx], err[idx], target[idx]
        step = _newton_steps(_jacobian_of(arm_a, v_a, length_a), res)
        # Backtracking: halve the step of any pose whose residual would grow.
        scale = np.ones(idx.size)
        best: tuple[FloatArray, ...] = (pa, ra, arm_a, v_a, length_a, res)
        best_err = err_a
        pending = np.ones(idx.size, dtype=bool)
        for halving in range(12):
            if halving == 0:
                sp = pa + step[:, :3]  # scale 1: the same numbers as scale * step
                sr = exp_so3(step[:, 3:]) @ ra
            else:
                sp = pa + scale[:, None] * step[:, :3]
                sr = exp_so3(scale[:, None] * step[:, 3:]) @ ra
            s_arm, s_v, s_length = frame.struts(sp, sr)
            sres = s_length - target_a
            serr = np.abs(sres).max(axis=-1)
            good = pending & (serr < best_err)
            if good.all():
                # Every pose still pending takes this step: nothing to merge.
                best, best_err = (sp, sr, s_arm, s_v, s_length, sres), serr
                pending = ~good
                break
            trial = (sp, sr, s_arm, s_v, s_length, sres)
            best = tuple(
                np.where(good.reshape(good.shape + (1,) * (x.ndim - 1)), x, b)
                for x, b in zip(trial, best, strict=True)
            )
            best_err = np.where(good, serr, best_err)
            pending &= ~good
            if not pending.any():
                break
            scale = np.where(pending, scale / 2.0, scale)
        if everyone:
            p, r, arm, v, length, residual = best
            err = best_err
            iterations += 1
        else:
            p[idx], r[idx], arm[idx], v[idx], length[idx], residual[idx] = best
            err[idx] = best_err
            iterations[idx] += 1
        if pending.any():
            stalled = np.zeros(n, dtype=bool)
            stalled[idx] = pending
            active = (err >= polish_mm) & ~stalled
        else:
            active = err >= polish_mm
        active &= length.min(axis=-1) > 0.0
    failed = err >= tolerance_mm
    if failed.any():
        k = int(np.nonzero(failed)[0][0])
        raise _unreachable(float(err[k]), k, field)
    return Poses(p, r, iterations)


def _unreachable(miss_mm: float, k: int, field: str | None) -> UnreachableLengthsError:
    """The error of a length set ``k`` whose closest pose misses it by ``miss_mm``."""
    return UnreachableLengthsError(
        "no pose of the frame has these strut lengths near the expected pose: the "
        f"closest found misses by {miss_mm:.3g} mm (length set {k}); check the lengths "
        "and that they belong to this frame",
        field=field,
        values={"residual_mm": miss_mm},
    )


def solve_pose(
    frame: Frame,
    lengths_mm: ArrayLike,
    position_guess_mm: ArrayLike,
    rotation_guess: ArrayLike,
    *,
    tolerance_mm: float = TOLERANCE_MM,
) -> tuple[FloatArray, FloatArray]:
    """One pose with the given six strut lengths; ``(position_mm (3,), rotation (3, 3))``."""
    poses = solve_poses(
        frame,
        np.asarray(lengths_mm, dtype=np.float64)[None, :],
        np.asarray(position_guess_mm, dtype=np.float64)[None, :],
        np.asarray(rotation_guess, dtype=np.float64)[None, :, :],
        tolerance_mm=tolerance_mm,
    )
    return poses.position_mm[0], poses.rotation[0]


def solve_poses_in_groups(
    frame: Frame,
    lengths_mm: ArrayLike,
    position_guess_mm: FloatArray,
    rotation_guess: FloatArray,
    groups: NDArray[np.intp],
    *,
    max_iterations_together: int,
) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """:func:`solve_poses` for many independent starts, keeping those that converge.

    All starts are solved in one batch with at most ``max_iterations_together`` iterations:
    when every start converges, these are the poses the full iteration gives. A start that
    does not would make the whole batch raise (after iterating all of ``MAX_ITERATIONS``);
    then each group of starts is solved on its own with the full iteration, and a group
    that fails is reported as not converged.

    Parameters
    ----------
    frame : Frame
    lengths_mm : array_like, shape (N, 6)
        Target strut lengths of each start, mm.
    position_guess_mm : ndarray, shape (N, 3)
        Starting ring centres, mm.
    rotation_guess : ndarray, shape (N, 3, 3)
        Starting ring rotations.
    groups : ndarray of int, shape (N,)
        Starts that stand or fall together (e.g. the candidate poses of one length set).
    max_iterations_together : int
        Iterations allowed to the first, common batch.

    Returns
    -------
    (position_mm, rotation, converged) : ndarray (N, 3), ndarray (N, 3, 3), ndarray (N,)
        Where ``converged`` is false the pose is the start.
    """
    target = np.asarray(lengths_mm, dtype=np.float64)
    try:
        poses = solve_poses(
            frame,
            target,
            position_guess_mm,
            rotation_guess,
            max_iterations=max_iterations_together,
            field=None,
        )
        return poses.position_mm, poses.rotation, np.ones(groups.size, dtype=bool)
    except UnreachableLengthsError:
        pass
    p, r = position_guess_mm.copy(), rotation_guess.copy()
    converged = np.zeros(groups.size, dtype=bool)
    for k in np.unique(groups):
        idx = np.nonzero(groups == k)[0]
        try:
            poses = solve_poses(
                frame, target[idx], position_guess_mm[idx], rotation_guess[idx], field=None
            )
        except UnreachableLengthsError:
            continue
        p[idx], r[idx], converged[idx] = poses.position_mm, poses.rotation, True
    return p, r, converged
