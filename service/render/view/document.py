"""What a printed prescription holds, ready to lay out: the :class:`Prescription` and its parts
(sizes, cells, struts, rows, strut changes), and the fixed words every prescription shows
(the struts' numbers, their default colours, the override notice, when to call the clinic)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from service.render import plot

#: Struts of a hexapod, numbered as the paper's L1..L6 (docs/conventions.md).
STRUTS = range(1, 7)

#: Printed on every page of a plan made on the illustrative strut catalogue.
ILLUSTRATIVE_BAND: Final = "ILLUSTRATIVE STRUT CATALOGUE: NOT FOR CLINICAL USE"

#: Clip colour of each strut number 1-6 when the plan names none.
DEFAULT_STRUT_COLOURS: Final = ("red", "orange", "yellow", "green", "blue", "violet")

#: How the pages name each check the surgeon may override.
OVERRIDE_TEXT: Final[dict[str, str]] = {
    "rate_limit": "Rate limit overridden by the surgeon",
    "bone_contact": "Bone contact check overridden by the surgeon",
    "measurement_mismatch": "Measurement mismatch check overridden by the surgeon",
}

#: "Stop and call the clinic if ..." when the clinic gave no notes of its own.
DEFAULT_CALL_IF: Final = (
    "pain or numbness gets worse, or the foot or hand feels cold or tingles",
    "a pin site is red, hot, swollen or discharging",
    "a strut is loose, broken or will not turn",
    "a reading on a strut does not match this sheet",
    "you have missed an adjustment or are not sure which row is next",
)


@dataclass(frozen=True)
class SizeEntry:
    """A strut size of the plan's catalogue, as printed."""

    name: str
    colour: str
    css: str | None
    rgb: tuple[int, int, int] | None
    min_length: str
    max_length: str
    offset: str
    graduation: str


@dataclass(frozen=True)
class Cell:
    """One strut of one step: its reading, the change since the previous step, its size."""

    strut: int
    reading: str
    change: str
    moves: bool
    size: str
    css: str | None
    rgb: tuple[int, int, int] | None
    new_size: bool
    near_end: bool = False


@dataclass(frozen=True)
class StrutEntry:
    """A strut of the patient's frame as the patient's sheet names it: number, clip colour."""

    strut: int
    colour: str
    css: str | None
    rgb: tuple[int, int, int] | None
    size: str
    reading: str
    near_end: bool


@dataclass(frozen=True)
class Row:
    """One step: step 0 is the frame as mounted, then one row per adjustment."""

    step: int
    mounting: bool
    date: str
    weekday: str
    day: str
    slot: str
    cells: tuple[Cell, ...]
    instructions: tuple[str, ...]
    new_day: bool
    shade: bool
    plain_date: str = ""
    adjustment: str = ""
    checkup: bool = False
    patient_changes: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    """What the sheet prints under the row: its check-up, the stop line of the last row."""
    last: bool = False


@dataclass(frozen=True)
class ChangeEntry:
    """A strut change as the list of changes prints it."""

    strut: int
    step: int
    day: str
    date: str
    from_size: str
    to_size: str
    set_reading: str
    instruction: str
    words: str = ""


@dataclass(frozen=True)
class Prescription:
    """Everything a printed prescription shows, as strings (and the plot layouts)."""

    patient_ref: str
    plan_id: str
    revision: str
    parent_id: str | None
    created_at: str
    software_version: str
    mounting_case: str
    frame: tuple[str, ...]
    measurements: tuple[tuple[str, str], ...]
    sizes: tuple[SizeEntry, ...]
    mounted: tuple[Cell, ...]
    facts: tuple[tuple[str, str], ...]
    """The calendar's facts, then the uncertainty's and the readings at mounting's."""
    points: tuple[str, ...]
    warnings: tuple[str, ...]
    changes: tuple[ChangeEntry, ...]
    rows: tuple[Row, ...]
    figures: tuple[plot.Figure, ...]
    limb: str = ""
    struts: tuple[StrutEntry, ...] = ()
    overrides: tuple[str, ...] = ()
    latency: tuple[str, ...] = ()
    clinic_name: str = ""
    clinic_phone: str = ""
    clinic_surgeon: str = ""
    call_if: tuple[str, ...] = DEFAULT_CALL_IF
    calendar: tuple[str, ...] = ()
    paper_measurements: tuple[tuple[str, str], ...] = ()
    deformity: tuple[str, ...] = ()
    path: tuple[tuple[str, str], ...] = ()
    any_near_end: bool = False
    any_checkup: bool = False
    checkups: tuple[str, ...] = ()
    schedule_facts: tuple[tuple[str, str], ...] = ()
    """The calendar's facts alone (the pages show the uncertainty in a section of its own)."""
    superseded_by: int | None = None
    """The revision that replaces this plan, as the reader found it when reading (plans are
    never updated, so it is not part of the plan); ``None`` while none does."""

    @property
    def checkup_dates(self) -> str:
        """The check-up visits in one line ("Check-ups: Mon 8 Mar 2027 (day 7), ..."), or
        ``""`` for a plan without any."""
        visits = [
            f"{row.plain_date} (day {row.day})" if row.plain_date else f"day {row.day}"
            for row in self.rows
            if row.checkup
        ]
        return "Check-ups at the clinic: " + ", ".join(visits) + "." if visits else ""

    @property
    def superseded_banner(self) -> str:
        """The warning every page of a superseded prescription carries (``""`` if current)."""
        if self.superseded_by is None:
            return ""
        return f"Superseded by revision {self.superseded_by} - do not use"

    step_0_label: str = ""
    """Where step 0's readings come from, as its row and column are headed."""
    provisional: str = ""
    """The provisional mark of a plan whose step 0 was not read ("" once it was)."""

    catalogue_band: str = ""
    """The band of a plan made on the illustrative catalogue ("" on a hospital's own)."""

    @property
    def identity(self) -> str:
        """Whose plan, which plan, which revision: the running header's first part."""
        return (
            f"Patient {self.patient_ref} \N{MIDDLE DOT} plan {self.plan_id} "
            f"\N{MIDDLE DOT} revision {self.revision}"
        )

    @property
    def running_header(self) -> str:
        """The line repeated at the top of every printed page (with the illustrative
        catalogue's band, when the plan used it)."""
        band = f" \N{MIDDLE DOT} {self.catalogue_band}" if self.catalogue_band else ""
        return self.identity + band

    @property
    def override_banner(self) -> str:
        """The red box's lines as one string (CSS content, PDF header)."""
        return "OVERRIDDEN: " + "; ".join(self.overrides) + "."
