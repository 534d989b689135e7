"""A frame given by catalogue rings and holes plans exactly as the same joints given as
coordinates, 3-3 and 6-6, rings of different sizes above and below.

The coordinates each ring form is compared with are derived by hand from the generic ring
catalogue's figures (generic 160: joint circle 196 mm; generic 140: 176 mm; 24 holes 15 deg
apart, hole 1 at 0 deg): three holes 120 deg apart are an equilateral triangle of side
D sin 60; a hole at angle a from the first lies at (D/2 cos a, D/2 sin a, 0).
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import pytest

from service.examples import safe_request
from service.plans.service import plan_content
from service.plans.store import stamped
from service.schemas import PlanContent, plan_request
from service.settings import Settings

TOLERANCE_MM = 1e-9


def _plan(body: dict[str, Any], settings: Settings | None = None) -> PlanContent:
    return plan_content(plan_request(body), settings or Settings(), None)


def _same_plan(a: PlanContent, b: PlanContent) -> None:
    assert len(a.steps) == len(b.steps)
    for x, y in zip(a.steps, b.steps, strict=True):
        for name in ("strut_lengths_mm", "distal_ring_center_mm", "distal_fragment_end_mm"):
            np.testing.assert_allclose(
                getattr(x, name), getattr(y, name), atol=TOLERANCE_MM, rtol=0
            )
        np.testing.assert_allclose(x.distal_joints_mm, y.distal_joints_mm, atol=TOLERANCE_MM)
        assert x.strut_readings_mm == y.strut_readings_mm


def test_three_holes_on_two_ring_sizes_plan_as_their_triangles() -> None:
    rings = safe_request(patient_ref="rings-3-3", uncertainty_trials=0)
    rings["frame"] = {
        "proximal_ring": {"ring": "generic 160", "holes": ["1", "9", "17"]},
        "distal_ring": {"ring": "generic 140", "holes": [5, 13, 21]},
    }
    sides = copy.deepcopy(rings)
    sides["frame"] = {
        "proximal_ring_sides_mm": [196 * math.sin(math.radians(60))] * 3,
        "distal_ring_sides_mm": [176 * math.sin(math.radians(60))] * 3,
    }
    got = _plan(rings)
    _same_plan(got, _plan(sides))
    assert got.catalogue_frame is not None
    np.testing.assert_allclose(
        got.catalogue_frame.proximal_ring_sides_mm or [], sides["frame"]["proximal_ring_sides_mm"]
    )


def _circle(diameter_mm: float, angles_deg: list[float]) -> list[list[float]]:
    r = diameter_mm / 2
    first = angles_deg[0]
    return [
        [r * math.cos(math.radians(a - first)), r * math.sin(math.radians(a - first)), 0.0]
        for a in angles_deg
    ]


def test_six_holes_on_two_ring_sizes_plan_as_their_joints() -> None:
    # Struts in pairs, each crossing to the distal ring's holes between the proximal pairs.
    rings = safe_request(
        patient_ref="rings-6-6",
        uncertainty_trials=0,
        steps=30,
        overrides=["rate_limit", "bone_contact"],
    )
    proximal, distal = ["2", "9", "10", "17", "18", "1"], ["4", "6", "12", "14", "20", "22"]
    rings["frame"] = {
        "proximal_ring": {"ring": "generic 160", "holes": proximal},
        "distal_ring": {"ring": "generic 140", "holes": distal},
    }
    joints = copy.deepcopy(rings)
    joints["frame"] = {
        "proximal_joints_mm": _circle(196, [15.0 * (int(h) - 1) for h in proximal]),
        "distal_joints_mm": _circle(176, [15.0 * (int(h) - 1) for h in distal]),
    }
    got = _plan(rings)
    _same_plan(got, _plan(joints))
    assert got.catalogue_frame is not None and got.catalogue_frame.proximal_joints_mm is not None


def test_the_stored_plan_keeps_the_frame_its_rings_became() -> None:
    body = safe_request(patient_ref="rings-stored", uncertainty_trials=0)
    body["frame"] = {
        "proximal_ring": {"ring": "generic 160", "holes": ["1", "9", "17"]},
        "distal_ring": {"ring": "generic 160", "holes": ["5", "13", "21"]},
    }
    plan = stamped(_plan(body), None)
    assert plan.catalogue_frame is not None
    assert plan.request.frame.proximal_ring is not None  # the request is echoed as given
    plain = stamped(_plan(safe_request(patient_ref="plain", uncertainty_trials=0)), None)
    assert "catalogue_frame" not in plain.model_dump(exclude_unset=True)


@pytest.mark.parametrize(
    ("frame", "pointer_field", "says"),
    [
        (
            {
                "proximal_ring": {"ring": "generic 999", "holes": ["1", "9", "17"]},
                "distal_ring": {"ring": "generic 160", "holes": ["1", "9", "17"]},
            },
            "frame.proximal_ring.ring",
            "'generic 160'",
        ),
        (
            {
                "proximal_ring": {"ring": "generic 160", "holes": ["1", "9", "17"]},
                "distal_ring": {"ring": "generic 160", "holes": ["1", "17", "9"]},
            },
            "frame.distal_ring.holes",
            "clockwise",
        ),
    ],
)
def test_a_ring_or_holes_the_catalogue_has_not_are_refused_at_the_field(
    frame: dict[str, Any], pointer_field: str, says: str
) -> None:
    from gsfixator_core.errors import InvalidInputError

    body = safe_request(patient_ref="bad-ring", uncertainty_trials=0)
    body["frame"] = frame
    with pytest.raises(InvalidInputError) as info:
        _plan(body)
    assert info.value.field == pointer_field
    assert says in str(info.value)


def test_three_and_six_holes_do_not_mix() -> None:
    from pydantic import ValidationError

    body = safe_request(patient_ref="mixed")
    body["frame"] = {
        "proximal_ring": {"ring": "generic 160", "holes": ["1", "9", "17"]},
        "distal_ring": {"ring": "generic 160", "holes": ["1", "3", "9", "11", "17", "19"]},
    }
    with pytest.raises(ValidationError) as info:
        plan_request(body)
    assert [e["loc"] for e in info.value.errors()] == [("frame", "distal_ring", "holes")]


def test_production_does_not_plan_with_the_illustrative_rings(tmp_path: Any) -> None:
    from gsfixator_core.errors import InvalidInputError

    body = safe_request(patient_ref="prod-rings", uncertainty_trials=0)
    body["frame"] = {
        "proximal_ring": {"ring": "generic 160", "holes": ["1", "9", "17"]},
        "distal_ring": {"ring": "generic 160", "holes": ["5", "13", "21"]},
    }
    production = Settings.model_construct(
        **{**dict(Settings(data_dir=tmp_path)), "env": "production"}
    )
    with pytest.raises(InvalidInputError) as info:
        _plan(body, production)
    assert "GSFIXATOR_RING_CATALOGUE" in str(info.value)
