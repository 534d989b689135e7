"""What the radiographs give: fragment axes and fragment lengths (eqs 1-5, 10, 48-52).

The lateral view projects along x onto the yz plane, the AP view along y onto the zx plane.
An angle ``beta_L`` (``beta_AP``) is the angle between the z axis and a fragment axis as that
view shows it; a length ``c_L`` (``b_L``) is the fragment's length on the lateral view.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from gsfixator_core.errors import AxisTiltError
from gsfixator_core.geometry.rotation import FloatArray

__all__ = [
    "MAX_RADIOGRAPHIC_TILT_DEG",
    "fragment_axis",
    "fragment_length_mm",
]

#: Largest radiographic tilt of a fragment axis from the ring normal, deg; at 90 deg the axis
#: would lie in the ring plane.
MAX_RADIOGRAPHIC_TILT_DEG = 89.0


def fragment_axis(
    beta_L_deg: ArrayLike,
    beta_AP_deg: ArrayLike,
    *,
    names: tuple[str, str] = ("beta_L_deg", "beta_AP_deg"),
    check: bool = True,
) -> FloatArray:
    """Unit vector of a fragment axis from its radiographic angles, eqs 1-5 (48-52),
    broadcast.

    Appendix A (eq A-1) gives ``C_x : C_y : C_z = tan(beta_AP) : tan(beta_L) : 1``, so the axis is
    ``(tan beta_AP, tan beta_L, 1) / norm``: the components keep the signs of the tangents, which
    eqs 3-4 with principal-value arctan lose for beta_L < 0 (docs/paper-readings.md, reading 1).

    Parameters
    ----------
    beta_L_deg : float or array_like, shape (...)
        Angle between the z axis and the axis projected on the lateral (yz) view, deg.
    beta_AP_deg : float or array_like, shape (...)
        Angle between the z axis and the axis projected on the AP (zx) view, deg.
    names : (str, str)
        The quantities the two angles are, for errors: ``("beta_L_deg", "beta_AP_deg")`` for
        the distal fragment, ``("beta_L_prox_deg", "beta_AP_prox_deg")`` for the proximal.
    check : bool
        Refuse angles beyond ``MAX_RADIOGRAPHIC_TILT_DEG``; ``False`` computes whatever comes
        (the perturbed measurements of :mod:`gsfixator_core.uncertainty`, checked there).

    Returns
    -------
    ndarray, shape (..., 3)
        The axis in the proximal ring frame, z component positive.

    Raises
    ------
    AxisTiltError
        With ``check``, an angle that is not finite or not within +-89 deg; the error names
        that angle.
    """
    if check:
        for name, value in zip(names, (beta_L_deg, beta_AP_deg), strict=True):
            bad = ~(np.abs(np.asarray(value, dtype=np.float64)) < MAX_RADIOGRAPHIC_TILT_DEG)
            if np.any(bad):
                first = float(np.asarray(value, dtype=np.float64)[bad].flat[0])
                raise AxisTiltError(
                    f"a fragment axis tilted {first} deg on a radiograph lies at or beyond the "
                    "ring plane; radiographic tilt must be within "
                    f"+-{MAX_RADIOGRAPHIC_TILT_DEG:g} deg",
                    field=name,
                    values={name: first},
                )
    t_ap, t_l = np.broadcast_arrays(
        np.tan(np.radians(np.asarray(beta_AP_deg, dtype=np.float64))),
        np.tan(np.radians(np.asarray(beta_L_deg, dtype=np.float64))),
    )
    v = np.stack([t_ap, t_l, np.ones_like(t_ap)], axis=-1)
    unit: FloatArray = v / np.sqrt((v * v).sum(axis=-1, keepdims=True))
    return unit


def fragment_length_mm(lateral_length_mm: ArrayLike, axis: ArrayLike) -> FloatArray:
    """A fragment's length from its length on the lateral view, eq 10 (docs/paper-readings.md,
    reading 8), mm, broadcast.

    Eq 10, ``c = c_L / sqrt(cos^2 beta_wz + cos^2 beta_Ax sin^2 beta_wz)``: the denominator is
    the length of the unit axis projected on the lateral (yz) plane, ``sqrt(e_y^2 + e_z^2)``.
    The distal fragment gives ``c`` from ``c_L``; in case 3 the proximal fragment gives ``b``
    from ``b_L`` the same way (docs/paper-readings.md, reading 8).

    Parameters
    ----------
    lateral_length_mm : float or array_like, shape (...)
        ``c_L`` (or ``b_L``), mm.
    axis : array_like, shape (..., 3)
        The fragment's unit axis (:func:`fragment_axis`).

    Returns
    -------
    ndarray, shape (...)
        mm (0-dimensional for one fragment: ``float()`` of it is the length).
    """
    a = np.asarray(axis, dtype=np.float64)
    out: FloatArray = np.asarray(lateral_length_mm, dtype=np.float64) / np.hypot(
        a[..., 1], a[..., 2]
    )
    return out
