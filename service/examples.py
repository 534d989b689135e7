"""The paper's three worked examples as plan requests (``POST /v1/plans`` bodies).

The measurements are the paper's (Section 2, Examples 1-3: 100 mm equilateral rings, mounting
cases 1, 2 and 3), in millimetres and degrees as the API takes them. The documentation, the
benchmarks and the tests build their requests from here, so that the paper's data is written
down once.
"""

from __future__ import annotations

import copy
from typing import Any, Final

__all__ = [
    "CLINIC_TIBIA_REQUEST",
    "PAPER_CORRECTION",
    "PAPER_EXAMPLES",
    "PAPER_FRAME",
    "SAFE_PAPER_DEFORMITY",
    "SAFE_REQUEST",
    "clinic_tibia_request",
    "paper_example_request",
    "safe_request",
]

#: ``frame`` of every example: both rings equilateral with 100 mm sides.
PAPER_FRAME: Final[dict[str, Any]] = {
    "proximal_ring_sides_mm": [100, 100, 100],
    "distal_ring_sides_mm": [100, 100, 100],
}

_RING_OFFSETS: Final[dict[str, float]] = {
    "q_x_mm": 5,
    "q_y_mm": 6,
    "r_x_mm": 7,
    "r_y_mm": 8,
    "delta_0_deg": 60,
}

#: ``(mounting_case, measurements)`` of Examples 1, 2 and 3.
PAPER_EXAMPLES: Final[dict[int, tuple[int, dict[str, float]]]] = {
    1: (
        1,
        {
            "e_x_mm": -25.9,
            "e_y_mm": -17.0,
            "e_z_mm": 2.1,
            "b_mm": 120,
            "c_L_mm": 75.8,
            "beta_L_deg": 12.48,
            "beta_AP_deg": 19.01,
            **_RING_OFFSETS,
            "delta_Ax_deg": -3.87,
        },
    ),
    2: (
        2,
        {
            "e_x_mm": -35.8,
            "e_y_mm": 10.3,
            "e_z_mm": 10.0,
            "b_mm": 120,
            "c_L_mm": 70.5,
            "beta_L_deg": -6.75,
            "beta_AP_deg": 28.34,
            **_RING_OFFSETS,
            "delta_Ax_deg": 20,
            "h_0_mm": 200,
        },
    ),
    3: (
        3,
        {
            "e_x_mm": -66.4,
            "e_y_mm": 31.1,
            "e_z_mm": 15.8,
            "b_L_mm": 116.1,
            "c_L_mm": 70.5,
            "beta_L_deg": -6.75,
            "beta_AP_deg": 28.34,
            "beta_L_prox_deg": -10.35,
            "beta_AP_prox_deg": 15.0,
            **_RING_OFFSETS,
            "delta_Ax_deg": 20,
            "h_0_mm": 200,
        },
    ),
}


#: A ``correction`` under which every paper example plans: the paper's 10 steps, with the
#: surgeon overriding the checks the examples fail under the defaults. The examples' 100 mm rings
#: round the strut readings so coarsely that the cortex moves faster than 1 mm/day at any pace
#: (``rate_limit``), and Example 1 at 10 steps drives the ends of a 30 mm bone 3.9 mm into each
#: other (``bone_contact``). Tests that use the examples to exercise machinery (storage, auth,
#: rendering, ...) send this; the plans carry the ``*_overridden`` warnings.
PAPER_CORRECTION: Final[dict[str, Any]] = {
    "steps": 10,
    "overrides": ["rate_limit", "bone_contact"],
}

#: A realistic request that plans under the default checks: a right tibia on 170 mm rings (A1
#: anterior, mounting case 1), 10 deg varus and 15 mm short, the rings centred on the bone, a
#: 30 mm bone, 1 mm/day, no steps given (the service chooses the pace), a start date. For tests
#: that only need "a plan".
SAFE_REQUEST: Final[dict[str, Any]] = {
    "patient_ref": "safe-tibia",
    "frame": {
        "proximal_ring_sides_mm": [170, 170, 170],
        "distal_ring_sides_mm": [170, 170, 170],
    },
    "mounting_case": 1,
    "deformity": {
        "side": "right",
        "bone": "tibia",
        "a1_direction": "anterior",
        "coronal_angulation": {"deg": 10, "type": "varus"},
        "axial_translation": {"mm": 15, "type": "short"},
    },
    "measurements": {
        "b_mm": 120,
        "c_L_mm": 90,
        "q_x_mm": 0,
        "q_y_mm": 0,
        "r_x_mm": 0,
        "r_y_mm": 0,
        "delta_0_deg": 0,
        "bone_diameter_mm": 30,
    },
    "correction": {"start_date": "2026-01-05"},
}


#: ``SAFE_REQUEST``'s deformity as the paper's measurements (docs/conventions.md, "The
#: deformity in clinical terms": on a right tibia with A1 anterior, varus 10 deg is
#: ``beta_L = -10``; short 15 mm from ends overlapping 15 mm, the paper's model of it, is
#: ``e_z = -15``; the other components are zero).
SAFE_PAPER_DEFORMITY: Final[dict[str, float]] = {
    "e_x_mm": 0,
    "e_y_mm": 0,
    "e_z_mm": -15,
    "beta_L_deg": -10,
    "beta_AP_deg": 0,
    "delta_Ax_deg": 0,
}


def safe_request(
    *, patient_ref: str, paper_terms: bool = False, **correction: Any
) -> dict[str, Any]:
    """``SAFE_REQUEST`` for ``patient_ref``, its correction updated with ``correction`` (a
    fresh dict each call: callers may change it). With ``paper_terms`` the deformity is given
    as the paper's measurements (``SAFE_PAPER_DEFORMITY``) instead of in clinical terms."""
    body = copy.deepcopy(SAFE_REQUEST)
    body["patient_ref"] = patient_ref
    body["correction"].update(correction)
    if paper_terms:
        del body["deformity"]
        body["measurements"].update(SAFE_PAPER_DEFORMITY)
    return body


#: A right tibia as a clinic plans it: 170 mm rings, 10 deg varus and 15 mm short in clinical
#: terms, a 28 mm bone, a week's latency, check-ups every week and the clinic block of the
#: patient's sheet. The prescriptions shown in the documentation and their tests use it.
CLINIC_TIBIA_REQUEST: Final[dict[str, Any]] = {
    **copy.deepcopy(SAFE_REQUEST),  # its frame and deformity
    "patient_ref": "clinic-tibia",
    "measurements": {
        "b_mm": 150,
        "c_L_mm": 120,
        "q_x_mm": 0,
        "q_y_mm": 0,
        "r_x_mm": 0,
        "r_y_mm": 0,
        "delta_0_deg": 60,
        "bone_diameter_mm": 28,
    },
    "correction": {"start_date": "2027-01-04", "latency_days": 7, "checkup_every_days": 7},
    "clinic": {
        "name": "Limb Reconstruction Unit",
        "phone": "+44 20 7946 0000",
        "surgeon": "Ms A. Surgeon",
    },
}


def clinic_tibia_request(*, patient_ref: str, **changes: Any) -> dict[str, Any]:
    """``CLINIC_TIBIA_REQUEST`` for ``patient_ref``, top-level members replaced by
    ``changes`` (a fresh dict each call: callers may change it)."""
    return {**copy.deepcopy(CLINIC_TIBIA_REQUEST), "patient_ref": patient_ref, **changes}


def paper_example_request(
    number: int, *, patient_ref: str, correction: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The plan request of the paper's Example ``number`` (1, 2 or 3) for ``patient_ref``,
    with ``correction`` as given, ``PAPER_CORRECTION`` when absent (a fresh dict each call:
    callers may change it)."""
    case, measurements = PAPER_EXAMPLES[number]
    return {
        "patient_ref": patient_ref,
        "frame": copy.deepcopy(PAPER_FRAME),
        "mounting_case": case,
        "measurements": dict(measurements),
        "correction": copy.deepcopy(PAPER_CORRECTION if correction is None else correction),
    }
