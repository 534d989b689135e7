"""Trajectory models: how the struts go from the mounting to the corrected lengths.

``equal_strut_increments`` is the paper's (eqs 56-58): every strut changes by the same amount
at every step, and the bone goes wherever direct kinematics takes it. ``straight_line`` moves
the distal fragment end along the straight segment to the proximal fragment end at constant
speed, while the distal fragment's rotation is interpolated uniformly (slerp) from its
mounting to its corrected orientation; the strut lengths of every step are then the inverse
kinematics of that pose.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from gsfixator_core.geometry.rotation import FloatArray, exp_so3, relative_rotation_vectors
from gsfixator_core.kinematics.mounting import Mounting

__all__ = [
    "TRAJECTORIES",
    "Trajectory",
    "distance_from_segment_mm",
    "straight_line_poses",
]

Trajectory = Literal["equal_strut_increments", "straight_line"]
TRAJECTORIES: tuple[Trajectory, ...] = ("equal_strut_increments", "straight_line")


def straight_line_poses(
    mounting: Mounting,
    steps: int,
    *,
    start_position_mm: FloatArray | None = None,
    start_rotation: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Ring poses of the straight-line model at steps 0..n.

    With ``s = i / n``: the distal bone rotation is ``exp(s w) B_0`` where
    ``B_n = exp(w) B_0`` (slerp), the distal fragment end is ``G1'_0 + s (K - G1'_0)`` (or,
    where the correction hinges, the hinge ``H_i = G1'_i + B_i h`` moves so, ``h`` the
    mounting's ``hinge_local_mm``: the fragment turns about it), and
    the ring follows from the fixed bone-to-ring relation (eqs 33, 69-74):
    ``A_i = B_i [A^{G1uvw}_{G1''u'v'w'}]``, ``GG1_i = G1'_i + c e_w'_i - A_i (r_u, r_v, 0)``.

    Parameters
    ----------
    mounting : Mounting
    steps : int
        n.
    start_position_mm, start_rotation : ndarray, optional
        Start pose other than the mounting pose (a revision starts where its parent ended).

    Returns
    -------
    (position_mm (n + 1, 3), rotation (n + 1, 3, 3))
    """
    p0 = mounting.initial_position_mm if start_position_mm is None else start_position_mm
    r0 = mounting.initial_rotation if start_rotation is None else start_rotation
    bone_0 = mounting.distal_bone_rotation(r0)
    bone_n = mounting.distal_bone_rotation(mounting.final_rotation)
    hinge = mounting.hinge_local_mm
    hinge_0 = mounting.distal_fragment_end_mm(p0, r0) + bone_0 @ hinge
    hinge_n = (
        mounting.distal_fragment_end_mm(mounting.final_position_mm, mounting.final_rotation)
        + bone_n @ hinge
    )
    s = np.arange(steps + 1, dtype=np.float64) / steps
    w = relative_rotation_vectors(bone_0, bone_n)
    bone = exp_so3(s[:, None] * w) @ bone_0
    bone[-1] = bone_n
    end = hinge_0 + s[:, None] * (hinge_n - hinge_0) - bone @ hinge
    ring = bone @ mounting.ring_in_bone
    centre = end + mounting.distal_fragment_length_mm * bone[:, :, 2]
    position = centre - ring @ mounting.bone_offset_mm
    position[0], ring[0] = p0, r0
    position[-1], ring[-1] = mounting.final_position_mm, mounting.final_rotation
    return position, ring


def distance_from_segment_mm(
    points_mm: FloatArray, start_mm: FloatArray, end_mm: FloatArray
) -> FloatArray:
    """Distance of each point from the segment ``start``-``end``, shape (...), mm.

    Parameters
    ----------
    points_mm : ndarray, shape (..., 3)
    start_mm, end_mm : ndarray, shape (3,)
        The segment's ends, mm.
    """
    d = np.asarray(end_mm) - np.asarray(start_mm)
    length2 = float(d @ d)
    rel = np.asarray(points_mm) - start_mm
    if length2 == 0.0:
        return np.asarray(np.linalg.norm(rel, axis=-1))
    t = np.clip(rel @ d / length2, 0.0, 1.0)
    return np.asarray(np.linalg.norm(rel - t[..., None] * d, axis=-1))
