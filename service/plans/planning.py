"""The one path from a validated request to the core and back, as a typed plan.

``PlanRequest -> core inputs -> gsfixator_core.plan_correction -> PlanContent``: this
module translates the request to the core's dataclasses and builds the plan's pydantic models
once, directly from the core's arrays; it computes nothing clinical itself. The store stamps
the content into a :class:`~service.schemas.Plan` (id, time, lineage, software version), which
is what every reader takes from then on.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import json
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Protocol

import numpy as np

from gsfixator_core import Frame, Measurements
from gsfixator_core.errors import FixatorError, InvalidInputError, RevisionMismatchError
from gsfixator_core.geometry.rotation import FloatArray
from gsfixator_core.inputs.anatomy import (
    ClinicalDeformity,
    PaperDeformity,
    anatomical_axes,
    anatomical_position_mm,
    clinical_deformity,
    cortex_direction,
    paper_deformity,
    proximal_bone_rotation,
)
from gsfixator_core.inputs.frame_offsets import FrameOffsets, PaperMounting, paper_mounting
from gsfixator_core.inputs.frame_offsets import ring_a1_angle_deg as ring_a1_angle
from gsfixator_core.inputs.radiographs import fragment_axis
from gsfixator_core.inputs.rings import RingCatalogue
from gsfixator_core.kinematics.mounting import ASSUMED_BONE_DIAMETER_MM
from gsfixator_core.pipeline import PlanResult, plan_correction
from gsfixator_core.planning.options import (
    CorrectionOptions,
    FrameState,
    PaceRule,
    PointOfInterest,
    RevisionStart,
)
from gsfixator_core.planning.struts import StrutCatalogue, StrutChange
from service.kinematics.documents import float_list
from service.kinematics.inputs import coordinate_frame, core_frame, core_measurements
from service.plans.limits import check_limits
from service.plans.words import CLINICAL_COMPONENTS, deformity_words
from service.schemas import Plan, PlanContent, PlanRequest, PlanWarning, Step
from service.schemas.deformity import HingePoint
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
    StructureAtRisk,
    StrutChangeOut,
    StrutSizeOut,
    UncertaintyOut,
    VisitOut,
)
from service.settings import WEEKDAYS, Settings, Weekday

__all__ = [
    "Planner",
    "checked_plan_content",
    "core_options",
    "plan_content",
    "plan_measurements",
    "plan_mounting",
    "revision_start",
    "ring_a1_angle_deg",
    "ring_catalogue",
    "schedule_content",
    "strut_catalogue",
    "structure_position_mm",
]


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


@lru_cache(maxsize=8)
def _catalogue_from(path: str | None) -> StrutCatalogue:
    if path is None:
        ref = resources.files("gsfixator_core") / "data" / "generic_struts.json"
        return StrutCatalogue.from_mapping(json.loads(ref.read_text("utf-8")))
    return StrutCatalogue.from_file(Path(path))


@lru_cache(maxsize=8)
def _rings_from(path: str | None) -> RingCatalogue:
    if path is None:
        ref = resources.files("gsfixator_core") / "data" / "generic_rings.json"
        return RingCatalogue.from_mapping(json.loads(ref.read_text("utf-8")))
    return RingCatalogue.from_file(Path(path))


def ring_catalogue(settings: Settings) -> RingCatalogue:
    """The ring catalogue the settings point to (cached per file). Production plans with the
    hospital's own only: the shipped generic one is illustrative."""
    if settings.ring_catalogue is None and settings.env == "production":
        raise InvalidInputError(
            "this service has no ring catalogue (GSFIXATOR_RING_CATALOGUE): the shipped "
            "generic one is illustrative and production does not plan with it; give the ring "
            "triangles or the joints instead",
            field="frame.proximal_ring.ring",
        )
    return _rings_from(None if settings.ring_catalogue is None else str(settings.ring_catalogue))


def strut_catalogue(settings: Settings) -> StrutCatalogue:
    """The strut catalogue the settings point to (cached per file)."""
    return _catalogue_from(
        None if settings.strut_catalogue is None else str(settings.strut_catalogue)
    )


def revision_start(parent: Plan) -> RevisionStart:
    """Where a revision starts: the parent plan's last settings and calendar."""
    last = parent.steps[-1]
    return RevisionStart(
        lengths_mm=tuple(float(v) for v in last.set_strut_lengths_mm),
        strut_sizes=tuple(str(v) for v in last.strut_sizes),
        last_day=int(last.day),
        last_date=last.date,
    )


def core_options(
    request: PlanRequest,
    settings: Settings,
    parent: Plan | None,
    *,
    start: RevisionStart | None = None,
) -> CorrectionOptions:
    """The core's schedule options from the request's ``correction``; a revision starts from
    ``start`` (a check-up's readings and day) when given, else from ``parent``'s last step."""
    c = request.correction
    rev = start if start is not None or parent is None else revision_start(parent)
    if (
        rev is not None
        and c.start_date is not None
        and rev.last_date is not None
        and c.start_date <= rev.last_date
    ):
        after = (
            "its parent's last adjustment day"
            if start is None
            else "the day of the check-up it starts from"
        )
        raise InvalidInputError(
            f"a revision must start after {after} ({rev.last_date.isoformat()}): give a "
            f"later start date, or none for the day after ({rev.last_date + dt.timedelta(days=1)})",
            field="correction.start_date",
        )
    return CorrectionOptions(
        steps=c.steps,
        days=c.days,
        overrides=frozenset(c.overrides),
        frame_state=(
            None
            if request.frame_state is None
            else FrameState(
                strut_sizes=tuple(request.frame_state.strut_sizes),
                strut_readings_mm=tuple(request.frame_state.strut_readings_mm),
            )
        ),
        uncertainty_trials=c.uncertainty_trials,
        uncertainty_sd={} if request.uncertainty is None else dict(request.uncertainty.sd),
        max_rate_mm_per_day=c.max_rate_mm_per_day,
        adjustments_per_day=c.adjustments_per_day,
        trajectory=c.trajectory,
        structures_at_risk=tuple(
            PointOfInterest(s.name, structure_position_mm(request, s), s.max_rate_mm_per_day)
            for s in c.structures_at_risk
        ),
        start_date=c.start_date,
        checkup_every_days=c.checkup_every_days,
        clinic_weekdays=frozenset(WEEKDAYS.index(d) for d in clinic_weekdays(request, settings)),
        cortex_names=cortex_names(request),
        catalogue=strut_catalogue(settings),
        revision_of=rev,
        max_steps=settings.max_steps,
        pace=PaceRule(
            day_factor=settings.pace_day_factor,
            window_factor=settings.pace_window_factor,
            structure_day_factor=settings.pace_structure_day_factor,
            structure_window_factor=settings.pace_structure_window_factor,
            window_days=settings.pace_window_days,
            added_days_fraction=settings.pace_added_days_fraction,
            consolidation_factor=settings.pace_consolidation_factor,
        ),
    )


def cortex_names(request: PlanRequest) -> tuple[str, ...] | None:
    """The eight cortex points at ``45 k`` deg from ``u'`` by their anatomical side ("the
    anteromedial cortex"), when the request gives the limb's side and where A1 points (turned
    by the rotary frame offset); ``None`` for a request in the paper's measurements."""
    d, a1 = request.deformity, ring_a1_angle_deg(request)
    if d is None or a1 is None:
        return None
    return tuple(f"the {cortex_direction(45.0 * k, d.side, a1)} cortex" for k in range(8))


def clinic_weekdays(request: PlanRequest, settings: Settings) -> list[Weekday]:
    """The weekdays the clinic sees patients: the request's clinic's, else the settings'."""
    clinic = request.clinic
    if clinic is not None and clinic.weekdays is not None:
        return list(clinic.weekdays)
    return list(settings.clinic_weekdays)


def structure_position_mm(
    request: PlanRequest, structure: StructureAtRisk
) -> tuple[float, float, float]:
    """Where a structure at risk lies in the distal fragment frame, mm: as given, or its anatomical
    position there (:func:`gsfixator_core.inputs.anatomy.anatomical_position_mm`, read with the
    deformity's side and A1 turned by the rotary frame offset)."""
    if structure.position is None:
        assert structure.position_mm is not None
        x, y, z = structure.position_mm
        return (x, y, z)
    a1, d = ring_a1_angle_deg(request), request.deformity
    assert a1 is not None and d is not None  # the request's validator saw to it
    p = anatomical_position_mm(d.side, a1, **structure.position.signed())
    return (float(p[0]), float(p[1]), float(p[2]))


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


def _steps(frame: Frame, s: PlanResult) -> list[Step]:
    """Steps 0..n of a core schedule."""
    checkups = s.checkup_steps
    motion = s.motion
    assert s.struts is not None and s.readings_mm is not None and s.set_lengths_mm is not None
    assert s.rounding_error_mm is not None and s.options.catalogue is not None
    sizes = s.options.catalogue.sizes
    counts = s.real_assembly_modes
    change = np.vstack([np.zeros((1, 6)), np.diff(s.set_lengths_mm, axis=0)])
    return [
        Step(
            step=i,
            strut_lengths_mm=float_list(motion.lengths_mm[i]),
            distal_joints_mm=motion.distal_joints_mm[i].tolist(),
            distal_ring_center_mm=float_list(motion.position_mm[i]),
            rotation_deg=float_list(motion.rotation_deg[i]),
            distal_fragment_end_mm=float_list(motion.distal_fragment_end_mm[i]),
            fracture_opening_mm=float_list(motion.fracture_opening_mm[i]),
            jacobian_condition_number=float(motion.condition_number[i]),
            real_assembly_modes=counts[i],
            day=int(s.day[i]),
            slot=int(s.slot[i]),
            date=s.date[i],
            strut_sizes=[sizes[k].name for k in s.struts.size_index[i]],
            strut_readings_mm=float_list(s.readings_mm[i]),
            strut_reading_changes_mm=float_list(change[i]),
            set_strut_lengths_mm=float_list(s.set_lengths_mm[i]),
            rounding_error_mm=float(s.rounding_error_mm[i]),
            deviation_from_line_mm=float(s.deviation_from_line_mm[i]),
            point_speeds_mm_per_day=float_list(s.point_speed_mm_per_day[i]),
            bone_end_separation_mm=float(s.path.bone_end_separation_mm[i]),
            strut_clearance_mm=float(s.path.strut_clearance_mm[i]),
            max_joint_angle_deg=float(np.max(s.path.joint_angles_deg[i])),
            near_range_end_struts=[int(j) + 1 for j in np.flatnonzero(s.path.near_range_end[i])],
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
        for k in sorted({int(k) for k in s.struts.size_index.ravel()})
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
    return [
        PointOfInterestOut(
            name=name,
            position_mm=float_list(s.point_positions_mm[k]),
            position_ring_mm=float_list(s.point_ring_positions_mm[k]),
            max_rate_mm_per_day=float(s.point_limit_mm_per_day[k]),
            max_speed_mm_per_day=float(np.max(s.point_speed_mm_per_day[:, k])),
            worst_window_mean_mm_per_day=float(s.point_worst_window_mean_mm_per_day[k]),
            mean_speed_mm_per_day=float(s.point_mean_mm_per_day[k]),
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
        clinical = {name: float(getattr(implied, name)) for name in CLINICAL_COMPONENTS}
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
    proximal = _proximal_rotation(request)
    clinical = clinical_deformity(PaperDeformity(**agreeing), d.side, a1, proximal)
    signed = {name: float(getattr(clinical, name)) for name in CLINICAL_COMPONENTS}
    gap = float(exc.values.get("ring_position_difference_mm", 0.0))
    exc.reason = (
        f"with {start.described_as} the distal ring sits {gap:.1f} mm from where this "
        "deformity puts it: a revision from a check-up gives the deformity left at the "
        f"check-up, which those readings hold: {deformity_words(signed)}"
    )
    exc.values = {**exc.values, **{f"agreeing_{k}": v for k, v in signed.items()}}


def plan_mounting(request: PlanRequest) -> PaperMounting | None:
    """The paper's ``b``, ``q_x``, ``q_y`` and A1's angle that the request's ``frame_offsets`` give
    (:func:`gsfixator_core.inputs.frame_offsets.paper_mounting`, along the proximal bone frame in
    mounting case 3), or ``None`` when the request gives the paper's measurements."""
    offsets, d = request.frame_offsets, request.deformity
    if offsets is None or d is None:
        return None
    return paper_mounting(
        FrameOffsets(**offsets.signed()), d.side, d.a1_angle, _proximal_rotation(request)
    )


def ring_a1_angle_deg(request: PlanRequest) -> float | None:
    """Where A1 points on the patient (from anterior, positive towards lateral, deg), the rotary
    frame offset applied; ``None`` without a clinical deformity."""
    d = request.deformity
    if d is None:
        return None
    if request.frame_offsets is None or request.frame_offsets.rotary is None:
        return d.a1_angle
    return ring_a1_angle(d.a1_angle, request.frame_offsets.signed()["external_rotation_deg"])


def _proximal_rotation(request: PlanRequest) -> FloatArray | None:
    """The proximal bone frame of mounting case 3 (``None`` in cases 1 and 2)."""
    if request.mounting_case != 3:
        return None
    given = request.measurements
    assert given.beta_L_prox_deg is not None and given.beta_AP_prox_deg is not None
    return proximal_bone_rotation(given.beta_L_prox_deg, given.beta_AP_prox_deg)


def plan_measurements(
    request: PlanRequest, parent: Plan | None = None, start: RevisionStart | None = None
) -> tuple[Measurements, PaperDeformity]:
    """The core's measurements of ``request`` and the six deformity measurements among them: as
    given, or from the clinical ``deformity``
    (:func:`gsfixator_core.inputs.anatomy.paper_deformity`; relative to the proximal bone frame in
    mounting case 3), with the bone ends as they are (``bone_end_gap_mm``; a revision's default is
    the gap at its ``start``, a check-up's readings, else the gap its ``parent`` left)."""
    given = request.measurements
    d = request.deformity
    if d is None:
        m = core_measurements(request.mounting_case, given)
        return m, PaperDeformity(
            beta_AP_deg=float(m.beta_AP_deg),
            beta_L_deg=float(m.beta_L_deg),
            delta_Ax_deg=float(m.delta_Ax_deg),
            e_x_mm=m.e_x_mm,  # type: ignore[arg-type]
            e_y_mm=m.e_y_mm,  # type: ignore[arg-type]
            e_z_mm=m.e_z_mm,  # type: ignore[arg-type]
        )
    proximal = _proximal_rotation(request)
    mounting = plan_mounting(request)
    a1 = d.a1_angle if mounting is None else mounting.a1_angle_deg
    signed = d.signed()
    try:
        paper = paper_deformity(ClinicalDeformity(side=d.side, a1_angle_deg=a1, **signed), proximal)
    except FixatorError as exc:
        exc.field = "deformity"
        raise
    # The bone ends as they are: the gap at mounting along the proximal fragment axis
    # (touching by default), and the shortening left as a gap at the end.
    gap = given.bone_end_gap_mm
    if gap is None and start is not None and start.fracture_opening_mm is not None:
        gap = float(np.asarray(start.fracture_opening_mm) @ _axis(proximal))
    if gap is None:
        gap = 0.0 if parent is None else bone_end_gap_mm(parent, -1, proximal)
    final_gap = gap + signed["short_mm"]
    axis = _axis(proximal)
    opening = np.array([paper.e_x_mm, paper.e_y_mm, paper.e_z_mm]) + final_gap * axis
    paper = dataclasses.replace(
        paper,
        e_x_mm=float(opening[0]),
        e_y_mm=float(opening[1]),
        e_z_mm=float(opening[2]),
    )
    values = {**given.model_dump(exclude={"bone_end_gap_mm"}), **dataclasses.asdict(paper)}
    if mounting is not None:
        values.update(b_mm=mounting.b_mm, q_x_mm=mounting.q_x_mm, q_y_mm=mounting.q_y_mm)
    diameter = (
        ASSUMED_BONE_DIAMETER_MM if given.bone_diameter_mm is None else given.bone_diameter_mm
    )
    prox = np.eye(3) if proximal is None else proximal
    measurements = Measurements(
        mounting_case=request.mounting_case,
        final_gap_mm=final_gap,
        hinge_mm=hinge_mm(d.hinge, paper, d.side, a1, prox, 0.5 * diameter),
        **values,
    )
    return measurements, paper


def shortening_left_mm(opening_short_mm: float, start_gap_mm: float, request: PlanRequest) -> float:
    """The shortening a frame still has to correct, mm: ``opening_short_mm`` is the clinical
    shortening its fragment opening reads as (minus the gap the ends stand apart), and the
    plan of ``request`` opens the ends from ``start_gap_mm`` by its own shortening; what is
    left is the rest of that (the readings at mounting and at a check-up are read so)."""
    d = request.deformity
    asked = 0.0 if d is None else d.signed()["short_mm"]
    return opening_short_mm + start_gap_mm + asked


def _axis(proximal: FloatArray | None) -> FloatArray:
    """The proximal fragment's axis in ``Gxyz``: ``z``, or the proximal bone frame's (case 3)."""
    return np.array([0.0, 0.0, 1.0]) if proximal is None else proximal[:, 2]


def bone_end_gap_mm(plan: Plan, step: int, proximal: FloatArray | None) -> float:
    """The gap between the bone ends at a plan's ``step`` (-1: the last, where a revision's
    bone ends stand when its parent's correction is done): the planned fracture opening along
    the proximal axis (``proximal``: the proximal bone frame, ``None`` for ``z``), mm."""
    return float(np.asarray(plan.steps[step].fracture_opening_mm) @ _axis(proximal))


def hinge_mm(
    hinge: str | HingePoint,
    paper: PaperDeformity,
    side: str,
    a1_angle_deg: float,
    proximal: FloatArray,
    radius_mm: float,
) -> tuple[float, float, float]:
    """The hinge of a correction in clinical terms as the core takes it: ``H - K`` in
    ``Gxyz``, mm (``paper``: the deformity's measurements, its opening ``e = KG1'_0``).

    ``"centre"``: the distal fragment's end (``e``); ``"opening"``: the distal fragment's
    cortex (``radius_mm`` from its end, square to the proximal axis) on the convex side of
    the resultant angulation, the centre when there is none; a :class:`HingePoint`: that
    point from the proximal fragment's end, turned into ``Gxyz`` by the anatomical axes of
    ``side`` and ``a1_angle_deg`` and the proximal bone frame ``proximal``.
    """
    opening = np.array([paper.e_x_mm, paper.e_y_mm, paper.e_z_mm], dtype=np.float64)
    if isinstance(hinge, HingePoint):
        anterior, lateral, distal = anatomical_axes(side, a1_angle_deg)  # type: ignore[arg-type]
        lat, ant, dist = hinge.signed_mm()
        point = proximal @ (lat * lateral + ant * anterior + dist * distal)
        return (float(point[0]), float(point[1]), float(point[2]))
    if hinge == "opening":
        axis = fragment_axis(paper.beta_L_deg, paper.beta_AP_deg)
        along = proximal[:, 2]
        tilt = axis - (axis @ along) * along
        size = float(np.linalg.norm(tilt))
        if size > 1e-9:
            opening = opening - radius_mm * tilt / size  # the convex side: away from the tilt
    return (float(opening[0]), float(opening[1]), float(opening[2]))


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
