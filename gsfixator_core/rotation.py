"""Rotation matrices in the paper's convention.

Convention (README, "Conventions"): active rotations, right-hand rule, counter-clockwise
positive seen against the axis. ``rot(gamma, eta, alpha)`` is the paper's eq 7: first gamma
about the fixed x axis, then eta about the fixed y axis, then alpha about the fixed z axis,
``rot = Rz(alpha) @ Ry(eta) @ Rx(gamma)``. Its columns are the unit vectors of the rotated
frame expressed in the fixed frame (eq 6).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gsfixator_core.errors import AxisTiltError

FloatArray = NDArray[np.float64]


def rot_matrix(gamma_rad: float, eta_rad: float, alpha_rad: float) -> FloatArray:
    """Rotation matrix of eq 7, ``Rz(alpha) Ry(eta) Rx(gamma)``, shape (3, 3)."""
    cg, sg = np.cos(gamma_rad), np.sin(gamma_rad)
    ce, se = np.cos(eta_rad), np.sin(eta_rad)
    ca, sa = np.cos(alpha_rad), np.sin(alpha_rad)
    return np.array(
        [
            [ca * ce, ca * se * sg - sa * cg, ca * se * cg + sa * sg],
            [sa * ce, sa * se * sg + ca * cg, sa * se * cg - ca * sg],
            [-se, ce * sg, ce * cg],
        ]
    )


def rot_z(angle_rad: float) -> FloatArray:
    """Rotation by ``angle_rad`` about the z axis, shape (3, 3)."""
    return rot_matrix(0.0, 0.0, angle_rad)


def rot_angles_rad(rotation: ArrayLike) -> FloatArray:
    """Angles (gamma, eta, alpha) in rad of a rotation matrix, eqs 66-68.

    Parameters
    ----------
    rotation : array_like, shape (..., 3, 3)
        Rotation matrices ``[e_u e_v e_w]`` (eq 65).

    Returns
    -------
    ndarray, shape (..., 3)
        ``gamma = atan2(e_vz, e_wz)`` (eq 66), ``eta = atan2(-e_uz, hypot(e_ux, e_uy))``
        (eq 67), ``alpha = atan2(e_uy, e_ux)`` (eq 68). atan2 keeps the quadrant, which eq 68
        needs for |alpha| > 90 deg (NOTES.md item 11).
    """
    r = np.asarray(rotation, dtype=np.float64)
    gamma = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    eta = np.arctan2(-r[..., 2, 0], np.hypot(r[..., 0, 0], r[..., 1, 0]))
    alpha = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    return np.stack([gamma, eta, alpha], axis=-1)


def exp_so3(rotation_vector: ArrayLike) -> FloatArray:
    """Rotation matrix of a rotation vector (Rodrigues' formula), batched.

    Parameters
    ----------
    rotation_vector : array_like, shape (..., 3)
        Axis times angle, rad.

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    w = np.asarray(rotation_vector, dtype=np.float64)
    ww = w * w
    theta2 = ww.sum(axis=-1)  # x x + y y + z z, in that order
    small = theta2 < 1e-12
    # Taylor series below 1e-6 rad keeps full precision where sin(t)/t loses it. A batch is
    # mostly all large (a Newton step) or all small (the last, polishing one): the masks are
    # needed for a mixed one only.
    if not small.any():
        theta = np.sqrt(theta2)
        a = np.sin(theta) / theta
        b = (1.0 - np.cos(theta)) / (theta * theta)
    elif small.all():
        a = 1.0 - theta2 / 6.0
        b = 0.5 - theta2 / 24.0
    else:
        theta = np.sqrt(np.where(small, 1.0, theta2))
        a = np.where(small, 1.0 - theta2 / 6.0, np.sin(theta) / theta)
        b = np.where(small, 0.5 - theta2 / 24.0, (1.0 - np.cos(theta)) / (theta * theta))
    # R = I + a [w]x + b [w]x^2, [w]x^2 = w w^T - |w|^2 I: the diagonal, then (b w_i) w_j
    # (i < j, for both entries of a pair) -+ a w_k above and below it, in a flat (..., 9)
    # buffer put in place by one take (per-entry assignments cost more than the arithmetic).
    flat = np.empty(w.shape[:-1] + (9,))
    np.add(1.0, b[..., None] * (ww - theta2[..., None]), out=flat[..., :3])
    pair = (b[..., None] * w).take(_PAIR_I, axis=-1) * w.take(_PAIR_J, axis=-1)
    cross = a[..., None] * (w.take(_PAIR_K, axis=-1) * _PAIR_SIGN)
    np.add(pair, cross, out=flat[..., 3:6])
    np.subtract(pair, cross, out=flat[..., 6:])
    out: FloatArray = flat.take(_FLAT_ORDER, axis=-1).reshape(w.shape[:-1] + (3, 3))
    return out


#: Entries (i, j), i < j, of the pairs (0, 1), (0, 2), (1, 2) of ``exp_so3``; the component
#: ``k`` of ``a [w]x`` in each and its sign above the diagonal; where each of the nine entries
#: sits in the flat buffer [diagonal, above, below].
_PAIR_I = np.array([0, 0, 1])
_PAIR_J = np.array([1, 2, 2])
_PAIR_K = np.array([2, 1, 0])
_PAIR_SIGN = np.array([-1.0, 1.0, -1.0])
_FLAT_ORDER = np.array([0, 3, 4, 6, 1, 5, 7, 8, 2])


def skew(v: ArrayLike) -> FloatArray:
    """Cross-product matrix ``[v]x`` with ``[v]x @ a == cross(v, a)``, shape (..., 3, 3)."""
    w = np.asarray(v, dtype=np.float64)
    z = np.zeros_like(w[..., 0])
    return np.stack(
        [
            np.stack([z, -w[..., 2], w[..., 1]], axis=-1),
            np.stack([w[..., 2], z, -w[..., 0]], axis=-1),
            np.stack([-w[..., 1], w[..., 0], z], axis=-1),
        ],
        axis=-2,
    )


def fragment_axis(
    beta_L_deg: float, beta_AP_deg: float, *, field_prefix: str = "measurements"
) -> FloatArray:
    """Unit vector of a fragment axis from its radiographic angles, eqs 1-5 (48-52).

    Appendix A gives ``C_x : C_y : C_z = tan(beta_AP) : tan(beta_L) : 1``, so the axis is
    ``(tan beta_AP, tan beta_L, 1) / norm``: the components keep the signs of the tangents,
    which eqs 3-4 with principal-value arctan lose for beta_L < 0 (NOTES.md item 1).

    Parameters
    ----------
    beta_L_deg : float
        Angle between the z axis and the axis projected on the lateral (yz) view, deg.
    beta_AP_deg : float
        Angle between the z axis and the axis projected on the AP (zx) view, deg.
    field_prefix : str
        Where the angles sit in the request, for error messages.

    Returns
    -------
    ndarray, shape (3,)
        The axis in the proximal ring frame, z component positive.
    """
    for name, value in (("beta_L_deg", beta_L_deg), ("beta_AP_deg", beta_AP_deg)):
        if not np.isfinite(value) or abs(value) >= 89.0:
            raise AxisTiltError(
                f"a fragment axis tilted {value} deg on a radiograph lies at or beyond the "
                "ring plane; radiographic tilt must be within +-89 deg",
                field=f"{field_prefix}.{name}",
                values={name: float(value)},
            )
    v = np.array([np.tan(np.radians(beta_AP_deg)), np.tan(np.radians(beta_L_deg)), 1.0])
    unit: FloatArray = v / np.linalg.norm(v)
    return unit


def rotation_from_axis(axis: ArrayLike, alpha_rad: float) -> FloatArray:
    """The rotation ``rot(gamma, eta, alpha)`` whose third column is ``axis``, eqs 8-9.

    With alpha given, eq 7's last column fixes eta and gamma:
    ``tan eta = (e_wx cos alpha + e_wy sin alpha) / e_wz`` (eq 8) and ``cos gamma = e_wz /
    cos eta`` (eq 9), the sign of gamma from eq 7's second row,
    ``sin gamma = e_wx sin alpha - e_wy cos alpha`` (NOTES.md item 2).

    Parameters
    ----------
    axis : array_like, shape (3,)
        Unit vector, z component positive.
    alpha_rad : float
        The third angle of eq 7, rad.

    Returns
    -------
    ndarray, shape (3, 3)
    """
    e = np.asarray(axis, dtype=np.float64)
    ca, sa = np.cos(alpha_rad), np.sin(alpha_rad)
    eta = np.arctan2(e[0] * ca + e[1] * sa, e[2])
    gamma = np.arcsin(np.clip(e[0] * sa - e[1] * ca, -1.0, 1.0))
    return rot_matrix(float(gamma), float(eta), alpha_rad)
