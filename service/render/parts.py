"""Which part of a prescription is printed.

A prescription is the patient's sheet (plain words, handed to the patient) followed by the
clinician's report (the paper's symbols, the figures, the sign-off). ``both`` prints the two
in one document, the sheet first (what ``/schedule.pdf`` and ``/schedule.html`` have always
served); ``patient`` prints the sheet alone, ``clinician`` the report alone, so that the nurse
hands over the patient's pages without the clinician's.
"""

from __future__ import annotations

from typing import Final, Literal

__all__ = ["PARTS", "Part"]

Part = Literal["both", "patient", "clinician"]
#: Every part, the default first.
PARTS: Final[tuple[Part, ...]] = ("both", "patient", "clinician")
