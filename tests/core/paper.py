"""The paper's Section 4 as test data: inputs in mm and the printed numbers, with the cells
that docs/paper-readings.md lists as misprints replaced by their corrected values.

``data/paper_tables.json`` is the transcription of the printed tables (cm, deg), typos
included; every expected number below comes from it or from docs/paper-readings.md, never from
this code's output.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

from gsfixator_core import CorrectionOptions, Frame, Measurements

CM = 10.0  # the paper's unit, in mm
#: Every printed number must be reproduced within 0.015 cm (printed to 0.01 cm, plus rounding).
TOLERANCE_MM = 0.015 * CM

TABLES: dict[str, Any] = json.loads(
    (Path(__file__).parent / "data" / "paper_tables.json").read_text()
)

EXAMPLES = ("example1", "example2", "example3")

#: Section 4 plans n equal steps and knows no rate limit: a limit no step of the examples
#: comes near (Example 3's largest step moves the fracture end less than 10 mm), mm/day.
NO_RATE_LIMIT_MM_PER_DAY = 1000.0


#: The paper knows no bone geometry: its corrections turn the distal fragment about its end's
#: centre, which presses a 30 mm bone's ends together mid-way (Example 1 by 3.9 mm); its
#: tables are of the kinematics, so they are planned with that check overridden.
PAPER_OVERRIDES = frozenset({"bone_contact"})


def options(steps: int) -> CorrectionOptions:
    """The paper's treatment strategy: ``steps`` equal strut steps, one a day, no limit."""
    return CorrectionOptions(
        steps=steps, max_rate_mm_per_day=NO_RATE_LIMIT_MM_PER_DAY, overrides=PAPER_OVERRIDES
    )


def frame(example: str) -> Frame:
    """The 10 cm equilateral rings of all three examples (Section 4)."""
    i = TABLES["inputs"][example]
    return Frame.from_triangles(
        [s * CM for s in i["proximal_sides"]], [s * CM for s in i["distal_sides"]]
    )


def measurements(example: str) -> Measurements:
    """The printed inputs of an example, in mm."""
    i = TABLES["inputs"][example]

    def mm(key: str) -> float | None:
        return None if i.get(key) is None else float(i[key]) * CM

    return Measurements(
        mounting_case=int(i["case"]),
        c_L_mm=float(i["c_L"]) * CM,
        beta_L_deg=float(i["beta_L_deg"]),
        beta_AP_deg=float(i["beta_AP_deg"]),
        q_x_mm=i["q"][0] * CM,
        q_y_mm=i["q"][1] * CM,
        r_x_mm=i["r"][0] * CM,
        r_y_mm=i["r"][1] * CM,
        delta_0_deg=float(i["delta0_deg"]),
        delta_Ax_deg=float(i["deltaAx_deg"]),
        e_x_mm=i["e"][0] * CM,
        e_y_mm=i["e"][1] * CM,
        e_z_mm=i["e"][2] * CM,
        b_mm=mm("b"),
        b_L_mm=mm("b_L"),
        h_0_mm=mm("h0"),
        beta_L_prox_deg=i.get("beta_L_prox_deg"),
        beta_AP_prox_deg=i.get("beta_AP_prox_deg"),
    )


def text_lengths_cm(example: str) -> tuple[list[float], list[float]]:
    """L1..L6 and L1s..L6s printed in the text; Example 1's L5 corrected (misprint 3 of
    docs/paper-readings.md)."""
    t = TABLES["text_results"][example]
    initial = list(t["L"])
    if example == "example1":
        initial[4] = 20.90
    return initial, list(t["Ls"])


def _table2_corrected() -> list[list[float]]:
    """Table 2 realigned (misprints 1-2 of docs/paper-readings.md): one value per column was dropped
    and the rest moved up a row; 22.87 is 20.87 and L2 at step 6 is 19.99."""
    printed = [row for row in TABLES["table2_lengths_rows_as_printed"]["rows"] if row is not None]
    columns = [[row[j] for row in printed] for j in range(6)]
    columns[4] = [20.87 if v == 22.87 else v for v in columns[4]]
    missing = {
        0: (0, 18.86),
        1: (2, 19.21),
        2: (2, 22.18),
        3: (3, 22.05),
        4: (4, 20.84),
        5: (5, 20.99),
    }
    for j, (step, value) in missing.items():
        columns[j].insert(step, value)
    columns[1][6] = 19.99
    return [[columns[j][i] for j in range(6)] for i in range(11)]


def step_lengths_cm(example: str) -> list[list[float]]:
    """Strut lengths at steps 0..10 (Tables 2, 5, 8; Table 8's rows are steps 0..10 in
    order, misprint 6)."""
    if example == "example1":
        return _table2_corrected()
    if example == "example2":
        return [list(r) for r in TABLES["table5_lengths_per_step"]]
    return [list(r) for r in TABLES["table8_lengths_rows_as_printed"]["rows"]]


def step_points_cm(example: str) -> list[dict[str, list[float | None]]]:
    """B1, B2, B3 and KG1' at steps 0..10 (Tables 3, 6, 9) with misprints 4, 5, 7 fixed.
    ``None`` marks a cell the paper leaves empty and docs/paper-readings.md does not supply."""
    key = {
        "example1": "table3_per_step",
        "example2": "table6_per_step",
        "example3": "table9_per_step",
    }
    rows: list[dict[str, list[float | None]]] = copy.deepcopy(TABLES[key[example]])
    if example == "example1":
        rows[7]["B1"] = [2.68, 4.79, 19.39]
    elif example == "example2":
        rows[0]["KG1_prime"][2] = 1.00
        rows[2]["KG1_prime"][1] = 1.00
        rows[6]["B1"][2] = 20.36
        rows[9]["KG1_prime"] = [-0.36, 0.20, 0.01]
    else:
        rows[5]["B1"] = [5.89, 2.77, 20.03]
        rows[8]["B1"] = [7.73, 1.38, 19.72]
        rows[10]["B1"] = [8.96, 0.44, 19.36]
        rows[7]["B3"][2] = 19.79
    return rows


def initial_final_points_cm(example: str) -> dict[str, list[list[float]]]:
    """Tables 1, 4, 7: B1..B3 at mounting and at the corrected position."""
    key = {
        "example1": "table1_B_initial_final",
        "example2": "table4_B_initial_final",
        "example3": "table7_B_initial_final",
    }
    return dict(TABLES[key[example]])
