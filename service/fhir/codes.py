"""The code systems, extension URLs and units of the service's FHIR form (docs/fhir.md).

Everything the two directions (``bundle_out``, ``bundle_in``) must agree on is written here
once: a code read in is the code written out.
"""

from __future__ import annotations

from typing import Final

from gsfixator_core.inputs.anatomy import CLINICAL_COMPONENTS
from service.schemas import Measurements

#: The service's own namespace for FHIR artefacts.
BASE: Final = "https://gsfixator.example/fhir/"

#: Code system of the measurements: one code per ``measurements`` field, its name without unit.
MEASUREMENT_SYSTEM: Final = BASE + "CodeSystem/measurement"
#: Code system of everything else the service names: devices, properties, activities, orders.
FIXATOR_SYSTEM: Final = BASE + "CodeSystem/fixator"
#: Code system of the clinical deformity's components (``Observation.component.code``).
DEFORMITY_SYSTEM: Final = BASE + "CodeSystem/deformity"
#: Code system of the words of the clinical deformity (side, bone, where A1 points).
DEFORMITY_TERM_SYSTEM: Final = BASE + "CodeSystem/deformity-term"
#: Code system of the plan's figures (uncertainty, mounting consistency, check-ups).
FIGURE_SYSTEM: Final = BASE + "CodeSystem/plan-figure"
#: Code system of the mounting cases ``1``, ``2``, ``3`` (paper Section 2.1-2.3).
MOUNTING_CASE_SYSTEM: Final = BASE + "CodeSystem/mounting-case"

#: Identifier system of the service's API keys (the Provenance agent that asked for a plan).
API_KEY_SYSTEM: Final = BASE + "api-key"
#: Identifier system of UUIDs (RFC 3986 URIs ``urn:uuid:...``): plan ids.
URI_SYSTEM: Final = "urn:ietf:rfc:3986"

UCUM: Final = "http://unitsofmeasure.org"
MM: Final = "mm"
DEG: Final = "deg"
MM_PER_DAY: Final = "mm/d"
DIMENSIONLESS: Final = "1"

#: Extension on ServiceRequest: the correction options besides ``start_date``.
EXT_CORRECTION: Final = BASE + "StructureDefinition/correction-options"
#: Extension on ServiceRequest: the standard deviation of one measurement's error (repeated).
EXT_MEASUREMENT_SD: Final = BASE + "StructureDefinition/measurement-sd"
#: Extension on Organization (the clinic): one "stop and call the clinic if" line (repeated).
EXT_CALL_IF: Final = BASE + "StructureDefinition/call-if"
#: Extension on CarePlan: one check the surgeon overrode (repeated, ``valueCode``).
EXT_OVERRIDE: Final = BASE + "StructureDefinition/override"
#: Extension on a CarePlan activity detail: step, day, slot, six readings and six sizes.
EXT_STRUT_SETTING: Final = BASE + "StructureDefinition/strut-setting"
#: Extension on a CarePlan activity detail: one strut exchange.
EXT_STRUT_CHANGE: Final = BASE + "StructureDefinition/strut-change"
#: Extension on CarePlan: the plan's revision number (1 for a first plan).
EXT_REVISION: Final = BASE + "StructureDefinition/plan-revision"
#: Extension on a Provenance entity: SHA-256 (64 lowercase hex digits) of the stored plan.
EXT_DOCUMENT_SHA256: Final = BASE + "StructureDefinition/document-sha256"

#: Sub-extensions of :data:`EXT_CORRECTION` (the ``correction`` fields of a plan request).
SUB_STEPS: Final = "steps"
SUB_PER_DAY: Final = "adjustments_per_day"
SUB_MAX_RATE: Final = "max_rate"
SUB_TRAJECTORY: Final = "trajectory"
SUB_STRUCTURE: Final = "structure_at_risk"
SUB_OVERRIDE: Final = "override"
SUB_LATENCY: Final = "latency_days"
SUB_CHECKUP_EVERY: Final = "checkup_every_days"
SUB_TRIALS: Final = "uncertainty_trials"
#: Sub-extensions of one :data:`EXT_MEASUREMENT_SD`.
SUB_MEASUREMENT: Final = "measurement"
SUB_SD: Final = "sd"
#: Sub-extensions of one :data:`SUB_STRUCTURE`.
SUB_NAME: Final = "name"
SUB_POSITION: Final = ("x", "y", "z")

# Codes of FIXATOR_SYSTEM.
MOUNTING_CASE: Final = "mounting_case"
CORRECTION_PLAN: Final = "correction_plan"
FRAME: Final = "hexapod_frame"
PROXIMAL_RING: Final = "proximal_ring"
DISTAL_RING: Final = "distal_ring"
STRUT: Final = "strut"
SOFTWARE: Final = "software"
RING_SIDES: Final = "ring_sides"
JOINTS: Final = tuple(f"joint_{k}" for k in range(1, 7))
STRUT_NUMBER: Final = "strut_number"
STRUT_SIZE: Final = "strut_size"
MIN_LENGTH: Final = "min_length"
MAX_LENGTH: Final = "max_length"
READING_OFFSET: Final = "reading_offset"
GRADUATION: Final = "graduation"
COLOUR: Final = "colour"
FRAME_MOUNTING: Final = "frame_mounting"
STRUT_ADJUSTMENT: Final = "strut_adjustment"
STRUT_CHANGE: Final = "strut_change"
DEFORMITY: Final = "deformity"
FRAME_STATE: Final = "frame_state"
CLINIC: Final = "clinic"
UNCERTAINTY_SD: Final = "uncertainty_sd"
RESIDUAL_DISTANCE: Final = "residual_distance"
RESIDUAL_ANGLE: Final = "residual_angle"
PAPER_MEASUREMENTS: Final = "paper_measurements"
MOUNTING_CONSISTENCY: Final = "mounting_consistency"
CHECKUP: Final = "checkup"
#: Observations ``plan_bundle`` adds from the plan; read over on input (they are not asked for).
PLAN_FIGURES: Final = frozenset(
    {
        UNCERTAINTY_SD,
        RESIDUAL_DISTANCE,
        RESIDUAL_ANGLE,
        PAPER_MEASUREMENTS,
        MOUNTING_CONSISTENCY,
        CHECKUP,
    }
)

#: Components of the frame_state and check-up Observations: strut k's reading (mm) and size.
READINGS: Final = tuple(f"reading_{k}" for k in range(1, 7))
SIZES: Final = tuple(f"size_{k}" for k in range(1, 7))

#: Display of each FIXATOR_SYSTEM code.
FIXATOR_DISPLAY: Final[dict[str, str]] = {
    MOUNTING_CASE: "Mounting case of the fragments on the rings",
    CORRECTION_PLAN: "Hexapod fixator correction plan",
    FRAME: "Hexapod (Gough-Stewart) external fixator",
    PROXIMAL_RING: "Proximal ring",
    DISTAL_RING: "Distal ring",
    STRUT: "Strut",
    SOFTWARE: "Planning software",
    RING_SIDES: "Sides of the joint triangle",
    **{code: f"Joint of strut {k}" for k, code in enumerate(JOINTS, start=1)},
    STRUT_NUMBER: "Strut number",
    STRUT_SIZE: "Strut size",
    MIN_LENGTH: "Shortest joint-to-joint length",
    MAX_LENGTH: "Longest joint-to-joint length",
    READING_OFFSET: "Length minus scale reading",
    GRADUATION: "Scale division",
    COLOUR: "Colour code",
    FRAME_MOUNTING: "Strut settings at mounting",
    STRUT_ADJUSTMENT: "Strut adjustment",
    STRUT_CHANGE: "Strut exchange",
    DEFORMITY: "Deformity of the distal fragment, clinical terms",
    FRAME_STATE: "Strut sizes and readings read off the frame after mounting",
    CLINIC: "Clinic that follows the patient",
    UNCERTAINTY_SD: "Standard deviations of the measurement errors the plan assumed",
    RESIDUAL_DISTANCE: "Distance between the fragment ends after the correction (Monte Carlo)",
    RESIDUAL_ANGLE: "Angle left between the fragments after the correction (Monte Carlo)",
    PAPER_MEASUREMENTS: "Deformity measurements the plan used, paper's symbols",
    MOUNTING_CONSISTENCY: "Strut readings at mounting against the radiographs",
    CHECKUP: "Check-up: strut readings found against the plan",
    **{code: f"Scale reading of strut {k}" for k, code in enumerate(READINGS, start=1)},
    **{code: f"Size of strut {k}" for k, code in enumerate(SIZES, start=1)},
}

#: Components of the ``deformity`` Observation: ``code -> (Deformity field, type word, unit)``.
#: The code is the type word of the component (``varus`` 10 deg is coronal_angulation 10 varus).
#: An angulation's word is its code alone (``varus``), as are ``short`` and ``long``; a rotation's
#: and a translation's carry the kind (``internal_rotation``, ``medial_translation``).
DEFORMITY_COMPONENTS: Final[dict[str, tuple[str, str, str]]] = {
    (
        word
        if c.part.endswith("_angulation") or c.part == "axial_translation"
        else f"{word}_{c.part.rsplit('_', 1)[1]}"
    ): (c.part, word, DEG if c.unit == "deg" else MM)
    for c in CLINICAL_COMPONENTS
    for word in (c.positive, c.negative)
}
#: Components of the ``deformity`` Observation holding a word (``valueCodeableConcept`` of
#: :data:`DEFORMITY_TERM_SYSTEM`), and the words each takes.
DEFORMITY_WORDS: Final[dict[str, tuple[str, ...]]] = {
    "side": ("left", "right"),
    "bone": ("tibia", "femur", "humerus", "radius", "ulna", "other"),
    "a1_direction": ("anterior", "posterior", "medial", "lateral"),
}
#: The component of the A1 angle (``valueQuantity`` deg).
A1_ANGLE: Final = "a1_angle"


#: Codes of :data:`FIGURE_SYSTEM`: components of the plan's figure Observations, and display.
FIGURE_DISPLAY: Final[dict[str, str]] = {
    "p50": "Median",
    "p95": "95th percentile",
    "trials": "Monte Carlo trials drawn",
    "failed_trials": "Monte Carlo trials left out (no pose found)",
    "largest": "One of the three largest shares, largest first",
    "distance": "Distance at the distal fragment end",
    "angle": "Angle between the two distal ring orientations",
    "day": "Day of the plan",
    "step": "Step of the plan",
    "off_plan_strut": "A strut more than one graduation off the plan",
}

#: Display of each mounting case (paper Section 2).
MOUNTING_CASE_DISPLAY: Final[dict[int, str]] = {
    1: "Both fragments perpendicular to their rings",
    2: "Proximal fragment perpendicular, distal oblique, rings parallel at mounting",
    3: "Both fragments oblique",
}

#: Display of each measurement code (the paper's symbols, Section 2).
_MEASUREMENT_DISPLAY: Final[dict[str, str]] = {
    "e_x": "Translation of the distal fragment end along x (AP radiograph)",
    "e_y": "Translation of the distal fragment end along y (lateral radiograph)",
    "e_z": "Translation of the distal fragment end along z",
    "b": "Proximal fragment length",
    "b_L": "Projected proximal fragment length, lateral radiograph",
    "c_L": "Projected distal fragment length, lateral radiograph",
    "beta_L": "Distal fragment tilt, lateral radiograph",
    "beta_AP": "Distal fragment tilt, AP radiograph",
    "beta_L_prox": "Proximal fragment tilt, lateral radiograph",
    "beta_AP_prox": "Proximal fragment tilt, AP radiograph",
    "q_x": "Proximal fragment centre offset along x, axial view",
    "q_y": "Proximal fragment centre offset along y, axial view",
    "r_x": "Distal fragment axis offset along x, axial view",
    "r_y": "Distal fragment axis offset along y, axial view",
    "delta_0": "Distal ring rotation about z at mounting",
    "delta_Ax": "Axial rotation of the distal fragment, clinical examination",
    "h_0": "Distal ring height above the proximal ring at mounting",
}


def _measurement_codes() -> dict[str, tuple[str, str]]:
    codes: dict[str, tuple[str, str]] = {}
    for name in Measurements.model_fields:
        stem, _, unit = name.rpartition("_")
        if unit not in (MM, DEG):  # a new field without a unit suffix: a bug to see at import
            raise RuntimeError(f"measurement field {name} has no _mm or _deg suffix")
        codes[stem] = (name, unit)
    return codes


#: ``code -> (measurements field, UCUM unit)``, e.g. ``"beta_L" -> ("beta_L_deg", "deg")``.
MEASUREMENT_CODES: Final[dict[str, tuple[str, str]]] = _measurement_codes()
#: ``measurements field -> code``.
MEASUREMENT_FIELDS: Final[dict[str, str]] = {
    field: code for code, (field, _) in MEASUREMENT_CODES.items()
}


def measurement_display(code: str) -> str:
    """The display of a measurement code."""
    return _MEASUREMENT_DISPLAY.get(code, code)
