"""Errors a user can cause. Each carries a message that says what to fix."""

from __future__ import annotations


def shown(text: object, limit: int = 40) -> str:
    """`text` as a message quotes it: cut to `limit` characters, so that a message stays a line."""
    text = str(text)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


NUL_IN_PATH = "the name holds a NUL byte (shown as \\x00), which no file name may: check how it was typed or generated"
"""What to say of a file name with a NUL byte in it, which no file system accepts."""


def printable(text: object) -> str:
    """`text` (a path, say) as a message shows it: control characters (a NUL byte, a newline)
    written as escapes (\\x00, \\n), so that the message stays one line and shows what it holds."""
    text = str(text)
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() or c == " " else ascii(c)[1:-1] for c in text)


class MeojaxError(Exception):
    """Base of every error caused by user input (bad file, bad program, bad request)."""


class MotionFormatError(MeojaxError, ValueError):
    """A motion file that cannot be read or written: names the file and the problem."""

    def __init__(self, path: object, problem: str):
        self.path = str(path)
        self.problem = shown(printable(" ".join(str(problem).split())), 500)  # one line, whatever the file held
        super().__init__(f"{shown(printable(self.path), 300)}: {self.problem}")


class DSLError(MeojaxError, ValueError):
    """An MEO program that does not parse or check, with its position.

    `errors` holds every problem found, in source order, each a DSLError of its own; the error
    itself stands for the first of them (its line, column, message and suggestion). `str()` gives
    each problem on its own line."""

    MAX_REPORTED = 20
    """Problems reported at most; a program with more stops being checked there."""

    def __init__(self, message: str, line: int = 0, column: int = 0, suggestion: str | None = None):
        self.message = message
        self.line = line
        self.column = column
        self.suggestion = suggestion
        where = f"line {line}, column {column}: " if line else ""
        hint = f" ({suggestion})" if suggestion else ""
        self.text = f"{where}{message}{hint}"
        """This problem alone, on one line."""
        self.errors: tuple[DSLError, ...] = (self,)
        super().__init__(self.text)

    @classmethod
    def of(cls, errors: "list[DSLError]") -> "DSLError":
        """One error for several problems: the first in the source, carrying all of them."""
        ordered = sorted(errors, key=lambda e: (e.line, e.column))
        first = ordered[0]
        combined = cls(first.message, first.line, first.column, first.suggestion)
        combined.errors = tuple(ordered)
        return combined

    def __str__(self) -> str:
        return "\n".join(e.text for e in self.errors)


class TranslationError(MeojaxError):
    """An instruction that could not be turned into a valid program."""


class SessionError(MeojaxError):
    """A session directory that cannot be opened or written (a damaged index, a full disk)."""


class EditError(MeojaxError, ValueError):
    """A program that is valid but cannot be applied to this motion (frames out of range, ...)."""
