"""What the surgeon measures: the radiographic and clinical measurements of a mounting
(Figure 1; Appendix D), and which of them each mounting case uses.

:func:`case_values` checks a :class:`Measurements` for the case it names and gives the values that
case's inverse kinematics uses, keyed by the field names: the one input of
:func:`gsfixator_core.kinematics.mounting.mounting_geometry`, for the single plan and for the
perturbed measurements of :mod:`gsfixator_core.uncertainty` alike. Errors name the measurement as
:class:`Measurements` spells it (``b_mm``, ``beta_L_prox_deg``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gsfixator_core.errors import InvalidInputError
from gsfixator_core.geometry.rotation import FloatArray
from gsfixator_core.inputs.radiographs import fragment_axis

__all__ = [
    "Measurements",
    "case_values",
]


@dataclass(frozen=True)
class Measurements:
    """Radiographic and clinical measurements (Figure 1; Appendix D), mm and deg.

    Attributes
    ----------
    mounting_case : int
        1 (both fragments perpendicular to their rings, Section 2.1), 2 (distal fragment
        oblique to a ring mounted parallel, Section 2.2) or 3 (both fragments oblique,
        Section 2.3).
    c_L_mm : float
        ``c_L``, distal fragment length projected on the lateral view.
    beta_L_deg, beta_AP_deg : float
        ``beta_L, beta_AP``, distal fragment axis angle to z on the lateral / AP view.
    q_x_mm, q_y_mm : float
        ``q_x, q_y``, proximal bone centre ``G'`` from the proximal ring centre ``G``.
    r_x_mm, r_y_mm : float
        ``r_x, r_y``, distal bone centre ``G1''`` from the distal ring centre ``G1``, along
        the fixed x, y axes, as seen at mounting.
    delta_0_deg : float
        ``delta_0``, rotation of the distal ring relative to the proximal ring about z.
    delta_Ax_deg : float
        ``delta_Ax``, axial-view rotation of the distal fragment relative to the proximal.
    e_x_mm, e_y_mm, e_z_mm : float or None
        ``e_x, e_y, e_z``, fracture opening ``KG1'`` (eq 13). Required in case 1; in cases 2
        and 3 a consistency check only (docs/paper-readings.md, reading 14).
    b_mm : float or None
        ``b``, proximal fragment length (cases 1, 2; case 3 if ``b_L_mm`` is not given).
    b_L_mm : float or None
        ``b_L``, proximal fragment length on the lateral view (case 3, docs/paper-readings.md,
        reading 8).
    h_0_mm : float or None
        ``h_0``, height of the distal ring plane above the proximal at mounting (cases 2, 3).
    beta_L_prox_deg, beta_AP_prox_deg : float or None
        ``beta'_L, beta'_AP``, proximal fragment axis angles (case 3, eqs 48-52).
    bone_diameter_mm : float or None
        Diameter of the bone at the level of the fracture or osteotomy, mm: the size of the
        fragment end discs and of the cortex whose speed is limited (not in the paper);
        ``None`` assumes ``ASSUMED_BONE_DIAMETER_MM`` with a warning.
    final_gap_mm : float
        The gap to leave between the bone ends at the end of the correction, along the
        proximal fragment axis, mm (not in the paper, whose correction closes the opening:
        0). A lengthening from ends touching at mounting ends with the ends this far apart;
        negative presses them into each other (refused as bone contact).
    hinge_mm : tuple of 3 float or None
        Where the correction turns (not in the paper): the hinge ``H - K`` from the
        proximal fragment end, in ``Gxyz``, mm; the fragment end faces are then the one
        osteotomy cut (:func:`gsfixator_core.kinematics.mounting.hinged_correction`). ``None`` keeps
        the paper's model: the correction turns about the distal fragment end, each end
        face square to its fragment's axis.
    """

    mounting_case: int
    c_L_mm: float
    beta_L_deg: float
    beta_AP_deg: float
    q_x_mm: float
    q_y_mm: float
    r_x_mm: float
    r_y_mm: float
    delta_0_deg: float
    delta_Ax_deg: float
    e_x_mm: float | None = None
    e_y_mm: float | None = None
    e_z_mm: float | None = None
    b_mm: float | None = None
    b_L_mm: float | None = None
    h_0_mm: float | None = None
    beta_L_prox_deg: float | None = None
    beta_AP_prox_deg: float | None = None
    bone_diameter_mm: float | None = None
    final_gap_mm: float = 0.0
    hinge_mm: tuple[float, float, float] | None = None

    @property
    def measured_opening_mm(self) -> FloatArray | None:
        """``(e_x, e_y, e_z)`` if all three were measured, else ``None``."""
        if self.e_x_mm is None or self.e_y_mm is None or self.e_z_mm is None:
            return None
        return np.array([self.e_x_mm, self.e_y_mm, self.e_z_mm], dtype=np.float64)


def _positive(value: float | None, name: str, case: int) -> float:
    """A length measurement the case needs, checked positive and finite."""
    if value is None:
        raise InvalidInputError(f"mounting case {case} needs {name}", field=name)
    if not np.isfinite(value) or value <= 0:
        raise InvalidInputError(
            f"{name} is a length and must be positive, got {value}",
            field=name,
            values={name: float(value)},
        )
    return float(value)


def _angle(value: float | None, name: str, case: int) -> float:
    """An angle measurement the case needs."""
    if value is None:
        raise InvalidInputError(f"mounting case {case} needs {name}", field=name)
    return float(value)


def case_values(m: Measurements) -> dict[str, float]:
    """The measurements the mounting case of ``m`` uses, checked, by field name (mm, deg).

    Every case uses ``c_L_mm``, ``beta_L_deg``, ``beta_AP_deg``, ``q_x_mm``, ``q_y_mm``, ``r_x_mm``,
    ``r_y_mm``, ``delta_0_deg`` and ``delta_Ax_deg``; case 1 adds ``b_mm`` and the opening
    ``e_x_mm``, ``e_y_mm``, ``e_z_mm`` (eq 13); case 2 ``b_mm`` and ``h_0_mm``; case 3 ``h_0_mm``,
    ``beta_L_prox_deg``, ``beta_AP_prox_deg`` and ``b_L_mm`` (or ``b_mm`` when ``b_L_mm`` is not
    given, docs/paper-readings.md, reading 8). The opening of cases 2 and 3 is a consistency check,
    not an input (docs/paper-readings.md, reading 14), and the bone diameter no input of the
    kinematics: neither is among the values.

    Raises
    ------
    InvalidInputError
        A measurement the case needs is missing or physically impossible; the error names
        it.
    AxisTiltError
        A fragment axis at or beyond 89 deg from z; the error names the angle (the proximal
        angles as ``beta_L_prox_deg``, ``beta_AP_prox_deg``).
    """
    case = m.mounting_case
    if case not in (1, 2, 3):
        raise InvalidInputError(
            f"mounting case must be 1, 2 or 3, got {case}", field="mounting_case"
        )
    out = {
        "c_L_mm": _positive(m.c_L_mm, "c_L_mm", case),
        "beta_L_deg": float(m.beta_L_deg),
        "beta_AP_deg": float(m.beta_AP_deg),
        "q_x_mm": float(m.q_x_mm),
        "q_y_mm": float(m.q_y_mm),
        "r_x_mm": float(m.r_x_mm),
        "r_y_mm": float(m.r_y_mm),
        "delta_0_deg": _angle(m.delta_0_deg, "delta_0_deg", case),
        "delta_Ax_deg": _angle(m.delta_Ax_deg, "delta_Ax_deg", case),
    }
    fragment_axis(out["beta_L_deg"], out["beta_AP_deg"])  # refuses an axis past the ring plane
    if case == 1:
        out["b_mm"] = _positive(m.b_mm, "b_mm", case)
        opening = m.measured_opening_mm
        if opening is None:
            missing = next(n for n in ("e_x_mm", "e_y_mm", "e_z_mm") if getattr(m, n) is None)
            raise InvalidInputError(
                "mounting case 1 needs the fracture opening e_x, e_y, e_z", field=missing
            )
        out.update(e_x_mm=float(opening[0]), e_y_mm=float(opening[1]), e_z_mm=float(opening[2]))
        return out
    out["h_0_mm"] = _positive(m.h_0_mm, "h_0_mm", case)
    if case == 2:
        out["b_mm"] = _positive(m.b_mm, "b_mm", case)
        return out
    out["beta_L_prox_deg"] = _angle(m.beta_L_prox_deg, "beta_L_prox_deg", case)
    out["beta_AP_prox_deg"] = _angle(m.beta_AP_prox_deg, "beta_AP_prox_deg", case)
    fragment_axis(
        out["beta_L_prox_deg"],
        out["beta_AP_prox_deg"],
        names=("beta_L_prox_deg", "beta_AP_prox_deg"),
    )  # eqs 48-52
    if m.b_L_mm is not None:
        out["b_L_mm"] = _positive(m.b_L_mm, "b_L_mm", case)
    else:
        out["b_mm"] = _positive(m.b_mm, "b_mm", case)
    return out
