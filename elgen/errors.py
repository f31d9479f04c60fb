"""Exception types shared by every part of elgen, with the CLI exit code each one maps to."""
from __future__ import annotations


class ElgenError(Exception):
    """Base class. ``exit_code`` is what the ``elgen`` command returns for it."""

    exit_code = 3


class SpecError(ElgenError):
    """Bad input: names the file, the dotted key path and what was expected (exit code 2)."""

    exit_code = 2

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None):
        self.file = None if file is None else str(file)
        self.key = key
        self.reason = message
        super().__init__(self._format())

    def _format(self) -> str:
        where = []
        if self.file:
            where.append(self.file)
        if self.key:
            where.append(f"key '{self.key}'")
        prefix = ": ".join(where)
        return f"{prefix}: {self.reason}" if prefix else self.reason


class ExpressionError(ValueError):
    """A malformed or disallowed expression string; ``position`` is the 0-based column."""

    def __init__(self, message: str, text: str, position: int | None = None):
        self.text = text
        self.position = position
        if position is not None:
            message = f"{message} at column {position + 1} in {text!r}"
        else:
            message = f"{message} in {text!r}"
        super().__init__(message)


class BuildError(ElgenError):
    """Compiler missing or failing; the message includes the compiler's output (exit code 3)."""

    exit_code = 3


class RunError(ElgenError):
    """A run failed at run time (diverged, Zeno guard, ...); partial results are saved (exit code 3)."""

    exit_code = 3
