"""Every example program of docs/language.md ("Examples") on real clips (DeepMimic and Bandai,
`_clips`), held to the fidelity tests of "What each statement must achieve"; a correct refusal (a
frame the clip lacks) passes too.

The spline infills the transitions: what is checked here is the keyframes and the frames left
alone, which the infiller does not decide (the diffusion infiller's own laws are in
tests/test_diffusion.py). Compile time dominates: `apply` compiles its foot kernels once per padded
length bucket (64, 128: the Bandai clips are cut to 128 frames) and its IK kernels once per joint
and power-of-two count of edited frames; the edited motions are cached per module.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

import meojax as mj
from meojax.engine import ApplyResult, apply
from meojax.metrics.fidelity import Check, fidelity_checks

from _clips import CLIPS, assert_finite, clip

DOC = Path(__file__).resolve().parents[1] / "docs" / "language.md"
MIN_PASS_RATE = 0.95


# --------------------------------------------------------------------------- the example programs


def _examples() -> list[str]:
    """The fenced blocks of the language reference's "Examples" that hold a program, as programs
    on a fresh session: `load motion_N` -> `load motion_0`, `save motion_N` -> `save motion_1`.
    (The programs elsewhere on the page illustrate the syntax; tests/test_language_reference.py
    parses them.)"""
    if not DOC.exists():
        return []
    examples = re.search(r"^## Examples\n(.*?)(?=^## |\Z)", DOC.read_text(), re.M | re.S).group(1)
    blocks = re.findall(r"^```[^\n]*\n(.*?)^```", examples, re.M | re.S)
    programs = [b for b in blocks if re.search(r"^\s*load motion", b, re.M)]
    programs = [re.sub(r"\bload motion_\d+", "load motion_0", p) for p in programs]
    return [re.sub(r"\bsave motion_\d+", "save motion_1", p) for p in programs]


def _example_id(i: int, program: str) -> str:
    """ex08-fix-left_ankle-throughout: the index and the first edit statement's first words."""
    for line in program.splitlines():
        words = line.split("#")[0].split()
        if words and words[0] not in ("load", "save", "let"):
            return f"ex{i:02d}-" + "-".join(words[:3])
    return f"ex{i:02d}"


EXAMPLES = _examples()
EXAMPLE_IDS = [_example_id(i, p) for i, p in enumerate(EXAMPLES)]

@dataclass(frozen=True)
class Outcome:
    """One example program run on one clip: a refusal, or the result and its checks."""

    refusal: str | None
    result: ApplyResult | None = None
    checks: tuple[Check, ...] = ()


@functools.lru_cache(maxsize=None)
def outcome(example: int, clip_name: str) -> Outcome:
    """Cached, so that the matrix tests and the summary share one run per pair."""
    motion = clip(clip_name)
    try:
        result = apply(EXAMPLES[example], motion, infill="spline")
    except mj.EditError as e:
        return Outcome(str(e))
    return Outcome(None, result, tuple(fidelity_checks(result, motion)))


def _assert_refusal_is_right(message: str, program: str, motion: mj.Motion) -> None:
    """A refusal must name the frames, and (for these programs, whose only moments that can fall
    outside a clip are written frame numbers) the program must name a frame the clip lacks."""
    assert re.search(r"\bframes? \d+", message), message
    written = [int(f) for f in re.findall(r"\bframe (\d+)", program)]
    assert written and max(written) >= motion.num_frames, (
        f"refused, though every frame it names is inside the {motion.num_frames}-frame motion: {message}")
    assert f"0-{motion.num_frames - 1}" in message, message


def test_the_reference_has_its_examples():
    if not DOC.exists():
        pytest.skip(f"needs {DOC} (the language reference is not on this machine)")
    assert len(EXAMPLES) >= 13, f"found {len(EXAMPLES)} example programs in {DOC}"
    for program in EXAMPLES:
        mj.parse(program)  # each example parses after the renaming


@pytest.mark.parametrize("clip_name", CLIPS)
@pytest.mark.parametrize("example", range(len(EXAMPLES)), ids=EXAMPLE_IDS)
def test_example_on_clip(example, clip_name):
    out = outcome(example, clip_name)
    motion = clip(clip_name)
    if out.refusal is not None:  # a correct refusal: the pair is not applicable
        _assert_refusal_is_right(out.refusal, EXAMPLES[example], motion)
        return
    result = out.result
    assert_finite(result.motion)
    assert result.motion.num_frames == result.plan.result_num_frames
    assert out.checks[-1].statement == "unchanged frames"
    failed = [c for c in out.checks if not c.passed]
    assert not failed, "\n".join(
        f"line {c.line} `{c.statement}`: {c.measured:.4g} {c.what} (bound {c.bound:.4g})" for c in failed)


def test_pass_rate_summary():
    """Over the whole matrix: applicable checks passed / total, at least MIN_PASS_RATE."""
    if not EXAMPLES:
        pytest.skip(f"needs {DOC} (the language reference is not on this machine)")
    passed = total = refused = pairs = 0
    failures = []
    for example in range(len(EXAMPLES)):
        for clip_name in CLIPS:
            try:
                out = outcome(example, clip_name)
            except pytest.skip.Exception:  # that clip's data is not on this machine
                continue
            pairs += 1
            if out.refusal is not None:
                refused += 1
                continue
            total += len(out.checks)
            passed += sum(c.passed for c in out.checks)
            failures += [f"  {EXAMPLE_IDS[example]} on {clip_name}: `{c.statement}` {c.measured:.4g} {c.what} "
                         f"(bound {c.bound:.4g})" for c in out.checks if not c.passed]
    if not total:
        pytest.skip("none of the clips is on this machine")
    rate = passed / total
    summary = (f"fidelity: {passed}/{total} applicable checks passed ({rate:.1%}) over {pairs - refused} "
               f"pairs; {refused} of {pairs} pairs refused with EditError (a frame outside the clip)")
    print("\n" + "\n".join([summary, *failures]))
    assert rate >= MIN_PASS_RATE, "\n".join([summary, *failures])


# --------------------------------------------------------------------------- properties
