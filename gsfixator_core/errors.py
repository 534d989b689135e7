"""Domain errors of the kinematics core.

Every error names the quantity it concerns and the reason, in words a surgeon can act on,
with the numbers that led to it. A caller (the service's problem documents) maps the
quantity to wherever its own input carries it; the core knows nothing of HTTP.

``field`` names the quantity as the core spells it: a measurement as :class:`Measurements`
does (``"beta_L_deg"``, ``"beta_L_prox_deg"``, ``"mounting_case"``), a frame input
(``"distal_ring_sides_mm"``, ``"proximal_joints_mm"``, ``"frame"``), strut lengths
(``"strut_lengths_mm"``), the frame as read (``"frame_state"``,
``"frame_state.strut_readings_mm.2"``), an option of :class:`CorrectionOptions` (``"steps"``,
``"start_date"``, ``"structures_at_risk.0.max_rate_mm_per_day"``), the start of a revision
(``"revision_start"``), a whole (``"measurements"``, ``"correction"``) when no single input is
to blame but the plan is, or ``None``.
"""

from __future__ import annotations

from collections.abc import Mapping


class FixatorError(ValueError):
    """Base of all domain errors.

    Attributes
    ----------
    code : str
        Machine-readable kind, e.g. ``"impossible_triangle"``.
    field : str or None
        The quantity the error is about (module docstring), or ``None``.
    reason : str
        Human-readable explanation with the numbers.
    values : Mapping[str, float]
        The numbers behind the reason (unit in each key).
    """

    code = "fixator_error"

    def __init__(
        self,
        reason: str,
        *,
        field: str | None = None,
        values: Mapping[str, float] | None = None,
    ) -> None:
        super().__init__(reason if field is None else f"{field}: {reason}")
        self.reason = reason
        self.field = field
        self.values: dict[str, float] = dict(values or {})


class InvalidInputError(FixatorError):
    """An input value that no physical fixator or limb can have."""

    code = "invalid_input"


class ImpossibleTriangleError(InvalidInputError):
    """Ring triangle sides that violate the triangle inequality (eqs 23, 28)."""

    code = "impossible_triangle"


class AxisTiltError(InvalidInputError):
    """A fragment axis at or beyond 90 deg from the ring normal (eqs 1-5, 48-52)."""

    code = "axis_tilt"


class UnreachableLengthsError(FixatorError):
    """Strut lengths that no pose of the frame satisfies (direct kinematics)."""

    code = "unreachable_lengths"


class SingularConfigurationError(FixatorError):
    """A pose at or too near a singular configuration of the frame."""

    code = "singular_configuration"


class PlanRefusedError(FixatorError):
    """A correction the model cannot deliver safely; no schedule may be given."""

    code = "plan_refused"


class CorrectionCrossesSingularityError(PlanRefusedError):
    """Mounting and corrected poses lie on opposite sides of a singularity
    (docs/paper-readings.md)."""

    code = "correction_crosses_singularity"


class StrutRangeError(PlanRefusedError):
    """A strut would have to leave the range of every available strut size."""

    code = "strut_out_of_range"


class UnreachableConfigurationError(PlanRefusedError):
    """A mounting or corrected pose no fixator can take (the rings would pass each other)."""

    code = "unreachable_configuration"


class RateLimitError(PlanRefusedError):
    """A point of interest would move faster than its limit on some adjustment."""

    code = "rate_limit_exceeded"


class RevisionMismatchError(PlanRefusedError):
    """A revision's measurements do not describe the frame as its parent left it."""

    code = "revision_mismatch"


class BoneContactError(PlanRefusedError):
    """The bone ends would run into each other on the way."""

    code = "bone_contact"


class StrutCollisionError(PlanRefusedError):
    """Two struts would collide on the way."""

    code = "strut_collision"


class JointAngleError(PlanRefusedError):
    """A strut would bend past what its joints allow."""

    code = "joint_angle_exceeded"


class MeasurementMismatchError(PlanRefusedError):
    """Measurements that contradict each other beyond what measuring explains."""

    code = "measurement_mismatch"


class MountingMismatchError(PlanRefusedError):
    """The frame's strut readings and the radiographs describe different mountings."""

    code = "mounting_mismatch"
