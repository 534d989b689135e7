"""Fixator frames: the six proximal (base) and six distal (platform) strut joints.

A frame holds, for each strut ``k = 0..5`` (the paper's ``L_{k+1}``), the joint on the proximal
ring in the proximal ring frame ``Gxyz`` and the joint on the distal ring in the distal ring
frame ``G1uvw``, both in mm. The paper's 3-3 frame (two triangles, eqs 19-28, strut numbering of
eq 29) and a general 6-6 frame given by its joint coordinates are the two constructors.

A pose of the distal ring is ``(position_mm, rotation)``: ``position_mm`` is ``GG1`` (the
distal ring centre in ``Gxyz``) and ``rotation`` is ``[A^{G1uvw}_{Gxyz}] = [e_u e_v e_w]``
(eq 6). A distal joint ``b`` (ring coordinates) sits at ``position_mm + rotation @ b`` (eqs
16-18), and a strut's length is the distance of its two joints (eq 29,
:meth:`Frame.struts`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from gsfixator_core import kernels
from gsfixator_core.errors import ImpossibleTriangleError, InvalidInputError
from gsfixator_core.geometry.rotation import FloatArray
from gsfixator_core.kernels import poses_of

__all__ = [
    "MIN_JOINT_SEPARATION_MM",
    "STRUT_DISTAL_3_3",
    "STRUT_PROXIMAL_3_3",
    "Frame",
    "TriangleRing",
    "rigid_fit",
    "triangle_ring",
]

#: Strut k joins proximal joint STRUT_PROXIMAL_3_3[k] and distal joint STRUT_DISTAL_3_3[k]
#: (eq 29: L1=A1B1, L2=A2B1, L3=A2B2, L4=A3B2, L5=A3B3, L6=A1B3), zero-based.
STRUT_PROXIMAL_3_3 = (0, 1, 1, 2, 2, 0)
STRUT_DISTAL_3_3 = (0, 0, 1, 1, 2, 2)

#: Shortest distance between two joints of one ring that a frame may have, mm.
MIN_JOINT_SEPARATION_MM = 1.0


@dataclass(frozen=True)
class TriangleRing:
    """A ring's three joints on their circumscribed circle (eqs 22-28).

    Attributes
    ----------
    radius_mm : float
        Circumradius, ``R`` (eq 27) or ``R1`` (eq 22), mm.
    half_angle_1_rad, half_angle_3_rad : float
        ``beta_1, beta_3`` (eq 27) or ``delta_1, delta_3`` (eq 22), rad.
    joints_mm : ndarray, shape (3, 3)
        Joints 1-3 in the ring's own frame (eqs 24-26 or 19-21), mm.
    """

    radius_mm: float
    half_angle_1_rad: float
    half_angle_3_rad: float
    joints_mm: FloatArray


def triangle_ring(sides_mm: ArrayLike, *, field_name: str) -> TriangleRing:
    """Joint positions of a ring from its triangle sides, eqs 19-28 (B-1).

    Parameters
    ----------
    sides_mm : array_like, shape (3,)
        ``(s1, s2, s3)`` with ``s1 = P2P3``, ``s2 = P3P1``, ``s3 = P1P2`` (the paper's
        ``a1..a3`` for the proximal ring, ``b1..b3`` for the distal ring), mm.
    field_name : str
        The quantity the sides are (``"proximal_ring_sides_mm"``), for errors.

    Returns
    -------
    TriangleRing
        Joint 1 on the ring's x (u) axis, joints numbered counter-clockwise.
    """
    s = np.asarray(sides_mm, dtype=np.float64)
    if s.shape != (3,) or not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise InvalidInputError(
            "three positive, finite triangle sides are needed", field=field_name
        )
    s1, s2, s3 = s
    longest = float(s.max())
    if 2.0 * longest >= float(s.sum()) * (1.0 - 1e-9):
        raise ImpossibleTriangleError(
            f"sides {s1:g}, {s2:g}, {s3:g} mm form no triangle: the longest side "
            f"({longest:g} mm) must be shorter than the sum of the other two "
            f"({float(s.sum()) - longest:g} mm)",
            field=field_name,
            values={"side_1_mm": float(s1), "side_2_mm": float(s2), "side_3_mm": float(s3)},
        )
    # The triangle's angles by the law of cosines (eqs 23, 28), then the half central angles
    # of its sides from the isosceles triangles at the centre (eqs B-1, 22, 27).
    with np.errstate(divide="ignore", invalid="ignore"):  # 0/0 refused below
        phi1 = np.arccos(np.clip((s2**2 + s3**2 - s1**2) / (2 * s2 * s3), -1.0, 1.0))
        phi2 = np.arccos(np.clip((s3**2 + s1**2 - s2**2) / (2 * s3 * s1), -1.0, 1.0))
        phi3 = np.arccos(np.clip((s1**2 + s2**2 - s3**2) / (2 * s1 * s2), -1.0, 1.0))
        h1 = (phi1 + phi2 - phi3) / 2.0
        h3 = (phi3 + phi1 - phi2) / 2.0
        radius = s2 / (2.0 * np.cos(h3))
        joints = np.array(
            [
                [radius, 0.0, 0.0],  # eq 19/24
                [-radius * np.cos(2 * h1), radius * np.sin(2 * h1), 0.0],  # eq 20/25
                [-radius * np.cos(2 * h3), -radius * np.sin(2 * h3), 0.0],  # eq 21/26
            ]
        )
    if not (np.isfinite(radius) and np.all(np.isfinite(joints))):
        # Sides of a few 1e-160 mm and less square to zero: the angles are 0/0. No ring is that
        # small; refused like any other input no fixator can have, not left to fail later.
        raise InvalidInputError(
            f"sides {s1:g}, {s2:g}, {s3:g} mm are too small for a ring", field=field_name
        )
    return TriangleRing(float(radius), float(h1), float(h3), joints)


@dataclass(frozen=True, eq=False)
class Frame:
    """Joint geometry of a hexapod fixator.

    Attributes
    ----------
    proximal_joints_mm : ndarray, shape (k, 3)
        Distinct joints on the proximal ring in ``Gxyz``, mm (k = 3 for a 3-3 frame, 6 for 6-6).
    distal_joints_mm : ndarray, shape (m, 3)
        Distinct joints on the distal ring in ``G1uvw``, mm.
    strut_proximal_index, strut_distal_index : tuple of int, length 6
        Strut k joins ``proximal_joints_mm[strut_proximal_index[k]]`` and
        ``distal_joints_mm[strut_distal_index[k]]``.
    proximal_ring, distal_ring : TriangleRing or None
        The triangle description of a 3-3 frame, ``None`` for a 6-6 frame.
    """

    proximal_joints_mm: FloatArray
    distal_joints_mm: FloatArray
    strut_proximal_index: tuple[int, ...]
    strut_distal_index: tuple[int, ...]
    proximal_ring: TriangleRing | None = None
    distal_ring: TriangleRing | None = None
    strut_proximal_mm: FloatArray = field(init=False, repr=False)
    strut_distal_mm: FloatArray = field(init=False, repr=False)
    _distal_radius_mm: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(
            self,
            "strut_proximal_mm",
            np.ascontiguousarray(self.proximal_joints_mm[list(self.strut_proximal_index)], float),
        )
        object.__setattr__(
            self,
            "strut_distal_mm",
            np.ascontiguousarray(self.distal_joints_mm[list(self.strut_distal_index)], float),
        )
        # computed once: every condition number and continuation step asks for it
        radius = float(np.max(np.linalg.norm(self.distal_joints_mm, axis=-1)))
        object.__setattr__(self, "_distal_radius_mm", radius)

    @classmethod
    def from_triangles(cls, proximal_sides_mm: ArrayLike, distal_sides_mm: ArrayLike) -> Frame:
        """The paper's 3-3 frame from the ring triangles' sides (eqs 19-29), mm."""
        prox = triangle_ring(proximal_sides_mm, field_name="proximal_ring_sides_mm")
        dist = triangle_ring(distal_sides_mm, field_name="distal_ring_sides_mm")
        return cls(prox.joints_mm, dist.joints_mm, STRUT_PROXIMAL_3_3, STRUT_DISTAL_3_3, prox, dist)

    @classmethod
    def from_joints(cls, proximal_joints_mm: ArrayLike, distal_joints_mm: ArrayLike) -> Frame:
        """A 6-6 frame: strut k joins ``proximal_joints_mm[k]`` and ``distal_joints_mm[k]``.

        Parameters
        ----------
        proximal_joints_mm : array_like, shape (6, 3)
            Joints in the proximal ring frame (origin at the ring centre, z along the ring
            normal towards the distal ring), mm.
        distal_joints_mm : array_like, shape (6, 3)
            Joints in the distal ring frame, likewise, mm.
        """
        arrays = []
        for name, value in (
            ("proximal_joints_mm", proximal_joints_mm),
            ("distal_joints_mm", distal_joints_mm),
        ):
            a = np.asarray(value, dtype=np.float64)
            if a.shape != (6, 3) or not np.all(np.isfinite(a)):
                raise InvalidInputError("six finite [x, y, z] joints are needed", field=name)
            gaps = np.linalg.norm(a[:, None, :] - a[None, :, :], axis=-1)
            gaps[np.diag_indices(6)] = np.inf
            i, j = np.unravel_index(np.argmin(gaps), gaps.shape)
            if gaps[i, j] < MIN_JOINT_SEPARATION_MM:
                raise InvalidInputError(
                    f"joints {i + 1} and {j + 1} are {gaps[i, j]:.3g} mm apart; distinct ring "
                    f"holes are at least {MIN_JOINT_SEPARATION_MM:g} mm apart",
                    field=name,
                    values={"separation_mm": float(gaps[i, j])},
                )
            centred = a - a.mean(axis=0)
            sv = np.linalg.svd(centred, compute_uv=False)
            if sv[1] < 1e-3 * max(sv[0], 1.0):
                raise InvalidInputError(
                    "the six joints lie on one line; a ring's joints must span a plane",
                    field=name,
                )
            arrays.append(a)
        return cls(arrays[0], arrays[1], tuple(range(6)), tuple(range(6)))

    @property
    def is_3_3(self) -> bool:
        """True for the paper's triangle frame (three joints on each ring)."""
        return self.proximal_ring is not None and self.distal_ring is not None

    @property
    def distal_radius_mm(self) -> float:
        """Largest distance of a distal joint from the distal ring centre, mm."""
        return self._distal_radius_mm

    def distal_joints_world_mm(self, position_mm: ArrayLike, rotation: ArrayLike) -> FloatArray:
        """Distal joints in ``Gxyz`` at a pose (eqs 16-18), shape (..., m, 3), mm."""
        p = np.asarray(position_mm, dtype=np.float64)
        r = np.asarray(rotation, dtype=np.float64)
        # One matrix product beats einsum here by a factor of three on batches of poses.
        out: FloatArray = p[..., None, :] + np.swapaxes(r @ self.distal_joints_mm.T, -1, -2)
        return out

    def struts(
        self, position_mm: ArrayLike, rotation: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The struts at poses, eq 29: ``L_k = |p + R b_k - a_k|``.

        Parameters
        ----------
        position_mm : array_like, shape (..., 3)
            ``GG1``, mm.
        rotation : array_like, shape (..., 3, 3)
            ``[e_u e_v e_w]``.

        Returns
        -------
        arms : ndarray, shape (..., 6, 3)
            ``R b_k``, each strut's distal joint from the ring centre ``G1`` in ``Gxyz``, mm.
        vectors : ndarray, shape (..., 6, 3)
            From each strut's proximal joint to its distal joint, mm.
        lengths : ndarray, shape (..., 6)
            Joint to joint, mm.
        """
        p, r, batch = poses_of(position_mm, rotation)
        arm, v, length = kernels.struts(p, r, self.strut_proximal_mm, self.strut_distal_mm)
        m = length.shape[-1]
        return arm.reshape(batch + (m, 3)), v.reshape(batch + (m, 3)), length.reshape(batch + (m,))

    def strut_vectors_mm(self, position_mm: ArrayLike, rotation: ArrayLike) -> FloatArray:
        """Vectors from each strut's proximal to its distal joint, shape (..., 6, 3), mm."""
        return self.struts(position_mm, rotation)[1]

    def strut_lengths_mm(self, position_mm: ArrayLike, rotation: ArrayLike) -> FloatArray:
        """Strut lengths joint to joint at poses (eq 29), shape (..., 6), mm."""
        return self.struts(position_mm, rotation)[2]


def rigid_fit(local_mm: FloatArray, world_mm: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The rigid motion that best carries ring joints onto measured joint positions.

    ``(p, R)`` minimising ``sum_j |p + R b_j - B_j|^2`` (Kabsch's method: the SVD of the
    cross-covariance of the centred point sets, its reflection removed), batched.

    Parameters
    ----------
    local_mm : ndarray, shape (m, 3)
        The joints ``b_j`` in the ring's own frame, mm.
    world_mm : ndarray, shape (n, m, 3)
        ``n`` sets of positions ``B_j`` in ``Gxyz``, mm.

    Returns
    -------
    (position_mm, rotation) : ndarray (n, 3), ndarray (n, 3, 3)
        Proper rotations.
    """
    # numpy, not a kernel: numba's SVD and determinant took 9 s to compile, for 0.2 ms a plan.
    bc = local_mm.mean(axis=0)
    wc = world_mm.mean(axis=1)
    h = np.einsum("ja,njb->nab", local_mm - bc, world_mm - wc[:, None, :])
    u, _, vt = np.linalg.svd(h)
    v = np.transpose(vt, (0, 2, 1))
    d = np.sign(np.linalg.det(v @ np.transpose(u, (0, 2, 1))))
    fix = np.ones((world_mm.shape[0], 3))
    fix[:, 2] = np.where(d == 0, 1.0, d)
    r: FloatArray = np.einsum("nab,nb,ncb->nac", v, fix, u)
    p: FloatArray = wc - np.einsum("nab,b->na", r, bc)
    return p, r
