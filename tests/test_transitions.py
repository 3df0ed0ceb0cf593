"""The edit-transition benchmark (`meojax.evaluation.transitions`), by its laws on real Bandai clips:

* real windows of an event score near zero window FID_k against a disjoint sample of the same
  event, and far from it against another event's;
* an engine that returns the source unchanged gets the sources' row, figure for figure;
* an engine that adds motion (a jitter in the window) scores worse than the sources;
* every bootstrap range contains its point estimate;
* the known-answer protocol gives 0 to an engine that returns the truth, and the lowered source
  a positive error;
* the events, the edits' cuts and the CLI's `--task transitions`.

No engine runs here (its compile alone would take half a minute on CPU): the engines are plain
functions of the motions. The clips are the validation clips of three Bandai tarballs, read in place
(a few seconds). Skips when the shared data is absent.
"""

from __future__ import annotations

import argparse

import jax.numpy as jnp
import numpy as np
import pytest

from _shared import need_data

from meojax.errors import MeojaxError
from meojax.evaluation import transitions as T
from meojax.infill.base import window_margin
from meojax.kinematics.reference import motion_positions
from meojax.language import parse
from meojax.metrics import fid_k
from meojax.motion import Motion
from meojax.skeleton import JOINT_INDEX

TARBALLS = ("dataset-1.tar.gz", "dataset-2-normal.tar.gz", "dataset-2-active.tar.gz")
BOOTSTRAP = 60


@pytest.fixture(scope="module")
def clips() -> list[tuple[str, Motion]]:
    """The same clips whether or not the dataset cache was built (its first validation clips are
    another sample, on which the laws' margins differ)."""
    import tarfile

    from meojax.io.dataset import build, is_validation

    bandai = need_data("bandai")

    def read():
        for name in TARBALLS:
            with tarfile.open(bandai / name, "r|gz") as tf:
                for m in tf:
                    if m.name.endswith(".bvh") and is_validation(m.name, 0.1):
                        yield m.name, tf.extractfile(m).read().decode(), "{}"

    ds, _ = build(read(), fps=30.0, validation_fraction=0.1)
    return [(ds.names[c], ds.clip(c)) for c in range(ds.num_clips)]


def identity(program, motions):
    return list(motions)


def jitter(program, motions):
    """Adds motion: the root shakes by 1 cm at 7.5 Hz over every frame (so in every window)."""
    out = []
    for m in motions:
        root = np.asarray(m.root).copy()
        t = np.arange(len(root))
        root[:, 0] += 0.01 * np.sin(2 * np.pi * t / 4.0)
        out.append(Motion(jnp.asarray(root), m.rotations, m.fps))
    return out


@pytest.fixture(scope="module")
def result(clips):
    return T.evaluate_transitions(clips, edit_fns={"identity": identity, "jitter": jitter}, bootstrap=BOOTSTRAP)


def test_enough_edits_and_windows(clips, result):
    assert result.edits == result.edits_attempted >= 40
    assert all(r.windows == result.edits for r in result.rows[1:])
    assert result.row("real").windows <= result.edits
    assert sum(result.real_windows.values()) > result.edits
    assert not any(result.failures.values())


def test_real_windows_of_an_event_score_near_zero_against_the_same_event(clips):
    """Each event's real windows of one fold against the other fold's: the same event scores well
    below every event of another joint (the two wrists are alike, and so are the two ankles)."""
    real = T.real_event_windows(clips)
    feats = {k: T.Windows.of(v, 30.0).kinetic for k, v in real.items()}
    kind = {e: e.joint.split("_")[-1] for e in T.EVENTS}
    for a in T.EVENTS:
        same = fid_k(feats[a, 0], feats[a, 1])
        others = [fid_k(feats[a, 0], feats[b, 1]) for b in T.EVENTS if kind[b] != kind[a]]
        assert same < 0.7 * min(others), (a.label, same, others)
    # the two folds are disjoint clips
    names = {f: {n for n, _ in clips if T.fold_of(n) == f} for f in (0, 1)}
    assert names[0] and names[1] and not names[0] & names[1]


def test_frechet_is_fid_k(clips):
    real = T.real_event_windows(clips)
    a, b = (T.Windows.of(real[T.EVENTS[0], f], 30.0).kinetic for f in (0, 1))
    assert T.Frechet(b)(a) == pytest.approx(fid_k(a, b), rel=1e-6)
    assert T.Frechet(b)(a[:40]) == pytest.approx(fid_k(a[:40], b), rel=1e-6)


def test_an_engine_returning_the_source_gets_the_sources_row(result):
    a, b = result.row("sources"), result.row("identity")
    for fig in ("fid_k", "jerk", "foot_skate", "penetration"):
        assert getattr(a, fig) == getattr(b, fig), fig
    assert a.fid_k_by_event == b.fid_k_by_event
    assert result.ratios() == {}  # no spline row to divide by


def test_what_was_not_asked_is_measured_outside_the_edits_limb(result):
    """The source itself keeps everything; a 1 cm shake of the whole body moves every joint outside
    a hand's or foot's limb by 1 cm in the world, and nothing of the upper body relative to the
    pelvis (the crouch's measure)."""
    for per in result.kept["identity"].values():
        assert per == {"median_mm": 0.0, "p90_mm": 0.0, "within": 1.0}
    for label, per in result.kept["jitter"].items():
        if label == "crouch lower":
            assert per["p90_mm"] < 1e-3 and per["within"] == 1.0
        else:
            assert per["median_mm"] == pytest.approx(10.0, abs=0.1) and per["within"] == 0.0
    assert "what was not asked" in result.table()
    joints, relative = T.kept_joints(T.EVENTS[0])
    names = {n for n, j in T.JOINT_INDEX.items() if j in joints}
    assert not relative and "right_elbow" not in names and {"left_wrist", "pelvis", "head"} <= names


def test_an_engine_that_adds_motion_scores_worse(result):
    src, bad = result.row("sources"), result.row("jitter")
    assert bad.fid_k.value > 3 * src.fid_k.value
    assert bad.fid_k.low > src.fid_k.high
    assert bad.jerk.value > 3 * src.jerk.value


def test_bootstrap_ranges_contain_the_point_estimate(result):
    for row in result.rows:
        for fig in ("fid_k", "jerk", "foot_skate", "penetration"):
            f = getattr(row, fig)
            assert f.low <= f.value <= f.high, (row.name, fig, f)
        assert len(row.fid_k_samples) == BOOTSTRAP
    text = result.table()
    assert "sources" in text and "real" in text and f"{result.edits} edits" in text


def test_ratios_are_paired(result):
    rows = {r.name: r for r in result.rows}
    r = T.ratio(rows["identity"], rows["sources"])
    assert r.value == pytest.approx(1.0) and r.low == pytest.approx(1.0) and r.high == pytest.approx(1.0)


def test_known_answer_is_zero_for_the_truth(clips):
    truths = {}
    for edit in T.edits_of(clips, T.EVENTS[:1]):
        truths[np.asarray(edit.motion.root)[0].tobytes()] = edit.motion

    def oracle(program, motions):  # the lowered cut's first frame is the truth's (outside the window)
        return [truths[np.asarray(m.root)[0].tobytes()] for m in motions]

    rows = T.known_answer_edits(clips, T.EVENTS[:1], {"oracle": oracle}, per_event=4)
    assert rows
    for row in rows:
        assert row["cm"] >= 3.0
        assert row["errors"]["oracle"] == {"joint": 0.0, "body": 0.0}
        assert row["errors"]["source"]["joint"] > 0.3


def test_lowered_keeps_frames_outside_the_window():
    T_, half = 80, 15
    t = np.arange(T_)
    root = np.stack([0.02 * t, 0.9 + 0.1 * np.exp(-0.5 * ((t - 40) / 3.0) ** 2), np.zeros(T_)], -1)
    q = np.zeros((T_, 22, 4))
    q[..., 0] = 1.0
    m = Motion(jnp.asarray(root, jnp.float32), jnp.asarray(q, jnp.float32), 30.0)
    low = T.lowered(m, 40, half, 6.0)
    r = np.asarray(low.root)
    assert np.allclose(r[: 40 - half], root[: 40 - half], atol=1e-6) and np.allclose(r[40 + half + 1 :], root[40 + half + 1 :], atol=1e-6)
    assert r[40, 1] < root[40, 1] - 0.03


def test_events_frames_and_cuts(clips):
    for event in T.EVENTS:
        program = parse(event.program)
        assert len(program.edits) == 1
    # a height with peaks every 20 frames, a plateau at the end
    y = np.concatenate([0.5 + 0.1 * np.cos(2 * np.pi * np.arange(100) / 20), np.full(30, 0.6)])
    P = np.zeros((len(y), 22, 3))
    P[:, JOINT_INDEX["right_wrist"], 1] = y
    peaks = T.extreme_frames(P, T.EVENTS[0], 5)
    assert list(peaks) == [20, 40, 60, 80]
    assert T.clip_extreme(P, T.EVENTS[0], 5) is None  # the highest is a tie (frame 0, the plateau)
    P[60, JOINT_INDEX["right_wrist"], 1] += 0.05
    assert T.clip_extreme(P, T.EVENTS[0], 5) == 60
    assert T.clip_extreme(P, T.EVENTS[0], 60) is None  # its window would leave the clip
    for edit in T.edits_of(clips[:20]):
        half = window_margin(edit.motion.fps)
        P = motion_positions(edit.motion)
        assert half + 1 <= edit.frame <= edit.motion.num_frames - half - 2
        assert T.clip_extreme(P, edit.event, half) == edit.frame  # the cut's extreme is the clip's


def test_cli_parses_transitions_and_checks_clips():
    from meojax.cli.eval import add_eval_parser, cmd_eval

    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers()
    add_eval_parser(sub)
    args = ap.parse_args(["eval", "--task", "transitions", "--clips", "12", "--infill", "spline", "--json", "x.json"])
    assert args.task == "transitions" and args.clips == ["12"] and args.infill == ["spline"]
    bad = ap.parse_args(["eval", "--task", "transitions", "--clips", "a.bvh"])
    with pytest.raises(MeojaxError, match="--clips N"):
        cmd_eval(bad)


def test_reserved_row_names(clips):
    with pytest.raises(MeojaxError, match="own rows"):
        T.evaluate_transitions(clips[:10], edit_fns={"sources": identity}, bootstrap=2)
