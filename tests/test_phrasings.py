"""The phrasings benchmark's checks, tested as laws and oracles (meojax/evaluation/phrasings.py).

Not the translators' scores: those change as the translators improve. What is tested is that the
data file is sound and that its checks can both pass and fail: the source itself (no edit) fails
every `moves` check and passes every `unchanged` and `planted` one; a hand-written program that does
what a case asks passes its checks; the same program on the wrong side fails them.
"""

from __future__ import annotations

import collections
import dataclasses
import re

import numpy as np
import pytest

import meojax as mj
from meojax.errors import TranslationError
from meojax.evaluation import phrasings as ph
from meojax.io.trace import EditTrace

CASES = ph.load_cases()
"""All the files: phrasings.toml (dev, held_out), phrasings_fresh.toml (fresh), phrasings_blind.toml (blind),
phrasings_unseen.toml (unseen), phrasings_sealed.toml (sealed), phrasings_veiled.toml (veiled) and
phrasings_hidden.toml (hidden)."""
EDITS = [c for c in CASES if c.expect == "edit"]
HALF_CASES = {half: ph.load_cases(ph.half_file(half)) for half in ph.BLIND_HALVES}
"""Each blind half's file on its own."""
FRESH = HALF_CASES["fresh"]


def _swap_sides(text: str) -> str:
    """The program with left and right swapped in its edit statements (its moments, `let`, kept)."""
    def swap(line: str) -> str:
        if line.startswith("let "):
            return line
        return re.sub(r"\b(left|right)_", lambda m: "right_" if m.group(1) == "left" else "left_", line)
    return "\n".join(swap(line) for line in text.split("\n"))


# ------------------------------------------------------------------------------------------ the data


def test_the_data_file_has_enough_cases_of_every_kind_level_and_half():
    CASES = ph.load_cases(ph.CASES_FILE)
    assert len(CASES) >= 160
    assert len({c.id for c in CASES}) == len(CASES)
    per = collections.Counter((c.kind, c.level) for c in CASES)
    for kind in ph.KINDS:
        for level in ph.LEVELS:
            assert per[kind, level] >= 4, (kind, level)
    for kind in ph.KINDS:
        halves = collections.Counter(c.half for c in CASES if c.kind == kind)
        assert abs(halves["dev"] - halves["held_out"]) <= 1, (kind, halves)
        for level in ph.LEVELS:
            halves = collections.Counter(c.half for c in CASES if c.kind == kind and c.level == level)
            assert abs(halves["dev"] - halves["held_out"]) <= 1, (kind, level, halves)
    assert sum(c.expect == "decline" for c in CASES) >= 15
    assert all(c.kind == "correction" for c in CASES if c.before) and any(c.before for c in CASES)


def test_the_fresh_file_has_its_own_balanced_half_run_apart_from_all():
    assert len(FRESH) == 84 and {c.half for c in FRESH} == {"fresh"}
    assert len({c.id for c in CASES}) == len(CASES), "ids are unique across both files"
    per = collections.Counter((c.kind, c.level) for c in FRESH)
    assert per == {(kind, level): 3 for kind in ph.KINDS for level in ph.LEVELS}
    assert all(c.before for c in FRESH if c.kind == "correction")
    assert all(c.kind in ("correction", "compound") for c in FRESH if c.before)
    assert ph.select(CASES, "fresh") == FRESH
    assert {c.half for c in ph.select(CASES, "all")} == {"dev", "held_out"}


@pytest.mark.parametrize("half, prefix", [("blind", "b-"), ("unseen", "u-"), ("sealed", "s-"), ("veiled", "v-"), ("hidden", "h-"),
                                           ("masked", "m-"), ("unread", "r-"), ("untold", "t-"), ("unsaid", "d-"),
                                           ("unheard", "n-"), ("unspoken", "k-"),
                                           ("unvoiced", "w-"), ("unwritten", "x-"), ("unsung", "y-"), ("unbidden", "z-"), ("unasked", "a-"),
                                           ("unprompted", "c-"), ("unscripted", "e-")])
def test_each_blind_file_is_a_balanced_half_of_its_own(half, prefix):
    """phrasings_blind.toml ... phrasings_hidden.toml: the third to the seventh writers' halves, loaded
    with the others and run on their own (`--half blind` ...)."""
    own = HALF_CASES[half]
    assert len(own) == 84 and {c.half for c in own} == {half}
    assert all(c.id.startswith(prefix) for c in own)
    per = collections.Counter((c.kind, c.level) for c in own)
    assert all(per[kind, level] == 3 for kind in ph.KINDS for level in ph.LEVELS)
    assert all(c.before for c in own if c.kind == "correction")
    assert all(c.oracle for c in own if c.expect == "edit") and not any(c.oracle for c in own if c.expect == "decline")
    cases = ph.load_cases()
    assert len({c.id for c in cases}) == len(cases)
    assert ph.select(cases, half) == own
    assert half in ph.HALVES and not {c.half for c in ph.select(cases, "all")} & {"blind", "fresh", "unseen", "sealed", "veiled", "hidden", "masked", "unread", "untold", "unsaid", "unheard", "unspoken", "unvoiced", "unwritten", "unsung", "unbidden", "unasked", "unprompted", "unscripted"}


def test_eval_takes_each_half():
    import argparse

    from meojax.cli.eval import add_eval_parser

    parser = argparse.ArgumentParser()
    add_eval_parser(parser.add_subparsers(dest="command"))
    for half in ph.HALVES + ("all",):
        assert parser.parse_args(["eval", "--task", "phrasings", "--half", half]).half == half


def test_every_clip_loads_and_every_moment_and_range_exists_on_it():
    """Each check's moments resolve on the case's source (the reference of all but `previous`
    checks, whose moments are resolved on the source here too: a correction starts from an edit of
    it, with the same events)."""
    views = {clip: ph.View.of(mj.load(clip)) for clip in {c.clip for c in CASES}}
    for case in EDITS:
        view = views[case.clip]
        for check in case.checks:
            for key in ("at", "from", "to"):
                if key in check:
                    ph.resolve_moment(view, check[key])
            if "over" in check:
                assert len(ph.resolve_range(view, check["over"])), (case.id, check)
            if check["check"] == "planted":
                frames = ph.resolve_range(view, check.get("over"))
                sides = ("left", "right") if check["side"] == "both" else (check["side"],)
                assert any(view.planted[s][frames].any() for s in sides), (case.id, check)


def test_the_format_is_checked(tmp_path):
    bad = [
        ('kind = "dance"', "unknown kind"),
        ('checks = [{check = "moves", joint = "left_hnd", direction = "up", min_cm = 5}]', "unknown joint"),
        ('checks = [{check = "moves", joint = "left_wrist", direction = "upward", min_cm = 5}]', "direction"),
        ('checks = [{check = "moves", joint = "left_wrist", at = "top", direction = "up", min_cm = 5}]', "moment"),
        ('checks = [{check = "grows", joint = "left_wrist"}]', "unknown check"),
    ]
    base = {"id": '"x"', "kind": '"part"', "level": '"plain"', "half": '"dev"', "clip": '"deepmimic:walk"',
            "instruction": '"raise your left hand"', "expect": '"edit"',
            "checks": '[{check = "moves", joint = "left_wrist", direction = "up", min_cm = 5}]'}
    for line, message in bad:
        key = line.split(" = ")[0]
        fields = dict(base, **{key: line.split(" = ", 1)[1]})
        path = tmp_path / "cases.toml"
        path.write_text("[[case]]\n" + "".join(f"{k} = {v}\n" for k, v in fields.items()))
        with pytest.raises(ph.CaseFormatError, match=message):
            ph.load_cases(path)
    path.write_text(("[[case]]\n" + "".join(f"{k} = {v}\n" for k, v in base.items())) * 2)
    with pytest.raises(ph.CaseFormatError, match="twice"):
        ph.load_cases(path)


# ------------------------------------------------------------------------------------------ laws


def _no_op(case: ph.Case) -> tuple[ph.CheckResult, ...]:
    source = ph.Version(ph._clip(case.clip))
    return ph.evaluate_checks(case, source, source, source)


def test_the_source_itself_passes_every_unchanged_and_planted_check_and_fails_every_moves_check():
    moved = 0
    for case in EDITS:
        for check, result in zip(case.checks, _no_op(case)):
            if check["check"] in ("unchanged", "planted"):
                assert result.passed, (case.id, result)
            if check["check"] == "moves" and check.get("min_cm", 0) > 0:
                assert not result.passed, (case.id, result)
                moved += 1
    assert moved > 50


def test_every_edit_case_has_a_check_the_source_itself_fails():
    """No case is passed by doing nothing (a translator that returns the motion as it was)."""
    for case in EDITS:
        assert not all(r.passed for r in _no_op(case)), case.id


def test_frames_are_matched_through_a_retime():
    """A motion played at half speed and paused: each event of the source is found at its new
    frame, so `unchanged` passes and `segment_duration` measures the change."""
    from meojax.edits import apply_warp

    source = mj.load("deepmimic:kick")
    n = source.num_frames
    warp = np.concatenate([np.arange(0, 23, 0.5), np.full(10, 23.0), np.arange(23, n)]).astype(np.float32)
    slowed = apply_warp(source, warp)
    trace = EditTrace((warp,))
    case = ph.Case(id="t", kind="timing", level="plain", half="dev", clip="deepmimic:kick", instruction="",
                   expect="edit", checks=(
                       {"check": "unchanged", "joints": ["arms", "legs"], "frame": "world", "tol_cm": 3},
                       {"check": "segment_duration", "from": "start", "to": {"extremum": ["right_ankle", "highest"]},
                        "ratio": [1.9, 2.1]},
                       {"check": "hold", "at": {"extremum": ["right_ankle", "highest"]}, "min_seconds": 0.3},
                       {"check": "duration", "added_seconds": [0.9, 1.2]},
                       {"check": "moves", "joint": "right_ankle", "at": {"extremum": ["right_ankle", "highest"]},
                        "direction": "up", "max_cm": 0.5, "min_cm": -0.5}))
    src = ph.Version(source)
    results = ph.evaluate_checks(case, src, src, ph.Version(slowed, trace))
    assert all(r.passed for r in results), results
    # without the trace the same motion does not line up with its source
    unmatched = ph.evaluate_checks(case, src, src, ph.Version(slowed))
    assert not unmatched[0].passed and not unmatched[1].passed


def test_checks_measure_what_they_say_on_a_moved_joint():
    """A hand-made motion: the whole body 10 cm higher on every frame."""
    source = mj.load("deepmimic:walk")
    up = dataclasses.replace(source, root=np.asarray(source.root) + np.array([0.0, 0.1, 0.0], np.float32))
    case = ph.Case(id="t", kind="part", level="plain", half="dev", clip="deepmimic:walk", instruction="",
                   expect="edit", checks=(
                       {"check": "moves", "joint": "left_wrist", "at": "end", "direction": "up", "min_cm": 9.9,
                        "max_cm": 10.1},
                       {"check": "moves", "joint": "left_wrist", "at": "end", "direction": "up", "frame": "pelvis",
                        "min_cm": -0.1, "max_cm": 0.1},
                       {"check": "moves", "joint": "head", "direction": "forward", "min_cm": -0.1, "max_cm": 0.1},
                       {"check": "unchanged", "joints": ["arms", "legs", "spine"], "tol_cm": 0.1},
                       {"check": "unchanged", "joints": ["root"], "frame": "world", "tol_cm": 5},
                       {"check": "relation", "joint": "left_ankle", "relation": "above", "target": "ground",
                        "min_cm": 14},
                       {"check": "travel", "ratio": [0.99, 1.01]},
                       {"check": "amplitude", "joint": "left_wrist", "ratio": [0.99, 1.01]},
                       {"check": "faces", "joint": "head", "direction": "left", "min_deg": -0.1, "max_deg": 0.1},
                       {"check": "angle", "joint": "left_knee", "direction": "more", "min_deg": -0.1,
                        "max_deg": 0.1}))
    results = ph.evaluate_checks(case, ph.Version(source), ph.Version(source), ph.Version(up))
    assert [r.passed for r in results] == [True, True, True, True, False, True, True, True, True, True], results


# ------------------------------------------------------------------------------------------ oracles

ORACLE_SAMPLE = ("part-01", "part-06", "place-03", "fix-02", "time-01", "time-03", "mirror-01", "look-03",
                 "posture-03", "contact-02", "correct-01", "compound-05")
"""A sample across kinds (every oracle is run by hand when the cases change: see the report of issue 31)."""


@pytest.mark.parametrize("case_id", ORACLE_SAMPLE)
def test_a_program_that_does_what_is_asked_passes_and_one_on_the_wrong_side_fails(case_id):
    case = next(c for c in CASES if c.id == case_id)
    assert case.oracle
    right = ph.run_case(case, infill="spline", programs=case.oracle)
    assert right.outcome == "right", (right.message, [c.measured for c in right.failed])
    swapped = [_swap_sides(p) for p in case.oracle]
    if [sorted(p.splitlines()) for p in swapped] != [sorted(p.splitlines()) for p in case.oracle]:
        wrong = ph.run_case(case, infill="spline", programs=swapped)
        assert wrong.outcome == "silent_wrong", [c.measured for c in wrong.checks]


@pytest.mark.parametrize("case_id", ["b-part-4", "b-fix-2", "b-contact-4", "b-correction-4", "u-mirror-3", "s-contact-2"])
def test_a_sample_of_the_blind_oracles_passes_and_fails_on_the_wrong_side(case_id):
    case = next(c for c in HALF_CASES["blind"] + HALF_CASES["unseen"] + HALF_CASES["sealed"] if c.id == case_id)
    right = ph.run_case(case, programs=case.oracle, infill="spline")
    assert right.outcome == "right", [(c.check, c.measured) for c in right.failed]
    swapped = [_swap_sides(p) for p in case.oracle]
    assert swapped != list(case.oracle)
    assert ph.run_case(case, programs=swapped, infill="spline").outcome != "right"


def test_most_edit_cases_carry_an_oracle():
    assert sum(bool(c.oracle) for c in EDITS) >= 0.6 * len(EDITS)


# ------------------------------------------------------------------------------------------ scoring


class _Refuses:
    def translate(self, request, feedback):
        raise TranslationError("cannot say that in MEO")


class _Raises:
    def translate(self, request, feedback):
        raise RuntimeError("boom")


def test_outcomes_are_scored_apart():
    edit = next(c for c in CASES if c.id == "part-01")
    decline = next(c for c in CASES if c.expect == "decline")
    assert ph.run_case(edit, _Refuses(), infill="spline").outcome == "refused"
    assert ph.run_case(decline, _Refuses(), infill="spline").outcome == "right"
    errored = ph.run_case(edit, _Raises(), infill="spline")
    assert errored.outcome == "error" and "RuntimeError: boom" in errored.message
    wrong = ph.run_case(decline, infill="spline", programs=[edit.oracle[0]])
    assert wrong.outcome == "silent_wrong"
    correction = next(c for c in CASES if c.before)
    assert ph.run_case(correction, _Refuses(), infill="spline").outcome == "setup"


def test_the_report_counts_and_lists_silent_wrong_edits():
    edit = next(c for c in CASES if c.id == "part-01")
    results = (ph.run_case(edit, infill="spline", programs=[_swap_sides(edit.oracle[0])]),
               ph.run_case(edit, _Refuses(), infill="spline"))
    report = ph.PhrasingsReport(results, "Scripted", "spline", "all", 1.0)
    assert report.counts()["silent_wrong"] == 1 and report.counts()["refused"] == 1
    table = report.table()
    assert "raise your left hand at the end" in table and "failed: moves" in table
    assert report.to_json()["counts"]["all"]["n"] == 2


def test_run_phrasings_selects_a_half_and_a_pattern():
    report = ph.run_phrasings(_Refuses(), half="dev", infill="spline", pattern="decline-*")
    assert report.results and all(r.half == "dev" and r.kind == "decline" for r in report.results)
    assert all(r.outcome == "right" for r in report.results)
