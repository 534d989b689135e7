"""Rings by catalogue size and hole: the joints a frame built on numbered holes (or tabs) has.

A ring catalogue names each ring (by its size, as it is ordered) with the diameter of the
circle its strut joints sit on and the angle of each hole or tab on it. A frame is then two
rings and the holes the struts are fixed to: three holes a ring for the paper's 3-3 frame (two
struts meeting at each joint), six for a 6-6 frame (strut k on the k-th hole of each ring).

Hole angles are in the ring's own plane, counter-clockwise about the ring normal as the frame's
axes run (docs/conventions.md, "Frames"; z distally). The frame's axes put the first hole on +x
(+u): on the proximal ring that hole is joint A1 (a 3-3 frame) or strut 1's joint (6-6), as
``x passes through joint A1`` asks; so only the angles between the holes count.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gsfixator_core.errors import InvalidInputError
from gsfixator_core.geometry.rotation import FloatArray

__all__ = [
    "Ring",
    "RingCatalogue",
    "hole_joints_mm",
    "hole_triangle_sides_mm",
]

#: Smallest angle between two holes a frame may use, deg (closer joints would touch).
MIN_HOLE_SEPARATION_DEG = 1.0


@dataclass(frozen=True)
class Ring:
    """A ring of the catalogue.

    Attributes
    ----------
    name : str
        As the ring is ordered (unique in its catalogue).
    joint_circle_diameter_mm : float
        Diameter of the circle the strut joints' centres lie on, mm.
    holes : tuple of (str, float)
        Each hole's (or tab's) label and its angle on the ring, deg (counter-clockwise about
        the ring normal).
    """

    name: str
    joint_circle_diameter_mm: float
    holes: tuple[tuple[str, float], ...]

    def hole_angle_deg(self, label: str, *, field: str) -> float:
        """The angle of the hole ``label``, deg; refused (naming ``field``) if the ring has no
        such hole."""
        for name, angle in self.holes:
            if name == label:
                return angle
        raise InvalidInputError(
            f"ring {self.name!r} has no hole {label!r}; its holes are "
            + ", ".join(name for name, _ in self.holes),
            field=field,
        )

    def relative_angles_deg(self, labels: Sequence[str], *, field: str) -> FloatArray:
        """The holes' angles from the first one, each in [0, 360), deg."""
        angles = np.array([self.hole_angle_deg(str(h), field=field) for h in labels])
        relative: FloatArray = np.mod(angles - angles[0], 360.0)
        gaps = np.abs((relative[:, None] - relative[None, :] + 180.0) % 360.0 - 180.0)
        gaps[np.diag_indices(len(labels))] = np.inf
        if np.min(gaps) < MIN_HOLE_SEPARATION_DEG:
            i, j = np.unravel_index(np.argmin(gaps), gaps.shape)
            raise InvalidInputError(
                f"holes {labels[int(i)]!r} and {labels[int(j)]!r} of ring {self.name!r} are "
                f"{float(gaps[i, j]):g} deg apart: each strut joint needs its own hole",
                field=field,
            )
        return relative


def hole_joints_mm(ring: Ring, labels: Sequence[str], *, field: str) -> FloatArray:
    """The joints on ``labels`` in the ring's frame (the first on +x), shape (k, 3), mm:
    ``(r cos a, r sin a, 0)`` with ``r`` half the joint circle and ``a`` each hole's angle
    from the first."""
    a = np.radians(ring.relative_angles_deg(labels, field=field))
    r = ring.joint_circle_diameter_mm / 2.0
    return np.stack([r * np.cos(a), r * np.sin(a), np.zeros_like(a)], axis=-1)


def hole_triangle_sides_mm(ring: Ring, labels: Sequence[str], *, field: str) -> FloatArray:
    """``(s1, s2, s3)`` of the joint triangle on three holes (``s1 = P2P3``, ``s2 = P3P1``,
    ``s3 = P1P2``, eqs 19-28), mm: the chords ``D sin(angle / 2)`` of the joint circle.

    The holes must run counter-clockwise (joint 1, 2, 3, as the paper numbers them) around a
    triangle that holds the ring centre, so that the triangle's circumcentre, where the paper
    puts the ring centre, is the ring's own.
    """
    if len(labels) != 3:
        raise InvalidInputError("a 3-3 frame takes three holes on each ring", field=field)
    _, a2, a3 = ring.relative_angles_deg(labels, field=field)
    arcs = np.array([a3 - a2, 360.0 - a3, a2])  # opposite joints 1, 2, 3
    if not a2 < a3:
        raise InvalidInputError(
            f"the holes {', '.join(map(repr, labels))} of ring {ring.name!r} run clockwise: "
            "list the three holes counter-clockwise (joints 1, 2, 3)",
            field=field,
        )
    if np.max(arcs) > 180.0:
        raise InvalidInputError(
            f"the holes {', '.join(map(repr, labels))} of ring {ring.name!r} lie within "
            f"{360.0 - float(np.max(arcs)):g} deg of the ring: the joint triangle leaves the "
            "ring centre outside it; spread the struts round the ring (no gap over 180 deg)",
            field=field,
        )
    sides: FloatArray = ring.joint_circle_diameter_mm * np.sin(np.radians(arcs) / 2.0)
    return sides


@dataclass(frozen=True)
class RingCatalogue:
    """The rings a hospital uses, by name."""

    name: str
    rings: tuple[Ring, ...]

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> RingCatalogue:
        """A catalogue from its JSON form ``{"name": ..., "rings": [{...}, ...]}``
        (``gsfixator_core/data/ring_catalogue.schema.json``)."""
        try:
            rings = tuple(
                Ring(
                    name=str(r["name"]),
                    joint_circle_diameter_mm=float(r["joint_circle_diameter_mm"]),
                    holes=tuple((str(h["label"]), float(h["angle_deg"])) for h in r["holes"]),
                )
                for r in data["rings"]
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"ring catalogue is malformed: {exc}", field="ring_catalogue"
            ) from exc
        if not rings:
            raise InvalidInputError(
                "a ring catalogue needs at least one ring", field="ring_catalogue"
            )
        if len({r.name for r in rings}) != len(rings):
            raise InvalidInputError("ring names must be unique", field="ring_catalogue")
        for r in rings:
            d = r.joint_circle_diameter_mm
            if not (np.isfinite(d) and 0 < d <= 1000):
                raise InvalidInputError(
                    f"ring {r.name!r} needs a joint circle between 0 and 1000 mm",
                    field="ring_catalogue",
                )
            labels = [label for label, _ in r.holes]
            if len(labels) < 3 or len(set(labels)) != len(labels):
                raise InvalidInputError(
                    f"ring {r.name!r} needs at least three holes with unique labels",
                    field="ring_catalogue",
                )
            if not all(np.isfinite(a) for _, a in r.holes):
                raise InvalidInputError(
                    f"ring {r.name!r} has a hole at a non-finite angle", field="ring_catalogue"
                )
        return cls(str(data.get("name", "catalogue")), rings)

    @classmethod
    def from_file(cls, path: str | Path) -> RingCatalogue:
        """A catalogue from a JSON file."""
        return cls.from_mapping(json.loads(Path(path).read_text(encoding="utf-8")))

    def ring(self, name: str, *, field: str) -> Ring:
        """The ring called ``name``; refused (naming ``field``) if the catalogue has none."""
        for r in self.rings:
            if r.name == name:
                return r
        raise InvalidInputError(
            f"no ring {name!r} in ring catalogue {self.name!r}; it has "
            + ", ".join(repr(r.name) for r in self.rings),
            field=field,
        )
