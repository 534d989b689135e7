"""gsfixator_core: the kinematics of a Gough-Stewart (hexapod) external fixator.

Pure mathematics (numpy, scipy): no web, no database. The model is the paper *A mathematical
model for the use of a Gough-Stewart platform mechanism as a fixator*, read as
``docs/paper-readings.md`` explains; conventions
(frames, angle signs, Euler order, strut numbering) are in ``docs/conventions.md``, and
``docs/equations.md`` names the function that implements each of the paper's equations.
Lengths are mm, angles deg unless a name says ``_rad``.

A plan in a few lines (``measurements`` a :class:`Measurements` of the mounting case)::

    frame = Frame.from_triangles([100, 100, 100], [100, 100, 100])
    options = CorrectionOptions(adjustments_per_day=2, max_rate_mm_per_day=1.0)
    result = plan_correction(frame, measurements, options)  # the fewest days within 1 mm/day
    result.motion.lengths_mm  # the six strut lengths at steps 0..n, mm, shape (n + 1, 6)
    result.real_assembly_modes  # how many poses the frame could take at each step
    result.uncertainty.residual_mm.p95  # how far from the target measurement errors may leave it

With the struts' readings after surgery (``CorrectionOptions.frame_state``), step 0 is those
readings and ``result.mounting_consistency`` says how well they agree with the radiographs.

Errors are :class:`FixatorError` subclasses; each names the quantity it concerns in
``field`` (a measurement as :class:`Measurements` spells it, a frame input, an option of
:class:`CorrectionOptions`) and says why, with the numbers in ``values``.
"""

from gsfixator_core.checks.plan_checks import PlanWarning
from gsfixator_core.errors import (
    AxisTiltError,
    CorrectionCrossesSingularityError,
    FixatorError,
    ImpossibleTriangleError,
    InvalidInputError,
    MountingMismatchError,
    PlanRefusedError,
    RateLimitError,
    RevisionMismatchError,
    SingularConfigurationError,
    StrutRangeError,
    UnreachableConfigurationError,
    UnreachableLengthsError,
)
from gsfixator_core.geometry.frame import Frame, TriangleRing
from gsfixator_core.geometry.rotation import (
    FloatArray,
    exp_so3,
    rot_angles_rad,
    rot_matrix,
    rot_z,
    rotation_from_axis,
)
from gsfixator_core.inputs.radiographs import fragment_axis, fragment_length_mm
from gsfixator_core.kinematics.forward import (
    Poses,
    condition_number,
    jacobian,
    jacobian_determinant,
    solve_pose,
    solve_poses,
)
from gsfixator_core.kinematics.modes import AssemblyModes, assembly_mode_counts, assembly_modes
from gsfixator_core.kinematics.motion import (
    ContinuedPoses,
    Motion,
    equal_strut_steps_mm,
    follow_lengths,
    motion_along,
    ring_pose_from_distal_joints,
)
from gsfixator_core.kinematics.mounting import (
    Measurements,
    Mounting,
    MountingGeometry,
    mounting_geometry,
    mounting_solution,
)
from gsfixator_core.pipeline import PlanResult, calendar, plan_correction
from gsfixator_core.planning.frame_state import MountingConsistency, implied_deformity
from gsfixator_core.planning.options import (
    CorrectionOptions,
    FrameState,
    PointOfInterest,
    RevisionStart,
)
from gsfixator_core.planning.struts import (
    StrutAssignment,
    StrutCatalogue,
    StrutChange,
    StrutSize,
    assign_struts,
)
from gsfixator_core.planning.trajectory import TRAJECTORIES, Trajectory
from gsfixator_core.uncertainty import (
    MEASUREMENT_SD,
    Percentiles,
    Uncertainty,
    correction_uncertainty,
)

__all__ = [
    "MEASUREMENT_SD",
    "TRAJECTORIES",
    "AssemblyModes",
    "AxisTiltError",
    "ContinuedPoses",
    "CorrectionCrossesSingularityError",
    "CorrectionOptions",
    "FixatorError",
    "FloatArray",
    "Frame",
    "FrameState",
    "ImpossibleTriangleError",
    "InvalidInputError",
    "Measurements",
    "Motion",
    "Mounting",
    "MountingConsistency",
    "MountingGeometry",
    "MountingMismatchError",
    "Percentiles",
    "PlanRefusedError",
    "PlanResult",
    "PlanWarning",
    "PointOfInterest",
    "Poses",
    "RateLimitError",
    "RevisionMismatchError",
    "RevisionStart",
    "SingularConfigurationError",
    "StrutAssignment",
    "StrutCatalogue",
    "StrutChange",
    "StrutRangeError",
    "StrutSize",
    "Trajectory",
    "TriangleRing",
    "Uncertainty",
    "UnreachableConfigurationError",
    "UnreachableLengthsError",
    "assembly_mode_counts",
    "assembly_modes",
    "assign_struts",
    "calendar",
    "condition_number",
    "correction_uncertainty",
    "equal_strut_steps_mm",
    "exp_so3",
    "follow_lengths",
    "fragment_axis",
    "fragment_length_mm",
    "implied_deformity",
    "jacobian",
    "jacobian_determinant",
    "motion_along",
    "mounting_geometry",
    "mounting_solution",
    "plan_correction",
    "ring_pose_from_distal_joints",
    "rot_angles_rad",
    "rot_matrix",
    "rot_z",
    "rotation_from_axis",
    "solve_pose",
    "solve_poses",
]
