"""Checks of a plan before and after its motion is computed: refusals and warnings.

A pose no fixator can take, or one too near a singular configuration, refuses the plan
(:class:`~gsfixator_core.errors.PlanRefusedError`, :class:`SingularConfigurationError`);
doubtful input that still plans gives a :class:`PlanWarning`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gsfixator_core.errors import (
    MeasurementMismatchError,
    SingularConfigurationError,
    UnreachableConfigurationError,
)
from gsfixator_core.geometry.frame import Frame
from gsfixator_core.kinematics.forward import condition_number
from gsfixator_core.kinematics.motion import Motion
from gsfixator_core.kinematics.mounting import Measurements, Mounting

__all__ = [
    "CONDITION_LIMIT",
    "CONDITION_WARNING",
    "OPENING_DISAGREEMENT_LIMIT_MM",
    "OPENING_DISAGREEMENT_WARNING_MM",
    "PlanWarning",
    "check_conditioning",
    "check_reachable",
    "condition_warnings",
    "measurement_warnings",
]

#: Disagreement between the measured fracture opening and the model's step-0 opening above
#: which cases 2 and 3 warn (docs/paper-readings.md, reading 14), mm.
OPENING_DISAGREEMENT_WARNING_MM = 2.0
#: ... and above which the plan is refused unless the surgeon overrides the mismatch, mm.
OPENING_DISAGREEMENT_LIMIT_MM = 5.0
#: Jacobian condition number above which a step is flagged as close to singular.
CONDITION_WARNING = 25.0
#: Jacobian condition number above which the plan is refused.
CONDITION_LIMIT = 100.0


@dataclass(frozen=True)
class PlanWarning:
    """Doubtful input that still plans.

    Attributes
    ----------
    code : str
        Machine-readable kind, e.g. ``"near_singular"``.
    message : str
        A sentence with the numbers, in words a surgeon can act on.
    values : dict of str to float
        The numbers (unit in each key).
    """

    code: str
    message: str
    values: dict[str, float]


def check_reachable(frame: Frame, mounting: Mounting) -> None:
    """Refuse mounting or corrected poses with a distal joint at or below the proximal ring
    plane (``z <= 0``): the rings would have to pass through each other.

    Raises
    ------
    UnreachableConfigurationError
    """
    for label, p, r in (
        ("mounting", mounting.initial_position_mm, mounting.initial_rotation),
        ("corrected", mounting.final_position_mm, mounting.final_rotation),
    ):
        z = frame.distal_joints_world_mm(p, r)[:, 2]
        if np.min(z) <= 0.0:
            raise UnreachableConfigurationError(
                f"at the {label} position a distal ring joint would lie {-np.min(z):.1f} mm "
                "on the far side of the proximal ring plane: the measurements describe a "
                "position no fixator can take; check the fragment lengths, heights and "
                "angles",
                field="measurements",
                values={f"{label}_lowest_distal_joint_z_mm": float(np.min(z))},
            )


def measurement_warnings(
    frame: Frame, mounting: Mounting, m: Measurements, overrides: frozenset[str] = frozenset()
) -> list[PlanWarning]:
    """Consistency of measurements the model does not use (docs/paper-readings.md, reading 14).

    In cases 2 and 3 the measured fracture opening ``(e_x, e_y, e_z)`` is not used by the
    inverse kinematics; it should agree with the step-0 opening ``KG1'_0`` the model
    predicts. A disagreement above ``OPENING_DISAGREEMENT_WARNING_MM`` warns; above
    ``OPENING_DISAGREEMENT_LIMIT_MM`` the measurements contradict each other and the plan is
    refused, unless ``overrides`` holds ``"measurement_mismatch"``.

    Raises
    ------
    MeasurementMismatchError
    """
    out: list[PlanWarning] = []
    measured = m.measured_opening_mm
    if mounting.mounting_case in (2, 3) and measured is not None:
        model = mounting.fracture_opening_mm(
            mounting.initial_position_mm, mounting.initial_rotation
        )
        gap = float(np.linalg.norm(model - measured))
        values = {
            "measured_e_x_mm": float(measured[0]),
            "measured_e_y_mm": float(measured[1]),
            "measured_e_z_mm": float(measured[2]),
            "model_e_x_mm": float(model[0]),
            "model_e_y_mm": float(model[1]),
            "model_e_z_mm": float(model[2]),
            "difference_mm": gap,
        }
        message = (
            "the fracture opening measured on the radiographs "
            f"({measured[0]:.1f}, {measured[1]:.1f}, {measured[2]:.1f}) mm differs by "
            f"{gap:.1f} mm from the opening the other measurements imply "
            f"({model[0]:.1f}, {model[1]:.1f}, {model[2]:.1f}) mm"
        )
        if gap > OPENING_DISAGREEMENT_LIMIT_MM:
            if "measurement_mismatch" not in overrides:
                raise MeasurementMismatchError(
                    f"{message}, more than the {OPENING_DISAGREEMENT_LIMIT_MM:g} mm measuring "
                    "explains: the measurements contradict each other; re-measure the angles "
                    "(beta_L, beta_AP), the ring offsets (r_x, r_y) and the mounting height "
                    "h_0, or override measurement_mismatch",
                    field="measurements",
                    values=values,
                )
            out.append(
                PlanWarning(
                    "measurement_mismatch_overridden",
                    f"{message}; planned from the angles, offsets and heights as the surgeon "
                    "overrode the mismatch",
                    values,
                )
            )
        elif gap > OPENING_DISAGREEMENT_WARNING_MM:
            out.append(
                PlanWarning(
                    "fracture_opening_disagrees",
                    f"{message}; re-check the angles, offsets and heights before applying "
                    "this plan",
                    values,
                )
            )
    return out


def check_conditioning(frame: Frame, mounting: Mounting) -> None:
    """Refuse before any step when the mounting or corrected pose is near singular."""
    both = condition_number(
        frame,
        np.stack([mounting.initial_position_mm, mounting.final_position_mm]),
        np.stack([mounting.initial_rotation, mounting.final_rotation]),
    )
    for label, value in zip(("mounting", "corrected"), (float(v) for v in both), strict=True):
        if not np.isfinite(value) or value > CONDITION_LIMIT:
            raise SingularConfigurationError(
                f"at the {label} position the frame is close to a singular configuration "
                f"(condition number {value:.3g}, limit {CONDITION_LIMIT:g}): the struts would "
                "not hold the ring firmly and a small error in a strut would move the bone "
                "far; choose other ring holes or another ring rotation (delta_0)",
                field="correction",
                values={"condition_number": value},
            )


def condition_warnings(motion: Motion) -> list[PlanWarning]:
    """Refuse a path that comes too close to a singularity; warn when it comes near.

    Raises
    ------
    SingularConfigurationError
        The largest condition number along the path is above ``CONDITION_LIMIT``.
    """
    worst = int(np.argmax(motion.condition_number))
    value = float(motion.condition_number[worst])
    if not np.isfinite(value) or value > CONDITION_LIMIT:
        raise SingularConfigurationError(
            f"at step {worst} the frame is so close to a singular configuration (condition "
            f"number {value:.3g}, limit {CONDITION_LIMIT:g}) that the struts would not hold "
            "the ring firmly; this correction cannot be delivered by this frame as mounted",
            field="correction",
            values={"step": float(worst), "condition_number": value},
        )
    if value > CONDITION_WARNING:
        return [
            PlanWarning(
                "near_singular",
                f"at step {worst} the frame comes near a singular configuration (condition "
                f"number {value:.0f}, above {CONDITION_WARNING:g}): the ring is less stiff "
                "there; consider other ring holes for the struts",
                {"step": float(worst), "condition_number": value},
            )
        ]
    return []
