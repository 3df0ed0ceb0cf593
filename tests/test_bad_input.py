"""Bad input, as a careless user or an attacker writes it: every program, motion file, session index
and command line either works or raises the typed error (`DSLError`, `MotionFormatError`,
`SessionError`; one line and exit status 2 on the command line), in bounded time and memory, and
nothing non-finite or non-unit comes out of a loader.

The inputs are generated (hypothesis) from valid ones by the edits that broke them before: unicode
whitespace, numbers of any length, words of any length, damaged bytes, lying headers, wrong types,
deep nesting. Time is bounded by hypothesis' deadline (a hang guard, not a speed claim); memory by
tracemalloc, against the file's size.
"""

from __future__ import annotations

import io
import json
import re
import tracemalloc
import zipfile
from datetime import timedelta

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import meojax as mj
from meojax.cli.main import main
from meojax.errors import DSLError, MotionFormatError, SessionError
from meojax.language import vocabulary
from meojax.limits import MAX_FRAMES
from meojax.motion import motion_from_arrays
from meojax.session import Session

HANG = timedelta(seconds=10)
"""Longest any one input may take: far above the milliseconds each needs, far below a hang."""

PROGRAM = """load motion_0
let kick = when right_ankle highest
translate right_ankle up by 12cm at kick
rotate left_elbow flex by 30deg at frame 5
speed slower by 1.5x from kick - 3 to kick + 3
pause at end for 4 frames
save motion_1
"""

# Parser ----------------------------------------------------------------------------------------

WHITESPACE = ["\v", "\x1c", "\x1d", "\x1e", "\x1f", "\x85", "\xa0", "\u2028", "\u2029", "\u3000", "\t", "\r", "\f"]
WORDS = [*vocabulary.KEYWORDS, *vocabulary.JOINT_WORDS, *vocabulary.QUERIES, *vocabulary.UNITS,
         "motion_0", "motion_1", "kick", "=", "+", "-", "#", "\n", " "]
pieces = st.one_of(
    st.sampled_from(WORDS), st.sampled_from(WHITESPACE),
    st.integers(0, 400).map(lambda n: "9" * n),  # numbers of every length
    st.integers(1, 400).map(lambda n: f"{'9' * n}.{'5' * (n % 7 + 1)}"),
    st.text(max_size=3), st.integers(50, 20_000).map(lambda n: "q" * n),  # long misspelt words
)


def _assert_dsl_error(error: DSLError, text: str) -> None:
    problems = error.errors
    assert problems and problems[0].line == error.line and problems[0].column == error.column
    assert [(p.line, p.column) for p in problems] == sorted((p.line, p.column) for p in problems)
    lines = text.count("\n") + 1
    for p in problems:
        assert 1 <= p.line <= lines and p.column >= 1, p.text
        assert "\n" not in p.text and len(p.text) < 600, p.text[:600]
    assert str(error).splitlines() == [p.text for p in problems]


@settings(max_examples=500, deadline=HANG, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(pieces, max_size=40).map(" ".join))
@example("load motion_0\x0b")
@example(f"load motion_0\nrotate left_knee flex at frame {'9' * 5000}\nsave motion_1")
@example(f"load motion_0\ntranslate right_wrist up by {'9' * 309}.0cm at frame 3\nsave motion_1")
@example(f"load motion_0\nrotate {'q' * 99_000} flex at frame 3\nsave motion_1")
def test_any_text_parses_or_says_every_problem_in_order(text):
    try:
        program = mj.parse(text)
    except DSLError as error:
        _assert_dsl_error(error, text)
    else:
        assert mj.parse(program.to_text()) == program  # what is accepted prints and parses back


@settings(max_examples=300, deadline=HANG)
@given(st.lists(st.tuples(st.integers(1, 6), st.sampled_from(WORDS + WHITESPACE)), max_size=6))
def test_a_broken_program_reports_each_problem_in_source_order(edits):
    lines = PROGRAM.splitlines()
    for line, word in edits:  # damage words of a valid program
        words = lines[line].split(" ")
        words[len(word) % len(words)] = word
        lines[line] = " ".join(words)
    text = "\n".join(lines)
    try:
        mj.parse(text)
    except DSLError as error:
        _assert_dsl_error(error, text)


@pytest.mark.parametrize("statement, message", [
    ("translate right_wrist up by 501cm at end", "translate amounts go up to 500cm"),
    ("rotate left_elbow flex by 400deg at end", "rotate amounts go up to 360deg"),
    ("speed slower by 99999999.0x from start to end", "speed amounts go up to 20x"),
    ("speed slower by 100000x from start to end", "speed amounts go up to 20x"),
    ("pause at start for 1000000000 frames", f"longer than the longest motion meojax edits ({MAX_FRAMES} frames)"),
    (f"rotate left_elbow flex at frame {MAX_FRAMES}", f"frame numbers go from 0 to {MAX_FRAMES - 1}"),
    ("rotate left_elbow flex at end - 200000", "shift by at most"),
])
def test_every_amount_frame_and_count_has_a_range_that_the_message_gives(statement, message):
    with pytest.raises(DSLError, match=re.escape(message)) as caught:
        mj.parse(f"load motion_0\n{statement}\nsave motion_1")
    assert caught.value.line == 2


def test_a_duplicate_let_is_reported_before_a_later_line_that_makes_no_edit():
    text = "load motion_0\nlet a = frame 3\nlet a = frame 4\nsave motion_1"
    with pytest.raises(DSLError) as caught:
        mj.parse(text)
    assert [(p.line, p.message.split(":")[0]) for p in caught.value.errors] == [
        (3, "'a' is already defined on line 2"), (4, "the program makes no edit")]


def test_the_result_length_is_checked_before_anything_is_allocated():
    motion = _motion(40)
    for statement in ("pause at start for 131072 frames", "speed slower by 20x from start to end"):
        program = mj.parse(f"load motion_0\n{statement}\n{statement.replace('start', 'end', 1) if 'pause' in statement else ''}\nsave motion_1")
        if "speed" in statement:
            motion = _motion(MAX_FRAMES // 19)
        from meojax.constraints import compile_program, resolve

        with pytest.raises(mj.EditError, match=f"meojax edits motions of up to {MAX_FRAMES} frames"):
            resolve(compile_program(program), motion)


# Loaders ---------------------------------------------------------------------------------------


def _motion(frames: int, seed: int = 0) -> mj.Motion:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(frames, 22, 4)) * 0.1 + np.array([1.0, 0, 0, 0])
    root = np.cumsum(rng.normal(size=(frames, 3)) * 0.01, 0) + np.array([0.0, 0.9, 0.0])
    return motion_from_arrays(root, q, 30.0)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("good")
    mj.save(_motion(12), d / "good.bvh")
    mj.save(_motion(12), d / "good.npz")
    return {"bvh": (d / "good.bvh").read_text(), "npz": (d / "good.npz").read_bytes()}


def _assert_loads_or_names_the_file(path, limit_bytes: int) -> None:
    tracemalloc.start()
    try:
        motion = mj.load(path)
    except MotionFormatError as error:
        assert str(path) in str(error) and "\n" not in str(error) and len(str(error)) < 1000
    else:
        root, q = np.asarray(motion.root), np.asarray(motion.rotations)
        assert np.isfinite(root).all() and np.isfinite(q).all()
        assert np.allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-3)
        assert 1 <= motion.num_frames <= MAX_FRAMES and 1 <= motion.fps <= 1000
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert peak <= limit_bytes, f"{peak:,} bytes to read a file of {path.stat().st_size:,}"


def _memory_bound(size: int) -> int:
    return 64 * 2**20 + 400 * size


NUMBER = re.compile(r"-?\d+(\.\d+)?(e-?\d+)?")
HOSTILE = st.sampled_from(["0", "-0", "1e-320", "1e308", "1e300", "nan", "inf", "-inf", "1000000000",
                           "abc", "", "0.0000001", "-30", "1e400", "9" * 400])


@settings(max_examples=300, deadline=HANG, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.integers(0, 10**6), HOSTILE), min_size=1, max_size=8),
       st.one_of(st.none(), st.integers(0, 10**6)))
def test_a_damaged_bvh_loads_or_names_the_file(files, tmp_path, damage, cut):
    text = files["bvh"]
    numbers = list(NUMBER.finditer(text))
    for where, value in damage:  # replace numbers of the hierarchy, the header and the frames
        m = numbers[where % len(numbers)]
        text = text[:m.start()] + value + text[m.end():]
        numbers = list(NUMBER.finditer(text))
    if cut is not None:
        text = text[:cut % len(text)]
    path = tmp_path / "damaged.bvh"
    path.write_text(text)
    _assert_loads_or_names_the_file(path, _memory_bound(len(text)))


@pytest.mark.parametrize("change", ["zero offsets", "no channels, 10^9 frames", "claims 10^9 frames"])
def test_bvh_headers_that_ask_for_the_impossible(files, tmp_path, change):
    head, motion = files["bvh"].split("MOTION")
    if change == "zero offsets":
        head = re.sub(r"OFFSET [^\n]*", "OFFSET 0 0 0", head)
    elif change == "no channels, 10^9 frames":
        head, motion = re.sub(r"CHANNELS [^\n]*", "CHANNELS 0", head), "\nFrames: 1000000000\nFrame Time: 0.03\n"
    else:
        motion = re.sub(r"Frames: \d+", "Frames: 1000000000", motion)
    path = tmp_path / "x.bvh"
    path.write_text(head + "MOTION" + motion)
    with pytest.raises(MotionFormatError):
        mj.load(path)
    _assert_loads_or_names_the_file(path, _memory_bound(path.stat().st_size))


def _npz(arrays: dict) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


VALUES = st.one_of(
    st.sampled_from([0.0, -30.0, np.nan, np.inf, 1e300, 1e-320]).map(np.array),
    st.just(np.array("abc")), st.just(np.array([30.0, 31.0])), st.just(np.array([None, 1], dtype=object)),
    st.just(np.zeros((12, 22, 4))), st.just(np.zeros((12, 3), np.complex64)), st.just(np.ones((12, 3), bool)),
    st.just(np.zeros((0, 3))), st.just(np.full((12, 3), 1e30)),
)


@settings(max_examples=300, deadline=HANG, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.dictionaries(st.sampled_from(["root", "rotations", "fps", "format", "version", "poses", "trans",
                                        "mocap_framerate"]), VALUES, max_size=3),
       st.lists(st.integers(0, 10**7), max_size=3), st.booleans())
def test_a_damaged_npz_loads_or_names_the_file(files, tmp_path, replaced, flips, lie):
    arrays = dict(np.load(io.BytesIO(files["npz"])))
    arrays.update(replaced)
    data = _npz(arrays) if replaced else files["npz"]
    if lie:  # a header that claims 10^9 rows of the root
        archive, out = zipfile.ZipFile(io.BytesIO(data)), io.BytesIO()
        with zipfile.ZipFile(out, "w") as rewritten:
            for name in archive.namelist():
                raw = archive.read(name)
                rewritten.writestr(name, re.sub(rb"\((\d+), 3\)", b"(1000000000, 3)", raw, count=1) if name == "root.npy" else raw)
        data = out.getvalue()
    data = bytearray(data)
    for flip in flips:
        data[flip % len(data)] ^= 0xFF
    path = tmp_path / "damaged.npz"
    path.write_bytes(bytes(data))
    _assert_loads_or_names_the_file(path, _memory_bound(len(data)))


@pytest.fixture(scope="module")
def deepmimic_text():
    from _shared import need_data

    return (need_data("deepmimic") / "humanoid3d_kick.txt").read_text()


@settings(max_examples=150, deadline=HANG, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.integers(0, 10**6), HOSTILE), max_size=4),
       st.sampled_from(["", "\xff\xfe", "[" * 100_000, "{" * 100_000]))
def test_a_damaged_deepmimic_clip_loads_or_names_the_file(deepmimic_text, tmp_path, damage, prefix):
    from _shared import need_data

    text = deepmimic_text
    numbers = list(NUMBER.finditer(text[:20_000]))
    for where, value in damage:
        m = numbers[where % len(numbers)]
        text = text[:m.start()] + value + text[m.end():]
    (tmp_path / "humanoid.urdf").write_bytes((need_data("deepmimic") / "humanoid.urdf").read_bytes())
    path = tmp_path / "clip.txt"
    path.write_bytes(prefix.encode("latin-1") + text.encode())
    try:
        motion = mj.load(f"deepmimic:{path}")
    except MotionFormatError as error:
        assert str(path) in str(error) and "\n" not in str(error)
    else:
        assert np.isfinite(np.asarray(motion.root)).all() and np.isfinite(np.asarray(motion.rotations)).all()


def test_a_file_name_too_long_is_a_format_error(tmp_path):
    with pytest.raises(MotionFormatError, match="File name too long"):
        mj.load(tmp_path / ("a" * 300 + ".bvh"))


@pytest.mark.parametrize("name", ["a\x00b.bvh", "a\x00b.npz", "a.bvh\x00", "\x00"])
def test_a_path_with_a_nul_byte_is_a_format_error_that_says_so(name, tmp_path):
    with pytest.raises(MotionFormatError, match=r"NUL byte") as caught:
        mj.load(name)
    assert "\\x00" in str(caught.value) and "\x00" not in str(caught.value) and "\n" not in str(caught.value)
    with pytest.raises(MotionFormatError, match=r"NUL byte"):
        mj.io.formats.check_file(tmp_path / name)
    with pytest.raises(mj.MeojaxError, match=r"NUL byte|cannot write \.bvh\\x00|\\x00: cannot write") as caught:
        mj.save(_motion(3), tmp_path / name)  # the last two: no .bvh or .npz suffix
    assert "\x00" not in str(caught.value)
    assert list(tmp_path.iterdir()) == []


# Session index ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def session_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("session") / "s"
    s = Session(_motion(20), context="a test", directory=d)
    s.goto("motion_0")  # steps that run no engine
    s.goto("motion_1")
    return d


JSON = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5),
                    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=3),
                    max_leaves=8)
FIELDS = ["format", "version", "context", "infill", "seed", "names", "motions", "turns"]


@settings(max_examples=300, deadline=HANG, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.integers(0, 10**6), JSON, st.booleans()), min_size=1, max_size=3))
def test_a_damaged_session_index_opens_or_says_what_is_wrong(session_dir, tmp_path, damage):
    d = tmp_path / "copy"
    d.mkdir(exist_ok=True)
    for p in session_dir.iterdir():
        (d / p.name).write_bytes(p.read_bytes())
    index = json.loads((d / "session.json").read_text())
    for where, value, deep in damage:  # replace or remove a field, at the top or one level down
        key = FIELDS[where % len(FIELDS)]
        if deep and isinstance(index.get(key), (dict, list)) and index[key]:
            inner = index[key]
            k = list(inner)[where % len(inner)] if isinstance(inner, dict) else where % len(inner)
            inner[k] = value
        elif value is None:
            index.pop(key, None)
        else:
            index[key] = value
    (d / "session.json").write_text(json.dumps(index))
    try:
        resumed = Session.open(d)
    except SessionError as error:
        assert "\n" not in str(error) and len(str(error)) < 600
    else:
        assert resumed.names == [f"motion_{k}" for k in range(len(resumed))]


@pytest.mark.parametrize("text", ["[]", "null", '{"format": "meojax-session"}', "[" * 100_000, "\xff"])
def test_an_index_that_is_not_one_is_a_session_error(session_dir, tmp_path, text):
    d = tmp_path / "s"
    d.mkdir()
    (d / "session.json").write_bytes(text.encode("latin-1"))
    with pytest.raises(SessionError):
        Session.open(d)


def test_an_index_cannot_point_outside_its_directory(session_dir, tmp_path):
    d = tmp_path / "s"
    d.mkdir()
    for p in session_dir.iterdir():
        (d / p.name).write_bytes(p.read_bytes())
    index = json.loads((d / "session.json").read_text())
    outside = tmp_path / "secret.npz"
    mj.save(_motion(5, seed=1), outside)
    index["motions"]["motion_0"]["file"] = str(outside)
    index["motions"]["motion_1"]["file"] = "../secret.npz"
    (d / "session.json").write_text(json.dumps(index))
    resumed = Session.open(d)  # the files are the session's own, whatever the index says
    assert resumed["motion_0"].num_frames == 20 and resumed["motion_1"].num_frames == 20


# Command line ----------------------------------------------------------------------------------


def _cli_cases(tmp):
    good = tmp / "good.npz"
    mj.save(_motion(12), good)
    (tmp / "latin1.meo").write_bytes(b"load motion_0\n# caf\xe9\nsave motion_1\n")
    (tmp / "map.json").write_text('{"pelvis": 5}')
    (tmp / "deep.json").write_text("[" * 100_000)
    (tmp / "latin1.json").write_bytes(b'{"pelvis": "H\xe9"}')
    (tmp / "fps0.npz").write_bytes(_npz({**dict(np.load(good)), "fps": np.array(0.0)}))
    (tmp / "bad.meo").write_text("load motion_0\nlet a = frame 3\nlet a = frame 4\nsave motion_1\n")
    (tmp / "folder.npz").mkdir()
    bvh = tmp / "good.bvh"
    mj.save(_motion(12), bvh)
    return [
        ["convert", str(good)], ["edit"], ["bogus"], ["edit", str(good), "--seed", "x", "-o", "y"],
        ["edit", str(good), "-p", str(tmp / "latin1.meo"), "-o", str(tmp / "o.npz")],
        ["edit", str(good), "-p", str(tmp / "bad.meo"), "-o", str(tmp / "o.npz")],
        ["convert", str(bvh), str(tmp / "o.npz"), "--map", str(tmp / "map.json")],
        ["convert", str(bvh), str(tmp / "o.npz"), "--map", str(tmp / "deep.json")],
        ["convert", str(bvh), str(tmp / "o.npz"), "--map", str(tmp / "latin1.json")],
        ["convert", str(tmp / "fps0.npz"), str(tmp / "o.npz")],
        ["convert", str(good), str(tmp / "folder.npz")],
        ["convert", str(good), str(good / "x.npz")],
        ["convert", str(tmp / ("a" * 300 + ".bvh")), str(tmp / "o.npz")],
        ["explain", str(tmp / "fps0.npz"), "-p", str(tmp / "bad.meo")],
        ["render", str(good), "-o", str(tmp / "x.png")],
    ]


def test_a_nul_byte_in_a_source_program_or_output_path_is_one_line_with_status_2(tmp_path, capsys):
    good = tmp_path / "good.npz"
    mj.save(_motion(12), good)
    meo = tmp_path / "p.meo"
    meo.write_text("load motion_0\nrotate left_knee flex by 10deg at frame 3\nsave motion_1\n")
    nul = str(tmp_path / "a\x00b")
    for argv in (["explain", nul + ".bvh", "-p", str(meo)], ["explain", str(good), "-p", nul + ".meo"],
                 ["edit", str(good), "-p", str(meo), "-o", nul + ".npz", "--infill", "spline", "--quiet"],
                 ["edit", str(good), "-p", nul + ".meo", "-o", str(tmp_path / "o.npz"), "--quiet"],
                 ["convert", str(good), nul + ".bvh"], ["convert", nul + ".npz", str(tmp_path / "o.npz")],
                 ["render", str(good), "-o", nul + ".gif"], ["render", str(good), "--compare", nul + ".npz", "-o", "x.gif"],
                 ["explain", str(good), "-p", str(meo), "--map", nul + ".json"]):
        assert _status(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert err.startswith("meojax: error: ") and "NUL byte" in err and "\\x00" in err, (argv, err)
        assert "\n" not in err and "\x00" not in err, (argv, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["good.npz", "p.meo"]


def test_the_cli_readers_name_a_nul_byte_themselves():
    """What `main` checks first, the readers under it say too (a caller of them, `chat`)."""
    from meojax.cli.common import load_motion, read_mapping, read_program

    for read in (lambda: load_motion("a\x00b.bvh", None), lambda: read_program("a\x00b.meo"),
                 lambda: read_mapping("a\x00b.json")):
        with pytest.raises(mj.MeojaxError, match="NUL byte"):
            read()


def _status(argv) -> int:
    try:
        return main(argv)
    except SystemExit as exit:  # argparse's usage errors
        return exit.code


def test_every_bad_command_line_is_one_line_per_problem_and_status_2(tmp_path, capsys):
    for argv in _cli_cases(tmp_path):
        assert _status(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert err and all(line.startswith("meojax") and "Traceback" not in line for line in err), (argv, err)
        assert len(err) <= 2, (argv, err)  # one line per problem: bad.meo has two


def test_chat_input_that_ends_inside_a_program_runs_nothing():
    from meojax.cli.chat import chat

    session = Session(_motion(20))
    said = []
    typed = iter([":run", "load motion_0"])

    def read(prompt):
        try:
            return next(typed)
        except StopIteration:
            raise EOFError from None

    chat(session, read=read, write=said.append)
    assert session.names == ["motion_0"]
    assert any("ended before the program's `save` line" in line for line in said)


def test_a_session_killed_mid_step_opens_with_every_finished_step(tmp_path):
    """SIGKILL a process while it adds steps to a session as fast as it can (undo / go back: each
    writes a motion file and the index); every time, `Session.open` gets a session whose every motion
    reads back, no leftovers stay, and the next step works."""
    import os
    import signal
    import subprocess
    import sys
    import time as clock

    d = tmp_path / "s"
    Session(_motion(30), directory=d).goto("motion_0")
    script = ("import sys, meojax as mj\n"
              "s = mj.Session.open(sys.argv[1])\n"
              "print('ready', flush=True)\n"
              "while True:\n"
              "    s.goto('motion_0')\n")
    rng = np.random.default_rng(0)
    for kill in range(5):
        child = subprocess.Popen([sys.executable, "-c", script, str(d)], stdout=subprocess.PIPE, text=True)
        assert child.stdout.readline().strip() == "ready"
        clock.sleep(float(rng.uniform(0.05, 0.6)))
        os.kill(child.pid, signal.SIGKILL)
        child.wait()
        resumed = Session.open(d)
        assert resumed.names == [f"motion_{k}" for k in range(len(resumed))]
        assert all(resumed[name].num_frames == 30 for name in resumed.names)
        left = {p.name for p in d.iterdir()} - {"session.json"} - {f"{n}.npz" for n in resumed.names} - {f"{n}.meo" for n in resumed.names}
        assert not left, left
    resumed.goto("motion_0")
    assert Session.open(d).names == resumed.names
