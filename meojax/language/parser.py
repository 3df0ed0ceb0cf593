"""MEO text -> `Program`: Lark parses with grammar/meo.lark, a Transformer builds the dataclass tree,
and a parse failure becomes a `DSLError` that says what was expected where.

The grammar is `grammar/meo.lark` at the top of the repository, its only copy in git; a built
package carries it as `meojax/language/meo.lark` (setup.py copies it in), read from there outside
a checkout (`GRAMMAR_PATH`)."""

from __future__ import annotations

import functools
import importlib.resources
import re
import unicodedata
from collections.abc import Iterable, Sequence
from pathlib import Path

from lark import Lark, Token, Transformer, v_args
from lark.exceptions import UnexpectedInput, UnexpectedToken, VisitError
from lark.tree import Meta

from meojax.errors import DSLError, MeojaxError, shown
from meojax.limits import MAX_PROGRAM_CHARACTERS

from . import ast
from .checks import check, did_you_mean, join_or
from .vocabulary import (
    AMOUNT_LEVELS, CONTACTS, GROUPS, JOINT_ALIASES, JOINT_WORDS, KEYWORDS, LIMBS, QUERIES, RELATIONS,
    ROTATE_DIRECTIONS, STATEMENTS, TEMPOS, TRANSLATE_DIRECTIONS, UNITS,
)


def _grammar_path():
    """grammar/meo.lark of the checkout this module is in (an editable install: edits to it count at
    once), else the copy an installed package carries beside this module."""
    root = Path(__file__).resolve().parents[2]
    if (root / "pyproject.toml").is_file() and (root / "grammar" / "meo.lark").is_file():
        return root / "grammar" / "meo.lark"
    return importlib.resources.files(__package__) / "meo.lark"


GRAMMAR_PATH = _grammar_path()
"""The grammar file: a `Path` (a `Traversable` were the package zipped; `.read_text()` is all that
meojax asks of it)."""


def _grammar_text() -> str:
    try:
        return GRAMMAR_PATH.read_text(encoding="utf-8")
    except OSError as e:
        raise MeojaxError(f"the MEO grammar is missing ({GRAMMAR_PATH}: {e.strerror or e}): reinstall meojax") from None


@functools.cache
def grammar(strict: bool = False) -> Lark:
    """The MEO grammar, compiled once.

    strict: also prove that the grammar has no LALR conflict and that no two terminals a state
    can lex match the same text (lark's strict mode, with interegular: 0.8 s, paid by the test
    that builds it so). A grammar that passes it parses the same without it, so the one a
    program is parsed with skips the proof."""
    if strict:
        return Lark(_grammar_text(), parser="lalr", strict=True, propagate_positions=True)
    import lark.lexer

    proving = lark.lexer.has_interegular
    lark.lexer.has_interegular = False  # the collision proof; lark has no option for it
    try:
        return Lark(_grammar_text(), parser="lalr", propagate_positions=True)
    finally:
        lark.lexer.has_interegular = proving


def parse(text: str, *, session_names: Sequence[str] | None = None) -> ast.Program:
    """Parse and check an MEO program.

    session_names: the motions already in the session, so that `load` must name one of them and
    `save` the next free `motion_N`. None: outside a session, where the only motion is the input,
    `motion_0`.

    Raises DSLError (line, column, message, suggestion) at the first problem in the source,
    carrying every problem found (`DSLError.errors`).
    """
    program = parse_syntax(text)
    check(program, session_names=session_names)
    return program


def parse_syntax(text: str) -> ast.Program:
    """The syntax tree of `text`, without the checks of `parse` (for tools that inspect programs)."""
    if len(text) > MAX_PROGRAM_CHARACTERS:
        raise DSLError(f"the program is {len(text):,} characters long; MEO programs are at most "
                       f"{MAX_PROGRAM_CHARACTERS:,}", 1, 1, "a program is a few lines: load, edits, save")
    try:
        tree = grammar().parse(text)
    except UnexpectedInput as error:
        raise _syntax_errors(error, text) from None
    try:
        return _ToAst().transform(tree)
    except VisitError as error:  # a number no statement could use
        if isinstance(error.orig_exc, DSLError):
            raise error.orig_exc from None
        raise


def _syntax_errors(error: UnexpectedInput, text: str) -> DSLError:
    """The parse error of every line that has one (a statement is one line, so each line parses
    alone), up to `DSLError.MAX_REPORTED`; `error` is the first, from parsing the whole text."""
    errors = [_syntax_error(error, text)]
    for number, line in enumerate(text.split("\n")[error.line:], error.line + 1):
        if len(errors) >= DSLError.MAX_REPORTED:
            break
        try:
            grammar().parse(line)
        except UnexpectedInput as later:
            one = _syntax_error(later, line)
            errors.append(DSLError(one.message, number, one.column, one.suggestion))
    return DSLError.of(errors)


# Tree -> dataclasses -------------------------------------------------------------------------


def _at(item: Meta | Token) -> dict[str, int]:
    return {"line": item.line, "column": item.column}


@v_args(meta=True)
class _ToAst(Transformer):
    """One method per rule (or rule alias) of the grammar; keywords are filtered out by then."""

    def start(self, meta, statements):
        return ast.Program(tuple(statements), line=1, column=1)

    def load(self, meta, children):
        (name,) = children
        return ast.Load(str(name), **_at(meta))

    def save(self, meta, children):
        (name,) = children
        return ast.Save(str(name), **_at(meta))

    def let(self, meta, children):
        name, moment = children
        return ast.Let(str(name), moment, **_at(meta))

    def rotate(self, meta, children):
        joint, direction, amount, timing = children
        return ast.Rotate(joint, direction, amount, timing, **_at(meta))

    def translate(self, meta, children):
        joint, direction, amount, timing = children
        return ast.Translate(joint, direction, amount, timing, **_at(meta))

    def place(self, meta, children):
        joint, relation, target, amount, timing = children
        return ast.Place(joint, str(relation), target, amount, timing, **_at(meta))

    def fix(self, meta, children):
        joint, timing = children
        return ast.Fix(joint, timing, **_at(meta))

    def speed(self, meta, children):
        tempo, amount, timing = children
        return ast.Speed(str(tempo), amount, timing, **_at(meta))

    def pause(self, meta, children):
        timing, length = children
        if length.type == "SECONDS":
            return ast.Pause(timing, 0, _seconds(length), **_at(meta))
        return ast.Pause(timing, _whole(length), **_at(meta))

    def mirror(self, meta, children):
        limb, timing = children
        return ast.Mirror(limb.name if isinstance(limb, ast.BodyPart) else str(limb), timing, **_at(meta))

    def turn(self, meta, children):
        joint, direction, amount, timing = children
        return ast.Turn(joint, direction, amount, timing, **_at(meta))

    def lean(self, meta, children):
        direction, amount, timing = children
        return ast.Lean(direction, amount, timing, **_at(meta))

    def scale(self, meta, children):
        part, amount, timing = children
        return ast.Scale(part, amount, timing, **_at(meta))

    def group(self, meta, children):
        (name,) = children
        return ast.Group(str(name), **_at(meta))

    def limb(self, meta, children):
        (name,) = children
        return ast.BodyPart(str(name), **_at(meta))

    def body(self, meta, children):
        return ast.BodyPart("body", **_at(meta))

    def path(self, meta, children):
        return ast.BodyPart("path", **_at(meta))

    def joint(self, meta, children):
        (written,) = children
        return ast.Joint(JOINT_ALIASES.get(written, str(written)), written=str(written), **_at(meta))

    def direction(self, meta, children):
        (name,) = children
        return ast.Direction(str(name), **_at(meta))

    def ground(self, meta, children):
        return ast.Ground(**_at(meta))

    def named_amount(self, meta, children):
        (level,) = children
        return ast.NamedAmount(str(level), **_at(meta))

    def exact_amount(self, meta, children):
        value, unit = children
        return ast.ExactAmount(float(_number(value)), str(unit), **_at(meta))

    def at(self, meta, children):
        return ast.At(children[0], **_at(meta))

    def starting(self, meta, children):
        return ast.Starting(children[0], **_at(meta))

    def from_to(self, meta, children):
        start, end = children
        return ast.FromTo(start, end, **_at(meta))

    def throughout(self, meta, children):
        return ast.Throughout(**_at(meta))

    def extremum(self, meta, children):
        joint, query, restriction = children
        return ast.Extremum(joint, str(query), restriction, **_at(meta))

    def contact(self, meta, children):
        joint, event, restriction = children
        return ast.Contact(joint, str(event), restriction, **_at(meta))

    def while_planted(self, meta, children):
        joint, restriction = children
        return ast.WhilePlanted(joint, restriction, **_at(meta))

    def shifted_seconds(self, meta, children):
        moment, sign, seconds = children
        value = _seconds(seconds)
        return ast.Shifted(moment, 0, value if sign == "+" else -value, **_at(meta))

    def shifted(self, meta, children):
        moment, sign, frames = children
        return ast.Shifted(moment, _whole(frames) if sign == "+" else -_whole(frames), **_at(meta))

    def start_moment(self, meta, children):
        return ast.Start(**_at(meta))

    def middle_moment(self, meta, children):
        return ast.Middle(**_at(meta))

    def end_moment(self, meta, children):
        return ast.End(**_at(meta))

    def frame_at(self, meta, children):
        (frame,) = children
        return ast.FrameAt(_whole(frame), **_at(meta))

    def named_moment(self, meta, children):
        (name,) = children
        return ast.NamedMoment(str(name), **_at(meta))

    def before(self, meta, children):
        return ast.Before(children[0], **_at(meta))

    def after(self, meta, children):
        return ast.After(children[0], **_at(meta))

    def between(self, meta, children):
        start, end = children
        return ast.Between(start, end, **_at(meta))


_MAX_DIGITS = 15
"""Digits a number may have before its decimal point (every range of the language fits in far
fewer)."""


def _number(token: Token) -> str:
    digits = len(token.split(".")[0])
    if digits > _MAX_DIGITS:
        raise DSLError(f"a number of {digits} digits", token.line, token.column,
                       f"numbers have at most {_MAX_DIGITS} digits before the decimal point")
    return str(token)


def _whole(token: Token) -> int:
    return int(_number(token))


def _seconds(token: Token) -> float:
    """`1.5s` -> 1.5."""
    return float(_number(Token("DECIMAL", token[:-1], line=token.line, column=token.column)))


# Parse failures -> DSLError ------------------------------------------------------------------

# The grammar's word terminals (see grammar/meo.lark): terminal -> (noun, article + noun, words).
_CATEGORIES: dict[str, tuple[str, str, tuple[str, ...]]] = {
    "JOINT": ("joint", "a joint", JOINT_WORDS),
    "LIMB": ("limb", "a limb", tuple(LIMBS)),
    "GROUP": ("group", "a group", tuple(GROUPS)),
    "CONTACT": ("contact", "a contact", CONTACTS),
    "DIRECTION": ("direction", "a direction", ROTATE_DIRECTIONS + TRANSLATE_DIRECTIONS),
    "RELATION": ("relation", "a relation", RELATIONS),
    "QUERY": ("query", "a query", QUERIES),
    "TEMPO": ("tempo", "a tempo", TEMPOS),
    "AMOUNT": ("amount", "an amount", AMOUNT_LEVELS),
    "UNIT": ("unit", "a unit", UNITS),
}
_FAMILIES = (frozenset({"JOINT", "GROUP"}), frozenset({"QUERY", "CONTACT"}))
"""Word sets that stand in the same places: an unknown word there is named after the first
(`unknown joint`, `unknown query`)."""

KEYWORD_TERMINALS: dict[str, str] = {f"_{word.upper()}": word for word in KEYWORDS}
"""The grammar's keyword terminals, named after their word: `_AT` is "at"."""
_OTHER_TERMINALS = {
    "NAME": "a name",
    "INT": "a whole number",
    "DECIMAL": "a number",
    "SECONDS": "seconds (1.5s)",
    "SIGN": "a shift (+ N or - N)",
    "EQUAL": "'='",
}
_ENDS = frozenset({"_NL", "$END"})
_SPELLED_OUT_UP_TO = 8  # a word set this small is listed whenever it is expected
# Sets of terminals that together read better as one phrase.
_PHRASES: tuple[tuple[frozenset[str], str], ...] = (
    (frozenset(f"_{s.upper()}" for s in STATEMENTS), f"a statement ({', '.join(STATEMENTS)})"),
    (frozenset({"AMOUNT", "_BY"}), f"an amount ({', '.join(AMOUNT_LEVELS)}, or by 12cm / 30deg / 1.5x)"),
    (frozenset({"_AT", "_STARTING", "_FROM", "_THROUGHOUT", "_WHILE"}),
     "a timing (at M, starting M, from M1 to M2, throughout, while J planted)"),
    (frozenset({"_AT", "_STARTING", "_FROM", "_THROUGHOUT"}),
     "a timing (at M, starting M, from M1 to M2, throughout)"),
    (frozenset({"_START", "_MIDDLE", "_END", "_FRAME", "_WHEN", "NAME"}),
     "a moment (start, middle, end, frame N, when J ..., or a name from let)"),
    (frozenset({"_BEFORE", "_AFTER", "_BETWEEN"}), "a restriction (before M, after M, between M1 and M2)"),
)
_WORD_OR_CHARACTER = re.compile(r"\w+|.", re.DOTALL)


def _syntax_error(error: UnexpectedInput, text: str) -> DSLError:
    # What the parser would accept here. Lark's own `expected` is a superset (LALR merges the
    # look-aheads of every context that reaches a state), which would send the reader astray.
    expected = error.interactive_parser.accepts()
    if isinstance(error, UnexpectedToken):
        kind, position = error.token.type, error.token.start_pos
    else:  # UnexpectedCharacters: nothing of the language starts here
        kind, position = None, error.pos_in_stream
    line, column = error.line, error.column
    if kind in ("_NL", "$END"):
        return DSLError(
            f"incomplete statement: expected {_describe(expected)}", line, _end_of_code(text, line)
        )
    found = _WORD_OR_CHARACTER.match(text, position).group()
    if not found.isprintable() or (found.isspace() and found != " "):
        name = unicodedata.name(found, "a control character").lower()
        return DSLError(f"unexpected character U+{ord(found):04X} ({name})", line, column,
                        "separate words with plain spaces and statements with line breaks")
    candidates = [word for terminal in sorted(expected) for word in _words(terminal)]
    if kind == "SIGN" and "_BEFORE" in expected:  # `when J highest + 5`
        return DSLError(f"expected {_describe(expected)}, found '{found}'", line, column,
                        "to shift a search, name it first: let m = when ..., then m + 5")
    if kind is not None and kind != "NAME":  # a word or sign of the language, out of place
        message = f"expected {_describe(expected)}, found {_found(kind, shown(found))}"
        return DSLError(message, line, column, did_you_mean(found, candidates))
    if not re.fullmatch(r"\w+", found):
        return DSLError(f"unexpected '{found}'", line, column, f"expected {_describe(expected)}")
    # Name the kind of word only where nothing else could stand (`ground` can, beside a joint).
    categories = [t for t in expected if t in _CATEGORIES]
    family = len(set(categories)) == 1 or any(set(categories) <= f for f in _FAMILIES)
    others = len(expected) - len(categories)
    noun = _CATEGORIES[sorted(categories)[-1]][0] if categories and family and others <= 1 else "word"
    if found != found.lower():
        suggestion = f"the language is lower case: write {shown(found.lower())}"
    elif "GROUP" in expected and found + "s" in GROUPS:  # `elbow`: one of them, or both
        suggestion = f"did you mean {join_or([*GROUPS[found + 's'], found + 's'])}?"
    else:
        suggestion = did_you_mean(found, candidates) or f"expected {_describe(expected)}"
    return DSLError(f"unknown {noun} '{shown(found)}'", line, column, suggestion)


def _words(terminal: str) -> tuple[str, ...]:
    if terminal in _CATEGORIES:
        return _CATEGORIES[terminal][2]
    if terminal in KEYWORD_TERMINALS:
        return (KEYWORD_TERMINALS[terminal],)
    return ()


def _describe(expected: Iterable[str]) -> str:
    remaining = set(expected)
    if len(remaining) == 1 and (only := next(iter(remaining))) in _CATEGORIES:
        _, phrase, words = _CATEGORIES[only]
        return f"{phrase} ({', '.join(words)})"
    phrases = []
    for terminals, phrase in _PHRASES:
        if terminals <= remaining:
            phrases.append(phrase)
            remaining -= terminals
    phrases += sorted(_terminal_phrase(terminal) for terminal in remaining - _ENDS)
    if remaining & _ENDS:
        phrases.append("the end of the line")
    return join_or(phrases)


def _terminal_phrase(terminal: str) -> str:
    if terminal in _CATEGORIES:
        _, phrase, words = _CATEGORIES[terminal]
        return f"{phrase} ({', '.join(words)})" if len(words) <= _SPELLED_OUT_UP_TO else phrase
    if terminal in KEYWORD_TERMINALS:
        return KEYWORD_TERMINALS[terminal]
    return _OTHER_TERMINALS.get(terminal, terminal)


def _found(kind: str, text: str) -> str:
    if kind in _CATEGORIES:
        return f"the {_CATEGORIES[kind][0]} '{text}'"
    if kind in ("INT", "DECIMAL"):
        return f"the number {text}"
    return f"'{text}'"


def _end_of_code(text: str, line: int) -> int:
    """The column just after the last token on `line`: where a cut-short statement needs more."""
    code = text.split("\n")[line - 1].split("#", 1)[0]
    return len(code.rstrip()) + 1
