"""The keyframe stage (`meojax.engine.keyframes`): statements -> keyframe poses. Placement
geometry against its relations, the frames a statement sets, only those frames changed, IK goals
reached, the goal sweeps, and a batch agreeing with its motions solved alone."""

from __future__ import annotations

import numpy as np
import pytest

from meojax.constraints import compile_program, resolve
from meojax.kinematics import motion_positions
from meojax.engine import keyframes
from meojax.engine.batch import length_bucket, pad_batch
from meojax.language import parse
from meojax.motion import Motion, body_axes_from_positions
from meojax.skeleton import FOOT_CONTACT_HEIGHT, JOINT_INDEX as J

from _clips import clip


def _plan(body: str, motion):
    return resolve(compile_program(parse(f"load motion_0\n{body}\nsave motion_1\n")), motion)


def _solve(plans, motions):
    n = length_bucket(max(m.num_frames for m in motions))
    root, q = pad_batch([m.root for m in motions], n), pad_batch([m.rotations for m in motions], n)
    return root, q, keyframes.solve_keyframes(plans, root, q, [motion_positions(m) for m in motions])


@pytest.mark.parametrize("relation", ["above", "below", "in_front_of", "behind", "beside", "towards", "away_from", "on"])
def test_place_goals_stand_in_their_relation_to_the_target(relation):
    """Each relation's goal, measured the way the language reference states the relation: the
    clearance plus `PLACE_MARGIN_M` above, below, ahead of, behind or beside the target joint in
    the body's frame; `towards` at the clearance from the joint toward the target (or onto it);
    `away_from` the clearance further away; `on` the target itself."""
    motion = clip("deepmimic:kick")
    P = motion_positions(motion)
    plan = _plan(f"place left_wrist {relation} head by 20cm at frame 10" if relation != "on" else "place left_wrist on head at frame 10", motion)
    (c,) = plan.constraints
    goal = keyframes.place_goals(c, c.target, P)[0]
    head, wrist = P[10, J["head"]], P[10, J["left_wrist"]]
    fwd, left = (a[0] for a in body_axes_from_positions(P[[10]]))
    d = c.target.clearance_m + keyframes.PLACE_MARGIN_M
    want = {
        "above": head + [0, d, 0], "below": head - [0, d, 0], "in_front_of": head + fwd * d, "behind": head - fwd * d,
        "beside": head + left * d, "on": head,
        "towards": wrist + (head - wrist) / np.linalg.norm(head - wrist) * min(c.target.clearance_m, np.linalg.norm(head - wrist)),
        "away_from": wrist - (head - wrist) / np.linalg.norm(head - wrist) * c.target.clearance_m,
    }[relation]
    np.testing.assert_allclose(goal, want, atol=1e-9)


def test_a_placement_on_the_ground_aims_at_the_contact_height_below_the_joint():
    motion = clip("deepmimic:kick")
    (c,) = _plan("place right_wrist on ground at frame 20", motion).constraints
    P = motion_positions(motion)
    goal = keyframes.place_goals(c, c.target, P)[0]
    np.testing.assert_allclose(goal, P[20, J["right_wrist"]] * [1, 0, 1] + [0, FOOT_CONTACT_HEIGHT, 0], atol=1e-12)


def _heading(P, side):
    d = P[J[f"{side}_foot"]] - P[J[f"{side}_ankle"]]
    return np.degrees(np.arctan2(d[0], d[2]))


@pytest.mark.parametrize("clip_name, side, joint, frame", [
    ("deepmimic:walk", "right", "ankle", 30), ("deepmimic:walk", "left", "foot", 12), ("deepmimic:kick", "right", "ankle", "top"),
])
def test_a_foot_put_on_the_ground_stands_flat_where_it_points(clip_name, side, joint, frame):
    """`place ANKLE|FOOT on ground` on a swinging foot and on a kick's top: the toe at the height of a
    planted foot's lowest joint, the ankle as high above it as the rest pose's flat foot holds it
    (neither the toe pointed into the air nor the toe through the floor), the foot pointing where it
    pointed, and the other foot where it was."""
    motion = clip(clip_name)
    src = motion_positions(motion)
    if frame == "top":
        frame = int(np.argmax(src[:, J[f"{side}_ankle"], 1]))
    plan = _plan(f"place {side}_{joint} on ground at frame {frame}", motion)
    _, _, edited = _solve([plan], [motion])
    P = motion_positions(Motion(edited.root[0, : motion.num_frames], edited.rotations[0, : motion.num_frames], motion.fps))[frame]
    toe = keyframes.SMPL22.offsets_array[J[f"{side}_foot"]]
    other = "left" if side == "right" else "right"
    assert src[frame, J[f"{side}_ankle"], 1] - FOOT_CONTACT_HEIGHT > 0.1
    assert abs(P[J[f"{side}_foot"], 1] - FOOT_CONTACT_HEIGHT) < 0.01
    assert abs(P[J[f"{side}_ankle"], 1] - (FOOT_CONTACT_HEIGHT - toe[1])) < 0.01
    assert abs((_heading(P, side) - _heading(src[frame], side) + 180) % 360 - 180) < 3
    assert np.linalg.norm(P[J[f"{other}_ankle"]] - src[frame, J[f"{other}_ankle"]]) < 0.01


@pytest.mark.parametrize("clip_name, side, frame", [("deepmimic:jump", "left", 77), ("deepmimic:walk", "right", 30),
                                                    ("deepmimic:punch", "left", 20)])
def test_a_hand_put_on_the_floor_reaches_it_with_the_knees_bending_and_the_feet_staying(clip_name, side, frame):
    """`place WRIST on ground` from a standing or landing pose, lower than the arm and spine can
    reach: the body crouches, so the wrist gets to the floor (within the 3 cm of `on`), the knees
    bend, and forward (ahead of the pelvis's facing), and the feet stay where they are."""
    motion = clip(clip_name)
    src = motion_positions(motion)
    plan = _plan(f"place {side}_wrist on ground at frame {frame}", motion)
    _, _, edited = _solve([plan], [motion])
    P = motion_positions(Motion(edited.root[0, : motion.num_frames], edited.rotations[0, : motion.num_frames], motion.fps))[frame]
    assert src[frame, J[f"{side}_wrist"], 1] > 0.7 and abs(P[J[f"{side}_wrist"], 1] - FOOT_CONTACT_HEIGHT) < 0.03
    forward = np.cross(P[J["left_hip"]] - P[J["right_hip"]], [0.0, 1.0, 0.0]) * [1, 0, 1]  # the pelvis's facing
    forward /= np.linalg.norm(forward)
    flexion = []
    for leg in ("left", "right"):
        hip, knee, ankle = (J[f"{leg}_{b}"] for b in ("hip", "knee", "ankle"))
        assert np.linalg.norm(P[ankle] - src[frame, ankle]) < 0.01
        assert (P[knee] - (P[hip] + P[ankle]) / 2) @ forward > 0.05, leg
        angle = lambda Q: np.degrees(np.arccos((Q[hip] - Q[knee]) @ (Q[ankle] - Q[knee])  # noqa: E731
                                               / np.linalg.norm(Q[hip] - Q[knee]) / np.linalg.norm(Q[ankle] - Q[knee])))
        flexion.append(angle(src[frame]) - angle(P))
    assert min(flexion) > -3 and max(flexion) > 10, flexion


def test_a_placement_aims_at_the_target_where_it_is_now():
    motion = clip("deepmimic:kick")
    P = motion_positions(motion)
    (c,) = _plan("place right_wrist above left_wrist by 10cm at frame 15", motion).constraints
    moved = P.copy()
    moved[:, J["left_wrist"]] += [0.1, 0.2, -0.3]
    np.testing.assert_allclose(keyframes.place_goals(c, c.target, P, moved) - keyframes.place_goals(c, c.target, P), [[0.1, 0.2, -0.3]], atol=1e-12)


@pytest.mark.parametrize("body, frames", [
    ("translate right_wrist up at frame 10", [10]),
    ("rotate left_knee flex from frame 5 to frame 9", [5, 6, 7, 8, 9]),
    ("translate right_wrist forward starting frame 8", None),  # the frame the pose is reached
    ("fix left_ankle from frame 3 to frame 6", [3, 4, 5, 6]),
    ("mirror left_arm from frame 30 to frame 32", [30, 31, 32]),
])
def test_only_the_frames_a_statement_sets_change(body, frames):
    motion = clip("deepmimic:kick")
    plan = _plan(body, motion)
    (c,) = plan.constraints
    if frames is None:
        frames = [c.frames[1]]
    np.testing.assert_array_equal(keyframes.frames_of(c), frames)
    root, q, edited = _solve([plan], [motion])
    assert sorted(np.flatnonzero(edited.known[0])) == frames
    others = ~edited.known[0]
    np.testing.assert_array_equal(edited.rotations[0, others], q[0, others])
    np.testing.assert_array_equal(edited.root[0, others], root[0, others])
    assert not np.array_equal(edited.rotations[0, frames], q[0, frames])


def test_a_translation_reaches_its_goal_and_a_fix_holds_its_joint():
    motion = clip("deepmimic:kick")
    plan = _plan("translate right_wrist up by 15cm at frame 12\nfix left_ankle from frame 20 to frame 30", motion)
    _, _, edited = _solve([plan], [motion])
    P = motion_positions(Motion(edited.root[0, : motion.num_frames], edited.rotations[0, : motion.num_frames], motion.fps))
    translate, fix = plan.constraints
    np.testing.assert_allclose(P[12, J["right_wrist"]], translate.target.target[0], atol=5e-3)
    assert np.linalg.norm(P[20:31, J["left_ankle"]] - fix.target.position, axis=-1).max() < 5e-3


@pytest.mark.parametrize("side", ["left", "right"])
@pytest.mark.parametrize("joint", ["ankle", "foot"])
def test_a_fixed_foot_is_held_whole_heel_and_toe(side, joint):
    """`fix` of an ankle or a foot over a stretch of a walk, where the source swings that foot a
    metre and rolls it heel to toe: the ankle and the toe both stay within a millimetre of where
    they are at the first frame (a planted foot does not pivot about its ankle), and the other
    foot still walks."""
    motion = clip("deepmimic:walk")
    plan = _plan(f"fix {side}_{joint} from frame 5 to frame 35", motion)
    _, _, edited = _solve([plan], [motion])
    P = motion_positions(Motion(edited.root[0, : motion.num_frames], edited.rotations[0, : motion.num_frames], motion.fps))
    src = motion_positions(motion)
    other = "right" if side == "left" else "left"
    for name in (f"{side}_ankle", f"{side}_foot"):
        assert np.linalg.norm(src[5:36, J[name]] - src[5, J[name]], axis=-1).max() > 0.3
        assert np.linalg.norm(P[5:36, J[name]] - src[5, J[name]], axis=-1).max() < 1e-3
    np.testing.assert_allclose(P[5:36, J[f"{other}_foot"]] - P[5:36, J["pelvis"]],
                               src[5:36, J[f"{other}_foot"]] - src[5:36, J["pelvis"]], atol=0.05)


def test_goal_statements_are_swept_again_only_when_there_are_several():
    motion = clip("deepmimic:kick")
    one = _plan("translate right_wrist up at frame 10\nrotate left_knee flex at frame 10", motion)
    assert keyframes.sweeps(one) == [[0, 1]]
    two = _plan("translate right_wrist up at frame 10\nrotate left_knee flex at frame 10\nplace left_wrist beside right_wrist at frame 10\n"
                "speed faster from frame 2 to frame 20", motion)
    assert keyframes.sweeps(two) == [[0, 1, 2]] + [[0, 2]] * (keyframes.GOAL_SWEEPS - 1)


def test_a_batch_solves_each_motion_as_alone():
    """Two clips of different lengths in one batch: each motion's keyframes as solved alone, to
    float32 rounding of the batched solves, and the padding frames untouched."""
    body = "let top = when right_wrist highest\ntranslate right_wrist up by 10cm at top\nrotate left_knee flex at middle"
    motions = [clip("deepmimic:kick"), clip("deepmimic:walk")]
    plans = [_plan(body, m) for m in motions]
    root, q, together = _solve(plans, motions)
    for b, (plan, m) in enumerate(zip(plans, motions)):
        _, _, alone = _solve([plan], [m])
        T = m.num_frames
        np.testing.assert_array_equal(together.known[b, :T], alone.known[0, :T])
        np.testing.assert_allclose(together.rotations[b, :T], alone.rotations[0, :T], atol=1e-4)
        np.testing.assert_array_equal(together.rotations[b, T:], q[b, T:])


@pytest.mark.parametrize("name", ["deepmimic:walk", "deepmimic:run"])
@pytest.mark.parametrize("side", ["left", "right"])
@pytest.mark.parametrize("direction, along", [("extend", "back"), ("flex", "forward"), ("abduct", "out")])
def test_a_shoulder_swings_its_arm_the_way_its_word_says(name, side, direction, along):
    """On the hanging arms of a walk or a run, `rotate SIDE_shoulder extend` moves the wrist
    backward in the character's frame more than sideways, `flex` forward, `abduct` out to that
    side more than forward or back (before: extend swung the right arm 15 cm out and 14 cm back,
    flex 31 cm across the body and 8 cm back, the axes being the T-pose's)."""
    m = clip(name)
    plan = _plan(f"rotate {side}_shoulder {direction} at middle", m)
    _, _, kf = _solve([plan], [m])
    f = int(np.flatnonzero(kf.known[0])[0])
    P0 = motion_positions(m)[f]
    P1 = np.asarray(keyframes.fk_kernel(kf.rotations[0, f][None], kf.root[0, f][None]))[0]
    fwd, left = body_axes_from_positions(P0[None])
    move = P1[J[f"{side}_wrist"]] - P0[J[f"{side}_wrist"]]
    out = left[0] if side == "left" else -left[0]
    parts = {"forward": move @ fwd[0], "back": -(move @ fwd[0]), "out": move @ out}
    sideways = abs(move @ out) if along != "out" else abs(move @ fwd[0])
    assert parts[along] > 0.1 and parts[along] > sideways, f"{direction}: {parts} (sideways {sideways:.3f})"


def test_a_shoulder_swing_stops_at_its_limit_and_turns_exact_degrees():
    """The swing's angle (`edits.spatial.swing_angle`, 0 with the arm hanging, 90 degrees held
    forward) goes a fraction of the way to the limit and no further (a_lot twice stays under 170
    degrees of flexion), and `by 30deg` turns the hanging upper arm 30 degrees in the sagittal
    plane (about the lateral axis: its angle there, seen along that axis)."""
    from meojax import rotations as rot
    from meojax.edits.spatial import swing_angle, swing_of

    m = clip("deepmimic:walk")
    axis, toward, rest = swing_of("left_shoulder", "flex")
    j = J["left_shoulder"]

    def arm(q):
        return np.asarray(rot.quat_rotate(np.asarray(q[j], np.float32), rest))

    for body in ("rotate left_shoulder flex a_lot at middle\nrotate left_shoulder flex a_lot at middle",
                 "rotate left_shoulder flex by 30deg at middle"):
        plan = _plan(body, m)
        _, q, kf = _solve([plan], [m])
        f = int(np.flatnonzero(kf.known[0])[0])
        before, after = arm(q[0, f]), arm(kf.rotations[0, f])
        angle = np.degrees(float(swing_angle(after, axis, toward)))
        if "deg" in body:
            sagittal = [np.degrees(np.arctan2(v[2], -v[1])) for v in (before, after)]
            np.testing.assert_allclose(sagittal[1] - sagittal[0], 30.0, atol=0.5)
        else:
            assert 120 < angle <= 170.5, angle
