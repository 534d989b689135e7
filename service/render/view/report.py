"""The clinician's report in words: the frame, the measurements and the schedule's facts, the
uncertainty and mounting-consistency sentences, the deformity by limb, the paper's
measurements, the path figures and the points of interest."""

from __future__ import annotations

from typing import Final

from gsfixator_core.inputs.anatomy import CLINICAL_COMPONENTS, cortex_direction
from service.render.view.formats import fmt_fixed, fmt_number
from service.render.view.sheet import adjustments_by_day
from service.schemas import Frame, Measurements, Plan
from service.schemas.plan import (
    MountingConsistencyOut,
    PointOfInterestOut,
    UncertaintyOut,
)


def frame_lines(frame: Frame) -> tuple[str, ...]:
    """The frame in the report's words: its rings' sides or joints, mm."""
    if frame.proximal_ring_sides_mm is not None:
        proximal = " / ".join(fmt_number(v) for v in frame.proximal_ring_sides_mm)
        distal = " / ".join(fmt_number(v) for v in frame.distal_ring_sides_mm or ())
        return (
            "3-3 frame (ring triangles)",
            f"proximal ring sides a1 / a2 / a3: {proximal} mm",
            f"distal ring sides b1 / b2 / b3: {distal} mm",
        )
    lines = ["6-6 frame (joints, mm)"]
    for label, joints in (
        ("proximal A", frame.proximal_joints_mm),
        ("distal B", frame.distal_joints_mm),
    ):
        points = "; ".join(
            f"{label}{i + 1} ({', '.join(fmt_number(v) for v in joint)})"
            for i, joint in enumerate(joints or ())
        )
        lines.append(points)
    return tuple(lines)


def _unit(name: str) -> tuple[str, str]:
    for suffix, unit in (("_mm", " mm"), ("_deg", "\N{DEGREE SIGN}")):
        if name.endswith(suffix):
            return name[: -len(suffix)], unit
    return name, ""


def measurements(measurements: Measurements) -> tuple[tuple[str, str], ...]:
    """Each measurement the request gave (in the order of the model's fields), as printed."""
    entries = []
    for name, value in measurements.model_dump(exclude_unset=True).items():
        if value is None:
            continue
        symbol, unit = _unit(name)
        entries.append((symbol, fmt_number(value) + unit))
    return tuple(entries)


def facts(plan: Plan) -> tuple[tuple[str, str], ...]:
    """The report's facts as (name, value) pairs: the schedule's, the uncertainty's, the
    mounting consistency's."""
    return (*schedule_facts(plan), *_uncertainty_facts(plan), *_consistency_facts(plan))


def schedule_facts(plan: Plan) -> tuple[tuple[str, str], ...]:
    """The schedule's facts as (name, value) pairs: its dates, adjustments,
    trajectory, strut catalogue and rounding."""
    s = plan.schedule
    per_day = s.adjustments_per_day
    counts = set(adjustments_by_day(plan).values())
    start = "not given (days only)" if s.start_date is None else s.start_date.isoformat()
    end = f"day {s.last_day}" if s.end_date is None else s.end_date.isoformat()
    a_day = f"{per_day} (slots 1-{per_day})" if per_day > 1 else "1"
    if counts and counts != {per_day}:
        a_day = (
            f"{per_day} asked; {min(counts)} to {max(counts)} on the sheet (an adjustment "
            "that would change no reading is left out)"
        )
    exact: tuple[tuple[str, str], ...] = ()
    if s.exact_days is not None and s.days_added_by_rounding is not None:
        exact = (
            (
                "Days",
                f"{s.days}: {s.exact_days} turned exactly, {s.days_added_by_rounding} added "
                "for the whole graduations of the readings",
            ),
        )
    return (
        ("Start date (day 1)", start),
        ("Last adjustment", end),
        ("Adjustments", f"{s.adjustments} on days {s.first_day}-{s.last_day}"),
        *exact,
        ("Adjustments a day", a_day),
        ("Trajectory", s.trajectory.replace("_", " ")),
        ("Strut catalogue", s.strut_catalogue),
        ("Largest rounding error", f"{fmt_fixed(s.max_rounding_error_mm)} mm"),
        ("Line deviation, max", f"{fmt_fixed(s.max_deviation_from_line_mm)} mm"),
        *((("Latency", f"{s.latency_days} days"),) if s.latency_days is not None else ()),
        *((("Surgery", s.surgery_date.isoformat()),) if s.surgery_date is not None else ()),
        *((("Check-ups", f"every {s.checkup_every_days} days"),) if s.checkup_every_days else ()),
    )


#: How the clinician's report names a measurement whose estimate drives the uncertainty.
_MEASUREMENT_WORDS = {
    "delta_Ax_deg": "the axial rotation estimate (delta_Ax)",
    "delta_0_deg": "the ring rotation (delta_0)",
    "beta_L_deg": "the lateral-view angle (beta_L)",
    "beta_AP_deg": "the AP-view angle (beta_AP)",
    "beta_L_prox_deg": "the proximal lateral-view angle",
    "beta_AP_prox_deg": "the proximal AP-view angle",
    "c_L_mm": "the distal fragment length (c_L)",
    "b_mm": "the proximal fragment length (b)",
    "b_L_mm": "the proximal fragment length (b_L)",
    "h_0_mm": "the mounting height (h_0)",
}
#: What to do about a measurement that drives the uncertainty.
_CONFIRM = {
    "delta_Ax_deg": "confirm it on CT",
    "delta_0_deg": "check the ring rotation on the axial view",
}


def measurement_words(name: str) -> str:
    """How the clinician's report names a measurement (``delta_Ax_deg``: "the axial rotation
    estimate (delta_Ax)"); a name it has no words for is itself."""
    if name in _MEASUREMENT_WORDS:
        return _MEASUREMENT_WORDS[name]
    if name[:2] in ("q_", "r_"):
        ring = "proximal" if name.startswith("q_") else "distal"
        return f"the {ring} bone-to-ring offset ({name.removesuffix('_mm')})"
    return name


def uncertainty_sentence(u: UncertaintyOut) -> str:
    """The Monte Carlo figures in one line: p50 and p95 of the residual at the fracture and of
    its angle (one decimal), and the trials."""
    return (
        f"residual at the fracture {fmt_fixed(u.residual_mm.p50, 1)} mm (p50), "
        f"{fmt_fixed(u.residual_mm.p95, 1)} mm (p95); angle {fmt_fixed(u.residual_deg.p50, 1)}"
        f" deg (p50), {fmt_fixed(u.residual_deg.p95, 1)} deg (p95); {u.trials} trials"
    )


def error_sources(u: UncertaintyOut, count: int = 3) -> tuple[str, ...]:
    """The ``count`` largest sources of the residual at the fracture in words, each with its
    share and what to do about it (a source without a share left out)."""
    sentences = []
    for name in u.largest_mm[:count]:
        share = u.share_mm.get(name, 0.0)
        if share <= 0.0:
            continue
        advice = _CONFIRM.get(name, "measure it again")
        sentences.append(
            f"{measurement_words(name)} gives {share * 100:.0f} % of the expected error at "
            f"the fracture: {advice}"
        )
    return tuple(sentences)


def _uncertainty_facts(plan: Plan) -> tuple[tuple[str, str], ...]:
    """The Monte Carlo figures, and the largest sources of error said in words."""
    u = plan.uncertainty
    if u is None:
        return ()
    return (
        ("Uncertainty", uncertainty_sentence(u)),
        *(("Source of error", sentence) for sentence in error_sources(u)),
    )


def consistency_sentence(m: MountingConsistencyOut) -> str:
    """How far the strut readings at mounting put the fragment end and the ring from where
    the radiographs put them (one decimal)."""
    return (
        f"the struts as read put the fragment end {fmt_fixed(m.distance_mm, 1)} mm and the "
        f"ring {fmt_fixed(m.angle_deg, 1)} deg from where the radiographs put them"
    )


def _consistency_facts(plan: Plan) -> tuple[tuple[str, str], ...]:
    """The readings at mounting against the radiographs."""
    m = plan.mounting_consistency
    if m is None:
        return ()
    return (("Readings at mounting", consistency_sentence(m)),)


def limb(plan: Plan) -> str:
    """The patient's side and bone (``Right tibia``), empty without a patient."""
    if plan.patient is None:
        return ""
    return f"{plan.patient.side} {plan.patient.bone}".capitalize()


def deformity(plan: Plan) -> tuple[str, ...]:
    """The request's clinical deformity, one line a component (none without one)."""
    d = plan.request.deformity
    if d is None:
        return ()
    a1 = d.a1_direction if d.a1_direction is not None else f"{fmt_number(d.a1_angle)} deg"
    lines = [f"{d.side} {d.bone}".capitalize(), f"A1 points {a1}"]
    for component in CLINICAL_COMPONENTS:
        part = getattr(d, component.part)
        if part is None:
            continue
        value = fmt_number(getattr(part, component.unit))
        shown = f"{value}\N{DEGREE SIGN}" if component.unit == "deg" else f"{value} mm"
        lines.append(f"{component.label} {shown} {part.type}")
    offsets = plan.request.frame_offsets
    if offsets is not None:
        lines.append(
            f"ring centre {fmt_number(offsets.ap.mm)} mm {offsets.ap.type} (AP), "
            f"{fmt_number(offsets.lateral.mm)} mm {offsets.lateral.type} (lateral), "
            f"{fmt_number(offsets.axial.mm)} mm {offsets.axial.type} of the osteotomy"
        )
        if offsets.rotary is not None:
            lines.append(
                f"ring turned {fmt_number(offsets.rotary.deg)}\N{DEGREE SIGN} "
                f"{offsets.rotary.type} from where A1 is said to point"
            )
    return tuple(lines)


def paper_measurements(plan: Plan) -> tuple[tuple[str, str], ...]:
    """The paper's measurements the planning used, as (name, value) pairs (none if the plan
    has none)."""
    if plan.paper_measurements is None:
        return ()
    entries = []
    for name, value in plan.paper_measurements.model_dump().items():
        if value is None:
            continue
        symbol, unit = _unit(name)
        entries.append((symbol, fmt_fixed(value) + unit))
    return tuple(entries)


def path(plan: Plan) -> tuple[tuple[str, str], ...]:
    """The path figures: smallest gap between the bone ends and strut clearance, largest
    joint angle."""
    s = plan.schedule
    entries: list[tuple[str, str]] = []
    if plan.bone_diameter_mm is not None:
        entries.append(("Bone diameter", f"{fmt_number(plan.bone_diameter_mm)} mm"))

    def extreme(values: list[tuple[float, int]], lowest: bool) -> tuple[float, int] | None:
        if not values:
            return None
        return min(values) if lowest else max(values)

    separation = extreme(
        [
            (v.bone_end_separation_mm, v.step)
            for v in plan.steps
            if v.bone_end_separation_mm is not None
        ],
        lowest=True,
    )
    if separation is not None:
        overlap = " (negative: the ends overlap)" if separation[0] < 0 else ""
        first, last = plan.steps[0], plan.steps[-1]
        ends = ""
        if first.bone_end_separation_mm is not None and last.bone_end_separation_mm is not None:
            ends = (
                f"; {fmt_fixed(first.bone_end_separation_mm)} mm at mounting, "
                f"{fmt_fixed(last.bone_end_separation_mm)} mm at the end"
            )
        entries.append(
            (
                "Gap between the bone ends",
                f"smallest {fmt_fixed(separation[0])} mm at step {separation[1]}{overlap}{ends}",
            )
        )
    clearance = extreme(
        [(v.strut_clearance_mm, v.step) for v in plan.steps if v.strut_clearance_mm is not None],
        lowest=True,
    )
    if clearance is not None:
        against = (
            ""
            if s.strut_diameter_mm is None
            else f"; strut diameter {fmt_number(s.strut_diameter_mm)} mm"
        )
        entries.append(
            (
                "Smallest strut clearance",
                f"{fmt_fixed(clearance[0])} mm at step {clearance[1]}{against}",
            )
        )
    angle = extreme(
        [(v.max_joint_angle_deg, v.step) for v in plan.steps if v.max_joint_angle_deg is not None],
        lowest=False,
    )
    if angle is not None:
        limit = (
            ""
            if s.max_joint_angle_deg is None
            else f"; limit {fmt_number(s.max_joint_angle_deg)}\N{DEGREE SIGN}"
        )
        entries.append(
            (
                "Largest joint angle",
                f"{fmt_fixed(angle[0], 1)}\N{DEGREE SIGN} at step {angle[1]}{limit}",
            )
        )
    return tuple(entries)


#: The points of interest the core names first: the distal fragment end, then its cortex
#: every 45 deg from u' (:func:`gsfixator_core.planning.delivery.points_of_interest`).
_CORTEX_POINTS: Final = range(1, 9)


def point_name(plan: Plan, index: int) -> str:
    """How the report names point of interest ``index``: a cortex point by its anatomical
    side when the plan knows the limb's side and where A1 points ("the anteromedial
    cortex"), else as the plan names it."""
    d = plan.request.deformity
    name = plan.points_of_interest[index].name
    if d is None or index not in _CORTEX_POINTS or not name.startswith("the cortex at "):
        return name
    return f"the {cortex_direction(45.0 * (index - 1), d.side, d.a1_angle)} cortex"


def points(plan: Plan) -> tuple[str, ...]:
    """Each point's worst day, worst run of days and limit (docs/pace.md)."""
    window = plan.schedule.pace_window_days

    def run(p: PointOfInterestOut) -> str:
        if p.worst_window_mean_mm_per_day is None or window is None:
            return ""
        return f", {fmt_fixed(p.worst_window_mean_mm_per_day)} mm/day over its worst {window} days"

    return tuple(
        f"{point_name(plan, k)}: at most {fmt_fixed(p.max_speed_mm_per_day)} mm on a day{run(p)} "
        f"(limit {fmt_fixed(p.max_rate_mm_per_day)} mm/day)"
        for k, p in enumerate(plan.points_of_interest)
    )
