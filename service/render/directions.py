"""Where the patient's anatomical directions point in a plan's proximal ring frame Gxyz.

A plan whose request described the deformity clinically knows the side and where joint A1
points; :func:`gsfixator_core.inputs.anatomy.anatomical_axes` gives the anterior, lateral and distal
unit vectors in Gxyz from them (docs/conventions.md, "The deformity in clinical terms"). In
mounting case 3 the anatomical axes are those of the proximal bone frame, turned by its
rotation in Gxyz (as the planning turns the deformity). A plan given in the paper's
measurements alone does not say the side or where A1 points: it has no directions, and what
is drawn stays in the ring frame.

The radiographs are cameras with the proximal end up: the AP view looks at the limb from the
front (posteriorly), so the patient's right is on the viewer's left as on an AP film; the
lateral view looks at the limb from its lateral side (medially). A camera looking along
``look`` with ``up`` upwards has ``look x up`` to the viewer's right, so neither view is a
mirror image.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gsfixator_core.geometry.rotation import FloatArray
from gsfixator_core.inputs.anatomy import anatomical_axes, proximal_bone_rotation
from service.schemas import Plan

__all__ = ["LimbDirections", "limb_directions"]


@dataclass(frozen=True)
class LimbDirections:
    """The patient's directions as unit vectors in Gxyz (shape (3,) each).

    Attributes
    ----------
    side : {"left", "right"}
    anterior, lateral, distal : ndarray
        The anatomical axes of the proximal (reference) fragment in Gxyz.
    """

    side: str
    anterior: FloatArray
    lateral: FloatArray
    distal: FloatArray

    @property
    def ap_across(self) -> FloatArray:
        """The viewer's right on the AP view (looking posteriorly, proximal up): the
        patient's left, medial on a right limb and lateral on a left one."""
        out: FloatArray = np.cross(-self.anterior, -self.distal)
        return out

    @property
    def lateral_across(self) -> FloatArray:
        """The viewer's right on the lateral view (looking medially, proximal up): anterior on
        a right limb, posterior on a left one."""
        out: FloatArray = np.cross(-self.lateral, -self.distal)
        return out


def limb_directions(plan: Plan) -> LimbDirections | None:
    """The anatomical directions of ``plan`` in Gxyz, or None when its request did not name
    the side and where A1 points (a deformity given in the paper's measurements)."""
    deformity = plan.request.deformity
    if deformity is None:
        return None
    anterior, lateral, distal = anatomical_axes(deformity.side, deformity.a1_angle)
    if plan.request.mounting_case == 3:
        m = plan.request.measurements
        rotation = proximal_bone_rotation(m.beta_L_prox_deg or 0.0, m.beta_AP_prox_deg or 0.0)
        anterior, lateral, distal = rotation @ anterior, rotation @ lateral, rotation @ distal
    return LimbDirections(deformity.side, anterior, lateral, distal)
