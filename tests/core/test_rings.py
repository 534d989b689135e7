"""Rings by catalogue size and hole: the joints are where the holes are.

Expected positions are the holes' own: on a joint circle of diameter D a hole at angle a from
the first lies at (D/2 cos a, D/2 sin a, 0), and the chord between two holes a apart is
D sin(a / 2).
"""

from __future__ import annotations

import json
import math
from importlib import resources

import jsonschema_rs
import numpy as np
import pytest

from gsfixator_core import Frame
from gsfixator_core.errors import InvalidInputError
from gsfixator_core.inputs.rings import Ring, RingCatalogue, hole_joints_mm, hole_triangle_sides_mm

DATA = resources.files("gsfixator_core") / "data"
RING = Ring("test 180", 216.0, tuple((str(k + 1), 15.0 * k) for k in range(24)))


def test_the_generic_catalogue_follows_its_schema_and_loads() -> None:
    data = json.loads((DATA / "generic_rings.json").read_text("utf-8"))
    schema = json.loads((DATA / "ring_catalogue.schema.json").read_text("utf-8"))
    assert jsonschema_rs.validator_for(schema).is_valid(data)
    catalogue = RingCatalogue.from_mapping(data)
    assert len(catalogue.rings) >= 3


def test_three_holes_120_deg_apart_are_an_equilateral_triangle() -> None:
    # Holes 1, 9, 17 are 0, 120, 240 deg: every side is the chord D sin 60.
    sides = hole_triangle_sides_mm(RING, ["1", "9", "17"], field="f")
    np.testing.assert_allclose(sides, [216.0 * math.sin(math.radians(60))] * 3, atol=1e-12)


@pytest.mark.parametrize("holes", [["1", "9", "17"], ["3", "10", "19"], ["24", "7", "15"]])
def test_the_triangle_of_three_holes_puts_the_joints_on_the_holes(holes: list[str]) -> None:
    # The paper's triangle (joint 1 on x, counter-clockwise, circumcentre at the ring centre)
    # built from the chords puts each joint on its hole, the first hole on +x.
    angles = [15.0 * (int(h) - 1) for h in holes]
    expected = [
        (
            108.0 * math.cos(math.radians(a - angles[0])),
            108.0 * math.sin(math.radians(a - angles[0])),
            0.0,
        )
        for a in angles
    ]
    frame = Frame.from_triangles(
        hole_triangle_sides_mm(RING, holes, field="f"), [100.0, 100.0, 100.0]
    )
    np.testing.assert_allclose(frame.proximal_joints_mm, expected, atol=1e-9)


def test_six_holes_are_six_joints_on_the_circle() -> None:
    holes = ["2", "4", "10", "12", "18", "20"]
    got = hole_joints_mm(RING, holes, field="f")
    for joint, hole in zip(got, holes, strict=True):
        a = math.radians(15.0 * (int(hole) - 2))
        np.testing.assert_allclose(
            joint, [108.0 * math.cos(a), 108.0 * math.sin(a), 0.0], atol=1e-12
        )


@pytest.mark.parametrize(
    ("holes", "says"),
    [
        (["1", "17", "9"], "clockwise"),
        (["1", "2", "3"], "outside"),
        (["1", "1", "9"], "its own hole"),
        (["1", "9", "99"], "no hole '99'"),
    ],
)
def test_holes_no_frame_can_use_are_refused(holes: list[str], says: str) -> None:
    with pytest.raises(InvalidInputError) as info:
        hole_triangle_sides_mm(RING, holes, field="frame.proximal_ring.holes")
    assert info.value.field == "frame.proximal_ring.holes"
    assert says in str(info.value)


def test_an_unknown_ring_is_refused_naming_those_there_are() -> None:
    catalogue = RingCatalogue("c", (RING,))
    with pytest.raises(InvalidInputError) as info:
        catalogue.ring("test 999", field="frame.distal_ring.ring")
    assert "'test 180'" in str(info.value)
