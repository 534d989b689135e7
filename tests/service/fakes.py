"""A stand-in for ``service.plans.service.plan_content`` so the routes, storage and problems
are tested without the maths core. Its numbers are arbitrary but awkward (thirds, 0.1 + 0.2)
so that an inexact JSON round trip of floats would show."""

from __future__ import annotations

from typing import Any

from gsfixator_core.planning.options import RevisionStart
from service.examples import PAPER_CORRECTION, paper_example_request
from service.schemas import Plan, PlanContent, PlanRequest
from service.settings import Settings


class FakePlanner:
    """A :data:`service.plans.service.Planner`: records its calls; raises ``error`` instead
    of planning when one is given. Subclasses change the content in :meth:`plan_document`."""

    def __init__(self, error: Exception | None = None) -> None:
        self.error = error
        self.calls: list[Any] = []
        self.parents: list[Plan | None] = []
        self.starts: list[RevisionStart | None] = []

    def __call__(
        self,
        request: PlanRequest,
        settings: Settings,
        parent: Plan | None,
        *,
        start: RevisionStart | None = None,
    ) -> PlanContent:
        self.starts.append(start)
        document = self.plan_document(request, settings=settings, parent=parent)
        return PlanContent.model_validate({**document, "request": request})

    def plan_document(
        self,
        request: PlanRequest,
        *,
        settings: Settings,
        parent: Plan | None = None,
    ) -> dict[str, Any]:
        """The plan content as JSON-able values (the request echoed is put in by the call)."""
        self.calls.append(request)
        self.parents.append(parent)
        if self.error is not None:
            raise self.error
        n = request.correction.steps or 7
        initial = [200.0 + i / 3 for i in range(6)]
        final = [210.0 + (0.1 + 0.2) * i for i in range(6)]
        joints = 6 if request.frame.proximal_joints_mm is not None else 3
        steps = []
        for i in range(n + 1):
            t = i / n
            lengths = [a + (b - a) * t for a, b in zip(initial, final, strict=True)]
            steps.append(
                {
                    "step": i,
                    "strut_lengths_mm": lengths,
                    "distal_joints_mm": [[1.0 / 3 + k, 2.0 * t, 200.0 - k] for k in range(joints)],
                    "distal_ring_center_mm": [0.1 * t, 0.2 * t, 200.0 + t / 7],
                    "rotation_deg": [10.0 * (1 - t), 20.0 * (1 - t), 60.0],
                    "distal_fragment_end_mm": [1.0, 2.0, 120.0 + (1 - t) / 3],
                    "fracture_opening_mm": [-25.9 * (1 - t), -17.0 * (1 - t), 2.1 * (1 - t)],
                    "jacobian_condition_number": 3.0 + t,
                    "real_assembly_modes": None if joints == 6 else 8,
                    "day": i,
                    "slot": 0 if i == 0 else 1,
                    "date": None,
                    "strut_sizes": ["M"] * 6,
                    "strut_readings_mm": [v - 105.0 for v in lengths],
                    "strut_reading_changes_mm": [
                        0.0 if i == 0 else (b - a) / n for a, b in zip(initial, final, strict=True)
                    ],
                    "set_strut_lengths_mm": lengths,
                    "rounding_error_mm": 0.1 / 3,
                    "deviation_from_line_mm": t * (1 - t),
                    "point_speeds_mm_per_day": [0.0 if i == 0 else 0.7],
                }
            )
        return {
            "patient_ref": request.patient_ref,
            "proximal_fragment_length_mm": 120.0,
            "distal_fragment_length_mm": 80.0 + 1 / 3,
            "initial_strut_lengths_mm": initial,
            "final_strut_lengths_mm": final,
            "warnings": [
                {"code": "fake_warning", "message": "made by the fake", "values": {"gap_mm": 0.3}}
            ],
            "schedule": {
                "adjustments": n,
                "days": n,
                "first_day": 1,
                "last_day": n,
                "adjustments_per_day": 1,
                "start_date": None,
                "end_date": None,
                "trajectory": "equal_strut_increments",
                "strut_catalogue": "fake",
                "max_rounding_error_mm": 0.1 / 3,
                "max_deviation_from_line_mm": 0.25,
            },
            "strut_sizes": [
                {
                    "name": "M",
                    "min_length_mm": 120.0,
                    "max_length_mm": 300.0,
                    "reading_offset_mm": 105.0,
                    "graduation_mm": 0.5,
                    "colour": "green",
                }
            ],
            "strut_changes": [],
            "points_of_interest": [
                {
                    "name": "the distal fragment end",
                    "position_mm": [0.0, 0.0, 0.0],
                    "max_rate_mm_per_day": 1.0,
                    "max_speed_mm_per_day": 0.7,
                }
            ],
            "steps": steps,
        }


def example_request(**changes: Any) -> dict[str, Any]:
    """The API's example plan request: the paper's Example 1 (mounting case 1) in 10 steps with
    the overrides it needs to plan (``PAPER_CORRECTION``), with ``changes`` applied at the top
    level (a ``correction`` given replaces the whole correction)."""
    request = paper_example_request(1, patient_ref="MRN-0042", correction=PAPER_CORRECTION)
    request.update(changes)
    return request
