"""The checks an MEO program passes before anything runs (docs/language.md, "Checks before anything
runs"), made on the syntax tree.

Each failure is a DSLError at the offending node, with a one-line message that a language model can
repair its program from, and a suggestion where one exists. Every statement is checked (the first
problem of each, from left to right), and so is the program's frame (load, save, at least one
edit); the error raised carries them all in source order (`DSLError.errors`).
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Sequence

from meojax.errors import DSLError, shown
from meojax.limits import MAX_FRAMES

from .ast import (
    After, At, Before, Between, Contact, Edit, ExactAmount, Extremum, Fix, FrameAt, FromTo, Group, Joint,
    Lean, Let, Load, Moment, NamedMoment, Node, Pause, Place, Program, Rotate, Save, Scale, Shifted, Speed, Starting,
    Timing, Translate, Turn, WhilePlanted,
)
from .vocabulary import (
    AMOUNT_LIMITS, AMOUNT_UNITS, BODY_DISTANCE_QUERIES, CONTACT_JOINTS, CONTACT_RELATIONS, EDIT_STATEMENTS, EFFECTORS,
    JOINT_WORDS, LEAN_DIRECTIONS, LIMB_GROUPS, QUERIES, RANGE_TIMINGS, RESERVED, ROTATABLE, ROTATE_DIRECTIONS,
    STATEMENT_LIMITS, STATEMENT_TIMINGS, TRANSLATE_DIRECTIONS, TURN_DIRECTIONS, TURNABLE,
)

INPUT_MOTION = "motion_0"
"""Outside a session, the only motion there is: the input."""

_TIMING_FORMS = {
    "at": "at M", "starting": "starting M", "from": "from M1 to M2", "throughout": "throughout",
    "while": "while J planted",
}
MAX_SECONDS = 3600.0
"""The longest shift or pause written in seconds: an hour, longer than any motion meojax edits."""
_UNIT_EXAMPLES = {"cm": "by 12cm", "deg": "by 30deg", "x": "by 1.5x"}


def check(program: Program, *, session_names: Sequence[str] | None = None) -> None:
    """Raise DSLError carrying every problem of `program`; `session_names` as for `parse`."""
    errors = list(_frame_errors(program, None if session_names is None else tuple(session_names)))
    lets: dict[str, Let] = {}
    for statement in program.statements:
        if len(errors) >= DSLError.MAX_REPORTED:
            break
        try:
            if isinstance(statement, Let):
                _check_let(statement, lets, program)
            elif not isinstance(statement, (Load, Save)):
                _check_edit(statement, lets, program)
        except DSLError as error:
            errors.append(error)
        if isinstance(statement, Let):
            lets.setdefault(statement.name, statement)  # defined, even if wrongly: no echo later
    if errors:
        raise DSLError.of(errors)


def join_or(words: Sequence[str]) -> str:
    """"a", "a or b", "a, b or c"."""
    return words[0] if len(words) == 1 else f"{', '.join(words[:-1])} or {words[-1]}"


def did_you_mean(word: str, candidates: Sequence[str]) -> str | None:
    """"did you mean X?" for the candidates nearest to a misspelt word; None if none is near.

    Only those about as near as the nearest are named: `rigth_ankle` gets right_ankle alone, while
    `elbow` gets left_elbow and right_elbow.
    """
    ratios = {}
    for c in candidates:
        matcher = difflib.SequenceMatcher(None, word.lower(), c)
        if matcher.real_quick_ratio() >= 0.6:  # an upper bound from the lengths alone: cheap
            ratios[c] = matcher.ratio()
    best = max(ratios.values(), default=0.0)
    ranked = sorted(ratios, key=ratios.__getitem__, reverse=True)
    near = [c for c in ranked if ratios[c] >= max(0.6, best - 0.1)][:3]
    return f"did you mean {join_or(near)}?" if near else None


def _error(node: Node, message: str, suggestion: str | None = None) -> DSLError:
    return DSLError(message, node.line, node.column, suggestion)


def _listing(words: Sequence[str]) -> str:
    return ", ".join(words)


# Load and save -------------------------------------------------------------------------------


def _frame_errors(program: Program, session_names: tuple[str, ...] | None):
    """The problems of the program's frame: one load first, one save last, at least one edit."""
    statements = program.statements
    available = (INPUT_MOTION,) if session_names is None else session_names
    latest = available[-1] if available else INPUT_MOTION
    next_free = _next_free(available)
    if not statements:
        yield _error(program, "empty program", f"write load {latest}, one or more edits, then save {next_free}")
        return
    loads = [s for s in statements if isinstance(s, Load)]
    saves = [s for s in statements if isinstance(s, Save)]
    first, last = statements[0], statements[-1]

    if not loads:
        yield _error(first, "the program must start with load", f"add `load {latest}` as the first line")
    elif len(loads) > 1:
        yield _error(loads[1], f"load repeated: the first load is on line {loads[0].line}",
                     "a program edits one motion: keep one load, as the first line")
    elif loads[0] is not first:
        yield _error(loads[0], "load must be the first statement", f"move it above line {first.line}")
    if not saves:
        yield _error(last, "the program must end with save", f"add `save {next_free}` as the last line")
    elif len(saves) > 1:
        yield _error(saves[1], f"save repeated: the first save is on line {saves[0].line}",
                     "a program saves one motion: keep one save, as the last line")
    elif saves[0] is not last:
        yield _error(saves[0], "save must be the last statement", f"move it below line {last.line}")

    if loads and (load := loads[0]).name not in available:
        name = shown(load.name)
        if session_names is None:
            yield _error(load, f"there is no {name} outside a session: the input motion is "
                         f"{INPUT_MOTION}", f"write `load {INPUT_MOTION}`")
        else:
            have = f"the session has {_listing(available)}" if available else "the session is empty"
            yield _error(load, f"there is no motion named {name} in this session", have)
    if saves and saves[0].name != next_free:
        yield _error(saves[0], f"save must name the next free motion, {next_free}", f"write `save {next_free}`")
    if loads and saves and not program.edits:
        yield _error(saves[-1], "the program makes no edit",
                     f"add at least one of {_listing(EDIT_STATEMENTS)} between load and save")


def _next_free(names: Sequence[str]) -> str:
    indices = [int(m.group(1)) for name in names if (m := re.fullmatch(r"motion_(\d+)", name))]
    return f"motion_{max(indices, default=-1) + 1}"


# Names ---------------------------------------------------------------------------------------


def _check_let(let: Let, lets: dict[str, Let], program: Program) -> None:
    if let.name in RESERVED:
        raise _error(let, f"'{let.name}' is a word of the language and cannot name a moment",
                     f"choose another name, such as {let.name}_moment")
    if let.name in lets:
        raise _error(let, f"'{shown(let.name)}' is already defined on line {lets[let.name].line}",
                     "choose another name, or remove one of the two")
    if not isinstance(let.moment, Moment):
        timing = let.moment
        if isinstance(timing, (At, Starting)):
            raise _error(timing, f"let names a moment, not a timing: '{timing.keyword}' does not "
                         "belong here", f"write `let {shown(let.name)} = {timing.moment.to_text()}`")
        raise _error(timing, "a range where let needs a moment",
                     "name each end with its own let, then write `from A to B` in the edit")
    _check_moments(let, lets, program)


def _check_moments(statement: Let | Edit, lets: dict[str, Let], program: Program) -> None:
    """Every name the statement uses is bound by an earlier let; every search fits its joint."""
    for moment in _moments_in(statement):
        if isinstance(moment, FrameAt) and moment.frame >= MAX_FRAMES:
            raise _error(moment, f"frame {moment.frame} is past the longest motion meojax edits "
                         f"({MAX_FRAMES} frames)", f"frame numbers go from 0 to {MAX_FRAMES - 1}")
        if isinstance(moment, Shifted) and moment.seconds is not None and not abs(moment.seconds) <= MAX_SECONDS:
            raise _error(moment, f"a shift of {abs(moment.seconds):g} s is longer than any motion meojax edits",
                         f"shift by at most {MAX_SECONDS:g} s")
        if isinstance(moment, (Contact, WhilePlanted)) and moment.joint.name not in CONTACT_JOINTS:
            what = f"`{moment.event}`" if isinstance(moment, Contact) else "`while ... planted`"
            raise _error(moment.joint, f"{what} reads a foot's contact with the floor, and {_label(moment.joint)} "
                         "is not a foot", f"write one of {_listing(CONTACT_JOINTS)}")
        if isinstance(moment, Shifted) and abs(moment.offset) >= MAX_FRAMES:
            raise _error(moment, f"a shift of {abs(moment.offset)} frames is longer than the longest "
                         f"motion meojax edits ({MAX_FRAMES} frames)", f"shift by at most {MAX_FRAMES - 1} frames")
        if isinstance(moment, NamedMoment) and moment.name not in lets:
            raise _undefined(moment, statement, program)
        if (isinstance(moment, Extremum) and moment.joint.name == "pelvis"
                and moment.query in BODY_DISTANCE_QUERIES):
            others = [q for q in QUERIES if q not in BODY_DISTANCE_QUERIES]
            raise _error(moment.joint, f"{moment.query} is measured from the pelvis, so it does "
                         "not fit the pelvis", f"search another joint, or use {join_or(others)}")


def _moments_in(statement: Let | Edit) -> list[Moment]:
    """The statement's moments in source order, each before the moments inside it."""
    found: list[Moment] = []

    def visit(moment: Moment) -> None:
        found.append(moment)
        if isinstance(moment, Shifted):
            visit(moment.moment)
        elif isinstance(moment, (Extremum, Contact, WhilePlanted)):
            restriction = moment.restriction
            if isinstance(restriction, (Before, After)):
                visit(restriction.moment)
            elif isinstance(restriction, Between):
                visit(restriction.start)
                visit(restriction.end)

    for root in [statement.moment] if isinstance(statement, Let) else _timing_moments(statement.timing):
        visit(root)
    return found


def _timing_moments(timing: Timing | None) -> list[Moment]:
    if isinstance(timing, WhilePlanted):
        return [timing]  # not a moment, but checked as one: its foot and its restriction
    if isinstance(timing, FromTo):
        return [timing.start, timing.end]
    if isinstance(timing, (At, Starting)):
        return [timing.moment]
    return []


def _undefined(moment: NamedMoment, statement: Let | Edit, program: Program) -> DSLError:
    name = shown(moment.name)
    all_lets = [s for s in program.statements if isinstance(s, Let)]
    binding = next((let for let in all_lets if let.name == moment.name), None)
    if binding is statement:
        return _error(moment, f"'{name}' is defined in terms of itself",
                      "define it from start, middle, end, a frame, a search or an earlier name")
    if binding is not None:
        return _error(moment, f"'{name}' is used before its let on line {binding.line}",
                      f"move that let above line {statement.line}")
    if moment.name in JOINT_WORDS:
        return _error(moment, f"'{name}' is a joint, not a moment",
                      f"search it: when {name} {' / '.join(QUERIES)}")
    suggestion = did_you_mean(moment.name, [*(let.name for let in all_lets), "start", "middle", "end"])
    return _error(moment, f"'{name}' is not defined",
                  suggestion or f"name it first, e.g. `let {name} = when right_wrist highest`")


# Edits ---------------------------------------------------------------------------------------


def members(part: Joint | Group) -> tuple[Joint, ...]:
    """The joints a statement on `part` acts on: the joint, or each joint of the group (at the
    group's position in the source, for messages)."""
    if isinstance(part, Group):
        return tuple(Joint(name, written=f"{part.name}: {name}", line=part.line, column=part.column)
                     for name in part.members)
    return (part,)


def _check_edit(edit: Edit, lets: dict[str, Let], program: Program) -> None:
    """Left to right: joint, direction, target, amount, timing, moments, frame count."""
    if isinstance(edit, (Rotate, Translate, Place, Fix, Turn)):
        _check_group(edit, edit.joint)
    if isinstance(edit, Rotate):
        for joint in members(edit.joint):
            _check_rotation(edit, joint)
    elif isinstance(edit, Translate):
        for joint in members(edit.joint):
            _check_effector(edit.keyword, joint)
        direction = edit.direction.name
        if direction not in TRANSLATE_DIRECTIONS:
            raise _error(edit.direction, f"'{direction}' is not a direction for translate",
                         f"translate takes {_listing(TRANSLATE_DIRECTIONS)}; "
                         f"to {direction} a joint, use rotate")
    elif isinstance(edit, Place):
        for joint in members(edit.joint):
            _check_effector(edit.keyword, joint)
        if isinstance(edit.target, Group):
            _check_group(edit, edit.target)
            if not isinstance(edit.joint, Group):
                raise _error(edit.target, f"{edit.target.name} is a pair: a single joint has no side of it to go to",
                             f"name one of them ({_listing(edit.target.members)}), or place a pair, e.g. "
                             f"`place hands on {edit.target.name} ...`")
            if edit.target.name == edit.joint.name or set(edit.target.members) & set(edit.joint.members):
                raise _error(edit.target, f"{edit.joint.name} cannot be placed relative to themselves",
                             "place them relative to another pair, a joint, or the ground")
        elif isinstance(edit.target, Joint) and edit.target.name in {j.name for j in members(edit.joint)}:
            mover = next(j for j in members(edit.joint) if j.name == edit.target.name)
            raise _error(edit.target, f"{_label(mover)} cannot be placed relative to itself",
                         "place it relative to another joint, or the ground")
        if edit.relation in CONTACT_RELATIONS and edit.amount is not None:
            raise _error(edit.amount, f"'{edit.relation}' means contact and takes no amount",
                         "remove the amount")
    elif isinstance(edit, Fix):
        for joint in members(edit.joint):
            _check_effector(edit.keyword, joint)
    elif isinstance(edit, Turn):
        for joint in members(edit.joint):
            if joint.name not in TURNABLE:
                rotate = " (to turn a limb's joint, use rotate)" if joint.name in ROTATABLE else ""
                raise _error(joint, f"turn cannot turn {_label(joint)}", f"turn takes {_listing(TURNABLE)}{rotate}")
        if edit.direction.name not in TURN_DIRECTIONS:
            raise _error(edit.direction, f"'{edit.direction.name}' is not a direction for turn",
                         f"turn takes {_listing(TURN_DIRECTIONS)}, the character's own left and right")
    elif isinstance(edit, Lean):
        if edit.direction.name not in LEAN_DIRECTIONS:
            raise _error(edit.direction, f"'{edit.direction.name}' is not a direction for lean",
                         f"lean takes {_listing(LEAN_DIRECTIONS)}, in the character's frame")
    if isinstance(edit, (Rotate, Translate, Place, Speed, Turn, Lean, Scale)) and isinstance(edit.amount, ExactAmount):
        _check_exact_amount(edit, edit.amount)
    _check_timing(edit)
    _check_moments(edit, lets, program)
    if isinstance(edit, Pause) and edit.seconds is not None:
        if not 0 < edit.seconds <= MAX_SECONDS:
            raise _error(edit, f"a pause of {edit.seconds:g} s", f"pause for more than 0 s and at most {MAX_SECONDS:g} s")
        return
    if isinstance(edit, Pause) and edit.frames < 1:
        raise _error(edit, "pause for 0 frames changes nothing", "pause for 1 frame or more")
    if isinstance(edit, Pause) and edit.frames > MAX_FRAMES:
        raise _error(edit, f"a pause of {edit.frames} frames is longer than the longest motion meojax "
                     f"edits ({MAX_FRAMES} frames)", f"pause for at most {MAX_FRAMES} frames")


def _check_group(edit: Edit, part: Joint | Group) -> None:
    """Only `scale` takes the pairs of limbs (arms, legs)."""
    if isinstance(part, Group) and part.name in LIMB_GROUPS:
        joints = {"arms": "hands, elbows or shoulders", "legs": "feet, ankles, knees or hips"}[part.name]
        raise _error(part, f"{edit.keyword} takes joints, and {part.name} are limbs",
                     f"name the joints ({joints}); only scale takes arms and legs")


def _check_rotation(rotate: Rotate, joint: Joint) -> None:
    direction = rotate.direction.name
    if joint.name not in ROTATABLE:
        raise _error(joint, f"{_label(joint)} cannot be rotated",
                     f"rotate takes {_listing(tuple(ROTATABLE))}")
    if direction not in ROTATE_DIRECTIONS:
        raise _error(rotate.direction, f"'{direction}' is not a direction for rotate",
                     f"rotate takes {_listing(ROTATE_DIRECTIONS)}; to move a joint {direction}, "
                     "use translate")
    if direction not in ROTATABLE[joint.name]:
        able = [name for name, directions in ROTATABLE.items() if direction in directions]
        raise _error(joint, f"{_label(joint)} cannot {direction}",
                     f"{joint.name} can {_listing(ROTATABLE[joint.name])}; "
                     f"joints that can {direction}: {_listing(able)}")


def _check_effector(keyword: str, joint: Joint) -> None:
    if joint.name not in EFFECTORS:
        rotate_instead = f" (to bend {joint.name}, use rotate)" if joint.name in ROTATABLE else ""
        raise _error(joint, f"{keyword} cannot move {_label(joint)}",
                     f"{keyword} takes {_listing(EFFECTORS)}{rotate_instead}")


def _check_exact_amount(edit: Rotate | Translate | Place | Speed | Turn | Lean | Scale, amount: ExactAmount) -> None:
    unit = AMOUNT_UNITS[edit.keyword]
    if amount.unit != unit:
        raise _error(amount, f"'{amount.unit}' does not fit {edit.keyword}",
                     f"{edit.keyword} amounts are in {unit}, e.g. {_UNIT_EXAMPLES[unit]}")
    low, high = STATEMENT_LIMITS.get(edit.keyword, AMOUNT_LIMITS[unit])
    if isinstance(edit, Scale) and amount.value <= 0:
        raise _error(amount, "a scale factor must be more than 0",
                     "by 1x keeps the movement, by 0.5x halves it, by 2x doubles it")
    if amount.value <= 0:
        raise _error(amount, "an exact amount must be more than 0",
                     "to go the other way, use the opposite direction or tempo")
    if not amount.value <= high:  # also NaN and infinity
        raise _error(amount, f"{edit.keyword} amounts go up to {high:g}{unit}",
                     f"write an amount more than {low:g}{unit} and at most {high:g}{unit}")
    if isinstance(edit, Speed) and amount.value <= 1:
        if amount.value == 1:
            suggestion = "by 1x changes nothing: give a factor above 1"
        else:  # a factor below 1 asks for the opposite tempo
            other = "slower" if edit.tempo == "faster" else "faster"
            suggestion = f"write `speed {other} by {1 / amount.value:.3g}x`"
        raise _error(amount, "a speed factor must be more than 1", suggestion)


def _check_timing(edit: Edit) -> None:
    timing = edit.timing
    allowed = STATEMENT_TIMINGS[edit.keyword]
    if timing is None or timing.keyword in allowed:  # only mirror may leave its timing out
        return
    wants_range = set(allowed) <= set(RANGE_TIMINGS)
    is_range = timing.keyword in RANGE_TIMINGS
    if wants_range != is_range:
        given, needed = ("a range", "a moment") if is_range else ("a moment", "a range")
        message = f"{given} where {edit.keyword} needs {needed}"
    else:
        message = f"{edit.keyword} does not take '{_TIMING_FORMS[timing.keyword]}'"
    wanted = join_or([_TIMING_FORMS[keyword] for keyword in allowed])
    raise _error(timing, message, f"write {edit.keyword} ... {wanted}")


def _label(joint: Joint) -> str:
    """The joint as the program wrote it, with the canonical name when that differs."""
    if joint.written and joint.written != joint.name:
        return f"{joint.written} ({joint.name})"
    return joint.name
