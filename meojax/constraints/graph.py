"""A checked MEO program as a constraint graph: the moments it names and what it asks of the motion.

`compile_program` turns the syntax tree into typed, frozen nodes that no longer depend on how the
program was written: amounts are numbers (docs/language.md, "Amounts", values from
`vocabulary.AMOUNT_VALUES`), `throughout` and a `mirror` without a range are the range from start
to end, and every moment the program writes, inline or named, is one `MomentNode`.

Moments are keyed by name: a `let` node by the name it binds, an inline moment by its canonical
text (`kick + 5`, `frame 40`, `when right_wrist fastest before kick`). A moment used twice is one
node, so it is resolved once. `ConstraintGraph.moments` is in dependency order (every node after
the nodes it depends on), which is the order `meojax.constraints.resolve` resolves them in.

Nothing here looks at a motion; `meojax.constraints.plan` turns the graph into frames.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from meojax.errors import EditError
from meojax.language.ast import (
    After, At, Before, BodyPart, Between, Contact, Edit, End, ExactAmount, Extremum, Fix, FromTo, Ground, Group,
    Joint, Lean, Let, Load, Mirror, Moment, NamedAmount, NamedMoment, Pause, Place, Program, Rotate, Save, Scale,
    Shifted, Speed, Start, Starting, Throughout, Timing, Translate, Turn, WhilePlanted,
)
from meojax.language.vocabulary import (
    AMOUNT_VALUES, CONTACT_RELATIONS, DEFAULT_AMOUNT, LEAN_JOINTS, LIMBS,
)
from meojax.skeleton import JOINTS

# Moments -------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class MomentNode:
    """A moment of the program: a name bound by `let`, or a moment written inline in a statement.

    It resolves to one frame of the loaded motion once the moments it depends on have.
    """

    name: str
    """The key of the node: the `let` name, or the moment's canonical text when written inline."""
    moment: Moment
    """The syntax of the moment (for a `let`, the expression it binds)."""
    depends_on: tuple[str, ...]
    """Names of the moment nodes this one needs first: the moment a shift starts from, the
    bounds of a search's restriction, the name a `let` renames."""
    line: int
    """Source line of the statement that first uses (or, for a `let`, binds) the moment."""
    bound_by_let: bool
    """True for a `let` name, False for an inline moment."""


def moment_key(moment: Moment) -> str:
    """The node name of a moment written in a statement: a reference to a `let` is that let's
    node, anything else its canonical text (which never collides with a name: names are single
    words that are not words of the language)."""
    return moment.to_text()


@dataclass(frozen=True)
class StanceEdge:
    """One end of a `while J planted` range, as a moment: its first or last frame."""

    timing: WhilePlanted
    edge: str
    """`first` or `last`."""

    def to_text(self) -> str:
        return f"the {self.edge} frame {self.timing.to_text()}"


def _sub_moments(moment: Moment | StanceEdge) -> tuple[Moment, ...]:
    """The moments written inside `moment`, which it needs resolved first."""
    if isinstance(moment, Shifted):
        return (moment.moment,)
    if isinstance(moment, (Extremum, Contact, StanceEdge)):
        restriction = moment.timing.restriction if isinstance(moment, StanceEdge) else moment.restriction
        if isinstance(restriction, (Before, After)):
            return (restriction.moment,)
        if isinstance(restriction, Between):
            return (restriction.start, restriction.end)
    return ()


# Timings -------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class AtTiming:
    """`at M`: the edited pose holds at the one frame M."""

    moment: str
    """Name of the moment node."""


@dataclass(frozen=True, kw_only=True)
class StartingTiming:
    """`starting M`: a sub-movement that begins at M and reaches the edited pose at the edited
    joint's next natural extremum (resolved by `meojax.constraints.moments.reached_frame`)."""

    moment: str
    """Name of the moment node where the sub-movement begins."""


@dataclass(frozen=True, kw_only=True)
class RangeTiming:
    """`from M1 to M2` (and `throughout` = `from start to end`, `while J planted` = from the first
    to the last frame of that stretch): every frame of the inclusive range."""

    first: str
    """Name of the moment node of the range's first frame."""
    last: str
    """Name of the moment node of the range's last frame (included)."""

    @property
    def moments(self) -> tuple[str, str]:
        return (self.first, self.last)


GraphTiming = AtTiming | StartingTiming | RangeTiming

WHOLE_MOTION = RangeTiming(first="start", last="end")
"""`throughout`, and the range of a `mirror` that names none."""


def _timing_moments(timing: GraphTiming) -> tuple[str, ...]:
    if isinstance(timing, RangeTiming):
        return timing.moments
    return (timing.moment,)


# Constraints ---------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class ConstraintNode:
    """What one edit statement asks of the motion. Subclasses add what is edited and how much."""

    line: int
    """Source line of the statement, for errors and explanations."""
    statement: str
    """The statement in canonical form (`translate right_ankle up a_lot at kick`)."""
    depends_on: tuple[str, ...]
    """Names of the moment nodes the statement needs, in source order."""

    @property
    def kind(self) -> str:
        """The statement's keyword: rotate, translate, place, fix, speed, pause or mirror."""
        return self.statement.split(" ", 1)[0]


@dataclass(frozen=True, kw_only=True)
class PoseConstraint(ConstraintNode):
    """A constraint on where one joint is (rotate, translate, place, fix)."""

    joint: str
    """Canonical name of the edited joint."""


@dataclass(frozen=True, kw_only=True)
class RotateNode(PoseConstraint):
    """`rotate J DIR [amount] TIMING`: J turns in DIR, either a fraction of the way from its
    current angle to its anatomical limit in that direction (`skeleton.JOINT_LIMITS`), or by a
    number of degrees. Exactly one of `fraction` and `degrees` is set."""

    direction: str
    """flex, extend, abduct, adduct, twist_in or twist_out."""
    fraction: float | None
    """Fraction of the way to the limit (0.25 / 0.5 / 0.85 for slightly / moderate / a_lot);
    None for an exact amount."""
    degrees: float | None
    """The exact angle (`by 30deg`); None for a named amount."""
    level: str | None
    """The named amount (slightly, moderate, a_lot); None for an exact amount."""
    timing: GraphTiming
    """When the rotated pose holds."""


@dataclass(frozen=True, kw_only=True)
class TranslateNode(PoseConstraint):
    """`translate J DIR [amount] TIMING`: J moves `metres` along DIR, taken in the body's frame at
    each frame it holds at (up = +y, forward = facing, left = the character's left, outward = away
    from the midline on J's side)."""

    direction: str
    """up, down, forward, backward, left, right, outward or inward."""
    metres: float
    """Distance (0.10 / 0.25 / 0.40 m for slightly / moderate / a_lot, or the exact cm / 100)."""
    level: str | None
    """The named amount; None for an exact amount."""
    timing: GraphTiming
    """When the moved pose holds."""


@dataclass(frozen=True, kw_only=True)
class PlaceNode(PoseConstraint):
    """`place J RELATION TARGET [amount] TIMING`: J stands in RELATION to TARGET with at least
    `clearance_m` between them (`on` is contact: clearance 0)."""

    relation: str
    """above, below, in_front_of, behind, beside, towards, away_from or on."""
    target: str
    """Canonical name of the target joint, or `ground`."""
    clearance_m: float
    """Clearance in metres (0.10 / 0.25 / 0.40 for slightly / moderate / a_lot, the exact cm / 100,
    0 for `on`)."""
    level: str | None
    """The named amount; None for an exact amount or `on`."""
    timing: GraphTiming
    """When the relation holds."""


@dataclass(frozen=True, kw_only=True)
class FixNode(PoseConstraint):
    """`fix J RANGE`: J keeps its world position over every frame of the range."""

    range: RangeTiming
    """The frames over which J stays put."""


@dataclass(frozen=True, kw_only=True)
class RetimeNode(ConstraintNode):
    """`speed faster|slower [amount] RANGE`: the segment plays `factor` times faster (its duration
    x 1/factor) or slower (its duration x factor); the rest keeps its timing, so the motion gets
    shorter or longer."""

    range: RangeTiming
    """The segment that is retimed."""
    tempo: str
    """faster or slower."""
    factor: float
    """The factor as written, above 1 (1.25 / 1.5 / 2 for slightly / moderate / a_lot, or exact)."""
    level: str | None
    """The named amount; None for an exact amount."""

    @property
    def duration_scale(self) -> float:
        """New duration of the segment over its old one."""
        return 1.0 / self.factor if self.tempo == "faster" else self.factor


@dataclass(frozen=True, kw_only=True)
class PauseNode(ConstraintNode):
    """`pause at M for N frames` (or `for S s`): the pose at M holds for N more frames; the motion
    gets N frames longer."""

    moment: str
    """Name of the moment node of the held frame."""
    frames: int
    """How many frames are added (at least 1); 0 where `seconds` is set."""
    seconds: float | None = None
    """The length written in seconds, in frames at the motion's rate once resolved; None: frames."""


@dataclass(frozen=True, kw_only=True)
class TurnNode(ConstraintNode):
    """`turn J DIR [amount] TIMING` and `lean DIR [amount] TIMING`: the joints turn about an axis of
    the character's frame (the vertical for left / right turns; the character's left-right axis
    for up / down turns and forward / backward leans; its forward axis for leans to the side), by
    `degrees` shared between them, and what hangs from them turns along."""

    joints: tuple[str, ...]
    """The turned joints, from the pelvis outwards (J; the spine's three for a lean)."""
    direction: str
    """left, right, up or down (turn); forward, backward, left or right (lean)."""
    degrees: float
    """The whole angle (named: `AMOUNT_VALUES["turn"]` / `["lean"]`)."""
    level: str | None
    """The named amount; None for an exact amount."""
    timing: GraphTiming
    """When the turned pose holds."""


@dataclass(frozen=True, kw_only=True)
class ScaleNode(ConstraintNode):
    """`scale PART [amount] RANGE`: over the range, the movement of PART about its own smooth path
    is `factor` times as large (each joint's local rotation, and for the pelvis and `body` the
    pelvis's height, about their smoothed curves); for `path`, the distance travelled is, the
    steps with it. Feet the source plants stay planted."""

    part: str
    """As written: a joint, a group, a limb, `body` or `path`."""
    joints: tuple[str, ...]
    """The joints whose rotations scale (none for `path`)."""
    root: bool
    """Whether the pelvis's height scales about its smooth path (the pelvis, `body`)."""
    path: bool
    """Whether the horizontal path scales (`path`)."""
    factor: float
    """The factor (1.25 / 1.5 / 2 for slightly / moderate / a_lot, or exact; below 1 calms)."""
    level: str | None
    """The named amount; None for an exact amount."""
    range: RangeTiming
    """The frames scaled."""


@dataclass(frozen=True, kw_only=True)
class MirrorNode(ConstraintNode):
    """`mirror LIMB [RANGE]`: over the range, LIMB takes the mirrored movement of the opposite
    limb (its local rotations become the reflected rotations of the other side)."""

    limb: str
    """left_arm, right_arm, left_leg or right_leg: the limb that changes; or `body`: every joint and
    the path, mirrored left for right about the character's facing at the range's first frame."""
    source: str
    """The opposite limb, whose movement is copied."""
    joints: tuple[str, ...]
    """The joints of `limb`, from the body outwards."""
    range: RangeTiming
    """The frames it holds over (the whole motion when the program names no range)."""


Constraint = (RotateNode | TranslateNode | PlaceNode | FixNode | RetimeNode | PauseNode | MirrorNode | TurnNode
              | ScaleNode)


@dataclass(frozen=True)
class ConstraintGraph:
    """The moments of a program and its constraints, ready to be resolved against a motion."""

    moments: dict[str, MomentNode]
    """Every moment the program names, by node name, in dependency order."""
    constraints: tuple[Constraint, ...]
    """One node per edit statement, in source order; all apply together."""
    loaded: str
    """The session motion the program edits."""
    saved: str
    """The session name of the result."""

    def dependency_order(self) -> tuple[str, ...]:
        """Moment names such that each comes after those it depends on (checked, not assumed)."""
        seen: set[str] = set()
        for name, node in self.moments.items():
            missing = [d for d in node.depends_on if d not in seen]
            if missing:
                raise ValueError(f"moment {name!r} comes before {', '.join(missing)}")
            seen.add(name)
        return tuple(self.moments)


# Compilation ---------------------------------------------------------------------------------


def compile_program(program: Program) -> ConstraintGraph:
    """The constraint graph of a checked program (`meojax.language.parse`).

    Raises EditError for the one thing that is valid syntax but has no meaning in the body's
    frame: `outward` / `inward` of a joint on the midline (pelvis, head).
    """
    moments: dict[str, MomentNode] = {}

    def add(moment: Moment, line: int) -> str:
        key = moment_key(moment)
        if isinstance(moment, NamedMoment) or key in moments:
            return key  # a `let` name is added by its let; a repeated moment is one node
        subs = tuple(add(sub, line) for sub in _sub_moments(moment))
        moments[key] = MomentNode(
            name=key, moment=moment, depends_on=subs, line=line, bound_by_let=False,
        )
        return key

    constraints: list[Constraint] = []
    for statement in program.statements:
        if isinstance(statement, Let):
            if isinstance(statement.moment, NamedMoment):
                depends = (statement.moment.name,)
            else:
                depends = tuple(add(sub, statement.line) for sub in _sub_moments(statement.moment))
            moments[statement.name] = MomentNode(
                name=statement.name, moment=statement.moment, depends_on=depends,
                line=statement.line, bound_by_let=True,
            )
        elif not isinstance(statement, (Load, Save)):
            for edit in expand_groups(statement):
                constraints.append(_compile_edit(edit, lambda m, s=statement: add(m, s.line)))
    return ConstraintGraph(
        moments=_in_dependency_order(moments), constraints=tuple(constraints),
        loaded=program.loaded, saved=program.saved,
    )


def _in_dependency_order(moments: dict[str, MomentNode]) -> dict[str, MomentNode]:
    ordered: dict[str, MomentNode] = {}

    def visit(name: str) -> None:
        if name in ordered:
            return
        for dependency in moments[name].depends_on:
            visit(dependency)
        ordered[name] = moments[name]

    for name in moments:
        visit(name)
    return ordered


_PLAIN_MOMENTS: dict[str, Moment] = {"start": Start(), "end": End()}


def expand_groups(edit: Edit) -> tuple[Edit, ...]:
    """A statement on a group as one statement per member, left then right (a group target pairs
    with a group joint side by side: `place hands on hips` puts each hand on its own hip)."""
    joint = getattr(edit, "joint", None)
    if not isinstance(joint, Group):
        return (edit,)
    out = []
    for k, member in enumerate(joint.members):
        changes = {"joint": Joint(member, line=joint.line, column=joint.column)}
        if isinstance(edit, Place) and isinstance(edit.target, Group):
            changes["target"] = Joint(edit.target.members[k], line=edit.target.line, column=edit.target.column)
        out.append(dataclasses.replace(edit, **changes))
    return tuple(out)


def scaled_joints(part: Joint | Group | BodyPart) -> tuple[tuple[str, ...], bool, bool]:
    """(joints whose rotations scale, whether the pelvis's height does, whether the path does)."""
    if isinstance(part, Joint):
        return (part.name,), part.name == "pelvis", False
    if isinstance(part, Group):
        members = [LIMBS.get(m, (m,)) for m in part.members]
        return tuple(j for m in members for j in m), False, False
    if part.name == "body":
        return JOINTS, True, False
    if part.name == "path":
        return (), False, True
    return LIMBS[part.name], False, False


def _timing(timing: Timing | None, add) -> GraphTiming:
    if isinstance(timing, WhilePlanted):
        return RangeTiming(first=add(StanceEdge(timing, "first")), last=add(StanceEdge(timing, "last")))
    if timing is None or isinstance(timing, Throughout):
        for name in WHOLE_MOTION.moments:
            add(_PLAIN_MOMENTS[name])
        return WHOLE_MOTION
    if isinstance(timing, FromTo):
        return RangeTiming(first=add(timing.start), last=add(timing.end))
    if isinstance(timing, Starting):
        return StartingTiming(moment=add(timing.moment))
    assert isinstance(timing, At), timing
    return AtTiming(moment=add(timing.moment))


def _range(timing: Timing | None, add) -> RangeTiming:
    graph_timing = _timing(timing, add)
    assert isinstance(graph_timing, RangeTiming), "a checked program gives this statement a range"
    return graph_timing


def _amount(statement: str, amount, exact_scale: float = 1.0) -> tuple[float, str | None]:
    """(value, named level or None) of an amount, with the defaults of docs/language.md."""
    if isinstance(amount, ExactAmount):
        return float(amount.value) * exact_scale, None
    level = amount.level if isinstance(amount, NamedAmount) else DEFAULT_AMOUNT
    return AMOUNT_VALUES[statement][level], level


def _compile_edit(edit: Edit, add) -> Constraint:
    common = dict(line=edit.line, statement=edit.to_text())
    if isinstance(edit, Rotate):
        timing = _timing(edit.timing, add)
        value, level = _amount("rotate", edit.amount)
        return RotateNode(
            **common, depends_on=_timing_moments(timing), joint=edit.joint.name,
            direction=edit.direction.name, fraction=value if level else None,
            degrees=None if level else value, level=level, timing=timing,
        )
    if isinstance(edit, Translate):
        if edit.direction.name in ("outward", "inward") and side_of(edit.joint.name) == 0:
            raise EditError(
                f"line {edit.line} ({edit.to_text()}): {edit.joint.name} is on the midline, so "
                f"'{edit.direction.name}' has no side to point to; use left or right"
            )
        timing = _timing(edit.timing, add)
        metres, level = _amount("translate", edit.amount, exact_scale=0.01)
        return TranslateNode(
            **common, depends_on=_timing_moments(timing), joint=edit.joint.name,
            direction=edit.direction.name, metres=metres, level=level, timing=timing,
        )
    if isinstance(edit, Place):
        timing = _timing(edit.timing, add)
        if edit.relation in CONTACT_RELATIONS:
            clearance, level = 0.0, None
        else:
            clearance, level = _amount("place", edit.amount, exact_scale=0.01)
        target = "ground" if isinstance(edit.target, Ground) else edit.target.name
        return PlaceNode(
            **common, depends_on=_timing_moments(timing), joint=edit.joint.name,
            relation=edit.relation, target=target, clearance_m=clearance, level=level,
            timing=timing,
        )
    if isinstance(edit, Fix):
        frames = _range(edit.timing, add)
        return FixNode(**common, depends_on=frames.moments, joint=edit.joint.name, range=frames)
    if isinstance(edit, Speed):
        frames = _range(edit.timing, add)
        factor, level = _amount("speed", edit.amount)
        return RetimeNode(
            **common, depends_on=frames.moments, range=frames, tempo=edit.tempo, factor=factor,
            level=level,
        )
    if isinstance(edit, Pause):
        timing = _timing(edit.timing, add)
        assert isinstance(timing, AtTiming), "a checked program pauses at a moment"
        return PauseNode(**common, depends_on=(timing.moment,), moment=timing.moment,
                         frames=edit.frames, seconds=edit.seconds)
    if isinstance(edit, (Turn, Lean)):
        timing = _timing(edit.timing, add)
        degrees, level = _amount(edit.keyword, edit.amount)
        joints = (edit.joint.name,) if isinstance(edit, Turn) else LEAN_JOINTS
        return TurnNode(**common, depends_on=_timing_moments(timing), joints=joints,
                        direction=edit.direction.name, degrees=degrees, level=level, timing=timing)
    if isinstance(edit, Scale):
        frames = _range(edit.timing, add)
        factor, level = _amount("scale", edit.amount)
        joints, root, path = scaled_joints(edit.part)
        return ScaleNode(**common, depends_on=frames.moments, part=edit.part.name, joints=joints, root=root,
                         path=path, factor=factor, level=level, range=frames)
    assert isinstance(edit, Mirror), edit
    frames = _range(edit.timing, add)
    if edit.limb == "body":
        return MirrorNode(**common, depends_on=frames.moments, limb="body", source="body", joints=JOINTS, range=frames)
    source = opposite_limb(edit.limb)
    return MirrorNode(
        **common, depends_on=frames.moments, limb=edit.limb, source=source,
        joints=LIMBS[edit.limb], range=frames,
    )


def side_of(joint: str) -> int:
    """+1 for a joint on the character's left, -1 on its right, 0 on the midline."""
    if joint.startswith("left_"):
        return 1
    if joint.startswith("right_"):
        return -1
    return 0


def opposite_limb(limb: str) -> str:
    """left_arm <-> right_arm, left_leg <-> right_leg."""
    side, part = limb.split("_", 1)
    return f"{'right' if side == 'left' else 'left'}_{part}"

