"""Errors of the runtime and of file input and output: typed, with a stable code (`hairc.codes`)
and a hint. Only the command line turns them into messages and exit codes (3: an input or
output file, or a resource limit); a user never sees a traceback for them."""

from __future__ import annotations

from . import codes
from .codes import Code


class HaircRuntimeError(Exception):
    """The base of the runtime's errors; each subclass has its code."""

    code: Code

    def __init__(self, message: str, *, hint: str | None = None, path: str | None = None):
        super().__init__(message)
        self.message = message
        self.hint = hint
        self.path = path

    def render(self) -> str:
        where = f"{self.path}: " if self.path else ""
        text = f"{where}error: {self.message}  [{self.code}]"
        if self.hint:
            text += f"\n  hint: {self.hint}"
        return text


class InputError(HaircRuntimeError):
    """A mesh, strand or image file that is missing, unreadable or malformed."""

    code = codes.INPUT_FAILURE


class BudgetError(HaircRuntimeError):
    """A named limit (hairs, vertices, memory, image size) that the job would exceed."""

    code = codes.RESOURCE_LIMIT


class OutputError(HaircRuntimeError):
    """An output file that cannot be written."""

    code = codes.OUTPUT_FAILURE


class DependencyError(HaircRuntimeError):
    """An optional extra (the Mitsuba engine) that is not installed or does not load."""

    code = codes.MISSING_DEPENDENCY
