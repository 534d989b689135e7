"""Inverse kinematics of the three mounting cases (Sections 2.1-2.3).

From the radiographic and clinical measurements, the distal ring pose at mounting ("initial",
configuration 1) and at the corrected position ("final", configuration 2), the strut lengths
at both (eq 29), and the bone geometry that the motion (Section 3) needs to follow the distal
fragment end. All lengths mm, angles as named. The readings of the ambiguous formulas are
those of docs/paper-readings.md; each is cited where it is used.

Frames: ``Gxyz`` is the proximal ring frame; the distal ring frame ``G1uvw`` has rotation
``A`` (``[e_u e_v e_w]``, eq 6); the distal bone frame ``G1''u'v'w'`` has its origin where the
distal fragment axis meets the distal ring plane and ``w'`` along that axis, pointing from the
fracture towards the distal ring. ``ring_in_bone`` is ``[A^{G1uvw}_{G1''u'v'w'}]`` (eq 33),
fixed for the whole correction (eq 36).

Each group of the paper's equations is one function below, broadcast over any leading axes
(a scalar measurement has shape ``()``, a batch of them ``(N,)``); :func:`mounting_geometry`
applies them case by case to values of either shape, and :func:`mounting_solution` is that
for one checked set of :class:`Measurements`. The batch is what
:mod:`gsfixator_core.uncertainty` perturbs: one implementation of the equations serves both.
Errors name the measurement they concern as :class:`Measurements` spells it (``b_mm``,
``beta_L_prox_deg``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from gsfixator_core.errors import InvalidInputError
from gsfixator_core.geometry.frame import Frame
from gsfixator_core.geometry.products import matrix_products, matrix_vector_products
from gsfixator_core.geometry.rotation import FloatArray, rot_z, rotation_from_axis
from gsfixator_core.inputs.measurements import Measurements, case_values
from gsfixator_core.inputs.radiographs import fragment_axis, fragment_length_mm

__all__ = [
    "ASSUMED_BONE_DIAMETER_MM",
    "Measurements",
    "Mounting",
    "MountingGeometry",
    "bone_offset_mm",
    "case_1_corrected_pose",
    "case_1_mounting_pose",
    "corrected_position_mm",
    "corrected_rotation",
    "mounting_geometry",
    "mounting_solution",
    "parallel_mounting_pose",
    "hinged_correction",
    "proximal_fragment_end_mm",
    "ring_in_bone_rotation",
]

#: Bone diameter at the fracture assumed when none is measured, mm (an adult tibial shaft).
ASSUMED_BONE_DIAMETER_MM = 30.0

#: ``k``, the unit normal of the proximal ring: the proximal fragment axis in cases 1 and 2.
_K = np.array([0.0, 0.0, 1.0])


def _vector(x: ArrayLike, y: ArrayLike, z: ArrayLike) -> FloatArray:
    """Components stacked into vectors, broadcast, shape (..., 3)."""
    parts = np.broadcast_arrays(*(np.asarray(c, dtype=np.float64) for c in (x, y, z)))
    return np.stack(parts, axis=-1)


def _apply(rotation: FloatArray, vector: FloatArray) -> FloatArray:
    """``R v`` of rotations (..., 3, 3) and vectors (..., 3), broadcast, shape (..., 3)."""
    return matrix_vector_products(rotation, vector)


@dataclass(frozen=True, eq=False)
class Mounting:
    """The inverse-kinematics solution of a mounting case.

    Attributes
    ----------
    initial_position_mm, final_position_mm : ndarray, shape (3,)
        ``GG1`` at mounting and at the corrected position, mm.
    initial_rotation, final_rotation : ndarray, shape (3, 3)
        ``[A]_1`` and ``[A]_2``.
    initial_lengths_mm, final_lengths_mm : ndarray, shape (6,)
        ``L1..L6`` and ``L1s..L6s`` (eq 29), mm.
    proximal_fragment_length_mm : float
        ``b``, mm.
    distal_fragment_length_mm : float
        ``c`` (eq 10), mm.
    bone_offset_mm : ndarray, shape (3,)
        ``(r_u, r_v, 0)``, ``G1G1''`` in the distal ring frame (eqs 45-46), mm.
    ring_in_bone : ndarray, shape (3, 3)
        ``[A^{G1uvw}_{G1''u'v'w'}]`` (eq 33).
    proximal_fragment_end_mm : ndarray, shape (3,)
        ``K`` in ``Gxyz`` (eq 12; docs/paper-readings.md, reading 9), mm.
    proximal_axis : ndarray, shape (3,)
        Unit vector of the proximal fragment axis: ``k`` (cases 1, 2) or ``e_z'`` (case 3).
    distal_axis_initial : ndarray, shape (3,)
        Unit vector of the distal fragment axis at mounting (eq 5).
    distal_face_normal : ndarray, shape (3,)
        The normal of the distal fragment's end face in the distal bone frame ``u'v'w'``:
        ``w'`` (the paper's fragment ends, each face square to its axis), or, where the
        correction hinges (``Measurements.hinge_mm``), the proximal fragment axis at
        mounting (one osteotomy cut: the two faces lie on each other at mounting).
    hinge_local_mm : ndarray, shape (3,)
        Where the correction turns, from the distal fragment end ``G1'`` in the distal bone
        frame, mm: zero (the paper's, about ``G1'``), or ``B_0^T (H - G1'_0)``.
    ends_as_cut : bool
        The bone ends are as the osteotomy left them (a hinge was given): an overlap of
        them is real wherever it is, not only where it is worse than at mounting.
    """

    mounting_case: int
    initial_position_mm: FloatArray
    initial_rotation: FloatArray
    final_position_mm: FloatArray
    final_rotation: FloatArray
    initial_lengths_mm: FloatArray
    final_lengths_mm: FloatArray
    proximal_fragment_length_mm: float
    distal_fragment_length_mm: float
    bone_offset_mm: FloatArray
    ring_in_bone: FloatArray
    proximal_fragment_end_mm: FloatArray
    proximal_axis: FloatArray
    distal_axis_initial: FloatArray
    distal_face_normal: FloatArray = field(default_factory=lambda: _K.copy())
    hinge_local_mm: FloatArray = field(default_factory=lambda: np.zeros(3))
    ends_as_cut: bool = False

    @property
    def proximal_bone_rotation(self) -> FloatArray:
        """``[e_x' e_y' e_z']``, the proximal bone frame in ``Gxyz`` (eqs 47, 53-55): the
        identity in cases 1 and 2, shape (3, 3)."""
        return rotation_from_axis(self.proximal_axis, 0.0)

    def distal_bone_rotation(self, rotation: FloatArray) -> FloatArray:
        """``[A^{G1''u'v'w'}_{Gxyz}]_i = [A]_i [A^{G1uvw}_{G1''u'v'w'}]^T`` (eq 74), (..., 3, 3)."""
        return matrix_products(rotation, self.ring_in_bone.T)

    def distal_bone_centre_mm(self, position_mm: FloatArray, rotation: FloatArray) -> FloatArray:
        """``GG1'' = GG1 + r_u e_u + r_v e_v`` (eqs 70-71), shape (..., 3), mm."""
        return np.asarray(position_mm) + matrix_vector_products(rotation, self.bone_offset_mm)

    def distal_fragment_end_mm(self, position_mm: FloatArray, rotation: FloatArray) -> FloatArray:
        """``GG1' = GG1 + G1G1'' - c e_w'`` (eqs 69-73; docs/paper-readings.md, reading 12), shape
        (..., 3), mm."""
        axis = self.distal_bone_rotation(rotation)[..., :, 2]
        return (
            self.distal_bone_centre_mm(position_mm, rotation)
            - self.distal_fragment_length_mm * axis
        )

    def fracture_opening_mm(self, position_mm: FloatArray, rotation: FloatArray) -> FloatArray:
        """``KG1' = GG1' - GK`` (eq 11 rearranged), shape (..., 3), mm."""
        return self.distal_fragment_end_mm(position_mm, rotation) - self.proximal_fragment_end_mm


def bone_offset_mm(r_x_mm: ArrayLike, r_y_mm: ArrayLike, delta_0_rad: ArrayLike) -> FloatArray:
    """``G1G1''`` in the distal ring's own axes, ``(r_u, r_v, 0)``, eqs 45-46, mm.

    ``r_u = r_x cos delta_0 + r_y sin delta_0`` (eq 45), ``r_v = -r_x sin delta_0 + r_y cos
    delta_0`` (eq 46): the offsets ``(r_x, r_y)`` seen along the fixed axes with the rings
    parallel, turned into the ring's axes (docs/paper-readings.md, reading 4).

    Parameters
    ----------
    r_x_mm, r_y_mm : float or array_like, shape (...)
        ``r_x, r_y``, mm.
    delta_0_rad : float or array_like, shape (...)
        ``delta_0``, rad.

    Returns
    -------
    ndarray, shape (..., 3)
    """
    c, s = np.cos(delta_0_rad), np.sin(delta_0_rad)
    r_u = np.asarray(r_x_mm) * c + np.asarray(r_y_mm) * s
    r_v = -np.asarray(r_x_mm) * s + np.asarray(r_y_mm) * c
    return _vector(r_u, r_v, 0.0)


def proximal_fragment_end_mm(q_mm: ArrayLike, b_mm: ArrayLike, axis: ArrayLike) -> FloatArray:
    """``GK``, the proximal fragment end, eq 12 (docs/paper-readings.md, reading 9), shape (..., 3),
    mm.

    ``GK = G' + b a`` with ``G' = (q_x, q_y, 0)`` and ``a`` the proximal fragment axis:
    ``k`` in cases 1 and 2 (eq 12, ``GK = q_x i + q_y j + b k``), ``e_z'`` in case 3.

    Parameters
    ----------
    q_mm : array_like, shape (..., 3)
        ``(q_x, q_y, 0)``, mm.
    b_mm : float or array_like, shape (...)
        ``b``, mm.
    axis : array_like, shape (..., 3)
        Unit vector of the proximal fragment axis.
    """
    out: FloatArray = np.asarray(q_mm) + np.asarray(b_mm)[..., None] * np.asarray(axis)
    return out


def case_1_mounting_pose(
    distal_bone_rotation: FloatArray,
    delta_0_rad: ArrayLike,
    proximal_end_mm: FloatArray,
    opening_mm: FloatArray,
    c_mm: ArrayLike,
    distal_axis: FloatArray,
    offset_mm: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Mounting pose of case 1, eqs 7-9 and 11-15 (docs/paper-readings.md, readings 3 and 4),
    broadcast.

    The ring is the distal bone frame turned by ``delta_0`` about its own normal,
    ``[A]_1 = rot(gamma, eta, delta_Ax) Rz(delta_0)`` (docs/paper-readings.md, reading 3, in
    place of eq 8's ``alpha = delta_0 - delta_Ax``), and its centre follows from eq 11,
    ``GG1 = GK + KG1' + G1'G1'' - G1G1''`` with ``KG1' = e`` (eq 13), ``G1'G1'' = c e_w``
    (eq 15) and ``G1G1'' = [A]_1 (r_u, r_v, 0)``, in the tilted ring plane
    (docs/paper-readings.md, reading 4, in place of eq 14).

    Parameters
    ----------
    distal_bone_rotation : ndarray, shape (..., 3, 3)
        ``rot(gamma, eta, delta_Ax)`` from the distal axis (eqs 8-9).
    delta_0_rad : float or array_like, shape (...)
        ``delta_0``, rad.
    proximal_end_mm : ndarray, shape (..., 3)
        ``GK`` (eq 12), mm.
    opening_mm : ndarray, shape (..., 3)
        ``(e_x, e_y, e_z)``, mm.
    c_mm : float or array_like, shape (...)
        ``c`` (eq 10), mm.
    distal_axis : ndarray, shape (..., 3)
        ``e_w`` (eq 5).
    offset_mm : ndarray, shape (..., 3)
        ``(r_u, r_v, 0)`` (eqs 45-46), mm.

    Returns
    -------
    (position_mm (..., 3), rotation (..., 3, 3))
    """
    rotation = matrix_products(distal_bone_rotation, rot_z(delta_0_rad))
    position: FloatArray = (
        proximal_end_mm
        + opening_mm
        + np.asarray(c_mm)[..., None] * distal_axis
        - _apply(rotation, offset_mm)
    )
    return position, rotation


def case_1_corrected_pose(
    q_mm: FloatArray,
    r_x_mm: ArrayLike,
    r_y_mm: ArrayLike,
    b_mm: ArrayLike,
    c_mm: ArrayLike,
    delta_0_rad: ArrayLike,
    gap_mm: ArrayLike = 0.0,
) -> tuple[FloatArray, FloatArray]:
    """Corrected pose of case 1, eqs 30-32: the rings parallel, turned by ``delta_0``,
    broadcast.

    ``GG1 = (q_x - r_x, q_y - r_y, b + c)`` and ``[A]_2 = Rz(delta_0)``; eqs 30-32 are the
    joints ``B_js`` of that pose (eqs 16-21). A gap left between the bone ends (``gap_mm``,
    not in the paper) adds to the height: ``b + c + gap``.

    Parameters
    ----------
    q_mm : ndarray, shape (..., 3)
        ``(q_x, q_y, 0)``, mm.
    r_x_mm, r_y_mm : float or array_like, shape (...)
        ``r_x, r_y``, mm.
    b_mm, c_mm : float or array_like, shape (...)
        ``b`` and ``c`` (eq 10), mm.
    delta_0_rad : float or array_like, shape (...)
        ``delta_0``, rad.
    gap_mm : float or array_like, shape (...)
        The gap between the bone ends at the corrected pose, mm (0: the paper's).

    Returns
    -------
    (position_mm (..., 3), rotation (..., 3, 3))
    """
    position = _vector(
        q_mm[..., 0] - np.asarray(r_x_mm),
        q_mm[..., 1] - np.asarray(r_y_mm),
        np.asarray(b_mm) + np.asarray(c_mm) + np.asarray(gap_mm),
    )
    return position, rot_z(delta_0_rad)


def parallel_mounting_pose(
    h_0_mm: ArrayLike, delta_0_rad: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Mounting pose of cases 2 and 3, eqs 38-40: the rings parallel at height ``h_0``,
    broadcast.

    ``[A]_1`` is eq 7 with ``gamma = eta = 0``, ``alpha = delta_0``, and ``GG1 = h_0 k``;
    eqs 38-40 are the joints ``B_j`` of that pose (eqs 16-21).

    Parameters
    ----------
    h_0_mm : float or array_like, shape (...)
        ``h_0``, mm.
    delta_0_rad : float or array_like, shape (...)
        ``delta_0``, rad.

    Returns
    -------
    (position_mm (..., 3), rotation (..., 3, 3))
    """
    return _vector(0.0, 0.0, h_0_mm), rot_z(delta_0_rad)


def ring_in_bone_rotation(
    distal_bone_rotation: FloatArray, ring_rotation: FloatArray
) -> FloatArray:
    """``[A^{G1uvw}_{G1''u'v'w'}] = [A^{G1''u'v'w'}_{Gxyz}]_1^T [A^{G1uvw}_{Gxyz}]_1``, eq 33.

    The distal ring in the distal bone frame, the same at every configuration (eq 36).

    Parameters
    ----------
    distal_bone_rotation : ndarray, shape (..., 3, 3)
        The distal bone frame at mounting.
    ring_rotation : ndarray, shape (..., 3, 3)
        ``[A]_1``, the ring at mounting.
    """
    return matrix_products(np.swapaxes(distal_bone_rotation, -1, -2), ring_rotation)


def corrected_rotation(corrected_bone_rotation: FloatArray, ring_in_bone: FloatArray) -> FloatArray:
    """``[A]_2 = [A^{G1''u'v'w'}_{Gxyz}]_2 [A^{G1uvw}_{G1''u'v'w'}]``, eqs 34, 36-37.

    The corrected distal bone frame is the proximal one: ``I`` in case 2 (eq 35, so eq 37),
    ``[e_x' e_y' e_z']`` in case 3 (eqs 47, 55); docs/paper-readings.md, reading 5.

    Parameters
    ----------
    corrected_bone_rotation : ndarray, shape (..., 3, 3)
        ``[A^{G1''u'v'w'}_{Gxyz}]_2``.
    ring_in_bone : ndarray, shape (..., 3, 3)
        Eq 33.
    """
    return matrix_products(corrected_bone_rotation, ring_in_bone)


def corrected_position_mm(
    q_mm: FloatArray,
    b_mm: ArrayLike,
    c_mm: ArrayLike,
    proximal_axis: FloatArray,
    rotation: FloatArray,
    offset_mm: FloatArray,
    gap_mm: ArrayLike = 0.0,
) -> FloatArray:
    """``GG1 = GG' + G'G1'' - G1G1''`` at the corrected pose of cases 2, 3, eqs 41-44, mm.

    ``GG' = (q_x, q_y, 0)`` (eq 42), ``G'G1'' = (b + c) a`` with ``a = k`` (eq 43) or ``e_z'`` in
    case 3 (docs/paper-readings.md, reading 9), and ``G1G1'' = [A]_2 (r_u, r_v, 0)`` along the
    corrected ring axes (eq 44 as docs/paper-readings.md, reading 6 reads it). A gap left
    between the bone ends (``gap_mm``, not in the paper) lengthens ``G'G1''`` to
    ``(b + c + gap) a``.

    Parameters
    ----------
    q_mm : ndarray, shape (..., 3)
        ``(q_x, q_y, 0)``, mm.
    b_mm, c_mm : float or array_like, shape (...)
        ``b`` and ``c``, mm.
    proximal_axis : ndarray, shape (..., 3)
        Unit vector of the proximal fragment axis.
    rotation : ndarray, shape (..., 3, 3)
        ``[A]_2``.
    offset_mm : ndarray, shape (..., 3)
        ``(r_u, r_v, 0)`` (eqs 45-46), mm.
    gap_mm : float or array_like, shape (...)
        The gap between the bone ends at the corrected pose, mm (0: the paper's).

    Returns
    -------
    ndarray, shape (..., 3)
    """
    b_plus_c = np.asarray(b_mm) + np.asarray(c_mm) + np.asarray(gap_mm)
    out: FloatArray = q_mm + b_plus_c[..., None] * proximal_axis - _apply(rotation, offset_mm)
    return out


@dataclass(frozen=True, eq=False)
class MountingGeometry:
    """The inverse kinematics of a mounting case, for one set of measurements or a batch:
    the quantities of :class:`Mounting` but the strut lengths, each with the leading shape
    ``(...)`` of the measurements it came from (``()`` for one set; the lengths of the
    fragments ``(...)``, vectors ``(..., 3)``, rotations ``(..., 3, 3)``). A quantity no
    measurement of the batch changes may keep the shape of one set, and broadcasts.
    """

    initial_position_mm: FloatArray
    initial_rotation: FloatArray
    final_position_mm: FloatArray
    final_rotation: FloatArray
    proximal_fragment_length_mm: FloatArray
    distal_fragment_length_mm: FloatArray
    bone_offset_mm: FloatArray
    ring_in_bone: FloatArray
    proximal_fragment_end_mm: FloatArray
    proximal_axis: FloatArray
    distal_axis_initial: FloatArray


def mounting_geometry(case: int, values: Mapping[str, ArrayLike]) -> MountingGeometry:
    """The equation groups of a mounting case applied to measurement values, broadcast.

    No check: ``values`` are those :func:`gsfixator_core.inputs.measurements.case_values` gives for
    ``case``, and ``final_gap_mm`` where a gap is left between the bone ends (field names of
    :class:`Measurements`, mm and deg), each a float or an array of
    one leading shape (a batch of perturbed measurements). Values no physical mounting has
    give non-finite numbers, not errors; :func:`mounting_solution` checks first.

    Parameters
    ----------
    case : {1, 2, 3}
    values : mapping of str to float or array_like, shape (...)

    Returns
    -------
    MountingGeometry
    """

    def v(name: str) -> FloatArray:
        return np.asarray(values[name], dtype=np.float64)

    delta_0 = np.radians(v("delta_0_deg"))
    distal_axis = fragment_axis(v("beta_L_deg"), v("beta_AP_deg"), check=False)
    c = fragment_length_mm(v("c_L_mm"), distal_axis)
    offset = bone_offset_mm(v("r_x_mm"), v("r_y_mm"), delta_0)
    q = _vector(v("q_x_mm"), v("q_y_mm"), 0.0)
    # The distal bone frame at mounting: its axis from the radiographs, alpha = delta_Ax in
    # eqs 8-9 (in every case: docs/paper-readings.md, reading 3).
    bone_1 = rotation_from_axis(distal_axis, np.radians(v("delta_Ax_deg")))
    proximal_axis = _K
    gap = v("final_gap_mm") if "final_gap_mm" in values else 0.0

    # Configuration 1, the frame as mounted.
    if case == 1:
        b = v("b_mm")
        opening = _vector(v("e_x_mm"), v("e_y_mm"), v("e_z_mm"))
        k_end = proximal_fragment_end_mm(q, b, proximal_axis)
        pos_1, rot_1 = case_1_mounting_pose(bone_1, delta_0, k_end, opening, c, distal_axis, offset)
    else:
        pos_1, rot_1 = parallel_mounting_pose(v("h_0_mm"), delta_0)
    ring_in_bone = ring_in_bone_rotation(bone_1, rot_1)

    # Configuration 2, the corrected position.
    if case == 1:
        pos_2, rot_2 = case_1_corrected_pose(q, v("r_x_mm"), v("r_y_mm"), b, c, delta_0, gap)
    else:
        if case == 2:
            b = v("b_mm")
            bone_2 = np.eye(3)  # eq 35
        else:
            proximal_axis = fragment_axis(
                v("beta_L_prox_deg"), v("beta_AP_prox_deg"), check=False
            )  # eqs 48-52
            bone_2 = rotation_from_axis(proximal_axis, 0.0)  # eqs 47, 53-55
            b = fragment_length_mm(v("b_L_mm"), proximal_axis) if "b_L_mm" in values else v("b_mm")
        k_end = proximal_fragment_end_mm(q, b, proximal_axis)
        rot_2 = corrected_rotation(bone_2, ring_in_bone)
        pos_2 = corrected_position_mm(q, b, c, proximal_axis, rot_2, offset, gap)

    return MountingGeometry(
        initial_position_mm=pos_1,
        initial_rotation=rot_1,
        final_position_mm=pos_2,
        final_rotation=rot_2,
        proximal_fragment_length_mm=np.asarray(b),
        distal_fragment_length_mm=c,
        bone_offset_mm=offset,
        ring_in_bone=ring_in_bone,
        proximal_fragment_end_mm=k_end,
        proximal_axis=np.broadcast_to(proximal_axis, np.shape(proximal_axis)).copy(),
        distal_axis_initial=distal_axis,
    )


def mounting_solution(frame: Frame, m: Measurements) -> Mounting:
    """Initial and final poses and strut lengths of a mounting case (Sections 2.1-2.3).

    The measurements are checked (:func:`gsfixator_core.inputs.measurements.case_values`), then
    :func:`mounting_geometry` applies the case's equations to them.

    Parameters
    ----------
    frame : Frame
        The fixator (3-3 or 6-6).
    m : Measurements

    Returns
    -------
    Mounting

    Raises
    ------
    InvalidInputError
        A measurement the case needs is missing or physically impossible; the error names
        it.
    AxisTiltError
        A fragment axis at or beyond 89 deg from z; the error names the angle (the proximal
        angles as ``beta_L_prox_deg``, ``beta_AP_prox_deg``).
    """
    values = case_values(m)
    if m.final_gap_mm != 0.0:
        values["final_gap_mm"] = _finite_gap(m.final_gap_mm)
    g = mounting_geometry(m.mounting_case, values)
    final_position = g.final_position_mm
    face, hinge = _K.copy(), np.zeros(3)
    if m.hinge_mm is not None:
        final_position, face, hinge = hinged_correction(g, _finite_hinge(m.hinge_mm))
    return Mounting(
        mounting_case=m.mounting_case,
        initial_position_mm=g.initial_position_mm,
        initial_rotation=g.initial_rotation,
        final_position_mm=final_position,
        final_rotation=g.final_rotation,
        initial_lengths_mm=frame.strut_lengths_mm(g.initial_position_mm, g.initial_rotation),
        final_lengths_mm=frame.strut_lengths_mm(final_position, g.final_rotation),
        proximal_fragment_length_mm=float(g.proximal_fragment_length_mm),
        distal_fragment_length_mm=float(g.distal_fragment_length_mm),
        bone_offset_mm=g.bone_offset_mm,
        ring_in_bone=g.ring_in_bone,
        proximal_fragment_end_mm=g.proximal_fragment_end_mm,
        proximal_axis=g.proximal_axis,
        distal_axis_initial=g.distal_axis_initial,
        distal_face_normal=face,
        hinge_local_mm=hinge,
        ends_as_cut=m.hinge_mm is not None,
    )


def hinged_correction(
    g: MountingGeometry, hinge_mm: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The corrected ring position of a correction that turns about a hinge, and the distal
    end face's normal in the distal bone frame (not in the paper, whose correction turns
    about the distal fragment end ``G1'``).

    The hinge ``H = K + hinge_mm`` is a point of both fragments at mounting (the cortex an
    opening wedge turns about). The correction turns the distal fragment by ``R = B_n
    B_0^T`` (its bone frames at mounting and corrected); turning about ``H`` instead of
    ``G1'_0`` moves the corrected fragment, and its ring, by ``(I - R)(H - G1'_0)``: the
    hinge stays where it was (but for the translations corrected), the far side opens. The
    two end faces are the one osteotomy cut: the distal face's normal is the proximal axis
    at mounting, ``B_0^T a``, fixed in the distal fragment.

    Parameters
    ----------
    g : MountingGeometry
        Of one set of measurements.
    hinge_mm : ndarray, shape (3,)
        ``H - K`` in ``Gxyz``, mm.

    Returns
    -------
    (final_position_mm (3,), distal_face_normal (3,), hinge_local_mm (3,))
        The last: ``B_0^T (H - G1'_0)``, the hinge in the distal bone frame from ``G1'``.
    """
    bone_0 = g.initial_rotation @ g.ring_in_bone.T
    bone_n = g.final_rotation @ g.ring_in_bone.T
    centre_0 = g.initial_position_mm + g.initial_rotation @ g.bone_offset_mm
    end_0 = centre_0 - g.distal_fragment_length_mm * bone_0[:, 2]
    turn = bone_n @ bone_0.T
    arm = g.proximal_fragment_end_mm + hinge_mm - end_0
    shift = (np.eye(3) - turn) @ arm
    face: FloatArray = bone_0.T @ g.proximal_axis
    out: FloatArray = g.final_position_mm + shift
    local: FloatArray = bone_0.T @ arm
    return out, face, local


def _finite_hinge(hinge_mm: tuple[float, float, float]) -> FloatArray:
    """The hinge of a correction, checked finite."""
    h = np.asarray(hinge_mm, dtype=np.float64)
    if h.shape != (3,) or not np.all(np.isfinite(h)):
        raise InvalidInputError("the hinge must be a finite point", field="hinge_mm")
    return h


def _finite_gap(gap_mm: float) -> float:
    """The final gap between the bone ends, checked finite."""
    if not np.isfinite(gap_mm):
        raise InvalidInputError(
            "the final gap between the bone ends must be finite", field="final_gap_mm"
        )
    return float(gap_mm)
