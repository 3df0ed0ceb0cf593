"""The phrasings benchmark's blind half (meojax/evaluation/phrasings_blind.toml): its shape, that it
is loaded with the others and run on its own, and a sample of its oracles: each passes its case, and
the same program with left and right swapped does not."""

from __future__ import annotations

import collections
import re

import pytest

from meojax.evaluation import phrasings as ph

BLIND = ph.load_cases(ph.BLIND_FILE)


def _swap_sides(text: str) -> str:
    """The program with left_ and right_ swapped in its edit statements (its `let` lines kept)."""
    def swap(line: str) -> str:
        if line.startswith("let "):
            return line
        return re.sub(r"\b(left|right)_", lambda m: "right_" if m.group(1) == "left" else "left_", line)
    return "\n".join(swap(line) for line in text.split("\n"))


def test_the_blind_file_is_a_balanced_half_of_its_own():
    assert len(BLIND) == 84 and {c.half for c in BLIND} == {"blind"}
    assert all(c.id.startswith("b-") for c in BLIND)
    per = collections.Counter((c.kind, c.level) for c in BLIND)
    assert all(per[kind, level] == 3 for kind in ph.KINDS for level in ph.LEVELS)
    assert all(c.before for c in BLIND if c.kind == "correction")
    assert all(c.oracle for c in BLIND if c.expect == "edit")
    cases = ph.load_cases()
    assert ph.select(cases, "blind") == BLIND
    assert not {c.half for c in ph.select(cases, "all")} & {"blind", "fresh"}


@pytest.mark.parametrize("case_id", ["b-part-4", "b-fix-2", "b-contact-4", "b-correction-4"])
def test_a_sample_of_the_blind_oracles_passes_and_fails_on_the_wrong_side(case_id):
    case = next(c for c in BLIND if c.id == case_id)
    right = ph.run_case(case, programs=case.oracle, infill="spline")
    assert right.outcome == "right", [(c.check, c.measured) for c in right.failed]
    swapped = [_swap_sides(p) for p in case.oracle]
    assert swapped != list(case.oracle)
    assert ph.run_case(case, programs=swapped, infill="spline").outcome != "right"
