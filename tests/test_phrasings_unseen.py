"""The phrasings benchmark's unseen half (meojax/evaluation/phrasings_unseen.toml): its shape only.

The cases themselves are not read here (the half stays blind); that every oracle passes on the spline
infill, and that its left-right swap fails where the instruction has a side, was checked when the half
was written.
"""

from collections import Counter

from meojax.evaluation.phrasings import HALVES, ALL_HALVES, KINDS, LEVELS, UNSEEN_FILE, load_cases, select


def test_unseen_half_loads_with_its_shape():
    cases = load_cases(UNSEEN_FILE)
    assert len(cases) == 84
    assert {c.half for c in cases} == {"unseen"}
    assert len({c.id for c in cases}) == len(cases)
    per_kind = Counter(c.kind for c in cases)
    assert per_kind == {kind: 6 for kind in KINDS}
    per_level = Counter((c.kind, c.level) for c in cases)
    assert per_level == {(kind, level): 3 for kind in KINDS for level in LEVELS}


def test_unseen_cases_have_oracles_where_they_edit():
    for case in load_cases(UNSEEN_FILE):
        if case.expect == "decline":
            assert not case.oracle, case.id
        else:
            assert len(case.oracle) == len(case.before) + 1, case.id


def test_unseen_half_is_registered_and_run_on_its_own():
    assert "unseen" in HALVES and "unseen" not in ALL_HALVES
    everything = load_cases()
    assert len({c.id for c in everything}) == len(everything)
    unseen = select(everything, "unseen")
    assert {c.id for c in unseen} == {c.id for c in load_cases(UNSEEN_FILE)}
    assert not any(c.half == "unseen" for c in select(everything, "all"))


def test_eval_cli_accepts_the_unseen_half():
    import argparse

    from meojax.cli.eval import add_eval_parser

    parser = argparse.ArgumentParser()
    add_eval_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["eval", "--task", "phrasings", "--half", "unseen"])
    assert args.half == "unseen"
