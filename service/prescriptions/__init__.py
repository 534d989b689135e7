"""A plan's prescription in one format, with its check-ups: the one way the API
(``/v1/plans/{id}/schedule``) and the clinician's pages (``/app/plans/{id}/prescription.*``)
read and render it, so both serve the same bytes."""

from service.prescriptions.documents import (
    CSV,
    FORMATS,
    HTML,
    JSON,
    PDF,
    Printing,
    plan_checkups,
    plan_printing,
    prescription_response,
    superseded_by,
)

__all__ = [
    "CSV",
    "FORMATS",
    "HTML",
    "JSON",
    "PDF",
    "Printing",
    "plan_checkups",
    "plan_printing",
    "prescription_response",
    "superseded_by",
]
