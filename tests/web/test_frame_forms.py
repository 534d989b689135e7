"""The planning form offers the frame from catalogue rings and holes, the frame offsets and a
structure's anatomical position, beside the paper's symbols: typed in, they post exactly the
request; a stored request fills them in again."""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

from fastapi.testclient import TestClient

from service.examples import safe_request
from service.web import forms, frame_forms
from tests.service.conftest import KeyMaker
from tests.web.conftest import csrf_of, signed_in


def _clinical_frame_request() -> dict[str, Any]:
    request = safe_request(patient_ref="MRN-frame")
    request["frame"] = {
        "proximal_ring": {"ring": "generic 160", "holes": ["1", "9", "17"]},
        "distal_ring": {"ring": "generic 140", "holes": ["5", "13", "21"]},
    }
    for name in ("b_mm", "q_x_mm", "q_y_mm"):
        del request["measurements"][name]
    request["frame_offsets"] = {
        "ap": {"mm": 5.0, "type": "medial"},
        "lateral": {"mm": 3.0, "type": "posterior"},
        "axial": {"mm": 120.0, "type": "proximal"},
        "rotary": {"deg": 5.0, "type": "external"},
    }
    request["correction"]["structures_at_risk"] = [
        {
            "name": "common peroneal nerve",
            "position": {"lateral_mm": 20.0, "posterior_mm": 15.0, "distal_mm": 30.0},
        }
    ]
    return request


def test_the_clinical_frame_parts_round_trip_through_the_form() -> None:
    request = _clinical_frame_request()
    values = frame_forms.form_values(request)
    assert values["/frame/proximal_ring/holes"] == "1, 9, 17"
    data, errors, _ = frame_forms.request_data(frame_forms.plan_form(), values)
    assert errors == []
    assert data == request
    assert forms.validate(data)[1] == []


def test_the_papers_symbols_still_post_as_before() -> None:
    request = safe_request(patient_ref="MRN-paper")
    data, errors, _ = frame_forms.request_data(
        frame_forms.plan_form(), frame_forms.form_values(request)
    )
    assert errors == [] and data == request


def test_the_new_plan_page_offers_them_and_plans_from_them(
    page_client: Callable[..., TestClient], make_key: KeyMaker
) -> None:
    client = signed_in(page_client(real=True), make_key("clinician"))
    form = client.get("/app/plans/new")
    assert form.status_code == 200
    for text in ("Frame offsets", "ring catalogue", 'name="/frame/proximal_ring/holes"'):
        assert text in form.text
    assert 'name="/correction/structures_at_risk/0/position/across_ml_mm"' in form.text
    request = copy.deepcopy(_clinical_frame_request())
    posted = {**frame_forms.form_values(request), **forms.new_plan_values()}
    posted.update(csrf_token=csrf_of(form.text), action="preview")
    answer = client.post("/app/plans/new", data=posted)
    assert answer.status_code == 200, answer.text[:2000]
    assert "common peroneal nerve" in answer.text
