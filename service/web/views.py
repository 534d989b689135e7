"""The AP and lateral views of a plan: both rings, the six struts and both bone fragments.

Everything drawn comes from the stored plan: the proximal ring's joints from its frame, and
at each step the distal ring centre G1 (``distal_ring_center_mm``), its joints
(``distal_joints_mm``), its orientation (``rotation_deg``, rot[gamma, eta, alpha] of paper
eq 7) and the distal fragment end G1' (``distal_fragment_end_mm``). The proximal fragment end
K is G1' less the stored fracture opening KG1'; the proximal fragment runs from K through
its centre G' = (q_x, q_y, 0) on the proximal ring plane. The distal fragment is rigid with
the distal ring: at the last step, the corrected pose, it lies on the proximal fragment's
axis, and at every other step it is that axis carried by the ring's rotation, from G1' over
its length c (``distal_fragment_length_mm``) to the distal ring plane and beyond.

The views are the radiographs' (docs/conventions.md, "The views"): when the plan names the
side and where A1 points (:mod:`service.render.directions`), the AP view is the patient's
coronal plane seen from the front and the lateral view the sagittal plane seen from the
limb's lateral side, proximal up, whatever the mounting. A point's SVG coordinates are its
Gxyz coordinates (mm, the SVG's user units) along the view's ``across`` and ``down`` unit
vectors. A plan given in the paper's measurements alone is drawn in the proximal ring frame:
along y (x to the right) and along x (y to the right), z down. The page embeds :func:`scene`
as JSON; its script moves the distal ring and fragment along the steps with the same
projection.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from gsfixator_core import rot_matrix
from gsfixator_core.geometry.rotation import FloatArray
from service.kinematics.inputs import planned_frame
from service.render.directions import LimbDirections, limb_directions
from service.render.view import rows
from service.schemas import Plan

__all__ = [
    "RING_POINTS",
    "STRUT_COLOURS",
    "VIEWS",
    "Drawing",
    "Overlay",
    "PathLine",
    "Strut",
    "View",
    "drawing",
    "overlay",
    "plan_views",
    "project",
    "ring_points",
    "scene",
]

#: Strut colours, struts 1-6 (the usual colour code of hexapod struts): name and CSS colour.
STRUT_COLOURS: Final = (
    ("red", "#d7263d"),
    ("orange", "#f28705"),
    ("yellow", "#e0b700"),
    ("green", "#2a9d3f"),
    ("blue", "#1f66d1"),
    ("violet", "#8e3fd6"),
)
#: Points of a ring's outline.
RING_POINTS: Final = 48
_MARGIN_MM: Final = 12.0


Vector = tuple[float, float, float]


@dataclass(frozen=True)
class View:
    """A projection: the Gxyz unit vectors drawn to the right (``across``) and down
    (``down``), and the words at the drawing's edges.

    Attributes
    ----------
    name : str
        ``ap`` or ``lateral`` (the element ids of the page).
    title : str
        What the view is, as its caption and SVG title say it.
    across, down : tuple of 3 floats
        Unit vectors in Gxyz: a point's SVG x is ``point . across``, its y ``point . down``.
    left, right, top, bottom : str
        The direction each edge of the drawing faces (e.g. "medial", "proximal").
    side : str or None
        The film's side marker, "R" or "L"; None when the plan does not name the side.
    """

    name: str
    title: str
    across: Vector
    down: Vector
    left: str
    right: str
    top: str = "proximal"
    bottom: str = "distal"
    side: str | None = None


#: The ring-frame views of a plan that does not name the side and where A1 points.
VIEWS: Final = (
    View(
        "ap",
        "View along y of the proximal ring frame (x to the right)",
        (1.0, 0.0, 0.0),
        (0.0, 0.0, 1.0),
        "-x",
        "+x",
    ),
    View(
        "lateral",
        "View along x of the proximal ring frame (y to the right)",
        (0.0, 1.0, 0.0),
        (0.0, 0.0, 1.0),
        "-y",
        "+y",
    ),
)


def _vector(values: FloatArray) -> Vector:
    x, y, z = (round(float(v), 12) + 0.0 for v in values)
    return (x, y, z)


def _word(across: FloatArray, positive: FloatArray, word: str, opposite: str) -> str:
    return word if float(across @ positive) > 0 else opposite


def anatomical_views(directions: LimbDirections) -> tuple[View, View]:
    """The AP view (coronal plane, from the front) and the lateral view (sagittal plane, from
    the lateral side) of a limb, proximal up."""
    ap, lateral = directions.ap_across, directions.lateral_across
    marker = "R" if directions.side == "right" else "L"
    limb = f"{directions.side} limb"
    return (
        View(
            "ap",
            f"AP view, coronal plane seen from the front ({limb})",
            _vector(ap),
            _vector(directions.distal),
            _word(-ap, directions.lateral, "lateral", "medial"),
            _word(ap, directions.lateral, "lateral", "medial"),
            side=marker,
        ),
        View(
            "lateral",
            f"Lateral view, sagittal plane seen from the lateral side ({limb})",
            _vector(lateral),
            _vector(directions.distal),
            _word(-lateral, directions.anterior, "anterior", "posterior"),
            _word(lateral, directions.anterior, "anterior", "posterior"),
            side=marker,
        ),
    )


def plan_views(plan: Plan) -> tuple[View, View]:
    """The AP and lateral views of ``plan``: as the radiographs show the limb when the plan
    names the side and where A1 points, else :data:`VIEWS` (the ring frame)."""
    directions = limb_directions(plan)
    return VIEWS if directions is None else anatomical_views(directions)


def _unit(vector: FloatArray, fallback: Sequence[float]) -> FloatArray:
    norm = float(np.linalg.norm(vector))
    if not math.isfinite(norm) or norm < 1e-9:
        return np.asarray(fallback, dtype=np.float64)
    out: FloatArray = vector / norm
    return out


def _rounded(values: Any) -> Any:
    return np.round(np.asarray(values, dtype=np.float64), 4).tolist()


def scene(plan: Plan) -> dict[str, Any]:
    """What the views draw, in Gxyz (mm): the fixed proximal part and one pose per step.

    Returns a JSON-able mapping: ``proximal`` (``joints``, ring ``centre``/``u``/``v``,
    ``fragment`` [K, far end], ``K``), ``struts`` (each strut's proximal and distal joint
    index), ``views`` (name, ``across`` and ``down`` of each of :func:`plan_views`), ``changes``
    (each strut change's pose index and words, for the slider's marks) and
    ``poses``, one per step: ``step``, ``day``, ``slot``, ``date``, ``centre`` (G1, as
    stored), ``rotation_deg`` (as stored), ``joints`` (as stored), ``end`` (G1', as stored),
    ``far`` (the distal fragment's other end), ``u`` and ``v`` (the distal ring's in-plane
    axes scaled to its radius), ``readings`` (struts 1-6 as the schedule prints them) and
    ``changes`` (the struts swapped before this adjustment).
    """
    frame = planned_frame(plan)
    proximal = np.asarray(frame.proximal_joints_mm, dtype=np.float64)
    distal_radius = float(np.max(np.linalg.norm(frame.distal_joints_mm[:, :2], axis=-1)))
    proximal_radius = float(np.max(np.linalg.norm(proximal[:, :2], axis=-1)))
    first, last = plan.steps[0], plan.steps[-1]
    k_end = np.asarray(first.distal_fragment_end_mm) - np.asarray(first.fracture_opening_mm)
    m = plan.request.measurements
    centre_of_proximal = np.array([m.q_x_mm or 0.0, m.q_y_mm or 0.0, 0.0])
    proximal_axis = _unit(k_end - centre_of_proximal, (0.0, 0.0, 1.0))
    b = plan.proximal_fragment_length_mm
    c = plan.distal_fragment_length_mm
    beyond_proximal = k_end - proximal_axis * (
        float(np.linalg.norm(k_end - centre_of_proximal)) + 0.35 * b
    )
    final_rotation = rot_matrix(*np.radians(last.rotation_deg))
    axis_in_ring = final_rotation.T @ proximal_axis
    readings = {row.step: [cell.reading for cell in row.cells] for row in rows(plan)}
    changed: dict[int, list[int]] = {}
    for change in plan.strut_changes:
        changed.setdefault(change.step, []).append(change.strut)
    poses = []
    for step in plan.steps:
        rotation = rot_matrix(*np.radians(step.rotation_deg))
        axis = rotation @ axis_in_ring
        end = np.asarray(step.distal_fragment_end_mm)
        poses.append(
            {
                "step": step.step,
                "day": step.day,
                "slot": step.slot,
                "date": None if step.date is None else step.date.isoformat(),
                "centre": list(step.distal_ring_center_mm),
                "rotation_deg": list(step.rotation_deg),
                "joints": [list(joint) for joint in step.distal_joints_mm],
                "end": list(step.distal_fragment_end_mm),
                "far": _rounded(end + axis * 1.35 * c),
                "u": _rounded(rotation[:, 0] * distal_radius),
                "v": _rounded(rotation[:, 1] * distal_radius),
                "readings": readings.get(step.step, []),
                "changes": changed.get(step.step, []),
            }
        )
    return {
        "proximal": {
            "joints": _rounded(proximal),
            "centre": [0.0, 0.0, 0.0],
            "u": [proximal_radius, 0.0, 0.0],
            "v": [0.0, proximal_radius, 0.0],
            "K": _rounded(k_end),
            "fragment": [_rounded(k_end), _rounded(beyond_proximal)],
        },
        "struts": [
            [int(p), int(d)]
            for p, d in zip(frame.strut_proximal_index, frame.strut_distal_index, strict=True)
        ],
        "views": [
            {"name": v.name, "across": list(v.across), "down": list(v.down)}
            for v in plan_views(plan)
        ],
        "poses": poses,
        "changes": [
            {
                "index": index,
                "words": f"day {step.day}, before adjustment {step.step}: strut "
                + ", ".join(str(k) for k in changed[step.step]),
            }
            for index, step in enumerate(plan.steps)
            if step.step in changed
        ],
    }


def project(point: Sequence[float], view: View) -> tuple[float, float]:
    """A Gxyz point (mm) in a view's SVG coordinates (mm): along ``across`` and ``down``."""
    x = sum(float(p) * a for p, a in zip(point, view.across, strict=True))
    y = sum(float(p) * d for p, d in zip(point, view.down, strict=True))
    return x, y


def ring_points(
    centre: Sequence[float], u: Sequence[float], v: Sequence[float], view: View
) -> list[tuple[float, float]]:
    """The outline of a ring (``centre + cos t u + sin t v``) in a view."""
    out = []
    for i in range(RING_POINTS):
        t = 2 * math.pi * i / RING_POINTS
        point = [centre[a] + math.cos(t) * u[a] + math.sin(t) * v[a] for a in range(3)]
        out.append(project(point, view))
    return out


def _points(points: Sequence[tuple[float, float]]) -> str:
    return " ".join(f"{x:.3f},{y:.3f}" for x, y in points)


@dataclass(frozen=True)
class Strut:
    """A strut as drawn: its number, colour, and end points in the view."""

    number: int
    colour_name: str
    colour: str
    x1: float
    y1: float
    x2: float
    y2: float


@dataclass(frozen=True)
class PathLine:
    """A polyline of a path over the steps."""

    label: str
    css_class: str
    points: str


@dataclass(frozen=True)
class Drawing:
    """One view of a plan at one step, as the server draws it before any script runs."""

    view: View
    view_box: str
    proximal_ring: str
    proximal_joints: tuple[tuple[float, float], ...]
    proximal_fragment: tuple[float, float, float, float]
    k_end: tuple[float, float]
    distal_ring: str
    distal_centre: tuple[float, float]
    distal_joints: tuple[tuple[float, float], ...]
    distal_fragment: tuple[float, float, float, float]
    fragment_end: tuple[float, float]
    target_ring: str
    struts: tuple[Strut, ...]
    paths: tuple[PathLine, ...]


def _box(points: Sequence[tuple[float, float]], view: View, down_range: tuple[float, float]) -> str:
    xs = [x for x, _ in points]
    low, high = min(xs) - _MARGIN_MM, max(xs) + _MARGIN_MM
    top, bottom = down_range[0] - _MARGIN_MM, down_range[1] + _MARGIN_MM
    return f"{low:.2f} {top:.2f} {high - low:.2f} {bottom - top:.2f}"


def _all_points(data: dict[str, Any], view: View) -> list[tuple[float, float]]:
    p = data["proximal"]
    points = ring_points(p["centre"], p["u"], p["v"], view)
    points += [project(j, view) for j in p["joints"]]
    points += [project(q, view) for q in p["fragment"]]
    for pose in data["poses"]:
        points += ring_points(pose["centre"], pose["u"], pose["v"], view)[:: RING_POINTS // 8]
        points += [project(pose["end"], view), project(pose["far"], view)]
    return points


def drawing(
    data: dict[str, Any], step_index: int, view: View, *, box: str | None = None
) -> Drawing:
    """A view of :func:`scene` ``data`` at the step of index ``step_index``."""
    p = data["proximal"]
    pose = data["poses"][step_index]
    target = data["poses"][-1]
    points = _all_points(data, view)
    downs = [y for _, y in points]
    proximal_joints = tuple(project(j, view) for j in p["joints"])
    distal_joints = tuple(project(j, view) for j in pose["joints"])
    struts = []
    for k, (pi, di) in enumerate(data["struts"]):
        (x1, y1), (x2, y2) = proximal_joints[pi], distal_joints[di]
        name, colour = STRUT_COLOURS[k]
        struts.append(Strut(k + 1, name, colour, x1, y1, x2, y2))
    (kx, ky), (fx, fy) = project(p["fragment"][0], view), project(p["fragment"][1], view)
    (ex, ey), (gx, gy) = project(pose["end"], view), project(pose["far"], view)
    return Drawing(
        view=view,
        view_box=box or _box(points, view, (min(downs), max(downs))),
        proximal_ring=_points(ring_points(p["centre"], p["u"], p["v"], view)),
        proximal_joints=proximal_joints,
        proximal_fragment=(kx, ky, fx, fy),
        k_end=(kx, ky),
        distal_ring=_points(ring_points(pose["centre"], pose["u"], pose["v"], view)),
        distal_centre=project(pose["centre"], view),
        distal_joints=distal_joints,
        distal_fragment=(ex, ey, gx, gy),
        fragment_end=(ex, ey),
        target_ring=_points(ring_points(target["centre"], target["u"], target["v"], view)),
        struts=tuple(struts),
        paths=(
            PathLine(
                "path of the distal fragment end G1'",
                "path-end",
                _points([project(q["end"], view) for q in data["poses"]]),
            ),
            PathLine(
                "path of the distal ring centre G1",
                "path-centre",
                _points([project(q["centre"], view) for q in data["poses"]]),
            ),
        ),
    )


@dataclass(frozen=True)
class Overlay:
    """Two plans in one view: each plan's drawing at its last step, in one box."""

    view: View
    view_box: str
    first: Drawing
    second: Drawing
    first_start: Drawing
    second_start: Drawing


def overlay(first: dict[str, Any], second: dict[str, Any], view: View) -> Overlay:
    """Both plans' paths and final poses in one view (a box that holds both)."""
    points = _all_points(first, view) + _all_points(second, view)
    downs = [y for _, y in points]
    box = _box(points, view, (min(downs), max(downs)))
    return Overlay(
        view=view,
        view_box=box,
        first=drawing(first, len(first["poses"]) - 1, view, box=box),
        second=drawing(second, len(second["poses"]) - 1, view, box=box),
        first_start=drawing(first, 0, view, box=box),
        second_start=drawing(second, 0, view, box=box),
    )
