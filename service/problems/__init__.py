"""RFC 9457 problem details: the ONLY place where HTTP errors are shaped.

Every error the service answers is ``application/problem+json``::

    {"type": "https://gsfixator.example/problems/validation", "title": "...", "status": 422,
     "detail": "...", "instance": "/v1/plans", "request_id": "...",
     "errors": [{"pointer": "/measurements/b_mm", "detail": "...", "code": "..."}]}

``errors[].pointer`` is an RFC 6901 JSON Pointer into the request body; an error in a query
or path parameter names it in ``errors[].parameter`` instead. The body builders
(:func:`validation_problem`, :func:`fixator_problem`, ...) are plain functions so the command
line prints the very bodies the API sends."""

from service.problems.bodies import (
    StepLimitError,
    body_too_large_problem,
    core_pointer,
    field_pointer,
    fixator_problem,
    internal_problem,
    json_pointer,
    storage_unavailable_problem,
    validation_problem,
)
from service.problems.document import (
    PROBLEM_BASE,
    PROBLEM_JSON,
    REQUEST_ID_HEADER,
    FieldProblem,
    HTTPProblem,
    Problem,
    ProblemResponse,
    problem,
)
from service.problems.handlers import (
    ProblemObserver,
    allowed_methods,
    flat_routes,
    install,
    problem_response,
    route_path,
    send_problem,
)
from service.problems.openapi import (
    document_media_type_problems,
    document_problem_media_type,
    document_security_problems,
    document_steps_limit,
    problem_responses,
)

__all__ = [
    "FieldProblem",
    "HTTPProblem",
    "PROBLEM_BASE",
    "PROBLEM_JSON",
    "Problem",
    "ProblemObserver",
    "ProblemResponse",
    "REQUEST_ID_HEADER",
    "StepLimitError",
    "allowed_methods",
    "body_too_large_problem",
    "core_pointer",
    "document_media_type_problems",
    "document_problem_media_type",
    "document_security_problems",
    "document_steps_limit",
    "field_pointer",
    "fixator_problem",
    "flat_routes",
    "install",
    "internal_problem",
    "json_pointer",
    "problem",
    "problem_response",
    "problem_responses",
    "route_path",
    "send_problem",
    "storage_unavailable_problem",
    "validation_problem",
]
