"""The core's inputs from a request's: a :class:`gsfixator_core.Frame` and its measurements.

Each layer owns its types: this module translates the service's pydantic models to the core's
dataclasses and computes nothing clinical itself.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from gsfixator_core import Frame, Measurements
from service import schemas

__all__ = ["core_frame", "core_measurements", "triangle_frame"]


def core_frame(frame: schemas.Frame) -> Frame:
    """The core's frame from the request's (ring triangles or explicit joints)."""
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
