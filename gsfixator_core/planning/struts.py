"""Strut hardware: sizes, scale readings, and strut changes along a correction.

A strut size covers joint-to-joint lengths ``min_length_mm..max_length_mm``; its scale shows
``length - reading_offset_mm``, graduated every ``graduation_mm``. A correction whose strut
leaves its size's range needs a strut change: the new strut is set to the current length,
swapped in, then adjusted as scheduled, so the new size must hold both the length before and
the length after that adjustment.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from gsfixator_core.errors import InvalidInputError, StrutRangeError
from gsfixator_core.geometry.rotation import FloatArray


@dataclass(frozen=True)
class StrutSize:
    """One strut size of a catalogue.

    Attributes
    ----------
    name : str
        As printed on the strut and in the prescription.
    min_length_mm, max_length_mm : float
        Shortest and longest length joint to joint, mm.
    reading_offset_mm : float
        Length joint to joint minus the scale reading, mm.
    graduation_mm : float
        Smallest scale division, mm; readings are rounded to it.
    colour : str
        Colour code of the size (CSS colour name or #rrggbb).
    """

    name: str
    min_length_mm: float
    max_length_mm: float
    reading_offset_mm: float
    graduation_mm: float
    colour: str

    def holds(self, length_mm: float) -> bool:
        """Whether a joint-to-joint length is within this size's range."""
        return self.min_length_mm - 1e-9 <= length_mm <= self.max_length_mm + 1e-9


#: Colour of each strut by number (1-6) when the catalogue names none: the scheme numbered
#: strut clips commonly use.
STRUT_COLOURS = ("red", "orange", "yellow", "green", "blue", "violet")


@dataclass(frozen=True)
class StrutCatalogue:
    """The strut hardware available: sizes (shortest first) and what every strut shares.

    Attributes
    ----------
    name : str
    sizes : tuple of StrutSize
    diameter_mm : float
        Outer diameter of a strut body, mm: two strut axes closer than this collide.
    max_joint_angle_deg : float
        Largest angle between a strut and its ring's normal its joints allow, deg.
    joint_length_mm : float
        Length along a strut from each joint centre to where its body (``diameter_mm``)
        begins, mm: the joint and its bolt are slimmer than the body, so two struts on
        neighbouring ring holes may lie closer than ``diameter_mm`` there by design.
    strut_colours : tuple of 6 str
        Colour word of the clip of each strut number 1-6 (``STRUT_COLOURS`` by default).
    """

    name: str
    sizes: tuple[StrutSize, ...]
    diameter_mm: float = 14.0
    max_joint_angle_deg: float = 55.0
    strut_colours: tuple[str, ...] = STRUT_COLOURS
    joint_length_mm: float = 0.0

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> StrutCatalogue:
        """A catalogue from its JSON form ``{"name": ..., "sizes": [{...}, ...]}``."""
        try:
            sizes = tuple(
                StrutSize(
                    name=str(s["name"]),
                    min_length_mm=float(s["min_length_mm"]),
                    max_length_mm=float(s["max_length_mm"]),
                    reading_offset_mm=float(s["reading_offset_mm"]),
                    graduation_mm=float(s["graduation_mm"]),
                    colour=str(s["colour"]),
                )
                for s in data["sizes"]
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"strut catalogue is malformed: {exc}", field="strut_catalogue"
            ) from exc
        for s in sizes:
            values = (s.min_length_mm, s.max_length_mm, s.reading_offset_mm, s.graduation_mm)
            if not all(np.isfinite(v) for v in values) or not (
                0 < s.min_length_mm < s.max_length_mm and s.graduation_mm > 0
            ):
                raise InvalidInputError(
                    f"strut size {s.name!r} needs 0 < min_length_mm < max_length_mm and a "
                    "positive graduation",
                    field="strut_catalogue",
                )
        if not sizes:
            raise InvalidInputError(
                "a strut catalogue needs at least one size", field="strut_catalogue"
            )
        if len({s.name for s in sizes}) != len(sizes):
            raise InvalidInputError("strut size names must be unique", field="strut_catalogue")
        try:
            diameter = float(data.get("diameter_mm", 14.0))
            max_angle = float(data.get("max_joint_angle_deg", 55.0))
            joint_length = float(data.get("joint_length_mm", 0.0))
            colours = tuple(str(c) for c in data.get("strut_colours", STRUT_COLOURS))
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"strut catalogue is malformed: {exc}", field="strut_catalogue"
            ) from exc
        if not (np.isfinite(diameter) and 0 < diameter < 100):
            raise InvalidInputError(
                "a strut catalogue's diameter_mm must lie between 0 and 100 mm",
                field="strut_catalogue",
            )
        if not (np.isfinite(max_angle) and 0 < max_angle < 90):
            raise InvalidInputError(
                "a strut catalogue's max_joint_angle_deg must lie between 0 and 90 deg",
                field="strut_catalogue",
            )
        if not (np.isfinite(joint_length) and 0 <= joint_length < 100):
            raise InvalidInputError(
                "a strut catalogue's joint_length_mm must lie between 0 and 100 mm",
                field="strut_catalogue",
            )
        if len(colours) != 6 or not all(c.strip() for c in colours):
            raise InvalidInputError(
                "a strut catalogue's strut_colours names six colours, one per strut number",
                field="strut_catalogue",
            )
        return cls(
            str(data.get("name", "catalogue")),
            tuple(sorted(sizes, key=lambda s: s.min_length_mm)),
            diameter_mm=diameter,
            max_joint_angle_deg=max_angle,
            strut_colours=colours,
            joint_length_mm=joint_length,
        )

    @classmethod
    def from_file(cls, path: str | Path) -> StrutCatalogue:
        """A catalogue from a JSON file."""
        return cls.from_mapping(json.loads(Path(path).read_text(encoding="utf-8")))

    def index_of(self, name: str) -> int:
        """Position of the size called ``name``."""
        for i, s in enumerate(self.sizes):
            if s.name == name:
                return i
        raise InvalidInputError(
            f"no strut size {name!r} in catalogue {self.name!r}", field="strut_sizes"
        )

    def reading_mm(self, size_index: ArrayLike, length_mm: ArrayLike) -> FloatArray:
        """Scale readings rounded to each size's graduation, mm, broadcast."""
        idx = np.asarray(size_index)
        offset = np.array([s.reading_offset_mm for s in self.sizes])[idx]
        grad = np.array([s.graduation_mm for s in self.sizes])[idx]
        out: FloatArray = np.round((np.asarray(length_mm) - offset) / grad) * grad
        return out

    def length_of_reading_mm(self, size_index: ArrayLike, reading_mm: ArrayLike) -> FloatArray:
        """Joint-to-joint length a reading sets, mm, broadcast."""
        offset = np.array([s.reading_offset_mm for s in self.sizes])[np.asarray(size_index)]
        out: FloatArray = np.asarray(reading_mm, dtype=np.float64) + offset
        return out


@dataclass(frozen=True)
class StrutChange:
    """Swap ``strut`` (1-6) from ``from_size`` to ``to_size`` before adjustment ``step``,
    the new strut set first to ``set_reading_mm`` (the current length), then adjusted."""

    strut: int
    step: int
    from_size: str
    to_size: str
    length_mm: float
    set_reading_mm: float


@dataclass(frozen=True, eq=False)
class StrutAssignment:
    """Which size each strut is at every step, and the changes between.

    Attributes
    ----------
    size_index : ndarray of int, shape (n + 1, 6)
        Catalogue index of each strut's size at each step.
    changes : tuple of StrutChange
    """

    size_index: np.ndarray
    changes: tuple[StrutChange, ...]


def _held(catalogue: StrutCatalogue, lengths: FloatArray) -> np.ndarray:
    """Whether each size holds each length (:meth:`StrutSize.holds`), shape (sizes, steps, 6)."""
    low = np.array([s.min_length_mm for s in catalogue.sizes]) - 1e-9
    high = np.array([s.max_length_mm for s in catalogue.sizes]) + 1e-9
    held: np.ndarray = (low[:, None, None] <= lengths) & (lengths <= high[:, None, None])
    return held


def _runs(held: np.ndarray) -> np.ndarray:
    """How many consecutive lengths from each step on each size holds, shape of ``held``:
    the distance to the next step it does not hold (the steps' count past the last)."""
    steps = held.shape[1]
    step = np.arange(steps)[None, :, None]
    stop = np.where(held, steps, step)
    next_stop = np.minimum.accumulate(stop[:, ::-1], axis=1)[:, ::-1]
    runs: np.ndarray = next_stop - step
    return runs


def assign_struts(
    catalogue: StrutCatalogue,
    lengths_mm: ArrayLike,
    *,
    initial_sizes: Sequence[str] | None = None,
    step_label: Sequence[str] | None = None,
) -> StrutAssignment:
    """Sizes for the six struts along a correction, with the strut changes it needs.

    Each strut starts on ``initial_sizes`` (a revision keeps its parent's struts) or on the
    size that holds its length for the most steps from step 0 (ties: the shorter strut, which
    is stiffer). When the next length leaves the current size, the strut is changed to the
    size that holds both the current and the next length for the most steps ahead (ties: the
    shorter).

    Parameters
    ----------
    lengths_mm : array_like, shape (n + 1, 6)
    step_label : sequence of str, optional
        How to name step i in errors (e.g. "day 12, adjustment 2").

    Raises
    ------
    StrutRangeError
        No size holds a length the correction needs; says which strut and when.
    """
    lengths = np.asarray(lengths_mm, dtype=np.float64)
    steps = lengths.shape[0]
    changes: list[StrutChange] = []

    def when(i: int) -> str:
        return step_label[i] if step_label is not None else f"step {i}"

    def refuse(strut: int, i: int, need: list[float]) -> StrutRangeError:
        shortest = catalogue.sizes[0].min_length_mm
        longest = max(s.max_length_mm for s in catalogue.sizes)
        need_txt = " and ".join(f"{v:.1f} mm" for v in need)
        return StrutRangeError(
            f"strut {strut} would need a length of {need_txt} at {when(i)}, which no strut "
            f"size of catalogue {catalogue.name!r} holds (shortest {shortest:.0f} mm, longest "
            f"{longest:.0f} mm, or no size spans both lengths); choose other ring holes, "
            "another ring height or a staged correction",
            field="correction",
            values={"strut": float(strut), "step": float(i), "length_mm": float(need[-1])},
        )

    held = _held(catalogue, lengths)
    runs = _runs(held)
    struts = np.arange(6)
    if initial_sizes is not None:
        first = np.array([catalogue.index_of(name) for name in initial_sizes], dtype=np.int64)
        missing = ~held[first, 0, struts]
    else:
        # The most steps from step 0, the shorter size of equals (argmax takes the first).
        first = np.argmax(runs[:, 0, :], axis=0)
        missing = runs[first, 0, struts] == 0
    size_index = np.repeat(first[None, :], steps, axis=0)
    # Strut by strut, as the refusals name the first strut that fails: a strut needs work
    # only where no size holds its first length or its size's run ends before the last step.
    for j in np.flatnonzero(missing | (runs[first, 0, struts] < steps)):
        col = lengths[:, j]
        if missing[j]:
            raise refuse(int(j) + 1, 0, [float(col[0])])
        current, i = int(first[j]), 0
        while True:
            end = i + int(runs[current, i, j])
            size_index[i:end, j] = current
            if end >= steps:
                break
            i = end
            ahead = np.where(held[:, i - 1, j], runs[:, i, j], 0)
            new = int(np.argmax(ahead))
            if ahead[new] == 0:
                raise refuse(int(j) + 1, i, [float(col[i - 1]), float(col[i])])
            changes.append(
                StrutChange(
                    strut=int(j) + 1,
                    step=i,
                    from_size=catalogue.sizes[current].name,
                    to_size=catalogue.sizes[new].name,
                    length_mm=float(col[i - 1]),
                    set_reading_mm=float(catalogue.reading_mm(new, col[i - 1])),
                )
            )
            current = new
    changes.sort(key=lambda c: (c.step, c.strut))
    return StrutAssignment(size_index, tuple(changes))
