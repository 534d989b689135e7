"""Planning on the radiographs in the clinician's pages (``/app/radiographs/``).

``/app/radiographs/new`` shows the AP and the lateral image side by side; the surgeon drags the
landmarks (mouse, touch, or the arrow keys on the focused point) and the values computed from
them update as they move. The page's script (``static/radiographs.js``) calls this module's
small endpoints, which run the API's own code, so each formula stays written once:

- ``POST /app/radiographs/upload`` stores an image as ``POST /v1/radiographs`` does
  (:func:`service.radiographs.service.store_radiograph`, audited ``radiograph.create``); the
  form carries the file as base64 (``image_base64``) with the page's CSRF token;
- ``GET /app/radiographs/{id}/image.png`` serves it for display (``radiograph.image``);
- ``POST /app/radiographs/measure`` measures the landmarks (field ``landmarks``, the JSON body
  of ``POST /v1/radiographs/measure``) and answers that route's JSON, or its problem;
- ``POST /app/radiographs/plan`` ("Plan from these") stores the landmarks as a landmark set
  (:func:`service.radiographs.service.store_landmark_set`, as ``POST
  /v1/radiographs/landmarks``; field ``landmarks``) and opens the planning form filled with
  what they gave, the set's id in a hidden field; with ``revise`` (a plan's id) the form of a
  revision of that plan.

``/app/radiographs/new?landmarks={id}`` reopens a stored set: its two images with every point
where it was placed (the planning form of a plan that names a set links to it, with
``revise`` when the form is a revision's).

The roles are those of planning in the pages (``PLAN_IN_PAGES``); a radiograph hidden from an
integration key is a 404 as in the API.
"""

from __future__ import annotations

import base64
import binascii
import json
from typing import Annotated, Any, Final

from fastapi import APIRouter, Depends, Request, Response
from fastapi.responses import JSONResponse
from pydantic import ValidationError

from service.audit import service as audit
from service.auth.canonical import sha256_hex
from service.auth.dependencies import request_origin
from service.deps import SessionDep
from service.problems import HTTPProblem, validation_problem
from service.radiographs.images import display_png
from service.radiographs.schemas import LandmarkSetOut, LandmarksIn, RadiographOut
from service.radiographs.service import (
    landmarks_measured,
    store_landmark_set,
    store_radiograph,
    stored_spacings,
    visible_landmark_set,
    visible_radiograph,
)
from service.web import forms, frame_forms
from service.web.access import Caller, FormDep, page
from service.web.pages import PREFIX, render
from service.web.plan_form import prefilled_plan_form
from service.web.plan_reads import visible_plan
from service.web.roles import PLAN_IN_PAGES

__all__ = ["UPLOAD_PATH", "router"]

router = APIRouter(prefix=PREFIX, include_in_schema=False)

#: The upload's path (its body limit is the radiographs', not the forms').
UPLOAD_PATH: Final = f"{PREFIX}/radiographs/upload"

Viewer = Annotated[Caller, Depends(page(*PLAN_IN_PAGES, action="web.radiographs"))]
Uploader = Annotated[Caller, Depends(page(*PLAN_IN_PAGES, action="radiograph.create"))]
ImageReader = Annotated[Caller, Depends(page(*PLAN_IN_PAGES, action="radiograph.image"))]
Measurer = Annotated[Caller, Depends(page(*PLAN_IN_PAGES, action="radiograph.measure"))]
Planner = Annotated[Caller, Depends(page(*PLAN_IN_PAGES, action="web.plan_form"))]

#: What a revision's form does not keep of its parent's request when the landmarks fill it:
#: the deformity and the mounting in either form, and what only the parent's course had.
_REPLACED: Final = ("deformity", "frame_offsets", "frame_state", "radiograph_landmarks_id")
_REPLACED_MEASUREMENTS: Final = (
    "beta_AP_deg",
    "beta_L_deg",
    "delta_Ax_deg",
    "e_x_mm",
    "e_y_mm",
    "e_z_mm",
)


def _page_radiograph(described: RadiographOut) -> dict[str, Any]:
    """A radiograph's description as the page's script takes it (its image from the pages)."""
    body = described.model_dump(mode="json")
    body["image_url"] = f"{PREFIX}/radiographs/{described.id}/image.png"
    return body


@router.get("/radiographs/new", name="web_radiographs")
def radiographs_page(
    request: Request,
    caller: Viewer,
    session: SessionDep,
    landmarks: str | None = None,
    revise: str | None = None,
) -> Response:
    """Both views side by side, their landmarks and the values computed from them; with
    ``landmarks``, a stored set reopened (its images, every point where it was placed); with
    ``revise``, "Plan from these" opens the form of a revision of that plan."""
    reopened: dict[str, Any] | None = None
    if landmarks is not None:
        origin = request_origin(request, caller.principal)
        text = visible_landmark_set(
            caller.principal, origin, session, landmarks, action="radiograph_landmarks.read"
        )
        audit.record(
            session, origin, action="radiograph_landmarks.read", document_sha256=sha256_hex(text)
        )
        stored_set = LandmarkSetOut.model_validate_json(text)
        radiographs = {}
        for view in ("ap", "lateral"):
            radiograph_id = getattr(stored_set.landmarks, view).radiograph_id or ""
            stored = visible_radiograph(
                caller.principal, origin, session, radiograph_id, action="radiograph.read"
            )
            radiographs[view] = _page_radiograph(
                RadiographOut.model_validate_json(stored.radiograph_json)
            )
        reopened = {
            "id": stored_set.id,
            "patient_ref": stored_set.patient_ref,
            "landmarks": stored_set.landmarks.model_dump(mode="json", exclude_none=True),
            "radiographs": radiographs,
        }
    if revise is not None:
        visible_plan(request, caller, session, revise, action="plan.read")
    context = {"reopened": reopened, "revise": revise}
    return render(request, "radiographs.html.j2", caller, context)


def _json_field(form: dict[str, str] | Any, name: str) -> Any:
    try:
        return json.loads(form.get(name, ""))
    except ValueError as exc:
        raise HTTPProblem(
            400, "invalid_json", f"The field {name} is not JSON: {exc}.", title="Invalid JSON"
        ) from exc


def _refused(exc: ValidationError) -> Response:
    """The API's validation problem of landmarks the request's schema refuses."""
    errors = [{**e, "loc": ("body", *e["loc"])} for e in exc.errors()]
    body = validation_problem(errors)
    return JSONResponse(body, status_code=body["status"], media_type="application/problem+json")


@router.post(UPLOAD_PATH.removeprefix(PREFIX), name="web_radiograph_upload")
def upload(request: Request, caller: Uploader, form: FormDep, session: SessionDep) -> Response:
    """Store an image as ``POST /v1/radiographs`` does; its description as JSON."""
    view = form.get("view", "")
    if view not in ("ap", "lateral"):
        raise HTTPProblem(422, "validation", "view must be ap or lateral.", title="Invalid view")
    patient_ref = form.get("patient_ref", "").strip()
    if not patient_ref or len(patient_ref) > 128:
        raise HTTPProblem(
            422,
            "validation",
            "Give the patient reference (1 to 128 characters) before adding an image.",
            title="Patient reference needed",
        )
    try:
        data = base64.b64decode(form.get("image_base64", ""), validate=True)
    except (binascii.Error, ValueError) as exc:
        raise HTTPProblem(
            422, "not_an_image", "The image did not arrive as base64.", title="Not an image"
        ) from exc
    origin = request_origin(request, caller.principal)
    text = store_radiograph(
        session,
        origin,
        view=view,  # type: ignore[arg-type]
        patient_ref=patient_ref,
        upload=data,
    )
    return JSONResponse(_page_radiograph(RadiographOut.model_validate_json(text)), status_code=201)


@router.get("/radiographs/{radiograph_id}/image.png", name="web_radiograph_image")
def image(
    request: Request, caller: ImageReader, radiograph_id: str, session: SessionDep
) -> Response:
    """The stored image as PNG (as ``GET /v1/radiographs/{id}/image.png``)."""
    origin = request_origin(request, caller.principal)
    stored = visible_radiograph(
        caller.principal, origin, session, radiograph_id, action="radiograph.image"
    )
    png = display_png(stored.data, stored.media_type)
    audit.record(session, origin, action="radiograph.image", document_sha256=sha256_hex(png))
    return Response(png, media_type="image/png", headers={"Cache-Control": "private, no-store"})


@router.post("/radiographs/measure", name="web_radiographs_measure")
def measure(request: Request, caller: Measurer, form: FormDep, session: SessionDep) -> Response:
    """The values of ``POST /v1/radiographs/measure`` for the landmarks posted."""
    try:
        landmarks = LandmarksIn.model_validate(_json_field(form, "landmarks"))
    except ValidationError as exc:
        return _refused(exc)
    origin = request_origin(request, caller.principal)
    spacing_of = stored_spacings(caller.principal, origin, session, landmarks)
    measured = landmarks_measured(landmarks, spacing_of)
    return JSONResponse(measured.model_dump(mode="json", exclude_none=True))


@router.post("/radiographs/plan", name="web_radiographs_plan")
def plan_from_these(
    request: Request, caller: Planner, form: FormDep, session: SessionDep
) -> Response:
    """Store the landmarks (field ``landmarks``) as a landmark set and open the planning form
    filled with what they gave and the set's id (the surgeon checks it, adds the frame, and
    previews or creates the plan); with ``revise``, the form of a revision of that plan, its
    other parts as the plan had them."""
    try:
        landmarks = LandmarksIn.model_validate(_json_field(form, "landmarks"))
    except ValidationError as exc:
        return _refused(exc)
    origin = request_origin(request, caller.principal)
    stored_set = LandmarkSetOut.model_validate_json(
        store_landmark_set(caller.principal, origin, session, landmarks)
    )
    filled: dict[str, Any] = dict(stored_set.plan_request)
    revise = form.get("revise", "").strip()
    if not revise:
        return prefilled_plan_form(request, caller, forms.form_values(filled))
    parent, _ = visible_plan(request, caller, session, revise, action="plan.read")
    kept = parent.request.model_dump(mode="json", exclude_unset=True)
    kept.get("correction", {}).pop("start_date", None)
    for name in _REPLACED:
        kept.pop(name, None)
    measurements = {
        name: value
        for name, value in kept.get("measurements", {}).items()
        if name not in _REPLACED_MEASUREMENTS
    }
    measurements.update(filled.pop("measurements"))
    values = frame_forms.form_values({**kept, **filled, "measurements": measurements})
    return prefilled_plan_form(request, caller, values, parent=parent)
