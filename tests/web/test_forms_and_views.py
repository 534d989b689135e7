"""The planning form's request and error placement, and the geometry of the views, without a
browser.

The views' invariants are the frame's: a strut ends at the joints eq 29 names; the distal
fragment, rigid with the distal ring, lies on the proximal fragment's axis at the corrected
pose (the last step) and keeps its length c to the distal ring plane at every step.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from gsfixator_core import rot_matrix
from service.examples import paper_example_request
from service.plans.service import plan_content
from service.plans.store import stamped
from service.schemas import Plan, PlanRequest
from service.settings import Settings
from service.web import forms, views


@pytest.fixture(scope="module")
def example_plans(tmp_path_factory: pytest.TempPathFactory) -> dict[int, Plan]:
    settings = Settings(
        database_url=f"sqlite:///{tmp_path_factory.mktemp('x')}/unused.sqlite3", auth="off"
    )
    plans = {}
    for number in (1, 2, 3):
        request = PlanRequest.model_validate(
            paper_example_request(
                number,
                patient_ref="P",
                correction={"steps": 10, "overrides": ["rate_limit", "bone_contact"]},
            )
        )
        plans[number] = stamped(plan_content(request, settings, None), None)
    return plans


def test_a_request_typed_into_the_form_is_the_request() -> None:
    request = paper_example_request(
        3,
        patient_ref="MRN-1",
        correction={"steps": 12, "overrides": ["rate_limit", "bone_contact"]},
    )
    data, errors, _ = forms.request_data(forms.plan_form(), forms.form_values(request))
    assert errors == []
    assert data == request  # blank fields left out: the request holds what was given
    assert forms.validate(data)[1] == []


def test_blank_correction_fields_send_an_empty_correction() -> None:
    request = paper_example_request(1, patient_ref="MRN-1", correction={})
    data, errors, _ = forms.request_data(forms.plan_form(), forms.form_values(request))
    assert errors == [] and data["correction"] == {}
    plan_request, problems = forms.validate(data)
    assert problems == [] and plan_request is not None
    assert plan_request.correction.model_fields_set == set()


def test_each_error_is_placed_at_the_field_its_pointer_names() -> None:
    spec = forms.plan_form()
    values = forms.form_values(paper_example_request(1, patient_ref="MRN-1", correction={}))
    values["/mounting_case"] = "2"  # needs h_0_mm
    values["/measurements/beta_L_deg"] = "12,5x"  # not a number
    values["/frame/distal_ring_sides_mm/1"] = ""  # a vector given in part
    values["/correction/structures_at_risk/2/name"] = "nerve"  # row 3, rows 1-2 blank
    values["/correction/structures_at_risk/2/position_mm/0"] = "1"
    values["/correction/structures_at_risk/2/position_mm/1"] = "2"
    values["/correction/structures_at_risk/2/position_mm/2"] = "3"
    values["/correction/structures_at_risk/2/max_rate_mm_per_day"] = "99"
    data, own, rows = forms.request_data(spec, values)
    assert rows == {0: 2}
    _, api = forms.validate(data)
    placed = forms.place_errors(spec, forms.combined(own, api, rows))
    assert placed["/measurements/beta_L_deg"] == ["enter a number"]
    assert placed["/frame/distal_ring_sides_mm"] == ["enter all 3 values"]
    assert placed["/measurements/h_0_mm"] == ["h_0_mm is required for mounting case 2"]
    # the request's structure 0 is the form's row 2 (index 2)
    assert list(placed["/correction/structures_at_risk/2/max_rate_mm_per_day"])[0].startswith(
        "Input should be less than or equal to 50"
    )
    assert set(placed) == {
        "/measurements/beta_L_deg",
        "/frame/distal_ring_sides_mm",
        "/measurements/h_0_mm",
        "/correction/structures_at_risk/2/max_rate_mm_per_day",
    }
    ids = spec.anchor_ids()
    assert ids["/measurements/h_0_mm"] == "f-measurements-h_0_mm"


def test_an_error_of_a_whole_part_is_placed_at_its_section() -> None:
    spec = forms.plan_form()
    values = forms.form_values(paper_example_request(1, patient_ref="MRN-1", correction={}))
    for name in list(values):
        if name.startswith("/frame/"):
            values[name] = ""
    data, own, rows = forms.request_data(spec, values)
    _, api = forms.validate(data)
    placed = forms.place_errors(spec, forms.combined(own, api, rows))
    assert list(placed) == ["/frame"]


def test_the_measurement_fields_are_the_models_with_their_cases() -> None:
    fields = {f.pointer: f for f in forms.plan_form().fields()}
    assert fields["/measurements/h_0_mm"].cases == (2, 3)
    assert fields["/measurements/b_L_mm"].cases == (3,)
    assert fields["/measurements/e_x_mm"].cases == (1, 2, 3)
    assert "paper eqs 1-5" in fields["/measurements/beta_L_deg"].help


def test_a_revision_form_is_filled_with_the_plans_request() -> None:
    request = paper_example_request(2, patient_ref="MRN-1", correction={"steps": 4})
    values = forms.form_values(request)
    assert values["/measurements/h_0_mm"] == "200"
    assert values["/frame/proximal_ring_sides_mm/0"] == "100"
    assert values["/correction/steps"] == "4" and values["frame_kind"] == "triangles"


@pytest.mark.parametrize("number", [1, 2, 3])
def test_the_views_draw_the_stored_poses(example_plans: dict[int, Plan], number: int) -> None:
    plan = example_plans[number]
    data = views.scene(plan)
    for index in (0, 5, 10):
        step = plan.steps[index]
        ap, lateral = (views.drawing(data, index, view) for view in views.VIEWS)
        x, y, z = step.distal_ring_center_mm
        assert ap.distal_centre == (x, z) and lateral.distal_centre == (y, z)
        for k, joint in enumerate((0, 0, 1, 1, 2, 2)):  # eq 29: L1=A1B1 ... L6=A1B3
            strut = lateral.struts[k]
            assert (strut.x2, strut.y2) == pytest.approx(step.distal_joints_mm[joint][1:])
        assert ap.fragment_end == pytest.approx(
            (step.distal_fragment_end_mm[0], step.distal_fragment_end_mm[2])
        )


@pytest.mark.parametrize("number", [1, 2, 3])
def test_the_distal_fragment_moves_with_its_ring(
    example_plans: dict[int, Plan], number: int
) -> None:
    plan = example_plans[number]
    data = views.scene(plan)
    k_end = np.array(data["proximal"]["K"])
    far_proximal = np.array(data["proximal"]["fragment"][1])
    proximal_axis = (k_end - far_proximal) / np.linalg.norm(k_end - far_proximal)
    c = plan.distal_fragment_length_mm
    local = []
    for step, pose in zip(plan.steps, data["poses"], strict=True):
        end, far = np.array(pose["end"]), np.array(pose["far"])
        axis = (far - end) / np.linalg.norm(far - end)
        rotation = rot_matrix(*np.radians(step.rotation_deg))
        # c along the axis from G1' reaches the distal ring plane (GG1' = GG1'' - c e_w')
        on_plane = end + c * axis - np.array(step.distal_ring_center_mm)
        assert abs(on_plane @ rotation[:, 2]) < 1e-3
        local.append(rotation.T @ axis)
    # rigid with the ring: the same direction in the ring's frame at every step
    assert np.allclose(local, local[0], atol=1e-6)
    # at the corrected pose, on the proximal fragment's axis, ends together
    last = data["poses"][-1]
    final_axis = np.array(last["far"]) - np.array(last["end"])
    assert (
        math.degrees(
            math.acos(np.clip(final_axis @ proximal_axis / np.linalg.norm(final_axis), -1, 1))
        )
        < 0.01
    )
    assert np.allclose(last["end"], k_end, atol=1e-3)


def test_the_screenshots_script_takes_every_page(tmp_path: Path) -> None:
    from tests.web.live import chromium_or_skip

    chromium = chromium_or_skip()
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "screenshots_web", Path(__file__).resolve().parents[2] / "docs" / "screenshots_web.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    written = module.take(tmp_path, chromium)
    assert [p.stem for p in written] == list(module.NAMES)
    for path in written:
        assert path.read_bytes().startswith(b"\x89PNG") and path.stat().st_size > 10_000
