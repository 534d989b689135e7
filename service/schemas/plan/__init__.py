"""A plan request, the plan returned (and stored), and a page of a patient's plans."""

from service.schemas.plan.correction import (
    ANATOMICAL_PAIRS,
    MAX_RATE_MM_PER_DAY,
    MAX_STRUCTURES,
    AnatomicalPosition,
    Correction,
    Override,
    StructureAtRisk,
)
from service.schemas.plan.figures import (
    CheckupDay,
    MountingConsistencyOut,
    PaperMeasurements,
    PaperMountingOut,
    PatientOut,
    PercentilesOut,
    ScheduleSummary,
    UncertaintyOut,
)
from service.schemas.plan.request import FrameStateIn, PatientRef, PlanRequest, UncertaintyIn
from service.schemas.plan.steps import (
    PointOfInterestOut,
    Step,
    StrutChangeOut,
    StrutSizeOut,
    VisitOut,
)
from service.schemas.plan.stored import (
    Plan,
    PlanContent,
    PlanDraft,
    PlanPage,
    PlanSummary,
    PlanWarning,
)

__all__ = [
    "ANATOMICAL_PAIRS",
    "AnatomicalPosition",
    "CheckupDay",
    "Correction",
    "FrameStateIn",
    "MAX_RATE_MM_PER_DAY",
    "MAX_STRUCTURES",
    "MountingConsistencyOut",
    "Override",
    "PaperMeasurements",
    "PaperMountingOut",
    "PatientOut",
    "PatientRef",
    "PercentilesOut",
    "Plan",
    "PlanContent",
    "PlanDraft",
    "PlanPage",
    "PlanRequest",
    "PlanSummary",
    "PlanWarning",
    "PointOfInterestOut",
    "ScheduleSummary",
    "Step",
    "StructureAtRisk",
    "StrutChangeOut",
    "StrutSizeOut",
    "UncertaintyIn",
    "UncertaintyOut",
    "VisitOut",
]
