"""Rotation matrices in the paper's convention, and the rotation-vector maps.

Convention (README, "Conventions"): active rotations, right-hand rule, counter-clockwise
positive seen against the axis. ``rot(gamma, eta, alpha)`` is the paper's eq 7: first gamma
about the fixed x axis, then eta about the fixed y axis, then alpha about the fixed z axis,
``rot = Rz(alpha) @ Ry(eta) @ Rx(gamma)``. Its columns are the unit vectors of the rotated
frame expressed in the fixed frame (eq 6).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gsfixator_core import kernels
from gsfixator_core.geometry.products import matrix_products

FloatArray = NDArray[np.float64]

__all__ = [
    "FloatArray",
    "exp_so3",
    "relative_rotation_vectors",
    "rot_angles_rad",
    "rot_matrix",
    "rot_z",
    "rotation_from_axis",
]


def rot_matrix(gamma_rad: ArrayLike, eta_rad: ArrayLike, alpha_rad: ArrayLike) -> FloatArray:
    """Rotation matrix of eq 7, ``Rz(alpha) Ry(eta) Rx(gamma)``, broadcast.

    Parameters
    ----------
    gamma_rad, eta_rad, alpha_rad : float or array_like, shape (...)
        Rotations about the fixed x, y and z axes, applied in that order, rad; broadcast
        against each other.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``[e_u e_v e_w]`` of the rotated frame in the fixed frame (eq 6), computed by
        :func:`gsfixator_core.kernels.angle_rotations`.
    """
    g, e, a = np.broadcast_arrays(
        np.asarray(gamma_rad, dtype=np.float64),
        np.asarray(eta_rad, dtype=np.float64),
        np.asarray(alpha_rad, dtype=np.float64),
    )
    shape = g.shape
    out: FloatArray = kernels.angle_rotations(
        kernels.plain(g, shape).reshape(-1),
        kernels.plain(e, shape).reshape(-1),
        kernels.plain(a, shape).reshape(-1),
    ).reshape(shape + (3, 3))
    return out


def rot_z(angle_rad: ArrayLike) -> FloatArray:
    """Rotation by ``angle_rad`` (rad) about the z axis: eq 7 with gamma = eta = 0, shape
    (..., 3, 3)."""
    return rot_matrix(0.0, 0.0, angle_rad)


def rot_angles_rad(rotation: ArrayLike) -> FloatArray:
    """Angles (gamma, eta, alpha) of rotation matrices, eqs 66-68.

    Parameters
    ----------
    rotation : array_like, shape (..., 3, 3)
        Rotation matrices ``[e_u e_v e_w]`` (eq 65).

    Returns
    -------
    ndarray, shape (..., 3)
        ``gamma = atan2(e_vz, e_wz)`` (eq 66), ``eta = atan2(-e_uz, hypot(e_ux, e_uy))``
        (eq 67), ``alpha = atan2(e_uy, e_ux)`` (eq 68), rad. atan2 keeps the quadrant, which
        eq 68 needs for |alpha| > 90 deg (docs/paper-readings.md, reading 11).
    """
    r = np.asarray(rotation, dtype=np.float64)
    gamma = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    eta = np.arctan2(-r[..., 2, 0], np.hypot(r[..., 0, 0], r[..., 1, 0]))
    alpha = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    return np.stack([gamma, eta, alpha], axis=-1)


def rotation_from_axis(axis: ArrayLike, alpha_rad: ArrayLike) -> FloatArray:
    """The rotation ``rot(gamma, eta, alpha)`` whose third column is ``axis``, eqs 8-9,
    broadcast.

    With alpha given, eq 7's last column fixes eta and gamma: ``tan eta = (e_wx cos alpha + e_wy sin
    alpha) / e_wz`` (eq 8) and ``cos gamma = e_wz / cos eta`` (eq 9), the sign of gamma from eq 7's
    second row, ``sin gamma = e_wx sin alpha - e_wy cos alpha`` (docs/paper-readings.md, reading 2).
    With ``alpha = 0`` these are eqs 53-54 of the proximal fragment (case 3).

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Unit vectors, z component positive.
    alpha_rad : float or array_like, shape (...)
        The third angle of eq 7, rad.

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    e = np.asarray(axis, dtype=np.float64)
    alpha = np.asarray(alpha_rad, dtype=np.float64)
    ca, sa = np.cos(alpha), np.sin(alpha)
    eta = np.arctan2(e[..., 0] * ca + e[..., 1] * sa, e[..., 2])
    gamma = np.arcsin(np.clip(e[..., 0] * sa - e[..., 1] * ca, -1.0, 1.0))
    return rot_matrix(gamma, eta, alpha)


def exp_so3(rotation_vector: ArrayLike) -> FloatArray:
    """Rotation matrices of rotation vectors (Rodrigues' formula), batched.

    ``R = I + a [w]x + b [w]x^2`` with ``a = sin(t) / t``, ``b = (1 - cos t) / t^2``,
    ``t = |w|``; below ``t = 1e-6`` rad the Taylor series ``a = 1 - t^2 / 6``,
    ``b = 1/2 - t^2 / 24`` keeps the full precision that ``sin(t) / t`` loses
    (:func:`gsfixator_core.kernels.rotation_matrices`).

    Parameters
    ----------
    rotation_vector : array_like, shape (..., 3)
        Axis times angle, rad.

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    w = np.asarray(rotation_vector, dtype=np.float64)
    w = kernels.plain(w, w.shape)
    out: FloatArray = kernels.rotation_matrices(w.reshape(-1, 3)).reshape(w.shape[:-1] + (3, 3))
    return out


def relative_rotation_vectors(rotation_from: ArrayLike, rotation_to: ArrayLike) -> FloatArray:
    """Rotation vectors ``w`` with ``rotation_to = exp(w) rotation_from`` (the log map).

    Parameters
    ----------
    rotation_from, rotation_to : array_like, shape (..., 3, 3)
        Rotation matrices, broadcast against each other.

    Returns
    -------
    ndarray, shape (..., 3)
        Axis times angle, rad, the angle in [0, pi] (:func:`gsfixator_core.kernels.rotation_logs`;
        near pi, where the antisymmetric part vanishes, scipy's from the symmetric part).
    """
    rel = matrix_products(rotation_to, np.swapaxes(np.asarray(rotation_from), -1, -2))
    batch = rel.shape[:-2]
    flat = kernels.plain(rel, rel.shape).reshape(-1, 3, 3)
    logs, near_pi = kernels.rotation_logs(flat)
    if near_pi.any():
        # The antisymmetric part vanishes at pi; scipy takes the axis from the symmetric part.
        from scipy.spatial.transform import Rotation

        logs[near_pi] = Rotation.from_matrix(flat[near_pi]).as_rotvec()
    out: FloatArray = logs.reshape(batch + (3,))
    return out
