"""Compiled kernels of the core's innermost arithmetic, on plain float64 (or complex) arrays.

A plan evaluates the struts (eq 29), the Jacobian and Rodrigues' formula on batches of 1 to a few
hundred poses, many times over: as numpy calls, the time went to the calls, not the arithmetic.
These are the only implementations of those equations; the public functions
(:meth:`gsfixator_core.geometry.frame.Frame.struts`,
:func:`gsfixator_core.geometry.rotation.exp_so3`,
:func:`gsfixator_core.kinematics.forward.jacobian`,
:func:`gsfixator_core.kinematics.forward.solve_poses`) shape their arguments and call them. The same
holds for the pace of a schedule on its delivered poses
(:func:`gsfixator_core.planning.pace.pace_of`: the day ends, day speeds, runs of days and whole
mean of every point), which each candidate of the fewest-days search needs, and for the
resultants of the assembly modes' eliminant
(:func:`gsfixator_core.kinematics.modes.eliminant.resultant`: tens to a thousand 6 x 6
Sylvester determinants a call) and the joint chains they are built on
(:func:`gsfixator_core.kinematics.modes.chain.build_chains`). The condition numbers
stay numpy's batched ``eigvalsh``: a 6 x 6 eigenvalue problem costs more arithmetic than call
overhead, and a compiled Jacobi sweep measured no faster.

The package holds a module per kind: :mod:`.poses` (struts, rotations, Jacobians, Newton),
:mod:`.products` (products of stacks of 3 x 3 matrices), :mod:`.pace` (a schedule's pace),
:mod:`.bone_ends` (the separation of the bone ends), :mod:`.continuation` (a path's steps
against their tangents), :mod:`.eliminant` (the assembly modes'
joint chains and resultants) and
:mod:`.linear` (the Gaussian elimination the Newton step and the resultants share).

They are compiled by numba (``@njit(cache=True)``) once per machine and kept on disk; a
process loads them from there. :func:`warm_up` compiles or loads every kernel, and the
service calls it when a worker starts (``gsfixator serve``, ``gsfixator migrate`` and the
app's start-up), never on a patient's request. The cache lives in ``NUMBA_CACHE_DIR`` when
set (e.g. in a container), else next to this file when that is writable, else in the user's
cache directory, else in the temporary directory.

Every kernel is sequential and IEEE exact (no ``fastmath``, no threads): the results differ
from the earlier numpy expressions only in the order of a few additions, in the last bits.
They release the GIL (``nogil``), so that while a plan's batch is being solved the process's
event loop can still answer (e.g. refuse a request it has no room for).
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = [
    "angle_rotations",
    "chain_matrices",
    "companion_matrices",
    "day_end_steps",
    "determinants",
    "end_separations",
    "jacobians",
    "matrix_products",
    "matrix_vector_products",
    "newton_poses",
    "pace_figures",
    "plain",
    "poses_of",
    "resultants",
    "rotation_logs",
    "root_discs",
    "scaled_motions",
    "step_strays",
    "rotation_matrices",
    "struts",
    "triangle_poses",
    "warm_up",
]


def _cache_directory() -> None:
    """Point numba's cache at a writable directory when this package's is not and none is
    set: the user's cache directory if writable, else one in the temporary directory (an
    installed wheel in a read-only site-packages, a container without a home)."""
    if os.environ.get("NUMBA_CACHE_DIR") or os.access(Path(__file__).parent, os.W_OK):
        return
    try:
        home_cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    except RuntimeError:  # no home directory to be found
        home_cache = None
    if home_cache is not None and home_cache.is_dir() and os.access(home_cache, os.W_OK):
        return  # numba's own fallback, the user-wide cache, works
    os.environ["NUMBA_CACHE_DIR"] = str(Path(tempfile.gettempdir()) / "gsfixator-numba")


_cache_directory()

# The kernels' modules import numba only now, once its cache directory is settled.
from gsfixator_core.kernels.bone_ends import end_separations  # noqa: E402
from gsfixator_core.kernels.continuation import scaled_motions, step_strays  # noqa: E402
from gsfixator_core.kernels.eliminant import (  # noqa: E402
    chain_matrices,
    companion_matrices,
    resultants,
    root_discs,
)
from gsfixator_core.kernels.linear import determinants  # noqa: E402
from gsfixator_core.kernels.pace import day_end_steps, pace_figures  # noqa: E402
from gsfixator_core.kernels.poses import (  # noqa: E402
    angle_rotations,
    jacobians,
    newton_poses,
    rotation_logs,
    rotation_matrices,
    struts,
    triangle_poses,
)
from gsfixator_core.kernels.products import (  # noqa: E402
    matrix_products,
    matrix_vector_products,
)


def plain(values: object, shape: tuple[int, ...]) -> np.ndarray:
    """``values`` broadcast to ``shape`` as a C-ordered, writable float64 array (the one layout
    the kernels are compiled for: any other would compile them again), copied only if needed."""
    a = np.asarray(values, dtype=np.float64)
    if a.shape == shape and a.flags.c_contiguous and a.flags.writeable:
        return a
    return np.array(np.broadcast_to(a, shape), dtype=np.float64, order="C")


def poses_of(
    position_mm: object, rotation: object
) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
    """Poses broadcast and flattened for the kernels: ``(p (N, 3), r (N, 3, 3), shape)``
    (:func:`plain`), ``shape`` the broadcast batch shape ``(...)`` of ``position_mm``
    (..., 3) and ``rotation`` (..., 3, 3)."""
    p = np.asarray(position_mm, dtype=np.float64)
    r = np.asarray(rotation, dtype=np.float64)
    batch = p.shape[:-1]
    if batch != r.shape[:-2]:
        batch = np.broadcast_shapes(batch, r.shape[:-2])
    count = math.prod(batch)
    return (
        plain(p, batch + (3,)).reshape(count, 3),
        plain(r, batch + (3, 3)).reshape(count, 3, 3),
        batch,
    )


def warm_up() -> None:
    """Compile (or load from the cache) every kernel for the types the core calls them with,
    so that no request pays for it: poses, lengths and Jacobians are always C-ordered writable
    float64 (:func:`plain`); a frame's joints may also be read-only (the service shares its
    frames between requests)."""
    joints_a = np.array([[100.0, 0.0, 0.0], [100.0, 0.0, 0.0], [-50.0, 86.6, 0.0]] * 2)
    joints_b = np.array([[50.0, 86.6, 0.0], [-100.0, 0.0, 0.0], [-100.0, 0.0, 0.0]] * 2)
    frozen_a, frozen_b = joints_a.copy(), joints_b.copy()
    frozen_a.flags.writeable = frozen_b.flags.writeable = False
    p = np.array([[0.0, 0.0, 200.0]])
    r = rotation_matrices(np.array([[0.0, 0.0, 0.5]]))
    for a, b in ((joints_a, joints_b), (frozen_a, frozen_b)):
        _, _, length = struts(p, r, a, b)
        jacobians(p, r, a, b)
        newton_poses(length, p, r, a, b, 1e-13, 2)
    triangle_poses(joints_b[:3].copy(), joints_b[None, :3].copy())
    paths = np.zeros((3, 2, 3))
    day = np.array([0, 1, 2], dtype=np.int64)
    pace_figures(paths, day, 1, 2, 1)
    day_end_steps(day, 1, 2)
    k23 = np.ones((1, 3, 3))
    for kind in (np.float64, np.complex128):
        resultants(k23, np.ones((1, 2, 3), dtype=kind), np.ones((1, 2, 3), dtype=kind))
    joints = joints_a[:3].copy()
    chain_matrices(
        np.full((1, 6), 150.0),
        np.array([0, 2, 4], dtype=np.int64),
        np.array([1, 3, 5], dtype=np.int64),
        joints,
        np.eye(3),
        np.ones(3),
        np.ones((3, 3, 2)),
        np.ones(3),
        1.0,
        1e-3,
        np.eye(3),
    )
    stack = np.ones((2, 3, 3))
    matrix_products(stack, stack, 2)
    matrix_vector_products(stack, np.ones((1, 3)), 2)
    ends = np.zeros((1, 3))
    axes = np.array([[0.0, 0.0, 1.0]])
    disc = np.zeros((1, 2))
    disc.flags.writeable = False  # the bone-end check's unit disc is shared, read-only
    end_separations(ends, axes, ends, axes, 1.0, disc)
    rotation_logs(r)
    determinants(np.eye(6)[None].copy())
    j6 = np.eye(6)[None].copy()
    step_strays(
        j6, np.ones((2, 6)), np.zeros((1, 3)), np.zeros((1, 3)),
        np.zeros(1, dtype=np.int64), np.ones(1, dtype=np.int64), 1.0, 0.1,
    )  # fmt: skip
    scaled_motions(np.zeros((1, 3)), np.zeros((1, 3)), 1.0)
    angle_rotations(np.zeros(1), np.zeros(1), np.zeros(1))
    g = np.ones((1, 9))
    companion, _, slack, lead = companion_matrices(g, np.ones(1), 100.0, 1e-14)
    root_discs(g, np.linalg.eigvals(companion).astype(np.complex128), slack, lead, 2.0)
