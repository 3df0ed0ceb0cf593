"""The offline translator: instructions -> MEO programs, compared by meaning (not text).

Two programs mean the same when they load and save the same motions and their edits, with every
named moment replaced by its definition and unwritten amounts read as `moderate`, are the same
multiset. The cases run on the DeepMimic kick, punch, jump and walk clips, with the feedback a
session gives (parse, check, resolve on the motion), so every program written must also fit its
motion.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from _shared import need_data

import meojax as mj
from meojax.constraints import compile_program, resolve
from meojax.errors import MeojaxError, TranslationError
from meojax.language import ast, parse
from meojax.translate import NavigationRequest, OfflineTranslator, TranslationRequest, Turn, describe_motion

CONTEXTS = {
    "kick": "A person does a side kick with the right leg.",
    "punch": "A person punches with the right hand.",
    "jump": "A person jumps.",
    "walk": "A person walks forward.",
}


@pytest.fixture(scope="module")
def clips():
    need_data("deepmimic")
    return {name: mj.load(f"deepmimic:{name}") for name in CONTEXTS}


def feedback_on(motion, names):
    def feedback(text: str) -> str | None:
        try:
            program = parse(text, session_names=list(names))
            resolve(compile_program(program), motion)
        except MeojaxError as error:
            return str(error)
        return None
    return feedback


def translate(clips, clip, instruction, history=(), names=("motion_0",)):
    motion = clips[clip]
    request = TranslationRequest(instruction, CONTEXTS[clip], tuple(history), tuple(names), describe_motion(motion))
    return OfflineTranslator().translate(request, feedback_on(motion, names))


# --------------------------------------------------------------------------- meaning


def _substitute(node, lets):
    if isinstance(node, ast.NamedMoment):
        return lets[node.name]
    if isinstance(node, ast.Node):
        return dataclasses.replace(node, **{
            f.name: _substitute(getattr(node, f.name), lets)
            for f in dataclasses.fields(node) if f.init and f.name not in ("line", "column")})
    return node


def _canonical(edit):
    if isinstance(edit, (ast.Rotate, ast.Translate, ast.Place, ast.Speed)) and edit.amount is None:
        edit = dataclasses.replace(edit, amount=ast.NamedAmount("moderate"))
    if isinstance(edit, ast.Mirror) and edit.timing is None:
        edit = dataclasses.replace(edit, timing=ast.Throughout())
    return edit


def meaning(text: str, names=("motion_0",)):
    """(loaded, saved, sorted edit texts with moments inlined): what a program does."""
    program = parse(text, session_names=list(names))
    lets: dict[str, ast.Node] = {}
    for statement in program.statements:
        if isinstance(statement, ast.Let):
            lets[statement.name] = _substitute(statement.moment, lets)
    edits = sorted(_canonical(_substitute(e, lets)).to_text() for e in program.edits)
    return program.loaded, program.saved, tuple(edits)


def expected(body: str, load="motion_0", save="motion_1") -> str:
    return f"load {load}\n" + "\n".join(s.strip() for s in body.split(";")) + f"\nsave {save}\n"


KICK = "let kick = when right_ankle highest; "
PUNCH = "let punch = when right_wrist furthest_from_body; "
TOP = "let top = when pelvis highest; "
LAND = "let top = when pelvis highest; let land = when pelvis lowest after top; "
"""A jump's landing as the body settles into it (sinking, bending the knees)."""
TOUCHDOWN = "let top = when pelvis highest; let land = when left_ankle lands after top; "
"""A jump's landing as the moment a foot is back on the floor (anything else done on landing)."""

CASES = [
    # --- kick (30 fps, right leg)
    ("kick", "Kick higher", KICK + "translate right_ankle up at kick"),
    ("kick", "Can you get that kick higher?", KICK + "translate right_ankle up at kick"),
    ("kick", "kick a little higher", KICK + "translate right_ankle up slightly at kick"),
    ("kick", "kick way higher", KICK + "translate right_ankle up a_lot at kick"),
    ("kick", "Could you lift the kicking leg a bit higher?", KICK + "translate right_ankle up slightly at kick"),
    ("kick", "make the kick go way higher please", KICK + "translate right_ankle up a_lot at kick"),
    ("kick", "kick 10 cm higher", KICK + "translate right_ankle up by 10cm at kick"),
    ("kick", "lower your kick slightly", KICK + "translate right_ankle down slightly at kick"),
    ("kick", "kick further", KICK + "translate right_ankle forward at kick"),
    ("kick", "kick wider", KICK + "translate right_ankle outward at kick"),
    ("kick", "kick higher with your left leg", KICK + "translate left_ankle up at kick"),
    ("kick", "lift your right foot higher", KICK + "translate right_ankle up at kick"),
    ("kick", "Kick faster!", KICK + "speed faster from start to kick"),
    ("kick", "kick slower", KICK + "speed slower from start to kick"),
    ("kick", "speed up the kick a lot", KICK + "speed faster a_lot from start to kick"),
    ("kick", "slow down after you kick", KICK + "speed slower from kick + 5 to end"),
    ("kick", "three times as fast", "speed faster by 3x throughout"),
    ("kick", "slow the whole thing down", "speed slower throughout"),
    ("kick", "After you kick, guard your face with your hands.",
     KICK + "place left_wrist in_front_of head from kick + 5 to end; place right_wrist in_front_of head from kick + 5 to end"),
    ("kick", "keep your hands up by your face the whole time",  # by the face: close in front of it
     "place left_wrist in_front_of head slightly throughout; place right_wrist in_front_of head slightly throughout"),
    ("kick", "Get your right hand above your head at the end.", "place right_wrist above head at end"),
    ("kick", "put both hands on your head at the end", "place left_wrist on head at end; place right_wrist on head at end"),
    ("kick", "put your left hand on your hip", KICK + "place left_wrist on left_hip at kick"),
    ("kick", "touch the ground with your left hand at the end", "place left_wrist on ground at end"),
    ("kick", "raise your arms when you kick", KICK + "translate left_wrist up at kick; translate right_wrist up at kick"),
    ("kick", "while kicking, stretch your arms out to the sides",
     KICK + "rotate left_shoulder abduct at kick; rotate right_shoulder abduct at kick"),
    ("kick", "raise your left arm out to the side at frame 10", "rotate left_shoulder abduct at frame 10"),
    ("kick", "move your right hand forward from frame 5 to frame 15", "translate right_wrist forward from frame 5 to frame 15"),
    ("kick", "raise your right hand at the end and bend your left knee",
     "translate right_wrist up at end; rotate left_knee flex at end"),
    ("kick", "bend your left knee when you kick", KICK + "rotate left_knee flex at kick"),
    ("kick", "bend your knees at the start", "rotate left_knee flex at start; rotate right_knee flex at start"),
    ("kick", "straighten your arms the whole time", "rotate left_elbow extend a_lot throughout; rotate right_elbow extend a_lot throughout"),
    ("kick", "lean back when you kick", KICK + "lean backward at kick"),
    ("kick", "look down at the end", "turn head down at end"),
    ("kick", "point your right toes when you kick", KICK + "rotate right_ankle extend at kick"),
    ("kick", "keep your left foot planted", "fix left_ankle throughout"),
    ("kick", "your left foot should stay planted during the whole motion", "fix left_ankle throughout"),
    ("kick", "pause when you kick", KICK + "pause at kick for 30 frames"),
    ("kick", "hold the kick for two seconds", KICK + "pause at kick for 60 frames"),
    ("kick", "freeze for 10 frames at frame 20", "pause at frame 20 for 10 frames"),
    ("kick", "hold still for half a second at frame 10", "pause at frame 10 for 15 frames"),
    ("kick", "after the kick, drop your hands",
     KICK + "translate left_wrist down from kick + 5 to end; translate right_wrist down from kick + 5 to end"),
    ("kick", "do that with your left leg as well", "mirror left_leg throughout"),
    # --- punch (30 fps, right hand)
    ("punch", "punch further", PUNCH + "translate right_wrist forward at punch"),
    ("punch", "punch harder", PUNCH + "translate right_wrist forward at punch"),
    ("punch", "punch a lot further", PUNCH + "translate right_wrist forward a_lot at punch"),
    ("punch", "punch higher", PUNCH + "translate right_wrist up at punch"),
    ("punch", "Throw the punch higher", PUNCH + "translate right_wrist up at punch"),
    ("punch", "extend your punch further forward", PUNCH + "translate right_wrist forward at punch"),
    ("punch", "Before you punch, cover your face with your left hand.",
     PUNCH + "place left_wrist in_front_of head from punch - 20 to punch"),
    ("punch", "guard your face with your left hand the whole time", "place left_wrist in_front_of head throughout"),
    ("punch", "keep your left hand by your face", "place left_wrist in_front_of head slightly throughout"),
    ("punch", "move your left fist in front of your chin", "place left_wrist in_front_of head throughout"),
    ("punch", "put your left hand behind your back", PUNCH + "place left_wrist behind spine2 at punch"),
    ("punch", "raise your left elbow when you punch", PUNCH + "rotate left_shoulder abduct at punch"),
    ("punch", "straighten your right arm when you punch", PUNCH + "rotate right_elbow extend a_lot at punch"),
    ("punch", "raise your left knee as you punch", PUNCH + "rotate left_hip flex at punch"),
    ("punch", "bend your knees more the whole time", "rotate left_knee flex throughout; rotate right_knee flex throughout"),
    ("punch", "lean forward slightly when you punch", PUNCH + "lean forward slightly at punch"),
    ("punch", "before you punch, lean back a little", PUNCH + "lean backward slightly from punch - 20 to punch"),
    ("punch", "lift your left foot after you punch", PUNCH + "translate left_ankle up from punch + 5 to end"),
    ("punch", "punch faster", PUNCH + "speed faster from start to punch"),
    ("punch", "punch twice as fast", PUNCH + "speed faster by 2x from start to punch"),
    ("punch", "do the punch faster", PUNCH + "speed faster from start to punch"),
    ("punch", "do it at half speed", "speed slower by 2x throughout"),
    ("punch", "keep your right foot planted the whole time", "fix right_ankle throughout"),
    ("punch", "Do that punch with your left arm too.", "mirror left_arm throughout"),
    ("punch", "synchronise your arms", "mirror left_arm throughout"),
    # --- jump (60 fps, no side)
    ("jump", "jump higher", TOP + "translate pelvis up at top"),
    ("jump", "jump a lot higher", TOP + "translate pelvis up a_lot at top"),
    ("jump", "jump way higher", TOP + "translate pelvis up a_lot at top"),
    ("jump", "Bring your right knee to your chest at the top of the jump.",
     TOP + "rotate right_hip flex a_lot at top; rotate right_knee flex a_lot at top"),
    ("jump", "bring both knees to your chest at the top of the jump",
     TOP + "rotate left_hip flex a_lot at top; rotate left_knee flex a_lot at top; "
           "rotate right_hip flex a_lot at top; rotate right_knee flex a_lot at top"),
    ("jump", "tuck your knees at the top of the jump",
     TOP + "rotate left_hip flex a_lot at top; rotate left_knee flex a_lot at top; "
           "rotate right_hip flex a_lot at top; rotate right_knee flex a_lot at top"),
    ("jump", "As you jump, raise your arms out to the side.",
     TOP + "rotate left_shoulder abduct at top; rotate right_shoulder abduct at top"),
    ("jump", "raise your arms as you jump", TOP + "translate left_wrist up at top; translate right_wrist up at top"),
    ("jump", "spread your arms wide at the peak", TOP + "rotate left_shoulder abduct at top; rotate right_shoulder abduct at top"),
    ("jump", "raise your arms above your head in the air",
     TOP + "place left_wrist above head at top; place right_wrist above head at top"),
    ("jump", "spread your legs at the top of the jump", TOP + "rotate left_hip abduct at top; rotate right_hip abduct at top"),
    ("jump", "keep your arms by your side", "rotate left_shoulder adduct throughout; rotate right_shoulder adduct throughout"),
    ("jump", "touch your toes at the top of the jump",
     TOP + "place left_wrist on left_foot at top; place right_wrist on right_foot at top"),
    ("jump", "look up at the top of the jump", TOP + "turn head up at top"),
    ("jump", "bend your knees more when you land", LAND + "rotate left_knee flex at land; rotate right_knee flex at land"),
    ("jump", "land lower", LAND + "translate pelvis down at land"),
    ("jump", "after you land, raise your hands above your head",
     TOUCHDOWN + "place left_wrist above head from land + 10 to end; place right_wrist above head from land + 10 to end"),
    ("jump", "before you jump, bend your knees",
     TOP + "rotate left_knee flex from top - 40 to top; rotate right_knee flex from top - 40 to top"),
    ("jump", "put your hands on your hips the whole time",
     "place left_wrist on left_hip throughout; place right_wrist on right_hip throughout"),
    ("jump", "jump slower", TOP + "speed slower from start to top"),
    ("jump", "jump twice as fast", TOP + "speed faster by 2x from start to top"),
    ("jump", "pause in mid-air for a moment", TOP + "pause at top for 30 frames"),
    ("jump", "pause at the top of the jump for half a second", TOP + "pause at top for 30 frames"),
    # --- walk (30 fps, no side said)
    ("walk", "walk faster", "speed faster throughout"),
    ("walk", "walk a little quicker", "speed faster slightly throughout"),
    ("walk", "walk slower", "speed slower throughout"),
    ("walk", "walk in slow motion", "speed slower a_lot throughout"),
    ("walk", "walk twice as slow", "speed slower by 2x throughout"),
    ("walk", "Keep your left foot planted the whole time.", "fix left_ankle throughout"),
    ("walk", "keep your head still", "fix head throughout"),
    ("walk", "Get lower the whole time.", "translate pelvis down throughout"),
    ("walk", "crouch the whole time", "translate pelvis down throughout"),
    ("walk", "get lower in the second half", "translate pelvis down from middle to end"),
    ("walk", "Stop for a second at frame 30.", "pause at frame 30 for 30 frames"),
    ("walk", "stop for two seconds at the middle", "pause at middle for 60 frames"),
    ("walk", "raise your left hand at the end", "translate left_wrist up at end"),
    ("walk", "raise your right hand 20 cm at frame 10", "translate right_wrist up by 20cm at frame 10"),
    ("walk", "bend your right elbow by 45 degrees at the end", "rotate right_elbow flex by 45deg at end"),
    ("walk", "lift your right foot higher at frame 25", "translate right_ankle up at frame 25"),
    ("walk", "lift your knees higher", "rotate left_hip flex throughout; rotate right_hip flex throughout"),
    ("walk", "lean forward", "lean forward throughout"),
    ("walk", "lean forward a lot the whole time", "lean forward a_lot throughout"),
    ("walk", "bend forward slightly the whole time", "lean forward slightly throughout"),
    ("walk", "straighten your back", "rotate spine1 extend throughout"),
    ("walk", "look up the whole time", "turn head up throughout"),
    ("walk", "hold your arms out to the side", "rotate left_shoulder abduct throughout; rotate right_shoulder abduct throughout"),
    ("walk", "raise your hands above your head", "place left_wrist above head throughout; place right_wrist above head throughout"),
    ("walk", "keep your hands on your hips", "place left_wrist on left_hip throughout; place right_wrist on right_hip throughout"),
    ("walk", "keep your hands in front of your chest",
     "place left_wrist in_front_of spine3 throughout; place right_wrist in_front_of spine3 throughout"),
    ("walk", "put your right hand on your head", "place right_wrist on head throughout"),
    ("walk", "move your pelvis to the left at the middle", "translate pelvis left at middle"),
    ("walk", "synchronize your arms", "mirror left_arm throughout"),
    ("walk", "synchronise your legs for the first half", "mirror left_leg from start to middle"),
    ("walk", "do the same with your left arm", "mirror left_arm throughout"),
    # --- more phrasings
    ("kick", "Make the kick reach higher", KICK + "translate right_ankle up at kick"),
    ("kick", "raise both arms above your head when you kick",
     KICK + "place left_wrist above head at kick; place right_wrist above head at kick"),
    ("kick", "lower your arms after the kick",
     KICK + "translate left_wrist down from kick + 5 to end; translate right_wrist down from kick + 5 to end"),
    ("kick", "Put your left hand in front of your face during the kick", KICK + "place left_wrist in_front_of head at kick"),
    ("kick", "kick it 2x faster", KICK + "speed faster by 2x from start to kick"),
    ("kick", "bend your standing knee a bit when you kick", KICK + "rotate left_knee flex slightly at kick"),
    ("kick", "keep your right hand on your hip the whole time", "place right_wrist on right_hip throughout"),
    ("kick", "at frame 30, raise your left foot", "translate left_ankle up at frame 30"),
    ("punch", "punch with more reach", PUNCH + "translate right_wrist forward at punch"),
    ("punch", "drop your right shoulder when you punch", PUNCH + "rotate right_collar adduct at punch"),
    ("punch", "crouch slightly when you punch", PUNCH + "translate pelvis down slightly at punch"),
    ("punch", "pause briefly after the punch", PUNCH + "pause at punch + 5 for 15 frames"),
    ("jump", "raise your knees higher at the top of the jump", TOP + "rotate left_hip flex at top; rotate right_hip flex at top"),
    ("jump", "keep your arms straight the whole time", "rotate left_elbow extend throughout; rotate right_elbow extend throughout"),
    ("jump", "look down when you land", TOUCHDOWN + "turn head down at land"),
    ("walk", "put your arms out in front of you", "place left_wrist in_front_of spine3 throughout; place right_wrist in_front_of spine3 throughout"),
    ("walk", "walk with your hands above your head", "place left_wrist above head throughout; place right_wrist above head throughout"),
    ("walk", "stand up straighter", "rotate knees extend slightly throughout; lean backward slightly throughout"),
    ("walk", "hunch over a little", "lean forward slightly throughout"),
    ("walk", "swing your arms more", "scale arms throughout"),
    ("walk", "take bigger steps", "scale path throughout"),
    ("walk", "baby steps", "scale path by 0.4x throughout"),
    ("walk", "look over your left shoulder", "turn neck left throughout; turn head left throughout; turn spine3 left slightly throughout"),
    ("walk", "calmer", "scale body by 0.6x throughout"),
    ("walk", "more bounce", "scale pelvis throughout"),
    ("walk", "bend your knees as the left foot lands", "let lands_left = when left_ankle lands; rotate left_knee flex at lands_left; rotate right_knee flex at lands_left"),
    ("walk", "turn your head to the right in the last second", "turn head right from end - 1s to end"),
    ("kick", "kick higher and then guard your face", KICK + "translate right_ankle up at kick; place left_wrist in_front_of head from kick + 5 to end; place right_wrist in_front_of head from kick + 5 to end"),
    ("kick", "now kick with the left leg instead", "mirror body throughout"),
    ("kick", "mirror the whole motion", "mirror body throughout"),
    # feet by their role (the back foot from the motion's facts), spans that end at an event, and
    # clauses that only say what is wrong or what to leave
    ("punch", "his back foot slides around during the punch, pin it", PUNCH + "fix left_ankle from punch - 15 to punch + 15"),
    ("jump", "keep the right foot flat on the floor until take-off",
     TOP + "let takeoff = when left_ankle lifts before top; fix right_ankle from start to takeoff"),
    ("kick", "glue the standing foot down till the kick is done",
     KICK + "let kick_done = when right_ankle lands after kick; fix left_ankle from start to kick_done"),
    ("walk", "make the left arm copy what the right arm does", "mirror left_arm throughout"),
    ("walk", "bigger arm swing, double it", "scale arms by 2x throughout"),
    ("kick", "he is too stiff, lean forward a bit", "lean forward slightly throughout"),
    ("punch", "aim the punch higher - chest height, not the belly", PUNCH + "translate right_wrist up at punch"),
    ("walk", "leave the second half alone, first half faster", "speed faster from start to middle"),
    ("kick", "that kick needs to be higher, and faster",  # a request about "that kick", not a complaint to skip; the kick faster
     KICK + "translate right_ankle up at kick; speed faster from start to kick"),
    # ordinals and shorthand as typed, pronouns that mean the part an earlier clause named, spans to
    # the end, similes and "but don't ..." clauses that say why or what to leave
    ("walk", "Mirror the whole walk.", "mirror body throughout"),
    ("walk", "she should barely get anywhere, almost marching on the spot", "scale path by 0.25x throughout"),
    ("walk", "lft foot needs more clearance on the swing, its scraping",
     "let swing_left = when left_ankle highest; translate left_ankle up at swing_left"),
    ("punch", "the left arm is flailing around, tone it down", "scale left_arm by 0.6x throughout"),
    ("punch", "punch should land higher", PUNCH + "translate right_wrist up at punch"),
    ("punch", "step in deeper w/ the punch, eat up more ground", "scale path throughout"),
    ("kick", "snap the kick out quicker but dont rush the landing", KICK + "speed faster from start to kick"),
    ("walk", "once the left foot comes down, pin it there for the rest of the walk",
     "let lands_left = when left_ankle lands; fix left_ankle from lands_left to end"),
    ("walk", "on the right foot's push-off drive the other knee up", "let push = when right_ankle lifts; rotate left_hip flex at push"),
    ("walk", "quick glance back over the right shoulder mid-walk, like someone's chasing him",
     "turn head right at middle; turn neck right at middle"),  # a glance: the head alone
    ("walk", "when the right arm goes up, really straighten it out, it looks limp",
     "let raised = when right_wrist highest; rotate right_elbow extend a_lot at raised"),
    ("walk", "finish w/ the left foot tucked in behind the right", "place left_ankle behind right_ankle at end"),
    ("walk", "first half feels rushed, give it more time, the ending's fine as is", "speed slower from start to middle"),
    ("punch", "hunch him over more, he's exhausted by this point", "lean forward throughout"),
    ("walk", "tilt the upper body over to her right a bit, like she's carrying something heavy on the left",
     "lean right slightly throughout"),
    ("kick", "head's popping up too much on the wind-up, tuck the chin a touch", KICK + "turn head down slightly from start to kick"),
    ("walk", "get the walk going the other way", "mirror body throughout"),
    # arms over the head by the shoulder, "up by his ear", the last second, "copy ... onto", sinking
    # with the feet left to stay planted, the kick itself
    ("jump", "right as he leaves the ground, fling the right arm up over his head",
     TOP + "let takeoff = when left_ankle lifts before top; rotate right_shoulder flex a_lot at takeoff; place right_wrist above head at takeoff"),
    ("jump", "Throw both arms straight up at the top of the jump.",
     TOP + "rotate left_shoulder flex a_lot at top; rotate right_shoulder flex a_lot at top"),
    ("walk", "hold his left hand up by his ear the whole walk", "place left_wrist beside head slightly throughout"),
    ("walk", "the last second drags. tighten it up, the rest is fine", "speed faster from end - 1s to end"),
    ("walk", "Copy the right arm's movement onto the left arm for the whole walk.", "mirror left_arm throughout"),
    ("walk", "his weight's riding too high - sink him into his legs a touch more on every step, feet stay glued where they are",
     "translate pelvis down slightly throughout"),
    ("kick", "Kick higher, and slow the kick itself down a little.",
     KICK + "let lift = when right_ankle lifts; let done = when right_ankle lands after kick; "
            "translate right_ankle up at kick; speed slower slightly from lift to done"),
    ("jump", "Hold him at the top of the jump for half a second.", TOP + "pause at top for 30 frames"),
    ("jump", "Hold at the top of the jump for a quarter of a second, and have him look up while he's up there.",
     TOP + "pause at top for 15 frames; turn head up at top"),
    ("jump", "Make the jump go twice as far.", "scale path by 2x throughout"),
    ("walk", "Have him cover less distance in the walk, maybe 70 percent.", "scale path by 0.7x throughout"),
    ("punch", "Get him lower, more crouched, through the whole thing.", "translate pelvis down throughout"),
    ("kick", "the kick reads tiny on camera - exaggerate the kicking leg a lot, but the other foot stays where it is",
     "scale right_leg a_lot throughout"),
    ("punch", "Lock his right foot to the floor from when it lands after the punch until the end.",
     PUNCH + "let plant = when right_ankle lands after punch; fix right_ankle from plant to end"),
    ("walk", "while he's up on the left foot, chin up", "turn head up slightly while left_ankle planted"),
    ("walk", "knees are locked, soften em up - both of em, the whole walk",
     "rotate left_knee flex slightly throughout; rotate right_knee flex slightly throughout"),
    ("walk", "Have the right foot touch the floor at the middle.", "place right_ankle on ground at middle"),
    ("walk", "while he's standing on the left leg, sink into that knee a touch more", "rotate left_knee flex slightly while left_ankle planted"),
    ("kick", "kick's fine but the left arm is flapping around way too much, calm just that arm down", "scale left_arm by 0.4x throughout"),
    ("walk", "once the left foot's down, have him rest his left hand on top of his head til the end",
     "let plant = when left_ankle lands; place left_wrist above head by 5cm from plant to end"),
    ("punch", "Don't let the right foot move for the first second.", "fix right_ankle from start to start + 1s"),
    # the k-th step: the walk opens on the right foot's stance (step 1); the left foot's landing starts step 2
    ("walk", "slow down just the second step", "let plant = when left_ankle lands; speed slower from plant to end"),
    ("walk", "on the second step he should only go half as far", "let plant = when left_ankle lands; scale path by 0.5x from plant to end"),
    ("walk", "only the second step should be longer, the first one's fine as is", "let plant = when left_ankle lands; scale path from plant to end"),
    ("walk", "on the first step the swing foot barely clears the floor, lift it higher as it comes through",
     "let swing = when left_ankle highest; translate left_ankle up at swing"),
    ("jump", "Make the whole jump faster.", "speed faster throughout"),
    ("punch", "let the punch land and hang there a beat", PUNCH + "pause at punch for 15 frames"),  # the time another clause names
    ("punch", "every time the right foot comes down he should dip a little",  # one edit per landing the facts know
     "let a = when right_ankle lands; let b = when right_ankle lands after a; translate pelvis down slightly at a; translate pelvis down slightly at b"),
    ("kick", "Make the kick bigger.", "scale right_leg throughout"),
    ("walk", "speed the walk up a bit and make the arms go bigger, legs can stay like they are",
     "speed faster slightly throughout; scale arms throughout"),
    ("walk", "keep the right foot down the whole clip", "fix right_ankle throughout"),
    ("jump", "both feet should stay locked where they start until he actually leaves the ground",
     "let top = when pelvis highest; let off = when left_ankle lifts before top; fix left_ankle from start to off; fix right_ankle from start to off"),
    ("jump", "sit deeper into the crouch before take-off",  # the crouch: the body's lowest before the top
     "let top = when pelvis highest; let c = when pelvis lowest before top; translate pelvis down at c"),
    ("jump", "on the landing he should slap his hands down onto his knees",  # the landing: the touchdown
     "let top = when pelvis highest; let l = when left_ankle lands after top; place left_wrist on left_knee at l; place right_wrist on right_knee at l"),
    ("jump", "sink lower when he lands",  # sinking into a landing: its low point, after the touchdown
     "let top = when pelvis highest; let l = when pelvis lowest after top; translate pelvis down at l"),
    ("walk", "Raise his left arm out to the side, about shoulder height, around the middle of the walk.", "rotate left_shoulder abduct at middle"),
    ("punch", "the other hand, the one that isn't punching, is just kinda hanging there. bring it up by his chin for the punch",
     PUNCH + "place left_wrist in_front_of head slightly at punch"),  # "by his chin" says where the hand goes, not what moves
    ("kick", "while the foot's off the floor in the kick, the off arm should copy the arm on the kicking side",
     "let a = when right_ankle lifts; let b = when right_ankle lands after a; mirror left_arm from a to b"),
    ("jump", "from takeoff on, the left arm should just match what the right one's doing",
     "let top = when pelvis highest; let off = when left_ankle lifts before top; mirror left_arm from off to end"),
    ("walk", "swap the arms around: left arm does the right's swing and the right does the left's. legs stay",
     "mirror left_arm throughout; mirror right_arm throughout"),
    ("punch", "slow down the punches",  # from just before the first to just after the last, whichever wrist leads
     "let a = when left_wrist furthest_from_body; let b = when right_wrist furthest_from_body; speed slower from a - 0.15s to b + 0.15s"),
    ("kick", "the windup is sluggish - snap into the kick quicker but leave the recovery alone", KICK + "speed faster from start to kick"),
    ("walk", "while the right foot's on the ground lean him forward a bit, then straighten back up", "lean forward slightly while right_ankle planted"),
    ("punch", "right as his left foot touches back down, snap his head to the left", "let a = when left_ankle lands; turn head left at a"),
    ("kick", "make it a left-leg kick", "mirror body throughout"),
    ("walk", "swap it so he steps off on the other foot", "mirror body throughout"),
    ("jump", "jump 2x as far", "scale path by 2x throughout"),
    ("jump", "don't let his feet leave the ground, keep em stuck", "fix left_ankle throughout; fix right_ankle throughout"),
    ("walk", "last second should be in slo-mo, roughly half speed", "speed slower by 2x from end - 1s to end"),  # one retime, the exact amount
    ("walk", "his left arm should just do whatever the right one's doing, mirror image", "mirror left_arm throughout"),
    ("walk", "raise his rigth hand at the end", "translate right_wrist up at end"),
    ("punch", "punch needs more snap - the arm going out is floaty. dont touch the walk after it though", PUNCH + "speed faster from start to punch"),
    ("punch", "Bend the right elbow more on the punch, I want it to read more like a hook.", PUNCH + "rotate right_elbow flex at punch"),
    ("punch", "At the end, bring his left hand over to touch his right shoulder.", "place left_wrist on right_shoulder at end"),
    ("kick", "he drifts too far forward, keep him closer to where he started", "scale path by 0.6x throughout"),
    ("kick", "sink deeper into the stance before he goes for the kick", KICK + "translate pelvis down from kick - 20 to kick"),
    ("kick", "same kick, but have him do it off the other leg", "mirror body throughout"),
    ("jump", "the wind-up drags. speed up everything before he leaves the ground but don't touch the air time",
     "let top = when pelvis highest; let off = when left_ankle lifts before top; speed faster from start to off"),
    ("kick", "pull the L hand in tighter to the chest when he kicks", KICK + "place left_wrist on spine3 at kick"),  # L for left
    ("walk", "her right arm ends all bent, straigthen that elbow out at the end", "rotate right_elbow extend a_lot at end"),
    ("walk", "lean him left a bit n raise the right hand at the end", "lean left slightly at end; translate right_wrist up at end"),
    ("jump", "arms shoot straight up on take-off",
     "let top = when pelvis highest; let off = when left_ankle lifts before top; place left_wrist above head at off; place right_wrist above head at off"),
    ("punch", "on his second step with the right, drop the hips a bit",  # that foot's own second landing
     "let a = when right_ankle lands; let b = when right_ankle lands after a; translate pelvis down slightly at b"),
    ("punch", "on the first step bend the trailing knee",  # the punch opens on both feet: its first step is the right foot's landing
     "let plant = when right_ankle lands; rotate left_knee flex at plant"),
    # a complaint says the other way
    ("kick", "the recoil is too fast", KICK + "speed slower from kick to end"),
    ("walk", "the walk is too fast", "speed slower throughout"),
    ("punch", "the wind-up is sluggish", PUNCH + "speed faster from start to punch"),
    ("walk", "he leans too far forward", "lean backward throughout"),
    ("walk", "the left hand is too high at the end", "translate left_wrist down at end"),
    ("walk", "the knees are too bent", "rotate left_knee extend throughout; rotate right_knee extend throughout"),
    ("walk", "the stride is too long", "scale path by 0.6x throughout"),
    ("walk", "his head bobs too much", "scale pelvis by 0.4x throughout"),
    ("punch", "the jab's too low, raise the right hand", PUNCH + "translate right_wrist up at punch"),
    # one request said twice is one edit; the acting limb is posed at its action
    ("kick", "the kick needs more snap, make it quicker", KICK + "speed faster from start to kick"),
    ("kick", "get the kicking foot up to head height", KICK + "translate right_ankle up a_lot at kick"),
    ("kick", "kick higher, up to head height", KICK + "translate right_ankle up a_lot at kick"),
    ("kick", "the kicking leg should be straighter", KICK + "rotate right_knee extend at kick"),
    ("punch", "lock out the punching arm", PUNCH + "rotate right_elbow extend a_lot at punch"),
    ("kick", "kick with the left instead", "mirror body throughout"),
    ("jump", "he doesn't get enough air", TOP + "translate pelvis up at top"),
    ("jump", "reach for the sky at the top", TOP + "place left_wrist above head at top; place right_wrist above head at top"),
    ("jump", "he lands too hard", LAND + "rotate left_knee flex at land; rotate right_knee flex at land"),
    ("walk", "his arms are further out to the side", "rotate left_shoulder abduct throughout; rotate right_shoulder abduct throughout"),
    # the nearest pose the skeleton has, and the times of a foot
    ("walk", "put his hands in his pockets", "place left_wrist on left_hip throughout; place right_wrist on right_hip throughout"),
    ("walk", "walk with his arms crossed", "place left_wrist in_front_of right_shoulder slightly throughout; place right_wrist in_front_of left_shoulder slightly throughout"),
    ("walk", "cross your arms at the end", "place left_wrist in_front_of right_shoulder slightly at end; place right_wrist in_front_of left_shoulder slightly at end"),
    ("walk", "shade his eyes with his right hand", "place right_wrist in_front_of head throughout"),
    ("walk", "scratch his head with the left hand at the end", "place left_wrist on head at end"),
    ("walk", "put the right hand on his heart at the end", "place right_wrist on spine3 at end"),
    ("walk", "keep his eyes on the ground", "turn head down throughout"),
    ("walk", "turn his whole upper body to the left", "turn spine2 left throughout; turn spine3 left throughout"),
    ("walk", "when the left heel strikes, turn the head right", "let l = when left_ankle lands; turn head right at l"),
    ("walk", "just before the left foot lands, raise the left knee", "let l = when left_ankle lands; rotate left_hip flex at l - 0.2s"),
    ("walk", "at the halfway point, raise the right hand", "translate right_wrist up at middle"),
    ("walk", "dip the hips at the end", "translate pelvis down at end"),
    ("walk", "while the left foot is on the ground, keep the left arm still", "fix left_wrist while left_ankle planted"),
    ("walk", "speed up the end", "speed faster from end - 1s to end"),
    ("walk", "lean forward a bit for the whole walk, like he's walking into the wind", "lean forward slightly throughout"),  # a simile's wind is why
    ("walk", "slow down the middle of the walk", "speed slower from middle - 15 to middle + 15"),  # half a second each side at 30 fps
    ("walk", "keep the legs straighter during the walk", "rotate left_knee extend throughout; rotate right_knee extend throughout"),
    ("jump", "more height on the jump", TOP + "translate pelvis up at top"),
    ("kick", "more height on the kick", KICK + "translate right_ankle up at kick"),
    ("kick", "do the kick to the other side", "mirror body throughout"),
    ("walk", "keep the head tucked", "turn head down throughout"),
    ("walk", "raise the left shoudler a bit", "rotate left_collar abduct slightly throughout"),  # two letters swapped
    ("walk", "left hand gaurds the face the whole time", "place left_wrist in_front_of head throughout"),
    ("walk", "keep the head up while walking", "turn head up throughout"),
    ("walk", "shorter, quicker steps", "scale path by 0.6x throughout; speed faster throughout"),
    ("walk", "walk in place", "scale path by 0.25x throughout"),
    ("walk", "tone everything down by half", "scale body by 0.5x throughout"),
    ("walk", "he's too bouncy", "scale pelvis by 0.6x throughout"),
    # after the masked half's one blind run
    ("walk", "the right knee should come up higher on the swing", "let d = when right_knee highest; rotate right_hip flex at d"),  # its highest, on whichever swing
    ("walk", "the left arm goes up too high on the big reach, bring it down some", "let r = when left_wrist highest; translate left_wrist down at r"),
    ("walk", "keep his right hand glued to his chest the whole walk", "place right_wrist on spine3 throughout"),
    ("jump", "stretch the airtime out, ~1.5x",
     "let top = when pelvis highest; let off = when left_ankle lifts before top; let land = when left_ankle lands after top; speed slower by 1.5x from off to land"),
    ("walk", "make him hunch over", "lean forward a_lot throughout"),
    ("jump", "jump higher and hang at the top for a moment", TOP + "translate pelvis up at top; pause at top for 30 frames"),
    ("kick", "make the kick faster and higher", KICK + "speed faster from start to kick; translate right_ankle up at kick"),
    ("kick", "kick looks weak, his chamber's too low. knee needs to come up higher before he fires it", KICK + "rotate right_hip flex from kick - 20 to kick"),
    ("walk", "arms are flailing all over the place, rein them in", "scale arms by 0.6x throughout"),
    ("punch", "he steps in way too far, cut the step roughly in half", "scale path by 0.5x throughout"),
    # after the unread half's one blind run
    ("walk", "make the arm movement bigger in the second half", "scale arms from middle to end"),
    ("walk", "arms r way too busy, calm both of em down a lot", "scale arms by 0.4x throughout"),
    ("jump", "hold the top of the jump for half a second", TOP + "pause at top for 30 frames"),  # 60 fps
    ("walk", "make the walk take twice as long", "speed slower by 2x throughout"),
    ("jump", "put his hands on his hips while he's in the air",
     "let top = when pelvis highest; let off = when left_ankle lifts before top; let land = when left_ankle lands after top; "
     "place left_wrist on left_hip from off to land; place right_wrist on right_hip from off to land"),
    ("punch", "keep the left hand up in front of his face the whole time, like a guard", "place left_wrist in_front_of head throughout"),
    ("walk", "end pose is stiff n too upright, let him settle into a slouch, just a hair", "lean forward slightly at end"),
    ("walk", "slow the first half second down", "speed slower from start to start + 0.5s"),
    ("kick", "his left foot slides around after the kick. keep it planted from when it lands to the end",
     KICK + "let l = when left_ankle lands; fix left_ankle from l to end"),
    ("punch", "keep the left hand up by his face the whole time & extend the cross a bit more",
     PUNCH + "place left_wrist in_front_of head slightly throughout; translate right_wrist forward slightly at punch"),
    ("walk", "copy the right leg onto the left", "mirror left_leg throughout"),
    ("kick", "kick higher but keep the hands where they are", KICK + "translate right_ankle up at kick"),
    # after the untold half's one blind run
    ("walk", "on the L heel strike drop the hips a couple cm", "let l = when left_ankle lands; translate pelvis down by 2cm at l"),
    ("punch", "2nd time the right foot plants, fire the left hand out forward",
     "let a = when right_ankle lands; let b = when right_ankle lands after a; translate left_wrist forward at b"),
    ("punch", "on the right foot's 2nd push-off, swing the left arm up high",
     "let a = when right_ankle lifts; let b = when right_ankle lifts after a; translate left_wrist up at b"),
    ("walk", "left arm's swing looks off, just copy the right arm over to it", "mirror left_arm throughout"),
    ("walk", "R arm swing needs to be WAY bigger, left's fine", "scale right_arm a_lot throughout"),
    ("walk", "he's staring at the floor the whole time, chin up a touch", "turn head up slightly throughout"),
    ("walk", "2nd half he should be slumping to his left, like he's exhausted", "lean left from middle to end"),
    ("walk", "everything after the L foot's first plant drags, tighten it up ~30%, leave whats before it alone",
     "let l = when left_ankle lands; speed faster by 1.3x from l to end"),
    ("walk", "head's bobbing around in the last second, hold it steady", "fix head from end - 1s to end"),
    ("walk", "hips wander too much in the first second, keep the pelvis put", "fix pelvis from start to start + 1s"),
    ("kick", "arms flailing on the kick, tuck em in tight", KICK + "place left_wrist towards left_hip at kick; place right_wrist towards right_hip at kick"),
    ("kick", "As the right foot comes back down after the kick, bend both knees.",
     KICK + "let l = when right_ankle lands after kick; rotate left_knee flex at l; rotate right_knee flex at l"),
    ("kick", "make it a double kick, left leg does exactly what the right does", "mirror left_leg throughout"),
    ("kick", "Make the kick itself twice as slow, from when the right foot leaves the floor to full height.",
     KICK + "let off = when right_ankle lifts; let done = when right_ankle lands after kick; speed slower by 2x from off to done"),
    ("kick", "once the left foot hits the ground it should stay down till the end, no push off",
     "let l = when left_ankle lands; fix left_ankle from l to end"),
    ("jump", "too much hip bounce on the landing, dial it back by about half", TOUCHDOWN + "scale pelvis by 0.5x from land to land + 60"),
    ("jump", "slo-mo the airborne bit, half speed, takeoff n landing stay normal",
     "let top = when pelvis highest; let off = when left_ankle lifts before top; let land = when left_ankle lands after top; "
     "speed slower by 2x from off to land"),
    ("jump", "deeper crouch before takeoff, and hold the landing for like half a sec",
     TOUCHDOWN + "let off = when left_ankle lifts before top; translate pelvis down from start to off; pause at land for 30 frames"),
    ("punch", "guard!! left glove stays up by his face the whole combo, he keeps dropping it", "place left_wrist beside head slightly throughout"),
    ("punch", "fire the L fist 2 inches higher", PUNCH + "translate left_wrist up by 5.08cm at punch"),
    # after the other halves' silent misses, this session
    ("kick", "keep his left foot on the floor the whole time", "fix left_ankle throughout"),
    ("walk", "keep the right foot on the floor the whole time", "fix right_ankle throughout"),  # planted at frame 0
    ("kick", "at full extension the kicking leg still looks kinda bent - can we straighten that out", KICK + "rotate right_knee extend a_lot at kick"),
    ("walk", "give him a little hesitation when the left foot touches down, like he's second guessing - a beat, maybe a third of a second",
     "let l = when left_ankle lands; pause at l for 10 frames"),
    ("jump", "once he's off the ground and until he touches back down, really tuck the knees",
     TOP + "let off = when left_ankle lifts before top; let land = when left_ankle lands after top; rotate left_hip flex a_lot from off to land - 0.1s; "
           "rotate left_knee flex a_lot from off to land - 0.1s; rotate right_hip flex a_lot from off to land - 0.1s; rotate right_knee flex a_lot from off to land - 0.1s"),
    ("punch", "the moment the right foot plants after the punch, let the guard hand drop down by his side",
     PUNCH + "let l = when right_ankle lands after punch; translate left_wrist down at l"),
    ("kick", "eyes on the target - chin up at the peak of the kick", KICK + "turn head up slightly at kick"),
    ("kick", "anticipation drags. tighten everything before the kick by like 30%, leave the rest", KICK + "speed faster by 1.3x from start to kick"),
    ("walk", "keep his right foot planted until halfway through", "fix right_ankle from start to middle"),
    ("walk", "both hands up by the face at the end, boxer's guard",
     "place left_wrist in_front_of head slightly at end; place right_wrist in_front_of head slightly at end"),
    ("walk", "slow the first half second down & have her looking right while she does it",
     "speed slower from start to start + 0.5s; turn head right from start to start + 0.5s"),
    # after the unsaid half's one blind run
    ("walk", "his left hand flaps way out from his side when he walks. tuck it in", "translate left_wrist inward throughout"),
    ("walk", "pump the arms AND the legs harder", "scale arms throughout; scale legs throughout"),
    ("walk", "left arm's kinda dead, give it way more swing", "scale left_arm a_lot throughout"),
    ("walk", "arms r flailing all over when he walks, less swing pls. legs are fine", "scale arms by 0.6x throughout"),
    ("walk", "walks like a robot, way too upright. hunch him over a bit", "lean forward slightly throughout"),
    ("punch", "the punch is sooo slow, snap it out", PUNCH + "speed faster from start to punch"),
    ("punch", "b4 the punch lands he needs to cover up his face w the other hand", PUNCH + "place left_wrist in_front_of head from punch - 20 to punch"),
    ("punch", "he's gotta lean into that punch way more, he's all arm rn", PUNCH + "lean forward a_lot at punch"),
    ("kick", "the plant foot (the one he ISN'T kicking with) keeps coming off the floor during the kick, pin it",
     KICK + "fix left_ankle from kick - 15 to kick + 15"),
    ("kick", "kick's too slow AND too low, fix both", KICK + "speed faster from start to kick; translate right_ankle up at kick"),
    ("kick", "bro the kick is like knee height, get that foot up waaay higher", KICK + "translate right_ankle up a_lot at kick"),
    ("kick", "can we get a lil pause right before the kick, like he's winding up", KICK + "pause at kick - 6 for 15 frames"),
    ("walk", "sink him lower the whole walk, and pick up the pace in the second half like he just remembered he's late",
     "translate pelvis down throughout; speed faster from middle to end"),
    ("walk", "keep the left foot on the floor the whole time", "place left_ankle on ground throughout"),  # in the air at frame 0
    ("walk", "neither foot should slide, keep em both planted the whole time", "fix left_ankle throughout; fix right_ankle throughout"),
    ("walk", "He's still hunched over at the end. Have him stand up straighter.", "lean backward slightly at end"),  # out of a hunch: the back, not the knees
    ("walk", "left arm swing looks limp, crank up the elbow bend on that side", "rotate left_elbow flex throughout"),
    ("walk", "legs do way too much in the 2nd half, shrink that down", "scale legs by 0.4x from middle to end"),
    ("walk", "she wanders off sideways too much, halve the drift", "scale path by 0.5x throughout"),
    ("jump", "tuck reads too quick, give him a few more frames of hang time up top", TOP + "pause at top for 9 frames"),
    ("jump", "speed the whole get-up up 1.5x, and he ends with his hands on his hips",
     "speed faster by 1.5x throughout; place left_wrist on left_hip at end; place right_wrist on right_hip at end"),
    ("jump", "Crouch lower before the jump and throw the arms up over the head at the top.",
     TOP + "let off = when left_ankle lifts before top; translate pelvis down from start to off; place left_wrist above head at top; place right_wrist above head at top"),
    # contact times said another way, a foot's own pronoun, the first seconds, a kick's top and its whole
    ("walk", "pin the right foot to the floor while it's down", "fix right_ankle while right_ankle planted"),
    ("walk", "the left foot is the pivot, it shouldn't slide at all while it's on the floor", "fix left_ankle while left_ankle planted"),
    ("walk", "slow the first 2 seconds down", "speed slower from start to start + 2s"),
    ("punch", "hold still when the right foot lands for the second time",
     "let lands_right = when right_ankle lands; let lands_right_2 = when right_ankle lands after lands_right; pause at lands_right_2 for 30 frames"),
    ("walk", "give it a tiny beat when the left foot hits the floor", "let lands_left = when left_ankle lands; pause at lands_left for 15 frames"),
    ("jump", "by the time her right foot comes down, both hands on her hips",
     "let lands_right = when right_ankle lands; place left_wrist on left_hip at lands_right; place right_wrist on right_hip at lands_right"),
    ("jump", "just before his left foot leaves the ground, drop the hips a bit",
     "let lifts_left = when left_ankle lifts; translate pelvis down slightly at lifts_left - 0.1s"),
    ("jump", "widen the stance once he's down", TOUCHDOWN + "translate left_ankle outward from land to end; translate right_ankle outward from land to end"),
    ("jump", "look up at the top and slow down the landing", TOP + "let land = when left_ankle lands after top; turn head up at top; speed slower from land to end"),
    ("kick", "everything after the kick peaks should be quicker", KICK + "speed faster from kick to end"),
    ("kick", "hold at the top for half a second, then rush the rest", KICK + "pause at kick for 15 frames; speed faster from kick + 5 to end"),
    ("kick", "keep both hands up by his face for the whole kick",
     "place left_wrist in_front_of head slightly throughout; place right_wrist in_front_of head slightly throughout"),
    ("kick", "he should be peering over his left shoulder as the foot comes up",
     KICK + "turn neck left at kick; turn head left at kick; turn spine3 left slightly at kick"),
    ("kick", "he travels too much on the kick, cut the steps down by a third", "scale path by 0.67x throughout"),
    # complaints of flailing or puny movement, then what to do about it; a limb copying the other
    ("punch", "his right arm is flapping around like crazy, tone it down", "scale right_arm by 0.6x throughout"),
    ("walk", "she's waving her arms around, chill the arms out", "scale arms by 0.6x throughout"),
    ("jump", "the arm swing before takeoff is weak, pump it up",
     TOP + "let takeoff = when left_ankle lifts before top; scale arms a_lot from start to takeoff"),
    ("walk", "the left arm looks wrong, have it do whatever the right arm is doing", "mirror left_arm throughout"),
    ("walk", "make the left leg mimic the right one's steps", "mirror left_leg throughout"),
    ("walk", "pump teh arms, she's hardly using them", "scale arms throughout"),
    ("walk", "swing the arms more, and have her staring at her feet by the end", "scale arms throughout; turn head down at end"),
    # every stance of a foot that is locked while it is down; a skid, a look not done, a landing again, half a sec
    ("punch", "the right foot skids, lock it while it's down",
     "fix right_ankle while right_ankle planted; fix right_ankle while right_ankle planted after frame 28; "
     "fix right_ankle while right_ankle planted after frame 49"),
    ("kick", "he's not watching the kick. turn his head to the left as the leg comes up",
     KICK + "turn head left at kick"),
    ("kick", "when the kicking foot lands again, freeze for half a sec",
     KICK + "let lands_right_after_kick = when right_ankle lands after kick; pause at lands_right_after_kick for 15 frames"),
    # a time said twice or with a parenthesis; the moment a foot touches down; from touchdown on; the rest left alone
    ("jump", "at landing (when the left foot comes down) throw both arms up",
     TOUCHDOWN + "place left_wrist above head at land; place right_wrist above head at land"),
    ("walk", "pause for a moment the instant the left foot touches down", "let lands_left = when left_ankle lands; pause at lands_left for 15 frames"),
    ("jump", "from touchdown on, bend the knees more", TOUCHDOWN + "rotate left_knee flex from land to end; rotate right_knee flex from land to end"),
    ("kick", "after the kick keep the right foot planted until the end", KICK + "fix right_ankle from kick + 5 to end"),
    ("walk", "the first second in slow motion, the rest stays at normal speed", "speed slower a_lot from start to start + 1s"),
    ("punch", "when it's fully extended push the fist further out", PUNCH + "translate right_wrist forward at punch"),
    # a foot that should not slide, a limb that does what the other does, the other foot first
    ("walk", "stop the right foot slipping while it's on the floor", "fix right_ankle while right_ankle planted"),
    ("walk", "make the right arm move exactly like the left arm does", "mirror right_arm throughout"),
    ("punch", "his right arm just dangles there, have it copy what the left one does", "mirror right_arm throughout"),
    ("walk", "flip it so he steps off with the other foot", "mirror body throughout"),
    # travel, gaze, weight, size, by words not yet known
    ("punch", "he lunges way too far forward, keep him closer to where he started", "scale path by 0.6x throughout"),
    ("walk", "have him eat up about twice the ground", "scale path by 2x throughout"),
    ("walk", "she drifts too much, cut the drift in half", "scale path by 0.5x throughout"),
    ("walk", "eyes on the ceiling at the end", "turn head up at end"),
    ("punch", "tilt the upper body into the punch", PUNCH + "lean forward at punch"),
    ("walk", "the right arm hardly swings, make it swing twice as much", "scale right_arm by 2x throughout"),
    ("walk", "arms held out wide the whole time", "translate left_wrist outward a_lot throughout; translate right_wrist outward a_lot throughout"),
    ("punch", "get em both up by his chin", PUNCH + "place left_wrist in_front_of head at punch; place right_wrist in_front_of head at punch"),
    # the whole of the action, the arm that is not acting, a part frozen for a while, a glance, one arm to the sky
    ("kick", "keep the left foot down for the entire kick", "fix left_ankle throughout"),
    ("punch", "bend the elbow of the arm that isn't punching when he hits", PUNCH + "rotate left_elbow flex at punch"),
    ("punch", "the elbow on the left arm is too straight at the punch, bend it", PUNCH + "rotate left_elbow flex at punch"),
    ("kick", "freeze the kicking foot at the top for half a second", KICK + "fix right_ankle from kick to kick + 0.5s"),
    ("kick", "hold the right foot in place at the top of the kick for a second", KICK + "fix right_ankle from kick to kick + 1s"),
    ("kick", "don't let the foot drop so fast: hold it where it is at the top of the kick for 10 frames", KICK + "fix right_ankle from kick to kick + 10"),
    ("walk", "at the end he glances over his left shoulder", "turn neck left at end; turn head left at end"),
    ("jump", "at the top the left arm reaches for the sky", TOP + "place left_wrist above head at top"),
    # a foot's flight as a range, size of one leg, toning the movement down, a copy of the other arm, the other foot kicking
    ("kick", "slow it down from when the right foot leaves the floor until it lands again",
     "let lifts_right = when right_ankle lifts; let back = when right_ankle lands after lifts_right; speed slower from lifts_right to back"),
    ("walk", "make the left leg's movement bigger", "scale left_leg throughout"),
    ("walk", "tone the movement down", "scale body by 0.6x throughout"),
    ("walk", "have the left arm do whatever the right one's doing", "mirror left_arm throughout"),
    ("kick", "flip it so the other leg does the kicking", "mirror body throughout"),
    # a foot that squirms while it should be down, a punch left out there, an arm that is dead weight
    ("walk", "the left foot wiggles while it's supposed to be planted, lock it", "fix left_ankle while left_ankle planted"),
    ("punch", "let the punch hang there for half a second before he pulls it back", PUNCH + "pause at punch for 15 frames"),
    ("walk", "the left arm is dead weight, swing it more", "scale left_arm throughout"),
    # a time said in a parenthesis, a hip named with its side after it, scratching the head, eyeing the landing, a complaint's own time
    ("walk", "once he's done walking (last second or so), put his left hand on his hip, left side", "place left_wrist on left_hip from end - 1s to end"),
    ("walk", "have him scratch his head at the end, w/ the hand on his right side", "place right_wrist on head at end"),
    ("jump", "coming down he oughta be eyeing the floor, chin tucked", TOP + "let land = when left_ankle lands after top; turn head down from top to land"),
    ("walk", "he stops way too quick at the end. i mean once his left foot is planted, slower", "let lands_left = when left_ankle lands; speed slower from lands_left to end"),
    ("walk", "tone every bit of the movement down, smaller overall, same speed", "scale body by 0.6x throughout"),
    # what a clause says is wrong is never made more of; "pull it back" is the way the part named before goes
    ("walk", "his left arm sticks way out to the side, bring it in", "rotate left_shoulder adduct throughout"),
    ("punch", "the left fist pokes out too far in front at the punch, pull it back", PUNCH + "translate left_wrist backward at punch"),
    ("walk", "raise the right hand at the end but not too high", "translate right_wrist up at end"),
    # a palm on top of the head, one spot, loosening the arms, a broom up the back, a toe dragged, the non-punching arm
    ("walk", "at the end his left palm resting up on top of his head", "place left_wrist above head by 5cm at end"),
    ("walk", "keep the right foot in the same spot the whole time", "fix right_ankle throughout"),
    ("walk", "loosen up the arms so they really swing", "scale arms a_lot throughout"),
    ("walk", "he walks like he swallowed a broomstick, let him hunch a bit", "lean forward slightly throughout"),
    ("walk", "once the left foot lands, have him drag the right toe along the floor instead of lifting it up",
     "let lands_left = when left_ankle lands; place right_ankle on ground at lands_left"),
    ("punch", "the non-kicking leg is moving around way too much, calm it down", "scale left_leg by 0.4x throughout"),
    # a time without its article, "the crouch before the jump", "it" for the foot named before, one time said twice
    ("jump", "on top of the leap raise both hands", TOP + "translate left_wrist up at top; translate right_wrist up at top"),
    ("jump", "squat lower in the crouch before she jumps", TOP + "let crouch = when pelvis lowest before top; translate pelvis down at crouch"),
    ("jump", "the crouch takes forever, speed it up", TOP + "let takeoff = when left_ankle lifts before top; speed faster from start to takeoff"),
    ("walk", "raise the right foot higher after it leaves the ground",
     "let lifts_right = when right_ankle lifts; let swing_right = when right_ankle highest after lifts_right; translate right_ankle up at swing_right"),
    ("walk", "the right heel should come up closer to the butt after it pushes off",
     "let drive_right = when right_knee highest; rotate right_knee flex a_lot at drive_right"),
    ("kick", "keep the head up the entire time through the kick", "turn head up throughout"),
    # "the right one" in a comparison, "copy the left" with the limb named before, the walk covering more ground
    ("walk", "the right leg should move just like the left one", "mirror right_leg throughout"),
    ("walk", "make him walk farther in the same amount of time", "scale path throughout"),
    ("walk", "open up his stride", "scale path throughout"),
    # looks: "check over", the gaze on the floor, metres ahead are where to look
    ("walk", "at the end have him check over his left shoulder", "turn neck left at end; turn head left at end; turn spine3 left slightly at end"),
    ("walk", "his gaze stays on the floor the whole time", "turn head down throughout"),
    ("walk", "eyes on the floor two metres ahead throughout", "turn head down throughout"),
    # postures said as an animator would: listing, bending the body sideways, a slump, a hanging head
    ("walk", "have him list to his right the whole time", "lean right throughout"),
    ("walk", "he bends his body to the left at the end", "lean left at end"),
    ("walk", "slouching, head hanging", "lean forward a_lot throughout; turn head down throughout"),
    # sizes and groups: a bob flattened, arms flung wide, landing wider, a frozen hand, elbows tucked, the guard hand
    ("walk", "he bounces too much, smooth that out", "scale pelvis by 0.4x throughout"),
    ("kick", "fling both arms wide on the kick", KICK + "translate left_wrist outward a_lot at kick; translate right_wrist outward a_lot at kick"),
    ("jump", "the right hand is frozen in place while she's in the air",
     TOP + "let takeoff = when left_ankle lifts before top; let land = when left_ankle lands after top; fix right_wrist from takeoff to land"),
    ("punch", "his elbows keep flaring out, tuck them in", "rotate left_shoulder adduct throughout; rotate right_shoulder adduct throughout"),
    ("punch", "the left hand is dangling at the punch, get it up by his face", PUNCH + "place left_wrist in_front_of head slightly at punch"),
    ("jump", "the landing is rushed, slow it down, three times slower", TOUCHDOWN + "speed slower by 3x from land to end"),
    # the unprompted half, tuned on: a leg's swing, impact, a jump's touchdown, what a clause describes, an aim before a colon
    ("walk", "bend her left knee more as that leg swings", "let drive_left = when left_knee highest; rotate left_knee flex at drive_left"),
    ("walk", "its catching the ground, raise the right foot more when it swings",  # what is wrong, then the foot's own swing
     "let lifts_right = when right_ankle lifts; let swing_right = when right_ankle highest after lifts_right; translate right_ankle up at swing_right"),
    ("punch", "lean forward on impact", PUNCH + "lean forward at punch"),
    ("punch", "keep the right foot planted until he throws the punch", PUNCH + "fix right_ankle from start to punch"),
    ("jump", "hold still for a second the moment her feet touch down",
     TOP + "let land = when left_ankle lands after top; pause at land for 60 frames"),
    ("jump", "raise both arms as she comes down",
     TOP + "let land = when left_ankle lands after top; translate left_wrist up at land; translate right_wrist up at land"),
    ("walk", "turn the head to the right while shes walking", "turn head right throughout"),
    ("kick", "same kick but with the other leg please", "mirror body throughout"),
    ("punch", "she's leaning way back. lean forward at the punch", PUNCH + "lean forward at punch"),  # how it is, then what to do
    ("punch", "put the weight over the front foot: lean forward at the punch", PUNCH + "lean forward at punch"),  # the aim, then how
    ("walk", "touch the top of her head with the left hand at the end", "place left_wrist on head at end"),
    ("punch", "the left hand should stay up at his jaw the whole time", "place left_wrist beside head slightly throughout"),
    ("walk", "the right knee reads stiff, give it a bit more bend", "rotate right_knee flex slightly throughout"),
    ("punch", "he bobs up and down too much, keep the head still", "fix head throughout"),
    # aims and purposes, a mirror image, percentages of a stride, sway, full extension, the dip, half the time, likenesses
    ("punch", "he needs to drive off the back leg: lean forward at the punch", PUNCH + "lean forward at punch"),
    ("walk", "for the physio video, keep the left foot planted the whole time", "fix left_ankle throughout"),
    ("walk", "a mirror image of the clip", "mirror body throughout"),
    ("walk", "make the strides longer by 15%", "scale path by 1.15x throughout"),
    ("walk", "increase the stride length but keep the tempo the same", "scale path throughout"),
    ("walk", "sway the hips to her left the whole time", "lean left throughout"),
    ("punch", "full elbow extension on the punch", PUNCH + "rotate right_elbow extend a_lot at punch"),
    ("jump", "at the bottom of the dip, put the right hand on the floor", TOP + "let crouch = when pelvis lowest before top; place right_wrist on ground at crouch"),
    ("punch", "get from the start to the punch in half the time", PUNCH + "speed faster by 2x from start to punch"),
    ("walk", "the left hand comes across and rests on the right hip at the end", "place left_wrist on right_hip at end"),
    ("walk", "her arms should be in sync, the right arm copies the left", "mirror right_arm throughout"),
    ("walk", "keep the left foot planted, rn it slides", "fix left_ankle throughout"),
    ("walk", "she looks like shes skating on ice, keep her left foot planted", "fix left_ankle throughout"),
    # a torso turn in degrees shared by the chest joints, range through the shoulders, the flight, chat asides
    ("walk", "turn the upper body 20 degrees to the right for the first half", "turn spine2 right by 10deg from start to middle; turn spine3 right by 10deg from start to middle"),
    ("walk", "rotate his torso to the left in the second half, not just the head", "turn spine2 left from middle to end; turn spine3 left from middle to end"),
    ("walk", "swing the arms more, like 40% more range through the shoulders", "scale arms by 1.4x throughout"),
    ("walk", "settle the right arm down, half the movement it has now", "scale right_arm by 0.5x throughout"),
    ("jump", "the part where she is off the ground should go twice as fast", TOP + "let takeoff = when left_ankle lifts before top; let land = when left_ankle lands after top; speed faster by 2x from takeoff to land"),
    ("walk", "his left hand is flapping about, calm the left arm down", "scale left_arm by 0.6x throughout"),
    ("kick", "kick looks lazy, needs to go a lot higher", KICK + "translate right_ankle up a_lot at kick"),
    ("punch", "the cross needs to be faster", PUNCH + "speed faster from start to punch"),
    ("kick", "whip the head around and look over the left shoulder after the kick", KICK + "turn neck left from kick + 5 to end; turn head left from kick + 5 to end; turn spine3 left slightly from kick + 5 to end"),
    ("jump", "the jump feels heavy af, more height", TOP + "translate pelvis up at top"),
    ("jump", "takeoff and landing can stay as they are, the top of the jump higher", TOP + "translate pelvis up at top"),
    # the unscripted half, after its blind run: a peg leg, an arm locked straight, a skating foot, 'flip it', the squash
    ("walk", "more bend in the right knee when that leg swings, rn it looks like a stilt", "let drive_right = when right_knee highest; rotate right_knee flex at drive_right"),
    ("punch", "his left arm snaps fully straight and stays like that. could the left elbow keep a slight bend the whole time?", "rotate left_elbow flex slightly throughout"),
    ("walk", "her right foot kinda ice-skates on the floor, keep it planted", "fix right_ankle throughout"),
    ("kick", "Flip it. The left leg throws the kick.", "mirror body throughout"),
    ("jump", "push the squash on the landing", TOP + "let land_low = when pelvis lowest after top; translate pelvis down at land_low"),
    ("punch", "More power behind it. Step in a bit deeper on the punch.", "scale path slightly throughout"),
    ("kick", "Fighting guard. Both hands up by the face, the whole kick.", "place left_wrist in_front_of head slightly throughout; place right_wrist in_front_of head slightly throughout"),
    ("kick", "hold it a beat at the top before the retract", KICK + "pause at kick for 15 frames"),
    # a slouch as how he is, then the back straightened (not the knees); 'let it breathe'; an acting beat's why
    ("walk", "he's slouching the whole walk, can he stand up straighter", "lean backward slightly throughout"),
    ("punch", "Nail the moment: get to the punch quicker, then let it breathe", PUNCH + "speed faster from start to punch; pause at punch + 5 for 30 frames"),
    ("walk", "in the middle of the walk he gets nervous and touches his head with his right hand, then lets it drop again", "place right_wrist on head at middle"),
]


def test_an_edit_toward_what_a_clause_says_is_wrong_is_left_out():
    """The guard behind every handler: a clause that says what is wrong ("too straight", "sticks
    out") never yields an edit that makes more of it, whichever rule read the clause."""
    from meojax.translate.offline import _complained

    assert _complained("the elbow is way too straight") == ("way too straight", {"extend"})
    assert _complained("his arm sticks way out") == ("sticks way out", {"outward", "abduct"})
    assert _complained("the fist pokes out too far in front")[1] == {"forward"} | {"outward", "abduct"}
    assert _complained("raise it but not too high") is None and _complained("raise the left hand too") is None


def test_a_slip_of_the_keys_is_read_as_the_word_only_where_one_word_is_near():
    from meojax.translate.offline import _spelled

    assert [_spelled(w) for w in ("shoudler", "slihgtly", "strraight", "gaurds", "knnee")] == ["shoulder", "slightly", "straight", "guards", "knee"]
    assert [_spelled(w) for w in ("swaying", "popping", "neither", "wobbly", "shoulder")] == ["swaying", "popping", "neither", "wobbly", "shoulder"]


def test_there_are_enough_cases():
    assert len(CASES) >= 80
    assert {clip for clip, _, _ in CASES} == set(CONTEXTS)


@pytest.mark.parametrize("clip, instruction, body", CASES, ids=[f"{c}: {i}" for c, i, _ in CASES])
def test_instruction(clips, clip, instruction, body):
    got = translate(clips, clip, instruction)
    assert meaning(got) == meaning(expected(body)), got


def test_every_statement_has_a_comment_saying_why(clips):
    text = translate(clips, "kick", "After you kick, guard your face with your hands.")
    lines = text.splitlines()
    assert lines[0].startswith("#") and "guard your face" in lines[0]
    for i, line in enumerate(lines):
        if line and not line.startswith("#"):
            assert lines[i - 1].startswith("#") and len(lines[i - 1]) > 10, f"{line!r} has no comment before it"


def test_side_comes_from_the_context(clips):
    motion = clips["kick"]
    request = TranslationRequest("kick higher", "A person kicks with the left leg.", (), ("motion_0",), describe_motion(motion))
    got = OfflineTranslator().translate(request, feedback_on(motion, ("motion_0",)))
    assert meaning(got) == meaning(expected("let k = when left_ankle highest; translate left_ankle up at k"))


def test_kick_higher_is_the_program_of_experiments_kick_higher_meo(clips):
    """The README shows `--say "kick higher"` and `-p experiments/programs/kick_higher.meo` as
    the same edit: statement for statement, comments aside, they are."""
    from pathlib import Path

    motion = clips["kick"]
    request = TranslationRequest("kick higher", "a person kicks with the right leg", (), ("motion_0",),
                                 describe_motion(motion))
    got = OfflineTranslator().translate(request, feedback_on(motion, ("motion_0",)))
    shipped = (Path(__file__).resolve().parents[1] / "experiments" / "programs" / "kick_higher.meo").read_text()
    assert parse(got).to_text() == parse(shipped).to_text()


def test_side_comes_from_the_motion_when_the_context_has_none(clips):
    motion = clips["kick"]  # the DeepMimic kick is with the right leg
    request = TranslationRequest("kick higher", "A person kicks.", (), ("motion_0",), describe_motion(motion))
    got = OfflineTranslator().translate(request, feedback_on(motion, ("motion_0",)))
    assert meaning(got) == meaning(expected(KICK + "translate right_ankle up at kick"))


# --------------------------------------------------------------------------- follow-ups (history)


def turn(instruction, body, load, save):
    return Turn(instruction, expected(body, load, save), load, save)


def names(n):
    return tuple(f"motion_{i}" for i in range(n))


def test_higher_repeats_the_last_edit_on_the_newest_motion_one_level_more(clips):
    history = (turn("Kick higher", KICK + "translate right_ankle up at kick", "motion_0", "motion_1"),)
    got = translate(clips, "kick", "higher", history, names(2))
    assert meaning(got, names(2)) == meaning(expected(KICK + "translate right_ankle up a_lot at kick", "motion_1", "motion_2"), names(2))
    got = translate(clips, "kick", "Even more!", history, names(2))
    assert meaning(got, names(2))[2] == meaning(expected(KICK + "translate right_ankle up a_lot at kick"))[2]


def test_a_bit_more_repeats_with_a_small_amount(clips):
    history = (turn("Raise your left hand at the end", "translate left_wrist up a_lot at end", "motion_0", "motion_1"),)
    got = translate(clips, "walk", "a bit more", history, names(2))
    assert meaning(got, names(2)) == meaning(expected("translate left_wrist up slightly at end", "motion_1", "motion_2"), names(2))


def test_even_faster_repeats_a_speed_edit(clips):
    history = (turn("walk faster", "speed faster throughout", "motion_0", "motion_1"),)
    got = translate(clips, "walk", "even faster", history, names(2))
    assert meaning(got, names(2)) == meaning(expected("speed faster a_lot throughout", "motion_1", "motion_2"), names(2))


def test_faster_after_a_spatial_edit_is_a_new_edit(clips):
    history = (turn("Kick higher", KICK + "translate right_ankle up at kick", "motion_0", "motion_1"),)
    got = translate(clips, "walk", "faster", history, names(2))
    assert meaning(got, names(2)) == meaning(expected("speed faster throughout", "motion_1", "motion_2"), names(2))


def test_less_redoes_the_last_edit_from_its_source_one_level_less(clips):
    history = (turn("Kick way higher", KICK + "translate right_ankle up a_lot at kick", "motion_0", "motion_1"),)
    for words in ("too much", "a bit less", "lower"):
        got = translate(clips, "kick", words, history, names(2))
        assert meaning(got, names(2)) == meaning(expected(KICK + "translate right_ankle up at kick", "motion_0", "motion_2"), names(2)), words


@pytest.mark.parametrize("words, says", [
    ("look back over his shoulder", "which shoulder"),
    ("at the moment both feet are down, stop for half a second", "not of both at once"),
])
def test_a_reading_the_words_leave_open_is_asked_not_guessed(clips, words, says):
    with pytest.raises(TranslationError, match=says):
        translate(clips, "walk", words)


def test_a_correction_that_names_only_a_time_redoes_the_last_edit_then(clips):
    history = (turn("raise the right hand at the end", "translate right_wrist up at end", "motion_0", "motion_1"),)
    for words in ("move that to the start", "nah not at the end, at the very start", "not at the end but at the start", "only at the start"):
        got = translate(clips, "walk", words, history, names(2))
        assert meaning(got, names(2)) == meaning(expected("translate right_wrist up at start", "motion_0", "motion_2"), names(2)), words
    history = (turn("lower the hips", "translate pelvis down throughout", "motion_0", "motion_1"),)
    got = translate(clips, "walk", "only during the first half", history, names(2))
    assert meaning(got, names(2)) == meaning(expected("translate pelvis down from start to middle", "motion_0", "motion_2"), names(2))


def test_not_that_high_and_half_as_strong_redo_the_last_edit_smaller(clips):
    history = (turn("punch higher", PUNCH + "translate right_wrist up at punch", "motion_0", "motion_1"),)
    for words in ("not that high", "make it half as strong"):
        got = translate(clips, "punch", words, history, names(2))
        assert meaning(got, names(2)) == meaning(expected(PUNCH + "translate right_wrist up slightly at punch", "motion_0", "motion_2"), names(2)), words


def test_keep_it_there_longer_holds_the_last_pose_over_a_stretch(clips):
    history = (turn("raise the left hand at the end", "translate left_wrist up at end", "motion_0", "motion_1"),)
    for words in ("keep it there longer", "hold it up there a bit longer"):
        got = translate(clips, "walk", words, history, names(2))
        assert meaning(got, names(2)) == meaning(expected("translate left_wrist up from end - 1s to end", "motion_0", "motion_2"), names(2)), words


def test_undo_and_an_edit_reads_the_edit_as_if_the_last_had_not_been_made(clips):
    history = (turn("lean forward", "lean forward throughout", "motion_0", "motion_1"),
               turn("turn his head to the left at the end", "turn head left at end", "motion_1", "motion_2"))
    got = translate(clips, "walk", "undo that last one. and raise the right hand at the end", history, names(3))
    assert meaning(got, names(3)) == meaning(expected("translate right_wrist up at end", "motion_1", "motion_3"), names(3))
    assert "motion_2 is left out" in got


def test_once_up_on_the_feet_is_from_each_foots_last_landing(clips):
    """"once he's on his feet they shuffle around, keep em still till the end", on a get-up: each foot
    from its last landing (the motion's foot facts), not from the body's highest frame."""
    motion = mj.load("deepmimic:getup_facedown")
    request = TranslationRequest("once he's on his feet they shuffle around, keep em still till the end", "", (), ("motion_0",),
                                 describe_motion(motion))
    got = OfflineTranslator().translate(request)
    feet = {f.side: f.landings[-1] for f in describe_motion(motion).facts.feet}
    assert meaning(got) == meaning(expected(f"fix left_ankle from frame {feet['left']} to end; fix right_ankle from frame {feet['right']} to end"))


def test_a_new_edit_instead_of_the_last_takes_its_time(clips):
    history = (turn("lean him back a bit at the end", "lean backward slightly at end", "motion_0", "motion_1"),)
    for words in ("nah scrap that, lean forward instead", "lean forward instead"):
        got = translate(clips, "walk", words, history, names(2))
        assert meaning(got, names(2)) == meaning(expected("lean forward at end", "motion_0", "motion_2"), names(2)), words


def test_go_back_one_after_a_hesitation_is_an_undo(clips):
    history = (turn("lean forward", "lean forward throughout", "motion_0", "motion_1"),)
    with pytest.raises(NavigationRequest):
        translate(clips, "walk", "no wait, go back one", history, names(2))


def test_the_other_way_than_the_original_redoes_the_last_edit_reversed_from_its_source(clips):
    history = (turn("Kick higher", KICK + "translate right_ankle up at kick", "motion_0", "motion_1"),)
    for words in ("no, lower than the original", "lower than it was at first"):
        got = translate(clips, "kick", words, history, names(2))
        assert meaning(got, names(2)) == meaning(expected(KICK + "translate right_ankle down at kick", "motion_0", "motion_2"), names(2)), words


def test_corrections_after_the_untold_half(clips):
    """"That's too much, make it just a little lean" after a lean (from its source, slightly); "other
    left lol" after a turn (the other way); "shorter than the original" after longer strides (from its
    source, the inverse)."""
    history = (turn("Lean forward a lot the whole time.", "lean forward a_lot throughout", "motion_0", "motion_1"),)
    got = translate(clips, "walk", "That's too much, make it just a little lean.", history, names(2))
    assert meaning(got, names(2)) == meaning(expected("lean forward slightly throughout", "motion_0", "motion_2"), names(2))
    history = (turn("turn the head left at the end", "turn head left at end", "motion_0", "motion_1"),)
    got = translate(clips, "punch", "other left lol", history, names(2))
    assert meaning(got, names(2)) == meaning(expected("turn head right at end", "motion_0", "motion_2"), names(2))
    history = (turn("longer strides", "scale path throughout", "motion_0", "motion_1"),)
    got = translate(clips, "walk", "nah, shorter than the original actually", history, names(2))
    assert meaning(got, names(2)) == meaning(expected("scale path by 0.667x throughout", "motion_0", "motion_2"), names(2))


def test_undo_the_edit_named_goes_back_before_it_or_says_why_not(clips):
    """"undo the lean, keep the arms" after arms then a lean: the motion before the lean; naming an
    edit that later ones build on is refused, with the motion to go back to."""
    history = (turn("make the arm swings bigger", "scale arms throughout", "motion_0", "motion_1"),
               turn("and lean back at the end", "lean backward at end", "motion_1", "motion_2"))
    with pytest.raises(NavigationRequest) as went:
        translate(clips, "walk", "hmm undo the lean, keep the arms tho", history, names(3))
    assert went.value.target == "motion_1"
    with pytest.raises(TranslationError, match="go back to motion_0"):
        translate(clips, "walk", "undo the arm swing", history, names(3))


def test_another_distance_is_added_to_what_the_motion_travels(clips):
    travel = describe_motion(clips["walk"]).facts.pelvis.travel
    got = translate(clips, "walk", "needs another half meter of distance on it")
    assert meaning(got) == meaning(expected(f"scale path by {round((travel + 0.5) / travel, 2):g}x throughout"))


def test_higher_after_an_arm_raised_out_to_the_side_raises_it_more(clips):
    history = (turn("lift the left arm out to the side", "rotate left_shoulder abduct throughout", "motion_0", "motion_1"),)
    for words in ("higher still", "even higher"):
        got = translate(clips, "walk", words, history, names(2))
        assert meaning(got, names(2)) == meaning(expected("rotate left_shoulder abduct a_lot throughout", "motion_1", "motion_2"), names(2)), words


def test_it_in_a_new_edit_is_the_part_the_last_edit_moved(clips):
    history = (turn("raise the right hand", "translate right_wrist up throughout", "motion_0", "motion_1"),)
    got = translate(clips, "walk", "go back to the original and lower it instead", history, names(2))
    assert meaning(got, names(2)) == meaning(expected("translate right_wrist down throughout", "motion_0", "motion_2"), names(2))


def test_the_other_hand_redoes_the_last_edit_from_its_source_with_the_other_side(clips):
    history = (turn("Kick higher", KICK + "translate right_ankle up at kick", "motion_0", "motion_1"),
               turn("Before you kick, cover your face with your right hand",
                    KICK + "place right_wrist in_front_of head from kick - 20 to kick", "motion_1", "motion_2"))
    for words in ("No, the other hand", "wrong hand", "I meant the left hand", "use your left hand instead"):
        got = translate(clips, "kick", words, history, names(3))
        assert meaning(got, names(3)) == meaning(
            expected(KICK + "place left_wrist in_front_of head from kick - 20 to kick", "motion_1", "motion_3"), names(3)), words


def test_a_correction_that_names_only_a_side_takes_the_rest_from_the_last_edit(clips):
    """"No, the right hand, not the left", "actually, make it the right", "not the kicking leg, the one
    he's standing on": the last edit from its source, on the side said."""
    history = (turn("raise the left hand above his head at the end", "place left_wrist above head at end", "motion_0", "motion_1"),)
    for words in ("No, the right hand, not the left.", "not the left one, the right", "Actually, make it the right."):
        got = translate(clips, "walk", words, history, names(2))
        assert meaning(got, names(2)) == meaning(expected("place right_wrist above head at end", "motion_0", "motion_2"), names(2)), words
    history = (turn("bend the knee more at the top of the kick", KICK + "rotate right_knee flex at kick", "motion_0", "motion_1"),)
    got = translate(clips, "kick", "no no, not the kicking leg - the one he's standing on", history, names(2))
    assert meaning(got, names(2)) == meaning(expected(KICK + "rotate left_knee flex at kick", "motion_0", "motion_2"), names(2))
    with pytest.raises(TranslationError, match="earlier edit"):  # with nothing before, a refusal
        translate(clips, "walk", "Actually, make it the right.")
    with pytest.raises(TranslationError, match="what to change"):  # not an empty program
        translate(clips, "walk", "hmm, do it at the end instead")


def test_a_correction_of_a_turn_or_a_hold_redoes_it(clips):
    """"a bit more than that" after a turn turns again, slightly, on the newest motion; "that's too
    long, make the hold half a second" redoes the pause from its source, held that long."""
    history = (turn("Turn his head to the left at the end.", "turn head left at end", "motion_0", "motion_1"),)
    got = translate(clips, "walk", "A bit more than that.", history, names(2))
    assert meaning(got, names(2)) == meaning(expected("turn head left slightly at end", "motion_1", "motion_2"), names(2))
    fps = round(clips["jump"].fps)
    history = (turn("Hold him at the top of the jump for a second.", f"let top = when pelvis highest; pause at top for {fps} frames",
                    "motion_0", "motion_1"),)
    got = translate(clips, "jump", "That's too long, make the hold half a second.", history, names(2))
    assert meaning(got, names(2)) == meaning(expected(f"let top = when pelvis highest; pause at top for {fps // 2} frames", "motion_0", "motion_2"),
                                             names(2))


def test_both_sides_and_a_named_way_redo_the_last_edit(clips):
    """"both hands actually" after one hand: the edit on both sides, in its place; "wrong way, to the
    right" after a turn to the left: the turn the other way, in its place; "that's overdone, just a touch":
    the edit again, slightly."""
    history = (turn("raise the left hand at the top of the jump", "let top = when pelvis highest; translate left_wrist up at top", "motion_0", "motion_1"),)
    got = translate(clips, "jump", "both hands actually", history, names(2))
    assert meaning(got, names(2)) == meaning(expected("let top = when pelvis highest; translate left_wrist up at top; translate right_wrist up at top",
                                                      "motion_0", "motion_2"), names(2))
    history = (turn("turn his head to the left", "turn head left throughout", "motion_0", "motion_1"),)
    got = translate(clips, "walk", "wrong way, to the right", history, names(2))
    assert meaning(got, names(2)) == meaning(expected("turn head right throughout", "motion_0", "motion_2"), names(2))
    history = (turn("lean forward a lot", "lean forward a_lot throughout", "motion_0", "motion_1"),)
    got = translate(clips, "walk", "eh thats overdone, just a touch", history, names(2))
    assert meaning(got, names(2)) == meaning(expected("lean forward slightly throughout", "motion_0", "motion_2"), names(2))


def test_only_one_side_keeps_that_side_of_the_last_edit(clips):
    history = (turn("put his hands on his hips at the top", "let top = when pelvis highest; place left_wrist on left_hip at top; "
                    "place right_wrist on right_hip at top", "motion_0", "motion_1"),)
    got = translate(clips, "jump", "hmm only the left one actually, right arm goes back to how it was", history, names(2))
    assert meaning(got, names(2)) == meaning(expected("let top = when pelvis highest; place left_wrist on left_hip at top", "motion_0", "motion_2"), names(2))


def test_half_as_much_of_the_last_edit_redoes_it_in_its_place(clips):
    history = (turn("lean him forward for the whole punch", "lean forward throughout", "motion_0", "motion_1"),)
    got = translate(clips, "punch", "eh thats too much, like half as much lean", history, names(2))
    assert meaning(got, names(2)) == meaning(expected("lean forward slightly throughout", "motion_0", "motion_2"), names(2)), got


def test_the_other_tempo_instead_redoes_the_retime(clips):
    history = (turn("slow down the punch", PUNCH + "speed slower from start to punch", "motion_0", "motion_1"),)
    got = translate(clips, "punch", "hmm no - actually speed them up instead", history, names(2))
    assert meaning(got, names(2)) == meaning(expected(PUNCH + "speed faster from start to punch", "motion_0", "motion_2"), names(2))


def test_the_other_leg_keeps_the_moment(clips):
    history = (turn("Kick higher", KICK + "translate right_ankle up at kick", "motion_0", "motion_1"),)
    got = translate(clips, "kick", "no, the other leg", history, names(2))
    assert meaning(got, names(2)) == meaning(expected(KICK + "translate left_ankle up at kick", "motion_0", "motion_2"), names(2))


def test_a_bare_direction_against_the_last_edit_turns_it_round(clips):
    """"wait no, backwards, sorry" after a forward lean: that lean the other way, in its place; a
    direction that is not the last edit's turned round is a request of its own."""
    history = (turn("lean forward", "lean forward throughout", "motion_0", "motion_1"),)
    got = translate(clips, "walk", "wait no, backwards, sorry", history, names(2))
    assert meaning(got, names(2)) == meaning(expected("lean backward throughout", "motion_0", "motion_2"), names(2))
    with pytest.raises(TranslationError):
        translate(clips, "walk", "no, up", history, names(2))


def test_follow_ups_skip_navigation_turns(clips):
    history = (turn("Kick higher", KICK + "translate right_ankle up at kick", "motion_0", "motion_1"),
               Turn("undo", "", "motion_0", "motion_2"),
               turn("raise your left hand at the end", "translate left_wrist up at end", "motion_2", "motion_3"),
               Turn("undo", "# undo: motion_4 is motion_2 again\n", "motion_2", "motion_4"))
    got = translate(clips, "kick", "no, the other hand", history, names(5))
    assert meaning(got, names(5)) == meaning(expected("translate right_wrist up at end", "motion_2", "motion_5"), names(5))


def test_on_the_original_loads_motion_0(clips):
    history = (turn("Kick higher", KICK + "translate right_ankle up at kick", "motion_0", "motion_1"),)
    got = translate(clips, "kick", "on the original, raise your left hand at the end", history, names(2))
    assert meaning(got, names(2)) == meaning(expected("translate left_wrist up at end", "motion_0", "motion_2"), names(2))


@pytest.mark.parametrize("words, target", [
    ("undo", None), ("Undo that", None), ("undo the last edit", None), ("go back", None),
    ("revert to the previous version", None), ("go back to the original", "motion_0"),
    ("start over", "motion_0"), ("Go back to motion_1", "motion_1"), ("back to motion 1", "motion_1"),
])
def test_navigation_is_a_request_not_a_program(clips, words, target):
    history = (turn("Kick higher", KICK + "translate right_ankle up at kick", "motion_0", "motion_1"),
               turn("higher", KICK + "translate right_ankle up a_lot at kick", "motion_1", "motion_2"))
    with pytest.raises(NavigationRequest) as caught:
        translate(clips, "kick", words, history, names(3))
    assert caught.value.target == target


def test_go_back_with_an_edit_is_an_edit_on_that_motion(clips):
    history = (turn("Kick higher", KICK + "translate right_ankle up at kick", "motion_0", "motion_1"),)
    got = translate(clips, "kick", "go back to the original and kick faster", history, names(2))
    assert meaning(got, names(2)) == meaning(expected(KICK + "speed faster from start to kick", "motion_0", "motion_2"), names(2))


# --------------------------------------------------------------------------- what it cannot do


@pytest.mark.parametrize("words, says", [
    ("wiggle your fingers", ["cannot do that", "no fingers", "nearest", "wrist"]),
    ("nod your arms", ["which way", "arms", "higher, lower"]),
    ("play it backwards", ["cannot do that", "backwards", "nearest", "speed"]),
    ("kick higher and smile", ["cannot do that", "smile", "no face"]),
    ("let his ponytail bounce more, like 2x", ["cannot do that", "ponytail", "no hair"]),
    ("his tail should swing more", ["cannot do that", "tail", "no hair"]),
    ("add wind blowing him back", ["cannot do that", "wind", "not the world"]),
    ("zoom in on his face", ["cannot do that", "zoom", "no camera"]),
    ("make him twice as tall", ["cannot do that", "proportions"]),
    ("once he's done kicking let him rest his right fist on his right hip till the end", ["when", "once he"]),  # a time unread: no edit at another
    ("turn your head", ["which way", "head"]),
    ("do a backflip", ["cannot do that", "another kind of motion"]),
    ("raise your hands whenever you feel like it", ["when", "whenever"]),
    ("raise your hand at frame 400", ["frame 400", "frames 0 to 46"]),
    ("higher", ["earlier edit", "kick higher"]),  # said with nothing before: read against the kick
    ("no, the other hand", ["earlier edit", "none yet"]),
    ("go back to motion_7", ["no motion_7", "motion_0"]),
    ("", ["empty"]),
])
def test_what_it_cannot_do_says_what_and_how(clips, words, says):
    if words == "higher":  # a bare comparative with no history is the action's: not an error
        got = translate(clips, "kick", words)
        assert meaning(got) == meaning(expected(KICK + "translate right_ankle up at kick"))
        return
    with pytest.raises(TranslationError) as caught:
        translate(clips, "kick", words)
    message = str(caught.value)
    for fragment in says:
        assert fragment in message, message


def test_a_program_that_does_not_fit_the_motion_is_a_translation_error(clips):
    motion = clips["kick"]
    request = TranslationRequest("kick higher", CONTEXTS["kick"], (), ("motion_0",), describe_motion(motion))
    with pytest.raises(TranslationError, match="does not fit the motion: nope"):
        OfflineTranslator().translate(request, lambda text: "nope")


def test_the_translator_is_deterministic(clips):
    a = [translate(clips, c, i) for c, i, _ in CASES[:20]]
    b = [translate(clips, c, i) for c, i, _ in CASES[:20]]
    assert a == b


def test_describe_motion_names_frames_rate_and_peaks(clips):
    text = describe_motion(clips["kick"])
    assert re.search(r"\b47 frames at 30 fps", text)
    assert "right_ankle highest at frame" in text and "pelvis highest at frame" in text


# --------------------------------------------------------------------------- a whole session


def test_a_whole_session_on_the_kick(clips, tmp_path):
    from meojax.session import Session

    # the spline: what is tested is the translator in a session (follow-ups, undo, going back, reopening)
    s = Session(clips["kick"], context=CONTEXTS["kick"], directory=tmp_path / "s", infill="spline")
    # the engine compiles once per edited joint: two joints keep this test short
    steps = [
        ("Kick higher", "motion_0", KICK + "translate right_ankle up at kick"),
        ("higher", "motion_1", KICK + "translate right_ankle up a_lot at kick"),
        ("no, the other leg", "motion_1", KICK + "translate left_ankle up a_lot at kick"),
        ("undo", None, None),
        ("go back to the original", None, None),
        ("kick higher", "motion_5", KICK + "translate right_ankle up at kick"),
    ]
    for k, (words, loaded, body) in enumerate(steps, start=1):
        r = s.edit(words)
        assert r.saved == f"motion_{k}"
        if body is None:
            assert r.navigation and r.plan is None
            continue
        assert r.loaded == loaded
        assert meaning(r.program, s.names[:-1]) == meaning(expected(body, loaded, r.saved), s.names[:-1])
    # undo of motion_3 (the other leg, made from motion_1) brings motion_1 back as motion_4
    assert s.history[3].loaded == "motion_1"
    np.testing.assert_array_equal(np.asarray(s["motion_4"].rotations), np.asarray(s["motion_1"].rotations))
    # "go back to the original" brings motion_0 back as motion_5, and the next edit continues from it
    np.testing.assert_array_equal(np.asarray(s["motion_5"].root), np.asarray(s["motion_0"].root))
    np.testing.assert_allclose(np.asarray(s["motion_6"].rotations), np.asarray(s["motion_1"].rotations), atol=1e-5)
    assert s.names == [f"motion_{k}" for k in range(7)]
    resumed = Session.open(tmp_path / "s")
    assert resumed.history == s.history and resumed.names == s.names
    for name in s.names:
        np.testing.assert_array_equal(np.asarray(resumed[name].rotations), np.asarray(s[name].rotations))


def test_a_motion_named_by_the_context_is_this_motion_not_another():
    """"cartwheel" asks for another motion on a walk, and names this one on a cartwheel."""
    from meojax.translate.declines import declined

    assert declined("do a cartwheel at the end") is not None
    assert declined("do a cartwheel at the end", "a person walks forward") is not None
    assert declined("the cartwheel should travel a third less", "a person does a cartwheel") is None


@pytest.mark.parametrize("typed, read", [
    ("2nd time the right foot touches down", "second time the right foot touches down"),
    ("dont rush the landing", "do not rush the landing"),
    ("finish w/ the lft foot", "finish with the left foot"),
    ("open the chest to stage left", "open the chest to left"),
    ("really straighten it out", "really straighten it"),
])
def test_typed_shorthand_reads_as_words(typed, read):
    from meojax.translate.offline import _normalise

    assert _normalise(typed) == read


@pytest.mark.parametrize("words, refused", [
    ("tighter cartwheel, he's travelling way too far", False),  # the motion there is
    ("can we get the cartwheel going the other way", False),
    ("do a cartwheel at the end", True),  # another motion
    ("do a tighter cartwheel", True),
    ("a backflip please", True),
    ("make the last frame match the first so it loops seamlessly", True),
    ("backflip at the end", True),
    ("slap the floor at the bottom, a superhero landing but in reverse", False),  # a likeness, not the clip played backwards
    ("play the last second in reverse", True),
])
def test_a_motion_named_as_the_one_there_is_not_a_request_for_another(words, refused):
    from meojax.translate.declines import declined
    from meojax.translate.offline import _normalise

    assert (declined(_normalise(words)) is not None) == refused


# --------------------------------------------------------------------------- the unsung and unbidden halves' first run


@pytest.mark.parametrize("clip, instruction, body", [
    ("kick", "tone it down like 30%, it's way overacted", "scale body by 0.7x throughout"),  # down by 30 %, not to 30 %
    ("walk", "scale the arm swing to 70%", "scale arms by 0.7x throughout"),
    ("walk", "make the arm swing 20% bigger", "scale arms by 1.2x throughout"),
    ("walk", "timing's fine but he needs to get like 50% further by the end", "scale path by 1.5x throughout"),
    ("walk", "I'd say half as much ground again as he covers now", "scale path by 1.5x throughout"),
    ("kick", "Do the same kick with the left leg.", "mirror body throughout"),  # two legs cannot kick at once
    ("kick", "do the same kick with the left leg too", "mirror left_leg throughout"),
    ("kick", "guard's down. both fists up in front of the face thru the whole kick pls",
     "place left_wrist in_front_of head throughout; place right_wrist in_front_of head throughout"),  # how it is, not a way to go
    ("walk", "head down", "turn head down throughout"),
    ("walk", "lean into it more and pump those arms harder", "lean forward throughout; scale arms throughout"),
    ("walk", "Have the right arm just copy the left arm's swing, so both arms go forward and back together.", "mirror right_arm throughout"),
    ("walk", "everything twice slower", "speed slower by 2x throughout"),  # as it is said by some: twice as slow
])
def test_a_result_a_percentage_a_state_and_the_other_leg_are_read_as_said(clips, clip, instruction, body):
    """"so both arms go together" says what comes of it, "the guard's down" how it is now; a
    percentage is read with its word of a way ("down 30 %" is 0.7x, "to 70 %" 0.7x, "20 % bigger"
    1.2x, "half as much again" 1.5x); the same kick with the other leg is the kick on that side."""
    assert meaning(translate(clips, clip, instruction)) == meaning(expected(body)), instruction


def test_a_hold_said_twice_is_one_hold(clips):
    got = translate(clips, "kick", "give it a beat at the top of the kick, like a freeze for a sec, then let it finish")
    pauses = [s for s in parse(got).statements if isinstance(s, ast.Pause)]
    assert len(pauses) == 1 and "a second" in got


def test_the_other_way_said_with_its_side_turns_the_last_edit_round(clips):
    history = (turn("Turn his head to the left at the punch.", PUNCH + "turn head left at punch", "motion_0", "motion_1"),)
    got = translate(clips, "punch", "no no, other way. to his right", history, names(2))
    assert meaning(got, names(2)) == meaning(expected(PUNCH + "turn head right at punch", "motion_0", "motion_2"), names(2))


def test_a_length_said_alone_after_a_pause_is_the_new_hold(clips):
    history = (turn("Pause at the top of the jump for one second.", "let top = when pelvis highest; pause at top for 1s", "motion_0", "motion_1"),)
    got = translate(clips, "jump", "too long, way too long. quarter second is enough", history, names(2))
    (pause,) = [s for s in parse(got, session_names=list(names(2))).statements if isinstance(s, ast.Pause)]
    assert "load motion_0" in got and pause.frames == round(0.25 * clips["jump"].fps)


def test_a_hold_written_in_seconds_is_made_shorter_in_seconds(clips):
    """A pause typed in seconds has no frame count: "shorter" scales its seconds (it was held 1 frame)."""
    history = (turn("pause at the top", "let top = when pelvis highest; pause at top for 1s", "motion_0", "motion_1"),)
    got = translate(clips, "jump", "too much, shorter pause", history, names(2))
    (pause,) = [s for s in parse(got, session_names=list(names(2))).statements if isinstance(s, ast.Pause)]
    assert pause.seconds == pytest.approx(1 / 1.5, abs=1e-3)


def test_a_beat_in_the_music_is_how_long_not_a_request_for_music(clips):
    got = translate(clips, "kick", "lil freeze on the kick peak, like a beat in the music, then go on")
    assert [type(s) for s in parse(got).statements if isinstance(s, ast.Pause)] == [ast.Pause]


def test_a_size_said_against_the_original_redoes_the_last_edit_from_where_it_started(clips):
    """"too slow now, only a touch slower than the original" after a slow-down: that slow-down again,
    on the motion it started from, slightly."""
    history = (turn("Slow the punch down.", PUNCH + "speed slower from start to punch", "motion_0", "motion_1"),)
    got = translate(clips, "punch", "That's too slow now. It should only be a touch slower than the original.", history, names(2))
    assert meaning(got, names(2)) == meaning(expected(PUNCH + "speed slower slightly from start to punch", "motion_0", "motion_2"), names(2))


@pytest.mark.parametrize("words, declined", [
    ("Give him a briefcase to carry in his right hand.", True), ("have her carry an umbrella", True),
    ("give him a bigger arm swing", False), ("give him a limp on the left leg", False),
    ("he runs like he's holding a coffee in his right hand, exaggerate that arm", False),
    ("have her throw a quick glance back over her right shoulder", False),
])
def test_a_prop_is_declined_and_a_give_him_a_is_not(clips, words, declined):
    from meojax.translate.declines import declined as decline_of
    from meojax.translate.offline import _SIMILE, _normalise
    assert (decline_of(_SIMILE.sub("", _normalise(words)), "") is not None) == declined, words


def test_a_complaint_of_being_upright_is_not_read_as_standing_taller(clips):
    with pytest.raises(TranslationError, match="says what is wrong"):
        translate(clips, "walk", "way too upright for a sprint, get him driving forward over his hips")


# --------------------------------------------------------------------------- the unprompted half, tuned on


def test_a_time_no_rule_reads_is_refused_not_dropped(clips):
    """"as the beat hits" is a time meojax has no moment for: refused with the words, not made
    into an edit over the whole motion."""
    with pytest.raises(TranslationError, match="as the beat hits"):
        translate(clips, "walk", "raise the right arm as the beat hits")


# --------------------------------------------------------------------------- the unscripted half, after its blind run


def test_i_meant_at_the_end_not_the_start_moves_the_last_edit(clips):
    history = (turn("turn his head to the left at the start", "turn head left at start", "motion_0", "motion_1"),)
    got = translate(clips, "walk", "no wait, i meant at the end, not the start", history, names(2))
    assert meaning(got, names(2)) == meaning(expected("turn head left at end", "motion_0", "motion_2"), names(2))
