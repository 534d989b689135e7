"""The correction as the patient really delivers it: the rounded scale readings, the poses
they produce, and the speeds of the points of interest on each day.

A prescription gives scale readings rounded to each strut's graduation. They set lengths a
little off the planned ones, so the bone moves a little off the planned pose, and by whole
graduations: a point's speed on a day is the distance it travels over that day's
adjustments **in the poses the set readings produce** (direct kinematics), never in the
unrounded plan. Every limit is checked on those poses.

Points of interest, in the distal fragment frame (origin at the distal fragment end ``G1'``,
axes ``u'v'w'``): the distal fragment end itself, eight points on its cortex at the fracture
level (:func:`gsfixator_core.checks.path_checks.cortex_points_mm`) and the structures at risk.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import overload

import numpy as np

from gsfixator_core.checks.path_checks import cortex_points_mm, day_speeds_mm_per_day
from gsfixator_core.errors import FixatorError, InvalidInputError
from gsfixator_core.geometry.frame import Frame
from gsfixator_core.geometry.rotation import FloatArray
from gsfixator_core.kinematics.forward import solve_poses
from gsfixator_core.kinematics.motion import Motion, pose_distance_mm
from gsfixator_core.kinematics.mounting import Mounting
from gsfixator_core.planning.options import CorrectionOptions
from gsfixator_core.planning.struts import StrutAssignment, StrutCatalogue, assign_struts

__all__ = [
    "Delivery",
    "PointsOfInterest",
    "delivered",
    "delivered_many",
    "point_paths_mm",
    "points_of_interest",
    "rounding_errors_mm",
    "step_labels",
    "step_speeds_mm_per_day",
]


class _StepLabels(Sequence[str]):
    """How errors and warnings name steps 0..n, each worded only when one is read (a
    candidate schedule that is weighed and dropped names none)."""

    def __init__(self, day: np.ndarray, slot: np.ndarray) -> None:
        self._day = day
        self._slot = slot

    def __len__(self) -> int:
        return int(self._day.shape[0])

    @overload
    def __getitem__(self, i: int) -> str: ...

    @overload
    def __getitem__(self, i: slice) -> Sequence[str]: ...

    def __getitem__(self, i: int | slice) -> str | Sequence[str]:
        if isinstance(i, slice):
            return [self[k] for k in range(len(self))[i]]
        k = range(len(self))[i]  # an IndexError past the end, like a list's
        if k == 0:
            return "mounting (step 0)"
        return f"step {k} (day {self._day[k]}, adjustment {self._slot[k]})"


def step_labels(day: np.ndarray, slot: np.ndarray) -> Sequence[str]:
    """The name of each step 0..n in errors and warnings: "mounting (step 0)", then
    "step i (day d, adjustment s)" from the calendar ``day``, ``slot`` (shape (n + 1,))."""
    return _StepLabels(day, slot)


@dataclass(frozen=True, eq=False)
class PointsOfInterest:
    """The points whose speed is limited.

    Attributes
    ----------
    names : tuple of str
        As the prescription names them: the distal fragment end first, then the cortex, then
        the structures at risk.
    local_mm : ndarray, shape (P, 3)
        Positions in the distal fragment frame, mm.
    limits_mm_per_day : ndarray, shape (P,)
        Each point's rate limit, mm/day.
    own_limit : ndarray of bool, shape (P,)
        The point is a structure at risk with a limit of its own (the pace rule bounds it
        more tightly).
    """

    names: tuple[str, ...]
    local_mm: FloatArray
    limits_mm_per_day: FloatArray
    own_limit: np.ndarray


def points_of_interest(options: CorrectionOptions, bone_diameter_mm: float) -> PointsOfInterest:
    """The distal fragment end, the eight cortex points of a bone of ``bone_diameter_mm``
    (limited like the end, ``max_rate_mm_per_day``; named ``options.cortex_names`` or by
    angle) and the structures at risk (their own limit, or ``max_rate_mm_per_day``)."""
    cortex = cortex_points_mm(bone_diameter_mm)
    cortex_names = options.cortex_names or tuple(
        f"the cortex at {45 * k} deg from u'" for k in range(8)
    )
    if len(cortex_names) != 8:
        raise InvalidInputError("cortex_names must name the 8 cortex points", field="cortex_names")
    names = (
        ("the distal fragment end",)
        + tuple(cortex_names)
        + tuple(p.name for p in options.structures_at_risk)
    )
    local = np.concatenate(
        [
            np.zeros((1, 3)),
            cortex,
            np.array([list(p.position_mm) for p in options.structures_at_risk]).reshape(-1, 3),
        ]
    )
    default = options.max_rate_mm_per_day
    limits = np.array(
        [default] * 9
        + [
            default if p.max_rate_mm_per_day is None else p.max_rate_mm_per_day
            for p in options.structures_at_risk
        ]
    )
    own = np.array(
        [False] * 9 + [p.max_rate_mm_per_day is not None for p in options.structures_at_risk]
    )
    return PointsOfInterest(names, local, limits, own)


def point_paths_mm(
    mounting: Mounting, position_mm: FloatArray, rotation: FloatArray, local_mm: FloatArray
) -> FloatArray:
    """Positions in ``Gxyz`` of points of the distal fragment frame at each pose, shape
    (n + 1, P, 3), mm.

    A point ``x'`` is at ``G1'_i + B_i x'``, ``B_i`` the distal bone rotation (eq 74) and
    ``G1'_i`` the distal fragment end (eq 69).
    """
    bone = mounting.distal_bone_rotation(rotation)
    end = mounting.distal_fragment_end_mm(position_mm, rotation)
    out: FloatArray = end[:, None, :] + np.einsum("nij,pj->npi", bone, local_mm)
    return out


@dataclass(frozen=True, eq=False)
class Delivery:
    """What the struts are set to at every step, and where that puts the bone.

    Attributes
    ----------
    struts : StrutAssignment or None
        Sizes and strut changes; ``None`` without a catalogue.
    readings_mm : ndarray, shape (n + 1, 6), or None
        Scale readings rounded to each size's graduation, mm.
    set_lengths_mm : ndarray, shape (n + 1, 6)
        Joint-to-joint lengths the readings set (the planned lengths without a catalogue), mm.
    position_mm : ndarray, shape (n + 1, 3)
        The distal ring centre those lengths hold (direct kinematics from the planned pose), mm.
    rotation : ndarray, shape (n + 1, 3, 3)
        The distal ring orientation they hold.
    paths_mm : ndarray, shape (n + 1, P, 3)
        The points of interest in those poses, mm.
    empty_steps : tuple of int
        Adjustments (1..n) at which no reading changes and no strut is exchanged.
    """

    struts: StrutAssignment | None
    readings_mm: FloatArray | None
    set_lengths_mm: FloatArray
    position_mm: FloatArray
    rotation: FloatArray
    paths_mm: FloatArray
    empty_steps: tuple[int, ...]


def rounding_errors_mm(
    frame: Frame, mounting: Mounting, motion: Motion, delivery: Delivery
) -> tuple[FloatArray, FloatArray]:
    """How far the set readings put the bone from the planned motion at each step: the
    distance of the distal fragment end from the planned one, and the largest distal joint
    displacement from the planned pose, each shape (n + 1,), mm. Made for the schedule
    chosen, not for every candidate weighed."""
    position, rotation = delivery.position_mm, delivery.rotation
    rounding = np.linalg.norm(
        mounting.distal_fragment_end_mm(position, rotation) - motion.distal_fragment_end_mm,
        axis=-1,
    )
    rounding_joint = pose_distance_mm(
        frame, position, rotation, motion.position_mm, motion.rotation
    )
    return rounding, rounding_joint


def step_speeds_mm_per_day(delivery: Delivery, day: np.ndarray) -> FloatArray:
    """Each point's speed on the day of each step 0..n, shape (n + 1, P): the distance it
    travels over that day's adjustments in the delivered poses (0 at step 0), mm/day. Made
    for the schedule chosen."""
    paths = delivery.paths_mm
    n = paths.shape[0] - 1
    days, per_day = day_speeds_mm_per_day(paths, day)
    speed = np.zeros((n + 1, paths.shape[1]))
    if n:
        speed[1:] = per_day[np.searchsorted(days, day[1:])]
    return speed


def delivered(
    frame: Frame,
    mounting: Mounting,
    catalogue: StrutCatalogue | None,
    motion: Motion,
    day: np.ndarray,
    slot: np.ndarray,
    points: PointsOfInterest,
    *,
    initial_sizes: tuple[str, ...] | None,
    initial_readings_mm: tuple[float, ...] | None = None,
) -> Delivery:
    """The readings of a planned motion and the poses and speeds they really give.

    Parameters
    ----------
    frame : Frame
    mounting : Mounting
    catalogue : StrutCatalogue or None
        Without one the planned lengths are taken as set (no rounding).
    motion : Motion
        The planned steps 0..n.
    day, slot : ndarray of int, shape (n + 1,)
        The calendar (days group the speeds; both name steps in errors).
    points : PointsOfInterest
    initial_sizes : tuple of 6 str or None
        The sizes the struts start on (a revision keeps its parent's; the frame as read its
        own).
    initial_readings_mm : tuple of 6 float or None
        The readings step 0 shows (the frame as read), exactly as read; ``None`` rounds step
        0 like every other step.

    Raises
    ------
    StrutRangeError
        A length no size of the catalogue holds.
    UnreachableLengthsError
        The set lengths hold no pose near the planned one.
    """
    (out,) = delivered_many(
        frame,
        mounting,
        catalogue,
        [(motion, day, slot)],
        points,
        initial_sizes=initial_sizes,
        initial_readings_mm=initial_readings_mm,
    )
    if isinstance(out, FixatorError):
        raise out
    return out


def delivered_many(
    frame: Frame,
    mounting: Mounting,
    catalogue: StrutCatalogue | None,
    schedules: Sequence[tuple[Motion, np.ndarray, np.ndarray]],
    points: PointsOfInterest,
    *,
    initial_sizes: tuple[str, ...] | None,
    initial_readings_mm: tuple[float, ...] | None = None,
) -> list[Delivery | FixatorError]:
    """:func:`delivered` of several schedules ``(motion, day, slot)``, their direct kinematics
    and points in one batch: the delivery each would have alone, or the error it would raise
    (``StrutRangeError``, ``UnreachableLengthsError``)."""
    # The readings of each, and the lengths they set.
    sets: list[tuple[StrutAssignment | None, FloatArray | None, FloatArray] | FixatorError] = []
    for motion, day, slot in schedules:
        if catalogue is None:
            sets.append((None, None, motion.lengths_mm))
            continue
        try:
            struts = assign_struts(
                catalogue,
                motion.lengths_mm,
                initial_sizes=initial_sizes,
                step_label=step_labels(day, slot),
            )
        except FixatorError as error:
            sets.append(error)
            continue
        readings = catalogue.reading_mm(struts.size_index, motion.lengths_mm)
        if initial_readings_mm is not None:
            readings[0] = initial_readings_mm
        sets.append((struts, readings, catalogue.length_of_reading_mm(struts.size_index, readings)))
    # The poses those lengths hold, from the planned ones (one batch; a batch that fails is
    # solved schedule by schedule, for each one's own error).
    solved = [k for k, v in enumerate(sets) if not isinstance(v, FixatorError)]
    poses: dict[int, tuple[FloatArray, FloatArray] | FixatorError] = {}
    if catalogue is None:
        poses = {k: (schedules[k][0].position_mm, schedules[k][0].rotation) for k in solved}
    elif solved:
        try:
            actual = solve_poses(
                frame,
                np.concatenate([_set_lengths(sets[k]) for k in solved]),
                np.concatenate([schedules[k][0].position_mm for k in solved]),
                np.concatenate([schedules[k][0].rotation for k in solved]),
                field="correction",
            )
            first = 0
            for k in solved:
                rows = slice(first, first + schedules[k][0].lengths_mm.shape[0])
                first = rows.stop
                poses[k] = (actual.position_mm[rows], actual.rotation[rows])
        except FixatorError:
            for k in solved:
                m = schedules[k][0]
                try:
                    one = solve_poses(
                        frame, _set_lengths(sets[k]), m.position_mm, m.rotation, field="correction"
                    )
                    poses[k] = (one.position_mm, one.rotation)
                except FixatorError as error:
                    poses[k] = error
    good = [k for k in solved if not isinstance(poses[k], FixatorError)]
    paths: dict[int, FloatArray] = {}
    if good:
        every = point_paths_mm(
            mounting,
            np.concatenate([_pose(poses[k])[0] for k in good]),
            np.concatenate([_pose(poses[k])[1] for k in good]),
            points.local_mm,
        )
        first = 0
        for k in good:
            rows = slice(first, first + schedules[k][0].lengths_mm.shape[0])
            first = rows.stop
            paths[k] = every[rows]
    out: list[Delivery | FixatorError] = []
    for k, made in enumerate(sets):
        if isinstance(made, FixatorError):
            out.append(made)
            continue
        pose = poses[k]
        if isinstance(pose, FixatorError):
            out.append(pose)
            continue
        assignment, shown, set_lengths = made
        empty: tuple[int, ...] = ()
        if shown is not None and assignment is not None:
            exchanged = {c.step for c in assignment.changes}
            unchanged = np.all(np.abs(np.diff(shown, axis=0)) < 1e-9, axis=1)
            empty = tuple(
                int(i) + 1 for i in np.flatnonzero(unchanged) if int(i) + 1 not in exchanged
            )
        out.append(
            Delivery(
                struts=assignment,
                readings_mm=shown,
                set_lengths_mm=set_lengths,
                position_mm=pose[0],
                rotation=pose[1],
                paths_mm=paths[k],
                empty_steps=empty,
            )
        )
    return out


def _set_lengths(
    made: tuple[StrutAssignment | None, FloatArray | None, FloatArray] | FixatorError,
) -> FloatArray:
    """The set lengths of a schedule whose readings were made."""
    assert not isinstance(made, FixatorError)
    return made[2]


def _pose(
    pose: tuple[FloatArray, FloatArray] | FixatorError,
) -> tuple[FloatArray, FloatArray]:
    """A pose that was solved."""
    assert not isinstance(pose, FixatorError)
    return pose
