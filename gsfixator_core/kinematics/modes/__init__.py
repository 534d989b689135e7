"""All real assembly modes of a 3-3 fixator: every pose of the distal ring for six strut
lengths, and how many there are along a correction.

The paper (Section 3) takes the direct kinematics from its ref. [6] and says that for a set of strut
lengths "there are sixteen different positions of the points B1, B2, B3". Sixteen is the number of
complex solutions (the degree of the eliminant); the number of real ones, the poses a fixator can
actually be assembled in, is what this package finds (docs/paper-readings.md, misprint 8).

Stages, one module each: :mod:`~gsfixator_core.kinematics.modes.chain` (the joint circles and
triangle constraints), :mod:`~gsfixator_core.kinematics.modes.eliminant` (the degree-16 eliminant
and its real roots), :mod:`~gsfixator_core.kinematics.modes.sweep` (the 1-D sweep where the
eliminant vanishes: the Bricard trap of docs/paper-readings.md),
:mod:`~gsfixator_core.kinematics.modes.enumeration` (poses, polished and de-duplicated:
:func:`assembly_modes`) and :mod:`~gsfixator_core.kinematics.modes.count` (certified counts for many
length sets at once: :func:`assembly_mode_counts`).
"""

from gsfixator_core.kinematics.modes.count import assembly_mode_counts
from gsfixator_core.kinematics.modes.enumeration import (
    DUPLICATE_TOLERANCE_MM,
    AssemblyModes,
    assembly_modes,
)

__all__ = ["DUPLICATE_TOLERANCE_MM", "AssemblyModes", "assembly_mode_counts", "assembly_modes"]
