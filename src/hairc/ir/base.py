"""What every part of the IR shares: vector and matrix value types, and the registry that
holds one family of kinds (primitives, falloffs) under their names."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated, Generic, TypeVar

Vec3 = tuple[float, float, float]
Mat4 = Annotated[tuple[float, ...], 16]  # 16 floats, row-major, local -> world
Colour = tuple[float, float, float]  # sRGB-encoded, 0..1

IDENTITY: tuple[float, ...] = (
    1.0, 0.0, 0.0, 0.0,
    0.0, 1.0, 0.0, 0.0,
    0.0, 0.0, 1.0, 0.0,
    0.0, 0.0, 0.0, 1.0,
)  # fmt: skip

T = TypeVar("T", bound=type)


class Registry(Generic[T]):
    """The kinds of one family, each registered once under its name (`cls.kind`) with a stable
    kernel code (`cls.code`, -1 for a kind no kernel branches on). Everything else (the
    checker's schema, lowering, `from_json`, the docs' tables, the kernels' packing) is
    derived from the registered classes."""

    def __init__(self, family: str):
        self.family = family
        self._by_kind: dict[str, T] = {}

    def register(self, cls: T) -> T:
        kind = cls.kind  # type: ignore[attr-defined]
        code = cls.code  # type: ignore[attr-defined]
        if not kind or kind in self._by_kind:
            raise ValueError(f"{self.family} kind {kind!r} registered twice or unnamed")
        if code >= 0 and code in {c.code for c in self._by_kind.values()}:  # type: ignore[attr-defined]
            raise ValueError(f"{self.family} code {code} registered twice")
        self._by_kind[kind] = cls
        return cls

    def __getitem__(self, kind: str) -> T:
        return self._by_kind[kind]

    def get(self, kind: str) -> T | None:
        return self._by_kind.get(kind)

    def __contains__(self, kind: object) -> bool:
        return kind in self._by_kind

    def __iter__(self) -> Iterator[T]:
        return iter(self._by_kind.values())

    def __len__(self) -> int:
        return len(self._by_kind)

    def kinds(self) -> tuple[str, ...]:
        return tuple(self._by_kind)
