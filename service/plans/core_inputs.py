"""A plan request in the core's terms: the strut and ring catalogues, the frame's readings
and deformity as the core's measurements, the options of the correction, and the readings of a
plan (a bone-end gap, a hinge) that a check-up or a revision starts from.

These translate and compute nothing clinical themselves; :mod:`service.plans.service` runs
the core with them and builds the plan's content.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import json
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from gsfixator_core import Measurements
from gsfixator_core.errors import FixatorError, InvalidInputError
from gsfixator_core.geometry.rotation import FloatArray
from gsfixator_core.inputs.anatomy import (
    ClinicalDeformity,
    PaperDeformity,
    anatomical_axes,
    anatomical_position_mm,
    cortex_direction,
    paper_deformity,
    proximal_bone_rotation,
)
from gsfixator_core.inputs.frame_offsets import FrameOffsets, PaperMounting, paper_mounting
from gsfixator_core.inputs.frame_offsets import ring_a1_angle_deg as ring_a1_angle
from gsfixator_core.inputs.radiographs import fragment_axis
from gsfixator_core.inputs.rings import RingCatalogue
from gsfixator_core.kinematics.mounting import ASSUMED_BONE_DIAMETER_MM
from gsfixator_core.planning.options import (
    CorrectionOptions,
    FrameState,
    PaceRule,
    PointOfInterest,
    RevisionStart,
)
from gsfixator_core.planning.struts import StrutCatalogue
from service.kinematics.inputs import core_measurements
from service.schemas import Plan, PlanRequest
from service.schemas.deformity import HingePoint
from service.schemas.plan import StructureAtRisk
from service.settings import WEEKDAYS, Settings, Weekday

__all__ = [
    "bone_end_gap_mm",
    "clinic_weekdays",
    "core_options",
    "cortex_names",
    "hinge_mm",
    "plan_measurements",
    "plan_mounting",
    "revision_start",
    "ring_a1_angle_deg",
    "ring_catalogue",
    "shortening_left_mm",
    "structure_position_mm",
    "strut_catalogue",
]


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


def plan_mounting(request: PlanRequest) -> PaperMounting | None:
    """The paper's ``b``, ``q_x``, ``q_y`` and A1's angle that the request's ``frame_offsets`` give
    (:func:`gsfixator_core.inputs.frame_offsets.paper_mounting`, along the proximal bone frame in
    mounting case 3), or ``None`` when the request gives the paper's measurements."""
    offsets, d = request.frame_offsets, request.deformity
    if offsets is None or d is None:
        return None
    return paper_mounting(
        FrameOffsets(**offsets.signed()), d.side, d.a1_angle, proximal_rotation(request)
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


def proximal_rotation(request: PlanRequest) -> FloatArray | None:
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
    proximal = proximal_rotation(request)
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
