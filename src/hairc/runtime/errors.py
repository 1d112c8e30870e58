"""Errors the runtime reports to the CLI (never a traceback for the user).

`InputError` is a file that cannot be read or is malformed (exit 3); `BudgetError` is a named
resource limit that a job would exceed (exit 3). Both carry a stable code and a hint."""

from __future__ import annotations


class HaircRuntimeError(Exception):
    code = "E9000"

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

    code = "E9001"


class BudgetError(HaircRuntimeError):
    """A named limit (hairs, vertices, memory, image size) that the job would exceed."""

    code = "E9002"


class OutputError(HaircRuntimeError):
    """An output file that cannot be written."""

    code = "E9003"
