"""The prescription's plots, laid out once in millimetres for the SVG page and the PDF.

Two figures against the treatment day: the fracture opening's magnitude ``|KG1'|`` (from each
step's stored ``fracture_opening_mm``), and the distal fragment end G1' (each step's stored
``distal_fragment_end_mm``) as three panels: lateral, anterior and distal of the proximal ring
centre when the plan names the side and where A1 points (:mod:`service.render.directions`),
else x, y, z of the proximal ring frame Gxyz. A figure
is a list of drawing primitives (lines, polylines, text) in millimetres with y pointing down:
the HTML draws them as inline SVG with a ``viewBox`` in millimetres, the PDF as vector paths,
so both show the same coordinates and ticks.

Step i >= 1 (adjustment ``slot`` of ``day``, k adjustments a day) is drawn at
``day - 1 + slot / k``: the adjustments of a day end on that day's number; step 0 (the
frame as mounted) is drawn at ``first_day - 1``. Strut changes are dashed vertical lines.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from service.render.directions import limb_directions
from service.schemas import Plan

__all__ = [
    "MM_PER_PT",
    "WIDTH_MM",
    "Anchor",
    "Figure",
    "Label",
    "Line",
    "Polyline",
    "figures",
    "nice_ticks",
    "speed_figure",
    "step_days",
    "tick_label",
]

#: Millimetres per typographic point.
MM_PER_PT = 25.4 / 72

WIDTH_MM = 180.0
_LEFT = 17.0
_RIGHT = 4.0
_TITLE = 10.5
_GAP = 5.0
_BOTTOM = 10.0
_TICK_PT = 7.0

AXIS = "#444444"
GRID = "#d9d9d9"
MARKER = "#8a5a00"  # strut changes: 5.9:1 on white
INK = "#1a1a1a"
SERIES = ("#1f4e8c", "#b83232", "#2f7d32", "#1f4e8c")

Anchor = Literal["start", "middle", "end"]


@dataclass(frozen=True)
class Line:
    """A straight line from (x1, y1) to (x2, y2), mm; ``dash`` > 0 is dashed (mm)."""

    x1: float
    y1: float
    x2: float
    y2: float
    colour: str
    width: float
    dash: float = 0.0


@dataclass(frozen=True)
class Polyline:
    """A data series, mm."""

    points: tuple[tuple[float, float], ...]
    colour: str
    width: float


@dataclass(frozen=True)
class Label:
    """Text whose baseline starts, centres or ends at (x, y), mm."""

    x: float
    y: float
    text: str
    size_pt: float
    anchor: Anchor = "start"
    colour: str = INK
    bold: bool = False


@dataclass(frozen=True)
class Figure:
    """A plot: its size and its primitives (mm, origin top left, y down)."""

    title: str
    width_mm: float
    height_mm: float
    lines: tuple[Line, ...]
    polylines: tuple[Polyline, ...]
    labels: tuple[Label, ...]


def nice_ticks(low: float, high: float, target: int = 5, *, min_step: float = 0.0) -> list[float]:
    """Round tick values (1, 2, 2.5 or 5 times a power of ten) covering ``[low, high]``."""
    if not (math.isfinite(low) and math.isfinite(high)):
        raise ValueError("ticks of a non-finite range")
    if high - low < 1e-9:
        low, high = low - 1.0, high + 1.0
    raw = (high - low) / max(target, 1)
    magnitude = 10 ** math.floor(math.log10(raw))
    step = next(m * magnitude for m in (1, 2, 2.5, 5, 10) if m * magnitude >= raw - 1e-12)
    step = max(step, min_step)
    first = math.floor(low / step + 1e-9)
    last = math.ceil(high / step - 1e-9)
    return [round(i * step, 10) for i in range(first, last + 1)]


def tick_label(value: float, ticks: Sequence[float]) -> str:
    """A tick value with the decimals its tick spacing needs."""
    step = abs(ticks[1] - ticks[0]) if len(ticks) > 1 else 1.0
    decimals = 0
    while decimals < 6 and abs(round(step, decimals) - step) > 1e-9:
        decimals += 1
    text = f"{value:.{decimals}f}"
    return text.lstrip("-") if float(text) == 0 else text


def step_days(plan: Plan) -> list[float]:
    """Where each step is drawn on the day axis (see the module docstring)."""
    per_day = max(plan.schedule.adjustments_per_day, 1)
    first_day = plan.schedule.first_day
    days = []
    for step in plan.steps:
        if step.step == 0:
            days.append(float(first_day - 1))
        else:
            days.append(step.day - 1 + step.slot / per_day)
    return days


@dataclass(frozen=True)
class _Panel:
    label: str
    values: Sequence[float]
    colour: str
    include_zero: bool = False


def _figure(
    title: str,
    days: Sequence[float],
    panels: Sequence[_Panel],
    panel_height: float,
    changes: Sequence[tuple[float, str]],
) -> Figure:
    x0, x1 = min(days), max(days)
    if x1 - x0 < 1.0:
        x1 = x0 + 1.0
    x_ticks = [t for t in nice_ticks(x0, x1, 8, min_step=1.0) if x0 - 1e-9 <= t <= x1 + 1e-9]
    width = WIDTH_MM - _LEFT - _RIGHT
    lines: list[Line] = []
    polylines: list[Polyline] = []
    labels: list[Label] = [Label(0.0, 4.0, title, 8.5, bold=True)]
    top = _TITLE
    for index, panel in enumerate(panels):
        low, high = min(panel.values), max(panel.values)
        if panel.include_zero:
            low, high = min(low, 0.0), max(high, 0.0)
        y_ticks = nice_ticks(low, high, 4)
        y0, y1 = y_ticks[0], y_ticks[-1]

        def px(x: float, _x0: float = x0, _x1: float = x1) -> float:
            return _LEFT + (x - _x0) / (_x1 - _x0) * width

        def py(y: float, _top: float = top, _y0: float = y0, _y1: float = y1) -> float:
            return _top + (1.0 - (y - _y0) / (_y1 - _y0)) * panel_height

        bottom = top + panel_height
        for tick in y_ticks:
            lines.append(Line(_LEFT, py(tick), _LEFT + width, py(tick), GRID, 0.2))
            labels.append(
                Label(_LEFT - 1.5, py(tick) + 0.9, tick_label(tick, y_ticks), _TICK_PT, "end")
            )
        for tick in x_ticks:
            lines.append(Line(px(tick), top, px(tick), bottom, GRID, 0.2))
        for day, text in changes:
            lines.append(Line(px(day), top, px(day), bottom, MARKER, 0.35, dash=1.2))
            if index == 0:
                labels.append(Label(px(day) + 0.8, top + 2.8, text, 6.0, colour=MARKER))
        lines.extend(
            [
                Line(_LEFT, top, _LEFT, bottom, AXIS, 0.3),
                Line(_LEFT, bottom, _LEFT + width, bottom, AXIS, 0.3),
                Line(_LEFT, top, _LEFT + width, top, AXIS, 0.3),
                Line(_LEFT + width, top, _LEFT + width, bottom, AXIS, 0.3),
            ]
        )
        points = tuple(
            (round(px(x), 3), round(py(y), 3)) for x, y in zip(days, panel.values, strict=True)
        )
        polylines.append(Polyline(points, panel.colour, 0.55))
        labels.append(Label(_LEFT + 1.5, top - 1.2, panel.label, 7.5, colour=panel.colour))
        top = bottom + _GAP
    bottom = top - _GAP
    for tick in x_ticks:
        x = _LEFT + (tick - x0) / (x1 - x0) * width
        labels.append(Label(x, bottom + 3.6, tick_label(tick, x_ticks), _TICK_PT, "middle"))
    labels.append(Label(_LEFT + width, bottom + 7.6, "day", _TICK_PT, "end"))
    return Figure(
        title=title,
        width_mm=WIDTH_MM,
        height_mm=round(bottom + _BOTTOM, 3),
        lines=tuple(lines),
        polylines=tuple(polylines),
        labels=tuple(labels),
    )


def figures(plan: Plan) -> tuple[Figure, ...]:
    """The fracture opening and the distal fragment end path, against the day."""
    steps = plan.steps
    days = step_days(plan)
    by_step = {step.step: i for i, step in enumerate(steps)}
    changes = [
        (days[by_step[c.step - 1]], f"strut {c.strut}")
        for c in plan.strut_changes
        if c.step - 1 in by_step
    ]
    opening = [math.hypot(*s.fracture_opening_mm) for s in steps]
    directions = limb_directions(plan)
    if directions is None:
        title = "Distal fragment end G1' in the proximal ring frame Gxyz, mm"
        axes = [("x", (1.0, 0.0, 0.0)), ("y", (0.0, 1.0, 0.0)), ("z", (0.0, 0.0, 1.0))]
    else:
        title = "Distal fragment end G1' from the proximal ring centre, mm"
        axes = [
            ("lateral", tuple(directions.lateral)),
            ("anterior", tuple(directions.anterior)),
            ("distal", tuple(directions.distal)),
        ]
    end = [
        [sum(p * a for p, a in zip(s.distal_fragment_end_mm, axis, strict=True)) for s in steps]
        for _, axis in axes
    ]
    return (
        _figure(
            "Fracture opening |KG1'| (distance between the fragment ends), mm",
            days,
            [_Panel("|KG1'| (mm)", opening, SERIES[0], include_zero=True)],
            42.0,
            changes,
        ),
        _figure(
            title,
            days,
            [_Panel(f"{name} (mm)", end[i], SERIES[i + 1]) for i, (name, _) in enumerate(axes)],
            24.0,
            changes,
        ),
    )


def speed_figure(plan: Plan) -> Figure:
    """The speed of each point of interest (each step's stored ``point_speeds_mm_per_day``,
    in the order of the plan's ``points_of_interest``) against the day, a panel per point."""
    days = step_days(plan)
    by_step = {step.step: i for i, step in enumerate(plan.steps)}
    changes = [
        (days[by_step[c.step - 1]], f"strut {c.strut}")
        for c in plan.strut_changes
        if c.step - 1 in by_step
    ]
    panels = [
        _Panel(
            f"{point.name} (mm/day; limit {point.max_rate_mm_per_day:g})",
            [s.point_speeds_mm_per_day[k] for s in plan.steps],
            SERIES[k % len(SERIES)],
            include_zero=True,
        )
        for k, point in enumerate(plan.points_of_interest)
    ]
    return _figure("Point speeds, mm/day", days, panels, 24.0, changes)
