"""The prescription as the printed pages show it: strings and rows, shared by HTML and PDF.

A prescription is two documents in one: the patient's sheet (plain words: side and bone, each
strut by its number and its clip colour, sizes by name, dates as "Mon 4 Jan 2027", the 1st or
2nd adjustment of the day, the latency, the check-up rows, the clinic and when to call it,
strut changes in words, an asterisk on readings near the end of their size) and then the
clinician's report (the paper's symbols, the measurements, the speeds of the points of
interest, the path figures, the warnings, the plots). Checks the surgeon overrode are named on
every page.

Nothing here is clinical: every number comes from the stored plan and is only formatted.
Scale readings and their changes get the decimals of their strut size's graduation (0.5 mm ->
one decimal), with more decimals only where that would hide a stored digit."""

from service.render.view.build import prescription
from service.render.view.document import (
    DEFAULT_CALL_IF,
    DEFAULT_STRUT_COLOURS,
    ILLUSTRATIVE_BAND,
    OVERRIDE_TEXT,
    STRUTS,
    Cell,
    ChangeEntry,
    Prescription,
    Row,
    SizeEntry,
    StrutEntry,
)
from service.render.view.formats import (
    colour_name,
    colour_rgb,
    css_colour,
    decimals_of,
    fmt_change,
    fmt_fixed,
    fmt_mm,
    fmt_number,
    ordinal,
    plain_date,
    weekday,
)
from service.render.view.report import (
    consistency_sentence,
    error_sources,
    measurement_words,
    point_name,
    uncertainty_sentence,
)
from service.render.view.rows import rows, strut_colours
from service.render.view.sheet import (
    adjustments_by_day,
    checkup_lines,
    provisional_line,
    step_0_label,
)

__all__ = [
    "Cell",
    "ChangeEntry",
    "DEFAULT_CALL_IF",
    "DEFAULT_STRUT_COLOURS",
    "ILLUSTRATIVE_BAND",
    "OVERRIDE_TEXT",
    "Prescription",
    "Row",
    "STRUTS",
    "SizeEntry",
    "StrutEntry",
    "adjustments_by_day",
    "checkup_lines",
    "colour_name",
    "colour_rgb",
    "consistency_sentence",
    "css_colour",
    "decimals_of",
    "error_sources",
    "fmt_change",
    "fmt_fixed",
    "fmt_mm",
    "fmt_number",
    "measurement_words",
    "ordinal",
    "plain_date",
    "point_name",
    "prescription",
    "provisional_line",
    "rows",
    "step_0_label",
    "strut_colours",
    "uncertainty_sentence",
    "weekday",
]
