"""Direct kinematics: the distal ring pose from six strut lengths, by Newton's method.

The unknowns are the pose ``(p, R)`` (``p = GG1`` in mm, ``R = [e_u e_v e_w]``). The residual
of strut k is ``|p + R b_k - a_k| - L_k`` (eq 29). A Newton step solves ``J [dp, dw] = -r`` and
updates ``p <- p + dp``, ``R <- exp(dw) R``, so R stays a rotation to rounding. Row k of the
analytic Jacobian is ``[n_k, (R b_k) x n_k]`` with ``n_k`` the unit strut vector. Iteration
stops when every strut is within ``tolerance_mm`` (default 1e-10 mm) of its length.

Newton converges to the assembly mode nearest its starting pose; choosing that start is the job of
:mod:`gsfixator_core.kinematics.motion` (continuation) and :mod:`gsfixator_core.kinematics.modes`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gsfixator_core import kernels
from gsfixator_core.errors import UnreachableLengthsError
from gsfixator_core.geometry.frame import Frame
from gsfixator_core.geometry.rotation import FloatArray
from gsfixator_core.kernels import poses_of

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
    p, r, batch = poses_of(position_mm, rotation)
    j = kernels.jacobians(p, r, frame.strut_proximal_mm, frame.strut_distal_mm)
    return j.reshape(batch + j.shape[1:])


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
    return determinants_of(dimensionless_jacobian(frame, position_mm, rotation))


def determinants_of(j: FloatArray) -> FloatArray:
    """Determinants of (dimensionless) Jacobians (..., 6, 6), shape (...)
    (:func:`gsfixator_core.kernels.determinants`: LU with partial pivoting)."""
    flat = kernels.plain(j, j.shape).reshape(-1, 6, 6)
    out: FloatArray = kernels.determinants(flat).reshape(j.shape[:-2])
    return out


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
    target = np.asarray(lengths_mm, dtype=np.float64)
    n = 1 if target.ndim == 1 else target.shape[0]
    target = kernels.plain(target, (n, 6))
    p = kernels.plain(position_guess_mm, (n, 3))
    r = kernels.plain(rotation_guess, (n, 3, 3))
    # Iterate past the tolerance until rounding stalls the residual: one more quadratic step
    # takes the pose error from cond(J) * tolerance down to rounding.
    polish_mm = tolerance_mm * 1e-3
    p, r, iterations, err = kernels.newton_poses(
        target, p, r, frame.strut_proximal_mm, frame.strut_distal_mm, polish_mm, max_iterations
    )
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
