"""The one way the FHIR tests make a real plan: as the service does (it will move with it)."""

from __future__ import annotations

from typing import Any

from service.plans.service import checked_plan_content, plan_content
from service.plans.store import stamped
from service.schemas import Plan, PlanRequest
from service.settings import Settings


def make_plan(
    request: dict[str, Any] | PlanRequest,
    *,
    parent: Plan | None = None,
    settings: Settings | None = None,
) -> Plan:
    """The plan the service would store for ``request`` (a JSON body or a validated request),
    as a revision of ``parent`` when given."""
    validated = request if isinstance(request, PlanRequest) else PlanRequest.model_validate(request)
    content = checked_plan_content(plan_content, validated, settings or Settings(), parent)
    return stamped(content, parent)


#: The hospital's patient identifier system of the tests (and of examples/fhir-plan-request.json).
MRN_SYSTEM = "https://hospital.example/fhir/sid/mrn"
#: A SHA-256 in the form the audit log records it.
SHA = "ab" * 32

_IDENTITY = ("id", "created_at", "parent_id", "revision")


def plan_document(plan: Plan) -> dict[str, Any]:
    """The stored document of ``plan`` without its id, creation time and lineage."""
    document = plan.model_dump(mode="json", exclude_unset=True)
    for key in _IDENTITY:
        document.pop(key)
    return document


#: The overrides under which the paper's examples plan with a fixed number of steps under the
#: default safety limits.
PAPER_OVERRIDES = ["rate_limit", "bone_contact"]


def tibia_request(**changes: Any) -> dict[str, Any]:
    """A realistic request that plans under the default limits: a right tibia on 170 mm rings,
    mounting case 1, 10 deg varus and 15 mm short, described clinically, with a clinic."""
    request: dict[str, Any] = {
        "patient_ref": "MRN-0042",
        "frame": {
            "proximal_ring_sides_mm": [170.0, 170.0, 170.0],
            "distal_ring_sides_mm": [170.0, 170.0, 170.0],
        },
        "mounting_case": 1,
        "deformity": {
            "side": "right",
            "bone": "tibia",
            "a1_direction": "anterior",
            "coronal_angulation": {"deg": 10.0, "type": "varus"},
            "axial_translation": {"mm": 15.0, "type": "short"},
        },
        "measurements": {
            "b_mm": 150.0,
            "c_L_mm": 120.0,
            "q_x_mm": 0.0,
            "q_y_mm": 0.0,
            "r_x_mm": 0.0,
            "r_y_mm": 0.0,
            "delta_0_deg": 60.0,
            "bone_diameter_mm": 28.0,
        },
        "correction": {"start_date": "2027-01-04", "latency_days": 7, "checkup_every_days": 7},
        "clinic": {
            "name": "Limb Reconstruction Unit",
            "phone": "+44 20 7946 0000",
            "surgeon": "Ms A. Surgeon",
        },
    }
    request.update(changes)
    return request
