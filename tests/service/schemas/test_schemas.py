"""Which measurements each mounting case requires, as a property over every case and field."""

from __future__ import annotations

from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from service.problems import field_pointer, json_pointer, validation_problem
from service.schemas import REQUIRED, Measurements, PlanRequest
from tests.service.fakes import example_request

_VALUES: dict[str, float] = {
    "e_x_mm": -25.9,
    "e_y_mm": -17.0,
    "e_z_mm": 2.1,
    "b_mm": 120.0,
    "b_L_mm": 116.1,
    "c_L_mm": 75.8,
    "beta_L_deg": 12.48,
    "beta_AP_deg": 19.01,
    "beta_L_prox_deg": -10.35,
    "beta_AP_prox_deg": 15.0,
    "q_x_mm": 5.0,
    "q_y_mm": 6.0,
    "r_x_mm": 7.0,
    "r_y_mm": 8.0,
    "delta_0_deg": 60.0,
    "delta_Ax_deg": -3.87,
    "h_0_mm": 200.0,
}


def request_for(case: int, names: set[str]) -> dict[str, Any]:
    return example_request(
        mounting_case=case, measurements={name: _VALUES[name] for name in sorted(names)}
    )


def pointers_of(request: dict[str, Any]) -> list[str]:
    try:
        PlanRequest.model_validate(request)
    except ValidationError as exc:
        errors = [{**e, "loc": ("body", *e["loc"])} for e in exc.errors()]
        return [entry["pointer"] for entry in validation_problem(errors)["errors"]]
    return []


def test_the_table_covers_every_measurement() -> None:
    # b_L_mm: case 3's alternative to b_mm; bone_diameter_mm: optional in every case;
    # bone_end_gap_mm: optional with the deformity in clinical terms only
    used = set().union(*REQUIRED.values()) | {"b_L_mm", "bone_diameter_mm", "bone_end_gap_mm"}
    assert used == set(Measurements.model_fields)


@pytest.mark.parametrize("case", [1, 2, 3])
def test_the_bone_diameter_is_optional_in_every_case(case: int) -> None:
    names = set(REQUIRED[case]) | ({"b_L_mm"} if case == 3 else set())
    with_diameter = request_for(case, names)
    with_diameter["measurements"]["bone_diameter_mm"] = 30.0
    assert pointers_of(with_diameter) == []
    assert pointers_of(request_for(case, names)) == []


@pytest.mark.parametrize("case", [1, 2, 3])
def test_exactly_the_required_fields_validate(case: int) -> None:
    assert (
        pointers_of(request_for(case, set(REQUIRED[case]) | ({"b_L_mm"} if case == 3 else set())))
        == []
    )


@settings(max_examples=150, deadline=None)
@given(case=st.sampled_from([1, 2, 3]), data=st.data())
def test_each_missing_or_unused_field_is_named_and_nothing_else(case: int, data: Any) -> None:
    required = set(REQUIRED[case]) | ({"b_L_mm"} if case == 3 else set())
    removed = data.draw(st.sets(st.sampled_from(sorted(required))))
    unused = set(_VALUES) - required - ({"b_mm"} if case == 3 else set())
    added = data.draw(st.sets(st.sampled_from(sorted(unused)))) if unused else set()
    found = pointers_of(request_for(case, (required - removed) | added))
    assert sorted(found) == sorted(f"/measurements/{name}" for name in removed | added)


def test_case_3_refuses_both_b_and_b_L() -> None:
    names = set(REQUIRED[3]) | {"b_L_mm", "b_mm"}
    assert pointers_of(request_for(3, names)) == ["/measurements/b_mm"]


def test_case_3_accepts_b_instead_of_b_L() -> None:
    assert pointers_of(request_for(3, set(REQUIRED[3]) | {"b_mm"})) == []


def test_json_pointers_escape_per_rfc_6901() -> None:
    assert json_pointer(["a/b", "m~n", 0]) == "/a~1b/m~0n/0"
    assert json_pointer([]) == ""
    assert field_pointer("measurements.beta_L_deg") == "/measurements/beta_L_deg"


def test_patient_ref_must_be_printable_without_surrounding_blanks() -> None:
    # U+0085 (a C1 control) is a blank to Python's re and not to the schema's ECMA-262: refused
    # anywhere, as every control character is, so schema and service agree
    for bad in ("", " MRN", "MRN ", "MR\nN", "x" * 129, "\x85MRN", "MR\x85N", "MRN\x9f"):
        assert pointers_of(example_request(patient_ref=bad)) == ["/patient_ref"], bad
    assert pointers_of(example_request(patient_ref="Müller, Anna 7")) == []
