"""The planning form: its fields, the request it posts, and where each error is shown.

The form is data: sections of groups (fieldsets) of fields, each field named by the JSON
Pointer of the request value it gives (``/measurements/beta_L_deg``; a vector's entries
``/frame/proximal_ring_sides_mm/0`` ...). :func:`request_data` turns the posted fields into
the request's JSON value (blank fields left out, so the request holds exactly what was
given), and :func:`validate` checks it as the API does (:func:`~service.schemas.plan_request`): the
errors come back as the API's problem pointers, and :func:`place_errors` puts each next to
the field (or fieldset) its pointer names. A new part of the request (a ``deformity`` in
clinical terms, say) is a new :class:`Section` whose fields carry its pointers; nothing else
changes.

A section may offer a :class:`Choice` between forms of one part of the request (the frame as
ring triangles or as six joints; the deformity in clinical terms or as the paper's six
measurements): its groups name the option they belong to (``Group.when``), and only the
chosen option's fields are read, whatever else was posted (without script every field is
shown; the choice decides).

The measurement fields are read from the :class:`~service.schemas.Measurements` model (its
descriptions are their help), with the mounting cases that use each one (``REQUIRED``); the
deformity's from the :class:`~service.schemas.deformity.Deformity` model (its fields, their
allowed words and their descriptions)."""

from service.web.forms.checking import (
    combined,
    fixator_errors,
    in_form_rows,
    missing_fields,
    place_errors,
    validate,
)
from service.web.forms.fields import (
    DEFORMITY_KINDS,
    DEFORMITY_PARTS,
    FRAME_KINDS,
    OVERRIDE_CHOICES,
    STRUCTURE_ROWS,
    Choice,
    Field,
    FieldError,
    Group,
    Kind,
    PlanForm,
    Section,
)
from service.web.forms.groups import MEASUREMENT_LABELS, ZERO_OFFSETS, limb_group, part_group
from service.web.forms.layout import plan_form
from service.web.forms.reading import parse_field, request_data
from service.web.forms.values import form_values, new_plan_values, vector_values

__all__ = [
    "Choice",
    "DEFORMITY_KINDS",
    "DEFORMITY_PARTS",
    "FRAME_KINDS",
    "Field",
    "FieldError",
    "Group",
    "Kind",
    "MEASUREMENT_LABELS",
    "OVERRIDE_CHOICES",
    "PlanForm",
    "STRUCTURE_ROWS",
    "Section",
    "ZERO_OFFSETS",
    "combined",
    "fixator_errors",
    "form_values",
    "in_form_rows",
    "limb_group",
    "missing_fields",
    "new_plan_values",
    "parse_field",
    "part_group",
    "place_errors",
    "plan_form",
    "request_data",
    "validate",
    "vector_values",
]
