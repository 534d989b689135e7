"""Limits along the path: what refuses a plan, what warns, and what the surgeon may override.

Every figure is taken in the poses the set readings produce
(:mod:`gsfixator_core.planning.delivery`), at every step:

- **bone ends**: the smallest separation of the two fragment end discs (negative where they
  overlap). Where it is worse than at both ends of the path by more than
  ``BONE_CONTACT_WARNING_MM`` the plan warns, by more than ``BONE_CONTACT_LIMIT_MM`` it is
  refused unless the surgeon overrides ``bone_contact``;
- **strut clearance**: the smallest distance between the axes of two struts that share no
  joint, against the catalogue's strut diameter: below it refused, within
  ``CLEARANCE_WARNING_MM`` of it warned;
- **joint angles**: the angle of each strut to its ring's normal, against the catalogue's
  ``max_joint_angle_deg``: beyond refused, within ``JOINT_ANGLE_WARNING_DEG`` warned;
- **end of range**: a reading within ``RANGE_END_MARGIN_MM`` of its size's end is flagged
  (the prescription marks it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gsfixator_core.checks.path_checks import (
    bone_end_separation_mm,
    joint_angles_deg,
    strut_clearance_mm,
)
from gsfixator_core.checks.plan_checks import PlanWarning
from gsfixator_core.errors import BoneContactError, JointAngleError, StrutCollisionError
from gsfixator_core.geometry.frame import Frame
from gsfixator_core.geometry.rotation import FloatArray
from gsfixator_core.kinematics.mounting import Mounting
from gsfixator_core.planning.delivery import Delivery
from gsfixator_core.planning.struts import StrutCatalogue

__all__ = [
    "BONE_CONTACT_LIMIT_MM",
    "BONE_CONTACT_WARNING_MM",
    "CLEARANCE_WARNING_MM",
    "JOINT_ANGLE_WARNING_DEG",
    "RANGE_END_MARGIN_MM",
    "PathReport",
    "path_report",
    "path_verdicts",
]

BONE_CONTACT_WARNING_MM = 1.0
BONE_CONTACT_LIMIT_MM = 3.0
CLEARANCE_WARNING_MM = 2.0
JOINT_ANGLE_WARNING_DEG = 5.0
RANGE_END_MARGIN_MM = 5.0


@dataclass(frozen=True, eq=False)
class PathReport:
    """The figures of the path checks at every step.

    Attributes
    ----------
    bone_end_separation_mm : ndarray, shape (n + 1,)
        Smallest separation of the fragment end discs, negative where they overlap, mm.
    strut_clearance_mm : ndarray, shape (n + 1,)
        Smallest distance between two strut axes that share no joint, mm.
    strut_clearance_pair : ndarray of int, shape (n + 1, 2)
        The two struts (1-6) of that distance.
    joint_angles_deg : ndarray, shape (n + 1, 6, 2)
        Each strut's angle to the proximal ([..., 0]) and distal ([..., 1]) ring normal, deg.
    near_range_end : ndarray of bool, shape (n + 1, 6)
        The length set lies within ``RANGE_END_MARGIN_MM`` of its size's end.
    """

    bone_end_separation_mm: FloatArray
    strut_clearance_mm: FloatArray
    strut_clearance_pair: np.ndarray
    joint_angles_deg: FloatArray
    near_range_end: np.ndarray


def path_report(
    frame: Frame,
    mounting: Mounting,
    delivery: Delivery,
    catalogue: StrutCatalogue | None,
    bone_diameter_mm: float,
) -> PathReport:
    """The path checks' figures in the delivered poses."""
    p, r = delivery.position_mm, delivery.rotation
    n1 = p.shape[0]
    separation = bone_end_separation_mm(
        np.broadcast_to(mounting.proximal_fragment_end_mm, (n1, 3)),
        mounting.proximal_axis,
        mounting.distal_fragment_end_mm(p, r),
        mounting.distal_bone_rotation(r) @ mounting.distal_face_normal,
        bone_diameter_mm,
    )
    joint_length = 0.0 if catalogue is None else catalogue.joint_length_mm
    clearance, pair = strut_clearance_mm(frame, p, r, joint_length)
    near = np.zeros((n1, 6), dtype=bool)
    if catalogue is not None and delivery.struts is not None:
        idx = delivery.struts.size_index
        low = np.array([s.min_length_mm for s in catalogue.sizes])[idx]
        high = np.array([s.max_length_mm for s in catalogue.sizes])[idx]
        length = delivery.set_lengths_mm
        near = (length - low < RANGE_END_MARGIN_MM) | (high - length < RANGE_END_MARGIN_MM)
    return PathReport(
        bone_end_separation_mm=separation,
        strut_clearance_mm=clearance,
        strut_clearance_pair=pair,
        joint_angles_deg=joint_angles_deg(frame, p, r),
        near_range_end=near,
    )


def path_verdicts(
    report: PathReport,
    catalogue: StrutCatalogue | None,
    overrides: frozenset[str],
    *,
    step_names: Sequence[str],
    ends_as_cut: bool = False,
) -> list[PlanWarning]:
    """Refuse a path that breaks a limit, and the warnings of one that comes near.

    Parameters
    ----------
    report : PathReport
    catalogue : StrutCatalogue or None
        Strut diameter and joint limit; without one only the bone ends are judged.
    overrides : frozenset of str
        ``"bone_contact"`` plans a path whose bone ends run into each other, with a warning.
    step_names : sequence of str
        How errors name each step ("step 4 (day 2, adjustment 2)").
    ends_as_cut : bool
        The bone ends are as they are (:attr:`Mounting.ends_as_cut`): an overlap is judged
        against touching ends (or the overlap already there at mounting), at every step;
        otherwise against the worse of the path's two ends (the paper's model, whose ends
        may overlap at mounting by construction).

    Raises
    ------
    BoneContactError, StrutCollisionError, JointAngleError
    """
    warnings: list[PlanWarning] = []
    sep = report.bone_end_separation_mm
    worst = int(np.argmin(sep))
    # Real ends: against touching, or the overlap a shortened fracture has at mounting.
    reference = min(0.0, float(sep[0])) if ends_as_cut else min(float(sep[0]), float(sep[-1]))
    excess = float(reference - sep[worst])
    values = {
        "step": float(worst),
        "bone_end_separation_mm": float(sep[worst]),
        "worse_than_ends_mm": excess,
    }
    if excess > BONE_CONTACT_WARNING_MM:
        message = (
            f"at {step_names[worst]} the bone ends would overlap by {excess:.1f} mm (gap "
            f"between the bone ends {sep[worst]:.1f} mm): they would be pressed into each "
            "other"
            if ends_as_cut
            else f"at {step_names[worst]} the bone ends come {excess:.1f} mm closer than at "
            f"the start or the end of the correction (gap between the bone ends "
            f"{sep[worst]:.1f} mm; negative means they overlap): they would be pressed into "
            "each other on the way"
        )
        if excess > BONE_CONTACT_LIMIT_MM and "bone_contact" not in overrides:
            advice = (
                "turn the angulation about the cortex on its convex side (hinge: opening), "
                "plan the straight_line trajectory"
                if ends_as_cut
                else "plan the straight_line trajectory"
            )
            raise BoneContactError(
                f"{message}, beyond the {BONE_CONTACT_LIMIT_MM:g} mm allowed; {advice}, "
                "distract before correcting the angulation, or override bone_contact if the "
                "contact is intended",
                field="trajectory",
                values=values,
            )
        code = "bone_contact_overridden" if excess > BONE_CONTACT_LIMIT_MM else "bone_contact"
        warnings.append(PlanWarning(code, message, values))
    if catalogue is None:
        return warnings
    clear = report.strut_clearance_mm
    step = int(np.argmin(clear))
    a, b = (int(v) for v in report.strut_clearance_pair[step])
    values = {
        "step": float(step),
        "strut_clearance_mm": float(clear[step]),
        "strut_diameter_mm": catalogue.diameter_mm,
    }
    bodies = (
        f" (their bodies, from {catalogue.joint_length_mm:g} mm of each joint)"
        if catalogue.joint_length_mm > 0
        else ""
    )
    if clear[step] < catalogue.diameter_mm:
        raise StrutCollisionError(
            f"at {step_names[step]} struts {a} and {b} come {clear[step]:.1f} mm apart, axis "
            f"to axis{bodies}, less than their {catalogue.diameter_mm:g} mm diameter: they "
            "would collide; choose other ring holes or another ring rotation",
            field="frame",
            values=values,
        )
    if clear[step] < catalogue.diameter_mm + CLEARANCE_WARNING_MM:
        warnings.append(
            PlanWarning(
                "struts_close",
                f"at {step_names[step]} struts {a} and {b} pass {clear[step]:.1f} mm apart, "
                f"axis to axis{bodies} ({catalogue.diameter_mm:g} mm diameter): check they "
                "clear each other",
                values,
            )
        )
    angles = report.joint_angles_deg
    i, s, end = np.unravel_index(int(np.argmax(angles)), angles.shape)
    angle = float(angles[i, s, end])
    ring = "proximal" if end == 0 else "distal"
    values = {
        "step": float(i),
        "strut": float(s + 1),
        "joint_angle_deg": angle,
        "max_joint_angle_deg": catalogue.max_joint_angle_deg,
    }
    if angle > catalogue.max_joint_angle_deg:
        raise JointAngleError(
            f"at {step_names[int(i)]} strut {s + 1} would stand {angle:.1f} deg from the {ring} "
            f"ring's normal, beyond the {catalogue.max_joint_angle_deg:g} deg its joints "
            "allow; choose other ring holes, another ring rotation, or longer struts",
            field="frame",
            values=values,
        )
    if angle > catalogue.max_joint_angle_deg - JOINT_ANGLE_WARNING_DEG:
        warnings.append(
            PlanWarning(
                "joint_angle_near_limit",
                f"at {step_names[int(i)]} strut {s + 1} stands {angle:.1f} deg from the {ring} "
                f"ring's normal, near the {catalogue.max_joint_angle_deg:g} deg its joints "
                "allow",
                values,
            )
        )
    near = report.near_range_end
    if np.any(near):
        steps, struts = np.nonzero(near)
        warnings.append(
            PlanWarning(
                "strut_near_range_end",
                f"{len(set(struts.tolist()))} strut(s) come within {RANGE_END_MARGIN_MM:g} mm "
                f"of the end of their size's range (first at {step_names[int(steps[0])]}, "
                f"strut {int(struts[0]) + 1}); the prescription marks those readings",
                {"steps_flagged": float(len(set(steps.tolist())))},
            )
        )
    return warnings
