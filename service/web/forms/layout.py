"""The planning form laid out (:func:`plan_form`): its sections in the order the page shows
them, for a new plan or a revision."""

from __future__ import annotations

from collections.abc import Sequence

from service.web.forms.fields import (
    FRAME_KINDS,
    OVERRIDE_CHOICES,
    OVERRIDES_POINTER,
    STRUCTURE_ROWS,
    STRUCTURES_POINTER,
    WEEKDAYS_POINTER,
    Choice,
    Field,
    Group,
    PlanForm,
    Section,
)
from service.web.forms.groups import (
    deformity_section,
    joint_fields,
    measurement_fields,
    structure_group,
    struts_section,
)


def plan_form(*, revision: bool = False, strut_sizes: Sequence[str] = ()) -> PlanForm:
    """The planning form (``revision``: the patient is the revised plan's, and the start
    date defaults to the day after its last adjustment; ``strut_sizes``: the catalogue's
    size names the struts as mounted are chosen from)."""
    patient = Section(
        "Patient",
        (
            Group(
                "Patient",
                (
                    Field(
                        "/patient_ref",
                        "Patient reference",
                        kind="text",
                        help="The hospital's reference (e.g. MRN); a revision keeps its plan's.",
                        required=True,
                    ),
                ),
            ),
        ),
    )
    frame = Section(
        "Frame",
        (
            Group(
                "Ring triangles (3-3 frame)",
                (
                    Field(
                        "/frame/proximal_ring_sides_mm",
                        "Proximal ring sides a1, a2, a3",
                        unit="mm",
                        size=3,
                        required=True,
                    ),
                    Field(
                        "/frame/distal_ring_sides_mm",
                        "Distal ring sides b1, b2, b3",
                        unit="mm",
                        size=3,
                        required=True,
                    ),
                ),
                kind="frame-triangles",
                note="Side lengths of the joint triangles on each ring.",
                when="triangles",
            ),
            Group(
                "Six joints (6-6 frame)",
                (
                    *joint_fields("proximal", "the proximal ring frame Gxyz"),
                    *joint_fields("distal", "the distal ring frame G1uvw"),
                ),
                pointer="/frame/proximal_joints_mm",
                kind="frame-joints",
                note="Joint centres of struts 1-6 on each ring.",
                when="joints",
            ),
        ),
        pointer="/frame",
        choice=Choice("frame_kind", "How the frame is given", FRAME_KINDS, "triangles"),
    )
    mounting = Section(
        "Mounting and measurements",
        (
            Group(
                "Mounting case",
                (
                    Field(
                        "/mounting_case",
                        "Mounting case",
                        kind="radio",
                        choices=(
                            ("1", "1: both fragments perpendicular to their rings"),
                            ("2", "2: proximal perpendicular, distal oblique, rings parallel"),
                            ("3", "3: both fragments oblique"),
                        ),
                        required=True,
                    ),
                ),
            ),
            Group(
                "Measurements",
                measurement_fields(deformity=False),
                pointer="/measurements",
                note="Radiographic and clinical measurements; the mounting case says which.",
            ),
        ),
    )
    correction = Section(
        "Correction",
        (
            Group(
                "Calendar and rate",
                (
                    Field(
                        "/correction/steps",
                        "Adjustments",
                        kind="integer",
                        placeholder="fewest within the rate limits",
                        help="n, the number of adjustments; leave it blank for the fewest days "
                        "in which no point moves faster than its limit.",
                    ),
                    Field(
                        "/correction/start_date",
                        "Start date (day 1)",
                        kind="date",
                        placeholder="after the revised plan" if revision else "days only",
                    ),
                    Field(
                        "/correction/latency_days",
                        "Latency",
                        kind="integer",
                        unit="days",
                        placeholder="none printed",
                        help="Days between the surgery and day 1, printed on the sheet.",
                    ),
                    Field(
                        "/correction/checkup_every_days",
                        "Check-up every",
                        kind="integer",
                        unit="days",
                        placeholder="no check-ups marked",
                        help="The sheet marks a visit to the clinic after the last adjustment "
                        "of every this many days.",
                    ),
                    Field(
                        "/correction/adjustments_per_day",
                        "Adjustments a day",
                        kind="choice",
                        choices=(
                            ("", "1 (default)"),
                            ("1", "1"),
                            ("2", "2"),
                            ("3", "3"),
                            ("4", "4"),
                        ),
                    ),
                    Field(
                        "/correction/max_rate_mm_per_day",
                        "Speed limit",
                        unit="mm/day",
                        placeholder="1.0 (default)",
                        help="Of the distal fragment end and of every structure without its "
                        "own; given with a number of adjustments, a faster plan is refused.",
                    ),
                    Field(
                        OVERRIDES_POINTER,
                        "Overrides",
                        kind="choice",
                        choices=OVERRIDE_CHOICES,
                        help="Checks the surgeon overrides by name; the plan records them and "
                        "every page of the prescription shows them in red.",
                    ),
                    Field(
                        "/correction/trajectory",
                        "Trajectory",
                        kind="choice",
                        choices=(
                            ("", "equal strut increments (default)"),
                            ("equal_strut_increments", "equal strut increments"),
                            ("straight_line", "straight line"),
                        ),
                    ),
                ),
                pointer="/correction",
                always=True,
            ),
        ),
    )
    clinic = Section(
        "Clinic (printed on the patient's sheet)",
        (
            Group(
                "Clinic",
                (
                    Field("/clinic/name", "Clinic name", kind="text", placeholder="e.g. ward"),
                    Field("/clinic/phone", "Clinic phone", kind="text", placeholder="as dialled"),
                    Field("/clinic/surgeon", "Surgeon", kind="text", placeholder="optional"),
                    Field(
                        WEEKDAYS_POINTER,
                        "Clinic days",
                        kind="text",
                        placeholder="mon, tue, wed, thu, fri",
                        help="The days the clinic sees patients (mon ... sun, separated by "
                        "commas): check-ups, strut changes and the last visit fall on them. "
                        "Blank: the service's clinic days.",
                    ),
                ),
                pointer="/clinic",
                note="The name and phone the patient calls; left blank, the sheet has lines "
                "for the clinic to write them.",
            ),
        ),
        pointer="/clinic",
    )
    structures = Section(
        "Structures at risk",
        tuple(structure_group(row) for row in range(STRUCTURE_ROWS)),
        pointer=STRUCTURES_POINTER,
        note="Points whose speed is limited besides the distal fragment end; blank rows are "
        "left out.",
    )
    return PlanForm(
        (
            patient,
            frame,
            deformity_section(),
            mounting,
            struts_section(strut_sizes),
            correction,
            clinic,
            structures,
        ),
        revision=revision,
    )
