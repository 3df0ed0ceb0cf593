"""The words of the MEO language and what they stand for (docs/language.md, version 2).

This is the single source of truth for the vocabulary: the checks, the engine and the prompt given
to the language model read it from here, and `grammar/meo.lark` spells the same word sets
(tests/test_language.py checks that the two agree).
"""

from __future__ import annotations

from meojax.skeleton import JOINT_LIMITS, JOINTS

# Joints --------------------------------------------------------------------------------------

JOINT_ALIASES: dict[str, str] = {
    "waist": "pelvis",
    "chest": "spine3",
    "left_hand": "left_wrist",
    "right_hand": "right_wrist",
}
"""Other names a program may use for a joint -> the joint's name in `JOINTS`."""

JOINT_WORDS: tuple[str, ...] = JOINTS + tuple(JOINT_ALIASES)
"""Every word that names a joint."""

LIMBS: dict[str, tuple[str, ...]] = {
    "left_arm": ("left_collar", "left_shoulder", "left_elbow", "left_wrist"),
    "right_arm": ("right_collar", "right_shoulder", "right_elbow", "right_wrist"),
    "left_leg": ("left_hip", "left_knee", "left_ankle", "left_foot"),
    "right_leg": ("right_hip", "right_knee", "right_ankle", "right_foot"),
}
"""Limb (for `mirror` and `scale`) -> its joints, from the body outwards."""

GROUPS: dict[str, tuple[str, ...]] = {
    "hands": ("left_wrist", "right_wrist"),
    "wrists": ("left_wrist", "right_wrist"),
    "feet": ("left_foot", "right_foot"),
    "ankles": ("left_ankle", "right_ankle"),
    "knees": ("left_knee", "right_knee"),
    "hips": ("left_hip", "right_hip"),
    "shoulders": ("left_shoulder", "right_shoulder"),
    "elbows": ("left_elbow", "right_elbow"),
    "collars": ("left_collar", "right_collar"),
    "arms": ("left_arm", "right_arm"),
    "legs": ("left_leg", "right_leg"),
}
"""A pair written once -> its members, left then right: a statement on a group is the same statement
on each member (`place hands on hips`: each hand on its own side's hip). `arms` and `legs` are pairs
of limbs, for `scale`."""

LIMB_GROUPS: tuple[str, ...] = ("arms", "legs")
"""The groups whose members are limbs rather than joints."""

# Directions ----------------------------------------------------------------------------------

ROTATE_DIRECTIONS: tuple[str, ...] = ("flex", "extend", "abduct", "adduct", "twist_in", "twist_out")
TRANSLATE_DIRECTIONS: tuple[str, ...] = (
    "up", "down", "forward", "backward", "left", "right", "outward", "inward",
)
"""Taken in the body's frame at that moment: forward = facing, outward = away from the midline."""

ROTATABLE: dict[str, tuple[str, ...]] = {
    joint: directions
    for joint in JOINTS
    if (directions := tuple(d for d in ROTATE_DIRECTIONS if (joint, d) in JOINT_LIMITS))
}
"""Joint -> the directions it can rotate in. A `rotate` moves a joint a fraction of the way to its
anatomical limit, so a direction is allowed exactly where the skeleton has a limit for it."""

EFFECTORS: tuple[str, ...] = (
    "pelvis", "left_ankle", "right_ankle", "left_foot", "right_foot", "head", "left_wrist",
    "right_wrist",
)
"""The joints that inverse kinematics moves to a target: what `translate`, `place` and `fix` take."""

TURN_DIRECTIONS: tuple[str, ...] = ("left", "right", "up", "down")
"""Where `turn` points a joint, in the character's frame: left and right about the vertical, up and
down about the character's left-right axis (the character's own left, never the viewer's)."""

TURNABLE: tuple[str, ...] = ("spine1", "spine2", "spine3", "neck", "head")
"""The joints `turn` takes: the spine, neck and head (the limbs have `rotate`)."""

LEAN_DIRECTIONS: tuple[str, ...] = ("forward", "backward", "left", "right")
"""Where `lean` tilts the upper body, in the character's frame."""

LEAN_JOINTS: tuple[str, ...] = ("spine1", "spine2", "spine3")
"""The joints a `lean` shares its angle between, from the pelvis up."""

SCALE_WHOLES: tuple[str, ...] = ("body", "path")
"""What `scale` takes besides joints, groups and limbs: every joint's movement and the bounce of
the pelvis (`body`), and the distance travelled, with the feet's steps (`path`)."""

# Moments, relations, speed -------------------------------------------------------------------

QUERIES: tuple[str, ...] = ("highest", "lowest", "furthest_from_body", "closest_to_body", "fastest")
"""What `when J ...` searches for."""

CONTACTS: tuple[str, ...] = ("lands", "lifts")
"""What `when J ...` searches for in a foot's contact with the floor: the first frame planted after
frames off the floor (`lands`), the first frame off it after frames planted (`lifts`)."""

CONTACT_JOINTS: tuple[str, ...] = ("left_ankle", "right_ankle", "left_foot", "right_foot")
"""The joints whose contacts `lands`, `lifts` and `while J planted` read: each stands for its foot."""

BODY_DISTANCE_QUERIES: tuple[str, ...] = ("furthest_from_body", "closest_to_body")
"""Queries measured as the horizontal distance to the pelvis, so meaningless for the pelvis."""

RELATIONS: tuple[str, ...] = (
    "above", "below", "in_front_of", "behind", "beside", "towards", "away_from", "on",
)
"""How `place` relates a joint to its target."""

CONTACT_RELATIONS: tuple[str, ...] = ("on",)
"""Relations that mean touching: they have no clearance, so they take no amount."""

TEMPOS: tuple[str, ...] = ("faster", "slower")
"""What `speed` does to its segment."""

# Amounts -------------------------------------------------------------------------------------

AMOUNT_LEVELS: tuple[str, ...] = ("slightly", "moderate", "a_lot")
"""Named amounts."""

DEFAULT_AMOUNT = "moderate"
"""The level of an amount that is not written."""

AMOUNT_VALUES: dict[str, dict[str, float]] = {
    # Fraction of the way from the current angle to the joint's limit in that direction.
    "rotate": {"slightly": 0.25, "moderate": 0.5, "a_lot": 0.85},
    # Metres.
    "translate": {"slightly": 0.10, "moderate": 0.25, "a_lot": 0.40},
    # The clearance between joint and target, in metres: a placement is a translation to a target.
    "place": {"slightly": 0.10, "moderate": 0.25, "a_lot": 0.40},
    # Factor on the segment's speed (its duration is divided by it).
    "speed": {"slightly": 1.25, "moderate": 1.5, "a_lot": 2.0},
    # Degrees, in the character's frame.
    "turn": {"slightly": 15.0, "moderate": 30.0, "a_lot": 60.0},
    "lean": {"slightly": 8.0, "moderate": 15.0, "a_lot": 30.0},
    # Factor on the movement about its own smooth path (or on the distance travelled).
    "scale": {"slightly": 1.25, "moderate": 1.5, "a_lot": 2.0},
}
"""Statement -> named amount -> value."""

UNITS: tuple[str, ...] = ("cm", "deg", "x")
"""Units of an exact amount (`by 12cm`, `by 30deg`, `by 1.5x`)."""

AMOUNT_UNITS: dict[str, str] = {
    "rotate": "deg", "translate": "cm", "place": "cm", "speed": "x", "turn": "deg", "lean": "deg", "scale": "x",
}
"""Statement -> the one unit its exact amounts are written in."""

AMOUNT_LIMITS: dict[str, tuple[float, float]] = {"cm": (0.0, 500.0), "deg": (0.0, 360.0), "x": (1.0, 20.0)}
"""Unit -> (low, high): an exact amount must be more than low and at most high. 5 m is more than any
joint can move; 360 degrees is a whole turn; a segment 20 times faster or slower is the most a
retime can ask before the segment shrinks to a frame or outgrows the motion."""

STATEMENT_LIMITS: dict[str, tuple[float, float]] = {"turn": (0.0, 120.0), "lean": (0.0, 60.0), "scale": (0.0, 4.0)}
"""Statements whose exact amounts have bounds of their own, (low, high) as `AMOUNT_LIMITS`: a turn
of the head or spine past 120 degrees, or a lean past 60, is not a pose; `scale` takes factors
below 1 too (a calmer movement), up to 4."""

# Statements and timings ----------------------------------------------------------------------

EDIT_STATEMENTS: tuple[str, ...] = (
    "rotate", "translate", "place", "fix", "speed", "pause", "mirror", "turn", "lean", "scale",
)
STATEMENTS: tuple[str, ...] = ("load", "save", "let") + EDIT_STATEMENTS

MOMENT_TIMINGS: tuple[str, ...] = ("at", "starting")
"""Timings that name one moment (`at M`, `starting M`)."""
RANGE_TIMINGS: tuple[str, ...] = ("from", "throughout", "while")
"""Timings that name a range of frames (`from M1 to M2`, `throughout`, `while J planted`)."""

STATEMENT_TIMINGS: dict[str, tuple[str, ...]] = {
    "rotate": MOMENT_TIMINGS + RANGE_TIMINGS,
    "translate": MOMENT_TIMINGS + RANGE_TIMINGS,
    "place": MOMENT_TIMINGS + RANGE_TIMINGS,
    "fix": RANGE_TIMINGS,
    "speed": RANGE_TIMINGS,
    "pause": ("at",),
    "mirror": RANGE_TIMINGS,
    "turn": MOMENT_TIMINGS + RANGE_TIMINGS,
    "lean": MOMENT_TIMINGS + RANGE_TIMINGS,
    "scale": RANGE_TIMINGS,
}
"""Edit statement -> the timings it accepts, by their first word."""

KEYWORDS: tuple[str, ...] = STATEMENTS + (
    "when", "before", "after", "between", "and", "start", "middle", "end", "frame", "at",
    "starting", "from", "to", "throughout", "for", "frames", "by", "ground", "while", "planted", "body",
    "path",
)
"""The words that give a program its structure (as opposed to the word sets above)."""

RESERVED: frozenset[str] = frozenset(
    KEYWORDS + JOINT_WORDS + tuple(LIMBS) + tuple(GROUPS) + ROTATE_DIRECTIONS + TRANSLATE_DIRECTIONS + QUERIES
    + CONTACTS + RELATIONS + TEMPOS + AMOUNT_LEVELS + UNITS
)
"""Words that cannot name a moment: the grammar reads them as themselves."""
