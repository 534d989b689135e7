"""A radiograph's scale at the bone, mm per pixel, from one of three calibrations (eq R-0).

An object of known size at the bone's depth (the reference ring, a marker ball taped to the
limb) carries its own magnification: the scale is its size over its size on the image. A DICOM
file's pixel spacing is the spacing at the detector (or as the modality calibrated it): divided
by the magnification factor (source-to-detector over source-to-object distance, > 1 for a
radiograph) it is the spacing at the bone. docs/radiographs.md.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from gsfixator_core.errors import InvalidInputError

__all__ = [
    "MAX_MAGNIFICATION",
    "MIN_CALIBRATION_PX",
    "scale_from_known_length",
    "scale_from_pixel_spacing",
]

#: Fewest pixels between the two points of a calibration: fewer, one pixel of placing error is
#: more than 2 % of the scale.
MIN_CALIBRATION_PX = 50.0
#: Largest magnification factor accepted (a radiograph is about 1.05 to 1.3).
MAX_MAGNIFICATION = 3.0


def scale_from_known_length(
    points_px: ArrayLike, length_mm: float, *, field: str = "calibration"
) -> tuple[float, float]:
    """mm per pixel from two image points a known length apart at the bone (eq R-0a).

    ``s = length_mm / |p2 - p1|`` on both image axes (square pixels): the two ends of the
    ring's projected diameter with the ring's diameter, or of a marker ball's with the ball's.

    Parameters
    ----------
    points_px : array_like, shape (2, 2)
        The two image points, pixels.
    length_mm : float
        Their true distance, mm, > 0.
    field : str
        The quantity the points are, for errors.

    Returns
    -------
    (float, float)
        mm per pixel along the image's x and y axes.
    """
    points = np.asarray(points_px, dtype=np.float64)
    if points.shape != (2, 2) or not np.all(np.isfinite(points)):
        raise InvalidInputError("expected two finite image points", field=field)
    if not (np.isfinite(length_mm) and length_mm > 0):
        raise InvalidInputError(
            f"the known length must be positive, got {length_mm}", field=field + ".mm"
        )
    distance_px = float(np.linalg.norm(points[1] - points[0]))
    if distance_px < MIN_CALIBRATION_PX:
        raise InvalidInputError(
            f"the calibration points are {distance_px:.0f} pixels apart; place them at least "
            f"{MIN_CALIBRATION_PX:g} pixels apart (zoom in on the ring's or the ball's edges)",
            field=field,
            values={"distance_px": distance_px},
        )
    scale = float(length_mm) / distance_px
    return scale, scale


def scale_from_pixel_spacing(
    pixel_spacing_mm: ArrayLike, magnification: float, *, field: str = "calibration"
) -> tuple[float, float]:
    """mm per pixel at the bone from a DICOM pixel spacing and a magnification (eq R-0b).

    ``s_x = spacing_column / M``, ``s_y = spacing_row / M``: DICOM's PixelSpacing (0028,0030)
    is the row spacing (between rows: along y) first, then the column spacing (along x).

    Parameters
    ----------
    pixel_spacing_mm : array_like, shape (2,)
        ``[row spacing, column spacing]``, mm, as the file gives them.
    magnification : float
        The magnification factor at the bone, 1 to :data:`MAX_MAGNIFICATION`.

    Returns
    -------
    (float, float)
        mm per pixel along the image's x and y axes.
    """
    spacing = np.asarray(pixel_spacing_mm, dtype=np.float64)
    if spacing.shape != (2,) or not np.all(np.isfinite(spacing)) or not np.all(spacing > 0):
        raise InvalidInputError(
            "the image has no usable pixel spacing; calibrate on the ring or a marker ball",
            field=field + ".pixel_spacing_mm",
        )
    if not (np.isfinite(magnification) and 1.0 <= magnification <= MAX_MAGNIFICATION):
        raise InvalidInputError(
            f"a magnification factor lies between 1 and {MAX_MAGNIFICATION:g}, got "
            f"{magnification} (about 1.1 for a radiograph of the leg)",
            field=field + ".magnification",
            values={"magnification": float(magnification)},
        )
    return float(spacing[1] / magnification), float(spacing[0] / magnification)
