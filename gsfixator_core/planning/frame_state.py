"""The frame as mounted: the pose its strut readings hold, and how well the radiographs agree.

After surgery the struts' scales show what the frame really is. Given those readings
(:class:`~gsfixator_core.planning.options.FrameState`), the plan starts from them: the lengths they
set (``catalogue.length_of_reading_mm``) hold the distal ring in a pose the direct
kinematics gives, and of the frame's assembly modes the one meant is the one nearest the pose
the radiographs give (:func:`gsfixator_core.kinematics.mounting.mounting_solution`, ``initial_*``):

- a 3-3 frame: every real assembly mode (:func:`gsfixator_core.kinematics.modes.assembly_modes`),
  and Newton from the radiographic pose, the nearest taken;
- a 6-6 frame: Newton from the radiographic pose.

"Nearest" is the smallest largest distal-joint displacement
(:func:`gsfixator_core.kinematics.motion.pose_distance_mm`). That mode is "near" when its distal
fragment end lies within ``MODE_NEAR_MM`` of the radiographic one and its ring within
``MODE_NEAR_DEG``; otherwise no assembly mode of the frame fits both readings and
radiographs, and the plan is refused whatever is overridden (misread scales, struts on other
holes, or radiographs of another frame).

The radiographs still place each fragment in its ring (``ring_in_bone``, ``bone_offset_mm``,
``c``: eqs 33, 36, 45-46) and so give the corrected pose. How far they disagree with the
readings is the distance between the distal fragment ends (eq 69) of the two poses and the
angle between the two ring orientations. Beyond ``MOUNTING_LIMIT_MM`` or
``MOUNTING_LIMIT_DEG`` the plan is refused (``MountingMismatchError``) unless the surgeon
overrides ``measurement_mismatch`` (then a warning); beyond ``MOUNTING_WARNING_MM`` or
``MOUNTING_WARNING_DEG`` it warns.

The deformity the readings imply
--------------------------------
The paper's six deformity measurements ``beta_AP, beta_L, delta_Ax, e_x, e_y, e_z`` that
describe the distal fragment where the readings hold it (:func:`implied_deformity`): the
distal bone frame there, ``B = [A] [A^{G1uvw}_{G1''u'v'w'}]^T`` (eq 74), gives the axis
``a = B k`` with ``tan beta_AP = a_x / a_z``, ``tan beta_L = a_y / a_z`` (eq A-1 inverted),
and ``delta_Ax``, the third angle of eq 7 of ``B`` (eq 68; ``B = rot(gamma, eta, delta_Ax)``,
so eqs 8-9 give ``B`` back); the opening is ``KG1'`` there (eq 11 rearranged).

- Case 1 mounts the ring from exactly these six (eqs 7-15; docs/paper-readings.md, reading
  3): with the other measurements unchanged and ``c_L = c sqrt(a_y^2 + a_z^2)`` (eq 10 for the
  same ``c``), the inverse kinematics of the implied six gives the readings' pose back, to
  rounding.
- Cases 2 and 3 mount the ring parallel at ``h_0`` whatever the fragment (eqs 38-40), so no
  measurements of those cases give another pose. The six are then what radiographs taken
  with the frame as the readings hold it would show; the angles and ``delta_Ax`` equal the
  measured ones when readings and radiographs agree, and the opening is the model's step-0
  opening (which the measured opening is checked against, docs/paper-readings.md, reading 14).

All six are in ``Gxyz``; :func:`gsfixator_core.inputs.anatomy.clinical_deformity` with
``proximal_bone_rotation`` (the identity in cases 1 and 2) says them in clinical terms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gsfixator_core.checks.plan_checks import PlanWarning
from gsfixator_core.errors import MountingMismatchError, UnreachableLengthsError
from gsfixator_core.geometry.frame import Frame
from gsfixator_core.geometry.rotation import FloatArray, relative_rotation_vectors, rot_angles_rad
from gsfixator_core.inputs.anatomy import PaperDeformity, paper_deformity_of
from gsfixator_core.kinematics.forward import solve_poses
from gsfixator_core.kinematics.modes import assembly_modes
from gsfixator_core.kinematics.motion import pose_distance_mm
from gsfixator_core.kinematics.mounting import Mounting
from gsfixator_core.planning.options import FrameState
from gsfixator_core.planning.struts import StrutCatalogue

__all__ = [
    "MODE_NEAR_DEG",
    "MODE_NEAR_MM",
    "MOUNTING_LIMIT_DEG",
    "MOUNTING_LIMIT_MM",
    "MOUNTING_WARNING_DEG",
    "MOUNTING_WARNING_MM",
    "MountingConsistency",
    "implied_deformity",
    "mounting_consistency",
    "readings_lengths_mm",
    "readings_pose",
]

#: Readings and radiographs disagreeing by more than this at the distal fragment end warn, mm.
MOUNTING_WARNING_MM = 2.0
#: ... or by more than this between the ring orientations, deg.
MOUNTING_WARNING_DEG = 1.0
#: Beyond this the plan is refused unless ``measurement_mismatch`` is overridden, mm.
MOUNTING_LIMIT_MM = 5.0
#: ... or beyond this, deg.
MOUNTING_LIMIT_DEG = 3.0
#: An assembly mode whose distal fragment end lies further than this from the radiographic
#: one is not the frame the radiographs show; no override plans from it, mm.
MODE_NEAR_MM = 20.0
#: ... nor one whose ring is turned further than this from the radiographic one, deg.
MODE_NEAR_DEG = 20.0


@dataclass(frozen=True, eq=False)
class MountingConsistency:
    """How the frame's readings and the radiographs agree about the mounting.

    Attributes
    ----------
    distance_mm : float
        Between the distal fragment end ``G1'`` (eq 69) in the pose the readings hold and in
        the pose the radiographs give, mm.
    angle_deg : float
        Between the distal ring orientations of the two poses (the angle of the rotation
        carrying one into the other), deg.
    position_mm : ndarray, shape (3,)
        ``GG1`` the readings hold (step 0 of the plan), mm.
    rotation : ndarray, shape (3, 3)
        ``[e_u e_v e_w]`` the readings hold.
    radiographic_position_mm : ndarray, shape (3,)
        ``GG1`` the radiographs give (``Mounting.initial_position_mm``), mm.
    radiographic_rotation : ndarray, shape (3, 3)
        ``Mounting.initial_rotation``.
    implied_deformity : PaperDeformity
        The paper's six deformity measurements of the readings' pose (module docstring).
    proximal_bone_rotation : ndarray, shape (3, 3)
        ``[e_x' e_y' e_z']`` (eqs 47, 53-55; the identity in cases 1, 2), for
        :func:`gsfixator_core.inputs.anatomy.clinical_deformity`.
    """

    distance_mm: float
    angle_deg: float
    position_mm: FloatArray
    rotation: FloatArray
    radiographic_position_mm: FloatArray
    radiographic_rotation: FloatArray
    implied_deformity: PaperDeformity
    proximal_bone_rotation: FloatArray


def readings_lengths_mm(catalogue: StrutCatalogue, state: FrameState) -> FloatArray:
    """The joint-to-joint lengths the readings set, ``reading + reading_offset_mm`` of each
    strut's size, shape (6,), mm."""
    index = [catalogue.index_of(name) for name in state.strut_sizes]
    return catalogue.length_of_reading_mm(index, np.asarray(state.strut_readings_mm))


def _pose_values(prefix: str, position_mm: FloatArray, rotation: FloatArray) -> dict[str, float]:
    """A pose as error values: the ring centre (mm) and eq 7's angles (deg)."""
    angles = np.degrees(rot_angles_rad(rotation))
    out = {
        f"{prefix}_ring_centre_{a}_mm": float(v) for a, v in zip("xyz", position_mm, strict=True)
    }
    out.update(
        {
            f"{prefix}_ring_rotation_{a}_deg": float(v)
            for a, v in zip(("gamma", "eta", "alpha"), angles, strict=True)
        }
    )
    return out


def _gaps(mounting: Mounting, position_mm: FloatArray, rotation: FloatArray) -> tuple[float, float]:
    """Distal fragment end distance (mm) and ring angle (deg) from the radiographic pose."""
    p0, r0 = mounting.initial_position_mm, mounting.initial_rotation
    end = mounting.distal_fragment_end_mm(position_mm, rotation)
    distance = float(np.linalg.norm(end - mounting.distal_fragment_end_mm(p0, r0)))
    angle = float(np.degrees(np.linalg.norm(relative_rotation_vectors(r0, rotation))))
    return distance, angle


def readings_pose(
    frame: Frame, mounting: Mounting, lengths_mm: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The assembly mode of the readings' lengths nearest the radiographic mounting pose.

    Parameters
    ----------
    frame : Frame
    mounting : Mounting
        From the radiographs.
    lengths_mm : ndarray, shape (6,)
        The lengths the readings set, mm.

    Returns
    -------
    (position_mm (3,), rotation (3, 3))

    Raises
    ------
    MountingMismatchError
        No pose has these lengths, or none lies near the radiographic pose
        (``MODE_NEAR_MM``, ``MODE_NEAR_DEG``); the values hold both poses.
    """
    p0, r0 = mounting.initial_position_mm, mounting.initial_rotation
    positions: list[FloatArray] = []
    rotations: list[FloatArray] = []
    try:
        newton = solve_poses(frame, lengths_mm[None], p0[None], r0[None], field="frame_state")
        positions.append(newton.position_mm)
        rotations.append(newton.rotation)
    except UnreachableLengthsError:
        pass
    if frame.is_3_3:
        try:
            modes = assembly_modes(frame, lengths_mm)
            positions.append(modes.position_mm)
            rotations.append(modes.rotation)
        except UnreachableLengthsError:
            pass
    radiographic = _pose_values("radiographic", p0, r0)
    if not positions or sum(p.shape[0] for p in positions) == 0:
        raise MountingMismatchError(
            "no pose of the frame has the lengths these strut readings set: check the "
            "readings, the sizes and that each strut is numbered as mounted",
            field="frame_state",
            values=radiographic,
        )
    p_all, r_all = np.concatenate(positions), np.concatenate(rotations)
    best = int(np.argmin(pose_distance_mm(frame, p_all, r_all, p0, r0)))
    p, r = p_all[best], r_all[best]
    distance, angle = _gaps(mounting, p, r)
    if distance > MODE_NEAR_MM or angle > MODE_NEAR_DEG:
        raise MountingMismatchError(
            f"with the struts as read the distal fragment end sits {distance:.1f} mm and the "
            f"ring {angle:.1f} deg from where the radiographs put them (no assembly position "
            f"of the frame lies within {MODE_NEAR_MM:g} mm and {MODE_NEAR_DEG:g} deg): the "
            "readings and the radiographs describe different frames; re-read the scales "
            "and check each strut's number, size and holes",
            field="frame_state",
            values={
                "distance_mm": distance,
                "angle_deg": angle,
                **_pose_values("readings", p, r),
                **radiographic,
            },
        )
    return p, r


def implied_deformity(
    mounting: Mounting, position_mm: FloatArray, rotation: FloatArray
) -> PaperDeformity:
    """The paper's six deformity measurements of the distal fragment at a ring pose (module
    docstring): ``beta_AP, beta_L`` of the distal bone axis (eq A-1), ``delta_Ax`` of its
    frame (eqs 68, 74), the opening ``KG1'`` (eq 11), mm and deg."""
    return paper_deformity_of(
        mounting.distal_bone_rotation(rotation),
        mounting.fracture_opening_mm(position_mm, rotation),
    )


def mounting_consistency(
    frame: Frame,
    mounting: Mounting,
    catalogue: StrutCatalogue,
    state: FrameState,
    overrides: frozenset[str] = frozenset(),
) -> tuple[MountingConsistency, FloatArray, list[PlanWarning]]:
    """Where the readings hold the ring, how well the radiographs agree, and the verdict.

    Parameters
    ----------
    frame : Frame
    mounting : Mounting
        From the radiographs.
    catalogue : StrutCatalogue
        The sizes the readings are on.
    state : FrameState
    overrides : frozenset of str
        ``"measurement_mismatch"`` plans (with a warning) beyond the refusal limits.

    Returns
    -------
    (consistency, lengths_mm (6,), warnings)

    Raises
    ------
    MountingMismatchError
        No pose near the radiographic one has these readings (:func:`readings_pose`), or
        the two disagree beyond ``MOUNTING_LIMIT_MM`` / ``MOUNTING_LIMIT_DEG`` without the
        override.
    """
    lengths = readings_lengths_mm(catalogue, state)
    p, r = readings_pose(frame, mounting, lengths)
    distance, angle = _gaps(mounting, p, r)
    consistency = MountingConsistency(
        distance_mm=distance,
        angle_deg=angle,
        position_mm=p,
        rotation=r,
        radiographic_position_mm=mounting.initial_position_mm,
        radiographic_rotation=mounting.initial_rotation,
        implied_deformity=implied_deformity(mounting, p, r),
        proximal_bone_rotation=mounting.proximal_bone_rotation,
    )
    values = {
        "distance_mm": distance,
        "angle_deg": angle,
        **_pose_values("readings", p, r),
        **_pose_values("radiographic", mounting.initial_position_mm, mounting.initial_rotation),
    }
    message = (
        f"with the struts as read the distal fragment end sits {distance:.1f} mm and the ring "
        f"{angle:.1f} deg from where the radiographs put them"
    )
    warnings: list[PlanWarning] = []
    if distance > MOUNTING_LIMIT_MM or angle > MOUNTING_LIMIT_DEG:
        if "measurement_mismatch" not in overrides:
            raise MountingMismatchError(
                f"{message}, more than the {MOUNTING_LIMIT_MM:g} mm or {MOUNTING_LIMIT_DEG:g} "
                "deg measuring explains: re-read the scales and re-measure the radiographs "
                "(angles, offsets, the fracture opening), or override measurement_mismatch "
                "to plan from the readings",
                field="frame_state",
                values=values,
            )
        warnings.append(
            PlanWarning(
                "mounting_mismatch_overridden",
                f"{message}; planned from the readings as the surgeon overrode the mismatch",
                values,
            )
        )
    elif distance > MOUNTING_WARNING_MM or angle > MOUNTING_WARNING_DEG:
        warnings.append(
            PlanWarning(
                "mounting_differs",
                f"{message}; the plan starts from the readings and corrects to the target the "
                "radiographs give: check both before applying it",
                values,
            )
        )
    return consistency, lengths, warnings
