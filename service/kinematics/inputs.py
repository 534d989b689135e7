"""The core's inputs from a request's: a :class:`gsfixator_core.Frame` and its measurements.

Each layer owns its types: this module translates the service's pydantic models to the core's
dataclasses and computes nothing clinical itself.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from gsfixator_core import Frame, Measurements
from gsfixator_core.errors import InvalidInputError
from gsfixator_core.inputs.rings import RingCatalogue, hole_joints_mm, hole_triangle_sides_mm
from service import schemas

__all__ = ["coordinate_frame", "core_frame", "core_measurements", "planned_frame", "triangle_frame"]


def coordinate_frame(frame: schemas.Frame, rings: RingCatalogue) -> schemas.Frame:
    """The request's frame with catalogue rings given as what their holes make: three holes a ring
    the triangles' sides (:func:`gsfixator_core.inputs.rings.hole_triangle_sides_mm`), six the
    joints (:func:`gsfixator_core.inputs.rings.hole_joints_mm`); a frame of another form as it
    is."""
    if frame.proximal_ring is None or frame.distal_ring is None:
        return frame
    parts = []
    for name, chosen in (
        ("proximal_ring", frame.proximal_ring),
        ("distal_ring", frame.distal_ring),
    ):
        ring = rings.ring(chosen.ring, field=f"frame.{name}.ring")
        parts.append((ring, chosen.labels(), f"frame.{name}.holes"))
    if len(frame.proximal_ring.holes) == 3:
        prox, dist = (
            [float(v) for v in hole_triangle_sides_mm(ring, labels, field=where)]
            for ring, labels, where in parts
        )
        return schemas.Frame(proximal_ring_sides_mm=prox, distal_ring_sides_mm=dist)
    prox_j, dist_j = (
        [[float(v) for v in joint] for joint in hole_joints_mm(ring, labels, field=where)]
        for ring, labels, where in parts
    )
    return schemas.Frame(proximal_joints_mm=prox_j, distal_joints_mm=dist_j)


def core_frame(frame: schemas.Frame) -> Frame:
    """The core's frame from the request's (ring triangles or explicit joints; catalogue rings
    once :func:`coordinate_frame` has read them)."""
    if frame.proximal_ring is not None:
        raise InvalidInputError(
            "rings by their catalogue name are read when a plan is made (POST /v1/plans); "
            "here give the ring triangles or the joints",
            field="frame.proximal_ring",
        )
    if frame.proximal_joints_mm is not None and frame.distal_joints_mm is not None:
        return Frame.from_joints(frame.proximal_joints_mm, frame.distal_joints_mm)
    assert frame.proximal_ring_sides_mm is not None and frame.distal_ring_sides_mm is not None
    return triangle_frame(tuple(frame.proximal_ring_sides_mm), tuple(frame.distal_ring_sides_mm))


@lru_cache(maxsize=256)
def triangle_frame(
    proximal_sides_mm: tuple[float, ...], distal_sides_mm: tuple[float, ...]
) -> Frame:
    """``Frame.from_triangles``, kept for the next request with the same rings (a clinic has
    a few ring sizes; building one costs about 3 % of a plan). Its arrays are made read-only,
    so a frame shared by requests cannot be changed by one of them; a refused triangle raises
    every time (exceptions are not cached)."""
    built = Frame.from_triangles(proximal_sides_mm, distal_sides_mm)
    for holder in (built, built.proximal_ring, built.distal_ring):
        for value in vars(holder).values():
            if isinstance(value, np.ndarray):
                value.flags.writeable = False
    return built


def core_measurements(mounting_case: int, m: schemas.Measurements) -> Measurements:
    """The core's measurements (same names and units as the request's fields)."""
    return Measurements(mounting_case=mounting_case, **m.model_dump(exclude={"bone_end_gap_mm"}))


def planned_frame(plan: schemas.Plan) -> Frame:
    """The core's frame a stored plan was made with: the triangles or joints its catalogue
    rings became when it was planned (``catalogue_frame``: a later catalogue never changes
    it), else its request's frame."""
    return core_frame(plan.catalogue_frame or plan.request.frame)
