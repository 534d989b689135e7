"""Where a correction starts: the mounting pose the radiographs give, the pose the frame's strut
readings hold (:mod:`gsfixator_core.planning.frame_state`), or the pose its parent's last strut
settings hold (a revision), wherever that is.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from gsfixator_core.checks.plan_checks import PlanWarning
from gsfixator_core.errors import RevisionMismatchError, UnreachableLengthsError
from gsfixator_core.geometry.frame import Frame
from gsfixator_core.geometry.rotation import FloatArray
from gsfixator_core.kinematics.forward import solve_poses
from gsfixator_core.kinematics.motion import pose_distance_mm
from gsfixator_core.kinematics.mounting import Mounting
from gsfixator_core.planning.frame_state import (
    MountingConsistency,
    implied_deformity,
    mounting_consistency,
)
from gsfixator_core.planning.options import CorrectionOptions, off_graduation_struts

__all__ = [
    "REVISION_LIMIT_MM",
    "REVISION_WARNING_MM",
    "Start",
    "start_pose",
]

#: A revision whose measurements put the ring further than this from where the parent's
#: strut settings hold it gets a warning, mm.
REVISION_WARNING_MM = 1.0
#: ... and is refused beyond this, mm.
REVISION_LIMIT_MM = 10.0


#: The pose and strut lengths a correction starts from.
Start = tuple[FloatArray, FloatArray, FloatArray]


def start_pose(
    frame: Frame, mounting: Mounting, options: CorrectionOptions
) -> tuple[Start, list[PlanWarning], MountingConsistency | None]:
    """The pose and strut lengths a correction starts from, any warning about them, and how
    the frame's readings agree with the radiographs (when given).

    A new plan starts from the mounting pose, or, with ``options.frame_state``, from the
    pose the readings hold (:func:`gsfixator_core.planning.frame_state.mounting_consistency`). A
    revision starts from the pose its parent's last strut settings hold (direct kinematics
    from the mounting pose the new measurements describe), which must lie within
    ``REVISION_LIMIT_MM`` of that mounting pose (a warning beyond ``REVISION_WARNING_MM``).

    Parameters
    ----------
    frame : Frame
    mounting : Mounting
        From the (new) measurements.
    options : CorrectionOptions
        ``frame_state`` (with ``catalogue``), ``revision_of``, ``overrides``.

    Returns
    -------
    ((position_mm (3,), rotation (3, 3), lengths_mm (6,)), warnings, consistency or None)

    Raises
    ------
    RevisionMismatchError
        The settings hold the ring nowhere near the measured mounting pose
        (``revision_start``).
    MountingMismatchError
        The readings and the radiographs disagree (``frame_state``).
    """
    if options.frame_state is not None and options.catalogue is not None:
        consistency, lengths, warnings = mounting_consistency(
            frame, mounting, options.catalogue, options.frame_state, options.overrides
        )
        between = off_graduation_struts(options.frame_state, options.catalogue)
        if between:
            readings = ", ".join(
                f"strut {k} {options.frame_state.strut_readings_mm[k - 1]:g} mm" for k in between
            )
            warnings.append(
                PlanWarning(
                    "reading_between_graduations",
                    f"{readings}: between the marks of the scale; the plan starts from the "
                    "reading as given, and the first adjustment sets the strut on a mark",
                    {"struts": float(len(between))},
                )
            )
        return (consistency.position_mm, consistency.rotation, lengths), warnings, consistency
    revision_of = options.revision_of
    if revision_of is None:
        start = (mounting.initial_position_mm, mounting.initial_rotation)
        return (*start, mounting.initial_lengths_mm), [], None
    lengths = np.asarray(revision_of.lengths_mm, dtype=np.float64)
    try:
        poses = solve_poses(
            frame,
            lengths[None],
            mounting.initial_position_mm[None],
            mounting.initial_rotation[None],
        )
    except UnreachableLengthsError as exc:
        raise RevisionMismatchError(
            f"{revision_of.described_as} do not hold the ring anywhere near the "
            "position the new measurements describe; re-measure or start a new plan",
            field="revision_start",
            values=exc.values,
        ) from exc
    p, r = poses.position_mm[0], poses.rotation[0]
    gap = float(
        pose_distance_mm(frame, p, r, mounting.initial_position_mm, mounting.initial_rotation)
    )
    values = {"ring_position_difference_mm": gap}
    if gap > REVISION_LIMIT_MM:
        agreeing = implied_deformity(mounting, p, r)
        raise RevisionMismatchError(
            f"with {revision_of.described_as} the distal ring sits {gap:.1f} mm from where "
            f"the new measurements put it (limit {REVISION_LIMIT_MM:g} mm): the "
            "measurements do not describe the frame as it stands. The deformity the struts "
            "hold, which would agree: "
            + ", ".join(f"{k} {v:.1f}" for k, v in dataclasses.asdict(agreeing).items())
            + "; re-measure, or start a new plan from a fresh mounting",
            field="revision_start",
            values={
                **values,
                **{f"agreeing_{k}": v for k, v in dataclasses.asdict(agreeing).items()},
            },
        )
    warnings = []
    if gap > REVISION_WARNING_MM:
        warnings.append(
            PlanWarning(
                "revision_start_differs",
                f"with {revision_of.described_as} the distal ring sits {gap:.1f} mm "
                "from where the new measurements put it; the revision starts from the struts "
                "as set and corrects to the new target",
                values,
            )
        )
    return (p, r, lengths), warnings, None
