"""Sessions: the undo stack, the history, preserved frames, and persistence that survives a crash.

Every edit here moves the right ankle at the kick (or retimes), so the engine compiles its kernels
once for the whole file.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from _shared import need_data

import meojax as mj
import meojax.session as session_module
from meojax.errors import DSLError, EditError, MeojaxError, SessionError, TranslationError
from meojax.session import EditResult, Session
from meojax.translate import OfflineTranslator, TranslationRequest, Turn

CONTEXT = "A person does a side kick with the right leg."
KICK_UP = """# kick higher, by hand
load {load}
let kick = when right_ankle highest
translate right_ankle up {amount} at kick
save {save}
"""


def kick_up(load="motion_0", save="motion_1", amount="a_lot") -> str:
    return KICK_UP.format(load=load, save=save, amount=amount)


@pytest.fixture(scope="module")
def kick():
    need_data("deepmimic")
    return mj.load("deepmimic:kick")


def same_motion(a, b) -> bool:
    return (a.fps == b.fps and np.array_equal(np.asarray(a.root), np.asarray(b.root))
            and np.array_equal(np.asarray(a.rotations), np.asarray(b.rotations)))


def snapshot(directory) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir())}


def assert_same_session(a: Session, b: Session) -> None:
    assert a.names == b.names
    assert a.history == b.history
    assert a.context == b.context
    for name in a.names:
        assert same_motion(a[name], b[name]), name
        assert a.edited_frames(name) == b.edited_frames(name), name


# --------------------------------------------------------------------------- the stack


def test_names_are_always_the_next_index(kick):
    s = Session(kick, context=CONTEXT)
    assert s.names == ["motion_0"] and s.latest == "motion_0" and len(s) == 1
    r = s.edit("Kick higher")
    assert isinstance(r, EditResult)
    assert (r.loaded, r.saved, r.instruction) == ("motion_0", "motion_1", "Kick higher")
    assert r.plan is not None and r.keyframes and set(r.seconds) == {"translate", "apply", "save", "total"}
    r = s.run(kick_up("motion_0", "motion_2"))  # an earlier motion, saved as the next index
    assert (r.loaded, r.saved) == ("motion_0", "motion_2")
    assert s.names == ["motion_0", "motion_1", "motion_2"]
    assert [t.saved for t in s.history] == ["motion_1", "motion_2"]
    assert s["motion_0"] is not s["motion_2"]
    with pytest.raises(DSLError, match="motion_3"):
        s.run(kick_up("motion_0", "motion_5"))  # not the next free name
    with pytest.raises(KeyError, match="motion_0, motion_1, motion_2"):
        s["motion_9"]


def test_loading_an_earlier_motion_starts_from_it(kick):
    s = Session(kick, context=CONTEXT)
    s.run(kick_up("motion_0", "motion_1"))
    s.run(kick_up("motion_1", "motion_2"))
    again = s.run(kick_up("motion_0", "motion_3"))
    np.testing.assert_allclose(np.asarray(again.motion.root), np.asarray(s["motion_1"].root), atol=1e-6)
    assert not same_motion(s["motion_3"], s["motion_2"])


def test_preserve_is_the_lineage_of_the_loaded_motion(kick, monkeypatch):
    calls = []
    real = session_module.apply

    def spy(program, motion, **kw):
        calls.append((program.loaded, tuple(kw["preserve"])))
        return real(program, motion, **kw)

    monkeypatch.setattr(session_module, "apply", spy)
    s = Session(kick, context=CONTEXT)
    first = s.run(kick_up("motion_0", "motion_1"))
    assert calls[-1] == ("motion_0", ())
    s.run(kick_up("motion_1", "motion_2", "slightly"))
    assert calls[-1] == ("motion_1", tuple(first.keyframes))
    s.run(kick_up("motion_0", "motion_3"))
    assert calls[-1] == ("motion_0", ())  # motion_0's lineage has no edits
    # a retime moves the edited frames: they follow the engine's frame map
    fast = s.run("load motion_1\nspeed faster by 2x from start to frame 20\nsave motion_4\n")
    kick_frame = first.keyframes[0]  # after the retimed segment, so it moves earlier
    moved = fast.frame_map[kick_frame]
    assert moved < kick_frame and moved in s.edited_frames("motion_4")
    s.run(kick_up("motion_4", "motion_5", "slightly"))
    assert moved in calls[-1][1]


def test_undo_walks_back_the_chain_of_edits(kick):
    s = Session(kick, context=CONTEXT)
    s.run(kick_up("motion_0", "motion_1"))
    s.run(kick_up("motion_1", "motion_2", "slightly"))
    r = s.undo()
    assert (r.loaded, r.saved, r.navigation, r.plan) == ("motion_1", "motion_3", True, None)
    assert same_motion(s["motion_3"], s["motion_1"])
    assert s.history[-1] == Turn("undo", r.program, "motion_1", "motion_3") and s.history[-1].navigation
    r = s.undo()
    assert (r.loaded, r.saved) == ("motion_0", "motion_4") and same_motion(s["motion_4"], s["motion_0"])
    before = (s.names, s.history)
    with pytest.raises(MeojaxError, match="nothing to undo"):
        s.undo()
    assert (s.names, s.history) == before
    r = s.goto("motion_2")
    assert (r.loaded, r.saved) == ("motion_2", "motion_5") and same_motion(s["motion_5"], s["motion_2"])
    assert s.edited_frames("motion_5") == s.edited_frames("motion_2")
    with pytest.raises(MeojaxError, match="no motion named 'motion_9'"):
        s.goto("motion_9")
    # the next edit continues from the motion brought back
    r = s.edit("higher")
    assert r.loaded == "motion_5" and r.saved == "motion_6"


def test_words_for_undo_and_go_back_reach_the_session(kick):
    s = Session(kick, context=CONTEXT)
    s.edit("Kick higher")
    s.edit("higher")
    assert s.edit("undo that").loaded == "motion_1"
    assert s.edit("go back to the original").loaded == "motion_0"
    assert s.edit("go back to motion_2").loaded == "motion_2"
    assert s.names == [f"motion_{k}" for k in range(6)]


@pytest.mark.parametrize("how", ["translation", "dsl", "edit", "engine"])
def test_a_failed_edit_changes_nothing(kick, tmp_path, monkeypatch, how):
    s = Session(kick, context=CONTEXT, directory=tmp_path / "s")
    s.edit("Kick higher")
    names, history, files = s.names, s.history, snapshot(tmp_path / "s")
    if how == "translation":
        error, act = TranslationError, lambda: s.edit("wiggle your fingers")
    elif how == "dsl":
        error, act = DSLError, lambda: s.run("load motion_1\ntranslate right_ankle sideways at end\nsave motion_2\n")
    elif how == "edit":
        error, act = EditError, lambda: s.run("load motion_1\ntranslate right_ankle up at frame 400\nsave motion_2\n")
    else:
        def broken(*args, **kw):
            raise EditError("the engine failed")
        monkeypatch.setattr(session_module, "apply", broken)
        error, act = EditError, lambda: s.edit("higher")
    with pytest.raises(error):
        act()
    assert (s.names, s.history) == (names, history)
    assert snapshot(tmp_path / "s") == files


# --------------------------------------------------------------------------- persistence


def test_persistence_round_trip(kick, tmp_path):
    d = tmp_path / "session"
    s = Session(kick, context=CONTEXT, directory=d)
    s.edit("Kick higher")
    s.run(kick_up("motion_1", "motion_2", "slightly"), instruction="a little more, by hand")
    s.undo()
    s.edit("kick faster")
    assert sorted(p.name for p in d.iterdir()) == sorted(
        ["session.json", "motion_0.npz"] + [f"motion_{k}.{e}" for k in range(1, 5) for e in ("npz", "meo")])
    assert (d / "motion_2.meo").read_text() == s.history[1].program
    index = json.loads((d / "session.json").read_text())
    assert index["names"] == s.names and index["context"] == CONTEXT
    assert [t["instruction"] for t in index["turns"]] == ["Kick higher", "a little more, by hand", "undo", "kick faster"]
    assert index["turns"][1]["preserve"] == list(s.edited_frames("motion_1"))
    assert set(index["turns"][0]["seconds"]) == {"translate", "apply", "save", "total"}

    resumed = Session.open(d)
    assert_same_session(s, resumed)
    assert resumed.latest == "motion_4" and isinstance(resumed.translator, OfflineTranslator)
    # it goes on exactly as the original would
    a, b = s.edit("higher"), resumed.edit("higher")
    assert (a.program, a.saved) == (b.program, b.saved) and same_motion(a.motion, b.motion)
    assert_same_session(s, Session.open(d))


def test_a_crash_while_writing_leaves_the_last_finished_step(kick, tmp_path, monkeypatch):
    d = tmp_path / "s"
    s = Session(kick, context=CONTEXT, directory=d)
    s.edit("Kick higher")
    before = snapshot(d)
    real = session_module.atomic_write_bytes

    def crash_on_index(path, data):
        if os.path.basename(path) == "session.json":
            raise OSError("disk full")  # after motion_2.npz and motion_2.meo were written
        real(path, data)

    monkeypatch.setattr(session_module, "atomic_write_bytes", crash_on_index)
    with pytest.raises(SessionError, match="could not write motion_2 [(]disk full[)]; the session is as it was"):
        s.edit("higher")
    assert s.names == ["motion_0", "motion_1"] and len(s.history) == 1
    assert snapshot(d) == before  # the step's own files are gone again
    assert_same_session(s, Session.open(d))
    monkeypatch.setattr(session_module, "atomic_write_bytes", real)
    assert s.edit("higher").saved == "motion_2"
    assert_same_session(s, Session.open(d))


def test_open_ignores_what_a_killed_process_left(kick, tmp_path):
    d = tmp_path / "s"
    s = Session(kick, context=CONTEXT, directory=d)
    s.edit("Kick higher")
    # a process killed mid-step: the next motion written, a temporary index never renamed
    (d / "motion_2.npz").write_bytes(b"half a file")
    (d / ".session.json.abc123.tmp").write_text('{"names": ["motion_0"')
    (d / ".motion_2.npz.x7.tmp").write_bytes(b"half")
    resumed = Session.open(d)
    assert_same_session(s, resumed)
    assert sorted(p.name for p in d.iterdir()) == ["motion_0.npz", "motion_1.meo", "motion_1.npz", "session.json"]
    r = resumed.edit("higher")
    assert r.saved == "motion_2"
    assert same_motion(mj.load(d / "motion_2.npz"), resumed["motion_2"])
    assert_same_session(resumed, Session.open(d))


def test_a_memory_session_writes_nothing(kick, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    s = Session(kick, context=CONTEXT)
    s.edit("Kick higher")
    assert s.directory is None and list(tmp_path.iterdir()) == []


def test_a_directory_holds_one_session(kick, tmp_path):
    Session(kick, context=CONTEXT, directory=tmp_path / "s")
    with pytest.raises(MeojaxError, match="Session.open"):
        Session(kick, context=CONTEXT, directory=tmp_path / "s")
    with pytest.raises(MeojaxError, match="holds no session"):
        Session.open(tmp_path / "elsewhere")


class KeyedTranslator:
    """A translator holding a secret, as the Anthropic one does."""

    def __init__(self):
        self.api_key = "sk-ant-test-SECRET-0123456789"
        self.requests: list[TranslationRequest] = []

    def translate(self, request, feedback):
        self.requests.append(request)
        program = kick_up(request.names[-1], f"motion_{len(request.names)}")
        assert feedback(program) is None
        assert feedback(program.replace("up", "sideways")) is not None
        return program


def test_no_api_key_is_ever_written(kick, tmp_path):
    translator = KeyedTranslator()
    s = Session(kick, context=CONTEXT, translator=translator, directory=tmp_path / "s")
    s.edit("kick higher")
    s.edit("again")
    for path in (tmp_path / "s").iterdir():
        assert b"SECRET" not in path.read_bytes(), path
    # the translator saw the session: names, history and a description of the newest motion
    last = translator.requests[-1]
    assert last.names == ("motion_0", "motion_1") and last.history == s.history[:1]
    assert last.context == CONTEXT and "frames at 30 fps" in last.motion_context
    resumed = Session.open(tmp_path / "s", translator=translator)
    assert resumed.translator is translator


def test_a_translator_returning_no_text_is_a_translation_error(kick):
    class Broken:
        def translate(self, request, feedback):
            return None

    s = Session(kick, translator=Broken())
    with pytest.raises(TranslationError, match="not program text"):
        s.edit("kick higher")
    assert s.names == ["motion_0"]


def test_words_whose_rotation_would_change_nothing_are_refused_with_the_reason():
    """A knee raised where the backflip's hips are past their flexion limit already would come back
    unchanged: the session's feedback refuses it, naming the joint, its angle and what to say instead,
    and keeps nothing of it. A rotation with room, or an exact angle, is not idle; a program with
    any statement that changes something runs."""
    from meojax.constraints import compile_program, resolve
    from meojax.language import parse
    from meojax.metrics.fidelity import idle_rotations

    flip = mj.load("deepmimic:backflip")
    s = Session(flip)
    with pytest.raises(TranslationError, match=r"left_hip is at its flex limit there already .* say an angle"):
        s.edit("raise the left knee at the top")
    assert list(s.names) == ["motion_0"]
    s.edit("tighter tuck, both knees way more into the chest at the top")  # the knees have room
    assert list(s.names) == ["motion_0", "motion_1"]
    walk = mj.load("deepmimic:walk")
    plan = resolve(compile_program(parse("load motion_0\nrotate left_hip flex a_lot at frame 10\nsave motion_1\n")), walk)
    assert idle_rotations(plan, walk) == []
    plan = resolve(compile_program(parse("load motion_0\nlet top = when pelvis highest\nrotate left_hip flex by 20deg at top\n"
                                         "rotate right_hip flex a_lot at top\nsave motion_1\n")), flip)
    assert [m.split(" ")[1] for m in idle_rotations(plan, flip)] == ["4"]  # the exact angle is not idle; the fraction is
