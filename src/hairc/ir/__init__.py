"""The IR: the contract between the compiler, which writes it, and everything that reads it
(the runtime, the exporters, the viewer, the batch runner). Nothing here imports the compiler
or the runtime.

    types.py       the frozen dataclasses of a compiled style (SI units, every default explicit)
    primitives.py  the vector-field primitives (§3.3): one registry entry each
    falloffs.py    the falloffs (§3.1): one registry entry each
    spec.py        parameter types (dimension, range, choices) that registry entries declare
    formats.py     the file formats read and written
    presets.py     camera and curliness presets
    melanin.py     hair colour from melanin (Chiang et al. 2016)
    limits.py      the budgets
    codec.py       canonical JSON, the validating reader, the hash, the shape fingerprint
    version.py     the IR version
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

# Each name and the submodule that defines it. The package imports a submodule when one of its
# names is first used, so `hairc --version` or a reader of `ir.formats` alone pays for neither
# the dataclasses nor the codec.
_WHERE = {
    **dict.fromkeys(("IDENTITY", "Colour", "Mat4", "Registry", "Vec3"), "base"),
    **dict.fromkeys(
        (
            "IRError",
            "content_hash",
            "format_float",
            "from_json",
            "ir_hash",
            "shape_fingerprint",
            "to_json",
        ),
        "codec",
    ),
    **dict.fromkeys(
        (
            "FALLOFFS",
            "ConstantFalloff",
            "ExponentialFalloff",
            "Falloff",
            "InversePowerFalloff",
            "ProductFalloff",
            "SmoothFalloff",
        ),
        "falloffs",
    ),  # fmt: skip
    **dict.fromkeys(
        (
            "PRIMITIVES",
            "ArcCurrent",
            "Comb",
            "EllipsoidCharge",
            "Gather",
            "LinearCurrent",
            "LineCharge",
            "PointCharge",
            "Primitive",
            "UniformField",
            "VolumeWave",
        ),
        "primitives",
    ),  # fmt: skip
    **dict.fromkeys(("IR_KINDS", "IR_SHAPE", "IR_VERSION"), "version"),
    **dict.fromkeys(("LANDMARKS", "REFERENCE", "REFERENCE_CENTROID", "map_position"), "landmarks"),
    **dict.fromkeys(
        (
            "CAMERA_PRESETS",
            "CURL_PRESETS",
            "OFFSET_PARAMS",
            "AdaptiveStep",
            "BspCut",
            "BspLength",
            "BspNode",
            "BspSplit",
            "BuiltinHead",
            "Camera",
            "Cluster",
            "Collision",
            "ContourPoint",
            "Curl",
            "CurveSweep",
            "DiamondLength",
            "FixedLength",
            "FixedStep",
            "Head",
            "Landmark",
            "MAP_RIM_DEGREES",
            "MapLength",
            "ScalarMap",
            "LengthModel",
            "Light",
            "LOCK_REACH",
            "Locks",
            "Melanin",
            "MeshHead",
            "NoiseScale",
            "Plane",
            "Region",
            "Render",
            "Step",
            "StraightSweep",
            "Style",
            "Sweep",
            "Variation",
            "Wave",
        ),
        "types",
    ),  # fmt: skip
}
__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'hairc.ir' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_WHERE))


if TYPE_CHECKING:
    from .base import IDENTITY, Colour, Mat4, Registry, Vec3  # noqa: F401
    from .codec import (  # noqa: F401
        IRError,
        content_hash,
        format_float,
        from_json,
        ir_hash,
        shape_fingerprint,
        to_json,
    )
    from .falloffs import *  # noqa: F403
    from .primitives import *  # noqa: F403
    from .types import *  # noqa: F403
    from .version import IR_KINDS, IR_SHAPE, IR_VERSION  # noqa: F401
