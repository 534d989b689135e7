"""A structure at risk placed in the patient's words is watched where anatomy puts it.

By hand (docs/conventions.md): once corrected, the distal bone frame is the proximal one, so
u'v'w' point as x, y, z do. On a right limb with A1 anterior +x is anterior and +y lateral, so
"20 mm lateral and 15 mm posterior of the bone axis, 30 mm below the osteotomy" is
(u', v', w') = (-15, 20, 30); on a left limb +y is medial: (-15, -20, 30). With the ring turned
90 deg external A1 points lateral: +x lateral, +y posterior (right), so (20, 15, 30).
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError

from service.examples import safe_request
from service.fhir import plan_bundle
from service.plans.service import plan_content
from service.plans.store import stamped
from service.schemas import PlanContent, plan_request
from service.settings import Settings

NERVE = {"lateral_mm": 20, "posterior_mm": 15, "distal_mm": 30}


def _plan(body: dict[str, Any]) -> PlanContent:
    return plan_content(plan_request(body), Settings(), None)


def _with_structure(body: dict[str, Any], **where: Any) -> dict[str, Any]:
    out = copy.deepcopy(body)
    out["correction"]["structures_at_risk"] = [
        {"name": "common peroneal nerve", "max_rate_mm_per_day": 0.9, **where}
    ]
    return out


@pytest.mark.parametrize(
    ("side", "rotary", "expected"),
    [
        ("right", None, [-15.0, 20.0, 30.0]),
        ("left", None, [-15.0, -20.0, 30.0]),
        ("right", {"deg": 90, "type": "external"}, [20.0, 15.0, 30.0]),
    ],
)
def test_a_structure_in_anatomical_words_is_watched_where_the_hand_puts_it(
    side: str, rotary: dict[str, Any] | None, expected: list[float]
) -> None:
    body = safe_request(patient_ref="nerve", uncertainty_trials=0)
    body["deformity"]["side"] = side
    if rotary is not None:
        for name in ("b_mm", "q_x_mm", "q_y_mm"):
            del body["measurements"][name]
        body["frame_offsets"] = {
            "ap": {"mm": 0, "type": "medial"},
            "lateral": {"mm": 0, "type": "anterior"},
            "axial": {"mm": 120, "type": "proximal"},
            "rotary": rotary,
        }
    anatomical = _plan(_with_structure(body, position=NERVE))
    watched = anatomical.points_of_interest[-1]
    assert watched.name == "common peroneal nerve"
    np.testing.assert_allclose(watched.position_mm, expected, atol=1e-9)
    # and it is watched exactly as the same point given in the fragment frame
    given = _plan(_with_structure(body, position_mm=expected))
    assert watched.max_speed_mm_per_day == pytest.approx(
        given.points_of_interest[-1].max_speed_mm_per_day, abs=1e-12
    )
    assert watched.max_rate_mm_per_day == 0.9
    np.testing.assert_allclose(
        [s.point_speeds_mm_per_day for s in anatomical.steps],
        [s.point_speeds_mm_per_day for s in given.steps],
        atol=1e-9,
    )


def test_a_plan_in_every_clinical_form_is_written_to_fhir_in_the_papers_terms() -> None:
    # Catalogue rings, frame offsets and an anatomical structure: the FHIR Bundle carries what
    # the plan made of them (the triangles, b, q_x, q_y, the fragment-frame position).
    body = _with_structure(
        safe_request(patient_ref="nerve-fhir", uncertainty_trials=0), position=NERVE
    )
    body["frame"] = {
        "proximal_ring": {"ring": "generic 160", "holes": ["1", "9", "17"]},
        "distal_ring": {"ring": "generic 160", "holes": ["5", "13", "21"]},
    }
    for name in ("b_mm", "q_x_mm", "q_y_mm"):
        del body["measurements"][name]
    body["frame_offsets"] = {
        "ap": {"mm": 4, "type": "lateral"},
        "lateral": {"mm": 0, "type": "anterior"},
        "axial": {"mm": 120, "type": "proximal"},
    }
    plan = stamped(_plan(body), None)
    bundle = plan_bundle(
        plan, patient_identifier_system="urn:mrn", created_by_key_id=None, document_sha256="ab" * 32
    )
    text = bundle.model_dump_json()
    assert "common peroneal nerve" in text
    assert plan.paper_mounting is not None and plan.paper_mounting.q_y_mm == pytest.approx(-4)


@pytest.mark.parametrize(
    ("structure", "loc"),
    [
        ({"position": {"lateral_mm": 3, "medial_mm": 2}}, ("position", "medial_mm")),
        ({"position": NERVE, "position_mm": [0, 0, 1]}, ("position_mm",)),
        ({}, ("position_mm",)),
    ],
)
def test_a_position_given_twice_or_not_at_all_is_refused_at_the_field(
    structure: dict[str, Any], loc: tuple[str, ...]
) -> None:
    body = _with_structure(safe_request(patient_ref="bad-nerve"), **structure)
    with pytest.raises(ValidationError) as info:
        plan_request(body)
    assert [e["loc"][-len(loc) :] for e in info.value.errors()] == [loc]


def test_an_anatomical_position_needs_the_patients_anatomy() -> None:
    body = _with_structure(safe_request(patient_ref="no-side", paper_terms=True), position=NERVE)
    with pytest.raises(ValidationError) as info:
        plan_request(body)
    (error,) = info.value.errors()
    assert error["loc"] == ("correction", "structures_at_risk", 0, "position")
    assert error["type"] == "needs_deformity"
