"""Checks along the path, at every step of a correction: what a surgeon must not meet mid-way.

Each function takes the poses the struts really produce (direct kinematics of the set
readings) and returns one figure per step, so the caller can both report it and compare it
with its limit:

- the points whose speed is limited: the distal fragment end, eight points on its cortex at
  the fracture level and the structures at risk, with where each day leaves them and their
  speed over each day;
- the bone ends: the smallest separation of the two fragment end discs (negative where they
  overlap);
- strut-strut clearance: the smallest distance between the axes of two struts that share no
  joint;
- joint angles: the angle between each strut and the normal of the ring it is jointed to.

Frames as in docs/conventions.md; lengths mm, angles deg.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from gsfixator_core import kernels
from gsfixator_core.geometry.frame import Frame
from gsfixator_core.geometry.rotation import FloatArray

#: Points on the rim of a fragment end disc sampled for the bone-end separation.
RIM_SAMPLES = 48
#: Rings of samples inside the disc (fractions of the radius), the centre included.
DISC_RINGS = (0.0, 0.5, 1.0)


def cortex_points_mm(bone_diameter_mm: float) -> FloatArray:
    """Eight points on the distal fragment's cortex at the fracture level, shape (8, 3), mm.

    In the distal fragment frame (origin at the distal fragment end ``G1'``, axes ``u'v'w'``):
    every 45 deg from ``u'``, at half the bone diameter from the fragment axis, ``w' = 0``.
    """
    angles = np.radians(np.arange(8) * 45.0)
    r = 0.5 * bone_diameter_mm
    return np.stack([r * np.cos(angles), r * np.sin(angles), np.zeros(8)], axis=1)


def day_end_positions_mm(
    paths_mm: FloatArray, day: np.ndarray, first_day: int, days: int
) -> FloatArray:
    """Where each point is at the end of each calendar day, shape (days + 1, P, 3), mm.

    Index 0 is step 0 (before the first day); index ``d`` the position after the last
    adjustment of day ``first_day + d - 1``, or the day before's on a day without one.

    Parameters
    ----------
    paths_mm : ndarray, shape (n + 1, P, 3)
        The points' positions at steps 0..n, mm.
    day : ndarray of int, shape (n + 1,)
        The (non-decreasing) day of each step (step 0's is ignored).
    first_day, days : int
        The calendar: its first day and how many days it has.
    """
    steps = kernels.day_end_steps(np.ascontiguousarray(day, dtype=np.int64), first_day, days)
    out: FloatArray = paths_mm[steps]
    return out


def day_speeds_mm_per_day(paths_mm: FloatArray, day: np.ndarray) -> tuple[np.ndarray, FloatArray]:
    """Each point's speed on each adjustment day: the distance between where the day's
    adjustments leave it and where the day before left it, mm/day.

    The poses between a day's adjustments last hours; what the tissue is moved by in a day
    is where the day ends against where it began (with one adjustment a day, the step).

    Parameters
    ----------
    paths_mm : ndarray, shape (n + 1, P, 3)
        The points' positions at steps 0..n, mm.
    day : ndarray of int, shape (n + 1,)
        The (non-decreasing) day of each step (step 0's is ignored).

    Returns
    -------
    days : ndarray of int, shape (D,)
        The adjustment days, in order.
    speed : ndarray, shape (D, P)
        Each point's travel over each of them, mm (= mm/day).
    """
    days = np.unique(day[1:])
    last = np.searchsorted(day[1:], days, side="right")
    before = np.concatenate([[0], last[:-1]])
    speed: FloatArray = np.linalg.norm(paths_mm[last] - paths_mm[before], axis=-1)
    return days, speed


def _unit_disc() -> FloatArray:
    """The samples of a disc of radius 1 in its plane: the centre, then each ring of
    ``DISC_RINGS`` at ``RIM_SAMPLES`` angles, shape (S, 2)."""
    angles = np.linspace(0.0, 2.0 * np.pi, RIM_SAMPLES, endpoint=False)
    unit = [np.zeros((1, 2))] + [
        f * np.stack([np.cos(angles), np.sin(angles)], axis=1) for f in DISC_RINGS if f > 0
    ]
    out: FloatArray = np.concatenate(unit)
    out.flags.writeable = False
    return out


_UNIT_DISC = _unit_disc()


def bone_end_separation_mm(
    proximal_end_mm: FloatArray,
    proximal_axis: FloatArray,
    distal_end_mm: FloatArray,
    distal_axis: FloatArray,
    bone_diameter_mm: float,
) -> FloatArray:
    """Smallest separation of the two fragment end discs at each step, mm; negative where one
    end runs into the other.

    The proximal fragment occupies the cylinder proximal of its end face (centre ``K``,
    ``proximal_axis`` pointing distally, out of it); the distal fragment the cylinder distal
    of its end face (centre ``G1'``, ``distal_axis`` = ``w'`` pointing distally, into it).
    Sampling each disc (centre, two rings, the rim) gives, for every sample over the other
    face, its signed height out of the other bone; the separation is the smallest of those.
    Where no sample lies over the other face the ends have slid past each other sideways and
    the separation is the smallest distance between the samples (positive).

    Parameters
    ----------
    proximal_end_mm, distal_end_mm : ndarray, shape (n, 3)
        ``K`` and ``G1'`` in ``Gxyz``, mm.
    proximal_axis, distal_axis : ndarray, shape (n, 3) or (3,)
        Unit axes of the fragments, pointing distally.
    bone_diameter_mm : float
    """
    n = proximal_end_mm.shape[0]
    out: FloatArray = kernels.end_separations(
        kernels.plain(proximal_end_mm, (n, 3)),
        kernels.plain(proximal_axis, (n, 3)),
        kernels.plain(distal_end_mm, (n, 3)),
        kernels.plain(distal_axis, (n, 3)),
        0.5 * bone_diameter_mm,
        _UNIT_DISC,
    )
    return out


def independent_strut_pairs(frame: Frame) -> tuple[tuple[int, int], ...]:
    """Pairs of struts (0-based) that share no joint: the pairs whose clearance is checked
    (two struts on one joint meet there by design)."""
    return tuple(
        (i, j)
        for i, j in combinations(range(6), 2)
        if frame.strut_proximal_index[i] != frame.strut_proximal_index[j]
        and frame.strut_distal_index[i] != frame.strut_distal_index[j]
    )


def segment_distances_mm(
    p0: FloatArray, p1: FloatArray, q0: FloatArray, q1: FloatArray
) -> FloatArray:
    """Smallest distance between segments ``p0 p1`` and ``q0 q1``, shape (...), mm.

    The closest points of two segments (clamped parameters, as in Ericson, Real-Time
    Collision Detection, 5.1.9), batched over the leading axes.
    """
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.einsum("...i,...i", d1, d1)
    e = np.einsum("...i,...i", d2, d2)
    f = np.einsum("...i,...i", d2, r)
    c = np.einsum("...i,...i", d1, r)
    b = np.einsum("...i,...i", d1, d2)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-12 * a * e, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = (b * s + f) / e
    t_clamped = np.clip(t, 0.0, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(t != t_clamped, np.clip((b * t_clamped - c) / a, 0.0, 1.0), s)
    gap = (p0 + s[..., None] * d1) - (q0 + t_clamped[..., None] * d2)
    out: FloatArray = np.linalg.norm(gap, axis=-1)
    return out


def strut_clearance_mm(
    frame: Frame, position_mm: FloatArray, rotation: FloatArray, joint_length_mm: float = 0.0
) -> tuple[FloatArray, FloatArray]:
    """Smallest distance between the axes of the bodies of struts that share no joint, at
    each pose.

    Parameters
    ----------
    frame : Frame
    position_mm : ndarray, shape (n, 3)
    rotation : ndarray, shape (n, 3, 3)
    joint_length_mm : float
        Where each body begins, from each joint centre along the strut, mm (at most 45 % of
        the strut's length): the slimmer joints of struts on neighbouring holes of a 6-6
        frame meet closer than the bodies' diameter by design, while bodies that cross
        still count.

    Returns
    -------
    clearance : ndarray, shape (n,)
        mm (axis to axis: struts touch where it is below their diameter).
    pair : ndarray of int, shape (n, 2)
        The two struts (1-based) of that distance.
    """
    pairs = np.array(independent_strut_pairs(frame))
    prox = np.broadcast_to(frame.strut_proximal_mm, (position_mm.shape[0], 6, 3))
    vectors = frame.strut_vectors_mm(position_mm, rotation)
    length = np.linalg.norm(vectors, axis=-1, keepdims=True)
    inset = np.minimum(joint_length_mm, 0.45 * length) * vectors / length
    start, end = prox + inset, prox + vectors - inset
    d = segment_distances_mm(
        start[:, pairs[:, 0]], end[:, pairs[:, 0]], start[:, pairs[:, 1]], end[:, pairs[:, 1]]
    )
    worst = np.argmin(d, axis=1)
    return d[np.arange(d.shape[0]), worst], pairs[worst] + 1


def joint_angles_deg(frame: Frame, position_mm: FloatArray, rotation: FloatArray) -> FloatArray:
    """Angle between each strut and the normal of each of its rings, shape (n, 6, 2), deg.

    ``[..., 0]`` at the proximal joint (against the proximal ring normal ``z``), ``[..., 1]`` at
    the distal joint (against the distal ring normal ``w``, the third column of the pose's
    rotation). A strut along its ring's normal is at 0 deg.
    """
    v = frame.strut_vectors_mm(position_mm, rotation)
    unit = v / np.linalg.norm(v, axis=-1, keepdims=True)
    proximal = np.degrees(np.arccos(np.clip(unit[..., 2], -1.0, 1.0)))
    w = rotation[..., :, 2]
    distal = np.degrees(np.arccos(np.clip(np.einsum("nsi,ni->ns", unit, w), -1.0, 1.0)))
    out: FloatArray = np.stack([proximal, distal], axis=-1)
    return out
