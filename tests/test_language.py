"""The MEO front end (meojax.language): the examples of docs/language.md, every check with its exact
position, refusal of anything else (Python included), and text -> tree -> text round trips."""

from __future__ import annotations

import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lark import Lark

from meojax.errors import DSLError
from meojax.language import (
    After, At, Before, Between, Direction, End, ExactAmount, Extremum, Fix, FrameAt, FromTo,
    Ground, Joint, Let, Load, Middle, Mirror, NamedAmount, NamedMoment, Pause, Place, Program,
    Rotate, Save, Shifted, Speed, Start, Starting, Throughout, Translate, parse, vocabulary,
    BodyPart, Contact, Group, Lean, Scale, Turn, WhilePlanted,
)
from meojax.language.parser import GRAMMAR_PATH, KEYWORD_TERMINALS, grammar, parse_syntax
from meojax.skeleton import JOINTS

SESSION_2 = ("motion_0", "motion_1")
SESSION_3 = ("motion_0", "motion_1", "motion_2")


def program(*statements) -> Program:
    return Program(tuple(statements))


def when(joint: str, query: str, restriction=None) -> Extremum:
    return Extremum(Joint(joint), query, restriction)


# The examples of docs/language.md, each with the tree its comment describes -------------------

EXAMPLES = {
    "shape of a program": (
        """\
# comments start with '#' and run to the end of the line (the model writes its reasoning here)
load motion_0                          # first statement: which motion of the session to edit
let kick = when right_ankle highest    # name a moment
translate right_ankle up a_lot at kick # one or more edit statements
save motion_1                          # last statement: the next free name in the session
""",
        None,
        program(
            Load("motion_0"),
            Let("kick", when("right_ankle", "highest")),
            Translate(Joint("right_ankle"), Direction("up"), NamedAmount("a_lot"), At(NamedMoment("kick"))),
            Save("motion_1"),
        ),
    ),
    "kick higher": (
        """\
# A person does a side kick with the right leg. "Can you get that kick way higher?"
load motion_0
let kick = when right_ankle highest
translate right_ankle up a_lot at kick
save motion_1
""",
        None,
        program(
            Load("motion_0"),
            Let("kick", when("right_ankle", "highest")),
            Translate(Joint("right_ankle"), Direction("up"), NamedAmount("a_lot"), At(NamedMoment("kick"))),
            Save("motion_1"),
        ),
    ),
    "kick faster": (
        """\
# "Kick faster!"
load motion_1
let kick = when right_ankle highest
speed faster from start to kick
save motion_2
""",
        SESSION_2,
        program(
            Load("motion_1"),
            Let("kick", when("right_ankle", "highest")),
            Speed("faster", None, FromTo(Start(), NamedMoment("kick"))),
            Save("motion_2"),
        ),
    ),
    "guard after the kick": (
        """\
# "After you kick, guard your face with your hands."
load motion_2
let kick = when right_ankle highest
place left_wrist in_front_of head from kick + 5 to end
place right_wrist in_front_of head from kick + 5 to end
save motion_3
""",
        SESSION_3,
        program(
            Load("motion_2"),
            Let("kick", when("right_ankle", "highest")),
            Place(Joint("left_wrist"), "in_front_of", Joint("head"), None,
                  FromTo(Shifted(NamedMoment("kick"), 5), End())),
            Place(Joint("right_wrist"), "in_front_of", Joint("head"), None,
                  FromTo(Shifted(NamedMoment("kick"), 5), End())),
            Save("motion_3"),
        ),
    ),
    "knee to chest at the top of the jump": (
        """\
# A person jumps. "Bring your right knee to your chest at the top of the jump."
load motion_0
let top = when pelvis highest
rotate right_hip flex a_lot at top
rotate right_knee flex a_lot at top
save motion_1
""",
        None,
        program(
            Load("motion_0"),
            Let("top", when("pelvis", "highest")),
            Rotate(Joint("right_hip"), Direction("flex"), NamedAmount("a_lot"), At(NamedMoment("top"))),
            Rotate(Joint("right_knee"), Direction("flex"), NamedAmount("a_lot"), At(NamedMoment("top"))),
            Save("motion_1"),
        ),
    ),
    "arms out as you jump": (
        """\
# "As you jump, raise your arms out to the side."
load motion_0
let top = when pelvis highest
rotate left_shoulder abduct a_lot at top
rotate right_shoulder abduct a_lot at top
save motion_1
""",
        None,
        program(
            Load("motion_0"),
            Let("top", when("pelvis", "highest")),
            Rotate(Joint("left_shoulder"), Direction("abduct"), NamedAmount("a_lot"), At(NamedMoment("top"))),
            Rotate(Joint("right_shoulder"), Direction("abduct"), NamedAmount("a_lot"), At(NamedMoment("top"))),
            Save("motion_1"),
        ),
    ),
    "hand above the head at the end": (
        """\
# "Get your right hand above your head at the end."
load motion_0
place right_wrist above head at end
save motion_1
""",
        None,
        program(
            Load("motion_0"),
            Place(Joint("right_wrist"), "above", Joint("head"), None, At(End())),
            Save("motion_1"),
        ),
    ),
    "cover the face before the punch": (
        """\
# "Before you punch, cover your face with your left hand."
load motion_0
let punch = when right_wrist furthest_from_body
place left_wrist in_front_of head from punch - 20 to punch
save motion_1
""",
        None,
        program(
            Load("motion_0"),
            Let("punch", when("right_wrist", "furthest_from_body")),
            Place(Joint("left_wrist"), "in_front_of", Joint("head"), None,
                  FromTo(Shifted(NamedMoment("punch"), -20), NamedMoment("punch"))),
            Save("motion_1"),
        ),
    ),
    "left foot planted": (
        """\
# "Keep your left foot planted the whole time."
load motion_0
fix left_ankle throughout
save motion_1
""",
        None,
        program(Load("motion_0"), Fix(Joint("left_ankle"), Throughout()), Save("motion_1")),
    ),
    "lower the whole time": (
        """\
# "Get lower the whole time."
load motion_0
translate pelvis down throughout
save motion_1
""",
        None,
        program(
            Load("motion_0"),
            Translate(Joint("pelvis"), Direction("down"), None, Throughout()),
            Save("motion_1"),
        ),
    ),
    "stop for a second": (
        """\
# "Stop for a second at frame 50." (a 30 fps motion)
load motion_0
pause at frame 50 for 30 frames
save motion_1
""",
        None,
        program(Load("motion_0"), Pause(At(FrameAt(50)), 30), Save("motion_1")),
    ),
    "lift the foot here": (
        """\
# "Lift your foot right here." (the viewer's playhead is at frame 42)
load motion_0
translate right_ankle up starting frame 42
save motion_1
""",
        None,
        program(
            Load("motion_0"),
            Translate(Joint("right_ankle"), Direction("up"), None, Starting(FrameAt(42))),
            Save("motion_1"),
        ),
    ),
    "punch with the left arm too": (
        """\
# "Do that punch with your left arm too."
load motion_0
mirror left_arm throughout
save motion_1
""",
        None,
        program(Load("motion_0"), Mirror("left_arm", Throughout()), Save("motion_1")),
    ),
    "exact amounts": (
        """\
# Exact amounts, written by hand.
load motion_0
translate right_wrist up by 12cm at frame 30
rotate left_elbow flex by 40deg at end
speed slower by 1.5x from frame 10 to frame 40
save motion_1
""",
        None,
        program(
            Load("motion_0"),
            Translate(Joint("right_wrist"), Direction("up"), ExactAmount(12.0, "cm"), At(FrameAt(30))),
            Rotate(Joint("left_elbow"), Direction("flex"), ExactAmount(40.0, "deg"), At(End())),
            Speed("slower", ExactAmount(1.5, "x"), FromTo(FrameAt(10), FrameAt(40))),
            Save("motion_1"),
        ),
    ),
}


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_parses_to_its_tree(name):
    text, session, expected = EXAMPLES[name]
    assert parse(text, session_names=session) == expected


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_round_trips(name):
    text, session, _ = EXAMPLES[name]
    parsed = parse(text, session_names=session)
    canonical = parsed.to_text()
    assert parse(canonical, session_names=session) == parsed
    assert parse(canonical, session_names=session).to_text() == canonical


def test_canonical_text():
    text, _, _ = EXAMPLES["guard after the kick"]
    assert parse(text, session_names=SESSION_3).to_text() == (
        "load motion_2\n"
        "let kick = when right_ankle highest\n"
        "place left_wrist in_front_of head from kick + 5 to end\n"
        "place right_wrist in_front_of head from kick + 5 to end\n"
        "save motion_3\n"
    )


def test_nodes_carry_their_source_position():
    text, _, _ = EXAMPLES["kick higher"]
    load, let, translate, save = parse(text).statements
    assert (load.line, load.column) == (2, 1)
    assert (let.line, let.column) == (3, 1)
    assert (let.moment.line, let.moment.column) == (3, 12)
    assert (let.moment.joint.line, let.moment.joint.column) == (3, 17)
    assert (translate.joint.line, translate.joint.column) == (4, 11)
    assert (translate.direction.line, translate.direction.column) == (4, 23)
    assert (translate.amount.line, translate.amount.column) == (4, 26)
    assert (translate.timing.line, translate.timing.column) == (4, 32)
    assert (translate.timing.moment.line, translate.timing.moment.column) == (4, 35)
    assert (save.line, save.column) == (5, 1)


def test_program_summary():
    text, _, _ = EXAMPLES["cover the face before the punch"]
    parsed = parse(text)
    assert (parsed.loaded, parsed.saved) == ("motion_0", "motion_1")
    assert parsed.moments == {"punch": when("right_wrist", "furthest_from_body")}
    assert parsed.edits == (parsed.statements[2],)


def test_amount_values_follow_the_reference():
    values = vocabulary.AMOUNT_VALUES
    assert values["rotate"] == {"slightly": 0.25, "moderate": 0.5, "a_lot": 0.85}
    assert values["translate"] == {"slightly": 0.10, "moderate": 0.25, "a_lot": 0.40}
    assert values["speed"] == {"slightly": 1.25, "moderate": 1.5, "a_lot": 2.0}
    assert vocabulary.AMOUNT_UNITS == {"rotate": "deg", "translate": "cm", "place": "cm", "speed": "x",
                                       "turn": "deg", "lean": "deg", "scale": "x"}


# Reading details ---------------------------------------------------------------------------


def wrap(*lines: str) -> str:
    """A program that loads and saves around `lines`, which start on line 2."""
    return "\n".join(["load motion_0", *lines, "save motion_1"]) + "\n"


def only_edit(text: str):
    return parse(text).edits[0]


def test_aliases_resolve_but_keep_their_spelling():
    edit = only_edit(wrap("place left_hand above chest at end"))
    assert edit.joint == Joint("left_wrist") and edit.joint.written == "left_hand"
    assert edit.target == Joint("spine3") and edit.target.written == "chest"
    assert only_edit(wrap("translate waist down throughout")).joint.name == "pelvis"
    assert only_edit(wrap("translate right_hand up at end")).joint.name == "right_wrist"


def test_moments():
    timing = only_edit(wrap(
        "translate head up from when head lowest between start and middle - 3 "
        "to when head fastest after frame 7"
    )).timing
    assert timing == FromTo(
        when("head", "lowest", Between(Start(), Shifted(Middle(), -3))),
        when("head", "fastest", After(FrameAt(7))),
    )
    fix = only_edit(wrap("fix left_foot from when left_foot closest_to_body before end to end"))
    assert fix.timing == FromTo(when("left_foot", "closest_to_body", Before(End())), End())


def test_a_shift_in_a_restriction_binds_to_its_moment():
    text = wrap("let kick = end", "translate head up at when head highest after kick + 5")
    assert parse(text).edits[0].timing == At(when("head", "highest", After(Shifted(NamedMoment("kick"), 5))))


def test_other_forms():
    assert only_edit(wrap("place left_ankle on ground from start to frame 3")) == Place(
        Joint("left_ankle"), "on", Ground(), None, FromTo(Start(), FrameAt(3))
    )
    assert only_edit(wrap("mirror right_leg")) == Mirror("right_leg", None)
    assert only_edit(wrap("pause at end for 1 frame")) == Pause(At(End()), 1)
    assert only_edit(wrap("translate head up moderate at end")).amount == NamedAmount("moderate")
    assert only_edit(wrap("speed faster slightly throughout")).amount == NamedAmount("slightly")
    assert only_edit(wrap("translate head up by 12 cm at end")).amount == ExactAmount(12.0, "cm")


def test_layout_is_free_within_a_line():
    text = "\r\n\n  load motion_0 # first\r\n\t# only a comment\n\nrotate   neck\tflex at end\r\nsave motion_1"
    assert parse(text) == program(
        Load("motion_0"), Rotate(Joint("neck"), Direction("flex"), None, At(End())), Save("motion_1")
    )


def test_keywords_are_whole_words():
    for line in ("translate head up atend", "translate right_ankles up at end", "loadmotion_0"):
        with pytest.raises(DSLError):
            parse(wrap(line))


def test_the_session_decides_what_load_and_save_name():
    text = "load motion_1\nfix left_ankle throughout\nsave motion_2\n"
    assert parse(text, session_names=SESSION_2).saved == "motion_2"
    undo = "load motion_0\nfix left_ankle throughout\nsave motion_3\n"
    assert parse(undo, session_names=SESSION_3).loaded == "motion_0"


# Refusals: each check, with the exact position -----------------------------------------------

# name -> (program, session names, line, column, a piece of the message, a piece of the suggestion)
REFUSALS = {
    # Unknown words (found by the parser), with the nearest valid ones.
    "unknown joint": (
        wrap("translate rigth_ankle up at end"), None, 2, 11,
        "unknown joint 'rigth_ankle'", "did you mean right_ankle?"),
    "unknown joint, two near": (
        wrap("rotate elbow flex at end"), None, 2, 8,
        "unknown joint 'elbow'", "did you mean left_elbow, right_elbow or elbows?"),
    "unknown direction": (
        wrap("translate head upp at end"), None, 2, 16, "unknown direction 'upp'", "did you mean up?"),
    "unknown relation": (
        wrap("place right_wrist abov head at end"), None, 2, 19,
        "unknown relation 'abov'", "did you mean above?"),
    "unknown target": (
        wrap("place right_wrist above hed at end"), None, 2, 25, "unknown joint 'hed'", "did you mean head?"),
    "unknown query": (
        wrap("let k = when right_ankle hihgest", "fix left_ankle throughout"), None, 2, 26,
        "unknown query 'hihgest'", "did you mean highest?"),
    "unknown limb": (
        wrap("mirror left_armm"), None, 2, 8, "unknown limb 'left_armm'", "did you mean left_arm?"),
    "unknown tempo": (
        wrap("speed quicker throughout"), None, 2, 7, "unknown tempo 'quicker'", "faster, slower"),
    "unknown unit": (
        wrap("translate head up by 12mm at end"), None, 2, 24, "unknown unit 'mm'", "cm, deg, x"),
    "unknown statement": (
        wrap("move head up at end"), None, 2, 1, "unknown word 'move'", "a statement"),
    "unknown word after a direction": (
        wrap("translate head up kick"), None, 2, 19, "unknown word 'kick'", "a timing (at M"),
    "upper case": ("Load motion_0\n", None, 1, 1, "unknown word 'Load'", "write load"),
    "word of another kind": (
        wrap("mirror left_wrist"), None, 2, 8,
        "expected a limb (left_arm, right_arm, left_leg, right_leg) or body, found the joint 'left_wrist'", None),
    "number without by": (
        wrap("rotate right_hip flex 12 at end"), None, 2, 23, "found the number 12", None),
    "incomplete statement": (
        wrap("translate right_ankle up   # no timing"), None, 2, 25,
        "incomplete statement: expected an amount", None),
    "incomplete last line": (
        "load motion_0\ntranslate head up", None, 2, 18, "incomplete statement: expected an amount", None),
    "stray character": (
        wrap("translate head up at end;"), None, 2, 25, "unexpected ';'", "the end of the line"),
    "shifted search": (
        wrap("translate head up at when head highest + 5"), None, 2, 40, "found '+'", "name it first"),
    # A joint that cannot take that operation.
    "joint cannot rotate": (
        wrap("rotate waist flex at end"), None, 2, 8,
        "waist (pelvis) cannot be rotated", "rotate takes left_hip"),
    "joint cannot rotate that way": (
        wrap("rotate right_knee abduct at end"), None, 2, 8,
        "right_knee cannot abduct", "joints that can abduct: left_hip"),
    "joint cannot translate": (
        wrap("translate left_elbow up at end"), None, 2, 11, "translate cannot move left_elbow", "use rotate"),
    "joint cannot be placed": (
        wrap("place left_knee above ground at end"), None, 2, 7,
        "place cannot move left_knee", "place takes pelvis"),
    "joint cannot be fixed": (
        wrap("fix spine1 throughout"), None, 2, 5, "fix cannot move spine1", None),
    "search cannot fit the pelvis": (
        wrap("fix left_foot from when pelvis furthest_from_body to end"), None, 2, 25,
        "furthest_from_body is measured from the pelvis", "highest, lowest or fastest"),
    "placed relative to itself": (
        wrap("place left_hand on left_wrist at end"), None, 2, 20,
        "left_hand (left_wrist) cannot be placed relative to itself", None),
    # A direction that does not fit the operation.
    "translate direction for rotate": (
        wrap("rotate right_hip up at end"), None, 2, 18, "'up' is not a direction for rotate", "use translate"),
    "rotate direction for translate": (
        wrap("translate right_wrist flex at end"), None, 2, 23,
        "'flex' is not a direction for translate", "use rotate"),
    # A unit that does not fit the amount, or an amount that means nothing.
    "cm for rotate": (
        wrap("rotate left_elbow flex by 40cm at end"), None, 2, 24, "'cm' does not fit rotate", "by 30deg"),
    "deg for translate": (
        wrap("translate head up by 30deg at end"), None, 2, 19, "'deg' does not fit translate", "by 12cm"),
    "x for place": (
        wrap("place head above ground by 1.5x at end"), None, 2, 25, "'x' does not fit place", "by 12cm"),
    "cm for speed": (
        wrap("speed faster by 10cm throughout"), None, 2, 14, "'cm' does not fit speed", "by 1.5x"),
    "amount not above 0": (
        wrap("translate head up by 0cm at end"), None, 2, 19, "must be more than 0", None),
    "speed factor below 1": (
        wrap("speed faster by 0.5x throughout"), None, 2, 14,
        "a speed factor must be more than 1", "speed slower by 2x"),
    "speed factor of 1": (
        wrap("speed slower by 1x throughout"), None, 2, 14,
        "a speed factor must be more than 1", "changes nothing"),
    "amount on contact": (
        wrap("place left_ankle on ground slightly at end"), None, 2, 28,
        "'on' means contact and takes no amount", "remove the amount"),
    # A range where a moment is needed, or the reverse.
    "range for pause": (
        wrap("pause from start to end for 3 frames"), None, 2, 7, "a range where pause needs a moment", "at M"),
    "starting for pause": (
        wrap("pause starting end for 3 frames"), None, 2, 7, "pause does not take 'starting M'", "at M"),
    "range for let": (
        wrap("let k = from start to end", "fix left_ankle throughout"), None, 2, 9,
        "a range where let needs a moment", None),
    "timing for let": (
        wrap("let k = at end", "fix left_ankle throughout"), None, 2, 9,
        "let names a moment, not a timing", "let k = end"),
    "moment for fix": (
        wrap("fix left_ankle at end"), None, 2, 16,
        "a moment where fix needs a range", "from M1 to M2, throughout or while J planted"),
    "moment for speed": (
        wrap("speed faster starting start"), None, 2, 14, "a moment where speed needs a range", None),
    "moment for mirror": (
        wrap("mirror left_arm at middle"), None, 2, 17, "a moment where mirror needs a range", None),
    "no frames to pause": (
        wrap("pause at end for 0 frames"), None, 2, 1, "pause for 0 frames changes nothing", None),
    # A name used before let, or defined twice.
    "undefined name": (
        wrap("translate head up at kick"), None, 2, 22, "'kick' is not defined", "let kick ="),
    "misspelt name": (
        wrap("let kick = end", "translate head up at kik"), None, 3, 22,
        "'kik' is not defined", "did you mean kick?"),
    "name used before its let": (
        wrap("translate head up at kick", "let kick = end"), None, 2, 22,
        "'kick' is used before its let on line 3", "above line 2"),
    "name defined by itself": (
        wrap("let k = k + 5", "fix left_ankle throughout"), None, 2, 9,
        "'k' is defined in terms of itself", None),
    "undefined name in a search": (
        wrap("fix left_ankle from start to when head highest after kick"), None, 2, 54,
        "'kick' is not defined", None),
    "joint used as a moment": (
        wrap("translate head up at right_ankle"), None, 2, 22,
        "'right_ankle' is a joint, not a moment", "when right_ankle highest"),
    "name defined twice": (
        wrap("let kick = end", "let kick = start", "fix head throughout"), None, 3, 1,
        "'kick' is already defined on line 2", None),
    "reserved name": (
        wrap("let start = end", "fix head throughout"), None, 2, 1, "'start' is a word of the language", None),
    # load and save missing, repeated or out of place; no edit between them.
    "empty program": ("# nothing yet\n", None, 1, 1, "empty program", "load motion_0"),
    "load missing": (
        "fix head throughout\nsave motion_1\n", None, 1, 1,
        "the program must start with load", "load motion_0"),
    "load repeated": (
        "load motion_0\nload motion_0\nfix head throughout\nsave motion_1\n", None, 2, 1,
        "load repeated: the first load is on line 1", None),
    "load out of place": (
        "let k = end\nload motion_0\nfix head throughout\nsave motion_1\n", None, 2, 1,
        "load must be the first statement", "above line 1"),
    "save missing": (
        "load motion_0\nfix head throughout\n", None, 2, 1, "the program must end with save", "save motion_1"),
    "save repeated": (
        wrap("fix head throughout", "save motion_1"), None, 4, 1,
        "save repeated: the first save is on line 3", None),
    "save out of place": (
        "load motion_0\nsave motion_1\nfix head throughout\n", None, 2, 1,
        "save must be the last statement", "below line 3"),
    "load outside a session": (
        "load motion_1\nfix head throughout\nsave motion_2\n", None, 1, 1,
        "there is no motion_1 outside a session", "load motion_0"),
    "load not in the session": (
        "load motion_7\nfix head throughout\nsave motion_2\n", SESSION_2, 1, 1,
        "there is no motion named motion_7 in this session", "motion_0, motion_1"),
    "save not the next free name": (
        wrap("fix head throughout"), SESSION_3, 3, 1,
        "save must name the next free motion, motion_3", "save motion_3"),
    "save over the input": (
        "load motion_0\nfix head throughout\nsave motion_0\n", None, 3, 1,
        "save must name the next free motion, motion_1", None),
    "no edit": (wrap("let kick = end"), None, 3, 1, "the program makes no edit", None),
}


@pytest.mark.parametrize("name", REFUSALS)
def test_refusal(name):
    text, session, line, column, message, suggestion = REFUSALS[name]
    with pytest.raises(DSLError) as caught:
        parse(text, session_names=session)
    error = caught.value
    assert (error.line, error.column) == (line, column), error
    assert message in error.message, error
    if suggestion is not None:
        assert suggestion in error.suggestion, error


def test_error_reads_as_one_line():
    with pytest.raises(DSLError) as caught:
        parse(wrap("translate rigth_ankle up at end"))
    assert str(caught.value) == "line 2, column 11: unknown joint 'rigth_ankle' (did you mean right_ankle?)"


PYTHON = [
    "__import__('os').system('x')",
    "import os",
    "import os\nos.system('echo hi')",
    "exec('print(1)')",
    "load motion_0\nlet x = __import__('os').system('x')\nsave motion_1",
    "load motion_0\ntranslate head up at eval('1')\nsave motion_1",
    "def f():\n    return 1",
    "load motion_0; import os",
]


@pytest.mark.parametrize("text", PYTHON)
def test_python_is_refused(text):
    with pytest.raises(DSLError):
        parse(text)


# The grammar and the vocabulary agree --------------------------------------------------------

WORD_SETS = {
    "JOINT": vocabulary.JOINT_WORDS,
    "LIMB": tuple(vocabulary.LIMBS),
    "GROUP": tuple(vocabulary.GROUPS),
    "CONTACT": vocabulary.CONTACTS,
    "DIRECTION": vocabulary.ROTATE_DIRECTIONS + vocabulary.TRANSLATE_DIRECTIONS,
    "RELATION": vocabulary.RELATIONS,
    "QUERY": vocabulary.QUERIES,
    "TEMPO": vocabulary.TEMPOS,
    "AMOUNT": vocabulary.AMOUNT_LEVELS,
    "UNIT": vocabulary.UNITS,
}


def grammar_words() -> dict[str, set[str]]:
    """Word terminal -> its words, read back from the compiled grammar (`(?:a|b)\\b`, `a\\b`)."""
    words = {}
    for terminal in grammar().terminals:
        pattern = terminal.pattern.to_regexp()
        if pattern.endswith(r"\b") and not pattern.startswith("["):  # a word, not a number (SECONDS)
            words[terminal.name] = set(re.sub(r"^\(\?:|\)$", "", pattern.removesuffix(r"\b")).split("|"))
    return words


def test_grammar_word_sets_are_the_vocabulary():
    words = grammar_words()
    assert {name: words[name] for name in WORD_SETS} == {name: set(ws) for name, ws in WORD_SETS.items()}
    keywords = {name: ws for name, ws in words.items() if name not in WORD_SETS}
    assert keywords == {name: {word} for name, word in KEYWORD_TERMINALS.items()}
    assert set(vocabulary.STATEMENTS) <= set(vocabulary.KEYWORDS)
    statements = (Load, Save, Let, Rotate, Translate, Place, Fix, Speed, Pause, Mirror, Turn, Lean, Scale)
    assert tuple(node.keyword for node in statements) == vocabulary.STATEMENTS


def test_vocabulary_is_consistent():
    assert set(vocabulary.JOINT_ALIASES.values()) <= set(JOINTS)
    assert all(set(joints) <= set(JOINTS) for joints in vocabulary.LIMBS.values())
    assert set(vocabulary.EFFECTORS) <= set(JOINTS)
    assert set(vocabulary.ROTATABLE) == {  # the joints docs/language.md lists for rotate
        j for j in JOINTS
        if re.fullmatch(r"(left|right)_(hip|knee|ankle|collar|shoulder|elbow|wrist)|spine\d|neck|head", j)
    }
    assert set(vocabulary.STATEMENT_TIMINGS) == set(vocabulary.EDIT_STATEMENTS)
    assert set(vocabulary.AMOUNT_VALUES) == set(vocabulary.AMOUNT_UNITS)
    assert all(set(m) <= set(JOINTS) | set(vocabulary.LIMBS) for m in vocabulary.GROUPS.values())
    assert set(vocabulary.TURNABLE) <= set(JOINTS) and set(vocabulary.CONTACT_JOINTS) <= set(JOINTS)
    assert all(set(v) == set(vocabulary.AMOUNT_LEVELS) for v in vocabulary.AMOUNT_VALUES.values())


def test_grammar_loads_in_strict_mode():
    Lark.open(str(GRAMMAR_PATH), parser="lalr", strict=True, propagate_positions=True)


# Round trips over generated programs ---------------------------------------------------------

# A generated program binds the first few of NAMES, in order; each strategy below is built once per
# number of names bound, since building strategies afresh inside every draw is what costs time.
NAMES = ("kick", "top", "land")


def points(defined: tuple[str, ...]):
    options = [st.just(Start()), st.just(Middle()), st.just(End()), st.builds(FrameAt, st.integers(0, 999))]
    if defined:
        options.append(st.sampled_from(defined).map(NamedMoment))
    return st.one_of(options)


def anchors(defined):
    seconds = st.decimals(min_value=-5, max_value=5, places=2).filter(lambda d: d != 0).map(float)
    return st.one_of(points(defined), st.builds(Shifted, points(defined), st.integers(-60, 60)),
                     st.builds(lambda p, s: Shifted(p, 0, s), points(defined), seconds))


SEARCHES = [
    (j, q) for j in JOINTS for q in vocabulary.QUERIES
    if not (j == "pelvis" and q in vocabulary.BODY_DISTANCE_QUERIES)
]


def moments(defined):
    restrictions = st.one_of(
        st.none(), st.builds(Before, anchors(defined)), st.builds(After, anchors(defined)),
        st.builds(Between, anchors(defined), anchors(defined)),
    )
    extrema = st.builds(lambda jq, r: Extremum(Joint(jq[0]), jq[1], r), st.sampled_from(SEARCHES), restrictions)
    contacts = st.builds(lambda j, e, r: Contact(Joint(j), e, r), st.sampled_from(vocabulary.CONTACT_JOINTS),
                         st.sampled_from(vocabulary.CONTACTS), restrictions)
    return st.one_of(anchors(defined), extrema, contacts)


def stances(defined):
    restrictions = st.one_of(st.none(), st.builds(After, anchors(defined)), st.builds(Before, anchors(defined)))
    return st.builds(lambda j, r: WhilePlanted(Joint(j), r), st.sampled_from(vocabulary.CONTACT_JOINTS), restrictions)


def amounts(unit: str):
    low, high = vocabulary.AMOUNT_LIMITS[unit]
    exact = st.floats(min_value=low, max_value=high, allow_nan=False, exclude_min=True)
    return st.one_of(
        st.none(), st.sampled_from(vocabulary.AMOUNT_LEVELS).map(NamedAmount),
        exact.map(lambda value: ExactAmount(value, unit)),
    )


def edits(defined):
    moment = moments(defined)
    ranges = st.one_of(st.just(Throughout()), st.builds(FromTo, moment, moment), stances(defined))
    timings = st.one_of(st.builds(At, moment), st.builds(Starting, moment), ranges)
    rotatable = [(j, d) for j, ds in vocabulary.ROTATABLE.items() for d in ds]
    effectors = st.sampled_from(vocabulary.EFFECTORS).map(Joint)
    places = st.builds(
        lambda joint, relation, target, amount, timing: Place(
            joint, relation, target, None if relation == "on" else amount, timing
        ),
        effectors, st.sampled_from(vocabulary.RELATIONS),
        st.one_of(st.just(Ground()), st.sampled_from(JOINTS).map(Joint)), amounts("cm"), timings,
    ).filter(lambda place: place.target != place.joint)
    return st.one_of(
        st.builds(lambda jd, a, t: Rotate(Joint(jd[0]), Direction(jd[1]), a, t),
                  st.sampled_from(rotatable), amounts("deg"), timings),
        st.builds(Translate, effectors, st.sampled_from(vocabulary.TRANSLATE_DIRECTIONS).map(Direction),
                  amounts("cm"), timings),
        places,
        st.builds(Fix, effectors, ranges),
        st.builds(Speed, st.sampled_from(vocabulary.TEMPOS), amounts("x"), ranges),
        st.builds(Pause, st.builds(At, moment), st.integers(1, 300)),
        st.builds(Mirror, st.sampled_from(tuple(vocabulary.LIMBS)), st.one_of(st.none(), ranges)),
        st.builds(Turn, st.sampled_from(vocabulary.TURNABLE).map(Joint),
                  st.sampled_from(vocabulary.TURN_DIRECTIONS).map(Direction), degrees(120), timings),
        st.builds(Lean, st.sampled_from(vocabulary.LEAN_DIRECTIONS).map(Direction), degrees(60), timings),
        st.builds(Scale, st.one_of(st.sampled_from(JOINTS).map(Joint), st.sampled_from(tuple(vocabulary.GROUPS)).map(Group),
                                   st.sampled_from(tuple(vocabulary.LIMBS) + vocabulary.SCALE_WHOLES).map(BodyPart)),
                  st.one_of(st.none(), st.sampled_from(vocabulary.AMOUNT_LEVELS).map(NamedAmount),
                            st.floats(min_value=0, max_value=4, exclude_min=True).map(lambda v: ExactAmount(v, "x"))),
                  ranges),
        st.builds(lambda j, d, a, t: Rotate(Group(j), Direction(d), a, t), st.sampled_from(("knees", "elbows", "hips")),
                  st.just("flex"), amounts("deg"), timings),
        st.builds(lambda a, t: Place(Group("hands"), "on", Group("hips"), None, t), st.none(), timings),
    )


def degrees(high: float):
    return st.one_of(st.none(), st.sampled_from(vocabulary.AMOUNT_LEVELS).map(NamedAmount),
                     st.floats(min_value=0, max_value=high, exclude_min=True).map(lambda v: ExactAmount(v, "deg")))


MOMENTS = [moments(NAMES[:n]) for n in range(len(NAMES) + 1)]
EDITS = [edits(NAMES[:n]) for n in range(len(NAMES) + 1)]


@st.composite
def programs(draw):
    bound = draw(st.integers(0, len(NAMES)))
    lets = [Let(name, draw(MOMENTS[i])) for i, name in enumerate(NAMES[:bound])]
    body = draw(st.lists(EDITS[bound], min_size=1, max_size=4))
    return Program((Load("motion_0"), *lets, *body, Save("motion_1")))


@settings(max_examples=150, deadline=None)
@given(programs())
def test_generated_programs_round_trip(generated):
    text = generated.to_text()
    assert parse(text) == generated
    assert parse(text).to_text() == text


@settings(max_examples=100, deadline=None)
@given(st.floats(min_value=0, max_value=1e12, exclude_min=True, allow_nan=False, allow_infinity=False))
def test_exact_amounts_print_without_loss(value):
    amount = ExactAmount(value, "cm")
    assert parse_syntax(wrap(f"translate head up {amount.to_text()} at end")).statements[1].amount == amount
