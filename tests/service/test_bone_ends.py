"""The bone ends as they are (clinical form): touching at mounting by default, a lengthening
opens the gap, a compression beyond the gap is refused. The gaps are checked on the plan's
own figures against the geometry of the request (a gap g at mounting, g + X after "short X")."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError

from gsfixator_core import Frame, mounting_solution
from gsfixator_core.errors import BoneContactError
from service.plans.planning import plan_content, plan_measurements
from service.schemas import PlanRequest
from service.settings import Settings

TIBIA = json.loads(
    (Path(__file__).parents[2] / "examples" / "plan-right-tibia.json").read_text("utf-8")
)
#: The printed readings move the bone by whole 0.5 mm graduations: the gap at mounting and
#: at the end is the planned one within this, mm.
READING_MM = 0.3


def _request(axial: dict[str, Any], gap_mm: float | None = None) -> PlanRequest:
    body = copy.deepcopy(TIBIA)
    body["deformity"] = {
        "side": "right",
        "bone": "tibia",
        "a1_direction": "anterior",
        "axial_translation": axial,
    }
    if gap_mm is not None:
        body["measurements"]["bone_end_gap_mm"] = gap_mm
    body["correction"]["uncertainty_trials"] = 0
    return PlanRequest.model_validate(body)


def _gaps(request: PlanRequest) -> tuple[float, float, float]:
    plan = plan_content(request, Settings(), None)
    sep = [s.bone_end_separation_mm for s in plan.steps]
    assert all(v is not None for v in sep)
    values = [float(v) for v in sep if v is not None]
    return values[0], values[-1], min(values)


def test_a_20_mm_lengthening_starts_touching_and_ends_20_mm_apart() -> None:
    start, end, smallest = _gaps(_request({"mm": 20, "type": "short"}))
    assert start == pytest.approx(0.0, abs=READING_MM)
    assert end == pytest.approx(20.0, abs=READING_MM)
    assert smallest >= -READING_MM


def test_the_mounting_is_where_the_ends_touch_and_the_target_20_mm_further() -> None:
    # Case 1, rings parallel and centred: the corrected distal ring is b + c + 20 mm above
    # the proximal one (the ends 20 mm apart), the mounting b + c above it (the ends touch).
    m, _ = plan_measurements(_request({"mm": 20, "type": "short"}))
    frame = Frame.from_triangles([170.0] * 3, [170.0] * 3)
    mounting = mounting_solution(frame, m)
    np.testing.assert_allclose(mounting.final_position_mm, [0.0, 0.0, 120.0 + 90.0 + 20.0])
    np.testing.assert_allclose(mounting.initial_position_mm, [0.0, 0.0, 120.0 + 90.0])


def test_a_shortened_fracture_overlapping_20_mm_ends_touching() -> None:
    start, end, _ = _gaps(_request({"mm": 20, "type": "short"}, gap_mm=-20.0))
    assert start == pytest.approx(-20.0, abs=READING_MM)
    assert end == pytest.approx(0.0, abs=READING_MM)


def test_closing_part_of_a_gap_plans_and_closing_more_is_refused_as_bone_contact() -> None:
    _, end, _ = _gaps(_request({"mm": 5, "type": "long"}, gap_mm=8.0))
    assert end == pytest.approx(3.0, abs=READING_MM)
    with pytest.raises(BoneContactError) as info:
        plan_content(_request({"mm": 5, "type": "long"}), Settings(), None)
    assert info.value.field == "deformity.axial_translation"
    assert info.value.values["final_gap_mm"] == pytest.approx(-5.0)


def test_the_gap_is_refused_with_the_paper_measurements() -> None:
    body = copy.deepcopy(TIBIA)
    body.pop("deformity")
    body["measurements"].update(
        beta_AP_deg=0, beta_L_deg=0, delta_Ax_deg=0, e_x_mm=0, e_y_mm=0, e_z_mm=-20
    )
    body["measurements"]["bone_end_gap_mm"] = 0
    with pytest.raises(ValidationError) as info:
        PlanRequest.model_validate(body)
    assert "bone_end_gap_mm" in str(info.value)
