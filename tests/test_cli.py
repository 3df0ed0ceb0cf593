"""The command line: each subcommand's happy path, and user errors as one line with exit status 2."""

import json

import jax
import numpy as np
import pytest

import meojax as mj
from meojax.cli.chat import chat
from meojax import kernels
from meojax.cli.main import main, use_compile_cache
from meojax.session import Session

from _shared import need_data


def test_convert_bvh_to_npz_and_back(tmp_path, capsys):
    src = need_data("fixtures", "cmu_01_01.bvh")
    assert main(["convert", str(src), str(tmp_path / "a.npz")]) == 0
    assert "retargeted" in capsys.readouterr().out
    assert main(["convert", str(tmp_path / "a.npz"), str(tmp_path / "a.bvh")]) == 0
    a, b = mj.load(tmp_path / "a.npz"), mj.load(tmp_path / "a.bvh")
    assert np.abs(mj.joint_positions(a) - mj.joint_positions(b)).max() < 1e-4


def test_convert_with_a_mapping_file(tmp_path):
    src = need_data("fixtures", "cmu_01_01.bvh")
    text = src.read_text().replace("LeftHand", "Lhand_custom")
    (tmp_path / "custom.bvh").write_text(text)
    (tmp_path / "map.json").write_text(json.dumps({"left_wrist": "Lhand_custom"} | {j: n for j, n in [
        ("pelvis", "Hips"), ("left_hip", "LeftUpLeg"), ("right_hip", "RightUpLeg"), ("left_knee", "LeftLeg"),
        ("right_knee", "RightLeg"), ("left_ankle", "LeftFoot"), ("right_ankle", "RightFoot"), ("head", "Head"),
        ("left_shoulder", "LeftArm"), ("right_shoulder", "RightArm"), ("left_elbow", "LeftForeArm"),
        ("right_elbow", "RightForeArm"), ("right_wrist", "RightHand")]}))
    assert main(["convert", str(tmp_path / "custom.bvh"), str(tmp_path / "out.npz"), "--map", str(tmp_path / "map.json")]) == 0


@pytest.mark.parametrize("argv, message", [
    (["convert", "missing.bvh", "out.npz"], "no such file"),
    (["convert", "deepmimic:nosuchclip", "out.npz"], "nosuchclip"),
    (["render", "missing.bvh", "-o", "out.gif"], "no such file"),
])
def test_user_errors_are_one_line_with_status_2(tmp_path, capsys, argv, message, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("meojax: error:") and message in err and "\n" not in err
    assert not list(tmp_path.iterdir())  # nothing written


def test_render(tmp_path):
    need_data("deepmimic")
    assert main(["render", "deepmimic:punch", "--compare", "deepmimic:kick", "-o", str(tmp_path / "p.gif")]) == 0
    assert (tmp_path / "p.gif").stat().st_size > 10_000


def test_edit_say(tmp_path, capsys):
    need_data("deepmimic")
    out = tmp_path / "k.npz"
    assert main(["edit", "deepmimic:kick", "--say", "kick higher", "--context", "a person kicks with the right leg", "-o", str(out)]) == 0
    assert "translate right_ankle up" in capsys.readouterr().out
    assert mj.load(out).num_frames == mj.load("deepmimic:kick").num_frames


def test_chat_session_with_commands(tmp_path):
    need_data("deepmimic")
    session = Session(mj.load("deepmimic:kick"), context="A person does a side kick with the right leg.", directory=tmp_path / "s")
    lines = iter(["kick higher", ":program", "no such thing at all", ":undo", ":list",
                  f":export motion_1 {tmp_path / 'one.bvh'}", ":show motion_9", ":quit"])
    said: list[str] = []
    chat(session, read=lambda prompt: next(lines), write=said.append)
    text = "\n".join(said)
    assert "save motion_1" in text and "motion_2 <- motion_0" in text
    assert "error:" in text  # the instruction it could not understand, and the unknown motion
    assert (tmp_path / "one.bvh").exists()
    assert Session.open(tmp_path / "s").names == ["motion_0", "motion_1", "motion_2"]


def test_the_compile_cache_goes_where_the_environment_says(monkeypatch, tmp_path):
    calls = {}
    monkeypatch.setattr(jax.config, "update", lambda name, value: calls.__setitem__(name, value))
    monkeypatch.delenv("JAX_COMPILATION_CACHE_DIR", raising=False)
    monkeypatch.setenv("MEOJAX_COMPILE_CACHE", "1")
    monkeypatch.setenv("MEOJAX_CACHE_DIR", str(tmp_path))
    use_compile_cache()
    assert calls["jax_compilation_cache_dir"] == str(tmp_path / "jax")
    assert kernels.store() == tmp_path / "kernels"
    kernels.disable()
    for name, value in (("MEOJAX_COMPILE_CACHE", "0"), ("JAX_COMPILATION_CACHE_DIR", str(tmp_path / "own"))):
        calls.clear()
        monkeypatch.setenv(name, value)
        use_compile_cache()
        assert not calls and kernels.store() is None, name


PROGRAM_AT_80 = "load motion_0\ntranslate right_wrist up by 5cm at frame 80\nsave motion_1\n"


def test_edit_many_clips_into_a_folder_skips_those_the_program_does_not_fit(tmp_path, capsys):
    from meojax.warmup import standing_clip

    (tmp_path / "in").mkdir()
    for name, frames in (("long", 120), ("longer", 150), ("short", 30)):
        mj.save(standing_clip(frames, 30.0), tmp_path / "in" / f"{name}.npz")
    (tmp_path / "p.meo").write_text(PROGRAM_AT_80)
    status = main(["edit", str(tmp_path / "in"), "-p", str(tmp_path / "p.meo"), "-o", str(tmp_path / "out") + "/",
                   "--infill", "spline", "--format", "npz", "--quiet"])
    out, err = capsys.readouterr()
    assert status == 1
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["long.npz", "longer.npz"]
    assert "edited 2 of 3 clips" in out and "1 failed" in out
    assert "short.npz" in err and "frame 80" in err and len(err.strip().splitlines()) == 1
    one = mj.apply(PROGRAM_AT_80, mj.load(tmp_path / "in" / "long.npz"), infill="spline").motion
    np.testing.assert_allclose(np.asarray(mj.load(tmp_path / "out" / "long.npz").rotations), np.asarray(one.rotations), atol=1e-5)


def test_edit_many_says_what_it_did_and_exits_0_when_all_succeed(tmp_path, capsys):
    from meojax.warmup import standing_clip

    for name in ("a", "b"):
        mj.save(standing_clip(100, 30.0), tmp_path / f"{name}.npz")
    (tmp_path / "p.meo").write_text(PROGRAM_AT_80)
    assert main(["edit", str(tmp_path / "*.npz"), "-p", str(tmp_path / "p.meo"), "-o", str(tmp_path / "out"), "--infill", "spline"]) == 0
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["a.bvh", "b.bvh"]
    out, err = capsys.readouterr()
    assert "edited 2 of 2 clips" in out and "editing 2 clips" in err  # off a terminal: plain lines


@pytest.mark.parametrize("case", ["output_is_a_file", "output_has_a_suffix", "empty_folder", "no_match"])
def test_edit_many_usage_errors_are_one_line_with_status_2(tmp_path, capsys, case):
    from meojax.warmup import standing_clip

    for name in ("a", "b"):
        mj.save(standing_clip(100, 30.0), tmp_path / f"{name}.npz")
    (tmp_path / "p.meo").write_text(PROGRAM_AT_80)
    (tmp_path / "empty").mkdir()
    (tmp_path / "file.bvh").write_text("")
    sources, output = {
        "output_is_a_file": ([str(tmp_path / "a.npz"), str(tmp_path / "b.npz")], str(tmp_path / "file.bvh")),
        "output_has_a_suffix": ([str(tmp_path / "a.npz"), str(tmp_path / "b.npz")], str(tmp_path / "new.bvh")),
        "empty_folder": ([str(tmp_path / "empty")], str(tmp_path / "out")),
        "no_match": ([str(tmp_path / "*.nothing")], str(tmp_path / "out")),
    }[case]
    assert main(["edit", *sources, "-p", str(tmp_path / "p.meo"), "-o", output, "--infill", "spline"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("meojax: error:") and "\n" not in err
    assert not (tmp_path / "out").exists() and not (tmp_path / "new.bvh").exists()
