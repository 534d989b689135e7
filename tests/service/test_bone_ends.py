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
from service.plans.core_inputs import plan_measurements
from service.plans.service import plan_content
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


def _varus(hinge: Any = None, trajectory: str | None = None) -> PlanRequest:
    """20 deg of varus of a proximal tibia, a 35 mm bone, on the README's frame."""
    body = copy.deepcopy(TIBIA)
    body["deformity"] = {
        "side": "right",
        "bone": "tibia",
        "a1_direction": "anterior",
        "coronal_angulation": {"deg": 20, "type": "varus"},
    }
    if hinge is not None:
        body["deformity"]["hinge"] = hinge
    body["measurements"]["bone_diameter_mm"] = 35
    body["correction"]["uncertainty_trials"] = 0
    if trajectory is not None:
        body["correction"]["trajectory"] = trajectory
    return PlanRequest.model_validate(body)


def test_a_20_deg_varus_about_the_default_hinge_never_overlaps() -> None:
    # The ends lie on each other at mounting and the correction turns about the lateral
    # (convex) cortex: the medial side opens. On the straight-line path the fragment turns
    # about the hinge itself: nothing overlaps beyond the readings' rounding; the struts'
    # equal increments stray from it by under a millimetre (within the 1 mm the bone-end
    # check lets pass without a word).
    start, end, smallest = _gaps(_varus(trajectory="straight_line"))
    assert start == pytest.approx(0.0, abs=READING_MM)
    assert end == pytest.approx(0.0, abs=READING_MM)
    assert smallest >= -READING_MM
    assert _gaps(_varus())[2] >= -1.0


def test_the_opening_hinge_is_the_lateral_cortex_of_a_varus_and_the_centre_overlaps() -> None:
    # A hinge 17.5 mm lateral of the axis of a 35 mm bone is the opening hinge itself.
    assert _gaps(_varus({"lateral_mm": 17.5}, "straight_line")) == _gaps(
        _varus(trajectory="straight_line")
    )
    # About the centre the lateral half of the cut turns 17.5 sin(20 deg) = 6.0 mm into the
    # other fragment: refused, saying what would work.
    with pytest.raises(BoneContactError) as info:
        plan_content(_varus("centre"), Settings(), None)
    assert info.value.values["worse_than_ends_mm"] == pytest.approx(
        17.5 * np.sin(np.radians(20.0)), abs=READING_MM
    )
    assert "hinge: opening" in info.value.reason


def test_the_readme_tibia_plans_in_20_to_23_days() -> None:
    body = copy.deepcopy(TIBIA)
    body["correction"]["uncertainty_trials"] = 0
    plan = plan_content(PlanRequest.model_validate(body), Settings(), None)
    assert 20 <= plan.schedule.days <= 23
    assert plan.steps[0].bone_end_separation_mm is not None
    assert plan.steps[0].bone_end_separation_mm >= -READING_MM
