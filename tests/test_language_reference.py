"""docs/language.md, the MEO language reference, against the language itself: every word the
grammar accepts is on the page, every program on it parses, and its tables (the joints each
statement takes, timings, amounts, units, error messages) are those of meojax/language."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from meojax.errors import DSLError
from meojax.language import parse, vocabulary
from meojax.language.parser import grammar

DOC_PATH = Path(__file__).resolve().parents[1] / "docs" / "language.md"
DOC = DOC_PATH.read_text(encoding="utf-8")

FENCES = re.compile(r"^```([^\n]*)\n(.*?)^```", re.M | re.S)
PROGRAMS = [body for info, body in FENCES.findall(DOC) if info.strip() == "meo"]

NOT_WORDS = {"NAME", "INT", "DECIMAL", "SECONDS", "SIGN", "EQUAL", "_NL", "COMMENT"}
"""Terminals that are not words of the language: names, numbers, signs, line breaks, comments."""
_WORD_ALTERNATION = re.compile(r"(?:\(\?:)?([a-z_0-9]+(?:\|[a-z_0-9]+)*)\)?\\b")


def grammar_words() -> dict[str, tuple[str, ...]]:
    """Terminal -> the words it accepts, read from the compiled grammar (a terminal of another
    kind than a set of words fails here, to be taught to this test and to the page)."""
    words = {}
    for terminal in grammar().terminals:
        if terminal.name in NOT_WORDS or terminal.name.startswith("__IGNORE"):
            continue
        match = _WORD_ALTERNATION.fullmatch(terminal.pattern.value)
        assert match, f"terminal {terminal.name} is not a set of words: {terminal.pattern.value!r}"
        words[terminal.name] = tuple(match.group(1).split("|"))
    return words


def code_on_the_page() -> str:
    """Everything the page shows as code: fenced blocks and `inline` spans (comments of the
    programs included, which is where an example's instruction is)."""
    inline = re.findall(r"`([^`\n]+)`", FENCES.sub("", DOC))
    return "\n".join([body for _, body in FENCES.findall(DOC)] + inline)


def section(marker: str) -> str:
    """The text between <!-- marker --> and <!-- /marker -->."""
    match = re.search(rf"<!-- {marker} -->(.*?)<!-- /{marker} -->", DOC, re.S)
    assert match, f"docs/language.md has no <!-- {marker} --> section"
    return match.group(1)


def table(marker: str) -> list[list[str]]:
    """The rows (cells, stripped) of the table in a marked section, without header and rule."""
    rows = [[cell.strip() for cell in line.strip().strip("|").split("|")]
            for line in section(marker).splitlines() if line.strip().startswith("|")]
    return rows[2:]


def code_words(cell: str) -> list[str]:
    return re.findall(r"`([^`]+)`", cell)


def session_for(program: str) -> list[str] | None:
    """The session a program of the page parses in: the motions before the one it saves (none
    for `save motion_1`, which is also the program outside a session)."""
    saved = int(re.search(r"^\s*save motion_(\d+)", program, re.M).group(1))
    return [f"motion_{i}" for i in range(saved)] if saved > 1 else None


# --------------------------------------------------------------------------- words


def test_every_word_the_grammar_accepts_is_on_the_page():
    words = grammar_words()
    assert {"JOINT", "DIRECTION", "RELATION", "QUERY", "UNIT", "AMOUNT", "_LOAD", "_WHEN"} <= set(words)
    shown = set(re.findall(r"[a-z_0-9]+", code_on_the_page()))
    missing = {terminal: [w for w in accepted if w not in shown] for terminal, accepted in words.items()}
    assert not {t: m for t, m in missing.items() if m}, "words of the grammar missing from docs/language.md"


def test_the_words_read_from_the_grammar_are_the_vocabulary():
    """So that the test above covers what the checks know too (statement heads, directions,
    relations, units, moment words, amounts)."""
    words = {w for accepted in grammar_words().values() for w in accepted}
    assert words == set(vocabulary.RESERVED)


def test_every_statement_and_timing_form_is_on_the_page():
    code = code_on_the_page()
    for statement in vocabulary.STATEMENTS:
        assert re.search(rf"^{statement}\b", code, re.M), statement  # as the head of a line of code
    for form in ("at M", "starting M", "from M1 to M2", "throughout", "before M", "after M",
                 "between M1 and M2", "M + 10", "M - 10", "for N frames", "by 12cm", "by 30deg", "by 1.5x",
                 "while F planted", "when F lands", "when F lifts", "M + 0.5s", "for 1.5s"):
        assert form in code, form


# --------------------------------------------------------------------------- programs


def test_the_page_has_its_programs():
    assert len(PROGRAMS) >= 15
    # a program fenced otherwise would escape the test below
    others = [body for info, body in FENCES.findall(DOC) if info.strip() != "meo"]
    assert not [b for b in others if re.search(r"^\s*load motion_\d+", b, re.M)]


@pytest.mark.parametrize("program", PROGRAMS, ids=[f"program{i:02d}" for i in range(len(PROGRAMS))])
def test_every_program_on_the_page_parses(program):
    parse(program, session_names=session_for(program))


def test_every_edit_statement_is_in_some_program():
    heads = {line.split()[0] for p in PROGRAMS for line in p.splitlines() if line.split() and not line.startswith("#")}
    assert set(vocabulary.STATEMENTS) <= heads


# --------------------------------------------------------------------------- tables


def test_the_effectors_are_those_of_the_checks():
    assert tuple(section("effectors").strip("` \n").split()) == vocabulary.EFFECTORS


def test_the_groups_and_the_turnable_joints_are_the_vocabulary():
    documented = {}
    for groups, members in table("groups"):
        for group in code_words(groups):
            documented[group] = tuple(members.split())
    assert documented == vocabulary.GROUPS
    assert tuple(section("turnable").strip("` \n").split()) == vocabulary.TURNABLE


def test_the_rotate_table_is_the_checks():
    documented = {}
    for joints, directions in table("rotatable"):
        for joint in code_words(joints):
            documented[joint] = tuple(directions.split())
    assert documented == vocabulary.ROTATABLE


def test_the_timings_table_is_the_checks():
    documented = {code_words(statement)[0]: tuple(re.sub(r"\(.*?\)", "", timings).replace(",", " ").split())
                  for statement, timings in table("timings")}
    assert documented == vocabulary.STATEMENT_TIMINGS


def test_the_amounts_table_is_the_vocabulary():
    rows = table("amounts")
    documented = {code_words(row[0])[0]: dict(zip(vocabulary.AMOUNT_LEVELS, map(float, row[1:4]))) for row in rows}
    assert documented == vocabulary.AMOUNT_VALUES
    assert vocabulary.DEFAULT_AMOUNT == "moderate" and "(which is `moderate`" in DOC


def test_the_units_table_is_the_vocabulary():
    units = {}
    for unit, statements, example, limits in table("units"):
        (unit,) = code_words(unit)
        units[unit] = tuple(s.strip() for s in statements.split(","))
        low, high = map(float, re.fullmatch(r"more than ([\d.]+), at most ([\d.]+)", limits).groups())
        assert (low, high) == vocabulary.AMOUNT_LIMITS[unit]
        statement = units[unit][0]
        line = {"rotate": "rotate left_elbow flex {} at end", "translate": "translate left_wrist up {} at end",
                "speed": "speed faster {} throughout"}[statement]
        parse(f"load motion_0\n{line.format(code_words(example)[0])}\nsave motion_1")
    assert set(units) == set(vocabulary.UNITS)
    assert {s: u for u, statements in units.items() for s in statements} == vocabulary.AMOUNT_UNITS


@pytest.mark.parametrize("row", table("errors"), ids=lambda row: row[0].strip("`"))
def test_every_error_on_the_page_is_the_message_the_checks_give(row):
    statement, message = row
    (statement,) = code_words(statement)
    with pytest.raises(DSLError) as caught:
        parse(f"load motion_0\n{statement}\nsave motion_1")
    assert caught.value.errors[0].text == message


def test_the_error_table_covers_every_kind_of_check():
    statements = " ".join(row[0] for row in table("errors"))
    for head in ("rotate", "translate", "place", "fix", "pause", "speed", "let"):
        assert re.search(rf"`{head}\b", statements), head
    for word in ("by", "frame", "when", "at", "from", "on"):
        assert re.search(rf"\b{word}\b", statements), word
