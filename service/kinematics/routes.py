"""Stateless kinematics: nothing is stored (keys of role integration or clinician)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends

from service.auth.dependencies import require_roles
from service.auth.principal import Principal
from service.body_checks import ParsedBodyRoute
from service.kinematics.documents import forward_response, inverse_response
from service.problems import problem_responses
from service.roles import USE_KINEMATICS
from service.schemas import ForwardRequest, ForwardResponse, InverseRequestBody, InverseResponse

__all__ = ["router"]

# JSON bodies are validated as the body check parsed them (not parsed twice)
router = APIRouter(prefix="/v1/kinematics", tags=["kinematics"], route_class=ParsedBodyRoute)


@router.post(
    "/forward",
    operation_id="forward_kinematics",
    summary="Strut lengths -> pose of the distal ring (direct kinematics)",
    response_model=ForwardResponse,
    responses=problem_responses(400, 413, 422, 500),
)
def forward(
    _: Annotated[Principal, Depends(require_roles(*USE_KINEMATICS, action="kinematics.forward"))],
    body: ForwardRequest,
) -> ForwardResponse:
    """The pose reached from ``initial_guess`` and, on request, every real assembly mode."""
    return forward_response(body)


@router.post(
    "/inverse",
    operation_id="inverse_kinematics",
    summary="Measurements -> mounting and corrected poses and strut lengths (inverse kinematics)",
    response_model=InverseResponse,
    responses=problem_responses(400, 413, 422, 500),
)
def inverse(
    _: Annotated[Principal, Depends(require_roles(*USE_KINEMATICS, action="kinematics.inverse"))],
    body: InverseRequestBody,
) -> InverseResponse:
    """The configurations at mounting and after the correction (paper Section 2)."""
    return inverse_response(body)
