"""What a check-up finds on the struts: each reading against the plan, and the likely cause.

At a check-up the nurse reads the six scales. Each reading is compared with the reading the
plan prescribes at that moment (a row of the schedule: after the day's adjustments, or before
them, the row of the day before); a strut is off plan when it differs by half a graduation or
more (half a graduation is the finest a scale is read). Where the difference fits one of the
common slips it is named for that strut, with its size:

- ``not_turned``: the strut still shows the reading of ``k`` adjustments before
  (``missed_adjustments``), the smallest such ``k``;
- ``turned_wrong_way``: it moved by the last planned change with the opposite sign;
- ``turned_twice``: it moved by twice the last planned change;
- ``exchanged``: two struts show each other's prescribed readings (swapped struts or clips).

A slip fits when the reading lies less than half a graduation from what that slip would show.
Where two slips give the same reading (a strut moving one graduation per adjustment, not
turned twice, reads what turning it once the wrong way gives) the order above says which one
is named: one missed adjustment, then the wrong way, then twice, then more missed adjustments;
exchanged struts are looked for first. Only the rows since a strut's last size change are
compared (a reading on another size's scale says nothing of this one). Readings in mm.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from gsfixator_core.errors import InvalidInputError, UnreachableLengthsError
from gsfixator_core.geometry.frame import Frame
from gsfixator_core.geometry.rotation import FloatArray
from gsfixator_core.kinematics.forward import solve_pose
from gsfixator_core.kinematics.mounting import Mounting

__all__ = ["Cause", "CheckupReport", "StrutFinding", "checkup_report", "strut_findings"]

Cause = Literal["not_turned", "turned_wrong_way", "turned_twice", "exchanged"]

_EPS_MM = 1e-9


@dataclass(frozen=True)
class StrutFinding:
    """One strut at a check-up.

    Attributes
    ----------
    strut : int
        1-6.
    prescribed_mm, found_mm : float
        The reading the plan prescribes at the check-up and the one read, mm.
    difference_mm : float
        ``found - prescribed``, mm.
    off_plan : bool
        Half a graduation or more off.
    cause : str or None
        The slip that fits (module docstring), ``None`` when none does or the strut is on plan.
    exchanged_with : int or None
        With ``cause == "exchanged"``, the other strut (1-6).
    missed_adjustments : int or None
        With ``cause == "not_turned"``, how many adjustments it looks not turned for.
    """

    strut: int
    prescribed_mm: float
    found_mm: float
    difference_mm: float
    off_plan: bool
    cause: Cause | None = None
    exchanged_with: int | None = None
    missed_adjustments: int | None = None


def _six(name: str, values: ArrayLike) -> np.ndarray:
    a = np.asarray(values, dtype=np.float64)
    if a.shape != (6,) or not np.all(np.isfinite(a)):
        raise InvalidInputError(f"{name} needs six finite readings", field=name)
    return a


def _slip(found: float, column: np.ndarray, tolerance: float) -> tuple[Cause | None, int | None]:
    """The slip (and missed adjustments) that explains ``found`` on one strut whose
    prescribed readings, oldest first, end with the row compared (``column``), mm."""
    rows = column.shape[0]
    if rows < 2:
        return None, None
    planned, before = float(column[-1]), float(column[-2])
    change = planned - before

    def near(expected: float) -> bool:
        return abs(found - expected) < tolerance

    if near(before):
        return "not_turned", 1
    if abs(change) >= tolerance:
        if near(before - change):
            return "turned_wrong_way", None
        if near(before + 2.0 * change):
            return "turned_twice", None
    for k in range(2, rows):
        if near(float(column[-1 - k])):
            return "not_turned", k
    return None, None


def strut_findings(
    found_mm: ArrayLike,
    prescribed_history_mm: ArrayLike,
    graduation_mm: ArrayLike,
    size_history: ArrayLike | None = None,
) -> tuple[StrutFinding, ...]:
    """Each strut's reading against the plan, with the slip that explains it.

    Parameters
    ----------
    found_mm : array_like, shape (6,)
        The readings found at the check-up, mm.
    prescribed_history_mm : array_like, shape (m, 6), m >= 1
        The readings the plan prescribes at each of its rows up to the one the check-up is
        compared with, which is last (step 0 first), mm.
    graduation_mm : array_like, shape (6,) or ()
        Each strut's scale graduation, mm.
    size_history : array_like of int, shape (m, 6), optional
        Each row's strut sizes (catalogue indices): a strut is compared only with the rows
        since its last size change. Default: no size changes.

    Returns
    -------
    tuple of StrutFinding, struts 1-6 in order
    """
    found = _six("strut_readings_mm", found_mm)
    history = np.asarray(prescribed_history_mm, dtype=np.float64)
    if history.ndim != 2 or history.shape[0] < 1 or history.shape[1] != 6:
        raise InvalidInputError(
            "the prescribed readings need one row of six per step", field="prescribed_readings"
        )
    planned = history[-1]
    grad = np.broadcast_to(np.asarray(graduation_mm, dtype=np.float64), (6,))
    if not np.all(grad > 0):
        raise InvalidInputError("graduations must be positive", field="graduation_mm")
    sizes = (
        np.zeros(history.shape, dtype=np.int64)
        if size_history is None
        else np.asarray(size_history, dtype=np.int64)
    )
    tolerance = 0.5 * grad
    off = np.abs(found - planned) >= tolerance - _EPS_MM
    causes: list[tuple[Cause | None, int | None, int | None]] = [(None, None, None)] * 6
    for i in range(6):
        if not off[i] or causes[i][0] is not None:
            continue
        for j in range(i + 1, 6):
            if (
                off[j]
                and causes[j][0] is None
                and abs(found[i] - planned[j]) < tolerance[i]
                and abs(found[j] - planned[i]) < tolerance[j]
            ):
                causes[i] = ("exchanged", j + 1, None)
                causes[j] = ("exchanged", i + 1, None)
                break
        if causes[i][0] is not None:
            continue
        same = sizes[:, i] == sizes[-1, i]
        first = int(np.flatnonzero(~same)[-1]) + 1 if not np.all(same) else 0
        cause, k = _slip(float(found[i]), history[first:, i], float(tolerance[i]))
        causes[i] = (cause, None, k)
    return tuple(
        StrutFinding(
            strut=i + 1,
            prescribed_mm=float(planned[i]),
            found_mm=float(found[i]),
            difference_mm=float(found[i] - planned[i]),
            off_plan=bool(off[i]),
            cause=causes[i][0],
            exchanged_with=causes[i][1],
            missed_adjustments=causes[i][2],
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
        The struts (1-6) half a graduation or more off.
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
