"""Model bases and field types shared by the request and response models.

Units are in every field name (``_mm``, ``_deg``). Inputs are strict (no strings for numbers, no
booleans for integers), refuse unknown fields, and refuse NaN and infinity; outputs refuse NaN
and infinity too, so a response can never carry one (pydantic would write it as ``null``).
"""

from __future__ import annotations

import re
import types
import typing
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Annotated, Any, Final, TypeVar, Union

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    create_model,
)
from pydantic_core import InitErrorDetails, PydanticCustomError

__all__ = [
    "MAX_LENGTH_MM",
    "Coordinate",
    "FieldError",
    "FiniteFloat",
    "InputModel",
    "InputVec3",
    "OutputModel",
    "PositiveLength",
    "SixLengths",
    "SixPositiveLengths",
    "TiltAngle",
    "TurnAngle",
    "Vec3",
    "narrowed_model",
    "raise_field_errors",
    "tagged_union",
]

#: Largest length or coordinate the service accepts, mm (a long bone is about 500 mm).
MAX_LENGTH_MM = 1000.0


def integral_as_int(value: object) -> object:
    """An integral number written as a float (``2.0``) as the int it is, anything else as it
    is: JSON Schema counts ``2.0`` an integer, so the service, whose models are strict, reads it
    as one too; ``2.5`` and ``true`` are still refused."""
    if type(value) is float and value.is_integer():
        return int(value)
    return value


def integral_literal(value: object) -> object:
    """:func:`integral_as_int` for a field of a few integers (``Literal[1, 2, 3]``), which
    pydantic compares by equality and so would take ``true`` for 1: refused, as the schema
    (an ``enum`` of numbers) refuses it."""
    if type(value) is bool:
        raise PydanticCustomError("int_type", "Input should be a valid integer, not true or false")
    return integral_as_int(value)


#: An integer as the schema reads one: ``2`` or ``2.0``, never ``2.5`` or ``true``. Bounds of an
#: optional one go before the validator, ``Annotated[int, Field(ge=1),
#: BeforeValidator(integral_as_int)] | None``, or the schema would lose them.
Integer = Annotated[int, BeforeValidator(integral_as_int)]

#: A hospital's patient reference: printable, no control character (C0 or C1), no blank at
#: either end. The C1 controls are written out because ``\s`` differs between Python (where it
#: holds U+0085) and the JSON schema's ECMA-262 regular expressions (where it does not).
PATIENT_REF_PATTERN: Final = (
    r"^[^\s\x00-\x1f\x7f-\x9f](?:[^\x00-\x1f\x7f-\x9f]*[^\s\x00-\x1f\x7f-\x9f])?$"
)
#: The longest patient reference, characters.
MAX_PATIENT_REF_LENGTH: Final = 128
#: An id in a path or a query (a plan's, a check-up's, a key's): visible ASCII, no blank.
ID_PATTERN: Final = r"^[!-~]+$"
#: The longest plan or check-up id a route takes (a UUID4 has 36 characters).
MAX_ID_LENGTH: Final = 64
#: A line of text a person reads (a key's name, a clinic's address): no control character.
PRINTABLE_LINE_PATTERN: Final = r"^[^\x00-\x1f\x7f]+$"


def is_id(text: str) -> bool:
    """Whether ``text`` can be an id at all (:data:`ID_PATTERN`, at most :data:`MAX_ID_LENGTH`
    characters): anything else names nothing, so it is not looked up."""
    return len(text) <= MAX_ID_LENGTH and re.fullmatch(ID_PATTERN, text) is not None


FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
PositiveLength = Annotated[float, Field(gt=0, le=MAX_LENGTH_MM, allow_inf_nan=False)]
Coordinate = Annotated[float, Field(ge=-MAX_LENGTH_MM, le=MAX_LENGTH_MM, allow_inf_nan=False)]
#: A radiographic tilt: at +-90 deg the fragment would lie in the ring plane (eqs 1-5).
TiltAngle = Annotated[float, Field(gt=-90, lt=90, allow_inf_nan=False)]
#: An axial rotation, deg.
TurnAngle = Annotated[float, Field(ge=-180, le=180, allow_inf_nan=False)]

Vec3 = Annotated[list[FiniteFloat], Field(min_length=3, max_length=3)]
InputVec3 = Annotated[list[Coordinate], Field(min_length=3, max_length=3)]
SixLengths = Annotated[list[FiniteFloat], Field(min_length=6, max_length=6)]
SixPositiveLengths = Annotated[list[PositiveLength], Field(min_length=6, max_length=6)]


class InputModel(BaseModel):
    """Base of request models: strict, closed, finite."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


class OutputModel(BaseModel):
    """Base of response models: closed and finite (a NaN is a bug, answered 500, never sent)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


FieldError = tuple[tuple[str | int, ...], str, str, dict[str, Any]]
"""``(loc, type, message, context)`` of one validation error."""


def raise_field_errors(title: str, errors: Sequence[FieldError]) -> None:
    """Raise one :class:`pydantic.ValidationError` holding ``errors``, each at its own ``loc``.

    Pydantic keeps the locations of a ``ValidationError`` raised inside a validator (relative to
    the model being validated), so the problem+json pointer names the exact field.
    """
    if not errors:
        return
    details = [
        InitErrorDetails(
            type=PydanticCustomError(kind, message, context), loc=loc, input=context.get("input")
        )
        for loc, kind, message, context in errors
    ]
    raise ValidationError.from_exception_data(title, details)


_Model = TypeVar("_Model", bound=BaseModel)


def _non_null(annotation: Any) -> Any:
    """``X`` of a field annotated ``X | None`` (its constraints kept)."""
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        (value,) = (arg for arg in typing.get_args(annotation) if arg is not type(None))
        return value
    return annotation


def narrowed_model(
    model: type[_Model],
    name: str,
    doc: str,
    *,
    required: Iterable[str] = (),
    absent: Mapping[str, str] | None = None,
    types_: Mapping[str, Any] | None = None,
) -> type[_Model]:
    """A subclass of ``model`` whose JSON schema says one form of it: the fields ``required``
    must hold a value (not null), those of ``absent`` may only be left out or null (each
    described by why), ``types_`` replaces a field's type; the others are as in ``model``.

    ``model``'s validators still run, so what it refuses the subclass refuses with the same
    errors; the subclass only accepts less where the schema now says so.
    """
    fields: dict[str, Any] = {}
    for field in required:
        info = model.model_fields[field]
        kind = (types_ or {}).get(field, _non_null(info.annotation))
        fields[field] = (kind, Field(..., description=info.description))
    for field, why in (absent or {}).items():
        fields[field] = (None, Field(None, description=why))
    for field, kind in (types_ or {}).items():
        if field not in fields:
            info = model.model_fields[field]
            if info.default_factory is not None:
                given = Field(default_factory=info.default_factory, description=info.description)
            else:
                default = ... if info.is_required() else info.default
                given = Field(default, description=info.description)
            fields[field] = (kind, given)
    return create_model(name, __base__=model, __doc__=doc, __module__=model.__module__, **fields)


def tagged_union(choices: Mapping[str, Any], tag: Callable[[Any], str | None]) -> Any:
    """``Annotated[Union[...], Discriminator(tag)]`` of ``choices`` (types by tag), a union whose
    member ``tag`` names (its JSON schema a ``oneOf``); the choices are known at run time only."""
    members = tuple(Annotated[kind, Tag(name)] for name, kind in choices.items())
    return Annotated[Union[members], Discriminator(tag)]  # noqa: UP007 (members built at run time)
