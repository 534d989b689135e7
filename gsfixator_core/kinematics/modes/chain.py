"""The kinematic chain of a 3-3 frame as three joint circles and three triangle constraints.

Geometry (paper eqs 19-29)
--------------------------
The proximal joints ``A1, A2, A3`` (eqs 24-26) lie in the base plane ``z = 0`` of ``Gxyz``; the
distal joints ``B1, B2, B3`` sit on the distal ring at ``G1B_j`` (eqs 19-21), forming the distal
triangle with sides ``b1 = B2B3``, ``b2 = B3B1``, ``b3 = B1B2`` (eqs 22-23). Eq 29 joins them by
the struts ``L1 = A1B1, L2 = A2B1, L3 = A2B2, L4 = A3B2, L5 = A3B3, L6 = A1B3``.

Two struts meet at each distal joint, so ``B_j`` hinges about a base edge:

* ``B1`` about ``A1A2`` (``L1, L2``), ``B2`` about ``A2A3`` (``L3, L4``), ``B3`` about ``A3A1``
  (``L5, L6``).

With the edge ``A_p A_q`` of length ``d``, unit vector ``e = (A_q - A_p) / d``, and struts
``L_a = |B_j A_p|``, ``L_b = |B_j A_q|``, the joint runs on the circle with centre
``C_j = A_p + x_j e``, ``x_j = (L_a^2 - L_b^2 + d^2) / (2 d)``, radius
``rho_j = sqrt(L_a^2 - x_j^2)``, in the plane normal to ``e``::

    B_j(theta_j) = C_j + rho_j (cos theta_j E1_j + sin theta_j E2_j),

where ``(E1_j, E2_j)`` is the outward in-plane normal of the edge and ``k``, both turned about
``e`` by a fixed irrational offset ``omega_j`` (``THETA_OFFSETS_RAD``) so that no solution of a
symmetric frame sits at ``theta_j = pi`` (``t_j = infinity``). The struts cannot meet when
``|L_a - L_b| >= d`` or ``L_a + L_b <= d`` (``rho_j^2 <= 0``): :class:`UnreachableLengthsError`.

The distal triangle closes the chain. Each side is one distance constraint, bilinear in
``(cos theta_i, sin theta_i, 1)`` and ``(cos theta_j, sin theta_j, 1)``::

    F_ij = |B_i - B_j|^2 - b^2 = [c_i, s_i, 1] M_ij [c_j, s_j, 1]^T,
    M_ij[:2, :2] = -2 rho_i rho_j E_i^T E_j,   M_ij[:2, 2] = 2 rho_i E_i^T D,
    M_ij[2, :2] = -2 rho_j E_j^T D,            M_ij[2, 2] = |D|^2 + rho_i^2 + rho_j^2 - b^2,

``D = C_i - C_j``, ``E_j = [E1_j E2_j]``; ``b = b3`` for ``(1, 2)``, ``b1`` for ``(2, 3)``,
``b2`` for ``(3, 1)``. With ``t = tan(theta / 2)``, ``(1 + t^2)(c, s, 1) = (1 - t^2, 2t, 1 + t^2)``
and ``P_ij(t_i, t_j) = (1 + t_i^2)(1 + t_j^2) F_ij`` is biquadratic: P12(t1, t2), P23(t2, t3),
P31(t3, t1).

Branches
--------
For a given ``theta1``, ``F12 = 0`` and ``F31 = 0`` are each linear in ``(cos, sin)`` of the
other angle: two solutions ``theta2`` and two ``theta3`` (:func:`branches`), and ``F23`` on the
four pairs tells which close the triangle.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gsfixator_core import kernels
from gsfixator_core.errors import InvalidInputError, UnreachableLengthsError
from gsfixator_core.geometry.frame import Frame
from gsfixator_core.geometry.rotation import FloatArray

__all__ = [
    "HALF_ANGLE_T",
    "MIN_CIRCLE_RADIUS_MM",
    "THETA_OFFSETS_RAD",
    "BoolArray",
    "ComplexArray",
    "InexactArray",
    "IntArray",
    "JointChain",
    "JointChains",
    "branches",
    "build_chain",
    "build_chains",
    "check_3_3_frame",
    "circle_struts",
    "distal_sides_mm",
    "joint_on_circle",
    "joint_triples",
    "solve_trig",
    "trig_rows",
]

InexactArray = NDArray[np.inexact[Any]]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]
ComplexArray = NDArray[np.complex128]

#: A circle radius ``rho_j`` at or below this means the two struts cannot meet (they would
#: meet only on the line through their proximal joints), mm.
MIN_CIRCLE_RADIUS_MM = 1e-3

#: Offsets ``omega_j`` of the angle origins on the three circles, rad (not rational multiples
#: of pi, so that no root of a symmetric frame sits at ``t = tan(theta / 2) = infinity``).
THETA_OFFSETS_RAD = (np.sqrt(2.0) - 1.0, (np.sqrt(5.0) - 1.0) / 2.0, np.sqrt(3.0) - 1.5)

#: ``(1 + t^2) (c, s, 1) = HALF_ANGLE_T @ (1, t, t^2)``, ``t = tan(theta / 2)``.
HALF_ANGLE_T = np.array([[1.0, 0.0, -1.0], [0.0, 2.0, 0.0], [1.0, 0.0, 1.0]])


@dataclass(frozen=True)
class JointChain:
    """The three circles of the distal joints and the three triangle constraints, in units
    of ``scale`` (all lengths divided by it).

    ``centres[j]``, ``radii[j]``, ``bases[j] = [E1_j E2_j]`` (3x2) describe the circle of
    ``B_{j+1}``; ``m12, m23, m31`` are the matrices ``M_ij`` of the module docstring and
    ``k12, k23, k31 = T^T M_ij T`` the coefficients of ``P_ij`` in monomials ``t_i^a t_j^b``.
    """

    scale: float
    centres: FloatArray
    radii: FloatArray
    bases: FloatArray
    m12: FloatArray
    m23: FloatArray
    m31: FloatArray
    k12: FloatArray
    k23: FloatArray
    k31: FloatArray


@dataclass(frozen=True)
class JointChains:
    """:class:`JointChain` for N length sets: the same fields with a leading axis N (``bases``,
    which depend on the frame only, without), and ``valid``: the two struts of every distal
    joint meet (where false, the other entries are finite but meaningless)."""

    scale: FloatArray
    centres: FloatArray
    radii: FloatArray
    bases: FloatArray
    m12: FloatArray
    m23: FloatArray
    m31: FloatArray
    k12: FloatArray
    k23: FloatArray
    k31: FloatArray
    valid: BoolArray

    def one(self, i: int) -> JointChain:
        """Length set ``i`` as a :class:`JointChain`."""
        return JointChain(
            float(self.scale[i]),
            self.centres[i],
            self.radii[i],
            self.bases,
            self.m12[i],
            self.m23[i],
            self.m31[i],
            self.k12[i],
            self.k23[i],
            self.k31[i],
        )


def check_3_3_frame(frame: Frame) -> None:
    """Refuse a 6-6 frame: the modes are enumerated for the 3-3 frame only (``frame``)."""
    if not frame.is_3_3:
        raise InvalidInputError(
            "assembly modes are enumerated for the 3-3 (triangle) frame only; this frame has "
            "six distinct joints on a ring",
            field="frame",
        )


def distal_sides_mm(frame: Frame) -> FloatArray:
    """``(b1, b2, b3) = (B2B3, B3B1, B1B2)`` from the distal joints (eqs 22-23)."""
    b = frame.distal_joints_mm
    return np.array(
        [
            np.linalg.norm(b[1] - b[2]),
            np.linalg.norm(b[2] - b[0]),
            np.linalg.norm(b[0] - b[1]),
        ]
    )


def circle_struts(frame: Frame) -> list[tuple[int, int, int, int]]:
    """For each distal joint ``B_j``: its struts ``(ka, kb)`` and their proximal joints
    ``(p, q)`` (the hinge edge ``A_p A_q``)."""
    out = []
    for j in range(3):
        ka, kb = (k for k in range(6) if frame.strut_distal_index[k] == j)
        out.append((ka, kb, frame.strut_proximal_index[ka], frame.strut_proximal_index[kb]))
    return out


def build_chains(
    frame: Frame, lengths: FloatArray, offsets: tuple[float, float, float]
) -> JointChains:
    """The joint circles and ``M_ij`` of :class:`JointChain` for N length sets (N, 6) at once,
    with the angle offsets ``omega_j`` given; sets where two struts cannot meet are marked
    invalid (their entries are finite but meaningless)."""
    prox = frame.proximal_joints_mm
    sides = distal_sides_mm(frame)
    ka, kb, ip, iq = (list(c) for c in zip(*circle_struts(frame), strict=True))
    # Frame only: hinge edges A_p A_q (unit e, length d) and the bases (E1_j, E2_j).
    edge = prox[iq] - prox[ip]
    d = np.sqrt((edge * edge).sum(axis=1))
    e = edge / d[:, None]
    normal = np.zeros((3, 3))  # e x k: outward in-plane normal of a counter-clockwise triangle
    normal[:, 0], normal[:, 1] = e[:, 1], -e[:, 0]
    normal /= np.sqrt((normal * normal).sum(axis=1))[:, None]
    cos_w, sin_w = np.cos(offsets)[:, None], np.sin(offsets)[:, None]
    k_hat = np.array([0.0, 0.0, 1.0])
    bases = np.stack([cos_w * normal + sin_w * k_hat, -sin_w * normal + cos_w * k_hat], axis=-1)
    scale, centres, radii, m, k, valid = kernels.chain_matrices(
        kernels.plain(lengths, np.shape(lengths)),
        np.array(ka, dtype=np.int64),
        np.array(kb, dtype=np.int64),
        np.ascontiguousarray(prox[ip]),
        e,
        d,
        np.ascontiguousarray(bases),
        np.ascontiguousarray(sides[[2, 0, 1]]),
        float(max(sides.max(), np.abs(prox).max())),
        MIN_CIRCLE_RADIUS_MM,
        HALF_ANGLE_T,
    )
    return JointChains(
        scale,
        centres,
        radii,
        bases,
        m[:, 0],
        m[:, 1],
        m[:, 2],
        k[:, 0],
        k[:, 1],
        k[:, 2],
        valid,
    )


def build_chain(frame: Frame, lengths: FloatArray) -> JointChain:
    """The joint circles (centre ``C_j``, radius ``rho_j``, basis ``E_j``) and ``M_ij``."""
    chains = build_chains(frame, lengths[None, :], THETA_OFFSETS_RAD)
    if not chains.valid[0]:
        prox = frame.proximal_joints_mm
        for j, (ka, kb, p, q) in enumerate(circle_struts(frame)):
            la, lb = float(lengths[ka]), float(lengths[kb])
            d = float(np.linalg.norm(prox[q] - prox[p]))
            x = (la * la - lb * lb + d * d) / (2.0 * d)
            rho2 = la * la - x * x
            if not (la + lb > d and abs(la - lb) < d) or rho2 <= MIN_CIRCLE_RADIUS_MM**2:
                raise UnreachableLengthsError(
                    f"struts L{ka + 1} = {la:.6g} mm and L{kb + 1} = {lb:.6g} mm cannot meet "
                    f"at distal joint B{j + 1}: their proximal joints A{p + 1} and A{q + 1} "
                    f"are {d:.6g} mm apart, and two struts meet (off the line through their "
                    f"joints) only if |L{ka + 1} - L{kb + 1}| ({abs(la - lb):.6g} mm) < "
                    f"{d:.6g} mm < L{ka + 1} + L{kb + 1} ({la + lb:.6g} mm)",
                    field="strut_lengths_mm",
                    values={
                        f"L{ka + 1}_mm": la,
                        f"L{kb + 1}_mm": lb,
                        f"A{p + 1}A{q + 1}_mm": d,
                    },
                )
    return chains.one(0)


def joint_on_circle(chain: JointChain, j: int, theta: FloatArray) -> FloatArray:
    """``B_j(theta)`` in units of the scale, shape (..., 3)."""
    c, s = np.cos(theta), np.sin(theta)
    e1, e2 = chain.bases[j][:, 0], chain.bases[j][:, 1]
    out: FloatArray = chain.centres[j] + chain.radii[j] * (c[..., None] * e1 + s[..., None] * e2)
    return out


def trig_rows(x: FloatArray) -> FloatArray:
    """``(cos x, sin x, 1)``, shape (..., 3)."""
    # Filled in place: np.stack costs more than the arithmetic on small arrays. The cosine
    # and sine are taken of x itself (contiguous) and copied, as np.stack does.
    out = np.empty(np.shape(x) + (3,))
    out[..., 0] = np.cos(x)
    out[..., 1] = np.sin(x)
    out[..., 2] = 1.0
    return out


def solve_trig(
    alpha: FloatArray, beta: FloatArray, gamma: FloatArray
) -> tuple[FloatArray, BoolArray]:
    """Both solutions of ``alpha cos x + beta sin x + gamma = 0`` and where they exist.

    Returns ``x`` of shape (..., 2) (``+`` and ``-`` branches) and the mask ``|gamma| <= h``,
    ``h = hypot(alpha, beta)``; where the mask is false ``x`` holds the nearest point (the
    double root of the clipped equation), never NaN.
    """
    h = np.hypot(alpha, beta)
    safe = np.where(h > 0, h, 1.0)
    ratio = -gamma / safe
    valid = (h > 0) & (np.abs(ratio) <= 1.0)
    base = np.arctan2(beta, alpha)
    # minimum(maximum()) is what np.clip computes, without its Python wrapper.
    half = np.arccos(np.minimum(np.maximum(ratio, -1.0), 1.0))
    out = np.empty(base.shape + (2,))
    np.add(base, half, out=out[..., 0])
    np.subtract(base, half, out=out[..., 1])
    return out, valid


def branches(
    chain: JointChain, theta1: FloatArray
) -> tuple[FloatArray, FloatArray, BoolArray, FloatArray]:
    """For each ``theta1``: ``theta2`` (n, 2) solving ``F12 = 0``, ``theta3`` (n, 2) solving
    ``F31 = 0``, where both exist (n, 2, 2), and ``F23`` on the four branches, shape
    (n, 2, 2) (index ``[i2, i3]``), ``F23 = |B2 - B3|^2 - b1^2`` in units of the scale
    squared."""
    w1 = trig_rows(theta1)
    row = w1 @ chain.m12  # F12 = row . (c2, s2, 1)
    theta2, ok2 = solve_trig(row[..., 0], row[..., 1], row[..., 2])
    col = w1 @ chain.m31.T  # F31 = (c3, s3, 1) . col
    theta3, ok3 = solve_trig(col[..., 0], col[..., 1], col[..., 2])
    w2 = trig_rows(theta2)
    w3 = trig_rows(theta3)
    f23 = np.einsum("...ia,ab,...jb->...ij", w2, chain.m23, w3)
    valid = np.broadcast_to((ok2 & ok3)[..., None, None], f23.shape)
    return theta2, theta3, valid, f23


def joint_triples(
    chain: JointChain, theta1: FloatArray, theta2: FloatArray, theta3: FloatArray
) -> FloatArray:
    """``(B1, B2, B3)`` in mm for angle triples, shape (n, 3, 3)."""
    return chain.scale * np.stack(
        [
            joint_on_circle(chain, 0, theta1),
            joint_on_circle(chain, 1, theta2),
            joint_on_circle(chain, 2, theta3),
        ],
        axis=-2,
    )
