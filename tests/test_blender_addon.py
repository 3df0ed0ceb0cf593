"""The Blender add-on (meojax/blender/meojax_blender): its zip, and in headless Blender (Debian's
`blender`; skipped where it is not installed), installed by `meojax blender install` into a
temporary Blender user folder, an edit from the panel's operator: a new action with the edit's
name, the original action untouched, the new action's joints where meojax's own output puts them
(read by Blender's BVH importer), a broken program reported in meojax's one line with nothing
created, the stack of motions, no temporary files left."""

import ast
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import meojax as mj
from meojax.blender import ADDON_DIR, MODULE
from meojax.cli.main import main

from _shared import need_data

ROOT = Path(__file__).resolve().parents[1]
CHECK = Path(__file__).with_name("blender_addon_check.py")
MODAL = Path(__file__).with_name("blender_addon_modal.py")
POSITIONS = ROOT / "experiments" / "blender_positions.py"
PROGRAM = ROOT / "experiments" / "programs" / "kick_higher.meo"
MEOJAX = Path(sys.executable).with_name("meojax")
BLENDER = shutil.which("blender")

STDLIB_AND_BLENDER = {"bpy", "mathutils", "builtins", "contextlib", "math", "os", "shutil", "subprocess", "sys",
                      "tempfile", "threading", "warnings"}


def test_the_zip_holds_the_addon_which_imports_only_blender_and_the_standard_library(tmp_path, capsys):
    assert main(["blender", "zip", "-o", str(tmp_path / "addon.zip")]) == 0
    assert "wrote" in capsys.readouterr().out
    with zipfile.ZipFile(tmp_path / "addon.zip") as zf:
        names = zf.namelist()
        source = zf.read(f"{MODULE}/__init__.py").decode()
    assert names == [f"{MODULE}/__init__.py"]  # one top folder: Blender installs it as the module
    assert source == (ADDON_DIR / "__init__.py").read_text()
    tree = ast.parse(source)
    imported = {alias.name.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names}
    imported |= {node.module.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module}
    assert imported <= STDLIB_AND_BLENDER, imported - STDLIB_AND_BLENDER  # no meojax, JAX or NumPy in Blender
    info = next(ast.literal_eval(node.value) for node in tree.body if isinstance(node, ast.Assign) and node.targets[0].id == "bl_info")
    assert info["blender"] == (3, 4, 0) and info["name"] == "meojax"


def test_install_says_in_one_line_when_there_is_no_blender(tmp_path, capsys):
    assert main(["blender", "install", "--blender", str(tmp_path / "no-blender")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("meojax: error:") and "no-blender" in err and "\n" not in err


def _cut_bvh(src: Path, dst: Path, frames: int) -> None:
    lines = src.read_text().splitlines()
    i = next(k for k, line in enumerate(lines) if line.strip().startswith("Frames:"))
    dst.write_text("\n".join(lines[:i] + [f"Frames: {frames}", lines[i + 1]] + lines[i + 2:i + 2 + frames]) + "\n")


def _joint_names(bvh: Path) -> list[str]:
    return [line.split()[1] for line in bvh.read_text().split("MOTION")[0].splitlines() if line.split()[:1] in (["ROOT"], ["JOINT"])]


def _run(cmd, env, timeout=300):
    done = subprocess.run([str(c) for c in cmd], env=env, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, f"{cmd[:3]}: {done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done


@pytest.fixture(scope="module")
def blender_env(tmp_path_factory):
    """Blender with the add-on installed by `meojax blender install` in a user folder of its own,
    temporary files and meojax's kernel cache in folders of their own."""
    if BLENDER is None:
        pytest.skip("needs Blender (`apt-get install blender`) to run the add-on")
    base = tmp_path_factory.mktemp("blender")
    (base / "tmp").mkdir()
    env = dict(os.environ, BLENDER_USER_CONFIG=str(base / "config"), BLENDER_USER_SCRIPTS=str(base / "scripts"),
               TMPDIR=str(base / "tmp"), MEOJAX_COMPILE_CACHE="1", MEOJAX_CACHE_DIR=str(base / "cache"))
    done = _run([MEOJAX, "blender", "install", "--blender", BLENDER], env)
    assert "installed the meojax add-on" in done.stdout
    assert (base / "scripts" / "addons" / MODULE / "__init__.py").is_file()
    return env


def _edit_in_blender(env, tmp_path, source: Path, say=None, twisted=False) -> dict:
    bad = tmp_path / "bad.meo"
    bad.write_text("load motion_0\nlet kick = when right_ankle highest\ntranslate right_ankle up a_lot at kick)\nsave motion_1\n")
    args = {"source": str(source), "program": str(PROGRAM), "bad": str(bad), "export": str(tmp_path / "exported.bvh"),
            "out": str(tmp_path / "report.json"), "say": say, "twisted": twisted}
    (tmp_path / "args.json").write_text(json.dumps(args))
    _run([BLENDER, "-b", "--python-exit-code", "1", "--python", CHECK, "--", tmp_path / "args.json"], env)
    return json.loads((tmp_path / "report.json").read_text())


def _meojax_result_in_blender(env, tmp_path) -> dict:
    """meojax's own edit of the BVH the add-on sent it, read by Blender's BVH importer: per frame,
    {joint: position, y up}."""
    _run([MEOJAX, "edit", tmp_path / "exported.bvh", "-p", PROGRAM, "--infill", "spline", "-o", tmp_path / "meojax.bvh", "--quiet"], env)
    _run([BLENDER, "-b", "--factory-startup", "--python-exit-code", "1", "-P", POSITIONS, "--", tmp_path / "meojax.bvh", tmp_path / "meojax.json"], env)
    return json.loads((tmp_path / "meojax.json").read_text())


def _positions(frames, names) -> np.ndarray:
    return np.array([[f[n] for n in names] for f in frames])


def _check_common(r, env, tmp_path, source_action):
    assert r["edit"] == ["FINISHED"]
    assert r["edited_name"] == "motion_1: kick_higher"
    assert r["stack"][:2] == [[source_action, source_action], ["motion_1: kick_higher", "kick_higher"]]
    assert r["original_unchanged"] and r["original_is_motion_0"] and r["switched_to"] == source_action
    assert r["original_users"] >= 1  # the stack holds it, whichever action is active
    assert r["prefs_meojax"] == str(MEOJAX.resolve())
    # a broken program: meojax's line, no action, the armature as it was
    assert r["bad"].startswith("Error: meojax: error:") and "bad.meo, line 3, column 39: unexpected ')'" in r["bad"]
    assert len(r["bad"].strip().splitlines()) == 1
    assert r["bad_actions_unchanged"] and r["bad_active"] == "motion_1: kick_higher" and r["bad_stack"] == 2
    assert r["leftovers"] == [] and not list(Path(env["TMPDIR"]).glob("meojax_blender_*"))


def test_an_edit_from_the_panel_becomes_a_new_action_where_meojax_puts_the_joints(blender_env, tmp_path):
    need_data("deepmimic")
    source = tmp_path / "kick.bvh"
    mj.save(mj.load("deepmimic:kick"), source)  # SMPL-22 names, metres, 30 fps
    r = _edit_in_blender(blender_env, tmp_path, source, say=["kick higher", "a person kicks with the right leg"])
    _check_common(r, blender_env, tmp_path, "kick")
    assert r["fps"] == 30 and r["frames"] == [1, 47] and r["edited_frames"] == [1, 47]

    reference = _meojax_result_in_blender(blender_env, tmp_path)
    names = list(mj.JOINTS)
    ours, theirs = _positions(r["positions"], names), _positions(reference, names)
    assert ours.shape == theirs.shape == (47, 22, 3)
    assert np.abs(ours - theirs).max() < 1e-3  # 1 mm
    before = _positions(r["original_positions"], names)
    assert np.abs(ours - before)[:, names.index("right_ankle"), 1].max() > 0.05  # the kick went up

    # in words, from the active motion_1
    assert r["say"] == ["FINISHED"] and r["say_name"] == "motion_2: kick higher"
    assert "translate right_ankle up" in r["say_program"]
    assert [name for name, _ in r["stack"]] == ["kick", "motion_1: kick_higher", "motion_2: kick higher"]
    again = _positions(r["say_positions"], names)
    assert again[:, names.index("right_ankle"), 1].max() > ours[:, names.index("right_ankle"), 1].max() + 0.02  # higher still


def test_from_the_panel_meojax_runs_in_the_background_and_esc_cancels_it(blender_env, tmp_path):
    """The operator invoked as the panel's button does, in Blender with a window (under Xvfb)."""
    xvfb = shutil.which("xvfb-run")
    if xvfb is None:
        pytest.skip("needs Xvfb (`apt-get install xvfb`) to run Blender with a window")
    need_data("deepmimic")
    source = tmp_path / "kick.bvh"
    mj.save(mj.load("deepmimic:kick"), source)
    out = tmp_path / "modal.json"
    _run([xvfb, "-a", "-s", "-screen 0 1280x720x24", BLENDER, "--enable-event-simulate", "--python", MODAL, "--", source, out], blender_env)
    r = json.loads(out.read_text())
    assert r["invoked"] == ["RUNNING_MODAL"] and r["running"]  # Blender goes on while meojax runs
    assert any(p.startswith(("reading source.bvh", "editing", "translating")) for p in r["progress"]), r["progress"]
    assert r["stack"] == ["kick", "motion_1: kick higher"] and r["active"] == "motion_1: kick higher"
    # Esc: meojax stopped, its folder gone, no action
    assert not r["cancelled_running"] and r["cancelled_returncode"] not in (None, 0) and not r["cancelled_tmp_left"]
    assert r["stack_after"] == r["stack"] and r["actions_after"] == ["kick", "motion_1: kick higher"]
    assert r["leftovers"] == []


def test_a_rig_of_its_own_turned_and_scaled_comes_back_onto_its_own_bones(blender_env, tmp_path):
    """CMU's rig (31 joints of its own names, not metres, 120 fps), cut to 120 frames, its bones
    rolled off the BVH's axes, the object moved, turned and scaled 2x, rotations as quaternions."""
    if "--skeleton" not in subprocess.run([MEOJAX, "edit", "--help"], capture_output=True, text=True).stdout:
        pytest.skip("meojax edit does not write a BVH on the source's own skeleton yet (no --skeleton)")
    source = tmp_path / "cmu.bvh"
    _cut_bvh(need_data("fixtures", "cmu_01_01.bvh"), source, 120)
    r = _edit_in_blender(blender_env, tmp_path, source, twisted=True)
    _check_common(r, blender_env, tmp_path, "cmu")
    assert r["fps"] == pytest.approx(120, rel=1e-4) and r["frames"] == [1, 120] and r["edited_frames"] == [1, 120]

    reference = _meojax_result_in_blender(blender_env, tmp_path)
    names = _joint_names(source)
    assert _joint_names(tmp_path / "meojax.bvh") == names
    ours, theirs = _positions(r["positions"], names), _positions(reference, names)
    rest = _positions(r["original_positions"][:1], names)[0]
    height = rest[:, 1].max() - rest[:, 1].min()  # about 1.6 m, in the rig's units
    assert ours.shape == theirs.shape == (120, len(names), 3)
    assert np.abs(ours - theirs).max() < 1e-3 * height / 1.6  # 1 mm
    assert np.abs(ours - _positions(r["original_positions"], names)).max() > 0.05 * height / 1.6  # it was edited
