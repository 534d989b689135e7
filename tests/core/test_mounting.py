"""The mounting cases' equation groups and the measurements their errors name."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gsfixator_core import AxisTiltError, InvalidInputError, mounting_solution
from gsfixator_core.geometry.rotation import rot_matrix
from gsfixator_core.kinematics.mounting import (
    bone_offset_mm,
    corrected_position_mm,
    corrected_rotation,
    ring_in_bone_rotation,
)
from tests.core import paper


@pytest.mark.parametrize("name", ["beta_L_prox_deg", "beta_AP_prox_deg"])
def test_a_proximal_angle_beyond_the_ring_plane_is_named_as_the_proximal_angle(
    name: str,
) -> None:
    """Case 3 reads the proximal fragment axis from its own radiographic angles (eqs 48-52):
    an angle of 89.5 deg there is that proximal angle's fault, not the distal one's."""
    m = replace(paper.measurements("example3"), **{name: 89.5})
    with pytest.raises(AxisTiltError) as info:
        mounting_solution(paper.frame("example3"), m)
    assert info.value.field == name
    assert info.value.values == {name: 89.5}


@pytest.mark.parametrize("name", ["beta_L_deg", "beta_AP_deg"])
def test_a_distal_angle_beyond_the_ring_plane_is_named_as_the_distal_angle(name: str) -> None:
    m = replace(paper.measurements("example3"), **{name: -89.0})
    with pytest.raises(AxisTiltError) as info:
        mounting_solution(paper.frame("example3"), m)
    assert info.value.field == name
    assert info.value.values == {name: -89.0}


@pytest.mark.parametrize(
    ("example", "name"),
    [("example1", "b_mm"), ("example1", "e_y_mm"), ("example2", "h_0_mm"), ("example3", "h_0_mm")],
)
def test_a_measurement_the_case_needs_is_named_when_missing(example: str, name: str) -> None:
    m = replace(paper.measurements(example), **{name: None})
    with pytest.raises(InvalidInputError) as info:
        mounting_solution(paper.frame(example), m)
    assert info.value.field == name


def test_bone_offset_is_the_measured_offset_in_the_ring_axes() -> None:
    """Eqs 45-46 turn (r_x, r_y) by -delta_0: the ring turned by delta_0 carries it back."""
    rng = np.random.default_rng(45)
    for _ in range(20):
        r_x, r_y = rng.uniform(-20.0, 20.0, 2)
        delta_0 = float(rng.uniform(-np.pi, np.pi))
        offset = bone_offset_mm(r_x, r_y, delta_0)
        assert offset[2] == 0.0
        np.testing.assert_allclose(rot_matrix(0.0, 0.0, delta_0) @ offset, [r_x, r_y, 0.0])


@pytest.mark.parametrize("example", ["example2", "example3"])
def test_corrected_pose_puts_the_distal_bone_on_the_proximal_axis(example: str) -> None:
    """Eqs 33-37, 41-44: at the corrected pose the distal bone frame is the proximal one and
    the distal bone centre G1'' lies at G' + (b + c) a on the proximal axis."""
    m = mounting_solution(paper.frame(example), paper.measurements(example))
    bone_2 = m.distal_bone_rotation(m.final_rotation)
    np.testing.assert_allclose(bone_2[:, 2], m.proximal_axis, atol=1e-12)
    np.testing.assert_allclose(
        corrected_rotation(bone_2, m.ring_in_bone), m.final_rotation, atol=1e-12
    )
    np.testing.assert_allclose(
        ring_in_bone_rotation(m.distal_bone_rotation(m.initial_rotation), m.initial_rotation),
        m.ring_in_bone,
        atol=1e-12,
    )
    q = m.proximal_fragment_end_mm - m.proximal_fragment_length_mm * m.proximal_axis  # eq 12
    assert abs(q[2]) < 1e-12
    centre = m.distal_bone_centre_mm(m.final_position_mm, m.final_rotation)
    b_plus_c = m.proximal_fragment_length_mm + m.distal_fragment_length_mm
    np.testing.assert_allclose(centre, q + b_plus_c * m.proximal_axis, atol=1e-9)
    np.testing.assert_allclose(
        corrected_position_mm(
            q,
            m.proximal_fragment_length_mm,
            m.distal_fragment_length_mm,
            m.proximal_axis,
            m.final_rotation,
            m.bone_offset_mm,
        ),
        m.final_position_mm,
        atol=1e-9,
    )
