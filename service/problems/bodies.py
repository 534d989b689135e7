"""The problem bodies of each kind of refusal: invalid input (with its JSON Pointers into the
request), the core's refusals, too many steps, internal and storage errors, a body too large.
Plain functions, so that the command line prints the very bodies the API sends."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, Final

from gsfixator_core import Measurements
from gsfixator_core.errors import FixatorError, InvalidInputError, PlanRefusedError
from service.problems.document import finite_values, problem


def json_pointer(path: Iterable[str | int]) -> str:
    """RFC 6901 JSON Pointer of a path (``("measurements", "b_mm")`` -> ``/measurements/b_mm``)."""
    return "".join("/" + str(part).replace("~", "~0").replace("/", "~1") for part in path)


def field_pointer(field: str) -> str:
    """JSON Pointer of a core error's dotted field (``"frame.distal_ring_sides_mm"``)."""
    return json_pointer(field.split("."))


#: Where the request carries each quantity a core error names (``FixatorError.field``, whose
#: first dotted part is looked up here; the rest follows, e.g. ``structures_at_risk.0...``).
#: A name not listed is a path into the request already (the service's own errors).
_REQUEST_PATHS: Final[dict[str, tuple[str, ...]]] = {
    **{
        name: ("measurements", name)
        for name in (f.name for f in dataclasses.fields(Measurements))
        if name != "mounting_case"
    },
    **{
        name: ("frame", name)
        for name in (
            "proximal_ring_sides_mm",
            "distal_ring_sides_mm",
            "proximal_joints_mm",
            "distal_joints_mm",
        )
    },
    **{
        name: ("correction", name)
        for name in (
            "steps",
            "days",
            "start_date",
            "adjustments_per_day",
            "max_rate_mm_per_day",
            "trajectory",
            "structures_at_risk",
            "overrides",
            "uncertainty_trials",
        )
    },
    "uncertainty_sd": ("uncertainty", "sd"),
    "revision_start": ("parent_id",),
}


def core_pointer(field: str) -> str:
    """JSON Pointer into the request of the quantity a core error names.

    ``"beta_L_prox_deg"`` -> ``/measurements/beta_L_prox_deg``, ``"steps"`` ->
    ``/correction/steps``, ``"revision_start"`` -> ``/parent_id`` (the plan whose settings the
    revision starts from); a field that is a request path already keeps it
    (``"correction.start_date"`` -> ``/correction/start_date``).
    """
    first, *rest = field.split(".")
    return json_pointer((*_REQUEST_PATHS.get(first, (first,)), *rest))


def validation_problem(
    errors: Sequence[Mapping[str, Any]], *, max_steps: int | None = None
) -> dict[str, Any]:
    """The problem of a failed request validation: 400 for unparsable JSON, else 422.

    ``errors`` are pydantic/FastAPI error dicts whose ``loc`` starts with where the input came
    from (``"body"``, ``"query"``, ``"path"``, ``"header"``); the CLI passes ``("body", ...)``.
    ``correction.steps`` over the schema's ceiling is told as the service's own limit
    (``max_steps``, ``GSFIXATOR_MAX_STEPS``): one limit, one code, ``too_many_steps``.
    """
    over = [error for error in errors if _steps_over_limit(error)]
    if over:
        limit = max_steps if max_steps is not None else _steps_ceiling()
        if len(errors) == 1:
            return _too_many_steps(over[0].get("input"), limit)
        errors = [
            _steps_entry(error, limit) if _steps_over_limit(error) else error for error in errors
        ]
    for error in errors:
        if error.get("type") == "json_invalid":
            loc = tuple(error.get("loc", ()))
            position = loc[1] if len(loc) > 1 else None
            reason = (error.get("ctx") or {}).get("error", error.get("msg", "JSON decode error"))
            where = f" at character {position}" if isinstance(position, int) else ""
            return problem(
                400,
                code="invalid_json",
                title="The request body is not valid JSON",
                detail=f"The request body is not valid JSON: {reason}{where}.",
            )
    entries = [_field_problem(error) for error in errors]
    if len(entries) == 1:
        only = entries[0]
        where = only.get("pointer") or only.get("parameter") or "the body"
        detail = f"{where}: {only['detail']}"
    else:
        detail = f"{len(entries)} inputs are invalid; see errors."
    return problem(
        422, code="validation", title="The request is invalid", detail=detail, errors=entries
    )


_STEPS_LOC: Final = ("body", "correction", "steps")


def _steps_over_limit(error: Mapping[str, Any]) -> bool:
    return error.get("type") == "less_than_equal" and tuple(error.get("loc", ())) == _STEPS_LOC


def _steps_ceiling() -> int:
    from service.settings import STEPS_HARD_LIMIT

    return STEPS_HARD_LIMIT


class StepLimitError(InvalidInputError):
    """More correction steps than this service allows (``GSFIXATOR_MAX_STEPS``)."""

    code = "too_many_steps"


def _too_many_steps(steps: Any, limit: int) -> dict[str, Any]:
    # The very problem the planning's limits raise for steps over GSFIXATOR_MAX_STEPS.
    return fixator_problem(
        StepLimitError(
            f"{steps} steps asked, this service gives at most {limit}",
            field="correction.steps",
            values={"steps": steps, "max_steps": limit},
        )
    )


def _steps_entry(error: Mapping[str, Any], limit: int) -> dict[str, Any]:
    message = f"{error.get('input')} steps asked, this service gives at most {limit}"
    return {**error, "msg": message, "type": "too_many_steps"}


def fixator_problem(exc: FixatorError) -> dict[str, Any]:
    """The problem of a domain error of the core: 422, typed by the error's code."""
    refused = isinstance(exc, PlanRefusedError)
    kind = exc.code.replace("_", " ")
    if refused:
        title = "Plan refused" if exc.code == PlanRefusedError.code else f"Plan refused: {kind}"
    else:
        title = kind[:1].upper() + kind[1:]
    errors = None
    if exc.field:
        errors = [{"pointer": core_pointer(exc.field), "detail": exc.reason, "code": exc.code}]
    body = problem(422, code=exc.code, title=title, detail=exc.reason, errors=errors)
    body["values"] = finite_values(exc.values)
    return body


def internal_problem() -> dict[str, Any]:
    """The problem of an unexpected failure: nothing of the internals is told."""
    return problem(
        500,
        code="internal_error",
        title="Internal server error",
        detail="The service failed unexpectedly; the failure is logged with the request id.",
    )


def storage_unavailable_problem() -> dict[str, Any]:
    """The problem of a database that cannot be reached or is overloaded (503): nothing was
    stored, the client may retry."""
    return problem(
        503,
        code="storage_unavailable",
        title="Storage unavailable",
        detail=(
            "The plan database could not be reached or did not answer in time; nothing was "
            "stored. Retry after the Retry-After delay."
        ),
    )


def body_too_large_problem(limit_bytes: int) -> dict[str, Any]:
    """The problem of a request body over the size limit (413)."""
    return problem(
        413,
        code="body_too_large",
        title="Request body too large",
        detail=f"The request body exceeds the limit of {limit_bytes} bytes.",
        values={"max_body_bytes": limit_bytes},
    )


def _field_problem(error: Mapping[str, Any]) -> dict[str, Any]:
    loc = tuple(error.get("loc", ()))
    entry: dict[str, Any]
    if loc and loc[0] in ("query", "path", "header", "cookie"):
        entry = {"parameter": ".".join(str(part) for part in loc[1:])}
    else:
        entry = {"pointer": json_pointer(loc[1:] if loc[:1] == ("body",) else loc)}
    entry["detail"] = str(error.get("msg", "invalid"))
    entry["code"] = str(error.get("type", "invalid"))
    return entry


"""Told ``(request, status)`` of every 4xx problem a route (or its dependencies) answers."""
