"""Radiographs: upload (``POST``), describe (``GET``), the image for display, the landmarks
placed on a pair of them measured (``POST /v1/radiographs/measure``, nothing stored) or stored
as a landmark set a plan names (``POST /v1/radiographs/landmarks``, ``GET`` of it).

Who may: as for plans (docs/security.md). ``integration`` stores radiographs and reads those
of its owner's keys (another owner's is 404 to it); ``clinician`` reads every one. Measuring
landmarks is stateless, like the kinematics. Every upload and read is appended to the audit log
before it is answered (``radiograph.create`` with the stored file's SHA-256,
``radiograph.read``, ``radiograph.image``, ``radiograph_landmarks.create`` and
``radiograph_landmarks.read`` with the stored set's).
"""

from __future__ import annotations

from typing import Annotated, Final

from fastapi import APIRouter, Depends, Path, Query, Request, Response

from service.audit import service as audit
from service.auth.canonical import sha256_hex
from service.auth.dependencies import request_origin, require_roles
from service.auth.principal import Principal
from service.deps import RawBodyDep, SessionDep
from service.problems import problem_responses
from service.radiographs.images import display_png
from service.radiographs.schemas import (
    LandmarkSetOut,
    LandmarksIn,
    LandmarksOut,
    RadiographOut,
    ViewName,
)
from service.radiographs.service import (
    landmarks_measured,
    store_landmark_set,
    store_radiograph,
    stored_spacings,
    visible_landmark_set,
    visible_radiograph,
)
from service.roles import CREATE_PLANS, READ_PLANS, USE_KINEMATICS
from service.schemas.plan import PatientRef

__all__ = ["router"]

router = APIRouter(prefix="/v1/radiographs", tags=["radiographs"])

RadiographIdPath = Annotated[
    str, Path(max_length=64, pattern=r"^[!-~]+$", description="The radiograph's id (UUID4).")
]
Uploader = Annotated[Principal, Depends(require_roles(*CREATE_PLANS, action="radiograph.create"))]
Reader = Annotated[Principal, Depends(require_roles(*READ_PLANS, action="radiograph.read"))]
ImageReader = Annotated[Principal, Depends(require_roles(*READ_PLANS, action="radiograph.image"))]
SetCreator = Annotated[
    Principal, Depends(require_roles(*CREATE_PLANS, action="radiograph_landmarks.create"))
]
SetReader = Annotated[
    Principal, Depends(require_roles(*READ_PLANS, action="radiograph_landmarks.read"))
]
Measurer = Annotated[
    Principal, Depends(require_roles(*USE_KINEMATICS, action="radiograph.measure"))
]

_BINARY: Final = {"schema": {"type": "string", "format": "binary"}}
_UPLOAD_BODY: Final = {
    "required": True,
    "description": (
        "The image file itself as the body, any Content-Type (application/dicom, image/png, "
        "image/jpeg or application/octet-stream): a DICOM file, a PNG or a JPEG, told apart "
        "by its content."
    ),
    "content": {"application/octet-stream": _BINARY},
}


@router.post(
    "",
    operation_id="create_radiograph",
    status_code=201,
    summary="Store an AP or lateral radiograph (DICOM de-identified, PNG or JPEG)",
    response_model=RadiographOut,
    responses=problem_responses(401, 403, 413, 422, 500, 503),
    openapi_extra={"requestBody": _UPLOAD_BODY},
)
def create_radiograph(
    principal: Uploader,
    request: Request,
    raw_body: RawBodyDep,
    session: SessionDep,
    view: Annotated[ViewName, Query(description="Which view the image is: ap or lateral.")],
    patient_ref: Annotated[
        PatientRef,
        Query(
            description=(
                "The patient reference of the plan; a DICOM file's patient name and ID are "
                "replaced by it."
            )
        ),
    ],
) -> Response:
    """Read the image, remove a DICOM file's identifying elements, store it (insert-only,
    audited with its SHA-256) and answer its description; Location names it."""
    origin = request_origin(request, principal)
    text = store_radiograph(session, origin, view=view, patient_ref=patient_ref, upload=raw_body)
    described = RadiographOut.model_validate_json(text)
    return Response(
        text,
        status_code=201,
        media_type="application/json",
        headers={"Location": f"/v1/radiographs/{described.id}"},
    )


@router.post(
    "/measure",
    operation_id="measure_landmarks",
    summary="The deformity and frame offsets from landmarks on an AP and a lateral view",
    response_model=LandmarksOut,
    response_model_exclude_none=True,
    responses=problem_responses(400, 404, 413, 415, 422, 500),
)
def measure_landmarks(
    principal: Measurer, request: Request, body: LandmarksIn, session: SessionDep
) -> LandmarksOut:
    """Equations R-0 to R-7 of docs/radiographs.md; nothing is stored. A pixel-spacing
    calibration without its own spacing takes that of the radiograph it names."""
    origin = request_origin(request, principal)
    spacing_of = stored_spacings(principal, origin, session, body)
    return landmarks_measured(body, spacing_of)


@router.post(
    "/landmarks",
    operation_id="create_radiograph_landmarks",
    status_code=201,
    summary="Store the landmarks placed on a stored AP and lateral radiograph, measured",
    response_model=LandmarkSetOut,
    responses=problem_responses(400, 401, 403, 404, 413, 415, 422, 500, 503),
)
def create_radiograph_landmarks(
    principal: SetCreator, request: Request, body: LandmarksIn, session: SessionDep
) -> Response:
    """Measure the landmarks as ``POST /v1/radiographs/measure`` does and store them with
    what they gave (insert-only, audited); Location names the set, and its ``plan_request``
    holds the parts of a plan request they give, ``radiograph_landmarks_id`` included."""
    origin = request_origin(request, principal)
    text = store_landmark_set(principal, origin, session, body)
    set_id = LandmarkSetOut.model_validate_json(text).id
    return Response(
        text,
        status_code=201,
        media_type="application/json",
        headers={"Location": f"/v1/radiographs/landmarks/{set_id}"},
    )


@router.get(
    "/landmarks/{set_id}",
    operation_id="get_radiograph_landmarks",
    summary="A stored landmark set: its radiographs, calibrations, points and values",
    response_model=LandmarkSetOut,
    responses=problem_responses(401, 403, 404, 422, 500, 503),
)
def get_radiograph_landmarks(
    principal: SetReader,
    request: Request,
    set_id: Annotated[
        str,
        Path(max_length=64, pattern=r"^[!-~]+$", description="The landmark set's id (UUID4)."),
    ],
    session: SessionDep,
) -> Response:
    """The landmark set as stored (a plan's ``request.radiograph_landmarks_id`` names it)."""
    origin = request_origin(request, principal)
    text = visible_landmark_set(
        principal, origin, session, set_id, action="radiograph_landmarks.read"
    )
    audit.record(
        session, origin, action="radiograph_landmarks.read", document_sha256=sha256_hex(text)
    )
    return Response(text, media_type="application/json")


@router.get(
    "/{radiograph_id}",
    operation_id="get_radiograph",
    summary="A stored radiograph's description",
    response_model=RadiographOut,
    responses=problem_responses(401, 403, 404, 422, 500, 503),
)
def get_radiograph(
    principal: Reader, request: Request, radiograph_id: RadiographIdPath, session: SessionDep
) -> Response:
    """The description as stored (its id, view, size, pixel spacing, SHA-256)."""
    origin = request_origin(request, principal)
    stored = visible_radiograph(principal, origin, session, radiograph_id, action="radiograph.read")
    audit.record(
        session,
        origin,
        action="radiograph.read",
        document_sha256=sha256_hex(stored.radiograph_json),
    )
    return Response(stored.radiograph_json, media_type="application/json")


@router.get(
    "/{radiograph_id}/image.png",
    operation_id="get_radiograph_image",
    summary="A stored radiograph as PNG, for display",
    response_class=Response,
    responses={
        **problem_responses(401, 403, 404, 422, 500, 503),
        200: {
            "content": {"image/png": _BINARY, "application/octet-stream": _BINARY},
            "description": (
                "The image as PNG (sent as image/png; declared also as "
                "application/octet-stream so that generated clients return it as a file)."
            ),
        },
    },
)
def get_radiograph_image(
    principal: ImageReader,
    request: Request,
    radiograph_id: RadiographIdPath,
    session: SessionDep,
) -> Response:
    """The stored image (a DICOM file's first frame, windowed as the file says) as PNG."""
    origin = request_origin(request, principal)
    stored = visible_radiograph(
        principal, origin, session, radiograph_id, action="radiograph.image"
    )
    png = display_png(stored.data, stored.media_type)
    audit.record(session, origin, action="radiograph.image", document_sha256=sha256_hex(png))
    return Response(png, media_type="image/png", headers={"Cache-Control": "private, no-store"})
