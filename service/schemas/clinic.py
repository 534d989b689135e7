"""Who to call: the clinic block printed on the patient's sheet."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, StringConstraints

from service.schemas.base import PRINTABLE_LINE_PATTERN, InputModel
from service.settings import Weekday

__all__ = ["Clinic"]

_Line = Annotated[
    str,
    StringConstraints(min_length=1, max_length=120, pattern=PRINTABLE_LINE_PATTERN),
]


class Clinic(InputModel):
    """The clinic that follows the patient, as the patient's sheet prints it."""

    name: _Line = Field(..., description="The clinic or ward, e.g. 'Limb Reconstruction Unit'.")
    phone: _Line = Field(..., description="The number the patient calls, as it is dialled.")
    surgeon: _Line | None = Field(None, description="The responsible surgeon.")
    weekdays: Annotated[list[Weekday], Field(min_length=1, max_length=7)] | None = Field(
        None,
        description=(
            "The weekdays the clinic sees patients (mon ... sun); check-ups, strut changes and "
            "the end-of-correction visit fall on them. Default the service's "
            "GSFIXATOR_CLINIC_WEEKDAYS (Monday to Friday)."
        ),
        examples=[["mon", "wed", "fri"]],
    )
    call_if: Annotated[list[_Line], Field(min_length=1, max_length=12)] | None = Field(
        None,
        description=(
            "The 'stop and call the clinic if ...' notes, one per line; when absent the sheet "
            "prints the service's default notes (pain or numbness that gets worse, a pin site "
            "that is red, hot or discharging, a strut that is loose, broken or will not turn, "
            "a reading that does not match the sheet)."
        ),
    )
