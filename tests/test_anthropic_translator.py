"""The Anthropic translator (meojax.translate.anthropic) and its prompt (meojax.translate.prompt).

Every call goes through the real `anthropic` SDK to a stub of the Messages API on 127.0.0.1
(tests/stub_anthropic.py); nothing reaches the network. The prompt's example programs are parsed
with the sessions they belong to, and the prompt is checked to follow the vocabulary.
"""

from __future__ import annotations

import logging
import os
import re
import time

import pytest
from stub_anthropic import StubAnthropic, free_port, hang, status, text

from meojax.errors import DSLError, MeojaxError, TranslationError
from meojax.language import parse, vocabulary
from meojax.language.parser import GRAMMAR_PATH
from meojax.translate import prompt
from meojax.translate.anthropic import DEFAULT_MODEL, AnthropicTranslator, extract_program
from meojax.translate.base import NavigationRequest, TranslationRequest, Translator, Turn

KEY = "sk-ant-test-ZQ8v7DISTINCTIVEkey0451"
CONTEXT = "A person does a side kick with the right leg."
MOTION_CONTEXT = "90 frames at 30 fps (3.00 s); frames 0 to 89.\nright_ankle highest at frame 41."
GOOD = ("load motion_0\nlet kick = when right_ankle highest\n"
        "translate right_ankle up a_lot at kick\nsave motion_1\n")
GOOD_REPLY = (f"Here is the program.\n```meo\n# the kick peaks when the ankle is highest\n"
              f"{GOOD}```\n")
GOOD_PROGRAM = f"# the kick peaks when the ankle is highest\n{GOOD}"
BAD_REPLY = "```meo\nload motion_0\ntranslate right_elbow up at middle\nsave motion_1\n```"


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
        if said.startswith("no,") or "not" in said.split() or said.startswith("undo"):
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
             + vocabulary.KEYWORDS + vocabulary.EFFECTORS)
    for word in words:
        assert re.search(rf"\b{re.escape(word)}\b", text_), word
    for joint, directions in vocabulary.ROTATABLE.items():
        assert f"- {joint}: {', '.join(directions)}" in text_
    for statement, values in vocabulary.AMOUNT_VALUES.items():
        unit = vocabulary.AMOUNT_UNITS[statement]
        for level, value in values.items():
            shown = {"cm": f"{value * 100:g} cm", "x": f"x{value:g}",
                     "deg": f"{value:g} of the way"}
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


@pytest.mark.parametrize("case", ["refused key", "bad programs", "timeout", "overloaded"])
def test_the_api_key_never_appears_in_errors_or_logs(case, caplog):
    scripts = {
        "refused key": [status(401, f"invalid x-api-key: {KEY}")],
        "bad programs": [text(f"```meo\nload {KEY}\n```"), text(BAD_REPLY), text(KEY)],
        "timeout": [hang(10)],
        "overloaded": [status(529, f"overloaded for {KEY}")] * 2,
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
