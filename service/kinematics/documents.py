"""The forward and inverse kinematics answers, built from the core's arrays.

``ForwardRequest -> gsfixator_core.solve_pose (and assembly_modes) -> ForwardResponse`` and
``InverseRequest -> gsfixator_core.mounting_solution -> InverseResponse``.
"""

from __future__ import annotations

import numpy as np

from gsfixator_core import Frame, condition_number, mounting_solution, rot_matrix, solve_pose
from gsfixator_core.errors import InvalidInputError
from gsfixator_core.geometry.rotation import FloatArray, rot_angles_rad, rot_z
from gsfixator_core.kinematics.modes import assembly_modes
from service.kinematics.inputs import core_frame, core_measurements
from service.schemas import (
    Configuration,
    ForwardPose,
    ForwardRequest,
    ForwardResponse,
    InverseRequest,
    InverseResponse,
)

__all__ = ["float_list", "forward_response", "inverse_response", "neutral_guess"]


def float_list(a: FloatArray) -> list[float]:
    """A core array as the plain floats of a JSON document (nested lists for more axes)."""
    values: list[float] = np.asarray(a, dtype=np.float64).tolist()
    return values


def _joints(frame: Frame, p: FloatArray, r: FloatArray) -> list[list[float]]:
    return [float_list(j) for j in frame.distal_joints_world_mm(p, r)]


def _rotation_deg(r: FloatArray) -> list[float]:
    return float_list(np.degrees(rot_angles_rad(r)))


def _pose(frame: Frame, p: FloatArray, r: FloatArray) -> ForwardPose:
    return ForwardPose(
        distal_ring_center_mm=float_list(p),
        rotation_deg=_rotation_deg(r),
        distal_joints_mm=_joints(frame, p, r),
        jacobian_condition_number=float(condition_number(frame, p, r)),
    )


def neutral_guess(frame: Frame, lengths: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Rings parallel, the 3-3 distal ring turned 60 deg (the paper's neutral configuration),
    at the height that gives the struts their mean length: ``(position_mm, rotation)``."""
    r = rot_z(np.radians(60.0)) if frame.is_3_3 else np.eye(3)
    flat = frame.strut_vectors_mm(np.zeros(3), r)
    horizontal2 = float(np.mean(np.sum(flat[:, :2] ** 2, axis=1)))
    height = float(np.sqrt(max(float(np.mean(lengths**2)) - horizontal2, 1.0)))
    return np.array([0.0, 0.0, height]), r


def forward_response(request: ForwardRequest) -> ForwardResponse:
    """Direct kinematics: the pose reached from the guess, and on request every mode."""
    frame = core_frame(request.frame)
    lengths = np.asarray(request.strut_lengths_mm, dtype=np.float64)
    if request.initial_guess is not None:
        g = request.initial_guess
        guess_p = np.asarray(g.distal_ring_center_mm, dtype=np.float64)
        guess_r = rot_matrix(*np.radians(g.rotation_deg))
    else:
        guess_p, guess_r = neutral_guess(frame, lengths)
    modes = None
    if request.all_assembly_modes:
        if not frame.is_3_3:
            raise InvalidInputError(
                "all assembly modes are enumerated for 3-3 frames (ring triangles) only",
                field="all_assembly_modes",
            )
        found = assembly_modes(frame, lengths)
        modes = [_pose(frame, found.position_mm[k], found.rotation[k]) for k in range(found.count)]
    p, r = solve_pose(frame, lengths, guess_p, guess_r)
    return ForwardResponse(pose=_pose(frame, p, r), assembly_modes=modes)


def inverse_response(request: InverseRequest) -> InverseResponse:
    """Inverse kinematics of a mounting case: the mounting and corrected configurations."""
    frame = core_frame(request.frame)
    m = mounting_solution(frame, core_measurements(request.mounting_case, request.measurements))

    def configuration(p: FloatArray, r: FloatArray, lengths: FloatArray) -> Configuration:
        return Configuration(
            distal_ring_center_mm=float_list(p),
            rotation_deg=_rotation_deg(r),
            distal_joints_mm=_joints(frame, p, r),
            strut_lengths_mm=float_list(lengths),
        )

    return InverseResponse(
        proximal_fragment_length_mm=m.proximal_fragment_length_mm,
        distal_fragment_length_mm=m.distal_fragment_length_mm,
        initial=configuration(m.initial_position_mm, m.initial_rotation, m.initial_lengths_mm),
        final=configuration(m.final_position_mm, m.final_rotation, m.final_lengths_mm),
    )
