"""What a language model reads to turn an instruction into an MEO program (paper 4.2.1-4.2.4).

`system_prompt()` is the fixed part, the same for every request (so the API can cache it). It is
generated from the language itself: the word sets and amounts come from
`meojax.language.vocabulary`, the statement shapes from `grammar/meo.lark`, so the prompt cannot
drift from the parser. Only the explanations and the examples are written here, and the tests parse
every example program with the session it belongs to.

`user_message(request)` is the variable part: the instruction, the context string, the facts about
the motion, the motions of the session and the whole history of the session (and what the last
edit loaded, which a correction loads again).

Besides a program, a reply may go back (`UNDO`, `GO BACK TO motion_K`: `navigation_of`) or decline
a request MEO cannot express, whole or in one clause (`CANNOT: ...` / `NEAREST: ...`: `decline_of`).
"""

from __future__ import annotations

import dataclasses
import functools
import re

from meojax.language import vocabulary as v
from meojax.language.parser import GRAMMAR_PATH, KEYWORD_TERMINALS

from .base import TranslationRequest, Turn

FENCE = "meo"
"""The info string of the fenced block the reply puts its program in: ```meo ... ```."""

UNDO_REPLY = "UNDO"
"""The whole reply that asks the session to undo (bring back the motion before the newest)."""
GO_BACK_REPLY = "GO BACK TO"
"""`GO BACK TO motion_K`: the whole reply that asks the session to bring back motion_K."""

CANNOT_REPLY = "CANNOT:"
"""`CANNOT: <what cannot be done>` then `NEAREST: <the nearest thing meojax can do>`: the reply
that declines a request MEO cannot express (all of it: a clause it cannot say declines the whole
request; `decline_of` reads it). An answer, not a mistake: it is never sent back for repair."""
NEAREST_REPLY = "NEAREST:"
"""The second part of a decline (see `CANNOT_REPLY`), on its own line or on the same one."""

_NAVIGATION = re.compile(rf"(?i)({UNDO_REPLY}|{GO_BACK_REPLY}\s+(motion_\d+))\s*\.?")
_CANNOT = re.compile(rf"(?i)[*_>\s]*{re.escape(CANNOT_REPLY)}[*_]*")
_NEAREST = re.compile(rf"(?i)[*_]*\b{re.escape(NEAREST_REPLY)}[*_]*")


def navigation_of(reply: str) -> tuple[bool, str | None]:
    """Whether `reply` asks to go back instead of giving a program, and where: (True, None) for
    undo, (True, "motion_K") for go back, (False, None) otherwise. Comment lines and a fence
    around the line are allowed; anything else makes it not a navigation reply."""
    lines = [line.strip() for line in reply.strip().splitlines()]
    lines = [line for line in lines if line and not line.startswith(("#", "```"))]
    if len(lines) != 1 or not (match := _NAVIGATION.fullmatch(lines[0])):
        return False, None
    return True, match.group(2)


def decline_of(reply: str) -> tuple[str, str] | None:
    """(what cannot be done, the nearest thing that can) when `reply` declines the request, else
    None.

    A reply declines when one of its lines starts with `CANNOT:` (any case, markdown emphasis
    allowed), inside a fence or not, whatever else the reply holds: a program beside a decline
    does part of the request at most, so it never runs. The decline runs from that line to the
    next fence line or the end, comment lines skipped; `NEAREST:` (on the same line or a later
    one) starts its second part ("" when there is none). A part ends at a blank line, so prose
    after the decline is not read into it. Both parts come back on one line each, without the
    trailing full stop of the first."""
    lines = [line.strip() for line in reply.splitlines()]
    first = next((number for number, line in enumerate(lines) if _CANNOT.match(line)), None)
    if first is None:
        return None
    block: list[str] = []
    for line in lines[first:]:
        if line.startswith("```"):
            break  # the decline ends at a fence (a sample program after it is not read)
        if not line.startswith("#"):
            block.append(line)
    text = "\n".join(block)[_CANNOT.match(lines[first]).end():]
    nearest_at = _NEAREST.search(text)
    cannot = text if nearest_at is None else text[:nearest_at.start()]
    nearest = "" if nearest_at is None else text[nearest_at.end():]
    return _part(cannot).rstrip("."), _part(nearest)


def _part(text: str) -> str:
    """One part of a decline: its first paragraph, on one line, without markdown emphasis."""
    paragraph = text.strip().split("\n\n")[0]
    return " ".join(paragraph.split()).strip("*_ ;,")


# Examples ------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Example:
    """One instruction and the program that answers it."""

    instruction: str
    program: str = ""
    names: tuple[str, ...] = ("motion_0",)
    """The session's motions when the instruction arrives (what `parse` gets as session_names)."""
    context: str = ""
    """The context string, for a single edit; empty inside a session (the session has one)."""
    navigation: str = ""
    """Instead of a program, the one-line reply that asks the session to go back (`UNDO`,
    `GO BACK TO motion_K`)."""
    decline: str = ""
    """Instead of a program, the reply that declines a request MEO cannot express
    (`CANNOT: ... NEAREST: ...`, see `decline_of`)."""


SINGLE_EXAMPLES: tuple[Example, ...] = (
    Example(
        context="A person squats down and stands back up.",
        instruction="Go a bit deeper in the squat.",
        program="""\
# the only motion so far is the input
load motion_0
# the bottom of the squat is where the pelvis is lowest
let bottom = when pelvis lowest
# "a bit deeper" is a small downward move of the pelvis at the bottom; the feet stay planted
translate pelvis down slightly at bottom
# the next free name
save motion_1
""",
    ),
    Example(
        context="A person throws a ball overhand with the right arm.",
        instruction="Wind up further back before you throw.",
        program="""\
# edit the input motion
load motion_0
# the release is when the throwing hand is furthest from the body
let release = when right_wrist furthest_from_body
# the wind-up is before the release, where the hand was last drawn in closest to the body
let windup = when right_wrist closest_to_body before release
# "further back" moves the throwing hand backward, in the body's frame, at the wind-up
translate right_wrist backward a_lot at windup
# the next free name
save motion_1
""",
    ),
    Example(
        context="A person hops on the spot.",
        instruction="Tuck both knees up at the top of each hop.",
        program="""\
# edit the input motion
load motion_0
# the top of the hop is where the pelvis is highest
let top = when pelvis highest
# a tuck bends the hips a lot, left side
rotate left_hip flex a_lot at top
# and right side
rotate right_hip flex a_lot at top
# a tuck also folds the knees, left
rotate left_knee flex a_lot at top
# and right
rotate right_knee flex a_lot at top
# the next free name
save motion_1
""",
    ),
    Example(
        context="A person walks forward.",
        instruction="Hold both hands above your head for the whole walk.",
        program="""\
# edit the input motion
load motion_0
# "above your head" is a placement relative to the head; "the whole walk" is every frame
place left_hand above head throughout
# the same for the other hand
place right_hand above head throughout
# the next free name
save motion_1
""",
    ),
    Example(
        context="A person bends over and picks something up with the right hand.",
        instruction="Actually touch the floor when you reach down.",
        program="""\
# edit the input motion
load motion_0
# the reach down is where the right hand is lowest
let reach = when right_wrist lowest
# touching is contact: `on` takes no amount
place right_wrist on ground at reach
# the next free name
save motion_1
""",
    ),
    Example(
        context="A person punches forward with the right fist.",
        instruction="Keep your left foot planted until the punch lands.",
        program="""\
# edit the input motion
load motion_0
# the punch lands when the right hand is furthest from the body
let impact = when right_wrist furthest_from_body
# "planted" pins the foot where it is, from the first frame up to the impact
fix left_ankle from start to impact
# the next free name
save motion_1
""",
    ),
    Example(
        context="A person kicks with the left leg.",
        instruction="Lean your chest back as you kick.",
        program="""\
# edit the input motion
load motion_0
# the kick peaks when the left ankle is highest
let kick = when left_ankle highest
# leaning back tilts the upper body backward in the character's frame, a moderate amount
lean backward at kick
# the next free name
save motion_1
""",
    ),
    Example(
        context="A person kicks twice with the right leg.",
        instruction="Make the second kick much higher.",
        program="""\
# edit the input motion
load motion_0
# the second kick is the highest point of the right ankle in the second half
let second = when right_ankle highest after middle
# "much higher" is a large upward move of the kicking foot at that kick
translate right_ankle up a_lot at second
# the next free name
save motion_1
""",
    ),
    Example(
        context="A person waves with the right hand.",
        instruction="Wave with the left hand as well.",
        program="""\
# edit the input motion
load motion_0
# the left arm copies the right arm's movement, mirrored, over the whole motion
mirror left_arm throughout
# the next free name
save motion_1
""",
    ),
    Example(
        context="A person jogs on the spot. The viewer is paused at frame 36.",
        instruction="Jump right here!",
        program="""\
# edit the input motion
load motion_0
# "right here" is the viewer's frame; a jump is a movement that begins there, so `starting`
translate pelvis up a_lot starting frame 36
# the next free name
save motion_1
""",
    ),
    Example(
        context="A person sits down on a chair. The motion runs at 30 fps.",
        instruction="Freeze for half a second at the start, then slow down the second half.",
        program="""\
# edit the input motion
load motion_0
# half a second, held at the first frame: seconds are written with s (0.5s is 15 frames at 30 fps)
pause at start for 0.5s
# the second half runs from the middle to the end; "slow down" with no size is moderate
speed slower from middle to end
# the next free name
save motion_1
""",
    ),
    Example(
        context="A person reaches up to a shelf with the right hand.",
        instruction="Reach exactly 15 cm higher, and bend the left elbow 30 degrees at the end.",
        program="""\
# edit the input motion
load motion_0
# the reach is where the right hand is highest
let reach = when right_wrist highest
# an exact distance is written in cm
translate right_hand up by 15cm at reach
# an exact angle is written in deg
rotate left_elbow flex by 30deg at end
# the next free name
save motion_1
""",
    ),
    Example(
        context="A person walks forward, swinging the arms.",
        instruction="Bigger arm swing.",
        program="""\
# edit the input motion
load motion_0
# the size of a movement is `scale`; `arms` is both arms; "bigger" is a factor above 1
scale arms by 1.5x throughout
# the next free name
save motion_1
""",
    ),
    Example(
        context="A person walks forward.",
        instruction="Look over your left shoulder while your right foot is planted.",
        program="""\
# edit the input motion
load motion_0
# a look over the shoulder turns the head a lot; left is the character's own left
turn head left a_lot while right_ankle planted
# the chest turns a little with it, the same way, so the look is not only the neck
turn spine3 left slightly while right_ankle planted
# the next free name
save motion_1
""",
    ),
    Example(
        context="A person runs forward.",
        instruction="Lean into the run.",
        program="""\
# edit the input motion
load motion_0
# leaning into a run tilts the upper body toward where the body faces, on every frame
lean forward throughout
# the next free name
save motion_1
""",
    ),
    Example(
        context="A person walks forward.",
        instruction="As the left foot lands, bend your knees, and hold that for half a second.",
        program="""\
# edit the input motion
load motion_0
# the moment the left foot touches down
let land = when left_ankle lands
# `knees` is both knees: bend them at the landing
rotate knees flex at land
# "hold that for half a second": the pose at the landing, held 0.5 s
pause at land for 0.5s
# the next free name
save motion_1
""",
    ),
    Example(
        context="A person walks forward.",
        instruction="Take longer strides, and calm the whole thing down.",
        program="""\
# edit the input motion
load motion_0
# longer strides: the distance travelled, with its steps, by a factor above 1
scale path by 1.3x throughout
# the second clause: calmer is every joint's movement made smaller, a factor below 1
scale body by 0.7x throughout
# the next free name
save motion_1
""",
    ),
)
"""Single edits, each statement justified by the comment line above it (paper 4.2.2)."""

SESSION_CONTEXT = "A person walks forward, swinging the arms."

def _names(count: int) -> tuple[str, ...]:
    return tuple(f"motion_{index}" for index in range(count))


SESSION_EXAMPLE: tuple[Example, ...] = (
    Example(
        instruction="Lift your right knee higher.",
        names=_names(1),
        program="""\
# the first edit of the session: the input motion
load motion_0
# the right leg's step peaks when the right ankle is highest
let step = when right_ankle highest
# a higher knee is more hip flexion on that side
rotate right_hip flex a_lot at step
# the next free name
save motion_1
""",
    ),
    Example(
        instruction="Now raise your right arm out to the side in the middle.",
        names=_names(2),
        program="""\
# "now" adds to the last result, motion_1
load motion_1
# out to the side is abduction of the shoulder, at the middle frame
rotate right_shoulder abduct a_lot at middle
# the next free name
save motion_2
""",
    ),
    Example(
        instruction="No, your other arm.",
        names=_names(3),
        program="""\
# a correction of the last step: start again from what that step loaded, motion_1, not from
# motion_2, which has the wrong arm raised
load motion_1
# the same raise with the left shoulder
rotate left_shoulder abduct a_lot at middle
# the next free name
save motion_3
""",
    ),
    Example(
        instruction="Raise it forward, not out.",
        names=_names(4),
        program="""\
# another correction of the arm raise: again from motion_1, the motion before any arm edit
load motion_1
# forward is flexion of the shoulder
rotate left_shoulder flex a_lot at middle
# the next free name
save motion_4
""",
    ),
    Example(
        instruction="Also keep the left foot planted for the whole walk.",
        names=_names(5),
        program="""\
# "also" adds to the newest motion, motion_4 (knee lift and left arm forward)
load motion_4
# "planted" pins the foot in the world on every frame
fix left_ankle throughout
# the next free name
save motion_5
""",
    ),
    Example(
        instruction="Undo.",
        names=_names(6),
        navigation="UNDO",
    ),
    Example(
        instruction="Speed the whole thing up a little.",
        names=_names(7),
        program="""\
# the undo brought motion_4 back as motion_6, the newest motion: build on it
load motion_6
# "a little" faster over every frame
speed faster slightly throughout
# the next free name
save motion_7
""",
    ),
    Example(
        instruction="Undo that and make it a little slower instead.",
        names=_names(8),
        program="""\
# undo the speed-up and edit again in one step: load what the last step loaded, motion_6
load motion_6
# "a little" slower over every frame
speed slower slightly throughout
# the next free name
save motion_8
""",
    ),
    Example(
        instruction="Forget the arm changes, go back to just the knee lift.",
        names=_names(9),
        navigation="GO BACK TO motion_1",
    ),
    Example(
        instruction="Start over from the original and only lift the left knee.",
        names=_names(10),
        program="""\
# "start over from the original": motion_0, dropping every edit so far
load motion_0
# the left leg's step peaks when the left ankle is highest
let step = when left_ankle highest
# lifting the knee is hip flexion on that side
rotate left_hip flex at step
# the next free name
save motion_10
""",
    ),
    Example(
        instruction="Not that much.",
        names=_names(11),
        program="""\
# a correction of the size of the last edit: load what it loaded, motion_0, and redo it smaller
load motion_0
# the rest comes from the last program: the left step, at its peak
let step = when left_ankle highest
# only the size changes: less than moderate is slightly
rotate left_hip flex slightly at step
# the next free name
save motion_11
""",
    ),
    Example(
        instruction="Same for the right leg.",
        names=_names(12),
        program="""\
# "same for" adds to the newest motion, motion_11, which keeps the left knee lift
load motion_11
# the rest comes from the last program, on the right side: the right step, at its peak
let step = when right_ankle highest
# the same lift, the same size, with the right hip
rotate right_hip flex slightly at step
# the next free name
save motion_12
""",
    ),
    Example(
        instruction="At the end instead.",
        names=_names(13),
        program="""\
# "instead" corrects the last edit: load what it loaded, motion_11 (the left lift, no right one)
load motion_11
# only the time changes: the same right hip lift, now at the last frame
rotate right_hip flex slightly at end
# the next free name
save motion_13
""",
    ),
)
"""A session that teaches which motion to load (paper 4.2.3-4.2.4): build on the newest result,
redo a corrected step from the motion that step loaded, undo back to the one before (a reply of
its own when no edit comes with it), go back to a motion the user describes; a correction that
names only a size, a side or a time takes the rest from the last program."""

DECLINE_EXAMPLES: tuple[Example, ...] = (
    Example(
        context="A person waves with the right hand.",
        instruction="Wiggle your fingers as you wave.",
        decline=f"{CANNOT_REPLY} MEO has no finger joints; the hand is one joint (the wrist).\n"
                f"{NEAREST_REPLY} rotate the wrist, e.g. `rotate right_wrist flex slightly ...`.",
    ),
    Example(
        context="A person walks forward.",
        instruction="Play it backwards.",
        decline=f"{CANNOT_REPLY} a motion cannot be played backwards.\n"
                f"{NEAREST_REPLY} its speed can change (`speed slower ...`), or a pause can hold a "
                "pose (`pause at ... for 1s`).",
    ),
    Example(
        context="A person walks forward, swinging the arms.",
        instruction="Bigger arm swing, and smile.",
        decline=f"{CANNOT_REPLY} \"smile\": MEO has no face; the head is one joint.\n"
                f"{NEAREST_REPLY} the bigger arm swing alone (`scale arms throughout`), if asked "
                "without the smile.",
    ),
)
"""Requests MEO cannot express, whole or in one clause, and the replies that decline them."""


def all_examples() -> tuple[Example, ...]:
    """Every example with a program that the system prompt contains (navigation replies aside)."""
    return tuple(example for example in SINGLE_EXAMPLES + SESSION_EXAMPLE if example.program)


# What the words mean (written here; the word lists themselves come from the vocabulary) ------

_STATEMENT_FORMS: dict[str, tuple[str, str]] = {
    "rotate": (
        "rotate JOINT DIRECTION [AMOUNT] TIMING",
        "turns the joint part of the way from its current angle towards its anatomical limit in "
        "that direction",
    ),
    "translate": (
        "translate JOINT DIRECTION [AMOUNT] TIMING",
        "moves the joint by inverse kinematics; the direction is taken in the body's own frame at "
        "that moment (forward = where the body faces, left/right = the character's own, outward = "
        "away from the body's midline). Lowering the pelvis keeps grounded feet in place (a "
        "crouch); raising it lifts the whole body (a jump)",
    ),
    "place": (
        "place JOINT RELATION TARGET [AMOUNT] TIMING",
        "puts the joint in a spatial relation to TARGET (any joint word, or `ground`); the amount "
        "is the clearance between them",
    ),
    "fix": (
        "fix JOINT RANGE",
        "pins the joint where it already is in the world over the range (a planted foot)",
    ),
    "speed": (
        "speed TEMPO [AMOUNT] RANGE",
        "plays that stretch of the motion faster or slower; the rest keeps its timing, so the "
        "motion gets shorter or longer",
    ),
    "pause": (
        "pause at MOMENT for N frames",
        "holds the pose of that moment for N frames (or `for Ns`, seconds: `for 1s`, `for 0.5s`); "
        "the motion gets that much longer",
    ),
    "mirror": (
        "mirror LIMB [RANGE]",
        "the limb takes the mirrored movement of the opposite limb (\"do that with the other arm "
        "too\", \"swing both legs alike\"); with no range, the whole motion. `mirror body [RANGE]` "
        "mirrors the whole motion, left for right, its path too (\"kick with the left leg instead\": "
        "never `mirror left_leg` alone, which would make both legs kick)",
    ),
    "turn": (
        "turn JOINT DIRECTION [AMOUNT] TIMING",
        "turns the head, neck or a spine joint in the character's own frame (\"look over your left "
        "shoulder\", \"chin up\", \"look down\"); what hangs from it turns along. For a look, turn "
        "the head, and the chest (spine3) a little the same way for a bigger one",
    ),
    "lean": (
        "lean DIRECTION [AMOUNT] TIMING",
        "tilts the upper body in the character's frame, the three spine joints sharing the angle "
        "(\"lean into the run\", \"lean back\", \"lean to your left\"); the legs and feet stay",
    ),
    "scale": (
        "scale PART [AMOUNT] RANGE",
        "makes the movement of PART bigger or smaller about its own smooth path over the range: a "
        "joint, a group or a limb (\"bigger arm swing\": `scale arms`), `body` or `path` (below). "
        "A factor above 1 enlarges, below 1 calms (`by 0.7x`); feet the motion plants stay planted",
    ),
}

_SCALE_WHOLE_MEANINGS: dict[str, str] = {
    "body": "every joint's movement and the bounce of the pelvis: \"more energy\", \"calmer\" "
            "(`scale body by 0.7x`)",
    "path": "the distance travelled, the steps with it: \"longer strides\", \"cover more "
            "ground\" (`scale path by 1.3x`); below 1, shorter strides",
}

_TURN_DIRECTION_MEANINGS: dict[str, str] = {
    "left": "about the vertical, toward the character's own left",
    "right": "about the vertical, toward the character's own right",
    "up": "tips up about the character's left-right axis (chin up, look up)",
    "down": "tips down about the same axis (look down)",
}

_LEAN_DIRECTION_MEANINGS: dict[str, str] = {
    "forward": "the chest toward where the body faces",
    "backward": "the chest away from where the body faces",
    "left": "toward the character's own left",
    "right": "toward the character's own right",
}

_CONTACT_MEANINGS: dict[str, str] = {
    "lands": "the first frame on which the foot F is planted after frames off the floor (a "
             "touch-down, \"as the left foot lands\")",
    "lifts": "the first frame on which the foot F is off the floor after frames planted (a "
             "take-off, \"as the right foot lifts\")",
}

_AMOUNT_MEANINGS: dict[str, str] = {
    "rotate": "fraction of the way from the current angle to the joint's limit",
    "translate": "distance moved",
    "place": "clearance between joint and target",
    "speed": "factor on the speed; the segment's duration is divided by it",
    "turn": "degrees turned",
    "lean": "degrees the chest tilts",
    "scale": "factor on the movement, or on the distance travelled",
}

_QUERY_MEANINGS: dict[str, str] = {
    "highest": "the frame where J is highest above the ground",
    "lowest": "the frame where J is lowest",
    "furthest_from_body": "the frame of the largest horizontal distance from J to the pelvis",
    "closest_to_body": "the frame of the smallest horizontal distance from J to the pelvis",
    "fastest": "the frame where J moves fastest",
}

_TIMING_FORMS: dict[str, tuple[str, str]] = {
    "at": ("at M", "the edited pose holds at moment M; the motion moves into and out of it "
                   "naturally. For a state (\"have your hand up at the end\")"),
    "starting": ("starting M", "a movement that begins at M and peaks at the joint's next "
                               "natural extremum, 5 to 30 frames later. For an action the user "
                               "asks to start there (\"jump now\", \"lift your foot here\")"),
    "from": ("from M1 to M2", "the edit holds on every frame from M1 to M2"),
    "throughout": ("throughout", "the same as `from start to end`"),
    "while": ("while F planted", "the first stretch of frames on which the foot F is planted, both "
                                 "ends included (\"while your right foot is down\"); "
                                 "`while F planted after M` (or `before M`, `between M1 and M2`) "
                                 "the first such stretch among those frames"),
}


# The prompt ---------------------------------------------------------------------------------


@functools.cache
def system_prompt() -> str:
    """The fixed instructions: the language, generated from its vocabulary and grammar, and the
    examples. The same text for every request, so that the API can cache it."""
    sections = [
        _INTRODUCTION.format(fence=FENCE, undo=UNDO_REPLY, go_back=GO_BACK_REPLY,
                             cannot=CANNOT_REPLY, nearest=NEAREST_REPLY),
        _program_shape(),
        _vocabulary_section(),
        _moments_section(),
        _timings_section(),
        _amounts_section(),
        _statements_section(),
        _grammar_section(),
        _choosing_the_motion(),
        _declining_section(),
        _single_examples_section(),
        _session_example_section(),
        _CLOSING.format(fence=FENCE),
    ]
    return "\n\n".join(section.strip("\n") for section in sections) + "\n"


def user_message(request: TranslationRequest) -> str:
    """The variable part of one request: everything the model needs to know about this step."""
    names = tuple(request.names) or ("motion_0",)
    next_name = request.next_name if request.names else _next_name(names)
    lines = [
        f"Context (what the original motion shows): {_one_line(request.context) or '(none given)'}",
        "",
        f"About the newest motion, {names[-1]}:",
        request.motion_context.strip() or "(no details)",
        "",
        f"Motions in this session: {', '.join(names)}. The newest is {names[-1]}.",
        "",
    ]
    if request.history:
        lines.append("The session so far, oldest first:")
        for number, turn in enumerate(request.history, 1):
            lines += ([""] if number > 1 else []) + _turn_lines(number, turn)
        last = request.history[-1]
        if not last.navigation:
            lines += ["", f"The last edit was step {len(request.history)}: it loaded {last.loaded} "
                          f"and saved {last.saved}. A correction of it (\"instead\", \"less\", "
                          f"\"no, ...\") loads {last.loaded} again and takes from its program "
                          f"what the correction does not change; an addition (\"more\", "
                          f"\"also\") loads {names[-1]}."]
    else:
        lines.append("The session so far: no edits yet.")
    lines += [
        "",
        f"Instruction: {_quote(request.instruction)}",
        "",
        f"Write the program for this instruction: load one of {', '.join(names)} and save "
        f"{next_name}. Reply with the program in one ```{FENCE} block. If MEO cannot express all "
        f"of it, reply {CANNOT_REPLY} ... {NEAREST_REPLY} ... instead.",
    ]
    return "\n".join(lines) + "\n"


def repair_message(error: str) -> str:
    """The user turn that sends a rejected program's error back to the model."""
    return (
        f"That program was rejected: {_one_line(error)}\n"
        f"Fix it and reply with the whole corrected program in one ```{FENCE} block."
    )


# Sections -------------------------------------------------------------------------------------

_INTRODUCTION = """\
You edit 3D character animation for a user, in conversation. The user describes a change to a
motion in plain words ("kick higher", "no, the other hand"); you answer with a short program in
MEO, a small motion-editing language described below. The program is parsed and checked, then
run by a motion editor. It is never run as Python or as any other language: write MEO only.

Reply with the program in one fenced block that starts with ```{fence} and ends with ```.
Before every statement write a comment line (starting with #) that says why the statement is
there: which motion you load and why, which joint and moment the words point to, why that amount.
Nothing outside the block is read. Two other replies exist, each the whole reply: going back
without an edit (`{undo}`, `{go_back} motion_K`) and declining what MEO cannot express
(`{cannot} ...` then `{nearest} ...`); both are described below.

Left and right are always the character's own left and right (its left hand, its left turn),
never the viewer's or the screen's; forward is where the character faces."""


def _program_shape() -> str:
    return f"""\
## Shape of a program

- One statement per line. Blank lines are allowed; `#` starts a comment that runs to the end of
  the line. Every word is lower case.
- The first statement is `load NAME`: the motion of the session to edit.
- Then optional `let NAME = MOMENT` lines, which name a moment for later statements, and one or
  more edit statements ({_ticked(v.EDIT_STATEMENTS)}). All edits of one program apply together to
  the loaded motion.
- The last statement is `save NAME`, and NAME must be the next free name of the session: with
  motion_0 ... motion_N in the session, save motion_N+1, whichever motion was loaded.
- Frames are numbered from 0 at the motion's own frame rate; T is the number of frames. Seconds
  may be written where frames are counted: a number glued to `s` (`0.5s`, `1s`), turned into
  frames at the motion's rate.
- A name given with `let` is lower case letters, digits and underscores, and is not a word of the
  language (no joint, direction, keyword or other word listed below)."""


def _vocabulary_section() -> str:
    aliases = ", ".join(f"`{alias}` = {joint}" for alias, joint in v.JOINT_ALIASES.items())
    limbs = "\n".join(f"- `{limb}`: {', '.join(joints)}" for limb, joints in v.LIMBS.items())
    groups = "\n".join(f"- `{group}`: {', '.join(members)}" for group, members in v.GROUPS.items())
    rotatable = "\n".join(f"- {joint}: {', '.join(directions)}"
                          for joint, directions in v.ROTATABLE.items())
    turns = "\n".join(f"- `{word}`: {meaning}" for word, meaning in _checked(
        _TURN_DIRECTION_MEANINGS, v.TURN_DIRECTIONS, "turn direction"))
    leans = "\n".join(f"- `{word}`: {meaning}" for word, meaning in _checked(
        _LEAN_DIRECTION_MEANINGS, v.LEAN_DIRECTIONS, "lean direction"))
    wholes = "\n".join(f"- `{word}`: {meaning}" for word, meaning in _checked(
        _SCALE_WHOLE_MEANINGS, v.SCALE_WHOLES, "scale"))
    contact = _ticked(v.CONTACT_RELATIONS)
    return f"""\
## Words

Joints (the 22 body joints): {_ticked(v.JOINTS)}.
Other names for joints: {aliases}.
There are no fingers, toes, face, eyes or mouth: each hand is one joint (the wrist), each foot is
the ankle and the foot joint, and the face is part of the head.

Limbs, for `mirror` and `scale` (each with its joints, from the body outwards):
{limbs}

Groups: a pair written once, left then right. A statement on a group is the same statement on each
member (`rotate knees flex ...` bends both knees); `place` of a group on a group pairs them side by
side (`place hands on hips ...`: each hand on its own hip). {_ticked(v.LIMB_GROUPS)} are pairs of
limbs, for `scale` only.
{groups}

Directions for `rotate`: {_ticked(v.ROTATE_DIRECTIONS)}.
A joint rotates only in the directions it has a limit for:
{rotatable}

Directions for `translate`: {_ticked(v.TRANSLATE_DIRECTIONS)}.
Joints that `translate`, `place` and `fix` move: {_ticked(v.EFFECTORS)} (or their other names).
To bend any other joint, rotate it.

Joints that `turn` takes: {_ticked(v.TURNABLE)} (the limbs' joints have `rotate`).
Directions for `turn`, in the character's own frame (never the viewer's):
{turns}

`lean` takes no joint: it tilts {', '.join(v.LEAN_JOINTS)} together. Directions for `lean`, in
the character's own frame:
{leans}

What `scale` takes: any joint, group or limb, or
{wholes}

Relations for `place`: {_ticked(v.RELATIONS)}. {contact} means touching and takes no amount.
Tempos for `speed`: {_ticked(v.TEMPOS)}.
Searches for `when J ...`: {_ticked(v.QUERIES)} ({_ticked(v.BODY_DISTANCE_QUERIES)} are measured
from the pelvis, so they do not fit the pelvis itself).
Foot contacts for `when F ...` and `while F planted`: {_ticked(v.CONTACTS)}, where F is one of
{_ticked(v.CONTACT_JOINTS)} (each stands for its whole foot).
Amount words: {_ticked(v.AMOUNT_LEVELS)} (no amount word means {v.DEFAULT_AMOUNT})."""


def _moments_section() -> str:
    queries = "\n".join(f"- `when J {query}`: {meaning}" for query, meaning in _checked(
        _QUERY_MEANINGS, v.QUERIES, "query"))
    contacts = "\n".join(f"- `when F {contact}`: {meaning}" for contact, meaning in _checked(
        _CONTACT_MEANINGS, v.CONTACTS, "contact"))
    return f"""\
## Moments

A moment M is one frame of the motion:
- `start`, `middle`, `end`: frame 0, frame T//2, frame T-1.
- `frame N`: frame N.
{queries}
- A search may be restricted: `when J Q before A`, `when J Q after A`, `when J Q between A and B`,
  where A and B are start, middle, end, frame N, a name, or one of those shifted.
{contacts}
- A contact is restricted the same way (`when F lands after A`, `when F lifts before A`). The
  k-th step is a chain of names: `let step1 = when left_ankle lands`, then
  `let step2 = when left_ankle lands after step1`.
- `NAME`: a moment named earlier with `let NAME = ...`.
- `A + N`, `A - N`: A shifted by N frames; `A + Ns`, `A - Ns`: shifted by N seconds (`kick + 0.5s`);
  both clamped to the motion. A search cannot be shifted or restricted by another search
  directly: name it with `let` first, then shift or restrict by the name.
Ties go to the earliest frame. Searching an empty set of frames, or a foot that never lands, lifts
or is planted where searched, is an error."""


def _timings_section() -> str:
    forms = "\n".join(f"- `{form}`: {meaning}." for form, meaning in (
        _TIMING_FORMS[key] for key in _keys_of(_TIMING_FORMS, v.MOMENT_TIMINGS + v.RANGE_TIMINGS,
                                               "timing")))
    moment = " or ".join(f"`{_TIMING_FORMS[key][0]}`" for key in v.MOMENT_TIMINGS)
    ranged = " or ".join(f"`{_TIMING_FORMS[key][0]}`" for key in v.RANGE_TIMINGS)
    return f"""\
## Timing of an edit

{forms}
TIMING below is any of these; RANGE is {ranged} only; {moment} name a single moment."""


def _amounts_section() -> str:
    rows = []
    for statement in _keys_of(_AMOUNT_MEANINGS, tuple(v.AMOUNT_VALUES), "amount"):
        values = v.AMOUNT_VALUES[statement]
        cells = ", ".join(f"`{level}` {_format_amount(statement, values[level])}"
                          for level in v.AMOUNT_LEVELS)
        unit = v.AMOUNT_UNITS[statement]
        low, high = v.STATEMENT_LIMITS.get(statement, v.AMOUNT_LIMITS[unit])
        rows.append(f"- `{statement}` ({_AMOUNT_MEANINGS[statement]}): {cells}; exact: "
                    f"`by N{unit}`, N more than {low:g} and at most {high:g}")
    levels = v.AMOUNT_LEVELS
    return f"""\
## Amounts

Write `{levels[0]}` or `{levels[-1]}` after the direction, relation or tempo (after the part, for
`scale`), or nothing for {v.DEFAULT_AMOUNT} (`{v.DEFAULT_AMOUNT}` may also be written). What each
means:
{chr(10).join(rows)}
An exact amount is `by` a number (whole or decimal) glued to its unit: {_ticked(v.UNITS)}, each
only with its statement as above. A speed factor is above 1 for both tempos (`speed slower by 2x`
doubles the duration); a scale factor below 1 makes the movement smaller.
Map the user's words: "a little", "slightly", "a bit" -> {levels[0]}; plain requests ->
{v.DEFAULT_AMOUNT}; "a lot", "way", "much", "really" -> {levels[-1]}; "even more" after an edit
-> another edit of the same kind on the last result. For `scale`, "bigger", "more", "longer"
are a factor above 1 and "smaller", "calmer", "shorter" a factor below 1 (`by 0.7x`)."""


def _statements_section() -> str:
    lines = []
    for statement in _keys_of(_STATEMENT_FORMS, v.EDIT_STATEMENTS, "statement"):
        form, meaning = _STATEMENT_FORMS[statement]
        timings = " or ".join(f"`{_TIMING_FORMS[key][0]}`"
                              for key in v.STATEMENT_TIMINGS[statement])
        lines.append(f"- `{form}`: {meaning}. Timing: {timings}.")
    return "## Edit statements\n\n" + "\n".join(lines)


def _grammar_section() -> str:
    rules, terminals = _grammar_summary()
    return f"""\
## Grammar

The parser's rules (Lark EBNF, from grammar/meo.lark; quoted words are keywords, [x] is
optional, `?` and `_` prefixes only affect the tree):
```
{rules}
```
Word sets: {terminals}"""


def _choosing_the_motion() -> str:
    return f"""\
## Which motion to load

Every motion of a session is kept: motion_0 is the original and each step adds the next number.
Read the history of the session and choose what to load:
- By default, build on the newest motion: "now also ...", "higher", "more", "even higher", "even
  more", "same for the left leg" (an addition), "good, next ...".
- A correction of the last edit replaces it: "instead", "less", "not that much", "too much",
  "no, ...", "not out, forward", "at the end, not the middle", "only the left one". Load the
  motion the last edit loaded (its `load` line, in the history below), not the newest, and write
  the corrected edit, so the mistaken edit is not kept.
- A follow-up that names only a side, a time or a size ("same for the left leg", "only the left
  one", "at the end instead", "less", "more") takes everything else from the last edit's program
  (its joints, directions, moments, timing and amount) and changes just what it names: "less" is
  the last program with a smaller amount, "at the end instead" the same edit at `end`.
- "Undo that and ..." with a new edit: load the motion the last step loaded (the one before the
  newest) and write the new edit.
- "Start over" or "from the original" with a new edit loads motion_0; the user may also describe
  or name an earlier motion.
Whatever you load, save the next free name.

Going back with no new edit is not a program (a program must edit something). When the
instruction only asks to go back, reply with one line and no program:
- `{UNDO_REPLY}` for "undo", "take that back": the session brings back the motion before the
  newest one;
- `{GO_BACK_REPLY} motion_K` to bring back motion_K ("go back to the original" is
  `{GO_BACK_REPLY} motion_0`; "go back to before the arm edits" names the motion that had none).
The session saves the motion it brings back under the next free name; that copy is then the
newest motion, and later edits build on it.

Use the context string to know which side or limb the user means ("kick higher" on a right-leg
kick moves the right leg), and the facts about the motion (frames, notable moments) to pick
moments: search with `when` rather than guessing frame numbers, unless the user names a frame or
the viewer's frame."""


def _declines_list() -> str:
    """What meojax cannot do, one line each, from the table the offline translator refuses by
    (`translate.declines.DECLINES`): one table, two translators."""
    from .declines import DECLINES

    return "\n".join(f"- {d.cannot}; the nearest: {d.nearest}" for d in DECLINES)


def _declining_section() -> str:
    parts = [f"""\
## When MEO cannot do it

A program must do everything the instruction asks, every clause of it. Some requests ask for what
MEO cannot express, such as fingers, toes or facial expressions (smile, blink, open the mouth),
and these (each with the nearest thing meojax can do):
{_declines_list()}
When the instruction, or any one clause of it, is like that, do not write a program that does the
rest or something else instead: decline the whole request with this reply, and nothing else:
```
{CANNOT_REPLY} <what cannot be done, naming the clause>
{NEAREST_REPLY} <the nearest thing meojax can do, with the statement it would use>
```
Never drop part of a request in silence, and never stand in a different edit for the one asked.
Decline only when MEO cannot express the request; an edit that MEO can say, however large, is a
program. Examples:"""]
    for example in DECLINE_EXAMPLES:
        parts.append(f"Context: {example.context}\nInstruction: {_quote(example.instruction)}\n"
                     f"{example.decline}")
    return "\n\n".join(parts)


def _single_examples_section() -> str:
    parts = ["## Examples of single edits"]
    for example in SINGLE_EXAMPLES:
        parts.append(f"Context: {example.context}\nInstruction: {_quote(example.instruction)}\n"
                     f"{_fenced(example.program)}")
    return "\n\n".join(parts)


def _session_example_section() -> str:
    parts = [f"## An example session\n\nContext: {SESSION_CONTEXT}"]
    for number, example in enumerate(SESSION_EXAMPLE, 1):
        reply = example.navigation or _fenced(example.program)
        parts.append(f"Step {number}, with {', '.join(example.names)} in the session. "
                     f"Instruction: {_quote(example.instruction)}\n{reply}")
    return "\n\n".join(parts)


_CLOSING = """\
## If a program is rejected

When a program fails to parse, to check, or to fit the motion, you get the error message, with
its line and column and usually a suggestion. Reply with the whole corrected program, again in one
```{fence} block, with its comments. A rejected program is a mistake to fix, not a reason to
decline: decline only when the request itself is beyond MEO."""


# Helpers --------------------------------------------------------------------------------------


def _grammar_summary() -> tuple[str, str]:
    """The rules of grammar/meo.lark with keyword terminals spelled as words, and its word sets."""
    text = GRAMMAR_PATH.read_text(encoding="utf-8")
    lines = text.splitlines()
    begin = next(i for i, line in enumerate(lines) if line.startswith("start:"))
    terminal = re.compile(r"[A-Z_][A-Z_]*(\.\d+)?:")  # the first terminal ends the rules
    end = next(i for i, line in enumerate(lines) if i > begin and terminal.match(line))
    rules = []
    for line in lines[begin:end]:
        line = re.sub(r"\s*//.*", "", line)
        if not line.strip():
            continue
        line = re.sub(r"\s*->\s*\w+", "", line)
        line = re.sub(r"\b_[A-Z]+\b", lambda m: f'"{KEYWORD_TERMINALS[m.group()]}"'
                      if m.group() in KEYWORD_TERMINALS else m.group(), line)
        line = line.replace("_NL", "NEWLINE")
        rules.append(line.rstrip())
    directions = v.ROTATE_DIRECTIONS + v.TRANSLATE_DIRECTIONS + v.TURN_DIRECTIONS + v.LEAN_DIRECTIONS
    word_sets = {
        "JOINT": v.JOINT_WORDS, "LIMB": tuple(v.LIMBS), "GROUP": tuple(v.GROUPS),
        "DIRECTION": tuple(dict.fromkeys(directions)), "RELATION": v.RELATIONS,
        "QUERY": v.QUERIES, "CONTACT": v.CONTACTS, "TEMPO": v.TEMPOS, "AMOUNT": v.AMOUNT_LEVELS,
        "UNIT": v.UNITS,
    }
    described = [f"{name} = one of {', '.join(words)}" for name, words in word_sets.items()]
    for name, meaning in (("NAME", "a name"), ("INT", "a whole number"),
                          ("DECIMAL", "a decimal number"), ("SECONDS", "seconds"),
                          ("SIGN", "a sign")):
        match = re.search(rf"^{name}(?:\.\d+)?:\s*(.+)$", text, re.MULTILINE)
        if match:
            described.append(f"{name} = {meaning}, {match.group(1).strip()}")
    return "\n".join(rules), "; ".join(described) + "."


def _format_amount(statement: str, value: float) -> str:
    unit = v.AMOUNT_UNITS[statement]
    if unit == "cm":
        return f"= {value * 100:g} cm"
    if unit == "x":
        return f"= x{value:g}"
    if statement == "rotate":  # a named rotation is a fraction of the way to the joint's limit
        return f"= {value:g} of the way ({value * 100:g}%)"
    return f"= {value:g} deg"


def _keys_of(table: dict, words: tuple[str, ...], what: str) -> tuple[str, ...]:
    """`words`, after checking that `table` explains exactly them (so a word added to the
    vocabulary without an explanation here fails loudly instead of vanishing from the prompt)."""
    if set(table) != set(words):
        raise RuntimeError(f"prompt.py explains the {what} words {sorted(table)} but the language "
                           f"has {sorted(words)}")
    return tuple(words)


def _checked(table: dict[str, str], words: tuple[str, ...], what: str) -> list[tuple[str, str]]:
    return [(word, table[word]) for word in _keys_of(table, words, what)]


def _ticked(words) -> str:
    return ", ".join(f"`{word}`" for word in words)


def _fenced(program: str) -> str:
    return f"```{FENCE}\n{program.rstrip()}\n```"


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _quote(text: str) -> str:
    return '"' + _one_line(text).replace('"', "'") + '"'


def _next_name(names: tuple[str, ...]) -> str:
    indices = [int(m.group(1)) for name in names if (m := re.fullmatch(r"motion_(\d+)", name))]
    return f"motion_{max(indices, default=-1) + 1}"


def _turn_lines(number: int, turn: Turn) -> list[str]:
    head = f"Step {number}. Instruction: {_quote(turn.instruction)}"
    statements = [line for line in turn.program.splitlines()
                  if line.strip() and not line.lstrip().startswith("#")]
    if not statements:  # undo / go back: the session brought an earlier motion back
        went = f"No program ran: the session brought back {turn.loaded}"
        if turn.saved and turn.saved != turn.loaded:
            went += f" as {turn.saved}"
        return [head, went + "."]
    return [head, f"Loaded {turn.loaded}, saved {turn.saved}, with:", _fenced(turn.program)]
