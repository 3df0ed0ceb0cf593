"""The syntax tree of an MEO program: frozen dataclasses, one per construct of docs/language.md.

Every node carries the line and column of its first token, for error messages. Positions (and the
spelling of a joint alias) are left out of equality, so two programs are equal when they mean the
same thing: that is what makes `parse(program.to_text()) == program` hold.

`to_text()` prints the canonical form: one statement per line, single spaces, canonical joint
names, no comments.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from decimal import Decimal
from typing import ClassVar


@dataclass(frozen=True)
class Node:
    line: int = dataclasses.field(default=0, compare=False, repr=False, kw_only=True)
    """1-based line of the node's first token; 0 for a node built in code."""
    column: int = dataclasses.field(default=0, compare=False, repr=False, kw_only=True)
    """1-based column of the node's first token; 0 for a node built in code."""

    def to_text(self) -> str:
        raise NotImplementedError


def _words(*parts: str) -> str:
    return " ".join(part for part in parts if part)


# Words that the checks may reject, so they keep their own position ---------------------------


@dataclass(frozen=True)
class Joint(Node):
    name: str
    """Canonical joint name, one of `JOINTS` (aliases such as `waist` are resolved)."""
    written: str = dataclasses.field(default="", compare=False, repr=False)
    """The name as the program spelled it (`waist`), for messages; empty when built in code."""

    def to_text(self) -> str:
        return self.name


@dataclass(frozen=True)
class Group(Node):
    name: str
    """One of `vocabulary.GROUPS`: a pair of joints (or of limbs) written once."""

    @property
    def members(self) -> tuple[str, ...]:
        """The group's joints (or limbs), left then right."""
        from .vocabulary import GROUPS

        return GROUPS[self.name]

    def to_text(self) -> str:
        return self.name


@dataclass(frozen=True)
class BodyPart(Node):
    name: str
    """What `scale` takes besides a joint or group: a limb (`left_arm`), `body` or `path`."""

    def to_text(self) -> str:
        return self.name


@dataclass(frozen=True)
class Direction(Node):
    name: str
    """A rotate or translate direction; the checks make sure it fits its statement."""

    def to_text(self) -> str:
        return self.name


@dataclass(frozen=True)
class Ground(Node):
    """The floor, as the target of `place`."""

    def to_text(self) -> str:
        return "ground"


# Moments -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Start(Node):
    """Frame 0."""

    def to_text(self) -> str:
        return "start"


@dataclass(frozen=True)
class Middle(Node):
    """Frame T // 2 of a T-frame motion."""

    def to_text(self) -> str:
        return "middle"


@dataclass(frozen=True)
class End(Node):
    """Frame T - 1 of a T-frame motion."""

    def to_text(self) -> str:
        return "end"


@dataclass(frozen=True)
class FrameAt(Node):
    frame: int
    """0-based frame index at the loaded motion's frame rate."""

    def to_text(self) -> str:
        return f"frame {self.frame}"


@dataclass(frozen=True)
class NamedMoment(Node):
    name: str
    """A name bound earlier by `let`."""

    def to_text(self) -> str:
        return self.name


@dataclass(frozen=True)
class Shifted(Node):
    moment: Point
    """The moment being shifted (a search must be named with `let` before it can be shifted)."""
    offset: int
    """Frames to add (negative: earlier); the result is clamped to the motion. 0 where the shift
    is written in seconds."""
    seconds: float | None = None
    """The shift in seconds (negative: earlier), as written (`kick + 0.5s`), turned into frames at
    the loaded motion's frame rate; None where it is written in frames."""

    def to_text(self) -> str:
        if self.seconds is not None:
            sign = "-" if self.seconds < 0 else "+"
            return f"{self.moment.to_text()} {sign} {_number_text(abs(self.seconds))}s"
        sign = "-" if self.offset < 0 else "+"
        return f"{self.moment.to_text()} {sign} {abs(self.offset)}"


@dataclass(frozen=True)
class Before(Node):
    moment: Anchor
    """The search keeps the frames before this moment."""

    def to_text(self) -> str:
        return f"before {self.moment.to_text()}"


@dataclass(frozen=True)
class After(Node):
    moment: Anchor
    """The search keeps the frames after this moment."""

    def to_text(self) -> str:
        return f"after {self.moment.to_text()}"


@dataclass(frozen=True)
class Between(Node):
    start: Anchor
    """The search keeps the frames from this moment ..."""
    end: Anchor
    """... to this one."""

    def to_text(self) -> str:
        return f"between {self.start.to_text()} and {self.end.to_text()}"


@dataclass(frozen=True)
class Extremum(Node):
    joint: Joint
    """The joint whose trajectory is searched."""
    query: str
    """One of `QUERIES`: highest, lowest, furthest_from_body, closest_to_body, fastest."""
    restriction: Restriction | None = None
    """Which frames are searched; None: the whole motion. Ties go to the earliest frame."""

    def to_text(self) -> str:
        restriction = self.restriction.to_text() if self.restriction else ""
        return _words("when", self.joint.to_text(), self.query, restriction)


@dataclass(frozen=True)
class Contact(Node):
    joint: Joint
    """A foot joint (`vocabulary.CONTACT_JOINTS`): it stands for its foot."""
    event: str
    """One of `CONTACTS`: `lands` (the first frame planted after frames off the floor) or `lifts`
    (the first frame off the floor after frames planted)."""
    restriction: Restriction | None = None
    """Which frames are searched; None: the whole motion. The earliest such frame wins."""

    def to_text(self) -> str:
        restriction = self.restriction.to_text() if self.restriction else ""
        return _words("when", self.joint.to_text(), self.event, restriction)


# Timings -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class At(Node):
    keyword: ClassVar[str] = "at"
    moment: Moment
    """The edited pose holds at this frame; the motion moves into and out of it naturally."""

    def to_text(self) -> str:
        return f"{self.keyword} {self.moment.to_text()}"


@dataclass(frozen=True)
class Starting(Node):
    keyword: ClassVar[str] = "starting"
    moment: Moment
    """A sub-movement begins here and reaches the edited pose at the joint's next natural
    extremum (docs/language.md, "Timing of an edit")."""

    def to_text(self) -> str:
        return f"{self.keyword} {self.moment.to_text()}"


@dataclass(frozen=True)
class FromTo(Node):
    keyword: ClassVar[str] = "from"
    start: Moment
    """First frame of the range."""
    end: Moment
    """Last frame of the range."""

    def to_text(self) -> str:
        return f"{self.keyword} {self.start.to_text()} to {self.end.to_text()}"


@dataclass(frozen=True)
class Throughout(Node):
    """Every frame: `from start to end`."""

    keyword: ClassVar[str] = "throughout"

    def to_text(self) -> str:
        return self.keyword


@dataclass(frozen=True)
class WhilePlanted(Node):
    """The first stretch of frames on which a foot is planted, within the restriction's frames."""

    keyword: ClassVar[str] = "while"
    joint: Joint
    """A foot joint (`vocabulary.CONTACT_JOINTS`)."""
    restriction: Restriction | None = None
    """Which frames count; None: the whole motion."""

    def to_text(self) -> str:
        restriction = self.restriction.to_text() if self.restriction else ""
        return _words(self.keyword, self.joint.to_text(), "planted", restriction)


# Amounts -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class NamedAmount(Node):
    level: str
    """One of `AMOUNT_LEVELS`; its value depends on the statement (`AMOUNT_VALUES`)."""

    def to_text(self) -> str:
        return self.level


@dataclass(frozen=True)
class ExactAmount(Node):
    value: float
    """The number as written: centimetres, degrees or a speed factor."""
    unit: str
    """One of `UNITS`: cm, deg or x; the checks make sure it fits the statement."""

    def to_text(self) -> str:
        return f"by {_number_text(self.value)}{self.unit}"


def _number_text(value: float) -> str:
    # repr round-trips a float; Decimal spells it without an exponent, which the grammar lacks.
    return format(Decimal(repr(float(value))), "f").removesuffix(".0")


def _amount_text(amount: Amount | None) -> str:
    return amount.to_text() if amount else ""


# Statements ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Load(Node):
    keyword: ClassVar[str] = "load"
    name: str
    """The session motion to edit (`motion_0` is the input motion)."""

    def to_text(self) -> str:
        return f"{self.keyword} {self.name}"


@dataclass(frozen=True)
class Save(Node):
    keyword: ClassVar[str] = "save"
    name: str
    """The session name of the result: the next free `motion_N`."""

    def to_text(self) -> str:
        return f"{self.keyword} {self.name}"


@dataclass(frozen=True)
class Let(Node):
    keyword: ClassVar[str] = "let"
    name: str
    """The name being bound."""
    moment: Moment | Timing
    """What the name stands for. The grammar also admits a timing here (`let k = at kick`) so that
    the checks can explain the mistake; in a checked program it is a moment."""

    def to_text(self) -> str:
        return f"{self.keyword} {self.name} = {self.moment.to_text()}"


@dataclass(frozen=True)
class Rotate(Node):
    keyword: ClassVar[str] = "rotate"
    joint: Joint | Group
    """The joint to rotate."""
    direction: Direction
    """One of `ROTATE_DIRECTIONS` that the joint allows (`ROTATABLE`)."""
    amount: Amount | None
    """Fraction of the way to the joint's limit (named), or degrees (exact); None: not written,
    which means moderate."""
    timing: Timing
    """When the rotated pose holds."""

    def to_text(self) -> str:
        return _words(
            self.keyword, self.joint.to_text(), self.direction.to_text(), _amount_text(self.amount),
            self.timing.to_text(),
        )


@dataclass(frozen=True)
class Translate(Node):
    keyword: ClassVar[str] = "translate"
    joint: Joint | Group
    """The joint to move by inverse kinematics (one of `EFFECTORS`)."""
    direction: Direction
    """One of `TRANSLATE_DIRECTIONS`, in the body's frame at that moment."""
    amount: Amount | None
    """Distance: named, or centimetres (exact); None: not written, which means moderate."""
    timing: Timing
    """When the moved pose holds."""

    def to_text(self) -> str:
        return _words(
            self.keyword, self.joint.to_text(), self.direction.to_text(), _amount_text(self.amount),
            self.timing.to_text(),
        )


@dataclass(frozen=True)
class Place(Node):
    keyword: ClassVar[str] = "place"
    joint: Joint | Group
    """The joint to put in place (one of `EFFECTORS`)."""
    relation: str
    """One of `RELATIONS`; `on` means contact."""
    target: Joint | Group | Ground
    """What the joint is placed relative to."""
    amount: Amount | None
    """The clearance between joint and target: named, or centimetres (exact); None: not
    written, which means moderate."""
    timing: Timing
    """When the relation holds."""

    def to_text(self) -> str:
        return _words(
            self.keyword, self.joint.to_text(), self.relation, self.target.to_text(),
            _amount_text(self.amount), self.timing.to_text(),
        )


@dataclass(frozen=True)
class Fix(Node):
    keyword: ClassVar[str] = "fix"
    joint: Joint | Group
    """The joint that keeps its world position (one of `EFFECTORS`)."""
    timing: Timing
    """The range it is kept over (a range in a checked program)."""

    def to_text(self) -> str:
        return f"{self.keyword} {self.joint.to_text()} {self.timing.to_text()}"


@dataclass(frozen=True)
class Speed(Node):
    keyword: ClassVar[str] = "speed"
    tempo: str
    """`faster` or `slower`."""
    amount: Amount | None
    """Factor on the segment's speed: named, or `by Fx` (exact); None: not written, which means
    moderate."""
    timing: Timing
    """The segment to retime (a range in a checked program)."""

    def to_text(self) -> str:
        return _words(self.keyword, self.tempo, _amount_text(self.amount), self.timing.to_text())


@dataclass(frozen=True)
class Pause(Node):
    keyword: ClassVar[str] = "pause"
    timing: Timing
    """Where the pose is held (`at M` in a checked program)."""
    frames: int
    """How many frames longer the motion gets (0 where the length is written in seconds)."""
    seconds: float | None = None
    """The length in seconds as written (`for 1.5s`), in frames at the loaded motion's frame
    rate; None where it is written in frames."""

    def to_text(self) -> str:
        if self.seconds is not None:
            return f"{self.keyword} {self.timing.to_text()} for {_number_text(self.seconds)}s"
        return f"{self.keyword} {self.timing.to_text()} for {self.frames} frames"


@dataclass(frozen=True)
class Mirror(Node):
    keyword: ClassVar[str] = "mirror"
    limb: str
    """One of `LIMBS`: it takes the mirrored movement of the opposite limb; or `body`: the whole motion
    is mirrored, left for right, its path too."""
    timing: Timing | None = None
    """The range to mirror over (a range in a checked program); None: the whole motion."""

    def to_text(self) -> str:
        return _words(self.keyword, self.limb, self.timing.to_text() if self.timing else "")


@dataclass(frozen=True)
class Turn(Node):
    keyword: ClassVar[str] = "turn"
    joint: Joint | Group
    """The joint to turn (one of `TURNABLE`): it and what hangs from it turn together."""
    direction: Direction
    """One of `TURN_DIRECTIONS`, in the character's frame: left and right about the vertical, up and
    down about the character's left-right axis."""
    amount: Amount | None
    """Degrees: named, or exact; None: not written, which means moderate."""
    timing: Timing
    """When the turned pose holds."""

    def to_text(self) -> str:
        return _words(
            self.keyword, self.joint.to_text(), self.direction.to_text(), _amount_text(self.amount),
            self.timing.to_text(),
        )


@dataclass(frozen=True)
class Lean(Node):
    keyword: ClassVar[str] = "lean"
    direction: Direction
    """One of `LEAN_DIRECTIONS`, in the character's frame."""
    amount: Amount | None
    """Degrees the chest tilts, shared by the spine's joints: named, or exact; None: moderate."""
    timing: Timing
    """When the leaning pose holds."""

    def to_text(self) -> str:
        return _words(self.keyword, self.direction.to_text(), _amount_text(self.amount), self.timing.to_text())


@dataclass(frozen=True)
class Scale(Node):
    keyword: ClassVar[str] = "scale"
    part: Joint | Group | BodyPart
    """Whose movement is scaled: a joint, a group, a limb, `body` or `path`."""
    amount: Amount | None
    """The factor on the movement about its own smooth path (on the distance travelled, for
    `path`): named (larger), or `by Fx` (below 1: smaller); None: moderate."""
    timing: Timing
    """The range scaled (a range in a checked program)."""

    def to_text(self) -> str:
        return _words(self.keyword, self.part.to_text(), _amount_text(self.amount), self.timing.to_text())


@dataclass(frozen=True)
class Program(Node):
    statements: tuple[Statement, ...]
    """In source order. In a checked program: `load` first, `save` last, edits and lets between."""

    def to_text(self) -> str:
        return "".join(statement.to_text() + "\n" for statement in self.statements)

    @property
    def loaded(self) -> str:
        """The name of the motion the program edits (of a checked program)."""
        return next(s.name for s in self.statements if isinstance(s, Load))

    @property
    def saved(self) -> str:
        """The name the result is saved under (of a checked program)."""
        return next(s.name for s in self.statements if isinstance(s, Save))

    @property
    def moments(self) -> dict[str, Moment]:
        """The names bound by `let`, in order."""
        return {s.name: s.moment for s in self.statements if isinstance(s, Let)}

    @property
    def edits(self) -> tuple[Edit, ...]:
        """The edit statements, which apply to the loaded motion together."""
        return tuple(s for s in self.statements if not isinstance(s, (Load, Save, Let)))


Point = Start | Middle | End | FrameAt | NamedMoment
"""A moment written directly."""
Anchor = Point | Shifted
"""A moment that can bound a search (searches nest through `let`, not inline)."""
Moment = Anchor | Extremum | Contact
Restriction = Before | After | Between
Timing = At | Starting | FromTo | Throughout | WhilePlanted
Amount = NamedAmount | ExactAmount
Edit = Rotate | Translate | Place | Fix | Speed | Pause | Mirror | Turn | Lean | Scale
Statement = Load | Save | Let | Edit
