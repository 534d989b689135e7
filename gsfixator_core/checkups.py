"""What a check-up finds on the struts: each reading against the plan, and the likely cause.

At a check-up the nurse reads the six scales. Each reading is compared with the reading the
plan prescribes for that day; a strut is off plan when it differs by more than one graduation
(a scale cannot be read finer). Where the difference fits one of the common slips it is named
for that strut:

- ``not_turned``: the strut still shows the reading before the last prescribed adjustment;
- ``turned_wrong_way``: it moved by the last planned change with the opposite sign;
- ``turned_twice``: it moved by twice the last planned change;
- ``exchanged``: two struts show each other's prescribed readings (swapped struts or clips).

A slip fits when the reading lies within half a graduation of what that slip would show.
Readings in mm.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from gsfixator_core.errors import InvalidInputError, UnreachableLengthsError
from gsfixator_core.forward import solve_pose
from gsfixator_core.frame import Frame
from gsfixator_core.mounting import Mounting
from gsfixator_core.rotation import FloatArray

Cause = Literal["not_turned", "turned_wrong_way", "turned_twice", "exchanged"]


@dataclass(frozen=True)
class StrutFinding:
    """One strut at a check-up.

    Attributes
    ----------
    strut : int
        1-6.
    prescribed_mm, found_mm : float
        The reading the plan prescribes for the day and the one read, mm.
    difference_mm : float
        ``found - prescribed``, mm.
    off_plan : bool
        More than one graduation off.
    cause : str or None
        The slip that fits (module docstring), ``None`` when none does or the strut is on plan.
    exchanged_with : int or None
        With ``cause == "exchanged"``, the other strut (1-6).
    """

    strut: int
    prescribed_mm: float
    found_mm: float
    difference_mm: float
    off_plan: bool
    cause: Cause | None = None
    exchanged_with: int | None = None


def _six(name: str, values: ArrayLike) -> np.ndarray:
    a = np.asarray(values, dtype=np.float64)
    if a.shape != (6,) or not np.all(np.isfinite(a)):
        raise InvalidInputError(f"{name} needs six finite readings", field=name)
    return a


def strut_findings(
    found_mm: ArrayLike,
    prescribed_mm: ArrayLike,
    previous_mm: ArrayLike,
    graduation_mm: ArrayLike,
) -> tuple[StrutFinding, ...]:
    """Each strut's reading against the plan, with the slip that explains it.

    Parameters
    ----------
    found_mm : array_like, shape (6,)
        The readings found at the check-up, mm.
    prescribed_mm : array_like, shape (6,)
        The readings the plan prescribes after the day's last adjustment, mm.
    previous_mm : array_like, shape (6,)
        The readings the plan prescribes before that adjustment, mm.
    graduation_mm : array_like, shape (6,) or ()
        Each strut's scale graduation, mm.

    Returns
    -------
    tuple of StrutFinding, struts 1-6 in order
    """
    found = _six("strut_readings_mm", found_mm)
    planned = _six("prescribed_readings_mm", prescribed_mm)
    before = _six("previous_readings_mm", previous_mm)
    grad = np.broadcast_to(np.asarray(graduation_mm, dtype=np.float64), (6,))
    if not np.all(grad > 0):
        raise InvalidInputError("graduations must be positive", field="graduation_mm")
    fits = 0.5 * grad + 1e-9
    off = np.abs(found - planned) > grad + 1e-9
    change = planned - before
    moving = np.abs(change) > fits
    causes: list[tuple[Cause | None, int | None]] = [(None, None)] * 6
    for i in range(6):
        if not off[i]:
            continue
        for j in range(i + 1, 6):
            if (
                off[j]
                and abs(found[i] - planned[j]) <= fits[i]
                and abs(found[j] - planned[i]) <= fits[j]
                and causes[j][0] is None
            ):
                causes[i] = ("exchanged", j + 1)
                causes[j] = ("exchanged", i + 1)
                break
        if causes[i][0] is not None or not moving[i]:
            continue
        for cause, expected in (
            ("not_turned", before[i]),
            ("turned_wrong_way", before[i] - change[i]),
            ("turned_twice", before[i] + 2.0 * change[i]),
        ):
            if abs(found[i] - expected) <= fits[i]:
                causes[i] = (cause, None)  # type: ignore[assignment]
                break
    return tuple(
        StrutFinding(
            strut=i + 1,
            prescribed_mm=float(planned[i]),
            found_mm=float(found[i]),
            difference_mm=float(found[i] - planned[i]),
            off_plan=bool(off[i]),
            cause=causes[i][0],
            exchanged_with=causes[i][1],
        )
        for i in range(6)
    )


@dataclass(frozen=True, eq=False)
class CheckupReport:
    """Where the frame stands at a check-up against where the plan puts it that day.

    Attributes
    ----------
    findings : tuple of StrutFinding
        Each strut's reading against the plan (:func:`strut_findings`).
    off_plan_struts : tuple of int
        The struts (1-6) more than one graduation off.
    distance_mm : float
        Between the distal fragment end in the pose the readings hold (direct kinematics) and
        in the pose the plan gives for the day, mm.
    angle_deg : float
        Between the two distal ring orientations, deg.
    position_mm : ndarray, shape (3,)
        The distal ring centre the readings hold, mm.
    rotation : ndarray, shape (3, 3)
        The distal ring orientation the readings hold.
    """

    findings: tuple[StrutFinding, ...]
    off_plan_struts: tuple[int, ...]
    distance_mm: float
    angle_deg: float
    position_mm: FloatArray
    rotation: FloatArray


def checkup_report(
    frame: Frame,
    mounting: Mounting,
    found_lengths_mm: ArrayLike,
    planned_position_mm: ArrayLike,
    planned_rotation: ArrayLike,
    findings: tuple[StrutFinding, ...],
) -> CheckupReport:
    """The pose the check-up's readings hold and how far it is from the planned one.

    Parameters
    ----------
    frame : Frame
    mounting : Mounting
        The plan's bone geometry (where the distal fragment end sits in its ring).
    found_lengths_mm : array_like, shape (6,)
        The lengths the readings found set, joint to joint, mm.
    planned_position_mm, planned_rotation : array_like, shapes (3,), (3, 3)
        The pose the plan gives for the day: the guess of the direct kinematics too.
    findings : tuple of StrutFinding

    Raises
    ------
    UnreachableLengthsError
        The readings hold no pose near the planned one (``strut_readings_mm``).
    """
    p0 = np.asarray(planned_position_mm, dtype=np.float64)
    r0 = np.asarray(planned_rotation, dtype=np.float64)
    try:
        p, r = solve_pose(frame, np.asarray(found_lengths_mm, dtype=np.float64), p0, r0)
    except UnreachableLengthsError as exc:
        exc.field = "strut_readings_mm"  # the check-up gave readings, not lengths
        raise
    end = mounting.distal_fragment_end_mm(p, r)
    planned_end = mounting.distal_fragment_end_mm(p0, r0)
    turn = r0.T @ r
    angle = float(np.degrees(np.arccos(np.clip((np.trace(turn) - 1.0) / 2.0, -1.0, 1.0))))
    return CheckupReport(
        findings=findings,
        off_plan_struts=tuple(f.strut for f in findings if f.off_plan),
        distance_mm=float(np.linalg.norm(end - planned_end)),
        angle_deg=angle,
        position_mm=p,
        rotation=r,
    )
