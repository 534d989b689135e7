"""Radiographs stored (insert-only, audited) and read back; landmarks measured.

An upload becomes a :class:`~service.radiographs.schemas.RadiographOut` and its stored file in
one write transaction with its ``radiograph.create`` audit entry, whose ``document_sha256`` is
the stored file's SHA-256. Who may read a radiograph follows the plans: an integration key
reads those of its owner's keys, a clinician every one; another's is a 404.

Landmarks are turned into the deformity by the core
(:func:`gsfixator_core.inputs.landmarks.landmark_deformity`); this module only translates.

A landmark set (the landmarks placed on a stored AP and lateral radiograph of one patient, and
what they gave) is stored insert-only with its ``radiograph_landmarks.create`` audit entry;
a plan request names it by ``radiograph_landmarks_id``, checked by
:func:`plan_landmarks_problem`: the set must exist, be the patient's, and be visible to the
caller by the plans' rule (an integration key sees its owner's).
"""

from __future__ import annotations

import uuid
from datetime import UTC, datetime

from pydantic import ValidationError
from sqlalchemy.orm import Session

from gsfixator_core.errors import InvalidInputError
from gsfixator_core.inputs.calibration import scale_from_known_length, scale_from_pixel_spacing
from gsfixator_core.inputs.landmarks import LandmarkDeformity, ViewLandmarks, landmark_deformity
from service.audit import service as audit
from service.auth.canonical import sha256_hex
from service.auth.principal import Principal
from service.db.engine import WRITE
from service.keys import service as keys
from service.problems import HTTPProblem
from service.radiographs.images import ImageRefused, StoredImage, stored_image
from service.radiographs.repository import (
    LandmarkSetRepository,
    RadiographRepository,
    StoredRadiograph,
)
from service.radiographs.schemas import (
    FrameOffsetsOut,
    LandmarkSetOut,
    LandmarksIn,
    LandmarksOut,
    RadiographOut,
    ViewLandmarksIn,
    ViewName,
)
from service.schemas.deformity import Deformity
from service.schemas.plan import PlanRequest

__all__ = [
    "check_plan_landmarks",
    "landmark_set_not_found",
    "landmarks_measured",
    "not_found",
    "plan_landmarks_problem",
    "plan_request_parts",
    "refused_image",
    "store_landmark_set",
    "store_radiograph",
    "stored_spacings",
    "visible_landmark_set",
    "visible_radiograph",
]

#: The paper's measurements of the mounting a landmark set gives a plan request, in the
#: request's ``measurements`` (rounded to 0.01 mm or deg: below any placing error).
_MOUNTING_MEASUREMENTS = ("b_mm", "q_x_mm", "q_y_mm", "c_L_mm", "r_x_mm", "r_y_mm", "delta_0_deg")


def not_found(radiograph_id: str) -> HTTPProblem:
    """The 404 problem of a radiograph that does not exist (or that the caller may not see)."""
    return HTTPProblem(
        404,
        "radiograph_not_found",
        f"There is no radiograph with id {radiograph_id!r}.",
        title="No such radiograph",
    )


def refused_image(exc: ImageRefused) -> HTTPProblem:
    """The problem of an upload that is not a usable radiograph (413 when too large)."""
    status = 413 if exc.code == "image_too_large" else 422
    titles = {
        "not_an_image": "Not a radiograph image",
        "dicom_without_pixels": "DICOM file without an image",
        "image_too_large": "Image too large",
    }
    return HTTPProblem(status, exc.code, exc.reason, title=titles.get(exc.code))


def store_radiograph(
    session: Session,
    origin: audit.Origin,
    *,
    view: ViewName,
    patient_ref: str,
    upload: bytes,
) -> str:
    """Read, check and de-identify ``upload``, then store it and its audit entry in one
    write transaction; the stored description's text.

    Raises
    ------
    HTTPProblem
        The upload is empty, not a DICOM, PNG or JPEG image, a DICOM file without pixel data,
        or too many pixels.
    """
    if not upload:
        raise HTTPProblem(
            422, "not_an_image", "The request body is empty: send the image file as the body."
        )
    try:
        image: StoredImage = stored_image(upload, patient_ref)
    except ImageRefused as exc:
        raise refused_image(exc) from exc
    radiograph_id = str(uuid.uuid4())
    radiograph = RadiographOut(
        id=radiograph_id,
        created_at=datetime.now(UTC),
        patient_ref=patient_ref,
        view=view,
        media_type=image.media_type,
        width_px=image.width_px,
        height_px=image.height_px,
        pixel_spacing_mm=None if image.pixel_spacing_mm is None else list(image.pixel_spacing_mm),
        removed_elements=list(image.removed_elements),
        sha256=sha256_hex(image.data),
        upload_sha256=sha256_hex(upload),
        image_url=f"/v1/radiographs/{radiograph_id}/image.png",
    )
    with session.begin():
        session.connection(execution_options=WRITE)
        text = RadiographRepository(session).insert(
            radiograph, data=image.data, created_by=origin.api_key_id
        )
        audit.append(
            session,
            origin,
            action="radiograph.create",
            status=201,
            document_sha256=radiograph.sha256,
        )
    return text


def visible_radiograph(
    principal: Principal, origin: audit.Origin, session: Session, radiograph_id: str, *, action: str
) -> StoredRadiograph:
    """The radiograph, if it exists and ``principal`` may read it; else 404 (the same 404
    either way; one hidden from an integration key is recorded in the audit log)."""
    stored = RadiographRepository(session).get(radiograph_id)
    if stored is None:
        raise not_found(radiograph_id)
    if not principal.may_read(stored.created_by, lambda key_id: keys.owner_of(session, key_id)):
        audit.record(session, origin, action=action, status=404)
        raise not_found(radiograph_id)
    return stored


def stored_spacings(
    principal: Principal, origin: audit.Origin, session: Session, landmarks: LandmarksIn
) -> dict[str, list[float] | None]:
    """The pixel spacing of each stored radiograph a ``pixel_spacing`` calibration without its
    own spacing names (404 for one the caller may not read)."""
    spacing_of: dict[str, list[float] | None] = {}
    for view in (landmarks.ap, landmarks.lateral):
        if view.calibration.method == "pixel_spacing" and view.radiograph_id is not None:
            stored = visible_radiograph(
                principal, origin, session, view.radiograph_id, action="radiograph.measure"
            )
            spacing_of[view.radiograph_id] = RadiographOut.model_validate_json(
                stored.radiograph_json
            ).pixel_spacing_mm
    return spacing_of


def _scale(
    view: ViewName,
    landmarks: ViewLandmarksIn,
    spacing_of: dict[str, list[float] | None],
) -> tuple[float, float]:
    calibration = landmarks.calibration
    field = f"{view}.calibration"
    if calibration.method in ("ring", "ball"):
        return scale_from_known_length(
            calibration.points_px,
            calibration.diameter_mm,
            field=field + ".points_px",
        )
    spacing = calibration.pixel_spacing_mm
    if spacing is None and landmarks.radiograph_id is not None:
        spacing = spacing_of.get(landmarks.radiograph_id)
    if spacing is None:
        raise InvalidInputError(
            "no pixel spacing: the radiograph is not a DICOM file with one; calibrate on the "
            "ring or a marker ball, or give pixel_spacing_mm",
            field=field + ".pixel_spacing_mm",
        )
    return scale_from_pixel_spacing(spacing, calibration.magnification, field=field)


def _core_view(
    view: ViewName, landmarks: ViewLandmarksIn, scale: tuple[float, float]
) -> ViewLandmarks:
    return ViewLandmarks(
        view=view,
        mm_per_px=scale,
        image_right=landmarks.image_right,
        proximal_axis_px=landmarks.proximal_axis_px,
        distal_axis_px=landmarks.distal_axis_px,
        proximal_end_px=landmarks.proximal_end_px,
        distal_end_px=landmarks.distal_end_px,
        ring_centre_px=landmarks.ring_centre_px,
        ring_plane_px=landmarks.ring_plane_px,
        a1_px=landmarks.a1_px,
        distal_ring_centre_px=landmarks.distal_ring_centre_px,
        b1_px=landmarks.b1_px,
    )


def _worded(value: float, positive: str, negative: str) -> dict[str, float | str]:
    return {"mm": abs(value), "type": positive if value >= 0 else negative}


def _deformity(measured: LandmarkDeformity, bone: str) -> Deformity:
    d = measured.deformity
    parts: dict[str, object] = {
        "side": d.side,
        "bone": bone,
        "a1_angle_deg": round(measured.a1_angle_deg, 6),
        "coronal_angulation": {
            "deg": abs(d.varus_deg),
            "type": "varus" if d.varus_deg >= 0 else "valgus",
        },
        "sagittal_angulation": {
            "deg": abs(d.procurvatum_deg),
            "type": "procurvatum" if d.procurvatum_deg >= 0 else "recurvatum",
        },
        "axial_rotation": {
            "deg": abs(d.internal_rotation_deg),
            "type": "internal" if d.internal_rotation_deg >= 0 else "external",
        },
        "coronal_translation": _worded(d.medial_translation_mm, "medial", "lateral"),
        "sagittal_translation": _worded(d.anterior_translation_mm, "anterior", "posterior"),
        "axial_translation": _worded(d.short_mm, "short", "long"),
    }
    try:
        return Deformity.model_validate(parts)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(part) for part in first["loc"])
        raise InvalidInputError(
            f"the landmarks give a deformity a plan does not accept ({where}: {first['msg']}); "
            "check that each point sits on its landmark",
            field="ap.distal_axis_px",
        ) from exc


def landmarks_measured(
    landmarks: LandmarksIn, spacing_of: dict[str, list[float] | None]
) -> LandmarksOut:
    """The deformity, frame offsets and paper measurements of a pair of views.

    ``spacing_of`` gives the pixel spacing of each stored radiograph the landmarks name (for
    a ``pixel_spacing`` calibration without its own). A core error names the landmark by its
    JSON pointer (``/ap/distal_axis_px``); a view's scale is named by its calibration."""
    scales = {
        "ap": _scale("ap", landmarks.ap, spacing_of),
        "lateral": _scale("lateral", landmarks.lateral, spacing_of),
    }
    rotation = landmarks.axial_rotation
    internal = 0.0
    if rotation is not None:
        internal = rotation.deg if rotation.type == "internal" else -rotation.deg
    try:
        measured = landmark_deformity(
            _core_view("ap", landmarks.ap, scales["ap"]),
            _core_view("lateral", landmarks.lateral, scales["lateral"]),
            landmarks.side,
            internal_rotation_deg=internal,
        )
    except InvalidInputError as exc:
        if exc.field is not None and exc.field.endswith(".mm_per_px"):
            exc.field = exc.field.removesuffix(".mm_per_px") + ".calibration"
        raise
    offsets = measured.offsets
    paper = measured.paper
    ring = measured.distal_ring
    distal_ring = (
        {}
        if ring is None
        else {
            "c_L_mm": ring.c_L_mm,
            "r_x_mm": ring.r_x_mm,
            "r_y_mm": ring.r_y_mm,
            "delta_0_deg": ring.delta_0_deg,
        }
    )
    rotary = offsets.external_rotary_deg
    return LandmarksOut(
        deformity=_deformity(measured, landmarks.bone),
        a1_direction=offsets.a1_direction,  # type: ignore[arg-type]
        # the ends as drawn: a shortening seen on the films is the ends overlapping by it
        bone_end_gap_mm=-measured.deformity.short_mm,
        frame_offsets=FrameOffsetsOut.model_validate(
            {
                "ap": _worded(offsets.lateral_mm, "lateral", "medial"),
                "lateral": _worded(offsets.anterior_mm, "anterior", "posterior"),
                "axial": _worded(offsets.proximal_mm, "proximal", "distal"),
                "rotary": {"deg": abs(rotary), "type": "external" if rotary >= 0 else "internal"},
            }
        ),
        paper_measurements={
            "beta_AP_deg": paper.beta_AP_deg,
            "beta_L_deg": paper.beta_L_deg,
            "delta_Ax_deg": paper.delta_Ax_deg,
            "e_x_mm": paper.e_x_mm,
            "e_y_mm": paper.e_y_mm,
            "e_z_mm": paper.e_z_mm,
            "beta_AP_prox_deg": measured.beta_AP_prox_deg,
            "beta_L_prox_deg": measured.beta_L_prox_deg,
            "q_x_mm": measured.q_x_mm,
            "q_y_mm": measured.q_y_mm,
            "b_mm": measured.b_mm,
            **distal_ring,
        },
        mm_per_px={view: list(scale) for view, scale in scales.items()},  # type: ignore[misc]
        view_disagreement_mm=measured.view_disagreement_mm,
    )


def landmark_set_not_found(set_id: str) -> HTTPProblem:
    """The 404 problem of a landmark set that does not exist (or that the caller may not see)."""
    return HTTPProblem(
        404,
        "radiograph_landmarks_not_found",
        f"There is no radiograph landmark set with id {set_id!r}.",
        title="No such landmark set",
    )


def plan_request_parts(measured: LandmarksOut, patient_ref: str, set_id: str) -> dict[str, object]:
    """The parts of a plan request a landmark set gives: the patient, mounting case 1, the
    deformity in clinical terms, the mounting's measurements and the set's id."""
    paper = measured.paper_measurements
    measurements: dict[str, float] = {
        name: round(paper[name], 2) for name in _MOUNTING_MEASUREMENTS if name in paper
    }
    # unrounded: with the axial translation as measured the bone ends meet exactly at the end
    measurements["bone_end_gap_mm"] = measured.bone_end_gap_mm
    return {
        "patient_ref": patient_ref,
        "mounting_case": 1,
        "deformity": measured.deformity.model_dump(mode="json", exclude_none=True),
        "measurements": measurements,
        "radiograph_landmarks_id": set_id,
    }


def _refused_set(pointer: str, code: str, detail: str) -> HTTPProblem:
    return HTTPProblem(
        422,
        code,
        detail,
        title="Landmarks not stored",
        errors=[{"pointer": pointer, "detail": detail, "code": code}],
    )


def store_landmark_set(
    principal: Principal, origin: audit.Origin, session: Session, landmarks: LandmarksIn
) -> str:
    """Measure ``landmarks`` and store them with what they gave, in one write transaction with
    the ``radiograph_landmarks.create`` audit entry; the stored set's text.

    Each view must name its stored radiograph (one the caller may read, of that view), both
    of one patient: the set is that patient's.

    Raises
    ------
    HTTPProblem
        422 for a view without its radiograph, a radiograph of the other view or of another
        patient, or landmarks the measurement refuses; 404 for a radiograph the caller may not
        read.
    """
    described: dict[ViewName, RadiographOut] = {}
    for view in ("ap", "lateral"):
        placed: ViewLandmarksIn = getattr(landmarks, view)
        if placed.radiograph_id is None:
            raise _refused_set(
                f"/{view}/radiograph_id",
                "radiograph_needed",
                "a stored landmark set names the radiograph each view was placed on",
            )
        stored = visible_radiograph(
            principal, origin, session, placed.radiograph_id, action="radiograph_landmarks.create"
        )
        described[view] = RadiographOut.model_validate_json(stored.radiograph_json)
        if described[view].view != view:
            raise _refused_set(
                f"/{view}/radiograph_id",
                "wrong_view",
                f"the radiograph {placed.radiograph_id!r} is a {described[view].view} view",
            )
    patient_ref = described["ap"].patient_ref
    if described["lateral"].patient_ref != patient_ref:
        raise _refused_set(
            "/lateral/radiograph_id",
            "patient_mismatch",
            "the AP and the lateral radiograph were stored for different patients",
        )
    spacing_of = {r.id: r.pixel_spacing_mm for r in described.values()}
    measured = landmarks_measured(landmarks, spacing_of)
    set_id = str(uuid.uuid4())
    landmark_set = LandmarkSetOut(
        id=set_id,
        created_at=datetime.now(UTC),
        patient_ref=patient_ref,
        landmarks=landmarks,
        measured=measured,
        plan_request=plan_request_parts(measured, patient_ref, set_id),
    )
    with session.begin():
        session.connection(execution_options=WRITE)
        text = LandmarkSetRepository(session).insert(landmark_set, created_by=origin.api_key_id)
        audit.append(
            session,
            origin,
            action="radiograph_landmarks.create",
            status=201,
            document_sha256=sha256_hex(text),
        )
    return text


def _visible_set_text(principal: Principal, session: Session, set_id: str) -> str | None:
    """The set's text if it exists and ``principal`` may see it (the plans' rule:
    :meth:`~service.auth.principal.Principal.may_read` by the key's owner), else ``None``."""
    found = LandmarkSetRepository(session).get(set_id)
    if found is None:
        return None
    text, created_by = found
    if not principal.may_read(created_by, lambda key_id: keys.owner_of(session, key_id)):
        return None
    return text


def visible_landmark_set(
    principal: Principal, origin: audit.Origin, session: Session, set_id: str, *, action: str
) -> str:
    """The stored text of the landmark set, if it exists and ``principal`` may read it; else
    404 (the same 404 either way; a hidden one is recorded in the audit log)."""
    text = _visible_set_text(principal, session, set_id)
    if text is None:
        if LandmarkSetRepository(session).get(set_id) is not None:
            audit.record(session, origin, action=action, status=404)
        raise landmark_set_not_found(set_id)
    return text


def plan_landmarks_problem(
    principal: Principal,
    origin: audit.Origin,
    session: Session,
    request: PlanRequest,
    *,
    action: str,
) -> HTTPProblem | None:
    """Why a plan request's ``radiograph_landmarks_id`` is refused, or ``None``: a set that
    does not exist or that the caller may not see (the same answer; a hidden one is recorded
    under ``action``), or one of another patient."""
    set_id = request.radiograph_landmarks_id
    if set_id is None:
        return None
    text = _visible_set_text(principal, session, set_id)
    if text is None:
        if LandmarkSetRepository(session).get(set_id) is not None:
            audit.record(session, origin, action=action, status=422)
        return _refused_set(
            "/radiograph_landmarks_id",
            "radiograph_landmarks_not_found",
            f"there is no radiograph landmark set with id {set_id!r}",
        )
    if LandmarkSetOut.model_validate_json(text).patient_ref != request.patient_ref:
        return _refused_set(
            "/radiograph_landmarks_id",
            "patient_mismatch",
            "the landmark set is of another patient's radiographs",
        )
    return None


def check_plan_landmarks(
    principal: Principal,
    origin: audit.Origin,
    session: Session,
    request: PlanRequest,
    *,
    action: str,
) -> None:
    """Raise :func:`plan_landmarks_problem`'s problem, if any (the API's plan routes)."""
    problem = plan_landmarks_problem(principal, origin, session, request, action=action)
    if problem is not None:
        raise problem
