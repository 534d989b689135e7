"""Compiled kernels of the core's innermost arithmetic, on plain float64 arrays.

A plan evaluates the struts (eq 29), the Jacobian and Rodrigues' formula on batches of 1 to a few
hundred poses, many times over: as numpy calls, the time went to the calls, not the arithmetic.
These are the only implementations of those equations; the public functions
(:meth:`gsfixator_core.geometry.frame.Frame.struts`,
:func:`gsfixator_core.geometry.rotation.exp_so3`,
:func:`gsfixator_core.kinematics.forward.jacobian`,
:func:`gsfixator_core.kinematics.forward.solve_poses`) shape their arguments and call them. The same
holds for the pace of a schedule on its delivered poses
(:func:`gsfixator_core.planning.pace.pace_of`: the day ends, day speeds, runs of days and whole
mean of every point), which each candidate of the fewest-days search needs. The condition numbers
stay numpy's batched ``eigvalsh``: a 6 x 6 eigenvalue problem costs more arithmetic than call
overhead, and a compiled Jacobi sweep measured no faster.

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
    "day_end_steps",
    "pace_figures",
    "poses_of",
    "jacobians",
    "newton_poses",
    "plain",
    "rotation_matrices",
    "struts",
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

from numba import njit  # noqa: E402  (after the cache directory is settled)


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


#: Newton backtracking halves a step at most this many times before the pose counts as stalled.
_HALVINGS = 12


@njit(cache=True, nogil=True)
def _struts_into(
    p: np.ndarray,
    r: np.ndarray,
    proximal: np.ndarray,
    distal: np.ndarray,
    arm: np.ndarray,
    v: np.ndarray,
    length: np.ndarray,
) -> None:
    """Eq 29 at one pose: arms ``R b_k``, strut vectors ``p + R b_k - a_k`` and lengths."""
    for k in range(proximal.shape[0]):
        s = 0.0
        for i in range(3):
            a_i = r[i, 0] * distal[k, 0] + r[i, 1] * distal[k, 1] + r[i, 2] * distal[k, 2]
            arm[k, i] = a_i
            v_i = p[i] + a_i - proximal[k, i]
            v[k, i] = v_i
            s += v_i * v_i
        length[k] = math.sqrt(s)


@njit(cache=True, nogil=True)
def struts(
    p: np.ndarray, r: np.ndarray, proximal: np.ndarray, distal: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq 29 at N poses ``p`` (N, 3), ``r`` (N, 3, 3) of the joints ``proximal`` ``a_k`` and
    ``distal`` ``b_k`` (m, 3), mm: arms (N, m, 3), vectors (N, m, 3), lengths (N, m)."""
    n, m = p.shape[0], proximal.shape[0]
    arm = np.empty((n, m, 3))
    v = np.empty((n, m, 3))
    length = np.empty((n, m))
    for q in range(n):
        _struts_into(p[q], r[q], proximal, distal, arm[q], v[q], length[q])
    return arm, v, length


@njit(cache=True, nogil=True)
def _rotation_into(x: float, y: float, z: float, out: np.ndarray) -> None:
    """Rodrigues' formula ``R = I + a [w]x + b [w]x^2``, ``a = sin(t) / t``,
    ``b = (1 - cos t) / t^2``, ``t = |w|``; below ``t = 1e-6`` rad the Taylor series
    ``a = 1 - t^2 / 6``, ``b = 1/2 - t^2 / 24`` keeps the precision ``sin(t) / t`` loses."""
    t2 = x * x + y * y + z * z
    if t2 < 1e-12:
        a = 1.0 - t2 / 6.0
        b = 0.5 - t2 / 24.0
    else:
        t = math.sqrt(t2)
        a = math.sin(t) / t
        b = (1.0 - math.cos(t)) / t2
    out[0, 0] = 1.0 + b * (x * x - t2)
    out[0, 1] = b * x * y - a * z
    out[0, 2] = b * x * z + a * y
    out[1, 0] = b * x * y + a * z
    out[1, 1] = 1.0 + b * (y * y - t2)
    out[1, 2] = b * y * z - a * x
    out[2, 0] = b * x * z - a * y
    out[2, 1] = b * y * z + a * x
    out[2, 2] = 1.0 + b * (z * z - t2)


@njit(cache=True, nogil=True)
def rotation_matrices(w: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) of rotation vectors ``w`` (N, 3), rad (Rodrigues)."""
    out = np.empty((w.shape[0], 3, 3))
    for q in range(w.shape[0]):
        _rotation_into(w[q, 0], w[q, 1], w[q, 2], out[q])
    return out


@njit(cache=True, nogil=True)
def _jacobian_into(arm: np.ndarray, v: np.ndarray, length: np.ndarray, j: np.ndarray) -> None:
    """Row k ``[n_k, (R b_k) x n_k]`` of the Jacobian, ``n_k = v_k / L_k`` the unit strut."""
    for k in range(arm.shape[0]):
        n0 = v[k, 0] / length[k]
        n1 = v[k, 1] / length[k]
        n2 = v[k, 2] / length[k]
        j[k, 0] = n0
        j[k, 1] = n1
        j[k, 2] = n2
        j[k, 3] = arm[k, 1] * n2 - arm[k, 2] * n1
        j[k, 4] = arm[k, 2] * n0 - arm[k, 0] * n2
        j[k, 5] = arm[k, 0] * n1 - arm[k, 1] * n0


@njit(cache=True, nogil=True)
def jacobians(p: np.ndarray, r: np.ndarray, proximal: np.ndarray, distal: np.ndarray) -> np.ndarray:
    """Jacobians (N, m, 6) of the strut lengths by ``(p, w)`` at N poses (see
    :func:`gsfixator_core.kinematics.forward.jacobian`)."""
    n, m = p.shape[0], proximal.shape[0]
    arm = np.empty((m, 3))
    v = np.empty((m, 3))
    length = np.empty(m)
    out = np.empty((n, m, 6))
    for q in range(n):
        _struts_into(p[q], r[q], proximal, distal, arm, v, length)
        _jacobian_into(arm, v, length, out[q])
    return out


@njit(cache=True, nogil=True)
def _newton_step(j: np.ndarray, residual: np.ndarray, a: np.ndarray, x: np.ndarray) -> bool:
    """``x = -J^-1 r`` by Gaussian elimination with partial pivoting (what LAPACK's gesv
    does), ``a`` a scratch copy of ``J``; false (no step) when ``J`` is singular."""
    size = j.shape[0]
    a[:, :] = j
    for i in range(size):
        x[i] = -residual[i]
    for c in range(size):
        pivot = c
        for i in range(c + 1, size):
            if abs(a[i, c]) > abs(a[pivot, c]):
                pivot = i
        if a[pivot, c] == 0.0:
            return False
        if pivot != c:
            for k in range(size):
                a[c, k], a[pivot, k] = a[pivot, k], a[c, k]
            x[c], x[pivot] = x[pivot], x[c]
        for i in range(c + 1, size):
            f = a[i, c] / a[c, c]
            for k in range(c + 1, size):
                a[i, k] -= f * a[c, k]
            x[i] -= f * x[c]
    for i in range(size - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, size):
            s -= a[i, k] * x[k]
        x[i] = s / a[i, i]
    return True


@njit(cache=True, nogil=True)
def _newton_one(
    target: np.ndarray,
    p: np.ndarray,
    r: np.ndarray,
    proximal: np.ndarray,
    distal: np.ndarray,
    polish_mm: float,
    max_iterations: int,
    work: np.ndarray,
) -> tuple[int, float]:
    """Damped Newton on one pose, ``p`` and ``r`` updated in place: steps ``-J^-1 r``, each
    halved until the largest strut residual falls; stops below ``polish_mm``, at
    ``max_iterations``, at a strut of zero length (no direction: no step is defined), at an
    exactly singular Jacobian (a least-squares step there cost half the kernels' compile
    time for a case rounding all but never produces) or when
    no halving lowers the residual (the rounding floor). ``work`` is scratch space of
    ``27 m + 27`` floats. Returns the iterations taken and the largest residual left, mm."""
    m = proximal.shape[0]
    # Scratch arrays as views of one buffer: a pose allocates nothing.
    arm = work[0 : 3 * m].reshape((m, 3))
    v = work[3 * m : 6 * m].reshape((m, 3))
    arm_n = work[6 * m : 9 * m].reshape((m, 3))
    v_n = work[9 * m : 12 * m].reshape((m, 3))
    j = work[12 * m : 18 * m].reshape((m, 6))
    a = work[18 * m : 24 * m].reshape((m, 6))
    length = work[24 * m : 25 * m]
    length_n = work[25 * m : 26 * m]
    residual = work[26 * m : 27 * m]
    step = work[27 * m : 27 * m + 6]
    r_step = work[27 * m + 6 : 27 * m + 15].reshape((3, 3))
    r_n = work[27 * m + 15 : 27 * m + 24].reshape((3, 3))
    p_n = work[27 * m + 24 : 27 * m + 27]
    _struts_into(p, r, proximal, distal, arm, v, length)
    err = 0.0
    for k in range(m):
        residual[k] = length[k] - target[k]
        err = max(err, abs(residual[k]))
    iterations = 0
    while err >= polish_mm and iterations < max_iterations:
        if length.min() <= 0.0:
            break
        _jacobian_into(arm, v, length, j)
        if not _newton_step(j, residual, a, step):
            break  # an exactly singular Jacobian: no step is defined from here either
        scale = 1.0
        accepted = False
        err_n = err
        for _ in range(_HALVINGS):
            for i in range(3):
                p_n[i] = p[i] + scale * step[i]
            _rotation_into(scale * step[3], scale * step[4], scale * step[5], r_step)
            for i in range(3):
                for c in range(3):
                    r_n[i, c] = (
                        r_step[i, 0] * r[0, c] + r_step[i, 1] * r[1, c] + (r_step[i, 2] * r[2, c])
                    )
            _struts_into(p_n, r_n, proximal, distal, arm_n, v_n, length_n)
            err_n = 0.0
            for k in range(m):
                err_n = max(err_n, abs(length_n[k] - target[k]))
            if err_n < err:
                accepted = True
                break
            scale /= 2.0
        if not accepted:
            break
        p[:] = p_n
        r[:, :] = r_n
        arm[:, :] = arm_n
        v[:, :] = v_n
        length[:] = length_n
        for k in range(m):
            residual[k] = length[k] - target[k]
        err = err_n
        iterations += 1
    return iterations, err


@njit(cache=True, nogil=True)
def newton_poses(
    target: np.ndarray,
    p: np.ndarray,
    r: np.ndarray,
    proximal: np.ndarray,
    distal: np.ndarray,
    polish_mm: float,
    max_iterations: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_newton_one` on N poses from the guesses ``p`` (N, 3), ``r`` (N, 3, 3) to the
    lengths ``target`` (N, m), mm: poses, iterations (N,) and largest residuals (N,), mm."""
    n = target.shape[0]
    p_out = p.copy()
    r_out = r.copy()
    iterations = np.zeros(n, dtype=np.int64)
    err = np.empty(n)
    work = np.empty(27 * proximal.shape[0] + 27)
    for q in range(n):
        iterations[q], err[q] = _newton_one(
            target[q], p_out[q], r_out[q], proximal, distal, polish_mm, max_iterations, work
        )
    return p_out, r_out, iterations, err


@njit(cache=True, nogil=True)
def _distance(a: np.ndarray, b: np.ndarray) -> float:
    """``|a - b|`` of two 3-vectors, its squares summed in order (as numpy's ``norm``)."""
    d0 = a[0] - b[0]
    d1 = a[1] - b[1]
    d2 = a[2] - b[2]
    return math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)


@njit(cache=True, nogil=True)
def _first_argmax(values: np.ndarray) -> np.ndarray:
    """Index of each column's largest value (the first of equals; a NaN counts as largest,
    as ``np.argmax`` has it), shape (P,)."""
    out = np.zeros(values.shape[1], dtype=np.int64)
    for c in range(values.shape[1]):
        best = values[0, c]
        if best != best:
            continue
        for i in range(1, values.shape[0]):
            v = values[i, c]
            if v != v:
                out[c] = i
                break
            if v > best:
                best = v
                out[c] = i
    return out


@njit(cache=True, nogil=True)
def day_end_steps(day: np.ndarray, first_day: int, count: int) -> np.ndarray:
    """The step each calendar day ends on, shape (count + 1,): index 0 is step 0 (before the
    first day), index ``d`` the last step on or before day ``first_day + d - 1`` (a day
    without one keeps the day before's); ``day`` (n + 1,) non-decreasing, step 0's
    ignored."""
    ends = np.zeros(count + 1, dtype=np.int64)
    step = 0
    for d in range(count):
        while step + 1 < day.shape[0] and day[step + 1] <= first_day + d:
            step += 1
        ends[d + 1] = step
    return ends


@njit(cache=True, nogil=True)
def pace_figures(
    paths: np.ndarray, day: np.ndarray, first_day: int, count: int, width: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The pace of points along ``paths`` (steps 0..n, (n + 1, P, 3), mm) on the calendar
    ``day`` (n + 1,; step 0's ignored, non-decreasing) of ``count`` days from ``first_day``,
    runs of ``width`` days: each point's travel on each day (count, P), its mean over each
    run of ``width`` consecutive days (count - width + 1, P), its whole travel run by run
    divided by ``count`` (P,), mm/day, and the index of each point's worst day and worst run
    (P,) (see :func:`gsfixator_core.planning.pace.pace_of`)."""
    points = paths.shape[1]
    ends = day_end_steps(day, first_day, count)
    speed = np.empty((count, points))
    for d in range(count):
        for q in range(points):
            speed[d, q] = _distance(paths[ends[d + 1], q], paths[ends[d], q])
    window = np.empty((count - width + 1, points))
    for d in range(count - width + 1):
        for q in range(points):
            window[d, q] = _distance(paths[ends[d + width], q], paths[ends[d], q]) / width
    mean = np.zeros(points)
    block = 0
    while block < count:
        last = min(block + width, count)
        for q in range(points):
            travel = _distance(paths[ends[last], q], paths[ends[block], q])
            mean[q] = travel if block == 0 else mean[q] + travel
        block = last
    for q in range(points):
        mean[q] = mean[q] / count
    return speed, window, mean, _first_argmax(speed), _first_argmax(window)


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
    paths = np.zeros((3, 2, 3))
    day = np.array([0, 1, 2], dtype=np.int64)
    pace_figures(paths, day, 1, 2, 1)
    day_end_steps(day, 1, 2)
