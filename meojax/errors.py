"""Errors a user can cause. Each carries a message that says what to fix."""

from __future__ import annotations


class MeojaxError(Exception):
    """Base of every error caused by user input (bad file, bad program, bad request)."""


class MotionFormatError(MeojaxError, ValueError):
    """A motion file that cannot be read or written: names the file and the problem."""

    def __init__(self, path: object, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class DSLError(MeojaxError, ValueError):
    """An MEO program that does not parse or check, with its position."""

    def __init__(self, message: str, line: int = 0, column: int = 0, suggestion: str | None = None):
        self.message = message
        self.line = line
        self.column = column
        self.suggestion = suggestion
        where = f"line {line}, column {column}: " if line else ""
        hint = f" ({suggestion})" if suggestion else ""
        super().__init__(f"{where}{message}{hint}")


class TranslationError(MeojaxError):
    """An instruction that could not be turned into a valid program."""


class EditError(MeojaxError, ValueError):
    """A program that is valid but cannot be applied to this motion (frames out of range, ...)."""
