"""Request and response models of the API (pydantic v2). Units are in every field name."""

from service.schemas.base import MAX_LENGTH_MM
from service.schemas.frame import Frame
from service.schemas.health import Liveness, Readiness
from service.schemas.kinematics import (
    Configuration,
    ForwardPose,
    ForwardRequest,
    ForwardResponse,
    InverseRequest,
    InverseResponse,
    PoseGuess,
)
from service.schemas.measurements import REQUIRED, Measurements, MountingCase
from service.schemas.plan import (
    Correction,
    Plan,
    PlanContent,
    PlanDraft,
    PlanPage,
    PlanRequest,
    PlanSummary,
    PlanWarning,
    Step,
)
from service.schemas.plan_variants import InverseRequestBody, PlanRequestBody, plan_request

__all__ = [
    "MAX_LENGTH_MM",
    "REQUIRED",
    "Configuration",
    "Correction",
    "ForwardPose",
    "ForwardRequest",
    "ForwardResponse",
    "Frame",
    "InverseRequest",
    "InverseRequestBody",
    "InverseResponse",
    "Liveness",
    "Measurements",
    "MountingCase",
    "Plan",
    "PlanContent",
    "PlanDraft",
    "PlanPage",
    "PlanRequest",
    "PlanRequestBody",
    "PlanSummary",
    "PlanWarning",
    "PoseGuess",
    "Readiness",
    "Step",
    "plan_request",
]
