"""The planning rules: the one path from a validated request to the core and back, as a
typed plan.

``PlanRequest -> core inputs -> gsfixator_core.plan_correction -> PlanContent``: the request
is translated to the core's dataclasses (:mod:`service.plans.core_inputs`), and this module
builds the plan's pydantic models once, directly from the core's arrays, and names the
refusals; it computes nothing clinical itself. The store stamps
the content into a :class:`~service.schemas.Plan` (id, time, lineage, software version), which
is what every reader takes from then on.
"""

from __future__ import annotations

import datetime as dt
from typing import Any, Protocol

import numpy as np

from gsfixator_core import Frame
from gsfixator_core.errors import FixatorError, RevisionMismatchError
from gsfixator_core.geometry.rotation import FloatArray
from gsfixator_core.inputs.anatomy import CLINICAL_NAMES, PaperDeformity, clinical_deformity
from gsfixator_core.pipeline import PlanResult, plan_correction
from gsfixator_core.planning.options import RevisionStart
from gsfixator_core.planning.struts import StrutChange
from service.kinematics.documents import float_list
from service.kinematics.inputs import coordinate_frame, core_frame
from service.plans.core_inputs import (
    core_options,
    plan_measurements,
    plan_mounting,
    proximal_rotation,
    ring_a1_angle_deg,
    ring_catalogue,
    shortening_left_mm,
)
from service.plans.limits import check_limits
from service.plans.words import deformity_words
from service.schemas import Plan, PlanContent, PlanRequest, PlanWarning, Step
from service.schemas.measurements import DEFORMITY_FIELDS, OFFSET_FIELDS
from service.schemas.plan import (
    CheckupDay,
    MountingConsistencyOut,
    PaperMeasurements,
    PaperMountingOut,
    PatientOut,
    PercentilesOut,
    PointOfInterestOut,
    ScheduleSummary,
    StrutChangeOut,
    StrutSizeOut,
    UncertaintyOut,
    VisitOut,
)
from service.settings import WEEKDAYS, Settings

__all__ = ["Planner", "checked_plan_content", "plan_content", "schedule_content"]


class Planner(Protocol):
    """What computes a plan's content: :func:`plan_content`, or a test's stand-in for it.

    ``parent`` is the plan a revision continues; ``start``, where given, the readings and day
    it starts from (a check-up's), else it starts from the parent's last step."""

    def __call__(
        self,
        request: PlanRequest,
        settings: Settings,
        parent: Plan | None,
        *,
        start: RevisionStart | None = None,
    ) -> PlanContent: ...


def _instruction(change: StrutChange, day: int, date: dt.date | None, *, by_patient: bool) -> str:
    """The clinician's instruction of a strut change: by the clinic at its visit, unless the
    patient changes struts."""
    when = f"day {day}" + ("" if date is None else f" ({date.isoformat()})")
    if by_patient:
        return (
            f"On {when}, before adjustment {change.step}: set a new {change.to_size} strut to "
            f"{change.set_reading_mm:g} mm and replace strut {change.strut} "
            f"({change.from_size}) with it, one strut at a time."
        )
    return (
        f"At the clinic visit of {when}, before adjustment {change.step}: the clinic sets a "
        f"new {change.to_size} strut to {change.set_reading_mm:g} mm and replaces strut "
        f"{change.strut} ({change.from_size}) with it, one strut at a time."
    )


def _rows(a: FloatArray) -> list[Any]:
    """The rows of a core array as plain floats, converted in one call for every step (one
    conversion a step and field cost more than the steps' validation)."""
    rows: list[Any] = np.asarray(a, dtype=np.float64).tolist()
    return rows


def _steps(frame: Frame, s: PlanResult) -> list[Step]:
    """Steps 0..n of a core schedule."""
    checkups = s.checkup_steps
    motion = s.motion
    assert s.struts is not None and s.readings_mm is not None and s.set_lengths_mm is not None
    assert s.rounding_error_mm is not None and s.options.catalogue is not None
    names = [size.name for size in s.options.catalogue.sizes]
    counts = s.real_assembly_modes
    change = np.vstack([np.zeros((1, 6)), np.diff(s.set_lengths_mm, axis=0)])
    lengths = _rows(motion.lengths_mm)
    joints = motion.distal_joints_mm.tolist()
    centres = _rows(motion.position_mm)
    rotations = _rows(motion.rotation_deg)
    fragment_ends = _rows(motion.distal_fragment_end_mm)
    openings = _rows(motion.fracture_opening_mm)
    conditions = _rows(motion.condition_number)
    days = s.day.tolist()
    slots = s.slot.tolist()
    size_indices = s.struts.size_index.tolist()
    readings = _rows(s.readings_mm)
    changes = _rows(change)
    set_lengths = _rows(s.set_lengths_mm)
    rounding = _rows(s.rounding_error_mm)
    deviations = _rows(s.deviation_from_line_mm)
    speeds = _rows(s.point_speed_mm_per_day)
    path = s.path
    separations = _rows(path.bone_end_separation_mm)
    clearances = _rows(path.strut_clearance_mm)
    joint_angles = np.asarray(path.joint_angles_deg)
    # the largest of each step's angles: a maximum is exact, so one reduction over the steps
    # gives each step's own
    max_angles = _rows(joint_angles.reshape(joint_angles.shape[0], -1).max(axis=1))
    near_ends = [
        [j + 1 for j, near in enumerate(row) if near]
        for row in np.asarray(path.near_range_end).tolist()
    ]
    return [
        Step(
            step=i,
            strut_lengths_mm=lengths[i],
            distal_joints_mm=joints[i],
            distal_ring_center_mm=centres[i],
            rotation_deg=rotations[i],
            distal_fragment_end_mm=fragment_ends[i],
            fracture_opening_mm=openings[i],
            jacobian_condition_number=conditions[i],
            real_assembly_modes=counts[i],
            day=int(days[i]),
            slot=int(slots[i]),
            date=s.date[i],
            strut_sizes=[names[k] for k in size_indices[i]],
            strut_readings_mm=readings[i],
            strut_reading_changes_mm=changes[i],
            set_strut_lengths_mm=set_lengths[i],
            rounding_error_mm=rounding[i],
            deviation_from_line_mm=deviations[i],
            point_speeds_mm_per_day=speeds[i],
            bone_end_separation_mm=separations[i],
            strut_clearance_mm=clearances[i],
            max_joint_angle_deg=max_angles[i],
            near_range_end_struts=near_ends[i],
            checkup=bool(checkups[i]),
        )
        for i in range(s.steps + 1)
    ]


def _summary(s: PlanResult, request: PlanRequest) -> ScheduleSummary:
    """The calendar of a core schedule."""
    assert s.rounding_error_mm is not None and s.options.catalogue is not None
    first, last = int(s.day[1]), int(s.day[-1])
    c = request.correction
    catalogue = s.options.catalogue
    surgery = (
        None
        if s.date[1] is None or c.latency_days is None
        else s.date[1] - dt.timedelta(days=c.latency_days)
    )
    return ScheduleSummary(
        latency_days=c.latency_days,
        surgery_date=surgery,
        checkup_every_days=c.checkup_every_days,
        clinic_weekdays=[WEEKDAYS[d] for d in sorted(s.options.clinic_weekdays)],
        visits=[VisitOut(day=v.day, date=v.date, reasons=list(v.reasons)) for v in s.visits],
        strut_colours=list(catalogue.strut_colours),
        strut_diameter_mm=catalogue.diameter_mm,
        max_joint_angle_deg=catalogue.max_joint_angle_deg,
        adjustments=s.steps,
        days=last - first + 1,
        first_day=first,
        last_day=last,
        adjustments_per_day=s.options.adjustments_per_day,
        exact_days=s.exact_days,
        days_added_by_rounding=None if s.exact_days is None else s.days - s.exact_days,
        pace_window_days=min(s.options.pace.window_days, s.days),
        start_date=s.date[1],
        end_date=s.date[-1],
        trajectory=s.options.trajectory,
        strut_catalogue=s.options.catalogue.name,
        max_rounding_error_mm=float(np.max(s.rounding_error_mm)),
        max_deviation_from_line_mm=float(np.max(s.deviation_from_line_mm)),
    )


def _strut_sizes(s: PlanResult) -> list[StrutSizeOut]:
    """The catalogue's sizes the schedule uses, in catalogue order."""
    assert s.struts is not None and s.options.catalogue is not None
    sizes = s.options.catalogue.sizes
    return [
        StrutSizeOut(
            name=sizes[k].name,
            min_length_mm=sizes[k].min_length_mm,
            max_length_mm=sizes[k].max_length_mm,
            reading_offset_mm=sizes[k].reading_offset_mm,
            graduation_mm=sizes[k].graduation_mm,
            colour=sizes[k].colour,
        )
        for k in sorted(set(s.struts.size_index.ravel().tolist()))
    ]


def _strut_changes(s: PlanResult, patient_changes_struts: bool) -> list[StrutChangeOut]:
    """The strut swaps of a core schedule, in order, with their printed instructions."""
    assert s.struts is not None
    return [
        StrutChangeOut(
            strut=c.strut,
            step=c.step,
            day=int(s.day[c.step]),
            date=s.date[c.step],
            from_size=c.from_size,
            to_size=c.to_size,
            set_reading_mm=c.set_reading_mm,
            instruction=_instruction(
                c, int(s.day[c.step]), s.date[c.step], by_patient=patient_changes_struts
            ),
        )
        for c in s.struts.changes
    ]


def _points_of_interest(s: PlanResult) -> list[PointOfInterestOut]:
    """The distal fragment end, its cortex, then each structure at risk, with their limits
    and speeds."""
    positions = _rows(s.point_positions_mm)
    ring_positions = _rows(s.point_ring_positions_mm)
    limits = _rows(s.point_limit_mm_per_day)
    # each point's fastest step: a maximum is exact, so one reduction gives every point's own
    fastest = _rows(np.max(s.point_speed_mm_per_day, axis=0))
    worst_windows = _rows(s.point_worst_window_mean_mm_per_day)
    means = _rows(s.point_mean_mm_per_day)
    return [
        PointOfInterestOut(
            name=name,
            position_mm=positions[k],
            position_ring_mm=ring_positions[k],
            max_rate_mm_per_day=limits[k],
            max_speed_mm_per_day=fastest[k],
            worst_window_mean_mm_per_day=worst_windows[k],
            mean_speed_mm_per_day=means[k],
        )
        for k, name in enumerate(s.point_names)
    ]


def _paper(p: PaperDeformity) -> PaperMeasurements:
    return PaperMeasurements(
        beta_AP_deg=p.beta_AP_deg,
        beta_L_deg=p.beta_L_deg,
        delta_Ax_deg=p.delta_Ax_deg,
        e_x_mm=p.e_x_mm,
        e_y_mm=p.e_y_mm,
        e_z_mm=p.e_z_mm,
    )


def _uncertainty(s: PlanResult) -> UncertaintyOut | None:
    """The core's Monte Carlo figures, as the plan carries them."""
    u = s.uncertainty
    if u is None:
        return None
    return UncertaintyOut(
        trials=u.trials,
        residual_mm=PercentilesOut(p50=u.residual_mm.p50, p95=u.residual_mm.p95),
        residual_deg=PercentilesOut(p50=u.residual_deg.p50, p95=u.residual_deg.p95),
        sd=dict(u.sd),
        share_mm=dict(u.share_mm),
        share_deg=dict(u.share_deg),
        largest_mm=list(u.largest_mm),
        largest_deg=list(u.largest_deg),
        failed_trials=u.failed_trials,
    )


def _consistency(s: PlanResult, request: PlanRequest) -> MountingConsistencyOut | None:
    """Readings at mounting against the radiographs, the implied deformity in the request's
    terms."""
    mc = s.mounting_consistency
    if mc is None:
        return None
    clinical = None
    d = request.deformity
    if d is not None:
        a1 = ring_a1_angle_deg(request)
        assert a1 is not None
        implied = clinical_deformity(mc.implied_deformity, d.side, a1, mc.proximal_bone_rotation)
        clinical = {name: float(getattr(implied, name)) for name in CLINICAL_NAMES}
        gap = request.measurements.bone_end_gap_mm or 0.0
        clinical["short_mm"] = shortening_left_mm(clinical["short_mm"], gap, request)
    return MountingConsistencyOut(
        distance_mm=mc.distance_mm,
        angle_deg=mc.angle_deg,
        implied_measurements=_paper(mc.implied_deformity),
        implied_deformity=clinical,
    )


def schedule_content(
    request: PlanRequest, frame: Frame, s: PlanResult, used: PaperDeformity
) -> PlanContent:
    """The plan content of a core schedule computed for ``request`` (which it echoes), from
    the six deformity measurements ``used``."""
    m = s.mounting
    d = request.deformity
    placed = plan_mounting(request)
    content = PlanContent(
        paper_measurements=_paper(used),
        patient=None if d is None else PatientOut(side=d.side, bone=d.bone),
        overrides=list(s.overrides),
        bone_diameter_mm=s.bone_diameter_mm,
        uncertainty=_uncertainty(s),
        mounting_consistency=_consistency(s, request),
        step_0_from_readings=s.options.frame_state is not None,
        patient_ref=request.patient_ref,
        request=request,
        proximal_fragment_length_mm=m.proximal_fragment_length_mm,
        distal_fragment_length_mm=m.distal_fragment_length_mm,
        initial_strut_lengths_mm=float_list(s.motion.lengths_mm[0]),
        final_strut_lengths_mm=float_list(m.final_lengths_mm),
        warnings=[PlanWarning(code=w.code, message=w.message, values=w.values) for w in s.warnings],
        schedule=_summary(s, request),
        strut_sizes=_strut_sizes(s),
        strut_changes=_strut_changes(s, request.correction.patient_changes_struts),
        points_of_interest=_points_of_interest(s),
        steps=_steps(frame, s),
    )
    if placed is None:  # other plans stay as they were, byte for byte (no null member)
        return content
    mounting = PaperMountingOut(
        b_mm=placed.b_mm,
        q_x_mm=placed.q_x_mm,
        q_y_mm=placed.q_y_mm,
        a1_angle_deg=placed.a1_angle_deg,
    )
    return content.model_copy(update={"paper_mounting": mounting})


def plan_content(
    request: PlanRequest,
    settings: Settings,
    parent: Plan | None,
    *,
    start: RevisionStart | None = None,
) -> PlanContent:
    """The plan the core computes for ``request`` (``parent``: the plan a revision
    continues, from ``start`` when given — a check-up's readings — else from its last step);
    raises ``FixatorError``."""
    given = request.frame
    frame_in = (
        given if given.proximal_ring is None else coordinate_frame(given, ring_catalogue(settings))
    )
    frame = core_frame(frame_in)
    measurements, used = plan_measurements(request, parent, start)
    options = core_options(request, settings, parent, start=start)
    try:
        schedule = plan_correction(frame, measurements, options)
    except RevisionMismatchError as exc:
        if start is not None:
            _refer_to_start(exc, request, start)
        raise
    except FixatorError as exc:
        if request.deformity is not None and exc.field in DEFORMITY_FIELDS:
            exc.field = "deformity"  # the request gave it in clinical terms
        if request.frame_offsets is not None and exc.field in OFFSET_FIELDS:
            exc.field = "frame_offsets"  # the request placed the ring by its offsets
        if exc.field == "final_gap_mm":
            exc.field = "deformity.axial_translation"
        raise
    content = schedule_content(request, frame, schedule, used)
    illustrative = settings.strut_catalogue is None  # the catalogue shipped, not a hospital's
    summary = content.schedule.model_copy(update={"strut_catalogue_illustrative": illustrative})
    content = content.model_copy(update={"schedule": summary})
    if start is not None:
        checkup = CheckupDay(day=start.last_day, date=start.last_date)
        content = content.model_copy(update={"start_checkup": checkup})
    if frame_in is given:
        return content
    return content.model_copy(update={"catalogue_frame": frame_in})


def _refer_to_start(exc: RevisionMismatchError, request: PlanRequest, start: RevisionStart) -> None:
    """Point a revision mismatch from a check-up's readings at the deformity the request
    gives, saying (in the request's terms) the deformity those readings hold."""
    exc.field = "measurements" if request.deformity is None else "deformity"
    agreeing = {
        k.removeprefix("agreeing_"): float(v)
        for k, v in exc.values.items()
        if k.startswith("agreeing_")
    }
    d, a1 = request.deformity, ring_a1_angle_deg(request)
    if d is None or a1 is None or len(agreeing) != 6:
        return
    proximal = proximal_rotation(request)
    clinical = clinical_deformity(PaperDeformity(**agreeing), d.side, a1, proximal)
    signed = {name: float(getattr(clinical, name)) for name in CLINICAL_NAMES}
    gap = float(exc.values.get("ring_position_difference_mm", 0.0))
    exc.reason = (
        f"with {start.described_as} the distal ring sits {gap:.1f} mm from where this "
        "deformity puts it: a revision from a check-up gives the deformity left at the "
        f"check-up, which those readings hold: {deformity_words(signed)}"
    )
    exc.values = {**exc.values, **{f"agreeing_{k}": v for k, v in signed.items()}}


def checked_plan_content(
    planner: Planner,
    request: PlanRequest,
    settings: Settings,
    parent: Plan | None = None,
    *,
    start: RevisionStart | None = None,
) -> PlanContent:
    """The content ``planner`` computes, once :func:`~service.plans.limits.check_limits` has
    admitted the request (and the parent a revision continues, from ``start`` if given)."""
    check_limits(request, settings, parent)
    return planner(request, settings, parent, start=start)
