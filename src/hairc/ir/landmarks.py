"""The head's landmarks: named places every head has, shared by the compiler and the runtime.

A landmark is defined by its place on the §2 scalp map: the point where the ray from the scalp
centroid at (azimuth, polar) leaves the head, outermost. The compiler reads `head.NAME` as the
landmark's point on the *reference head* (the built-in head, `REFERENCE`), so a style is written
in the reference head's frame; the runtime measures the same landmarks on the head a style
grows on (or takes them from `mesh(..., landmarks: landmarks(NAME: point, ...))`) and fits the
reference head onto it (`runtime/landmarks.py`), so the groom follows the head it is grown on.

`REFERENCE` holds the built-in head's landmark points to 10 um (tests/test_landmarks.py measures
them again), and `REFERENCE_CENTROID` its scalp centroid, from which a point's map position is
measured (`map_position`: a point of a region's contour may be a point of the head's frame)."""

from __future__ import annotations

import math

# name -> (azimuth, polar) in degrees on the scalp map, and what it marks
LANDMARKS: dict[str, tuple[float, float, str]] = {
    "crown": (0.0, 0.0, "the top of the head"),
    "forehead": (0.0, 48.0, "the middle of the front hairline"),
    "left_temple": (60.0, 72.0, "the character's left temple, at the hairline"),
    "right_temple": (300.0, 72.0, "the right temple"),
    "left_ear": (90.0, 110.0, "the outside of the left ear"),
    "right_ear": (270.0, 110.0, "the outside of the right ear"),
    "back": (180.0, 60.0, "the back of the head, halfway down"),
    "nape": (180.0, 110.0, "the nape, at the hairline"),
}

REFERENCE_CENTROID = (0.0, -0.00044, -0.00854)  # the built-in head's scalp centroid, metres

# the built-in head's landmarks, metres (x left, y up, z front)
REFERENCE: dict[str, tuple[float, float, float]] = {
    "crown": (0.0, 0.088, -0.00854),
    "forehead": (0.0, 0.06893, 0.0685),
    "left_temple": (0.06662, 0.02456, 0.02993),
    "right_temple": (-0.06662, 0.02456, 0.02993),
    "left_ear": (0.08402, -0.03102, -0.00854),
    "right_ear": (-0.08403, -0.03102, -0.00854),
    "back": (0.0, 0.04705, -0.0908),
    "nape": (0.0, -0.03326, -0.09872),
}


def direction(azimuth_deg: float, polar_deg: float) -> tuple[float, float, float]:
    """The unit direction from the scalp centroid of a scalp-map position (degrees)."""
    a, p = math.radians(azimuth_deg), math.radians(polar_deg)
    return (math.sin(p) * math.sin(a), math.cos(p), math.sin(p) * math.cos(a))


def map_position(point: tuple[float, float, float]) -> tuple[float, float]:
    """(azimuth, polar) in radians of a point of the reference head's frame: the direction from
    the reference scalp centroid (azimuth in [0, 2 pi))."""
    d = [p - c for p, c in zip(point, REFERENCE_CENTROID, strict=True)]
    r = math.sqrt(sum(x * x for x in d))
    if r < 1e-9:
        raise ValueError("the scalp centroid itself has no place on the scalp map")
    azimuth = math.atan2(d[0], d[2]) % (2.0 * math.pi)
    polar = math.acos(max(-1.0, min(1.0, d[1] / r)))
    return azimuth, polar
