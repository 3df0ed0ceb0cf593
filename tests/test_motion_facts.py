"""The motion's facts as data (meojax/translate/facts.py): the text the model reads is rendered
from them, bit for bit the text `describe_motion` wrote before the facts existed, and the offline
translator reads the data, never the text."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest
from _shared import need_data

import meojax as mj
from meojax.translate import MotionFacts, OfflineTranslator, TranslationRequest, describe_motion
from meojax.translate.facts import MotionDescription

CONTEXTS = {
    "kick": "A person kicks.",
    "punch": "A person punches.",
    "walk": "A person walks forward.",
}
INSTRUCTIONS = ("kick higher", "punch harder", "raise your hand at the end", "faster",
                "stop for a second at frame 20", "bend your knees a bit after you kick")


@pytest.fixture(scope="module")
def clips():
    need_data("deepmimic")
    return {name: mj.load(f"deepmimic:{name}") for name in CONTEXTS}


def _described_as_before(motion) -> str:
    """describe_motion as it was written before MotionFacts (commit 3a0d74b), kept as the reference."""
    from meojax.kinematics import motion_positions
    from meojax.skeleton import JOINTS

    P = motion_positions(motion)
    T = int(P.shape[0])
    fps = float(motion.fps)
    lines = [f"{T} frames at {fps:g} fps ({T / fps:.2f} s); frames 0 to {T - 1}."]
    pelvis = P[:, JOINTS.index("pelvis")]
    top = int(np.argmax(pelvis[:, 1]))
    rise = float(pelvis[top, 1] - pelvis[0, 1])
    lines.append(f"pelvis highest at frame {top} ({rise:+.2f} m from frame 0), "
                 f"lowest at frame {int(np.argmin(pelvis[:, 1]))}.")
    for name in ("left_wrist", "right_wrist", "left_ankle", "right_ankle", "head"):
        p = P[:, JOINTS.index(name)]
        reach = np.linalg.norm((p - pelvis)[:, [0, 2]], axis=-1)
        hi = int(np.argmax(p[:, 1]))
        far = int(np.argmax(reach))
        lines.append(f"{name} highest at frame {hi} ({p[hi, 1]:.2f} m), furthest from body at "
                     f"frame {far} ({reach[far]:.2f} m).")
    travel = np.linalg.norm((pelvis[-1] - pelvis[0])[[0, 2]])
    lines.append(f"the pelvis travels {travel:.2f} m horizontally.")
    return "\n".join(lines)


@pytest.mark.parametrize("clip", sorted(CONTEXTS))
def test_the_rendered_text_is_the_description_of_before_and_the_feet(clips, clip):
    """The lines of before, then where each foot is planted (the stretches `when F lands` reads)."""
    from meojax.constraints.moments import foot_contacts
    from meojax.kinematics import motion_positions

    facts = MotionFacts.of(clips[clip])
    feet = []
    for side in ("left", "right"):
        planted = foot_contacts(motion_positions(clips[clip]), f"{side}_ankle", clips[clip].fps)
        runs = [f"{a}-{b}" for a, b in facts.foot(side).planted]
        assert all(planted[a:b + 1].all() for a, b in facts.foot(side).planted)
        assert sum(b - a + 1 for a, b in facts.foot(side).planted) == planted.sum()
        feet.append(f"the {side} foot is planted on frames {', '.join(runs) or 'none'}.")
    back = f"the {facts.sides.back} foot is the back foot (further behind the pelvis on average)."
    assert facts.render() == "\n".join([_described_as_before(clips[clip]), *feet, back])
    assert describe_motion(clips[clip]) == facts.render() and describe_motion(clips[clip]).facts == facts


def test_the_facts_of_the_kick(clips):
    facts = MotionFacts.of(clips["kick"])
    assert (facts.frames, facts.fps, facts.last_frame) == (47, 30.0, 46)
    assert facts.duration == pytest.approx(47 / 30)
    assert [j.name for j in facts.joints] == ["left_wrist", "right_wrist", "left_ankle", "right_ankle", "head"]
    kick = facts.joint("right_ankle")
    assert kick.highest.frame == 23 and kick.highest.value == pytest.approx(1.23, abs=0.005)
    assert facts.sides.legs == "right"  # the DeepMimic kick is with the right leg
    with pytest.raises(KeyError, match="left_knee"):
        facts.joint("left_knee")


def test_a_mirrored_motion_is_a_tie_and_goes_right(clips):
    """The walk's two ankles peak within float noise of each other: a tie, as the text tells it."""
    facts = MotionFacts.of(clips["walk"])
    left, right = facts.joint("left_ankle").highest.value, facts.joint("right_ankle").highest.value
    assert left != right and round(left, 2) == round(right, 2)
    assert (facts.sides.legs, facts.sides.arms) == ("right", "right")


def test_the_back_foot_is_the_one_behind_the_pelvis(clips):
    """The DeepMimic punch steps in with the right foot: the left stays behind, 11 cm behind the
    pelvis on average against the right's 0.3 cm."""
    assert MotionFacts.of(clips["punch"]).sides.back == "left"


def test_a_request_takes_the_facts_from_a_description(clips):
    text = describe_motion(clips["kick"])
    request = TranslationRequest("kick higher", "", (), ("motion_0",), text)
    assert request.motion_facts == text.facts and request.motion_context == text
    plain = TranslationRequest("kick higher", "", (), ("motion_0",), str(text))
    assert plain.motion_facts is None
    assert pickle.loads(pickle.dumps(text)).facts == text.facts


def _program(clips, clip, instruction, motion_context, facts):
    request = TranslationRequest(instruction, CONTEXTS[clip], (), ("motion_0",), motion_context, facts)
    try:
        return OfflineTranslator().translate(request, lambda text: None)
    except mj.MeojaxError as error:
        return f"error: {error}"


@pytest.mark.parametrize("clip", sorted(CONTEXTS))
def test_rewording_the_text_cannot_change_the_offline_translation(clips, clip):
    """The offline translator writes the same program with the rendered text, a reworded one, none,
    or a text that says the opposite (left side, 60 fps): it reads the facts."""
    facts = MotionFacts.of(clips[clip])
    lying = facts.render().replace("right", "left").replace("30 fps", "60 fps").replace("47 frames", "12 frames")
    for instruction in INSTRUCTIONS:
        told = _program(clips, clip, instruction, describe_motion(clips[clip]), None)
        for text in (facts.render(), "The motion, described in other words.", "", lying):
            assert _program(clips, clip, instruction, text, facts) == told, (instruction, text)


def test_the_offline_translator_follows_the_facts_not_the_text(clips):
    """Facts that say the left leg kicks, at 60 fps, and a text that says right and 30 fps: the
    program kicks with the left ankle and times a second as 60 frames."""
    facts = MotionFacts.of(clips["kick"])
    other = dataclasses.replace(facts, fps=60.0, sides=dataclasses.replace(facts.sides, legs="left"))
    program = _program(clips, "kick", "kick higher", facts.render(), other)
    assert "left_ankle" in program and "right_ankle" not in program
    paused = _program(clips, "kick", "stop for a second at frame 20", facts.render(), other)
    assert "60" in paused and "60" not in _program(clips, "kick", "stop for a second at frame 20", facts.render(), facts)


def test_the_session_hands_the_translator_the_facts_and_their_text(clips):
    from meojax.session import Session

    class Recorder:
        def translate(self, request, feedback):
            self.request = request
            return "load motion_0\ntranslate right_ankle up at end\nsave motion_1\n"

    recorder = Recorder()
    Session(clips["kick"], translator=recorder).translate("kick higher")
    facts = MotionFacts.of(clips["kick"])
    assert recorder.request.motion_facts == facts and recorder.request.motion_context == facts.render()
    assert not isinstance(recorder.request.motion_context, MotionDescription)
