"""The IR: the contract between the compiler, which writes it, and everything that reads it
(the runtime, the exporters, the viewer, the batch runner). Nothing here imports the compiler
or the runtime.

    types.py       the frozen dataclasses of a compiled style (SI units, every default explicit)
    primitives.py  the vector-field primitives (§3.3): one registry entry each
    falloffs.py    the falloffs (§3.1): one registry entry each
    spec.py        parameter types (dimension, range, choices) that registry entries declare
    formats.py     the file formats read and written
    presets.py     camera and curliness presets
    limits.py      the budgets
    codec.py       canonical JSON, the validating reader, the hash, the shape fingerprint
    version.py     the IR version
"""

from .base import IDENTITY, Colour, Mat4, Registry, Vec3
from .codec import IRError, format_float, from_json, ir_hash, shape_fingerprint, to_json
from .falloffs import (
    FALLOFFS,
    ConstantFalloff,
    ExponentialFalloff,
    Falloff,
    InversePowerFalloff,
    ProductFalloff,
    SmoothFalloff,
)
from .primitives import (
    PRIMITIVES,
    ArcCurrent,
    Comb,
    EllipsoidCharge,
    LinearCurrent,
    LineCharge,
    PointCharge,
    Primitive,
    UniformField,
    VolumeWave,
)
from .types import *  # noqa: F403 - the IR's dataclasses are its vocabulary
from .types import __all__ as _type_names
from .version import IR_KINDS, IR_SHAPE, IR_VERSION

__all__ = [
    *_type_names,
    "FALLOFFS",
    "IDENTITY",
    "IR_KINDS",
    "IR_SHAPE",
    "IR_VERSION",
    "PRIMITIVES",
    "ArcCurrent",
    "Colour",
    "Comb",
    "ConstantFalloff",
    "EllipsoidCharge",
    "ExponentialFalloff",
    "Falloff",
    "IRError",
    "InversePowerFalloff",
    "LineCharge",
    "LinearCurrent",
    "Mat4",
    "PointCharge",
    "Primitive",
    "ProductFalloff",
    "Registry",
    "SmoothFalloff",
    "UniformField",
    "Vec3",
    "VolumeWave",
    "format_float",
    "from_json",
    "ir_hash",
    "shape_fingerprint",
    "to_json",
]
