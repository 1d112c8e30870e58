"""hairc: a compiler for .hair scripts that declare hairstyles (Yu 2001).

The Python API (`hairc.api`, docs/API.md): `hairc.compile(...)` gives the IR, `hairc.grow(ir)`
the groom as numpy arrays, `hairc.render(groom)` a picture, `hairc.export(groom, path)` a file.
They are loaded on first use, so `import hairc` (and `hairc --version`) stays light."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_API = ("CompileError", "Groom", "compile", "export", "grow", "render")

if TYPE_CHECKING:
    from .api import CompileError, Groom, compile, export, grow, render  # noqa: F401


def __getattr__(name: str) -> Any:
    if name in _API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'hairc' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_API])
