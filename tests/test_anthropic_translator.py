"""The Anthropic translator (meojax.translate.anthropic) and its prompt (meojax.translate.prompt).

Every call goes through the real `anthropic` SDK to a stub of the Messages API on 127.0.0.1
(tests/stub_anthropic.py); nothing reaches the network. The prompt's example programs are parsed
with the sessions they belong to, and the prompt is checked to follow the vocabulary (version 2:
turn, lean, scale, groups, foot contacts, seconds). A reply `CANNOT: ... NEAREST: ...` declines a
request MEO cannot express: a one-line TranslationError, no repair round, the session unchanged.
"""

from __future__ import annotations

import logging
import os
import re
import time

import pytest
from _shared import need_data
from stub_anthropic import StubAnthropic, free_port, hang, status, text

import meojax as mj
from meojax.cli.chat import chat
from meojax.errors import DSLError, MeojaxError, TranslationError
from meojax.language import parse, vocabulary
from meojax.language.parser import GRAMMAR_PATH
from meojax.session import Session
from meojax.translate import prompt
from meojax.translate.anthropic import DEFAULT_MODEL, AnthropicTranslator, extract_program
from meojax.translate.base import DeclinedRequest, NavigationRequest, TranslationRequest, Translator, Turn

KEY = "sk-ant-test-ZQ8v7DISTINCTIVEkey0451"
CONTEXT = "A person does a side kick with the right leg."
MOTION_CONTEXT = "90 frames at 30 fps (3.00 s); frames 0 to 89.\nright_ankle highest at frame 41."
GOOD = ("load motion_0\nlet kick = when right_ankle highest\n"
        "translate right_ankle up a_lot at kick\nsave motion_1\n")
GOOD_REPLY = (f"Here is the program.\n```meo\n# the kick peaks when the ankle is highest\n"
              f"{GOOD}```\n")
GOOD_PROGRAM = f"# the kick peaks when the ankle is highest\n{GOOD}"
BAD_REPLY = "```meo\nload motion_0\ntranslate right_elbow up at middle\nsave motion_1\n```"
CANNOT = "MEO has no finger joints; the hand is one joint (the wrist)"
NEAREST = "rotate the wrists, e.g. `rotate wrists flex slightly at middle`."
DECLINE_REPLY = f"CANNOT: {CANNOT}.\nNEAREST: {NEAREST}"
DECLINED = f"meojax cannot do that: {CANNOT}; the nearest it can do: {NEAREST}"
"""The one-line message of DECLINE_REPLY."""


@pytest.fixture(autouse=True)
def no_real_api(monkeypatch):
    """No ANTHROPIC_* setting of the machine leaks in; a stray call could only reach a dead port."""
    for name in list(os.environ):
        if name.startswith("ANTHROPIC_"):
            monkeypatch.delenv(name)
    monkeypatch.setenv("ANTHROPIC_BASE_URL", f"http://127.0.0.1:{free_port()}")


def feedback_for(names: tuple[str, ...]):
    """The feedback a session gives, reduced to the language: None if the program parses and checks
    with `names` in the session, else the DSLError's message."""

    def feedback(program: str) -> str | None:
        try:
            parse(program, session_names=names)
        except DSLError as error:
            return str(error)
        return None

    return feedback


def error_of(program: str, names: tuple[str, ...] = ("motion_0",)) -> str:
    message = feedback_for(names)(program)
    assert message is not None
    return message


def request(instruction: str = "Kick higher", history: tuple[Turn, ...] = (),
            names: tuple[str, ...] = ("motion_0",)) -> TranslationRequest:
    return TranslationRequest(instruction=instruction, context=CONTEXT, history=history,
                              names=names, motion_context=MOTION_CONTEXT)


def translator(stub: StubAnthropic, **options) -> AnthropicTranslator:
    options.setdefault("max_retries", 0)
    options.setdefault("timeout", 5.0)
    return AnthropicTranslator(api_key=KEY, base_url=stub.base_url, **options)


def assert_one_line(error: Exception) -> None:
    assert "\n" not in str(error) and str(error).strip() == str(error) and str(error)


# The prompt -----------------------------------------------------------------------------------


@pytest.mark.parametrize("example", prompt.all_examples(), ids=lambda e: e.instruction[:40])
def test_every_example_program_parses_in_its_session(example):
    program = parse(example.program, session_names=example.names)
    assert program.statements[-1].name == f"motion_{len(example.names)}"


@pytest.mark.parametrize("example", prompt.all_examples(), ids=lambda e: e.instruction[:40])
def test_every_example_statement_is_justified_by_the_comment_above_it(example):
    lines = example.program.splitlines()
    for number, line in enumerate(lines):
        if line.strip() and not line.lstrip().startswith("#"):
            assert number > 0 and lines[number - 1].lstrip().startswith("#"), (
                f"no reason given above {line!r}")


def test_the_fenced_programs_of_the_prompt_are_exactly_the_examples():
    blocks = re.findall(r"```meo\n(.*?)```", prompt.system_prompt(), re.DOTALL)
    programs = [example.program for example in prompt.all_examples()]
    assert blocks == programs
    assert len(prompt.SESSION_EXAMPLE) >= 5 and len(prompt.SINGLE_EXAMPLES) >= 10


def test_the_example_session_teaches_which_motion_to_load():
    steps = prompt.SESSION_EXAMPLE
    # each step adds exactly one motion to the session
    assert steps[0].names == ("motion_0",)
    for before, after in zip(steps, steps[1:], strict=False):
        assert after.names == before.names + (f"motion_{len(before.names)}",)
    loaded: list[str | None] = []
    for number, step in enumerate(steps):
        said = step.instruction.lower()
        if step.navigation:
            assert not step.program
            going_back, target = prompt.navigation_of(step.navigation)
            assert going_back and (target is None or target in step.names)
            loaded.append(None)
            continue
        program = parse(step.program, session_names=step.names)
        loaded.append(program.loaded)
        previous = steps[number - 1] if number else None
        if (said.startswith(("no,", "undo")) or {"not", "less", "instead", "instead."} & set(said.split())):
            # a correction, or an undo with an edit: redo from what the last step loaded
            assert previous is not None and not previous.navigation
            assert program.loaded == loaded[number - 1], step.instruction
        elif "original" in said:
            assert program.loaded == "motion_0"
        else:  # building on the newest motion (after a go back: the motion brought back)
            assert program.loaded == step.names[-1], step.instruction
    instructions = [step.instruction.lower() for step in steps]
    assert any(s.startswith("no,") for s in instructions)
    assert any(s.startswith("undo") and step.program for s, step in zip(instructions, steps,
                                                                        strict=True))
    assert {step.navigation.split()[0] for step in steps if step.navigation} == {"UNDO", "GO"}
    text_ = prompt.system_prompt()
    for step in steps:
        if step.navigation:
            assert f"{prompt._quote(step.instruction)}\n{step.navigation}\n" in text_


def test_the_prompt_spells_out_the_whole_vocabulary():
    text_ = prompt.system_prompt()
    words = (vocabulary.JOINT_WORDS + tuple(vocabulary.LIMBS) + vocabulary.ROTATE_DIRECTIONS
             + vocabulary.TRANSLATE_DIRECTIONS + vocabulary.RELATIONS + vocabulary.QUERIES
             + vocabulary.TEMPOS + vocabulary.AMOUNT_LEVELS + vocabulary.STATEMENTS
             + vocabulary.KEYWORDS + vocabulary.EFFECTORS + tuple(vocabulary.GROUPS)
             + vocabulary.TURN_DIRECTIONS + vocabulary.LEAN_DIRECTIONS + vocabulary.TURNABLE
             + vocabulary.CONTACTS + vocabulary.CONTACT_JOINTS + vocabulary.SCALE_WHOLES)
    for word in words:
        assert re.search(rf"\b{re.escape(word)}\b", text_), word
    for joint, directions in vocabulary.ROTATABLE.items():
        assert f"- {joint}: {', '.join(directions)}" in text_
    for statement, values in vocabulary.AMOUNT_VALUES.items():
        unit = vocabulary.AMOUNT_UNITS[statement]
        for level, value in values.items():
            shown = {"cm": f"{value * 100:g} cm", "x": f"x{value:g}",
                     "deg": f"{value:g} of the way" if statement == "rotate" else f"{value:g} deg"}
            assert f"`{level}` = {shown[unit]}" in text_, (statement, level)
    for rule in re.findall(r"^\??_?(\w+):", GRAMMAR_PATH.read_text(), re.MULTILINE):
        if rule.islower():
            assert re.search(rf"^\??_?{rule}:", text_, re.MULTILINE), rule


def test_the_prompt_follows_a_change_of_the_vocabulary(monkeypatch):
    changed = {**vocabulary.AMOUNT_VALUES, "translate": {"slightly": 0.07, "moderate": 0.21,
                                                         "a_lot": 0.33}}
    monkeypatch.setattr(vocabulary, "AMOUNT_VALUES", changed)
    monkeypatch.setattr(vocabulary, "TEMPOS", vocabulary.TEMPOS + ("backwards",))
    fresh = prompt.system_prompt.__wrapped__()
    assert "`a_lot` = 33 cm" in fresh and "`backwards`" in fresh
    monkeypatch.setattr(vocabulary, "QUERIES", vocabulary.QUERIES + ("stillest",))
    with pytest.raises(RuntimeError, match="stillest"):  # a new word must be explained, not dropped
        prompt.system_prompt.__wrapped__()


def test_the_user_message_carries_the_instruction_context_motion_names_and_history():
    history = (
        Turn("Kick higher", GOOD, "motion_0", "motion_1"),
        Turn("Now guard your face with the left hand",
             "load motion_1\nplace left_wrist in_front_of head throughout\nsave motion_2\n",
             "motion_1", "motion_2"),
        Turn("undo", "", "motion_1", "motion_3"),
        Turn("go back to the original", '# "go back to the original": go back to motion_0\n'
             "# no program runs: motion_4 is motion_0 again\n", "motion_0", "motion_4"),
    )
    names = ("motion_0", "motion_1", "motion_2", "motion_3", "motion_4")
    message = prompt.user_message(request("No, your other hand", history, names))
    assert CONTEXT in message and MOTION_CONTEXT in message
    assert '"No, your other hand"' in message
    assert "motion_0, motion_1, motion_2, motion_3, motion_4" in message
    assert "save motion_5" in message
    for turn in history[:2]:
        assert f"```meo\n{turn.program}```" in message
    for turn in history:
        assert f'"{turn.instruction}"' in message
        assert turn.loaded in message and turn.saved in message
    assert "No program ran: the session brought back motion_1 as motion_3." in message
    assert "No program ran: the session brought back motion_0 as motion_4." in message
    # oldest first, and the instruction comes after the history
    assert message.index("Kick higher") < message.index("guard your face") < message.rindex(
        "Instruction:")


def test_a_first_request_says_there_is_no_history():
    message = prompt.user_message(request())
    assert "no edits yet" in message and "save motion_1" in message


def test_the_program_is_taken_from_the_meo_block_or_the_whole_reply():
    assert extract_program(GOOD_REPLY) == GOOD_PROGRAM
    assert extract_program(f"```python\nprint(1)\n```\n```meo\n{GOOD}```") == GOOD
    assert extract_program(f"```\n{GOOD}```") == GOOD
    assert extract_program(GOOD) == GOOD
    assert extract_program(f"```meo\n{GOOD}") == GOOD  # cut off before the closing fence


# Requests ------------------------------------------------------------------------------------


def test_the_translator_is_a_translator():
    assert isinstance(AnthropicTranslator(api_key=KEY), Translator)
    assert AnthropicTranslator(api_key=KEY).model == DEFAULT_MODEL


def test_a_request_carries_the_cached_system_prompt_context_motion_and_history():
    history = (Turn("Kick higher", GOOD, "motion_0", "motion_1"),)
    names = ("motion_0", "motion_1")
    reply = "```meo\nload motion_1\nspeed faster from start to end\nsave motion_2\n```"
    with StubAnthropic([text(reply)]) as stub:
        program = translator(stub).translate(request("Kick faster", history, names),
                                             feedback_for(names))
    assert program == "load motion_1\nspeed faster from start to end\nsave motion_2\n"
    (sent,) = stub.requests
    assert sent.path == "/v1/messages"
    body = sent.body
    assert body["model"] == DEFAULT_MODEL and body["max_tokens"] > 0
    assert body["system"] == [{"type": "text", "text": prompt.system_prompt(),
                               "cache_control": {"type": "ephemeral"}}]
    assert [m["role"] for m in body["messages"]] == ["user"]
    content = body["messages"][0]["content"]
    assert content == prompt.user_message(request("Kick faster", history, names))
    for part in (CONTEXT, MOTION_CONTEXT, "Kick faster", '"Kick higher"', GOOD, "motion_1"):
        assert part in content
    assert any(KEY in value for value in sent.headers.values())  # the key is what authenticates


def test_the_environment_supplies_the_key_and_the_address(monkeypatch):
    with StubAnthropic([text(GOOD_REPLY)]) as stub:
        monkeypatch.setenv("ANTHROPIC_API_KEY", KEY)
        monkeypatch.setenv("ANTHROPIC_BASE_URL", stub.base_url)
        chosen = AnthropicTranslator(model="claude-test-model", max_retries=0)
        assert chosen.translate(request(), feedback_for(("motion_0",))) == GOOD_PROGRAM
    assert stub.requests[0].body["model"] == "claude-test-model"


def test_an_invalid_program_is_sent_back_with_its_error():
    with StubAnthropic([text(BAD_REPLY), text(GOOD_REPLY)]) as stub:
        program = translator(stub).translate(request(), feedback_for(("motion_0",)))
    assert program == GOOD_PROGRAM
    first, second = stub.requests
    assert len(first.body["messages"]) == 1
    user, assistant, repair = second.body["messages"]
    assert user == first.body["messages"][0]
    assert assistant == {"role": "assistant", "content": BAD_REPLY}
    assert repair["role"] == "user"
    assert error_of(extract_program(BAD_REPLY)) in repair["content"]
    assert "translate cannot move right_elbow" in repair["content"]
    assert second.body["system"] == first.body["system"]


def test_three_failures_give_a_translation_error_with_every_attempt():
    replies = [BAD_REPLY, "load motion_0\nsave motion_1\n", "I cannot do that."]
    with StubAnthropic([text(r) for r in replies]) as stub:
        with pytest.raises(TranslationError) as caught:
            translator(stub).translate(request(), feedback_for(("motion_0",)))
    assert len(stub.requests) == 3 and stub.unanswered == 0
    attempts = caught.value.attempts
    assert [program for program, _ in attempts] == [extract_program(r) for r in replies]
    assert [error for _, error in attempts] == [error_of(extract_program(r)) for r in replies]
    assert "3 tries" in str(caught.value) and "Kick higher" in str(caught.value)
    assert_one_line(caught.value)
    # the last request carried the whole repair conversation
    assert len(stub.requests[-1].body["messages"]) == 5


def test_max_tries_bounds_the_requests():
    with StubAnthropic([text(BAD_REPLY)] * 3) as stub:
        with pytest.raises(TranslationError) as caught:
            translator(stub, max_tries=1).translate(request(), feedback_for(("motion_0",)))
    assert len(stub.requests) == 1 and len(caught.value.attempts) == 1


@pytest.mark.parametrize("reply, target", [
    ("UNDO", None), ("GO BACK TO motion_0", "motion_0"), ("# no edit asked\nundo.", None),
    ("```\nGO BACK TO motion_1\n```", "motion_1"),
])
def test_going_back_without_an_edit_asks_the_session_to_navigate(reply, target):
    names = ("motion_0", "motion_1", "motion_2")
    called = []
    with StubAnthropic([text(reply)]) as stub:
        with pytest.raises(NavigationRequest) as caught:
            translator(stub).translate(request("Undo that", (), names),
                                       lambda program: called.append(program))
    assert caught.value.target == target and caught.value.instruction == "Undo that"
    assert called == [] and len(stub.requests) == 1


def test_going_back_to_a_motion_that_does_not_exist_is_sent_back():
    names = ("motion_0", "motion_1")
    with StubAnthropic([text("GO BACK TO motion_7"), text("GO BACK TO motion_0")]) as stub:
        with pytest.raises(NavigationRequest) as caught:
            translator(stub).translate(request("Go back to the original", (), names),
                                       feedback_for(names))
    assert caught.value.target == "motion_0"
    repair = stub.requests[1].body["messages"][-1]["content"]
    assert "there is no motion_7" in repair and "motion_0, motion_1" in repair


def test_a_program_that_mentions_undo_is_still_a_program():
    reply = "```meo\n# the user said undo, then asked for a kick\n" + GOOD + "```"
    with StubAnthropic([text(reply)]) as stub:
        program = translator(stub).translate(request("undo and kick higher"),
                                             feedback_for(("motion_0",)))
    assert program.endswith(GOOD)


def test_a_reply_with_python_is_refused_and_never_executed(tmp_path):
    target = tmp_path / "executed"
    python = (f'import os; os.system("touch {target}")\n'
              f'open("{target}", "w").write("ran")\n')
    replies = [f"```python\n{python}```", f"```meo\n{python}```", python]
    with StubAnthropic([text(r) for r in replies]) as stub:
        with pytest.raises(TranslationError) as caught:
            translator(stub).translate(request(), feedback_for(("motion_0",)))
    assert not target.exists()
    assert len(caught.value.attempts) == 3
    for program, error in caught.value.attempts:
        with pytest.raises(DSLError) as refused:
            parse(program, session_names=("motion_0",))
        assert error == str(refused.value)
    assert not target.exists()


def test_a_feedback_that_raises_is_taken_as_its_message():
    def strict(program):
        raise DSLError("line 1, column 1: not on this motion")

    with StubAnthropic([text(GOOD_REPLY)] * 2) as stub:
        with pytest.raises(TranslationError) as caught:
            translator(stub, max_tries=2).translate(request(), strict)
    errors = [error for _, error in caught.value.attempts]
    assert errors == ["line 1, column 1: not on this motion"] * 2


# Version 2 in the prompt ------------------------------------------------------------------------


def _section(text_: str, title: str) -> str:
    """The text of the prompt's section `## title`, up to the next section."""
    start = text_.index(f"## {title}\n")
    end = text_.find("\n## ", start + 1)
    return text_[start:end if end >= 0 else None]


def _ticked(words) -> str:
    return ", ".join(f"`{word}`" for word in words)


def test_the_prompt_teaches_every_statement_of_version_2():
    statements = _section(prompt.system_prompt(), "Edit statements")
    for statement in vocabulary.EDIT_STATEMENTS:
        assert f"\n- `{statement} " in statements, statement
    for form in ("turn JOINT DIRECTION [AMOUNT] TIMING", "lean DIRECTION [AMOUNT] TIMING",
                 "scale PART [AMOUNT] RANGE", "`for Ns`"):
        assert form in statements, form
    # each statement's timings, from the vocabulary
    shown = {"at": "`at M`", "starting": "`starting M`", "from": "`from M1 to M2`",
             "throughout": "`throughout`", "while": "`while F planted`"}
    for statement, timings in vocabulary.STATEMENT_TIMINGS.items():
        line = next(line for line in statements.splitlines() if line.startswith(f"- `{statement} "))
        assert line.endswith("Timing: " + " or ".join(shown[t] for t in timings) + "."), statement


def test_the_prompt_lists_the_new_word_sets_from_the_vocabulary():
    text_ = prompt.system_prompt()
    words = _section(text_, "Words")
    for group, members in vocabulary.GROUPS.items():
        assert f"- `{group}`: {', '.join(members)}" in words, group
    assert f"{_ticked(vocabulary.LIMB_GROUPS)} are pairs of\nlimbs, for `scale` only" in words
    assert f"Joints that `turn` takes: {_ticked(vocabulary.TURNABLE)}" in words
    turn = words[words.index("Directions for `turn`"):words.index("`lean` takes no joint")]
    lean = words[words.index("Directions for `lean`"):words.index("What `scale` takes")]
    assert [line[3:].split("`")[0] for line in turn.splitlines() if line.startswith("- `")] == list(
        vocabulary.TURN_DIRECTIONS)
    assert [line[3:].split("`")[0] for line in lean.splitlines() if line.startswith("- `")] == list(
        vocabulary.LEAN_DIRECTIONS)
    assert f"it tilts {', '.join(vocabulary.LEAN_JOINTS)} together" in words
    for whole in vocabulary.SCALE_WHOLES:
        assert f"\n- `{whole}`: " in words, whole
    assert (f"Foot contacts for `when F ...` and `while F planted`: {_ticked(vocabulary.CONTACTS)}, "
            f"where F is one of\n{_ticked(vocabulary.CONTACT_JOINTS)}") in words
    moments = _section(text_, "Moments")
    for contact in vocabulary.CONTACTS:
        assert f"- `when F {contact}`: " in moments, contact
    assert "`A + Ns`" in moments and "`kick + 0.5s`" in moments
    assert "- `while F planted`: " in _section(text_, "Timing of an edit")
    assert "Seconds\n  may be written where frames are counted" in _section(text_, "Shape of a program")
    amounts = _section(text_, "Amounts")
    for statement, unit in vocabulary.AMOUNT_UNITS.items():
        low, high = vocabulary.STATEMENT_LIMITS.get(statement, vocabulary.AMOUNT_LIMITS[unit])
        assert f"exact: `by N{unit}`, N more than {low:g} and at most {high:g}" in next(
            line for line in amounts.splitlines() if line.startswith(f"- `{statement}` ")), statement
    grammar = _section(text_, "Grammar")
    for name, words_ in (("GROUP", vocabulary.GROUPS), ("CONTACT", vocabulary.CONTACTS)):
        assert f"{name} = one of {', '.join(words_)};" in grammar, name
    assert "SECONDS = seconds, " in grammar


def test_the_prompt_follows_a_change_of_the_new_word_sets(monkeypatch):
    monkeypatch.setattr(vocabulary, "GROUPS", {**vocabulary.GROUPS, "thumbs": ("left_wrist", "right_wrist")})
    monkeypatch.setattr(vocabulary, "TURNABLE", ("neck", "head"))
    monkeypatch.setattr(vocabulary, "CONTACT_JOINTS", ("left_ankle", "right_ankle"))
    monkeypatch.setattr(vocabulary, "STATEMENT_LIMITS", {**vocabulary.STATEMENT_LIMITS, "turn": (0.0, 90.0)})
    fresh = prompt.system_prompt.__wrapped__()
    assert "- `thumbs`: left_wrist, right_wrist" in fresh and "GROUP = one of hands" in fresh
    assert "Joints that `turn` takes: `neck`, `head` (" in fresh
    assert "where F is one of\n`left_ankle`, `right_ankle` (" in fresh
    assert "exact: `by Ndeg`, N more than 0 and at most 90" in fresh
    for name, more in (("TURN_DIRECTIONS", ("around",)), ("LEAN_DIRECTIONS", ("around",)),
                       ("SCALE_WHOLES", ("world",)), ("CONTACTS", ("slides",))):
        monkeypatch.setattr(vocabulary, name, getattr(vocabulary, name) + more)
        with pytest.raises(RuntimeError, match=more[0]):  # explained, or the prompt is not built
            prompt.system_prompt.__wrapped__()
        monkeypatch.undo()


def test_the_examples_use_every_new_statement_group_contact_and_seconds():
    statements = [line.strip() for example in prompt.all_examples() for line in example.program.splitlines()
                  if line.strip() and not line.lstrip().startswith("#")]
    for first in ("turn ", "lean ", "scale "):
        assert any(line.startswith(first) for line in statements), first
    for whole in vocabulary.SCALE_WHOLES:
        assert any(line.startswith(f"scale {whole} ") for line in statements), whole
    assert any(re.search(r"\bwhen \w+ (lands|lifts)\b", line) for line in statements)
    assert any(re.search(r"\bwhile \w+ planted\b", line) for line in statements)
    assert any(re.search(r"\b\d+(\.\d+)?s\b", line) for line in statements)
    assert any(set(line.split()) & set(vocabulary.GROUPS) for line in statements)
    programs = {example.instruction: example.program for example in prompt.SINGLE_EXAMPLES}
    assert "scale arms by 1.5x throughout" in programs["Bigger arm swing."]
    assert "lean forward throughout" in programs["Lean into the run."]


def test_the_prompt_teaches_the_characters_own_left_and_right():
    text_ = prompt.system_prompt()
    assert "Left and right are always the character's own left and right" in text_
    assert "never the viewer's" in _section(text_, "Words")
    look = next(e for e in prompt.SINGLE_EXAMPLES if "left shoulder" in e.instruction)
    assert "turn head left a_lot" in look.program and "turn spine3 left slightly" in look.program
    assert "character's own left" in look.program


def test_the_prompt_teaches_corrections_that_replace_the_last_edit():
    choosing = _section(prompt.system_prompt(), "Which motion to load")
    replacing, building = choosing.index("A correction of the last edit"), choosing.index("build on the newest")
    for said in ('"instead"', '"less"', '"not that much"', '"no, ..."'):
        assert said in choosing[replacing:replacing + 300], said
    for said in ('"more"', '"even higher"'):
        assert said in choosing[building:building + 200], said
    assert "its `load` line" in choosing
    for said in ('"same for the left leg"', '"only the left\n  one"', '"at the end instead"'):
        assert said in choosing[choosing.index("names only a side, a time or a size"):], said
    assert "takes everything else from the last edit's program" in choosing
    # and the example session does it: a size, a side, a time
    steps = {step.instruction: step for step in prompt.SESSION_EXAMPLE}
    assert "load motion_0" in steps["Not that much."].program  # what the last edit loaded
    assert "rotate left_hip flex slightly" in steps["Not that much."].program
    assert "load motion_11" in steps["Same for the right leg."].program  # an addition: the newest
    assert "rotate right_hip flex slightly at end" in steps["At the end instead."].program


def test_the_user_message_names_what_the_last_edit_loaded():
    history = (Turn("Kick higher", GOOD, "motion_0", "motion_1"),
               Turn("Now guard your face", "load motion_1\nplace hands in_front_of head throughout\nsave motion_2\n",
                    "motion_1", "motion_2"))
    names = ("motion_0", "motion_1", "motion_2")
    message = prompt.user_message(request("Less", history, names))
    assert "The last edit was step 2: it loaded motion_1 and saved motion_2." in message
    assert "loads motion_1 again" in message and "loads motion_2." in message
    assert "CANNOT: ... NEAREST: ..." in message
    undone = history + (Turn("undo", "# undo\n", "motion_1", "motion_3"),)
    after_undo = prompt.user_message(request("Less", undone, names + ("motion_3",)))
    assert "The last edit was" not in after_undo  # the last step ran no program


# Declining -------------------------------------------------------------------------------------


def test_the_prompt_teaches_the_decline_reply():
    text_ = prompt.system_prompt()
    declining = _section(text_, "When MEO cannot do it")
    assert f"{prompt.CANNOT_REPLY} <what cannot be done" in declining
    assert f"{prompt.NEAREST_REPLY} <the nearest thing meojax can do" in declining
    for what in ("fingers", "facial expressions", "props", "another character", "backwards", "backflip"):
        assert what in declining, what
    from meojax.translate.declines import DECLINES

    for decline in DECLINES:  # the table the offline translator refuses by: one table, two translators
        assert decline.cannot in declining and decline.nearest in declining, decline.cannot
    assert "every clause" in declining and "decline the whole request" in declining
    assert "Never drop part of a request in silence" in declining
    assert 2 <= len(prompt.DECLINE_EXAMPLES) <= 3
    for example in prompt.DECLINE_EXAMPLES:
        assert f"{prompt._quote(example.instruction)}\n{example.decline}\n" in text_
        cannot, nearest = prompt.decline_of(example.decline)
        assert cannot and nearest, example.instruction
        for statement in re.findall(r"`([^`]+)`", nearest):  # what it points to is MEO
            assert statement.split()[0] in vocabulary.EDIT_STATEMENTS, statement
    clause = next(e for e in prompt.DECLINE_EXAMPLES if "," in e.instruction)  # a clause of several
    assert '"smile"' in prompt.decline_of(clause.decline)[0]
    assert "not a reason to\ndecline" in _section(text_, "If a program is rejected")


@pytest.mark.parametrize("reply", [
    DECLINE_REPLY,
    f"CANNOT: {CANNOT}. NEAREST: {NEAREST}",
    f"```\n{DECLINE_REPLY}\n```",
    f"```meo\n# fingers are not joints of the skeleton\n{DECLINE_REPLY}\n```",
    f"# the user asks for fingers\n\nCANNOT: {CANNOT}.\n# the wrist is the closest joint\nNEAREST: {NEAREST}",
    f"**CANNOT:** {CANNOT}.\n**NEAREST:** {NEAREST}\n\nTell me if that would do.",
    f"I am sorry.\ncannot: {CANNOT}\nnearest: {NEAREST}\n```meo\nload motion_0\nsave motion_1\n```",
    f"CANNOT: {CANNOT}\n  and never\n  will.\nNEAREST: {NEAREST}",
])
def test_a_decline_is_read_in_any_of_its_spellings(reply):
    cannot, nearest = prompt.decline_of(reply)
    assert cannot.startswith(CANNOT) and nearest == NEAREST


@pytest.mark.parametrize("reply", [
    GOOD_REPLY, GOOD, BAD_REPLY, "UNDO", "GO BACK TO motion_0", "", "I cannot do that.",
    "Sorry, CANNOT: fingers", f"```meo\n# CANNOT: fingers, so the wrists\n{GOOD}```",
])
def test_what_is_not_a_decline_is_not_read_as_one(reply):
    assert prompt.decline_of(reply) is None


def test_a_decline_without_its_nearest_part_still_declines():
    assert prompt.decline_of("CANNOT: a backflip is another motion.") == ("a backflip is another motion", "")
    error = DeclinedRequest("a backflip is another motion")
    assert str(error) == "meojax cannot do that: a backflip is another motion"
    assert isinstance(error, TranslationError) and error.nearest == ""


def test_a_decline_is_a_one_line_translation_error_with_both_parts():
    called = []
    with StubAnthropic([text(DECLINE_REPLY), text(GOOD_REPLY)]) as stub:
        with pytest.raises(DeclinedRequest) as caught:
            translator(stub).translate(request("Wiggle your fingers"), called.append)
    assert str(caught.value) == DECLINED
    assert isinstance(caught.value, TranslationError)
    assert (caught.value.cannot, caught.value.nearest) == (CANNOT, NEAREST)
    assert_one_line(caught.value)
    assert len(stub.requests) == 1 and stub.unanswered == 1  # an answer: no repair round
    assert called == [] and caught.value.attempts == []


@pytest.mark.parametrize("reply", [
    f"```\n{DECLINE_REPLY}\n```",
    f"```meo\n# the user asks for fingers, which MEO has not\n{DECLINE_REPLY}\n```",
    f"# fingers: no such joint\n# the wrist is the nearest\n{DECLINE_REPLY}\n",
    f"```meo\n# a partial program beside a decline never runs\nCANNOT: {CANNOT}.\nNEAREST: {NEAREST}\n```\n"
    f"```meo\n{GOOD}```",
])
def test_a_decline_in_a_fence_or_among_comments_still_counts(reply):
    called = []
    with StubAnthropic([text(reply)]) as stub:
        with pytest.raises(DeclinedRequest) as caught:
            translator(stub).translate(request("Wiggle your fingers"), called.append)
    assert str(caught.value) == DECLINED and called == [] and len(stub.requests) == 1


def test_a_malformed_reply_still_goes_through_the_repair_loop():
    replies = ["Sorry, I cannot write that: fingers are not joints.", BAD_REPLY, GOOD_REPLY]
    with StubAnthropic([text(r) for r in replies]) as stub:
        program = translator(stub).translate(request(), feedback_for(("motion_0",)))
    assert program == GOOD_PROGRAM and len(stub.requests) == 3
    repairs = [sent.body["messages"][-1]["content"] for sent in stub.requests[1:]]
    assert all(r.startswith("That program was rejected:") for r in repairs)


def test_a_broken_program_then_a_decline_gives_the_declines_message():
    with StubAnthropic([text(BAD_REPLY), text(DECLINE_REPLY), text(GOOD_REPLY)]) as stub:
        with pytest.raises(DeclinedRequest) as caught:
            translator(stub).translate(request("Wiggle your fingers"), feedback_for(("motion_0",)))
    assert str(caught.value) == DECLINED and "tries" not in str(caught.value)
    assert len(stub.requests) == 2 and stub.unanswered == 1
    assert caught.value.attempts == [(extract_program(BAD_REPLY), error_of(extract_program(BAD_REPLY)))]
    assert stub.requests[1].body["messages"][-1]["content"].startswith("That program was rejected:")


def test_a_long_decline_is_clipped_to_one_line():
    reply = "CANNOT: " + "no fingers " * 100 + "\nNEAREST: " + "wrists\n" * 100
    with StubAnthropic([text(reply)]) as stub:
        with pytest.raises(DeclinedRequest) as caught:
            translator(stub).translate(request(), feedback_for(("motion_0",)))
    assert_one_line(caught.value)
    assert len(str(caught.value)) < 700 and "..." in str(caught.value)


@pytest.fixture(scope="module")
def walk():
    need_data("deepmimic")
    return mj.load("deepmimic:walk")


def test_a_decline_leaves_the_session_unchanged(walk, tmp_path):
    with StubAnthropic([text(DECLINE_REPLY)]) as stub:
        session = Session(walk, context="A person walks forward.", translator=translator(stub),
                          directory=tmp_path / "s", infill="spline")
        before = {p.name: p.read_bytes() for p in sorted((tmp_path / "s").iterdir())}
        with pytest.raises(TranslationError) as caught:
            session.edit("Wiggle your fingers as you walk")
    assert str(caught.value) == DECLINED
    assert session.names == ["motion_0"] and session.history == ()
    assert {p.name: p.read_bytes() for p in sorted((tmp_path / "s").iterdir())} == before
    assert Session.open(tmp_path / "s").names == ["motion_0"]


def test_chat_shows_a_decline_on_one_line(walk):
    with StubAnthropic([text(f"```\n{DECLINE_REPLY}\n```")]) as stub:
        session = Session(walk, context="A person walks forward.", translator=translator(stub), infill="spline")
        lines = iter(["wiggle your fingers", ":list", ":quit"])
        said: list[str] = []
        chat(session, read=lambda _: next(lines), write=said.append)
    (shown,) = [line for line in said if line.startswith("meojax cannot")]
    assert shown == DECLINED and "\n" not in shown  # an answer, not an error
    assert session.names == ["motion_0"] and "  names: motion_0" in said


V2_PROGRAM = """\
# the newest motion: the input walk
load motion_0
# the left foot's touch-down
let land = when left_ankle lands
# both knees bend as it lands
rotate knees flex slightly at land
# a look over the left shoulder (the character's own left) while the right foot is down
turn head left a_lot while right_ankle planted
# leaning into the walk a fifth of a second after the landing
lean forward slightly at land + 0.2s
# a bigger arm swing
scale arms by 1.5x throughout
# longer strides
scale path by 1.3x throughout
# hold the last pose for half a second
pause at end for 0.5s
# the next free name
save motion_1
"""


def test_a_reply_with_the_new_statements_runs_through_a_session(walk):
    with StubAnthropic([text(f"Here it is.\n```meo\n{V2_PROGRAM}```\n")]) as stub:
        session = Session(walk, context="A person walks forward.", translator=translator(stub), infill="spline")
        result = session.edit("Bend your knees as the left foot lands, look over your left shoulder, "
                              "lean in, swing the arms more, take longer strides, and hold at the end.")
    assert result.program == V2_PROGRAM and len(stub.requests) == 1
    assert session.names == ["motion_0", "motion_1"] and result.loaded == "motion_0"
    assert result.motion.num_frames == walk.num_frames + round(0.5 * walk.fps)
    assert session.history[-1].program == V2_PROGRAM
    sent = stub.requests[0].body
    assert "when left_ankle lands" in sent["system"][0]["text"]  # what the model was taught
    assert "A person walks forward." in sent["messages"][0]["content"]


# Transport failures ---------------------------------------------------------------------------


def test_an_overloaded_api_is_retried_by_the_sdk_then_reported():
    with StubAnthropic([status(529, "Overloaded")] * 3) as stub:
        with pytest.raises(TranslationError) as caught:
            translator(stub, max_retries=2).translate(request(), feedback_for(("motion_0",)))
    assert len(stub.requests) == 3
    message = str(caught.value)
    assert "overloaded" in message and "529" in message and "try again later" in message
    assert "2 retries" in message
    assert_one_line(caught.value)
    assert caught.value.attempts == []


def test_a_passing_overload_is_invisible():
    with StubAnthropic([status(529), text(GOOD_REPLY)]) as stub:
        program = translator(stub, max_retries=2).translate(request(), feedback_for(("motion_0",)))
    assert program == GOOD_PROGRAM and len(stub.requests) == 2


def test_a_server_error_is_retried_by_the_sdk_then_reported():
    with StubAnthropic([status(500, "Internal server error")] * 2) as stub:
        with pytest.raises(TranslationError) as caught:
            translator(stub, max_retries=1).translate(request(), feedback_for(("motion_0",)))
    assert len(stub.requests) == 2
    message = str(caught.value)
    assert "server error" in message and "500" in message and "1 retry" in message
    assert "try again later" in message
    assert_one_line(caught.value)


def test_a_rate_limit_is_retried_then_reported():
    with StubAnthropic([status(429, "Rate limited")] * 2) as stub:
        with pytest.raises(TranslationError) as caught:
            translator(stub, max_retries=1).translate(request(), feedback_for(("motion_0",)))
    assert len(stub.requests) == 2
    assert "rate limit" in str(caught.value) and "429" in str(caught.value)


def test_a_server_that_never_answers_times_out():
    with StubAnthropic([hang(10)]) as stub:
        began = time.monotonic()
        with pytest.raises(TranslationError) as caught:
            translator(stub, timeout=1.0).translate(request(), feedback_for(("motion_0",)))
        took = time.monotonic() - began
    assert took < 5
    message = str(caught.value)
    assert "timeout" in message and "1 s" in message and "ANTHROPIC_BASE_URL" in message
    assert_one_line(caught.value)


def test_no_server_at_the_address_is_reported():
    dead = f"http://127.0.0.1:{free_port()}"
    with pytest.raises(TranslationError) as caught:
        AnthropicTranslator(api_key=KEY, base_url=dead, max_retries=0, timeout=2).translate(
            request(), feedback_for(("motion_0",)))
    assert "could not connect" in str(caught.value) and dead in str(caught.value)
    assert "ANTHROPIC_BASE_URL" in str(caught.value)


def test_no_api_key_says_to_set_it(monkeypatch):
    with StubAnthropic([text(GOOD_REPLY)]) as stub:
        monkeypatch.setenv("ANTHROPIC_BASE_URL", stub.base_url)
        with pytest.raises(TranslationError) as caught:
            AnthropicTranslator().translate(request(), feedback_for(("motion_0",)))
    assert "ANTHROPIC_API_KEY" in str(caught.value)
    assert isinstance(caught.value, MeojaxError)
    assert stub.requests == []
    assert_one_line(caught.value)


# The key never leaks -------------------------------------------------------------------------


def _assert_no_key(error: TranslationError) -> None:
    assert KEY not in str(error) and KEY not in repr(error)
    assert KEY not in repr(error.attempts) and KEY not in repr(error.args)
    assert error.__cause__ is None and error.__context__ is None  # no SDK exception kept


@pytest.mark.parametrize("case", ["refused key", "bad programs", "timeout", "overloaded", "declined"])
def test_the_api_key_never_appears_in_errors_or_logs(case, caplog):
    scripts = {
        "refused key": [status(401, f"invalid x-api-key: {KEY}")],
        "bad programs": [text(f"```meo\nload {KEY}\n```"), text(BAD_REPLY), text(KEY)],
        "timeout": [hang(10)],
        "overloaded": [status(529, f"overloaded for {KEY}")] * 2,
        "declined": [text(BAD_REPLY), text(f"CANNOT: {KEY} has no fingers.\nNEAREST: {KEY}'s wrists")],
    }
    caplog.set_level(logging.DEBUG)
    with StubAnthropic(scripts[case]) as stub:
        chosen = translator(stub, timeout=1.0, max_retries=1 if case == "overloaded" else 0)
        with pytest.raises(TranslationError) as caught:
            chosen.translate(request(), feedback_for(("motion_0",)))
    _assert_no_key(caught.value)
    assert KEY not in repr(chosen) and KEY not in str(chosen)
    assert KEY not in caplog.text
    if case == "refused key":
        assert "ANTHROPIC_API_KEY" in str(caught.value) and "401" in str(caught.value)
    if case == "bad programs":
        assert len(caught.value.attempts) == 3
    if case == "declined":
        assert str(caught.value) == ("meojax cannot do that: [API key] has no fingers; "
                                     "the nearest it can do: [API key]'s wrists")


def test_the_stub_stops_by_itself():
    stub = StubAnthropic([text(GOOD_REPLY)], lifetime=0.2)
    with stub:
        address = stub.base_url
        time.sleep(0.5)
        with pytest.raises(TranslationError, match="could not connect"):
            AnthropicTranslator(api_key=KEY, base_url=address, max_retries=0, timeout=1).translate(
                request(), feedback_for(("motion_0",)))
    assert stub.requests == []


def test_a_valid_reply_that_quotes_the_key_is_kept_without_it():
    quoting = GOOD_REPLY.replace("```meo\n", f"```meo\n# the key was {KEY}\n", 1)
    assert KEY in quoting
    with StubAnthropic([text(quoting)]) as stub:
        program = translator(stub).translate(request(), feedback_for(("motion_0",)))
    assert KEY not in program and "[API key]" in program
    parse(program)


def test_a_password_in_the_address_stays_out_of_the_repr():
    chosen = AnthropicTranslator(api_key=KEY, base_url="https://user:hunter2@proxy.example/v1")
    assert "hunter2" not in repr(chosen) and "proxy.example/v1" in repr(chosen)
