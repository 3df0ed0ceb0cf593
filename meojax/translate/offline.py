"""`OfflineTranslator`: instructions -> MEO programs by rules over the vocabulary; no network.

It understands the common shapes of an editing instruction (paper 4.2.1-4.2.4):

- a body part, a side and a direction ("raise your left hand", "kick higher", "bend your knees"),
  with a magnitude ("slightly", "a lot", "by 10 cm") and a time ("when you kick", "after you
  punch", "at the top of the jump", "at frame 40", "the whole time");
- placements ("put your right hand above your head", "guard your face with your hands"), planted
  joints ("keep your left foot planted"), speed ("faster", "twice as fast"), pauses ("stop for a
  second at frame 50") and mirroring ("do that with your left arm too", "synchronise your arms");
- follow-ups that refer to the session: "higher" / "even more" (the last edit again on the
  newest motion, one level more), "less" (the last edit from its source, one level less), "no,
  the other hand" (the last edit from its source with the other side), "on the original, ...";
- "undo" and "go back to ...", which are not programs: they raise `NavigationRequest`, which the
  session turns into `Session.undo()` / `Session.goto()`.

Whatever it cannot read raises `TranslationError`, saying what it understood, what it did not,
and how to say it. Every statement it writes is preceded by a comment that says why.
"""

from __future__ import annotations

import ast as pyast
import dataclasses
import functools
import re
from collections.abc import Callable, Sequence
from pathlib import Path

from ..errors import MeojaxError, TranslationError
from ..language import ast
from ..language.parser import parse_syntax
from ..language.vocabulary import ROTATABLE
from . import declines as _declines
from .base import Feedback, NavigationRequest, TranslationRequest
from .declines import declined

__all__ = ["OfflineTranslator"]

SIDES = ("left", "right")
BOTH = ("left", "right")

# Timings scale with the frame rate: the paper's 30 fps figures, in seconds.
AFTER_SECONDS = 5 / 30
"""`after you kick` starts this long after the kick (`kick + 5` at 30 fps)."""
BEFORE_SECONDS = 20 / 30
"""`before you punch` covers this long before the punch (`punch - 20` at 30 fps)."""
JUST_BEFORE_SECONDS = 0.2
"""`right before the kick`, `just before`: this long before it."""
AROUND_SECONDS = 0.5
"""A range-only edit said at a moment covers this long either side of it."""
JUMP_RISE_M = 0.2
"""A motion whose pelvis rises this much above its first frame is a jump, whatever its context says."""


# --------------------------------------------------------------------------- the translator


@dataclasses.dataclass(frozen=True)
class OfflineTranslator:
    """Deterministic rule-based translation (the default translator of a `Session`)."""

    def translate(self, request: TranslationRequest, feedback: Feedback | None = None) -> str:
        text = _normalise(request.instruction)
        if not text:
            raise TranslationError("the instruction is empty: say what to change, e.g. 'kick higher'")
        _navigation(text, request)
        refused = declined(_SIMILE.sub("", text), _normalise(request.context))  # "lean forward, like he's walking into the wind": why, not what
        if refused is not None:
            raise refused[0].refusal(refused[1])
        ctx = _Context.of(request)
        program = _undo_then(text, request, ctx) or (_follow_up(text, request, ctx) or _fresh(text, request, ctx)).text()
        problem = feedback(program) if feedback is not None else None
        if problem is not None:
            raise TranslationError(
                f"I read {request.instruction!r} as the program below, but it does not fit the "
                f"motion: {problem}. Say it another way (for example name the frame: 'at frame "
                f"30'), or write the program yourself.\n{program}")
        return program


# --------------------------------------------------------------------------- words


_SIMILE = re.compile(r"(?:^|, |\b(?:looks?|feels?|seems?) )(?:(?:like|as if|as though) (?:someone|somebody|something|he|she|they|it|you)\b|like (?:a|an) (?:beat|pulse|heartbeat|drum|rhythm) in\b|"
                     r"the way (?:an? |the |someone|somebody|he|she|they|you)|"
                     r"so (?:that )?(?:both|he|she|they|it|the|his|her|you)\b)[^,]*|"
                     r"(?:^|,)? so (?:that )?(?:it|he|she|they) (?:doesn't|does not|don't|do not|won't|isn't|is not|looks?|feels?|reads?)\b[^,]*|"
                     r" like (?:a |an |some )?(?:\w+ )?wings\b")
"""A clause that says why or how it should look ("..., like someone's chasing him", "the way a skater
pulls in", "..., so both arms go together", "so it doesn't look stiff"), not what to do."""


_STOPPED = {"sliding": "slide", "skating": "skate", "slipping": "slip", "moving": "move", "drifting": "drift", "wandering": "wander"}
"""What "stop the foot sliding" lets it not do ("do not let the foot slide": a fix)."""


def _limb_before(text: str, end: int) -> str:
    """The limb a "left one" / "right one" at `end` stands for: the last one named before it, else the first after
    it ("one" if none is named)."""
    limbs = r"\b(arm|leg|hand|foot|knee|elbow|shoulder|wrist|ankle|hip)s?\b"
    before = re.findall(limbs, text[:end])
    after = re.findall(limbs, text[end:])
    return (before[-1:] or after[:1] or ["one"])[0]


def _foot_before(text: str, end: int) -> str | None:
    """The foot an "it" at `end` stands for ("lift the left foot higher after it pushes off"): the last one named
    before it (None when none is)."""
    feet = re.findall(r"\b(left|right) (?:foot|leg|ankle|heel|toes?|knee|hip|thigh|shin|calf)\b", text[:end])  # "her right knee ... as that leg swings"
    return f"the {feet[-1]} foot" if feet else None


def _side_named(text: str) -> str:
    """"left " or "right " when the text names one side only, else ""."""
    sides = set(re.findall(r"\b(left|right)\b", text))
    return f"{sides.pop()} " if len(sides) == 1 else ""


_EYES_ON = r"\b(?:keep )?(?:his |her |their |the )?(?:eyes|gaze|eyeline|eye line)(?: (?:stays?|remains?|is|are|kept|fixed|glued))? "
"""The eyes said to go somewhere ("his gaze stays", "eyes"), before the word that says where ("on", "up at")."""


def _normalise(instruction: str) -> str:
    t = instruction.lower().replace("\u2019", "'").replace("\u2018", "'")
    t = re.sub(r"\bw/(?=\s)", "with", t)
    t = re.sub(r"\b(?:teh|hte)\b", "the", t)  # short slips the spelling pass leaves alone
    t = re.sub(r"\blike the (left|right) one\b", lambda m: f"like the {m.group(1)} {_limb_before(t, m.start())}", t)  # "the left arm ... like the right one"
    t = re.sub(r"\b((?:copy|copies|match|matches|mirror|mirrors|follow|follows) (?:the |his |her )?(?:left|right))\b(?! (?:arm|leg|hand|foot|side|one)s?\b)",
               lambda m: f"{m.group(1)} {_limb_before(t, m.start())}", t)  # "have the right arm copy the left"
    t = re.sub(r"\bsecs\b", "seconds", re.sub(r"\bsec\b", "second", t))  # "like half a sec"
    t = re.sub(r"\b(after|once|when|while|as soon as|as|before|until|till|the moment) (?:it|that foot|that leg|the foot|the leg)(?= (?:pushes off|lifts|leaves|comes (?:off|down|back down|up|through|thru|forward)|lands|touches down|plants|hits|strikes|takes off|"
               r"swings|passes|is (?:on the (?:ground|floor)|planted|down))\b)",
               lambda m: f"{m.group(1)} {foot}" if (foot := _foot_before(t, m.start())) else m.group(0), t)  # "lift the left foot higher after it pushes off": that foot
    t = re.sub(r"\b(crouch|squat|dip)(?: (?:right|just))? before (?:the |he |she |they |you |his |her )?(?:jump|jumps|leap|leaps|hop|hops|goes up|go up|springs?(?: up)?)\b",
               r"\1", t)  # "the crouch before the jump": the crouch
    t = re.sub(r"\b(when|as|once) it (?=(?:goes|comes|gets|drops) down\b)",
               lambda m: f"{m.group(1)} the {limb[0]} {limb[1]} " if (limb := (re.findall(r"\b(left|right) (hand|arm|wrist)\b", t[:m.start()]) or [None])[-1]) else m.group(0), t)
    t = re.sub(r"\bthe (left|right)\b(?= (?:should|needs? to|has to|must|stays?|keeps?)\b)",
               lambda m: f"the {m.group(1)} {limb}" if (limb := _limb_before(t, m.start())) != "one" else m.group(0), t)  # "(the guard hand ...) the left should stay up": that limb
    t = re.sub(r"\b(?:up )?(?:at|to|against) (?:the |his |her |their )?(?:cheek|cheeks|jaw|jawline|temple)\b", "by his chin", t)  # "stay up at the cheek": a guard's hand by the face
    t = re.sub(r"\bgive (?:it|that|(?:the |his |her )((?:left |right )?(?:knee|elbow|hip)))((?: (?:noticeably|a bit|a little|a lot|much|way|some|slightly))*) more (?:flexion|bend|flex)\b",
               lambda m: f"bend the {m.group(1) or _side_named(t[:m.start()]) + _limb_before(t, m.start())}{m.group(2)} more", t)  # "give it noticeably more flexion": bend it
    t = re.sub(r"\b(same (?:kick|punch|jump|move|thing|motion|step)) ?,? but (?=(?:with|off|on|using|from) (?:the |his |her )?(?:other|left|right|opposite) (?:leg|foot|arm|hand|side)\b)",
               r"\1 ", t)  # "same kick but off the other leg": one request, not a kept kick and a bare side
    t = re.sub(r"\b(?:(?:i want|i need|give (?:him|her|it)|with|get) )?full ((?:left |right |punching |kicking )?)(elbow|knee) extension\b", r"straighten the \1\2 fully", t)  # "full elbow extension at impact"
    t = re.sub(r"\b((?:the |his |her )?(?:left |right )?hand) comes? across (?:and |to )?(?:rests?|sits?|lands?|goes) (on|against|over|onto)\b", r"put \1 \2", t)  # "right hand comes across and rests on her left shoulder"
    t = re.sub(r"\b(?:a |the )?(?:true |full |exact |proper |complete )?mirror image(?: of (?:the whole thing|it|everything|the (?:whole |entire )?(?:clip|motion|walk|run|thing)))?\b", "mirror the whole thing", t)
    t = re.sub(r"\b(?:i need (?:this|it) )?as if (?:he|she|they)(?: had|'d|d)? (?:led|lead|started) (?:off )?with the other (?:foot|leg|side)\b", "mirror the whole thing", t)  # "as if he'd led with the other foot"
    t = re.sub(r",? while (?:he|she|they) steps? (?:through|forward|across|over)? ?with the (?:left|right|other)(?: foot| leg| one)?\b", "", t)  # "(the right foot stays planted) while he steps through with the left": what the rest does
    t = re.sub(r"\bincreas(?:e|es|ing) (?:her |his |the |their )?stride(?: length)?\b", "longer strides", t)
    t = re.sub(r"\b(?:sway|sways|swaying) (?:the |his |her )?(?:whole )?(?:upper body|torso|body|trunk|hips)?(?: over)? (?:to|toward|towards) (?:his |her |their |the )?(left|right)(?: side)?\b", r"lean \1", t)
    t = re.sub(r",? before (?:he|she|they) (?:carries|carry|goes|go|moves|move) on\b", "", t)  # "give it a freeze, ... before she carries on"
    t = re.sub(r"\b(?:in|within) (?:about |roughly |around |like )?half the time\b", "twice as fast", t)  # "get to impact in half the time"
    t = re.sub(r"\b(?:calm|settle|tone)s? (?:the |his |her )?((?:left |right )?(?:arm|arms|leg|legs)) down ,? (?:to )?half (?:the|its|his|her) (?:movement|motion|swing)"
               r"(?: (?:it|he|she|they) (?:has|have|has got)(?: now)?)?\b", r"the \1 movement half as big", t)  # "settle the left arm down, half the movement it has now"
    t = re.sub(r"\bsettle(s)? (the |his |her )?((?:left |right )?(?:arm|arms|leg|legs|hand|hands|head|body)) down\b", r"calm\1 \2\3 down", t)  # settle: calm
    t = re.sub(r"\brotat(?:e|es|ing) (?:the |his |her |their )?(?:whole |entire )?(torso|upper body|chest|trunk|shoulders)\b", r"turn the \1", t)
    t = re.sub(r"(?:,? (?:the )?(?:whole )?(?:upper body|torso|chest))?,? not (?:just|only) (?:the |his |her )?(?:head|arms?|hands?|legs?|hips?)\b", "", t)  # "..., the upper body, not just the head": what it is not
    t = re.sub(r"\bwhip(?:s|ping)? (?:his |her |the )?head (?:round|around)(?: (?:and|to))? (?=(?:check|look|glance|peek)\b)", "", t)  # "whip his head round and check over ...": the look says where
    t = re.sub(r"^(?:the |his |her )?(kick|punch|jump|jab)(?: \w+){1,3} ?, (?:and |it |that )?(?:needs?|has) to (?:go|be|get) ", r"\1 ", t)  # "kick looks weak lol, needs to go way higher"
    t = re.sub(r"\b(\w+) and (?:the )?(\w+) (can|should|will|may) (stay|remain|be) (as|like|the way|how) (?:they|both) (?:are|were)\b", r"\1 \3 \4 \5 it is , \2 \3 \4 \5 it is", t)  # "takeoff and landing can stay as they are"
    t = re.sub(r"\btoo (stiff|rigid|slow|fast|high|low) and (upright|stiff|rigid|slow|fast)\b", r"too \1 and too \2", t)  # "too stiff and upright": two things wrong
    t = re.sub(r",? and stays? (?:like that|that way)\b", "", t)  # "(his arm locks dead straight) and stays like that": how it is
    t = re.sub(r"\b(?:right now|rn|now) (?=(?:it|he|she|they) (?:looks?|feels?|seems?)\b)", "", t)  # "..., rn it looks like a peg leg": how it is
    t = re.sub(r"\b(?:could |can |should )?(?:the |his |her )?((?:left |right )?(?:elbow|knee|arm|leg)) (?:keep|have|hold|get)s? (?:a |some )?(slight|small|little|bit of a|soft|big|deep) bend(?: in it)?\b",
               lambda m: f"bend the {m.group(1)} {'a lot' if m.group(2) in ('big', 'deep') else 'slightly'}", t)  # "could the elbow keep a slight bend"
    t = re.sub(r"\bsame (kick|punch|jab|jump|move|thing|motion)\s*,?\s*(?:just |but )?(?:with )?the other (arm|leg|hand|foot|side) doing it\b", r"same \1 with the other \2", t)
    t = re.sub(r"^flip it(?= ,|$)", "mirror the whole thing", t)
    t = re.sub(r"\b(?:the )?(left|right) (leg|arm|foot|hand) (?:throws|does|takes|leads|fires) the (kick|punch|jab)\b", r"the same \3 with the \1 \2", t)  # "left leg throws the kick"
    t = re.sub(r"^(?:sorry|oops|ah|argh)?,? ?(?:my (?:mistake|bad)|i was wrong|i got it wrong)\b ?[,:.]? ?", "", t)  # "sorry, my mistake: i meant his left"
    t = re.sub(r"\b(at (?:the )?(?:top|peak|height|full extension|apex))\s*,?\s*before (?:the |it |he |she )?(?:retract|retracts|recovery|recovers|pull ?back|pulls (?:it )?back|return|returns|comes back)\b", r"\1", t)
    t = re.sub(r"\bice[- ]?skat(?:es|ing|e)\b", "slides", t)  # "his left foot kinda ice-skates around": it slides
    t = re.sub(r"\b(?:push|more|bigger|deeper|sell) (?:the |that |his |her )?squash\b|\bcompress(?:es)? (?:deeper|lower|more)\b", "sink lower", t)  # "push the squash on the landing"
    t = re.sub(r",? before (?:he|she|they) (?:stands?|gets?|comes?|pops?) (?:back )?up\b", "", t)  # "(compress deeper) before he stands back up"
    t = re.sub(r"\bstep (?:in |forward )?(a lot |much |way |a bit |a little )?(?:deeper|further|farther|longer)\b", r"\1longer strides", t)  # "step in a lot deeper on the punch"
    t = re.sub(r"^(?:(?:no+|nah|wait|oops|sorry)\s*,?\s*)*i meant (at the (?:end|start|beginning|middle))(?:\s*,?\s*not (?:at )?the (?:start|end|beginning|middle))?(?:\s*,?\s*(?:my bad|sorry|oops))?$",
               r"\1 instead", t)  # "noo wait i meant at the END not the start, my bad": the last edit at that time
    t = re.sub(r"\bsplit the difference\b", "half as much", t)
    t = re.sub(r"\blet (?:it|that) (?:breathe|sit)\b", "pause", t)  # "then let it breathe at full extension"
    t = re.sub(r"^(?:sell|land|nail|punch up) (?:the |that )?(?:hit|impact|moment|beat|pose)\s*:\s*", "", t)  # "sell the hit: ...": the aim, then how
    t = re.sub(r"\b(?:he|she|they) gets? (?:all )?(?:self[- ]?conscious|nervous|tired|bored|excited|angry|sad|scared|shy|embarrassed|awkward) and ", "", t)  # an acting beat's why
    t = re.sub(r",? (?:and )?then (?:lets? it (?:drop|fall)|drops? it|puts? it (?:down|back))(?: (?:down|back))?(?: again| to (?:his|her) side)?\b", "", t)  # "(rubs his neck) then lets it drop again": the edit ends anyway
    t = re.sub(r"\b(?:in|within|over) (?:the )?same (?:amount of )?time\b", "", t)  # "walk further in the same time": the timing is kept anyway
    t = re.sub(r"\bup (?:n|'n'|'n|&) down\b", "up and down", t)
    t = re.sub(r"\b((?:left |right |both )?(?:hand|hands|wrist|wrists|fist|fists|foot|feet|head)) (?:freezes|freeze|froze|(?:is |are |stays? |stay )?frozen)(?: in (?:the )?(?:air|space|place))?\b",
               r"keep \1 in place", t)  # "left hand freezes in the air": that part held still, not the whole motion paused
    t = re.sub(r"(?:[,.] )?\b(twice|two times|2 times|three times|3 times) (slower|faster|quicker)\b",
               lambda m: f" {m.group(1)} as {dict(slower='slow', faster='fast', quicker='quick')[m.group(2)]}", t)  # "..., twice slower": the amount of the clause before
    t = re.sub(r"\b(?:that |the |his |her )?((?:left |right )?)heels? (?:should |needs? to |must |has to )?(?:flicks? |kicks? |comes? |goes |go |gets? )?(?:up )?"
               r"(?:way |much |a lot |a bit |a little )?(?:closer |close |right )?(?:to|toward|towards|near|up to|into|at) (?:his |her |their |the )?(?:butt|bum|glutes?|backside|behind|seat)\b",
               lambda m: f"bend the {m.group(1) or _side_named(t)}knee a lot", t)  # "that heel should flick up closer to his butt": the knee bends
    if re.search(r"\b(?:bob|bobs|bobbing|bounce|bounces|bouncing|bouncy|up and down)\b", t):  # "he bobs up and down like crazy, flatten that out"
        t = re.sub(r"\b(?:flatten|smooth|even|level)(?:s|ed)? (?:out )?(?:that|the|this|it|his|her)?(?: (?:bob|bobbing|bounce|bouncing|vertical motion|up and down))?(?: out)?\b",
                   "less bounce", t)
    t = re.sub(r"\b(bob|bobs|bobbing|bounce|bounces|bouncing|going|moving|jumping|hopping) up and down\b", r"\1", t)  # "he's bobbing up and down": one clause, not two
    t = re.sub(r"\b(?:list|lists|listing|keel|keels|keeling|tilt|tilts|tilting) (?:over )?(?:to|toward|towards) (?:his |her |their |the )?(left|right)\b", r"lean \1", t)  # "list over to her left"
    t = re.sub(r"\bbend(?:s|ing)? (?:his |her |their |the )?(?:whole )?(?:body|torso|upper body|trunk|spine) (?:over )?(?:to|toward|towards) (?:his |her |their |the )?(left|right)(?: side)?\b",
               r"lean \1", t)  # "she bend her body to her left side"
    t = re.sub(r"\bbig and dramatic\b|\bdramatic(?:ally)? big\b", "a lot", t)
    t = re.sub(r"\b(?:(?:his|her|the) )?head (?:is )?(?:hanging|hangs|hung|drooping|droops|dropped)(?: down)?\b|\bhang(?:s|ing)? (?:his |her |the )?head\b", "look down", t)  # "head hanging"
    t = re.sub(r"\b(he|she|they)(?:'s|'re| is| are)? (?:kinda |kind of |a bit |really |so |all )?(?:slouching|slumping|hunching|slouched|slumped|hunched)(?: over| forward)?\b",
               r"\1 is too hunched", t)  # "he's slouching the whole walk": how he is, not a way to go
    t = re.sub(r"\b(?:slumped|slumping|slumps|slump|slouched|slouching|slouch|slouches)(?: (?:over|forward))?\b(?! ?(?:to|toward|towards|onto|over to)\b)", "hunch over", t)  # "slumped over": the chest tipped forward
    t = re.sub(r"\b(?:throw|throws|throwing|fling|flings|flinging|stick|sticks|sticking) (?:out )?(both |the |his |her )?arms (?:out )?wide\b",
               r"\1arms out wide", t)  # "he throw both arms wide"
    t = re.sub(r"\barms (?:out )?wide like an? (?:t|t-pose|airplane|aeroplane|plane|cross|scarecrow)\b", "arms out wide", t)
    t = re.sub(r"\b(?:the )?feet (?:need to |needs to |should |have to |must )?land (?:a bit |a little |much |way )?wider(?: apart)?\b", "wider stance", t)  # "feet need to land wider"
    t = re.sub(r"^(?:[\w-]+ ){1,3}style ?(?:[-:,]|\.) ?", "", t)  # "power walker style - both elbows bent tight": what it is for, then what to do
    t = re.sub(_EYES_ON + r"(?:on|to|at|up at|toward|towards) (?:the )?(?:sky|ceiling|heavens|stars|clouds)\b", "look up", t)
    t = re.sub(r"\b(?:check|checks|checking|peek|peeks|peeking) over\b", "look over", t)  # "check over his right shoulder"
    t = re.sub(r"\b(look \w+|ground|floor) (?:a few |a couple of |some |a |one |two |three |four |five |\d+(?:\.\d+)? ?)(?:metres|meters|metre|meter|m|feet|foot|ft|steps|yards) (?:ahead|in front)(?: of (?:him|her|them|you|the feet))?\b",
               r"\1", t)  # "eyes on the ground a few metres ahead": where the eyes go, not an amount
    t = re.sub(r"\b(?:for |during )?the (?:whole|entire) (?:time|way) (?:during|through|throughout|in|of|for) (?:the |his |her |this |that )?(kick|punch|jump|walk|run|dance|spin|routine)\b",
               r"for the whole \1", t)  # "chin up the whole time during the kick": one time, said twice
    t = re.sub(r"\b(?:tip|tilt|lean|throw)s? (?:the |his |her )?(?:torso|upper body|chest|body|shoulders) (?:forward )?into (the |that |his |her )?(punch|kick|jab)\b",
               r"lean into \1\2", t)  # "tip the torso into the punch"
    t = re.sub(r"\bstop (the |his |her )?((?:left |right )?(?:foot|feet|heel|heels|hand|hands|head|hips|pelvis)) (?:from )?(sliding|skating|slipping|moving|drifting|wandering)\b",
               lambda m: f"do not let {m.group(1) or 'the '}{m.group(2)} {_STOPPED[m.group(3)]}", t)  # "stop the left foot sliding": a fix, not a pause
    t = re.sub(r"\b(?:swing|swings|move|moves) (?:exactly |just )?like (the (?:left|right) (?:arm|leg))(?: does| is doing)?\b", r"copy \1", t)  # "make the left arm swing like the right arm does"
    t = re.sub(r"\bcopy (?:what|whatever|exactly what) (the (?:left|right) (?:one|arm|leg))(?: does| is doing| do)?\b", r"copy \1", t)
    t = re.sub(r"\b(?:(?:the|his|her|both) )?(?:arms|hands) (?:stretched |spread |held )?out wide\b", "move both hands outward a lot", t)  # "arms out wide like an airplane": the hands far apart
    t = re.sub(r"\b(put|get|bring|keep|hold) (?:it|that one|that hand)(?= up (?:by|to|at|near|in front of) (?:his|her|their|the) (?:face|chin|head)\b)",
               lambda m: f"{m.group(1)} {hand[-1]}" if (hand := re.findall(r"\b(?:the |his |her )?(?:left|right|non[- ]?punching|guard|other) (?:hand|fist|arm)\b", t[:m.start()]))
               else m.group(0), t)  # "non-punching hand is hanging there, get it up by his chin": that hand
    t = re.sub(r"\b(?:put|get|bring|keep|hold) (?:em|them) (?:both )?up (?:by|to|at|near|in front of) (?:his|her|their|the) (?:face|chin|head)\b",
               "put both hands in front of the head", t)  # "put em both up by his face": the hands, nothing else named
    t = re.sub(r"\b(push|extend|send|shoot|drive|throw)(\w*) (the |his |her |that )?(fist|punch|jab) (?:further|farther|more) out\b",
               r"\1\2 \3\4 further forward", t)  # a punching fist further out: further from the body, ahead
    t = re.sub(r"\b(a bit|a little|way|kinda|so|much) to (locked|stiff|straight|bent|high|low|far|fast|slow|big|small|wide|narrow)\b", r"\1 too \2", t)  # "a bit to locked"
    t = re.sub(r"\bsoften (it|that|them|(?:the |his |her )?(?:left |right )?(?:elbow|elbows|knee|knees|arm|arms|leg|legs))(?! (?:up|the landing))\b",
               lambda m: f"bend {m.group(1)} slightly", t)  # "soften the elbow": a little bent
    t = re.sub(r"\b(?:mimic|mimics|mirror|mirrors|copy|copies|match|matches|follow|follows) (the (?:left|right) (?:one|arm|leg))(?:'s| s)? (?:steps|moves|movements?|motions?|swing)\b",
               r"copy \1", t)  # "make the right leg mimic the left one's steps"
    t = re.sub(r"\b(?:have|make|let) (?:it|them|that one) (?:do|does) (?:whatever|what|exactly what) the (left|right) (arm|leg|hand|foot)(?:'s| s| is)? (?:doing|does)"
               r"(?: \(?(?:flipped|mirrored)\)?)?",
               lambda m: f"make the {'right' if m.group(1) == 'left' else 'left'} {m.group(2)} copy the {m.group(1)} {m.group(2)}", t)  # "have it do whatever the left arm's doing"
    t = re.sub(r"\b(?:(?:have|make|let) )?(?:his |her |the )?(left|right) (arm|leg|hand|foot) (?:do|does) (?:whatever|what|exactly what) the (?:left|right|other)"
               r"(?: one| arm| leg| hand| foot)?(?:'s| s| is)? (?:doing|does)(?:\s*,?\s*mirror[- ]?image(?: style)?| mirrored| flipped)?",
               lambda m: f"make the {m.group(1)} {m.group(2)} copy the {'right' if m.group(1) == 'left' else 'left'} {m.group(2)}", t)  # "have his right arm do whatever the left's doing"
    t = re.sub(r"\b(?:flip|mirror|swap) (?:it|this|that|the (?:whole )?(?:thing|motion|clip|animation))(?: so| so that)? (?:the )?other (?:foot|leg|hand|arm|side) "
               r"(?:does|is doing|takes|leads) (?:the )?(?:kicking|punching|kick|punch|work|lead)\b", "mirror the whole thing", t)  # "flip it so the other foot does the kicking"
    t = re.sub(r"\b(?:the )?(left |right )?(arm|leg|arms|legs)(?:'s|'| s)? (?:movement|movements|motion|swing|swings|action) (bigger|larger|smaller|wider|more|less)\b",
               lambda m: f"{m.group(3)} {m.group(1) or ''}{m.group(2)} swing", t)  # "make the right leg's movement larger": its swing
    t = re.sub(r"\bhave (him|her|them) (?:staring|looking|gazing) (?:down )?at (?:his|her|their) (?:feet|toes)\b", r"have \1 look down", t)
    t = re.sub(r"\b(left|right) (foot|heel)\b(.*?)\bwhile (?:it|that foot)(?:'s| is| s)? (?:supposed|meant) to be (?:on the (?:ground|floor)|planted|down)\b",
               r"\1 \2\3while the \1 foot is planted", t)  # "his right foot squirms around while it's supposed to be on the ground"
    t = re.sub(r"\s*\b(?:before|until|till) (?:he|she|they|you) (?:yanks?|pulls?|brings?|snaps?|draws?|takes?) (?:it|them|the (?:arm|fist|hand|punch|leg|foot|kick)) back\b",
               "", t)  # "let the punch hang out there for a sec before he yanks it back": the hold ends as it comes back
    t = re.sub(r"\s*\(the one (?:he|she|they|you)(?:'s|'re| is| are)? (?:isn't|is not|not|doesn't|does not|aren't|are not) (?:kicking|punching|kick|punch)(?: with)?\)", "", t)  # "the plant foot (the one he isn't kicking with)": said already
    t = re.sub(r"\s[&+]\s", " and ", t)  # "keep the hand up & extend the cross"
    t = re.sub(r"\b(take-?off|landing|touchdown|the kick|the punch|the top) \((?:when|as|i\.?e\.?,?|that is,?) [^)]*\)", r"\1", t)  # "at take-off (when the left foot leaves the floor)": said twice
    t = re.sub(r"\brein (them|it|that|those|the \w+) in\b", r"tone \1 down", t)
    t = re.sub(r"\bcut (?:the |his |her )?(step|steps|stride|strides|travel|distance|drift|drifting|wandering) (?:roughly |about |around )?in half\b", r"half the \1", t)
    t = re.sub(r"\b(?:on|to|behind) (?:the |his |her |their |your )?back of (?:the |his |her |their |your )?(?:neck|head)\b", "behind the head", t)
    if re.search(r"\bfeet\b", t):  # "once he's on his feet they shuffle around": the feet
        t = re.sub(r"\b(?:they|them|em) (shuffle|slide|slip|skate|drift|wander|move)(s?)(?= around| about|\b)", r"the feet \1\2", t)
    t = re.sub(r"\b(the|that|his|her|each|every) (cross|hook|uppercut|haymaker)(e?s)?\b", lambda m: f"{m.group(1)} punch{'es' if m.group(3) else ''}", t)
    t = re.sub(r"\b(?:extend|lengthen)(?:s|ed)? (?:the |that |his |her )?(punch|jab|kick)(?: further| out| more)?\b|"
               r"\breach(?:es)? (?:further|farther|more|out more) (?:with|on) (?:the |that |his |her )?(punch|jab|kick)\b",
               lambda m: f"{m.group(1) or m.group(2)} further", t)  # the fist's reach, not the elbow's bend
    t = re.sub(r"\b(do|does|did|is|are|was|ca|wo|should|could|would|has|have)nt\b", r"\1n't", t)  # "dont", typed without the apostrophe
    t = re.sub(r"\b(\d+)(?:st|nd|rd|th)\b", lambda m: _ORDINALS.get(m.group(1), m.group(0)), t)
    t = re.sub(r"\bstage (left|right)\b", r"\1", t)  # stage directions are the performer's own sides
    t = re.sub(r"\blft\b|\blfet\b|\bletf\b", "left", t)
    t = re.sub(r"\brigth\b|\brgiht\b|\brihgt\b", "right", t)
    t = re.sub(r"\bstraig?th?en", "straighten", t)  # "straigthen", "straiten"
    t = re.sub(r"\b(that|what)s\b", r"\1", t)  # "thats too much", typed without the apostrophe
    t = re.sub(r"(^|, |\band |\bthen )(?:(both|the|his|her|your) )?(?:arms|hands) (?:shoot|go|fly|thrust|reach|punch) straight up\b",
               lambda m: f"{m.group(1)}put {m.group(2) or 'both'} hands above the head", t)  # "arms shoot straight up": over the head
    t = re.sub(r"\b([lr])\.?(?= (?:hand|arm|wrist|elbow|shoulder|foot|leg|knee|ankle|hip|heel|toe|glove|fist|shin|thigh)s?\b)",
               lambda m: "left" if m.group(1) == "l" else "right", t)  # "the L hand", "his r. knee"
    t = re.sub(r"\b(?:the )?(?:take ?off|landing|start|end|beginning|ending)(?: (?:and|n|&) (?:the )?(?:take ?off|landing|start|end|beginning|ending))? "
               r"(?:stay|stays|remain|remains|should stay|can stay) (?:at )?(?:normal(?: speed)?|the same|as (?:they|it) (?:are|is)|untouched|unchanged)\b",
               "keep the rest as it is", t)  # "slo-mo the airborne bit, takeoff n landing stay normal": what to leave
    t = re.sub(r"(?<=\w) n (?=\w)", " and ", t)  # "lean him left a bit n make the arms bigger"
    t = re.sub(r"\b(arms|legs|hands|feet|knees|elbows|they|shoulders|hips|steps) r (?=\w)", r"\1 are ", t)  # "arms r way too busy"
    t = re.sub(r"\ba full (second|beat|moment)\b", r"a \1", t)
    t = re.sub(r"^(?:wait|hold on|hang on)(?=,? (?:no|sorry|actually|i meant|not)\b)", "", t)  # "wait no, ...": not a pause
    t = re.sub(r"\btil\b", "till", t)
    t = re.sub(r"\bb4\b", "before", t)
    t = re.sub(r"([a-z])\1{2,}", r"\1", t)  # "waaay", "sooo", "slooow": the letter once
    t = re.sub(r"\blil\b", "little", t)
    t = re.sub(r"\bshld\b", "should", t)
    t = re.sub(r"\bthru\b", "through", t)
    t = re.sub(r"\b(he|she)s\b", r"\1", t)  # "while hes walking": as "he's" is read
    t = re.sub(r"\bgotta\b", "has to", t)
    t = re.sub(r"\brn\b", "now", t)  # (not "right now": a side)
    t = re.sub(r" \b(?:af|tbh|imo|lmao|lmfao|fr)\b", "", t)  # "feels floaty af": chat intensifiers and asides
    t = re.sub(r"\bw\b(?= (?:the|his|her|my|your|a|both|bent|straight)\b)", "with", t)  # "w the other hand"
    t = re.sub(r"\bcover(s|ed|ing)? up\b", r"cover\1", t)  # "cover up his face": the face, not up
    t = re.sub(r"\bsnap (it|that|the (?:punch|kick|jab|arm)) (?:out|up)\b", r"make \1 snappier", t)
    t = re.sub(r"\b(pump|swing|shake|move|work)(?:s)? (?:the |his |her )?(arms|legs) and (?:the |his |her )?(arms|legs)\b", r"\1 the \2 and \1 the \3", t)
    t = re.sub(r"\bglove(s?)\b", r"hand\1", t)  # a boxer's gloves are his hands
    t = re.sub(r"\bup top\b", "at the top", t)
    t = re.sub(r"\b(?:sink|drop|lower|crouch|get) (?:him|her|them) (?:a (?:bit|little|lot) )?(?:lower|down|deeper)\b", "sink lower", t)
    t = re.sub(r"\bpick(?:s|ing)? (?:up )?the pace(?: up)?\b", "speed up", t)
    t = re.sub(r"\b(?:once|after|when|as soon as) (?:he|she|they|you)(?:'s|'re| is| are)? off the (?:ground|floor)(?: ,)? (?:and )?(?:until|till|up to) (?:he|she|they|you) "
               r"(?:touch(?:es)?|comes?|gets?|is|are|lands?) (?:back )?(?:down|on the (?:ground|floor))\b", "during the airtime", t)  # the whole flight
    t = re.sub(r"\bkeep (?:the |his |her |their |your )?((?:left |right )?(?:foot|feet|heel|heels)) (?:flat )?on the (?:ground|floor)\b", r"keep the \1 planted on the floor", t)  # planted, not placed (unless it starts in the air: `_fix`)
    t = re.sub(r"\bneither (foot|hand|arm|leg|knee|elbow)\b", lambda m: "the " + {"foot": "feet", "knee": "knees", "elbow": "elbows"}.get(m.group(1), m.group(1) + "s"), t)
    t = re.sub(r"\b(?:both|them both|em both)\b(?= planted)", "both feet", t)  # "keep em both planted"
    t = re.sub(r"\bstill (?=(?:too|hunched|slouched|slouching|bent|leaning|looks?|seems?|feels?|a bit|kind of|kinda|way|so|low|high|stiff|off|not)\b)", "", t)  # "he's still hunched": yet, not motionless
    t = re.sub(r"\b(?:crank|dial|bump|jack|ramp) up (?:the )?", "more ", t)  # "crank up the elbow bend"
    t = re.sub(r"\b(the|whole|entire|his|her|that|this) get[ -]?up\b", r"\1 getup", t)  # the motion, not a direction
    t = re.sub(r"\b(?:get|put|throw|stick|fling|shoot)(?:s)? (?:both |the |his |her |their )?arms up\b", "put both hands above the head", t)  # (straight up: the shoulders' flexion)
    t = re.sub(r"\b(?:no ,? )?(?:the |your |his |her |my )?other (left|right)\b(?! (?:arm|hand|leg|foot|knee|elbow|shoulder|hip|wrist|ankle|side))", "the other way", t)  # "other left lol"
    t = re.sub(r"\blike (?=(?:half a|a couple|a few|about|one|two|three|four|five|ten)\b|\d)", "", t)  # "for like half a sec"
    t = re.sub(r"\b(?:at |on )?(?:the )?(?:very )?(?:peak|top|height|apex|highest point) of (?:the |his |her |that )?(kick|punch|jab)\b", r"at the \1", t)  # the kick's height, not the body's
    t = re.sub(r"\beverything (?:before|up to|until|till|leading up to|leading into) (?:the |his |her )?(kick|punch|jump|landing)\b", r"into the \1", t)
    t = re.sub(r"\b(?:while|as) (?:he|she|they|you) (?:does|do|is doing|are doing) (?:it|that|this)\b", "", t)  # the time the other clause says
    t = re.sub(r"\b(a couple(?: of)?|couple of|a few|few|an|one|two|three|four|five|six|seven|eight|nine|ten|half(?: an?)?)"
               r" (cm|centimet(?:er|re)s?|inch(?:es)?|deg(?:rees?)?|met(?:er|re)s?)\b",
               lambda m: f"{_NUMBER_WORDS[m.group(1)]:g} {m.group(2)}", t)
    t = re.sub(r"\b(\d+(?:\.\d+)?) ?inch(?:es)?\b", lambda m: f"{float(m.group(1)) * 2.54:g} cm", t)  # the language's units are cm
    t = re.sub(r"\b(looks?|looking|feels?|feeling) (off|wrong|weird|odd|funny|strange|janky|wonky)\b(?! (?:to|into|toward|towards|at|over)\b)", r"is \2", t)  # a complaint, not a look
    t = re.sub(r"\bout front\b", "forward", t)
    t = re.sub(r"\bout (?=forward\b|in front\b|ahead\b)", "", t)  # "fire the hand out forward": forward, not out to the side
    t = re.sub(r"\bbefore (?:(?:he|she|they|it) )?(?:coming|comes|come|dropping|drops|falling|falls) (?:back )?down\b", "", t)  # "hang at the peak b4 coming down": at the peak
    t = re.sub(r"\bslo(?:w)?[ -]?mo\b", "slow motion", t)
    t = re.sub(r"\b(he|she|they|you|it) (?:actually|finally) (?=\w)", r"\1 ", t)
    t = re.sub(r"(^|, )right (as|when|after|before|at|on) (?=the |his |her |he |she |they |you )", r"\1just \2 ", t)  # "right as his left foot lands": just as
    t = re.sub(r"\b(?:sit|sink|get|go|drop|settle) (?:a (?:bit|little|lot) )?(?:deeper|further down|lower)(?= (?:into|in) (?:the |his |her )?(?:crouch|squat|stance)\b)", "sink lower", t)
    t = re.sub(r"\b(?:goes|go|going) for (?:the |a |his |her )?(kick|punch|jump)\b", r"\1s", t)  # "before he goes for the kick": before he kicks
    t = re.sub(r"\bspeed ((?:the |his |her |your |this |that )?(?:whole |entire )?(?:dance|walk|run|kick|punch|jump|motion|clip|thing|whole thing|move|getup|roll|crawl|"
               r"cartwheel|spin|flip|backflip|routine|combo|sequence)) up\b", r"speed up \1", t)
    t = re.sub(r"\b(?:the |his |her )?(?:bottom|lowest point|deepest point) of (?:the |his |her )?dip\b", "the bottom of the crouch", t)  # a dip named as a moment
    t = re.sub(r"\b(before|until|till) (?:he|she|they|you) (?:launches|launch|springs? up|explodes? up|leaves the (?:ground|floor))\b", r"\1 take off", t)  # "before he launches"
    t = re.sub(r"\b(?:dip|dips|dipping)\b(?! (?:the|his|her|your|its|that|this|both)\b)", "sink", t)  # "he should dip": the body, down
    t = re.sub(r"\bem\b", "them", t)
    if re.search(r"\belbows\b", t) and not re.search(r"\b(?:arms|hands)\b", t):  # "elbows are flaring out, tuck em in": the elbows
        t = re.sub(r"\b(?:tuck|pull|keep|bring|draw)(?:s|ed|ing)? them (?:in|close|closer|tight)\b", "tuck the elbows in", t)
    if re.search(r"\b(?:arms|hands|elbows)\b", t):  # "arms flailing on the kick, tuck em in tight": the hands in to the body
        t = re.sub(r"\b(?:tuck|pull|keep|bring|draw)(?:s|ed|ing)? (?:them|the arms|his arms|her arms|both arms|the hands|his hands|her hands)"
                   r" (?:in|close|closer|tight)(?: (?:tight|close|closer|to (?:the |his |her )?(?:body|sides|chest)))*\b", "put both hands towards the hips", t)
    t = re.sub(r"\bslump(?:s|ed|ing)?(?: over)?(?: to| toward| towards| onto| over to) (?:the |his |her |their )?(left|right)(?: side)?\b", r"leaning to the \1", t)
    t = re.sub(r"\bbring ((?:his |her |the |your )?(?:left |right )?(?:hand|wrist|fist|hands|fists)) (?:over |up |across |down )?to touch\b", r"put \1 on", t)
    t = re.sub(r"\bsink (?:in|down )?(?:into|onto) (that|the|his|her|your) knee\b", r"bend \1 knee", t)
    t = re.sub(r"\b(?:just )?that (?:arm|leg|hand|foot)\b(?= down| back| up)", "it", t)
    t = re.sub(r"\bsoften (them|it|the knees|the elbows)(?: up)?\b", r"bend \1 slightly", t)  # "knees are locked, soften them up"
    t = re.sub(r"\b(?:just )?that one\b(?= down| back| up)", "it", t)  # "tone just that one down"
    t = re.sub(r"\bstraighten (?:him|her|them) up\b", "lean back", t)  # "straighten him up, he's hunched": out of the hunch
    t = re.sub(r"\bcrouched\b", "crouch", t)
    t = re.sub(r"\bthe (?:one|leg|foot) (?:he|she|they|you)(?:'s|'re| is| are)? standing on\b", "the standing leg", t)
    t = re.sub(r"\b(?:while|when) (?:he|she|they|you)(?:'s|'re| is| are)? up there\b", "", t)  # the moment just said
    t = re.sub(r"\b(?:tighten|speed|quicken|hurry)( (?:it|this|that|things|everything|the \w+))? up( (?:the |his |her )?(?:whole |entire )?\w+)? (?:by )?(?:about |around |roughly |~)?"
               r"(\d+(?:\.\d+)?) ?(?:percent|per cent|%)", r"speed\1 up\2 \3% faster", t)  # "tighten it up ~30%": 30% faster, not 0.3x
    t = re.sub(r"\btighten( [^,%]*?)? by (?:about |around |roughly |~)?(\d+(?:\.\d+)?) ?(?:percent|per cent|%)", r"speed\1 up \2% faster", t)  # "tighten everything ... by 30%"
    t = re.sub(r"\bslow( (?:it|this|that|things|everything|the \w+))? down (?:by )?(?:about |around |roughly |~)?(\d+(?:\.\d+)?) ?(?:percent|per cent|%)",
               r"slow\1 down \2% slower", t)
    t = re.sub(r"\b(twice|two times|three times|2x|3x) (slower|faster|quicker)\b",
               lambda m: f"{m.group(1)} as {'slow' if m.group(2) == 'slower' else 'fast'}", t)  # "twice slower": twice as slow
    t = re.sub(r"\bhalf as much (ground |distance |travel )?again\b", r"50% more \1", t)  # "half as much ground again as now": 1.5x
    t = re.sub(r"\b(?:i want |give (?:him|her|them) )?(?:(?:something|about|roughly|around|like|maybe) )*(\d+) ?(?:percent|per cent|%) more (?:range(?: of motion)?|movement|motion|swing) "
               r"(?:through|in|at|of|from) (?:the |his |her |both )?(shoulders|arms|hips|legs)(?: on (?:each|both) sides?)?\b",
               lambda m: f"make the {'arms' if m.group(2) in ('shoulders', 'arms') else 'legs'} swing {m.group(1)}% bigger", t)  # "50% more range through the shoulders"
    t = re.sub(r"\b(\d+(?:\.\d+)?) ?(?:percent|per cent|%)(?! (?:faster|slower|quicker|more|less|bigger|smaller|further|farther|longer|shorter))",
               lambda m: _percent(t[: m.start()], float(m.group(1)) / 100), t)
    t = re.sub(r"\bsink (?:him |her |them |it )?(?:down )?into (?:his |her |their |the |your )?(?:legs|knees|hips)\b", "sink lower", t)
    t = re.sub(r"\b(?:more|extra|better) (?:ground )?clearance\b", "higher", t)  # a foot's clearance is its height over the floor
    t = re.sub(r"\blet (?:the |his |her |that )(punch|jab|kick|strike)(?:es|s)? (?:land|connect|hit|finish|extend|reach)\w*(?: fully| all the way)?\b",
               r"at the \1", t)  # "let the punch land and hang there a beat": a time, then what to do at it
    t = re.sub(r"\b(punch|jab|strike|hook|cross|kick)(?:es|s)? (?:should |needs to |has to |must |to )?land\b", r"\1", t)  # "the punch should land higher": the punch higher
    t = re.sub(r"\b(straighten\w*)((?: \w+){0,3}?) out\b", r"\1\2", t)  # "straighten it out": straighten it
    t = re.sub(r"\b(\w+)n't\b", lambda m: {"ca": "can", "wo": "will"}.get(m.group(1), m.group(1)) + " not", t)
    t = re.sub(r"'(s|re|ll|ve|d|m)\b", "", t)
    t = re.sub(r"\b(\w+) (is |are )?(too|so|way too) (slow|fast|quick) and (?:too |so |way too )?(low|high|short|small|big|wide)\b",
               lambda m: f"{m.group(1)} {m.group(2) or ''}{m.group(3)} {m.group(4)} and {m.group(1)} {_TOO[m.group(5)]}", t)  # "kick's too slow and too low": both, of the kick
    t = re.sub(r"^(?:bro|dude|man|yo|ugh|lol|ok so|so|eh|hmm|um|uh|well)\b,? ", "", t)
    t = re.sub(r"\bi mean\b,? ?|\bfinally (?=up\b|on (?:his|her) feet\b)", "", t)  # "i mean once his right foot is planted", "once he is finally up"
    t = re.sub(r"\b(?:once|when|after) [^(),.]{3,40} \((?:in |for |over )?(?:about )?(?:the )?((?:last|first|final) (?:second|half second|\d+ seconds|two seconds|few seconds))"
               r"(?: or so)?\)", r"in the \1", t)  # "once he is up on his feet (last second or so)": the time said in the parenthesis
    t = re.sub(r"\bon (his|her|the) hip,? (left|right) side\b", r"on \1 \2 hip", t)  # "on his hip, right side"
    t = re.sub(r"\bscratch (?:his|her|their|the) head\b(.*?),? (?:with|w/?) the hand on (?:his|her|the) (left|right)(?: side)?\b",
               r"put the \2 hand on the head\1", t)  # "scratch his head at the end, w/ the hand on his left side"
    t = re.sub(r"\bscratch (?:his|her|their|the) head\b", "put a hand on the head", t)
    t = re.sub(r"\b(?:oughta|ought to|gotta) be\b", "should be", t)
    t = re.sub(r"\bpalms?\b", "hand", t)  # "her right palm on top of her head": the hand
    t = re.sub(r"\b(resting|sitting) up on top of\b", r"\1 on top of", t)
    t = re.sub(r"\bin (?:one|the same|a single) (?:spot|place)\b", "in place", t)  # "keep the left foot in one spot": not inward
    t = re.sub(r"\bloosen (?:up )?(?:the |his |her )?(arms|legs|shoulders)(?: up)?(?: (?:so|and) (?:that )?(?:they|the \1) (?:really |actually )?(?:pump|swing|move))?\b",
               r"pump the \1 a lot", t)  # "loosen the arms up so they really pump": a bigger swing, not a way up
    t = re.sub(r"\blike (?:there (?:is |s )?|(?:he|she|they) (?:has|have|swallowed|got) )?(?:a |an )?(?:broom|broomstick|stick|pole|rod|board|plank)"
               r"(?: (?:up|in|stuck up|stuck in|down) (?:his|her|their) (?:back|butt|spine|behind|shirt))?\b",
               "" if re.search(r"\bstiff\b", t) else "too stiff", t)  # a broom up her back: stiff (unless said already)
    t = re.sub(r"\bdrag (?:the |his |her )?(left|right) (?:toe|toes|foot)(?: tip)? (?:along|across|on) the (?:floor|ground)\b",
               r"keep the \1 foot on the ground", t)  # "drag the right toe along the floor"
    t = re.sub(r"\s*\binstead of (?:picking|lifting|raising) (?:it|them) up\b", "", t)
    t = re.sub(r"\b((?:sticks?|pokes?|juts?) (?:way |right |too far )?(?:out )?in front\b[^,.]*[,.] ?(?:so )?(?:pull|bring|tuck|draw) (?:it|them)) in(?: closer)?(?: to (?:his|her|the) body)?\b",
               r"\1 back", t)  # "his arm sticks way out in front ..., pull it in closer to his body": back toward him
    t = re.sub(r"\b(?:(?:his|her|the) )?chin (?:tucked|tuckd|tuck|in|down)\b", "tuck the chin", t)  # "chin tucked": the head tipped down
    t = re.sub(r"\b(?:eyeing|eying|watching|spotting|looking at) (?:his |her |the )?(?:landing spot|landing|landing zone|feet|toes|floor|ground)\b", "looking down", t)
    t = re.sub(r"\bease (?:the rest(?: of it)?|it|that) out\b", "", t)  # "ease the rest of it out, slower": the slower said
    t = re.sub(r"\b(smaller|bigger|larger) overall\b", r"\1 movements", t)
    t = re.sub(r"\blean(?:s|ing)? into (?:the |that |this |his |her )?(punch|kick|jab)\b", r"lean forward at the \1", t)
    t = re.sub(r"\s+[-\u2013\u2014]+\s+|\s*[\u2013\u2014]\s*", " , ", t)  # a dash between words parts clauses
    t = re.sub(r"(?<=\d)\.(?=\d)", "<dot>", t)
    t = re.sub(r"\b(?:get|put|shift|move|bring|transfer)s? (?:the |his |her |their )?(?:body ?)?weight\b[^:,.;]*:\s*|"
               r"(?:^|(?<=[.!?] ))(?:(?:he|she|they|you) (?:needs? to|should|has to|must|have to)|i (?:need|want)) [^:,.;]*:\s*", "", t)  # "get the weight forward: tilt the torso", "she needs to absorb it: sink the hips": the aim, then how
    t = re.sub(r"^for (?:the |a |my |our |this )?[\w -]{1,30}? (?:demo|comparison|shot|video|reel|scene|game|project|study|class|lesson|trailer|cutscene|sprint|fight scene)\b,? ", "", t)  # "for the rehab demo ...": what it is for
    t = re.sub(r"[.!?;:]", ",", t)
    t = t.replace("<dot>", ".")
    t = re.sub(r"(?<=[a-z])-(?=[a-z])", " ", t)
    t = re.sub(r"[^a-z0-9_.,% ]", " ", t)
    t = re.sub(r"\s*,\s*", " , ", t)
    t = re.sub(r"\s+", " ", t).strip(" ,")
    t = re.sub(r"[a-z]{4,}", lambda m: _spelled(m.group(0)), t)
    t = re.sub(r"\b(?:just |by |only )?a hair\b", "a tiny bit", t)  # an amount, not hair
    t = re.sub(r"\b(?:peer|peek|peep|gaze|stare)(?:s|ing|ed)? (?=(?:way |far |back |right |all the way )*over (?:his|her|the|your|their) (?:left |right )?shoulder)",
               "look ", t)  # "peering over his right shoulder": a look
    t = re.sub(r"\b(?:loads|tons|heaps|a ton|a bunch) (more|less)\b", r"a lot \1", t)
    t = re.sub(r"\bhold (?:the |his |her )?(?:very )?(?:top|peak|apex|height) of (?:the |his |her |that )?(jump|kick|punch|leap|hop)\b", r"pause at the top of the \1", t)
    t = re.sub(r"\btakes? (twice|two times|three times|\d+(?:\.\d+)? ?(?:x|times)) as long\b", r"\1 as slow", t)  # "make the roll take twice as long"
    t = re.sub(r"\btakes? half as long\b", "twice as fast", t)
    t = re.sub(r"\btighten (?:up )?(?:everything|it all|the timing)\b", "speed it up", t)
    t = re.sub(r"\b(?:in |for |during |over )?the (first|last) half (?:a )?second\b", r"in the \1 0.5 seconds", t)
    t = re.sub(r"\b(?:while|as long as) (?:he|she|they|you) (?:is |are )?(?:up )?in the air\b", "during the airtime", t)  # the whole flight
    t = re.sub(r"\b(?:even |still )?(higher|lower|further|wider|faster|slower|more|less) (?:still|yet)\b", r"\1", t)  # "higher still": more, not held still
    t = re.sub(r"\block(?:s|ed)? out (the |his |her |that |your )?((?:left |right |punching |kicking )?(?:arm|elbow|leg|knee))\b", r"straighten \1\2 fully", t)  # lock out the arm
    t = re.sub(r"\b(?:further|farther) (out|apart|up|down|in|away)\b", r"more \1", t)  # "further out to the side": out, not forward
    t = re.sub(r"\b(?:up )?to (?:the |his |her |their |your )?(?:head|face|eye|chin|shoulder|chest) (?:height|level)\b", "up a lot", t)  # a height, not a contact
    t = re.sub(r"\b(higher|raise|raises|lift|lifts|up)\b([^,]*) , up a lot$", r"\1\2 a lot", t)  # "kick higher, up to head height"
    t = re.sub(r" , (?:like|about|around|roughly|say) (?:at |to )?(?:the |his |her |their |your )?(?:face|head|chin|eye|shoulder|chest|waist|hip|knee)s?"
               r"(?: (?:height|level))?$", "", t)  # "kick lower, like at his waist": how far, said again
    t = re.sub(r"\b(?:the |his |her |your )?(left|right) (arm|hand) (?:is |goes |going )?(?:up )?reach(?:es|ing)? (?:up )?(?:for|to|toward|towards) the (?:sky|ceiling|heavens|stars)\b",
               r"put the \1 hand above the head", t)  # "the right arm reaching for the sky": that arm alone
    t = re.sub(r"\breach(?:es|ing)? (?:up )?(?:for|to|toward|towards) the (?:sky|ceiling|heavens|stars)\b", "put both hands above the head", t)
    t = re.sub(r"\b(?:(?:put|stick|shove|tuck|keep) )?(?:(his|her|their|the|both) )?hands (?:in|into) (?:his |her |their |the )?pockets\b",
               lambda m: f"put {m.group(1) or 'both'} hands on the hips", t)  # the nearest the skeleton has: hands at the hips
    t = re.sub(r"\b(?:cross|fold)(?:es|ed|s)? (?:his |her |their |your |the |both )?arms(?: (?:over|across|in front of) (?:his |her |their |your |the )?chest)?\b|"
               r"\b(?:with )?(?:his |her |their |your |the )?arms (?:are |stay |kept )?(?:crossed|folded)(?: (?:over|across|in front of) (?:his |her |their |your |the )?chest)?\b",
               "put the left hand in front of the right shoulder slightly and the right hand in front of the left shoulder slightly", t)  # crossed
    t = re.sub(r"\b(?:shade|shades|shading|shield|shields) (?:his |her |their |the )?eyes with (?:his |her |their |the )?(left|right) hand\b",
               r"put the \1 hand in front of the head", t)
    t = re.sub(r"\b(?:scratch|scratches|pat|pats|rub|rubs|tap|taps|touch|touches|grab|grabs|hold|holds) (?:his |her |their |the )?(head|chest|belly|stomach|knee|left knee|right knee|"
               r"hip|left hip|right hip|shoulder|left shoulder|right shoulder|heart) with (?:his |her |their |the )?(left|right) hand\b",
               lambda m: f"put the {m.group(2)} hand on the {m.group(1)}", t)
    t = re.sub(r"\b(?:on|over) (?:his |her |their |the )?(?:heart|breastbone|sternum)\b", "on the chest", t)
    t = re.sub(_EYES_ON + r"(?:on|to|at|down at|toward|towards) (?:the )?(?:ground|floor|feet|shoes)\b", "look down", t)
    t = re.sub(r"\b(left|right) heel (?:strikes|hits|touches down|lands|comes down|plants)\b", r"\1 foot lands", t)
    t = re.sub(r"\b(?:the )?(left|right) (?:foot |heel )?(first|second|third|fourth|last|final) (?:plant|landing|touchdown|touch down|foot ?fall|heel strike)\b",
               r"the \2 time the \1 foot lands", t)  # "after the R foot's last plant"
    t = re.sub(r"\b(?:when|as|once) (?:the |his |her |your )?(left|right) (?:foot |heel )?(?:lands|touches down|hits the (?:ground|floor)|comes (?:back )?down|plants) "
               r"(?:for )?the (first|second|third|fourth|last|final) time\b", r"the \2 time the \1 foot lands", t)  # "when the right foot lands for the second time"
    t = re.sub(r"\bby the time\b", "when", t)  # "by the time his right foot comes down, ..."
    t = re.sub(r"\b(?:(?:his|her|the|their) )?(?:guard |lead |rear |free |other )?((?:left |right )?(?:arm|arms|leg|legs|foot|feet|hand|hands)) (?:is |are |keeps? |keep )?"
               r"(?:flopping|flapping|flailing|flinging|waving|flying|jerking|thrashing|whipping|swinging) (?:around|about|everywhere|all over(?: the place)?)"
               r"(?: like (?:a |an )?\w+(?: \w+)?)?", r"the \1 moving too much", t)  # "his left arm is flopping around like a noodle"
    t = re.sub(r"\b(?:he|she|they|he is|she is|they are) (?:flopping|flapping|flailing|flinging|waving|throwing|whipping|swinging) (?:his|her|their|the) "
               r"(arms|legs|feet|hands|arm|leg) (?:around|about|everywhere|all over(?: the place)?)(?: like (?:a |an )?\w+(?: \w+)?)?", r"the \1 moving too much", t)
    t = re.sub(r"\b(?:chill|calm|settle|tame)( the \w+| it| them| that| his \w+| her \w+)? (?:out|down)\b", r"tone\1 down", t)  # "chill the legs out"
    t = re.sub(r"\b((?:the |his |her )?\w+(?: \w+)?)((?: (?:before|after|during|on|in) (?:the )?\w+)?) (?:is|are|looks?|feels?|seems?) (?:\w+ )?"
               r"(?:puny|weak|tiny|timid|wimpy|lame|small|flat|weak sauce) , (?:(exaggerate|amplify|boost|enlarge) (?:it|them|that)|(pump|amp|beef) (?:it|them|that) up)\b",
               lambda m: f"{m.group(3) or 'exaggerate'} {m.group(1)}{m.group(2)}", t)  # "the arm swing before takeoff is kinda puny, exaggerate it"
    t = re.sub(r"\bnon (punching|kicking) the (arm|hand|leg|foot)\b", r"non \1 \2", t)
    if "moving too much" in t:  # "his left arm is flopping around ..., tone it way down": that movement smaller
        t = re.sub(r"\btone (it|them|that|this|(?:the |his |her )?(?:left |right )?(?:arm|arms|leg|legs|feet|hands)) (way |a lot |a bit |a little |right )?down\b",
                   lambda m: f"make {m.group(1)} move {m.group(2) or ''}less", t)
    if re.search(r"\b(?:left|right) foot\b", t):  # "right before her left foot leaves the floor, sink deeper into the crouch": lower, at the time the foot says
        t = re.sub(r"\b(sink|sinks|drop|drops|settle|settles)( deeper| lower| further| more)? into (?:the |his |her |that )?(?:crouch|squat)\b",
                   lambda m: f"{m.group(1)}{m.group(2) or ' deeper'}", t)
    t = re.sub(r"\bgive (?:it|him|her|them|that|this) (?:a |one )?(little |tiny |short |brief |quick |small )?(?:beat|pause|hitch|breath|moment)\b",
               lambda m: f"pause {'briefly' if m.group(1) else 'for a moment'}", t)  # "give it a little beat when ...": a pause
    t = re.sub(r"\b(?:the |his |her )(?:whole )?(?:dance|routine|performance|whole thing|motion|movement|movements|moves) (?:look |looks |feel |feels |go |goes )?(bigger|larger|smaller)\b",
               r"\1 movements", t)  # "make the dance bigger": the whole body's movement
    t = re.sub(r"\b(?:the )?(?:halfway|half way|midway|mid way) (?:point|mark)\b|\bthe mid ?point\b", "halfway", t)
    t = re.sub(r"\b(speed up|slow down|quicken|hurry|stretch out|slow|speed) the (?:very )?(end|ending|finish|last part|start|beginning|opening|first part)\b",
               lambda m: f"{m.group(1)} {'in the last second' if m.group(2) in ('end', 'ending', 'finish', 'last part') else 'in the first second'}", t)
    t = re.sub(r"\b(speed up|slow down|quicken|hurry|stretch out|slow|speed) the (?:very )?middle(?: part)?(?: of (?:the |his |her )?\w+)?\b", r"\1 around the middle", t)
    t = re.sub(r"\b(?:during|through|throughout|in|for) (?:the |his |her )?(?:whole |entire )?(cartwheel|flip|backflip|roll|crawl|getup|get up|spin|routine|dance|walk|run|combo|combination|sequence)\b|"
               r"\bthe (?:whole|entire) (?:combo|combination|sequence)\b|"
               r"\b(?:during|through|throughout|in|for|over) (?:the |his |her )?(?:whole|entire) (?:kick|punch|jump|leap)\b",
               "throughout", t)  # the clip's own movement, the whole of the action said: all of it
    t = re.sub(r"\b(?:glued|stuck|pinned|locked|fixed|nailed|clamped|held|tight|tucked) (?:to|on|onto|against) (the |his |her |their |your )?"
               r"(chest|head|hips?|belly|stomach|face|shoulders?|knees?|waist|thighs?|left \w+|right \w+)\b", r"on \1\2", t)  # a place on the body, not a fixed point
    t = re.sub(r"\b(shorter|longer|bigger|smaller|wider) (?:, |and )(quicker|faster|slower|lighter) (steps|strides)\b", r"\1 \3 and \2 \3", t)
    t = re.sub(r"\b(run|walk|jog|march|step|dance|jump|hop)(?:s|ing)? (?:in place|on the spot)\b", r"\1 on the spot", t)
    t = re.sub(r"\btone (?:everything|it all|the whole thing|the whole motion|all of it|(?:every bit of |all of )?(?:the |his |her )?(?:movement|movements|motion|moves|gestures))(?: down)?\b",
               "tone it down", t)  # "tone every bit of the movement down": the whole body's size, not a way down
    t = re.sub(r"\b(?:keep |have )?(?:the |his |her )?head (?:tucked|tucked in|down and tucked)\b|\btuck (?:the |his |her )?head(?: in)?\b", "tuck the chin", t)
    t = re.sub(r"\bmore (?:height|air|elevation|lift) (?:on|in|for|with) (?:the |his |her |that )?(kick|punch)\b", r"\1 higher", t)
    t = re.sub(r"\bmore (?:height|air|elevation|lift)(?: (?:on|in|for|with) (?:the |his |her |that )?(?:jump|flip|backflip|leap|hop|cartwheel))?\b(?! time)", "jump higher", t)
    t = re.sub(r"\b(?:do|perform|throw) (?:the |his |her |that )?(cartwheel|flip|backflip|roll|spin|kick|punch|jump|dance|walk|routine|move) "
               r"(?:to|on|toward|towards|with) the (?:other|opposite) (?:side|direction|way)\b", "mirror the whole thing", t)
    t = re.sub(r"\b(dip|dips|drop|drops)(?= (?:the |his |her |their |your )?(?:hips|pelvis|waist)\b)", "lower", t)
    t = re.sub(r"\b(?:turn|rotate|twist)(s|ed)? (?:his |her |their |the )?(?:whole )?upper body\b", r"turn\1 the torso", t)
    t = re.sub(r"\b(?:(?:does not|not) get|get|gets|needs?|give (?:him|her|them|it)?) (?:enough|more|much more|a lot more|some more|a bit more) (?:air|height|hang)\b"
               r"(?! time)", "jump higher", t)  # "he doesn't get enough air"
    t = re.sub(r"\b(?:(?:the |his |her )?landing (?:is |looks |feels )?(?:too |so |a bit )?(?:stiff|hard|harsh|rigid|heavy)|(?:lands?|landed) (?:too |so |a bit )?(?:hard|stiff|heavy|heavily)|"
               r"(?:make )?(?:the |his |her )?landing (?:less (?:stiff|hard|harsh|rigid)|softer|smoother))\b", "soft landing", t)
    t = re.sub(r"\badd (?:a little |a bit of |a touch of |some |more |a lot of |a lot more |extra )?(bounce|swing|arm swing|energy|bob)\b",
               lambda m: f"{'a little ' if re.search(r'little|bit|touch', m.group(0)) else ''}more {m.group(1)}", t)
    t = re.sub(r"\b(kick|punch|jab|strike)(?:es|s)? with (?:the |his |her |their |your )?(left|right)(?: one)?(?! (?:hand|arm|fist|leg|foot))\b",
               lambda m: f"{m.group(1)} with the {m.group(2)} {'leg' if m.group(1) == 'kick' else 'hand'}", t)
    return t


@functools.cache
def _vocabulary() -> frozenset[str]:
    """Every word the rules of this module and the declines know: the words of their string constants
    (their patterns, tables and messages; not their docstrings, whose examples may be misspelt)."""
    words: set[str] = set()
    for module in (__file__, _declines.__file__):
        tree = pyast.parse(Path(module).read_text(encoding="utf-8"))
        docs = {id(n.value) for n in pyast.walk(tree) if isinstance(n, pyast.Expr) and isinstance(n.value, pyast.Constant)}
        for node in pyast.walk(tree):
            if isinstance(node, pyast.Constant) and isinstance(node.value, str) and id(node) not in docs:
                words.update(re.findall(r"[a-z]{3,}", re.sub(r"\\[a-zA-Z]", " ", node.value)))
    return frozenset(words)


def _spelled(word: str) -> str:
    """`word` as the rules spell it, where it is one slip from a single word they know and is not one
    itself: two letters swapped ("shoudler", "slihgtly"), one doubled ("strraight"), or, in a word of seven
    letters or more, one dropped ("sholder"). Shorter words with a letter dropped, and letters added or
    changed, are left alone: they make other words ("swaying", "saying")."""
    known = _vocabulary()
    if word in known:
        return word
    near = {word[:i] + word[i + 1] + word[i] + word[i + 2:] for i in range(len(word) - 1)}
    near |= {word[:i] + word[i + 1:] for i in range(1, len(word)) if word[i] == word[i - 1]}
    if len(word) >= 7:  # a long word with a letter dropped ("sholder"); short ones make other words
        near |= {word[:i] + ch + word[i:] for i in range(1, len(word) + 1) for ch in "abcdefghijklmnopqrstuvwxyz"}
    found = {w for w in near - {word} if w in known or w.endswith("s") and w[:-1] in known}  # "gaurds": guard, guards
    return next(iter(found)) if len(found) == 1 else word


_ORDINALS = {"1": "first", "2": "second", "3": "third", "4": "fourth", "5": "fifth"}
"""Ordinals typed as numbers ("2nd time"), as words."""

_LIMB_END = {"arm": "wrist", "hand": "wrist", "wrist": "wrist", "foot": "ankle", "leg": "ankle", "ankle": "ankle", "knee": "knee"}
"""The joint whose height says where a limb is ("when the right arm goes up": the wrist)."""

_NUMBER_WORDS = {"a": 1, "an": 1, "one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6,
                 "seven": 7, "eight": 8, "nine": 9, "ten": 10, "half a": 0.5, "a half": 0.5,
                 "couple of": 2, "a couple of": 2, "a couple": 2, "couple": 2, "a few": 3, "few": 3, "half": 0.5, "half an": 0.5}
_NUMBER = r"(\d+(?:\.\d+)?|a couple of|couple of|half a|a few|one|two|three|four|five|six|seven|eight|nine|ten|an|a)"


def _number(word: str) -> float:
    return float(word) if word[0].isdigit() else float(_NUMBER_WORDS[word])


def _words(text: str) -> list[str]:
    return [w for w in re.split(r"[ ,]+", text) if w]


def _cut(text: str, span: tuple[int, int]) -> str:
    return re.sub(r"\s+", " ", text[: span[0]] + " " + text[span[1]:]).strip(" ,")


# --------------------------------------------------------------------------- the motion and context


@dataclasses.dataclass(frozen=True)
class _Context:
    """What the session says about the motion: its action, sides, rate and length."""

    action: str | None
    """kick, punch, jump or walk (from the context text), or None."""
    side: str
    """The acting side: named in the context, else the side whose limb does the action most
    (the motion's facts, `MotionFacts.sides`), else right."""
    kick_side: str
    punch_side: str
    fps: float
    num_frames: int | None
    said_side: bool
    """Whether the context names the side."""
    first_landing: str = "right"
    """The foot that lands first in the motion (`MotionFacts.feet`), else the acting side."""
    last_lift: str = "left"
    """The foot that leaves the floor last before the pelvis's highest frame (a jump's take-off)."""
    back: str = "left"
    """The back foot (`Sides.back`): further behind the pelvis on average."""
    feet: tuple = ()
    """Where each foot is planted (`MotionFacts.feet`)."""
    top_frame: int | None = None
    """The pelvis's highest frame (`MotionFacts.pelvis`)."""
    travel: float | None = None
    """How far the pelvis travels, first frame to last, horizontally (`MotionFacts.pelvis`, metres)."""

    @staticmethod
    def of(request: TranslationRequest) -> "_Context":
        """Read from the context's words and the request's `motion_facts` (data, never the
        `motion_context` text). A request without facts is taken as 30 fps, of unknown length,
        acting with the right side unless its context says otherwise."""
        context = _normalise(request.context)
        action = next((a for a, pattern in _ACTIONS if re.search(pattern, context)), None)
        facts = request.motion_facts
        if action is None and facts is not None and facts.pelvis.rise > JUMP_RISE_M:
            action = "jump"  # no context said it, but the body leaves the floor
        said = re.findall(r"\b(left|right)\b", context)
        kick_side = facts.sides.legs if facts else "right"
        punch_side = facts.sides.arms if facts else "right"
        if said:
            side = said[0]
        elif action == "kick":
            side = kick_side
        elif action == "punch":
            side = punch_side
        else:
            side = "right"
        if said and action == "kick":
            kick_side = side
        if said and action == "punch":
            punch_side = side
        landings = [(f.landings[0], f.side) for f in (facts.feet if facts else ()) if f.landings]
        top = facts.pelvis.highest.frame if facts else 0
        # the last foot to leave the floor before the top; of two that leave together, the one that lifts only then (the
        # take-off's search, `lifts before top`, finds a foot's first lift, and a foot that hopped earlier would give that)
        lifts = [(max(t for t in f.lifts if t < top), -sum(t < top for t in f.lifts), f.side)
                 for f in (facts.feet if facts else ()) if any(t < top for t in f.lifts)]
        return _Context(action, side, kick_side, punch_side, facts.fps if facts else 30.0,
                        facts.frames if facts else None, bool(said), min(landings)[1] if landings else side,
                        max(lifts)[2] if lifts else "left", facts.sides.back if facts else "left",
                        facts.feet if facts else (), top if facts else None, facts.pelvis.travel if facts else None)

    def seconds(self, s: float) -> int:
        return max(1, round(s * self.fps))


_ACTIONS = (
    ("kick", r"\bkick"), ("punch", r"\b(punch|jab|strike|box)"), ("jump", r"\b(jump|hop|leap)"),
    ("walk", r"\b(walk|stroll|step|run|jog|march)"),
)

_ACTION_EVENT = {"kick": "kick", "punch": "punch", "jump": "top"}
"""Each action and the moment its height is (a jump's is its top)."""

# Events: a word of the instruction -> the moment it names.
_EVENT_WORDS = {
    "kick": "kick", "kicks": "kick", "kicking": "kick", "kicked": "kick",
    "punch": "punch", "punches": "punch", "punching": "punch", "punched": "punch", "jab": "punch",
    "strike": "punch", "cross": "punch", "hook": "punch", "uppercut": "punch", "roundhouse": "kick",
    "jump": "top", "jumps": "top", "jumping": "top", "jumped": "top", "leap": "top", "hop": "top",
    "land": "land", "lands": "land", "landing": "land", "landed": "land",
    "step": "step", "steps": "step", "stepping": "step",
}
_EVENT_PATTERN = "(" + "|".join(sorted(_EVENT_WORDS, key=len, reverse=True)) + ")"


class _Program:
    """A program being written: lets and edits, each with the comment that justifies it."""

    def __init__(self, request: TranslationRequest, ctx: _Context, loaded: str | None = None):
        self.request = request
        self.ctx = ctx
        self.loaded = loaded or request.latest
        self.load_why = f"edit the newest motion of the session, {self.loaded}"
        self.lets: dict[str, tuple[str, ast.Let]] = {}
        self.edits: list[tuple[str, ast.Statement]] = []
        self.instead = False
        """Whether the instruction says "instead": a change that replaces, rather than adds to."""
        self.stretches: dict[ast.Moment, ast.Timing] = {}
        """The range a moment begins, where the words named one ("on the second step": from that step's
        landing to the next step's), for the statements that need a range (`_as_range`)."""

    @functools.cached_property
    def words(self) -> str:
        """The whole instruction, normalised (`_normalise`), for a clause that reads what another said."""
        return _normalise(self.request.instruction)

    def moment(self, event: str) -> ast.NamedMoment:
        """The named moment of an event, defining it (and what it depends on) on first use."""
        if event not in self.lets:
            c = self.ctx
            if event == "kick":
                why = f"the kick is the moment the {c.kick_side} ankle is highest"
                m = _extremum(f"{c.kick_side}_ankle", "highest")
            elif event == "punch":
                why = f"the punch is the moment the {c.punch_side} wrist is furthest from the body"
                m = _extremum(f"{c.punch_side}_wrist", "furthest_from_body")
            elif event == "top":
                why = "the top of the jump is the moment the pelvis is highest"
                m = _extremum("pelvis", "highest")
            elif event == "land" and c.action not in (None, "jump"):
                return self.moment(f"lands_{c.first_landing}")
            elif event == "land_low":  # "sink lower when you land": the bottom of the landing, not its touchdown
                top = self.moment("top")
                why = "the landing's low point is the lowest the pelvis gets after the top of the jump"
                m = _extremum("pelvis", "lowest", ast.After(top))
            elif event == "land":  # the touchdown: the first foot back on the floor after the top
                top = self.moment("top")
                after = [(a, f.side) for f in c.feet for a in f.landings if a > (c.top_frame or 0)]
                side = min(after)[1] if after else c.first_landing
                why = f"the landing is the moment the {side} foot, the first down, lands after the top of the jump"
                m = ast.Contact(ast.Joint(f"{side}_ankle"), "lands", ast.After(top))
            elif event == "step":
                why = f"the step is the moment the {c.side} ankle is highest"
                m = _extremum(f"{c.side}_ankle", "highest")
            elif event == "takeoff":
                if c.action == "jump":
                    top = self.moment("top")
                    why = f"the take-off is the moment the {c.last_lift} foot, the last to go, leaves the floor before the top of the jump"
                    m = ast.Contact(ast.Joint(f"{c.last_lift}_ankle"), "lifts", ast.Before(top))
                else:
                    why = f"the take-off is the moment the {c.side} foot first leaves the floor"
                    m = ast.Contact(ast.Joint(f"{c.side}_ankle"), "lifts")
            elif event == "body_lowest":
                why = "the lowest the pelvis gets"
                m = _extremum("pelvis", "lowest")
            elif event == "risen":  # "once she's standing", "after he comes up out of the roll": up from the body's lowest
                why = "the moment the body is up: the pelvis at its highest after its lowest"
                m = _extremum("pelvis", "highest", ast.After(self.moment("body_lowest")))
            elif event == "crouch":  # "into the crouch", "the bottom of the squat": the body at its lowest (before a jump's top)
                if c.action == "jump":
                    top = self.moment("top")
                    why = "the crouch is the lowest the pelvis gets before the top of the jump"
                    m = _extremum("pelvis", "lowest", ast.Before(top))
                else:
                    why = "the crouch is the lowest the pelvis gets"
                    m = _extremum("pelvis", "lowest")
            elif event == "kick_done":
                kick = self.moment("kick")
                why = f"the kick is done when the {c.kick_side} foot lands after it"
                m = ast.Contact(ast.Joint(f"{c.kick_side}_ankle"), "lands", ast.After(kick))
            elif event.startswith("lands_") and event.endswith("_after_lift"):  # "while the foot is off the floor": back down
                side = event.split("_")[1]
                lift = self.moment(f"lifts_{side}")
                why = f"the moment the {side} foot lands again after it leaves the floor"
                m = ast.Contact(ast.Joint(f"{side}_ankle"), "lands", ast.After(lift))
            elif event.startswith("lands_") and "_after_" in event:  # "when it lands after the punch"
                side, action = event.removeprefix("lands_").split("_after_")
                before = self.moment({"jump": "top"}.get(action, action))
                why = f"the moment the {side} foot lands after the {action}"
                m = ast.Contact(ast.Joint(f"{side}_ankle"), "lands", ast.After(before))
            elif event.startswith(("lands_", "lifts_")) and event.count("_") == 2:
                verb, side, k = event.split("_")
                what = "landing" if verb == "lands" else "lift-off"
                if k == "last":  # the earliest landing (lift-off) after the frame before the last one the facts know
                    times = next((f.landings if verb == "lands" else f.lifts for f in c.feet if f.side == side), ())
                    if not times:
                        return self.moment(f"{verb}_{side}")
                    why = f"the {side} foot's last {what}, at frame {times[-1]} of the motion"
                    m = ast.Contact(ast.Joint(f"{side}_ankle"), verb, ast.After(ast.FrameAt(times[-1] - 1)))
                else:
                    earlier = self.moment(f"{verb}_{side}" if int(k) == 2 else f"{verb}_{side}_{int(k) - 1}")
                    why = f"the {side} foot's {what} number {k}: the first after {what} number {int(k) - 1}"
                    m = ast.Contact(ast.Joint(f"{side}_ankle"), verb, ast.After(earlier))
            elif event.startswith(("lands_", "lifts_")):
                verb, side = event.split("_")
                why = f"the moment the {side} foot {verb} on the floor" if verb == "lands" else f"the moment the {side} foot leaves the floor"
                m = ast.Contact(ast.Joint(f"{side}_ankle"), verb)
            elif event.startswith("furthest_"):  # one of "the punches": that wrist at its furthest from the body
                joint = event.removeprefix("furthest_")
                why = f"the moment the {joint.replace('_', ' ')} is furthest from the body"
                m = _extremum(joint, "furthest_from_body")
            elif event.startswith(("highest_", "lowest_")):  # "when the right arm goes up": its end at its highest
                query, joint = event.split("_", 1)
                why = f"the moment the {joint.replace('_', ' ')} is {query}"
                m = _extremum(joint, query)
            elif event.startswith("swing_") and not next((f.lifts for f in c.feet if f.side == event.split("_")[1]), ()):
                side = event.split("_")[1]  # a clip that starts with the foot in the air and never lifts it again
                why = f"the {side} foot's step: the highest its ankle gets (it does not leave the floor within this clip)"
                m = _extremum(f"{side}_ankle", "highest")
            elif event.startswith("swing_"):
                side = event.split("_")[1]
                lift = self.moment(f"lifts_{side}")
                why = f"the {side} foot's step: the highest its ankle gets after it leaves the floor"
                m = _extremum(f"{side}_ankle", "highest", ast.After(lift))
            elif event.startswith("drive_"):  # "the knee higher on the swing": the knee's own top, not the foot's
                side = event.split("_")[1]  # (of all its swings: a knee is highest when its foot swings through)
                why = f"the {side} knee's drive: the highest it gets"
                m = _extremum(f"{side}_knee", "highest")
            else:
                raise AssertionError(event)
            self.lets[event] = (why, ast.Let(event, m))
        return ast.NamedMoment(event)

    def add(self, why: str, statement: ast.Statement) -> None:
        if isinstance(statement, ast.Pause):  # "a beat at the top, like a freeze for a sec": one hold, said twice
            for i, (_, s) in enumerate(self.edits):
                if isinstance(s, ast.Pause) and s.timing == statement.timing:
                    self.edits[i] = (f"{why}; the same hold said again (not `{s.to_text()}` as well)", statement)
                    return
        if isinstance(statement, ast.Scale):  # "pump both arms harder, 50% more range through the shoulders": one size, said twice
            for i, (_, s) in enumerate(self.edits):
                if isinstance(s, ast.Scale) and (s.part, s.timing) == (statement.part, statement.timing) and (s.amount is None) != (statement.amount is None):
                    if s.amount is None:  # the size said replaces the one left unsaid
                        self.edits[i] = (f"{why}; the same scaling said again (not `{s.to_text()}` as well)", statement)
                    return
        if all(statement != s for _, s in self.edits):
            self.edits.append((why, statement))

    def _used_lets(self) -> list[tuple[str, ast.Let]]:
        """The lets an edit needs, directly or through another let (a moment named on the way to
        another reading, "land" before "land_low", is left out)."""
        names = lambda text: set(re.findall(r"[a-z_][a-z0-9_]*", text))  # noqa: E731
        used = set().union(*(names(s.to_text()) for _, s in self.edits))
        for name, (_, let) in reversed(self.lets.items()):  # a let's own moments are defined before it
            if name in used:
                used |= names(let.moment.to_text())
        return [entry for name, entry in self.lets.items() if name in used]

    def text(self) -> str:
        context = _oneline(self.request.context)
        lines = [f"# {context} \"{_oneline(self.request.instruction)}\"" if context else f"# \"{_oneline(self.request.instruction)}\""]
        lines += [f"# {self.load_why}", ast.Load(self.loaded).to_text()]
        for why, statement in self._used_lets() + self.edits:
            lines += [f"# {why}", statement.to_text()]
        lines += ["# the result is the next motion of the session", ast.Save(self.request.next_name).to_text()]
        return "\n".join(lines) + "\n"


def _oneline(text: str) -> str:
    """Words as they can stand in a comment: one line."""
    return " ".join(text.split())


def _extremum(joint: str, query: str, restriction=None) -> ast.Extremum:
    return ast.Extremum(ast.Joint(joint), query, restriction)


# --------------------------------------------------------------------------- undo, go back


_UNDO = re.compile(r"^(?:(?:no|nope|nah|wait|sorry|ugh|uh|um|oops|hmm|ok|okay|actually|please|can you|could you)\b[ ,]*)*(?:undo|revert|scratch|cancel|take back|go back|step back|back up)(?: (?:that|it|this|the last (?:one|edit|change|step)|last|one step|one|a step|the edit|the change|please))*$")
_ORIGINAL = re.compile(r"\b(?:go|get|take me|return|revert|start) (?:back )?(?:to |from )?(?:the )?(?:original|beginning|first (?:one|motion|version)|start|scratch)\b|^(?:start over|reset|restart|from scratch)\b")
_GOTO = re.compile(r"\b(?:go|get|take me|return|revert|jump|switch) (?:back )?(?:to )?(?:motion[ _])(\d+)\b|^(?:back to|load|use) (?:motion[ _])(\d+)(?: again| instead)?$")
_PREVIOUS = re.compile(r"\b(?:go|get|take me|return|revert|switch)(?: back)?(?: to)?(?: the)? (?:previous|last|earlier|prior) (?:one|motion|version|step|edit)\b|^(?:go )?back(?: one step)?$|^(?:undo|revert) that (?:last )?(?:edit|change)$")


_UNDO_NAMED = re.compile(r"^(?:(?:no|nope|nah|ok|okay|actually|hmm|wait|ugh|um|uh)(?: ,)? )*(?:undo|revert|scrap|drop|lose|cancel|remove|take out|get rid of) "
                         r"(?:the|that|his|her) (\w+(?: \w+)?)(?: edit| change| bit)?"
                         r"(?:(?: ,)? (?:but |and )?(?:keep|leave) (?:the |his |her )?\w+(?: \w+)?(?: as (?:it is|they are))?)?(?: tho| though| please)?$")
"""'undo the lean, keep the arms tho': the edit named, left out; what it names is matched to the session's edits
(`_edit_words`)."""


_EDIT_KIND_WORDS = {ast.Lean: ("lean", "leaning", "tilt"), ast.Turn: ("turn", "look", "head turn"),
                    ast.Speed: ("speed", "speed up", "speedup", "slow down", "slowdown", "slow motion", "tempo", "timing", "retime"),
                    ast.Pause: ("pause", "hold", "freeze"), ast.Mirror: ("mirror", "flip", "swap"), ast.Fix: ("fix", "lock", "plant"),
                    ast.Scale: ("scale", "size")}
_EDIT_PART_WORDS = (("wrist", ("hand", "arm", "punch")), ("elbow", ("elbow", "arm")), ("shoulder", ("shoulder", "arm")),
                    ("arm", ("arm", "arms", "arm swing", "swing")), ("ankle", ("foot", "leg", "kick")), ("knee", ("knee", "leg")),
                    ("hip", ("hip", "leg")), ("leg", ("leg", "legs", "kick")), ("head", ("head",)), ("neck", ("neck", "head")),
                    ("pelvis", ("hips", "pelvis", "bounce", "bob", "crouch")), ("spine", ("back", "spine", "chest")),
                    ("path", ("stride", "strides", "steps", "travel", "distance")), ("body", ("energy", "movement")))
"""The words that name an edit: by its kind, and by the joint or part it moves (its name holding the key)."""


def _edit_words(edit) -> set[str]:
    """The words that name an edit ("the lean", "the arm swing", "the slow-down")."""
    words = set(next((w for k, w in _EDIT_KIND_WORDS.items() if isinstance(edit, k)), ()))
    if isinstance(edit, ast.Speed):
        words.add(edit.tempo)
    part = getattr(edit, "joint", None) or getattr(edit, "part", None)
    name = part.name if part is not None else getattr(edit, "limb", "")
    for key, said in _EDIT_PART_WORDS:
        if key in name:
            words.update(said)
    return words


def _navigation(text: str, request: TranslationRequest) -> None:
    """Raise NavigationRequest where the words ask for an earlier motion rather than an edit."""
    if _UNDO.search(text) or _PREVIOUS.search(text):
        raise NavigationRequest(None, request.instruction)
    named = _UNDO_NAMED.match(text)
    if named is not None and (last := _last_program(request)) is not None:
        said = named.group(1)
        said = {said, said.removesuffix("s"), said.split()[-1], said.split()[-1].removesuffix("s")}
        turn, tree = last
        if said & set().union(*map(_edit_words, tree.edits)):
            raise NavigationRequest(turn.loaded, request.instruction)  # the motion before that edit
        earlier = next((t for t in reversed(request.history[:-1]) if not t.navigation and said & set().union(
            *map(_edit_words, parse_syntax(t.program).edits))), None)
        if earlier is not None:
            raise TranslationError(
                f"'{named.group(1)}' was made in {earlier.saved}, and the edits after it build on it; say 'go back to "
                f"{earlier.loaded}' to return to the motion before it (the later edits go too), or ask for the opposite edit")
    m = _ORIGINAL.search(text)
    if m and not _has_edit_words(_cut(text, m.span())):
        raise NavigationRequest("motion_0", request.instruction)
    m = _GOTO.search(text)
    if m and not _has_edit_words(_cut(text, m.span())):
        name = f"motion_{m.group(1) or m.group(2)}"
        if name not in request.names:
            raise TranslationError(
                f"there is no {name} in this session (it has {', '.join(request.names)}); "
                f"say 'go back to motion_0' ... 'go back to {request.latest}'")
        raise NavigationRequest(name, request.instruction)


_UNDO_THEN = re.compile(r"^(?:(?:no|nope|nah|ok|okay|actually|hmm|wait|ugh)(?: ,)? )*(?:undo|revert|scratch|scrap|cancel|take back|lose|drop)"
                        r"(?: (?:that|it|this|the|last|one|edit|change|step|please))* (?:, )?(?:and |then |and then |, and |, then )*(.+)$")


def _undo_then(text: str, request: TranslationRequest, ctx: _Context) -> str | None:
    """"undo that last one, and make the lean bigger": the rest of the words, read as if the last edit had
    never been made (its turn out of the history), on the motion it started from; saved as the session's
    next motion. None for other words, or with no edit to undo."""
    m = _UNDO_THEN.match(text)
    if m is None or not _has_edit_words(m.group(1)):
        return None
    last = _last_program(request)
    if last is None:
        return None
    if re.search(r"\binstead\b", m.group(1)):  # "nah scrap that, lean forward instead": in its place, which "instead" says already
        return (_follow_up(m.group(1), request, ctx) or _fresh(m.group(1), request, ctx)).text()
    turn = last[0]
    k = max(i for i, t in enumerate(request.history) if t is turn)
    earlier = dataclasses.replace(request, instruction=m.group(1), history=request.history[:k],
                                  names=request.names[:request.names.index(turn.loaded) + 1])
    rest = _follow_up(m.group(1), earlier, ctx) or _fresh(m.group(1), earlier, ctx)
    rest.request = dataclasses.replace(earlier, instruction=request.instruction, names=request.names)
    rest.load_why = f"'{m.group(0)[: m.start(1)].strip(' ,')}': the edit that made {turn.saved} is left out; {rest.load_why}"
    return rest.text()


def _has_edit_words(text: str) -> bool:
    words = set(_words(text))
    return bool(words & (set(_PARTS) | set(_DIRECTION_WORDS) | {"faster", "slower", "pause", "mirror"}))


# --------------------------------------------------------------------------- follow-ups


_FILLER = {
    "hmm", "uh", "um", "erm", "oops", "whoa", "wow", "even", "still", "a", "bit", "little", "please", "now", "can", "you", "make", "it", "do",
    "that", "again", "some", "than", "before", "go", "get", "try", "let", "us", "ok", "okay",
    "yes", "good", "great", "nice", "but", "just", "much", "lot", "way", "the", "more", "and",
    "could", "this", "time", "one", "no", "not", "enough", "yet", "bring", "keep", "going",
    "slightly", "tiny", "really", "so", "too", "maybe", "is", "its", "thing", "same", "edit",
    "sorry", "lol", "haha", "pls", "plz", "like", "kinda", "hey", "ah", "oh", "yeah", "nah", "actually",
}
_UP_A_LEVEL = {None: "a_lot", "slightly": "moderate", "moderate": "a_lot", "a_lot": "a_lot"}
_DOWN_A_LEVEL = {None: "slightly", "moderate": "slightly", "a_lot": "moderate", "slightly": "slightly"}
_COMPARATIVES = {
    "higher": "up", "lower": "down", "further": "forward", "farther": "forward", "wider": "outward",
    "faster": "faster", "slower": "slower", "quicker": "faster", "more": None, "bigger": None,
    "stronger": None, "harder": None, "less": "less", "smaller": "less", "softer": "less", "shorter": "less",
}
_OPPOSITE = {"up": "down", "down": "up", "forward": "backward", "backward": "forward",
             "outward": "inward", "inward": "outward", "faster": "slower", "slower": "faster",
             "flex": "extend", "extend": "flex", "abduct": "adduct", "adduct": "abduct",
             "left": "right", "right": "left", "more": "less", "less": "more"}
_OTHER_SIDE = re.compile(r"\b(?:other|wrong|opposite)\b (?:hand|arm|leg|foot|side|one|knee|elbow|shoulder|hip|ankle|wrist)|\b(?:other|opposite) side\b|\bi meant (?:to |on )?(?:the |your |his |her )?(?:left|right|other)\b|^(?:no ,? )?(?:the |your |with (?:the |your )?)?(left|right) (?:one|hand|arm|leg|foot|side)(?: instead)?$|\b(?:left|right) (?:one|hand|arm|leg|foot|side) instead\b")
_LESS = re.compile(r"\b(?:too much|not (?:so|as|that) (?:much|high|far|low|big|hard|wide|deep|fast|strong)|less|tone it down|a bit much|overdid it|overdone|overkill|too far|too high|too big|"
                   r"shorter (?:pause|hold|freeze|stop|wait)|(?:pause|hold|freeze|stop) (?:for )?(?:less|shorter))\b")


def _side_correction(text: str, ctx: _Context) -> str | None:
    """A correction that only names a side ("no, the right hand, not the left", "actually, make it the
    right", "not the kicking leg, the standing leg"), as "the right hand instead"; None for any other."""
    acting = {"kicking": ctx.kick_side, "punching": ctx.punch_side, "standing": "left" if ctx.kick_side == "right" else "right"}
    t = re.sub(r"\b(kicking|standing|punching) (leg|foot|arm|hand|side)\b", lambda m: f"{acting[m.group(1)]} {m.group(2)}", text)
    lead = r"(?:(?:no|nope|actually|sorry|oops|wait|hmm|ugh|i meant) ,? ?)*"
    side = r"(?:to |on )?(?:the |his |her |your )?(?:left|right)(?: (?:one|hand|arm|leg|foot|side|knee|elbow|shoulder))?"
    other = r"not (?:the |his |her |your )?(?:left|right|other)(?: (?:one|hand|arm|leg|foot|side|knee|elbow|shoulder))?"
    wrong = re.fullmatch(lead + r"(?:the )?wrong (hand|arm|leg|foot|side)(?: (?:lol|haha|sorry|oops))? ,? (?:it is|it should be|should be|i meant|use|it) "
                         r"the (left|right)(?: one| \1)?(?: that \w+)?(?: instead)?", t)  # "wrong foot lol, it's the right one that kicks"
    if wrong is not None:
        return f"the {wrong.group(2)} {wrong.group(1)} instead"
    if not (re.fullmatch(lead + rf"(?:make it|use|do it (?:with|on)|switch (?:it )?to|it should be|should be|i meant) {side}(?: instead)?(?: ,? please)?", t)
            or re.fullmatch(lead + rf"{side} ,? {other}", t) or re.fullmatch(lead + rf"{other} ,? {side}(?: instead)?", t)):
        return None
    said = re.search(r"(?<!not the )(?<!not his )(?<!not her )(?<!not )\b(left|right)\b", t)
    part = re.search(r"\b(hand|arm|leg|foot|side)\b", t)
    return f"the {said.group(1)} {part.group(1) if part else 'one'} instead" if said else None


def _last_part(request: TranslationRequest) -> str | None:
    """The sided part the last edit moved ("the right hand" for `right_wrist`), which "lower it instead"
    means; None when it moved none, or more than one."""
    last = _last_program(request)
    joints = {e.joint.name for e in last[1].edits if isinstance(getattr(e, "joint", None), ast.Joint)} if last else set()
    if len(joints) != 1:
        return None
    side, _, part = next(iter(joints)).partition("_")
    words = {"wrist": "hand", "ankle": "foot", "elbow": "elbow", "knee": "knee", "shoulder": "shoulder", "hip": "hip"}
    return f"{side} {words[part]}" if side in SIDES and part in words else None


def _last_program(request: TranslationRequest):
    """The newest turn that ran a program (navigation turns run none), and its syntax tree."""
    for turn in reversed(request.history):
        if not turn.navigation:
            try:
                return turn, parse_syntax(turn.program)
            except MeojaxError:
                return None
    return None


def _follow_up(text: str, request: TranslationRequest, ctx: _Context) -> _Program | None:
    """"higher", "even more", "less", "no, the other hand": the last edit again, changed."""
    again = _again(text, request, ctx)
    if again is not None:
        return again
    text = _side_correction(text, ctx) or text
    words = [w for w in _words(text) if w not in _FILLER]
    other = _OTHER_SIDE.search(text)
    if other is not None and re.search(r"\b(?:too|as well|also|same|copy|both)\b", text):
        other = None  # "do the same with your other arm": a mirror, a new edit
    bare = re.sub(r"^(?:(?:hmm|um|uh|ok|okay|actually|wait|oh|nah|nope)(?: ,)? )+", "", text)  # "hmm only the left one actually, right arm goes back to how it was"
    bare = re.sub(r"(?: ,)? (?:the )?(?:left|right|other) (?:arm|hand|leg|foot|one) (?:goes|go|can go|should go) back(?: to (?:how|what|where) it was| to normal)?$", "", bare)
    bare = re.sub(r"(?: ,)? (?:and )?(?:leave|keep) (?:the )?(?:left|right|other) (?:arm|hand|leg|foot|one) (?:how|as|the way|where) it (?:was|is)$", "", bare)
    bare = re.sub(r" actually$", "", bare)
    keep = r"(?:keep|leave) (?:the |his |her )?(left|right) (?:one|arm|hand|leg|foot)(?: down| up| alone| where it was| (?:like|as|how|the way) it (?:was|is))*"
    bare = re.sub(rf"^{keep}(?: ,)? (?:only|just) (?:the )?(left|right)(?: one| arm| hand| leg| foot)?(?: (?:goes|moves|comes|should go) (?:up|down|out))?$",
                  r"only the \2 one", bare)  # "keep the right one down like it was , only the left goes up"
    bare = re.sub(rf"^{keep}$", lambda m: f"only the {'left' if m.group(1) == 'right' else 'right'} one", bare)  # the other side alone
    only = re.fullmatch(r"(?:no ,? |just |but )?(?:only|just) (?:the |your |with (?:the |your )?)?(left|right)(?: one| side| hand| arm| leg| foot| knee| elbow| shoulder)?(?: ,? please)?", bare)
    if only is not None:
        return _only_side(only.group(1), request, ctx)
    hold = _new_hold(text, request, ctx)
    if hold is not None:
        return hold
    longer = _held_longer(text, request, ctx)
    if longer is not None:
        return longer
    both = _both_sides(text, request, ctx)
    if both is not None:
        return both
    tempo = _flip_tempo(text, request, ctx)
    if tempo is not None:
        return tempo
    factor = _factor(text)
    if factor is not None and set(words) - set(_COMPARATIVES) <= {"twice", "double", "half", "times", "x", "original", "as", "the", "first",
                                                                    "that", "it", "size", "amount", "big", "much", "to", "of", "about",
                                                                    "around", "third", "quarter", "eh", "too", "lean", "turn", "hold", "pause",
                                                                    "bend", "tilt", "twist", "swing", "strong", "high", "far", "hard", "long",
                                                                    "wide", "low", "deep", "fast", "slow", *re.findall(r"[\d.]+", text)}:
        last = _last_program(request)
        if last is not None:
            return _times(factor, request, ctx, *last)
    less = _LESS.search(text)
    if less is not None and re.search(r"\b(?:swing|bounce|bouncy|energy|aggressive|calm|calmer|stride|strides|steps|lean|kick|punch|"
                                      r"jump|tap|movement|movements|motion|gesture|travel\w*|drift\w*|distance|ground|spot|lunges?|lunging|started|starts)\b", text) \
            and not (re.search(r"\blean\b", text) and (last := _last_program(request)) is not None
                     and any(isinstance(e, ast.Lean) for e in last[1].edits)):
        less = None  # "tone down the arm swing, it's too much": a request of its own (but "too much, just a little lean" after a lean: less of it)
    def names_part(clause: str) -> bool:  # "bring it back down": a way back, not the back
        return bool(set(_words(re.sub(r"\b(?:bring|put|get|take|come|go|set|move)\w* (?:it |that |this |them )?back\b", " ", clause))) & set(_PARTS))

    clauses = [c for _, c in _clauses(text)]
    if less is not None and len(clauses) > 1 and any(names_part(c) and not _LESS.search(c) for c in clauses):
        less = None  # "the head pops up too much, tuck the chin": the "too much" says what is wrong, the other clause what to do
    comparative = next((_COMPARATIVES[w] for w in words if w in _COMPARATIVES), None)
    than = re.search(r"\bthan (?:the |in the |it was (?:in the |at )?)?(?:original|source|at first|before|to begin with|start)\b", text)

    def way(e) -> str | None:  # a scale's way is its size: more, or less
        if isinstance(e, ast.Scale):
            return "less" if isinstance(e.amount, ast.ExactAmount) and e.amount.value < 1 else "more"
        return _direction_of(e)

    if (than is not None and other is None and less is None and comparative is not None and (last := _last_program(request)) is not None
            and last[1].edits and all(way(e) == comparative for e in last[1].edits)):
        less = than  # "too slow now, just a touch slower than the original" after "slower": the last edit again, less
    if (than is not None and other is None and less is None and set(words) - set(_COMPARATIVES) <= {"than", "original", "source", "first",
                                                                                                      "begin", "with", "start", "was", "in", "at"}
            and (last := _last_program(request)) is not None):
        turn, tree = last
        if comparative in {_OPPOSITE.get(way(e)) for e in tree.edits} and all(_opposite(e) for e in tree.edits):
            p = _Program(request, ctx, loaded=turn.loaded)  # "no, lower than the original" after "kick higher": the other way, from where it started
            p.load_why = (f"'{_oneline(request.instruction)}': the edit that made {turn.saved} the other way, on the motion it "
                          f"started from, {turn.loaded}")
            _keep_lets(p, [s for s in tree.statements if isinstance(s, ast.Let)])
            for e in tree.edits:
                p.add(f"was `{e.to_text()}`: the other way", _opposite(e))
            return p
    if other is None and less is None and not set(words) <= set(_COMPARATIVES):
        return None
    if other is not None and set(words) - set(_COMPARATIVES) - {"other", "wrong", "opposite", "meant", "i", "instead", "side", "left", "right", "hand", "arm", "leg", "foot", "knee", "elbow", "shoulder", "hip", "ankle", "wrist", "with", "your", "use", "one", "to", "on", "his", "her"}:
        return None
    if (less is not None or other is not None) and (_UNREAD_TIME.search(text) or re.search(
            r"\b(?:only|just) (?:from|after|before|until|till|at|on|in|during|for)\b|\bfrom the \w+ (?:step|second|frame)\b", text)):
        raise TranslationError(
            f"{request.instruction!r} changes the last edit and says a new time for it; I can redo the last edit "
            "(less, more, the other side) or make a new edit at a time, not both at once: say the edit whole, "
            "e.g. 'lean forward slightly from the second step to the end'")
    last = _last_program(request)
    if last is None:
        if less is not None and other is None and re.search(r"\b(?:dial (?:it |that |this )?(?:back|down)|tone (?:it |this )?down|way too much)\b", text):
            return None  # "way too much, dial it back": the motion's own size (`_size`)
        if other is not None or not words or less is not None and not names_part(text) and _against_complaint(text) == text:  # "his head bobs too much": a request of its own
            raise TranslationError(
                f"{request.instruction!r} refers to an earlier edit, but this session has none yet: "
                "say the whole edit, e.g. 'kick higher' or 'raise your left hand at the end'")
        return None  # a bare "higher" with nothing before: read it against the motion's action
    turn, tree = last
    edits = tree.edits
    lets = [s for s in tree.statements if isinstance(s, ast.Let)]

    if other is not None:
        side = re.search(r"\b(left|right)\b", other.group(0))
        new = [_swap_sides(e, to=side.group(1) if side else None) for e in edits]
        if all(a == b for a, b in zip(new, edits)):  # "I meant to the right" after a turn to the left: the direction
            new = [_toward(e, side.group(1) if side else None) for e in edits]
        if all(a == b for a, b in zip(new, edits)):
            raise TranslationError(
                f"the last edit ({turn.saved}) has no left or right side to swap: "
                f"{'; '.join(e.to_text() for e in edits)}. Say which joint to edit instead")
        p = _Program(request, ctx, loaded=turn.loaded)
        p.load_why = (f"'{_oneline(request.instruction)}': redo the edit that made {turn.saved} on the "
                      f"motion it started from, {turn.loaded}, with the other side")
        _keep_lets(p, lets)
        for before, after in zip(edits, new):
            p.add(f"was `{before.to_text()}`: the same on the other side", after)
        return p

    comparative = next((_COMPARATIVES[w] for w in words if w in _COMPARATIVES), None)
    if less is not None:
        comparative = "less"
    if comparative == "less":
        p = _Program(request, ctx, loaded=turn.loaded)
        level = "slightly" if re.search(r"\b(?:just|only)\b(?: \w+){0,3}? (?:a )?(?:touch|tad|bit|little|hair|smidge)\b|\bbarely\b|\bsubtl", text) else None  # "too much, just a touch"
        p.load_why = (f"'{_oneline(request.instruction)}': redo the edit that made {turn.saved} from "
                      f"{turn.loaded}, " + (f"{level.replace('_', ' ')}" if level else "one level less"))
        _keep_lets(p, lets)
        for e in edits:
            if level is not None:  # "too much, just a touch": the amount said, not one level down
                p.add(f"was `{e.to_text()}`: {level.replace('_', ' ')} instead", _scale(e, {k: level for k in _UP_A_LEVEL}, 1 / 1.5 if level != "a_lot" else 1.0))
            else:
                p.add(f"was `{e.to_text()}`: one level less", _scale(e, _DOWN_A_LEVEL, 1 / 1.5))
        return p
    directions = {_direction_of(e) for e in edits}
    if any(isinstance(e, ast.Rotate) and e.joint.name.endswith(("shoulder", "hip")) and e.direction.name in ("flex", "abduct") for e in edits):
        directions.add("up")  # "higher still" after the arm raised out to the side: more of it
    if comparative is not None and comparative not in directions:
        if _OPPOSITE.get(comparative) in directions:
            p = _Program(request, ctx, loaded=turn.loaded)
            p.load_why = (f"'{_oneline(request.instruction)}' goes back the other way: redo the edit "
                          f"that made {turn.saved} from {turn.loaded}, one level less")
            _keep_lets(p, lets)
            for e in edits:
                p.add(f"was `{e.to_text()}`: one level less", _scale(e, _DOWN_A_LEVEL, 1 / 1.5))
            return p
        return None  # "faster" after "kick higher": a new edit, not a repeat
    if not any(isinstance(e, (ast.Rotate, ast.Translate, ast.Place, ast.Speed, ast.Pause, ast.Turn, ast.Lean, ast.Scale)) for e in edits):
        raise TranslationError(
            f"the last edit ({'; '.join(e.to_text() for e in edits)}) has no amount to increase: "
            "say what to change, e.g. 'raise your left hand more at the end'")
    level = _said_amount(text)
    p = _Program(request, ctx)
    p.load_why = (f"'{_oneline(request.instruction)}': the edit that made {turn.saved} again, on top of "
                  f"the newest motion")
    _keep_lets(p, lets)
    for e in edits:
        if level is not None:
            p.add(f"was `{e.to_text()}`: again, {level.replace('_', ' ')} more",
                  _scale(e, {k: level for k in _UP_A_LEVEL}, 1.0))
        else:
            p.add(f"was `{e.to_text()}`: again, one level more", _scale(e, _UP_A_LEVEL, 1.5))
    return p


def _both_sides(text: str, request: TranslationRequest, ctx: _Context) -> _Program | None:
    """"both hands actually", "do both": the last edit on both sides, in its place; None unless the
    words say only that, after an edit of one side."""
    if not re.fullmatch(r"(?:(?:no|nope|actually|wait|hmm|oh|ah|sorry|make it|do it with|use|with|do)(?: ,)? )*both(?: (?:hands|arms|legs|feet|knees|elbows|sides|of them))?"
                        r"(?: (?:actually|instead|too|then))*(?: ,? please)?", text):
        return None
    last = _last_program(request)
    if last is None:
        return None
    turn, tree = last
    others = [_swap_sides(e, to=None) for e in tree.edits]
    if all(a == b for a, b in zip(others, tree.edits)):
        return None
    p = _redo(request, ctx, turn, tree, "on both sides")
    for e, other in zip(tree.edits, others):
        p.add(f"was `{e.to_text()}`: kept", e)
        if other != e:
            p.add("... and the same on the other side", other)
    return p


def _flip_tempo(text: str, request: TranslationRequest, ctx: _Context) -> _Program | None:
    """"no, actually speed them up instead" after "slow down the punches": the last retime the other
    way, in its place; None unless the words are only a tempo against a last edit that retimed."""
    m = re.fullmatch(r"(?:(?:hmm|no|nope|actually|wait|sorry|oops|ok|okay|nah)(?: ,)? )*(?:(?:make (?:it|them|that) |do (?:it|them) )?(faster|quicker|slower)|"
                     r"speed (?:it |them |that |this )?up|slow (?:it |them |that |this )?down)(?: (?:it|them|that|this))?(?: instead)?(?: ,? please)?", text)
    last = _last_program(request)
    if m is None or last is None:
        return None
    turn, tree = last
    speeds = [e for e in tree.edits if isinstance(e, ast.Speed)]
    wanted = "slower" if (m.group(1) or "").startswith("slow") or "slow" in m.group(0).split() else "faster"
    if not speeds or len(speeds) != len(tree.edits) or all(e.tempo == wanted for e in speeds):
        return None
    p = _redo(request, ctx, turn, tree, f"{wanted} instead")
    for e in speeds:
        p.add(f"was `{e.to_text()}`: {wanted}, over the same stretch", dataclasses.replace(e, tempo=wanted))
    return p


def _new_hold(text: str, request: TranslationRequest, ctx: _Context) -> _Program | None:
    """"that's too long, make the hold half a second" after a pause: the last edit again, in its
    place, with the hold that long; None if the last edit held nothing or the words say no length, or
    say a time of their own (a new pause)."""
    m = re.search(rf"\b(?:hold|pause|freeze|stop|wait|it|that)(?: (?:for|to|down to|up to|at|just|only))* {_NUMBER} (second|seconds|sec|secs|frame|frames)\b|"
                  r"\b(?:hold|pause|freeze|stop|wait|it|that)(?: (?:for|to|down to|up to|at|just|only))* (half a second|a quarter of a second|a quarter second|a third of a second)\b|"
                  r"(?:^|, |\ba )(half a second|quarter of a second|quarter second|third of a second)(?: is| will| would be| should be)? (?:enough|plenty|fine|do|max|tops)\b", text)  # "quarter second is enough"
    last = _last_program(request)
    if m is None or last is None or not any(isinstance(e, ast.Pause) for e in last[1].edits):
        return None
    if _extract_timing(text, _Program(request, ctx))[0] is not None:
        return None
    if m.group(1):
        n, unit = _number(m.group(1)), m.group(2)
        frames = round(n) if unit.startswith("frame") else ctx.seconds(n)
    else:
        said = m.group(3) or m.group(4)
        frames = ctx.seconds(_SAID_SECONDS[said if said in _SAID_SECONDS else f"a {said}"])
    turn, tree = last
    p = _redo(request, ctx, turn, tree, f"held {frames} frames")
    for e in tree.edits:
        new = dataclasses.replace(e, frames=frames, seconds=None) if isinstance(e, ast.Pause) else e  # a hold written in seconds too
        p.add(f"was `{e.to_text()}`" + (f": held {frames} frames ('{m.group(0)}')" if new is not e else ": kept"), new)
    return p


def _held_longer(text: str, request: TranslationRequest, ctx: _Context) -> _Program | None:
    """"keep it there longer", "hold it up there longer" after a pose at a moment: the last edit again, in
    its place, held over a stretch from that moment (the last second, at the end; the first, at the start;
    half a second on from any other); None for other words, or a last edit that holds no pose at a moment."""
    if not re.fullmatch(r"(?:(?:and|now|ok|okay|but|just)(?: ,)? )*(?:keep|hold|leave|have) (?:it|that|them|the pose|the hand|the hands|the arm|the arms) "
                        r"(?:up |out |down |there |up there |in place |like that )*(?:for )?(?:a (?:bit|little) )?longer(?: ,? please)?", text):
        return None
    last = _last_program(request)
    if last is None:
        return None
    turn, tree = last
    posed = [e for e in tree.edits if isinstance(e, (ast.Rotate, ast.Translate, ast.Place, ast.Turn, ast.Lean)) and isinstance(e.timing, ast.At)]
    if not posed:
        return None
    p = _redo(request, ctx, turn, tree, "the pose held longer")
    for e in tree.edits:
        if e in posed:
            m = e.timing.moment
            stretch = (ast.FromTo(ast.Shifted(ast.End(), 0, -1.0), ast.End()) if isinstance(m, ast.End) else
                       ast.FromTo(ast.Start(), ast.Shifted(ast.Start(), 0, 1.0)) if isinstance(m, ast.Start) else
                       ast.FromTo(m, ast.Shifted(m, 0, 0.5)))
            p.add(f"was `{e.to_text()}`: held longer ({stretch.to_text()})", dataclasses.replace(e, timing=stretch))
        else:
            p.add(f"was `{e.to_text()}`: kept", e)
    return p


def _times(factor: tuple[float, str], request: TranslationRequest, ctx: _Context, turn, tree) -> _Program:
    """"like twice the original", "half that": the last edit again, in its place, by that factor."""
    value, said = factor
    p = _redo(request, ctx, turn, tree, f"'{said}' ({value:g}x)")
    for e in tree.edits:
        if isinstance(e, ast.Scale):
            new = dataclasses.replace(e, amount=ast.ExactAmount(value, "x"))
        elif isinstance(e, ast.Speed) and value > 1:
            new = dataclasses.replace(e, amount=ast.ExactAmount(value, "x"))
        else:
            level = "a_lot" if value >= 1.75 else "slightly" if value <= 0.6 else "moderate"
            new = _scale(e, {k: level for k in _UP_A_LEVEL}, value)
        p.add(f"was `{e.to_text()}`: {value:g}x", new)
    return p


def _again(text: str, request: TranslationRequest, ctx: _Context) -> _Program | None:
    """Corrections that take the rest from the last edit: "same for the left hand" / "do the right one
    too" (that edit on the other side, on top of the newest motion), "at the end instead" (that edit
    at another time, in its place), "the other way" (that edit the other way, in its place)."""
    same = re.fullmatch(r"(?:(?:now |and )?(?:do )?(?:the )?same(?: thing)? (?:for|with|on) (?:the |your )?(left|right|other) ?(?:\w+)?|"
                        r"(?:now |and )?(?:do )?(?:the |your )?(left|right|other) (?:one|side|hand|arm|leg|foot|knee|elbow|shoulder) "
                        r"(?:too|as well|also))(?: ,)?(?: but)?(?: (not (?:quite |nearly )?(?:as|so|that) much|less|a (?:bit|little) less|"
                        r"more|a (?:bit|little) more|even more))?", text)  # "same with the right, but not quite as much"
    other_way = re.fullmatch(r"(?:(?:no|nah|nope|actually|oops)(?: ,)? )*(?:the |go the )?(?:other|opposite) (?:way|direction)(?: round)?(?:(?: ,)? (?:please|pls|lol|haha|sorry|thanks))*"
                             r"(?:(?: ,)? (?:and |but )?(not (?:quite |nearly )?(?:as|so|that) much|less|a (?:bit|little) less))?", text)  # "nah other way. and not as much"
    less = other_way is not None and other_way.group(1) is not None
    moved = re.sub(r"^((?:(?:no|nah|actually|ok|okay|now)(?: ,)? )*)(?:move|shift|put|push) (?:it|that|this|the edit) (?:to|until|till) (?:the )?", r"\1at the ", text)
    instead = re.fullmatch(r"(?:(?:no|nah|nope|actually|sorry|oops|wait|hmm)(?: ,)? )*(?:not (?:at |in |during |on |for )?(?:the )?\w+(?: \w+)?(?: ,)? (?:but )?)?"
                           r"(?:(?:do|make|put|have|keep|apply) (?:it|that|this|the edit) )?(?:(?:only|just) )?(.+?)(?: instead)?(?: ,? please)?", moved)
    said_way = re.fullmatch(r"(?:(?:no|sorry|oops|actually|i meant|not that way|wrong way|the wrong way|other way)\b(?: ,)? )*(?:to (?:the |his |her |their |your )?|go |more )?(backwards?|forwards?|up|down|left|right)"
                            r"(?: ,? (?:sorry|please|instead|then))*", text)  # "no, backwards, sorry"
    last = _last_program(request)
    if last is None:
        return None
    turn, tree = last
    probe = _Program(request, ctx, loaded=turn.loaded)
    when, rest = _extract_timing(instead.group(1), probe) if instead is not None else (None, "")
    if when is None or [w for w in _words(rest) if w not in _FILLER_WORDS]:
        instead = None  # more than a time: an edit of its own, in place of the last one (`_fresh`)
    if same is None and other_way is None and instead is None and said_way is None:
        return None
    edits = tree.edits
    lets = [e for e in tree.statements if isinstance(e, ast.Let)]
    if same is None and other_way is None and instead is None:
        way = {"backwards": "backward", "forwards": "forward"}.get(said_way.group(1), said_way.group(1))
        directions = {e.direction.name if isinstance(e, (ast.Lean, ast.Turn)) else _direction_of(e) for e in edits}
        if directions != {_OPPOSITE.get(way)}:
            return None  # not the last edit's way turned round: a request of its own
        other_way = said_way
    if same is not None:
        side = same.group(1) or same.group(2)
        to = None if side == "other" else side
        new = [_swap_sides(e, to=to) for e in edits]
        if all(a == b for a, b in zip(new, edits)):
            raise TranslationError(f"the last edit ({'; '.join(e.to_text() for e in edits)}) is on that side already: "
                                   "say what to do on the other side")
        p = _Program(request, ctx)
        p.load_why = f"'{_oneline(request.instruction)}': the edit that made {turn.saved} again, on the {side} side, on top of it"
        _keep_lets(p, lets)
        size = same.group(3)
        for before, after in zip(edits, new):
            if size is not None:  # one level less, or more
                after = _scale(after, _DOWN_A_LEVEL, 1 / 1.5) if re.search(r"\b(?:not|less)\b", size) else _scale(after, _UP_A_LEVEL, 1.5)
            p.add(f"was `{before.to_text()}`: the same on the {side} side" + (f", '{size}'" if size else ""), after)
        return p
    if other_way is not None:
        flipped = [_opposite(e) for e in edits]
        if any(f is None for f in flipped):
            raise TranslationError(f"the last edit ({'; '.join(e.to_text() for e in edits)}) has no other way to go: "
                                   "say what to change instead")
        p = _Program(request, ctx, loaded=turn.loaded)
        p.load_why = f"'{_oneline(request.instruction)}': the edit that made {turn.saved} the other way, in its place, from {turn.loaded}"
        _keep_lets(p, lets)
        for before, after in zip(edits, flipped):
            p.add(f"was `{before.to_text()}`: the other way" + (", one level less" if less else ""),
                  _scale(after, _DOWN_A_LEVEL, 1 / 1.5) if less else after)
        return p
    p = probe
    p.load_why = f"'{_oneline(request.instruction)}': the edit that made {turn.saved}, {when.said} instead, in its place, from {turn.loaded}"
    _keep_lets(p, lets)
    for e in edits:
        timing = when.timing
        if isinstance(e, (ast.Fix, ast.Speed, ast.Mirror, ast.Scale)):
            timing = _as_range(timing, p)
        elif isinstance(e, ast.Pause):
            timing = ast.At(timing.moment) if isinstance(timing, (ast.At, ast.Starting)) else ast.At(timing.start) if isinstance(timing, ast.FromTo) else timing
        p.add(f"was `{e.to_text()}`: {when.said} instead", dataclasses.replace(e, timing=timing))
    return p


def _toward(edit, side: str | None):
    """`edit` toward the character's `side` (None: the other side) where its direction is left or right."""
    direction = getattr(edit, "direction", None)
    if isinstance(direction, ast.Direction) and direction.name in SIDES:
        new = side or _OPPOSITE[direction.name]
        return dataclasses.replace(edit, direction=ast.Direction(new))
    return edit


def _opposite(edit):
    """`edit` the other way: the opposite direction, tempo or relation; a scale's inverse; None if it has none."""
    if isinstance(edit, (ast.Rotate, ast.Translate, ast.Turn, ast.Lean)) and edit.direction.name in _OPPOSITE:
        return dataclasses.replace(edit, direction=ast.Direction(_OPPOSITE[edit.direction.name]))
    if isinstance(edit, ast.Speed):
        return dataclasses.replace(edit, tempo=_OPPOSITE[edit.tempo])
    if isinstance(edit, ast.Scale):
        factor = edit.amount.value if isinstance(edit.amount, ast.ExactAmount) else 1.5
        return dataclasses.replace(edit, amount=ast.ExactAmount(round(1 / factor, 3), "x"))
    return None


def _only_side(side: str, request: TranslationRequest, ctx: _Context) -> _Program:
    """"only the left one": the last edit again from the motion it started from, keeping only its
    statements on that side (and those on no side)."""
    last = _last_program(request)
    if last is None:
        raise TranslationError(f"'{request.instruction}' refers to an earlier edit, but this session has none yet: "
                               "say the whole edit, e.g. 'raise your left hand at the end'")
    turn, tree = last
    other = "right" if side == "left" else "left"
    edits = tree.edits
    kept = [e for e in edits if not _on_side(e, other)]
    if len(kept) == len(edits) or not kept:
        raise TranslationError(f"the last edit ({'; '.join(e.to_text() for e in edits)}) has no {other}-side part to "
                               f"leave out: say the edit you want on the {side} side")
    p = _Program(request, ctx, loaded=turn.loaded)
    p.load_why = (f"'{_oneline(request.instruction)}': redo the edit that made {turn.saved} on the motion it started "
                  f"from, {turn.loaded}, with only its {side} side")
    _keep_lets(p, [s for s in tree.statements if isinstance(s, ast.Let)])
    for e in kept:
        p.add(f"was `{e.to_text()}`: kept", e)
    return p


def _on_side(edit, side: str) -> bool:
    """Whether a statement edits a joint or limb of `side`."""
    joint = getattr(edit, "joint", None)
    name = joint.name if isinstance(joint, ast.Joint) else getattr(edit, "limb", "") or ""
    return name.startswith(side + "_")


def _said_amount(text: str) -> str | None:
    if re.search(r"\b(?:a (?:little|tiny|wee) (?:bit )?|a bit|slightly|a touch|a tad)\b", text):
        return "slightly"
    if re.search(r"\b(?:a lot|much|way|lots|far)\b", text):
        return "a_lot"
    return None


def _redo(request: TranslationRequest, ctx: _Context, turn, tree, how: str) -> _Program:
    """A program that redoes the last edit (`turn`, its syntax `tree`) from the motion it started from, in
    its place, keeping its named moments; `how` says what changes, for the comment on the load."""
    p = _Program(request, ctx, loaded=turn.loaded)
    p.load_why = f"'{_oneline(request.instruction)}': redo the edit that made {turn.saved} from {turn.loaded}, {how}"
    _keep_lets(p, [s for s in tree.statements if isinstance(s, ast.Let)])
    return p


def _keep_lets(p: _Program, lets: Sequence[ast.Let]) -> None:
    for let in lets:
        p.lets[let.name] = (f"as before: {let.name} = {let.moment.to_text()}", let)


def _direction_of(edit) -> str | None:
    if isinstance(edit, (ast.Rotate, ast.Translate, ast.Lean, ast.Turn)):
        return edit.direction.name
    if isinstance(edit, ast.Speed):
        return edit.tempo
    if isinstance(edit, ast.Place):
        return {"above": "up", "below": "down", "in_front_of": "forward", "behind": "backward",
                "beside": "outward", "away_from": "outward", "towards": "inward"}.get(edit.relation)
    return None


def _scale(edit, levels: dict, factor: float):
    """`edit` with its amount moved by `levels` (named) or `factor` (exact)."""
    if isinstance(edit, ast.Pause):
        if edit.seconds is not None:  # written in seconds ("pause at top for 1s"): its frames are 0
            return dataclasses.replace(edit, seconds=round(edit.seconds * factor, 3))
        return dataclasses.replace(edit, frames=max(1, round(edit.frames * factor)))
    if isinstance(edit, ast.Scale):  # a size: its factor's distance from 1 grows or shrinks
        value = edit.amount.value if isinstance(edit.amount, ast.ExactAmount) else {"slightly": 1.25, "a_lot": 2.0}.get(
            getattr(edit.amount, "level", None), 1.5)
        return dataclasses.replace(edit, amount=ast.ExactAmount(round(max(0.05, 1 + (value - 1) * factor), 2), "x"))
    if not isinstance(edit, (ast.Rotate, ast.Translate, ast.Place, ast.Speed, ast.Turn, ast.Lean)):
        return edit
    if isinstance(edit, ast.Place) and edit.relation == "on":
        return edit  # contact has no clearance to change
    amount = edit.amount
    if isinstance(amount, ast.ExactAmount):
        value = amount.value * factor if amount.unit != "x" else 1 + (amount.value - 1) * factor
        new = ast.ExactAmount(round(value, 2), amount.unit)
    else:
        level = levels[amount.level if amount else None]
        new = None if level == "moderate" else ast.NamedAmount(level)
    return dataclasses.replace(edit, amount=new)


def _swap_sides(node, *, to: str | None):
    """`node` with every left_/right_ joint and limb on the other side (or all on side `to`)."""
    def side_of(name: str) -> str:
        for s in SIDES:
            if name.startswith(s + "_"):
                new = to or ("right" if s == "left" else "left")
                return new + name[len(s):]
        return name

    if isinstance(node, ast.Extremum):
        return node  # moments stay: "the other hand" still acts at the same moment
    if isinstance(node, ast.Joint):
        return ast.Joint(side_of(node.name))
    if isinstance(node, ast.BodyPart):
        return ast.BodyPart(side_of(node.name))
    if isinstance(node, ast.Mirror):
        return dataclasses.replace(node, limb=side_of(node.limb))
    if isinstance(node, ast.Node):
        changes = {f.name: _swap_sides(getattr(node, f.name), to=to)
                   for f in dataclasses.fields(node) if f.init and f.name not in ("line", "column")}
        return dataclasses.replace(node, **changes)
    return node


# --------------------------------------------------------------------------- timing phrases


@dataclasses.dataclass
class _When:
    timing: ast.Timing
    said: str
    """The words that said it."""
    event: str | None = None
    """The event the timing is at, for `at EVENT` timings."""
    foot: str | None = None
    """The side of the foot the timing's words name ("as the left foot lands"), which a pronoun of
    the clause then means ("lift it higher")."""


def _extract_timing(text: str, p: _Program) -> tuple[_When | None, str]:
    """The time the instruction names, and the text without those words."""
    c = p.ctx

    def frame(n: str) -> ast.FrameAt:
        f = int(n)
        if c.num_frames is not None and f >= c.num_frames:
            raise TranslationError(
                f"frame {f} is past the end of the motion (frames 0 to {c.num_frames - 1}); "
                f"say a frame from 0 to {c.num_frames - 1} or 'at the end'")
        return ast.FrameAt(f)

    ev = _EVENT_PATTERN
    # the action the words name ("the kicking leg" too), else the motion's ("before it comes back": at its height)
    action_event = _action_event(text) or {"kick": "kick", "jump": "top"}.get(c.action or "", "punch")
    said_action = _action_event(text) or _action_event(p.words)  # the action the clause or the instruction names
    acting = {"kicking": c.kick_side, "standing": "left" if c.kick_side == "right" else "right"}
    text = re.sub(r"\b(kicking|standing) (foot|leg)\b", lambda m: f"{acting[m.group(1)]} {m.group(2)}", text)
    foot = r"(?:the |your |his |her )?(left|right)(?: foot| leg|'s? foot)?(?:'s)?"
    secs = r"(\d+(?:\.\d+)?|a|one|two|three|four|five|half a)"

    def seconds(word: str) -> float:
        return 1.0 if word in ("a", "one") else 0.5 if word == "half a" else float(_NUMBER_WORDS.get(word, word))

    def named_foot() -> str:
        """The side of the leg the clause names ("the left foot ... on the swing"), else the motion's."""
        return (re.findall(r"\b(left|right) (?:foot|leg|ankle|knee)\b", text) or [c.side])[0]

    def named_arm() -> str:
        """The side of the arm the clause names, else the motion's."""
        return (re.findall(r"\b(left|right) (?:arm|hand|wrist|elbow)\b", text) or [c.side])[0]

    def lands_until_end(m: re.Match):
        side, after = named_foot(), re.search(r"\bafter (?:the )?(punch|kick|jump)\b", m.group(0))
        event = f"lands_{side}" + (f"_after_{after.group(1)}" if after else "")
        return ast.FromTo(p.moment(event), ast.End()), None, side

    def swing(m: re.Match):
        side = named_foot()
        event = ("drive_" if re.search(r"\bknees?\b", text) else "swing_") + side  # the knee's top, or the foot's
        return ast.At(p.moment(event)), event, side

    contact_rules: list[tuple[str, Callable[[re.Match], tuple[ast.Timing, str | None, str | None]]]] = [
        (r"\b(?:(?:in|into|at|during|on) )?(?:the )?(?:(?:deepest|lowest) (?:part|point) of|bottom of) (?:the |his |her )?(?:crouch|squat|dip)(?: (?:right |just )?before (?:the |you |he |she |they )?take ?off)?\b|"
         r"\b(?:in|into|at|during) (?:the |his |her )?(?:crouch|squat)(?: (?:right |just )?before (?:the |you |he |she |they )?take ?off)?\b",
         lambda m: (ast.At(p.moment("crouch")), "crouch", None)),
        (rf"\bfrom (?:when |the moment |the time )?{foot} (?:foot )?(?:leaves the (?:ground|floor)|lifts(?: off)?|pushes off|comes off the (?:ground|floor)) "
         r"(?:to|until|till|up to) (?:the |its |his |her )?(?:full height|top|peak|highest(?: point)?|height|full extension|kick)\b",
         lambda m: (ast.FromTo(p.moment(f"lifts_{m.group(1)}"), p.moment(f"highest_{m.group(1)}_ankle" if m.group(1) != c.kick_side else "kick")), None, m.group(1))),
        (rf"\bfrom (?:when |the moment |the time )?{foot} (?:foot )?(?:leaves the (?:ground|floor)|lifts(?: off)?|pushes off|comes off the (?:ground|floor)) "
         r"(?:to|until|till|up to) (?:when |the moment )?(?:it|the (?:left|right) foot|(?:his|her) (?:left|right) foot) (?:lands|touches down|comes (?:back )?down|plants)"
         r"(?: again| after the (?:kick|punch|jump))?\b",  # "from when the right foot leaves the floor until it lands again": that foot's flight
         lambda m: (ast.FromTo(p.moment(f"lifts_{m.group(1)}"), p.moment(f"lands_{m.group(1)}_after_lift")), None, m.group(1))),
        (r"\b(?:when|as|once|where) (?:the |your |his |her |that )?(punch|jab|strike|kick|hit|blow) (?:lands|hits|connects|makes contact)\b",
         lambda m: (ast.At(p.moment("kick" if m.group(1) == "kick" else "punch")), "kick" if m.group(1) == "kick" else "punch", None)),
        (r"\b(?:when|as|once|where) (?:the |your |his |her )?(left|right) (arm|hand|wrist) (?:goes|comes|gets|reaches|drops)(?: (?:down|lowest|to its lowest|the lowest|to the (?:floor|ground)))+\b",
         lambda m: (ast.At(p.moment(f"lowest_{m.group(1)}_{_LIMB_END[m.group(2)]}")), None, None)),  # "when the left hand goes down": its lowest
        *([(r"\b(?:when|as|once) it (?:lands|hits|connects|makes contact)\b", lambda m: (ast.At(p.moment(action_event)), action_event, None))]
          if said_action in ("kick", "punch") else []),  # "snappier punch, and lean into it more when it lands": the hit
        *([(r"\b(?:(?:right|just) )?(?:at|on|upon|with|by) (?:the )?(?:(?:moment|point|instant|time) of )?(?:impact|contact)\b",
            lambda m: (ast.At(p.moment(action_event)), action_event, None))]
          if c.action in ("kick", "punch") or said_action in ("kick", "punch") else []),  # "tilt forward at impact": the hit
        (rf"\b(?:while|when|whenever|as long as) {foot} (?:foot )?(?:is |stays |are )?(?:planted|on the (?:ground|floor)|down|in contact)\b",
         lambda m: (ast.WhilePlanted(ast.Joint(f"{m.group(1)}_ankle")), None, m.group(1))),
        (rf"\b(?:on|for|at|during) {foot} (?:foot )?(?:next|second|first) step\b|\b(?:on|for|at|during) the next step of {foot}(?: foot)?\b",
         lambda m: (ast.At(p.moment(f"swing_{m.group(1) or m.group(2)}")), f"swing_{m.group(1) or m.group(2)}", m.group(1) or m.group(2))),
        (r"\bfrom (?:when|the moment|the time) (?:it|the (?:left|right) foot|(?:his|her) (?:left|right) foot) (?:lands|touches down|comes (?:back )?down|plants)"
         r"(?: after (?:the )?(?:punch|kick|jump))? (?:until|till|to) the (?:very )?end\b", lands_until_end),
        (rf"\b(?:(?:as )?soon as|as|when|once|after|(?:at )?the moment) {foot} (?:foot )?(?:lands|touches down|hits the (?:ground|floor)|comes (?:back )?down|touches (?:back )?down|plants)"
         r"(?: again)? after (?:the |his |her |that )?(kick|punch|jump)\b",  # "as the right foot comes back down after the kick"
         lambda m: (ast.At(p.moment(f"lands_{m.group(1)}_after_{m.group(2)}")), f"lands_{m.group(1)}_after_{m.group(2)}", m.group(1))),
        (rf"\b(?:(?:(?:after|from|since) )?(?:the )?(first|second|third|fourth|next|last) time|(?:as )?soon as|(?:at )?the (?:very )?(?:moment|instant|second)|right when|just as|as|when|once|after) {foot} (?:foot )?(?:lands|touches down|hits the (?:ground|floor)|"
         rf"comes (?:back )?down|touches (?:back )?down|plants|strikes|returns to the (?:ground|floor)|(?:is )?(?:back )?(?:down|on the (?:ground|floor)|planted))\b|"
         rf"\b(?:on|at|with) {foot} (?:foot |heel )?(?:heel |foot )?(?:strike|landing|touchdown|contact|plant)\b",
         lambda m: _landing(p, m.group(2) or m.group(3), m.group(1))),
        (r"\b(?:when|as|once|while) (?:it(?: is)? (?:fully|completely) extended|the (?:punch|fist|arm|kick|leg|foot)(?: is)? (?:fully |all the way |completely )?(?:extended|out))\b",
         lambda m: (ast.At(p.moment(action_event)), action_event, None)),  # "when it's fully extended": the action's height
        (r"\b(?:at|on|in|through) (?:the |his |her |its )?(?:full|max|maximum|peak) extension\b",  # "at full extension": the action's height
         lambda m: (ast.At(p.moment(action_event)), action_event, None)),
        (r"\b(?:on|at|during|in|for) (?:the |his |her |that )?(?:big |full |long |high )?reach\b",  # "on the big reach": that arm's top
         lambda m: (ast.At(p.moment("highest_" + named_arm() + "_wrist")), None, None)),
        *([(r"\b(?:when|as|once|while) (?:the |his |her |your )?(?:kicking )?(?:foot|leg) (?:comes|goes|swings|gets|kicks) up\b",
            lambda m: (ast.At(p.moment("kick")), "kick", None))] if "kick" in (c.action, _action_event(text), said_action) else []),  # "as the foot comes up": the kicking foot's top
        (r"\b(?:the )?(?:bit|part|moment|section|stretch) (?:where|when) (?:he|she|they|you) (?:throws?|raises?|puts?|lifts?|swings?|brings?|shoots?) (?:the |his |her |their |your )?(left|right) (arm|hand)s? up\b",
         lambda m: (ast.FromTo(ast.Shifted(p.moment(f"highest_{m.group(1)}_wrist"), 0, -AROUND_SECONDS), p.moment(f"highest_{m.group(1)}_wrist")), None, None)),  # the raise: up to its top
        (r"\b(?:when|as|once|where) (?:the |your |his |her )?(left|right) (arm|hand|wrist|foot|leg|ankle|knee) (?:goes|comes|gets|is|reaches|swings|peaks)"
         r"(?: (?:up|highest|at its highest|to its highest|the highest|at the top))+\b",
         lambda m: (ast.At(p.moment(f"highest_{m.group(1)}_{_LIMB_END[m.group(2)]}")), None, None)),
        (r"\bwhile (?:he|she|they|you)(?: is| are)? (?:up |standing |balanced |balancing )?on (?:the |his |her |your )?(left|right) (?:foot|leg)\b",
         lambda m: (ast.WhilePlanted(ast.Joint(f"{m.group(1)}_ankle")), None, m.group(1))),
        (rf"\b(?:right |just |a moment |a beat )?before {foot} (?:foot )?(?:lands|touches down|hits the (?:ground|floor)|comes (?:back )?down|plants)\b",
         lambda m: (lambda t, e, sd: (ast.At(ast.Shifted(t.moment, 0, -0.2)), None, sd))(*_landing(p, m.group(1), None))),
        (rf"\b(?:right |just |a moment |a beat )?before {foot} (?:foot )?(?:lifts(?: off)?|leaves the (?:ground|floor)|pushes off|comes off the (?:ground|floor)|takes off)\b",
         lambda m: (ast.At(ast.Shifted(p.moment(f"lifts_{m.group(1)}"), 0, -0.1)), None, m.group(1))),  # "right before her left foot leaves the floor"
        (rf"\b(?:as soon as|as|when|once) {foot} (?:foot )?(?:lifts|leaves the (?:ground|floor)|pushes off|comes (?:up|off the (?:ground|floor))|takes off)\b",
         lambda m: (ast.At(p.moment(f"lifts_{m.group(1)}")), f"lifts_{m.group(1)}", m.group(1))),
        (rf"\b(?:on|at|with|during) {foot} (?:foot )?(first|second|third|fourth|last|final) (?:push off|toe off|lift off|take off)\b|"
         rf"\b(?:the )?(first|second|third|fourth|last|final) time {foot} (?:foot )?(?:lifts|leaves the (?:ground|floor)|pushes off|takes off)\b",
         lambda m: _lift(p, m.group(1) or m.group(4), m.group(2) or m.group(3))),
        (r"\b(?:on|during|in|through) (?:the |its |his |her )?swing(?: phase| through)?\b|\b(?:as|when|while|once) (?:it|the (?:left |right )?(?:foot|leg)) (?:comes (?:through|forward)|(?:swings|passes)(?: (?:through|forwards?))?)\b|"
         rf"\b(?:right |just )?after {foot} (?:foot )?(?:lifts(?: off)?|leaves the (?:ground|floor)|pushes off(?: the (?:ground|floor))?|comes off the (?:ground|floor)|takes off|toes off)\b",
         swing),  # "more clearance on the swing", "lift it higher as it comes through", "after it pushes off": that foot's step
        (rf"\b(?:on|at|with|during) {foot} (?:foot )?(?:push off|toe off|lift off|take off)\b",
         lambda m: (ast.At(p.moment(f"lifts_{m.group(1)}")), f"lifts_{m.group(1)}", m.group(1))),
        *([(r"\b(?:for |during |over |through )?the (?:whole|entire) kick\b|\b(?:for|during|over|through|on|in) this (?:whole |entire )?kick\b",
            lambda m: (ast.Throughout(), "kick", None))] if c.action == "kick" else []),  # a kick clip: all of it ("on this kick")
        (r"\bthe kick itself\b|\bjust the kick\b|\b(?:for |during |over |through )?the (?:whole|entire) kick\b",  # from the foot's lift to its landing after the kick
         lambda m: (ast.FromTo(p.moment(f"lifts_{c.kick_side}"), p.moment("kick_done")), "kick", None)),
        (r"\b(?:on|during|in|through) (?:the |his |her |your )?wind ?up\b|\b(?:on|during|in) the (?:chamber|preparation|anticipation)\b",
         lambda m: (ast.FromTo(ast.Start(), p.moment(action_event)), None, None)),
        (r"\b(?:once|after|when|as soon as|from when) (?:he|she|they|you) (?:is |are |comes? |gets? |stands? |has got |has gotten )?(?:back )?"
         r"(?:up|standing|upright|on (?:his|her|their|your) feet)(?: (?:out of|from) (?:the |his |her |their )?\w+)?(?: at the end)?\b",
         lambda m: (ast.FromTo(p.moment("risen"), ast.End()), None, None)),
        *([(r"\b(once|after|when|as soon as) (?:he|she|they|you) (?:is |are |has |have )?(?:down|landed|back down|touched down|back on the (?:ground|floor))\b",
            lambda m: ((ast.FromTo(p.moment("land"), ast.End()) if m.group(1) in ("once", "after") else ast.At(p.moment("land"))), "land", None))]
          if c.action == "jump" else []),  # "widen the stance once she's down": the landing on
        *([(r"\b(?:(?:right|just) )?(?:when|as|once|the moment|the instant|the second) (?:(?:his|her|their|the|both|your) feet (?:touch down|land|hit the (?:ground|floor)|come (?:back )?down|touch the (?:ground|floor))|"
            r"(?:he|she|they|you) (?:touch(?:es)? down|lands?|hits? the (?:ground|floor))|(?:he|she|they) comes? (?:back )?down)\b",
            lambda m: (ast.At(p.moment("land")), "land", None))] if c.action == "jump" else []),  # "right when his feet touch down": the landing
        *([(r"\bwhile (?:he|she|they|you)(?: is| are|'s|'re)? (?:off the (?:ground|floor)|in the air|airborne|in flight|up there)\b",
            lambda m: (ast.FromTo(p.moment("takeoff"), p.moment("land")), None, None))] if c.action == "jump" else []),  # "while he's off the ground": the flight
        (rf"\bfrom (?:the )?(?:start|beginning) (?:to|until|till|up to|through to) (?:the )?(?:(impact|contact|hit)|{_EVENT_PATTERN})\b",
         lambda m: (ast.FromTo(ast.Start(), p.moment(action_event if m.group(1) else _EVENT_WORDS[m.group(2)])), None, None)),  # "from the start to impact"
        (r"\bfrom (?:the )?take ?off(?: on(?:wards?)?| to the end)?\b", lambda m: (ast.FromTo(p.moment("takeoff"), ast.End()), "takeoff", None)),
        (r"\bfrom (?:the )?(?:touchdown|touch down|landing)(?: on(?:wards?)?| to the end)?\b|\bafter (?:the )?(?:touchdown|touch down)\b",  # "spread em wider from touchdown on"
         lambda m: (ast.FromTo(p.moment("land"), ast.End()), "land", None)),
        (r"\b(?:(?:during|in|over|through|for|across) )?(?:the |his |her )?(?:air ?time|time in the air|flight(?: phase)?|airborne(?: bit| part| phase| section| stretch| portion)?)\b|"
         r"\b(?:the )?(?:bit|part|section|stretch|portion|moment|phase) (?:where|when|that) (?:he|she|they|you)(?: is| are)? (?:actually |really )?(?:in the air|airborne|off the (?:ground|floor))\b",
         lambda m: (ast.FromTo(p.moment("takeoff"), p.moment("land")), None, None)),
        (r"\bwhile (?:the |his |her |that )?(?:(left|right) )?(?:foot|leg) (?:is )?(?:off the (?:floor|ground)|in the air|up)(?: (?:in|during|for) the kick)?\b",
         lambda m: (ast.FromTo(p.moment(f"lifts_{m.group(1) or c.kick_side}"), p.moment(f"lands_{m.group(1) or c.kick_side}_after_lift")), None, None)),
        (r"\b(?:until|till|up to|before) (?:the |your |he |she |they )?(?:take ?off|takes off|leaves? the (?:ground|floor)|jumps?)\b",
         lambda m: (ast.FromTo(ast.Start(), p.moment("takeoff")), "takeoff", None)),
        (rf"\b(?:until|till|up to) (?:the |your |his |her )?{ev} (?:is )?(?:done|over|finished|ends|complete|completed|lands)\b",
         lambda m: (ast.FromTo(ast.Start(), p.moment(_done(_EVENT_WORDS[m.group(1)]))), None, None)),
        (r"\bwhile (?:he |she |you |they )?(?:throws?|throwing|does|doing|lands?|fires?|delivers?) (?:the |a |his |her |that |your )(?:left |right )?(?:one|punch|jab|kick|strike|hit)?\b",
         lambda m: (_before(p, "kick" if "kick" in m.group(0) or (p.ctx.action == "kick" and "punch" not in m.group(0)) else "punch")[0], None, None)),
        (r"\bbefore (?:it|they|the \w+) (?:comes?|goes?|pulls?|snaps?|returns?|drops?|gets?|springs?) back\b",
         lambda m: (ast.At(p.moment(action_event)), action_event, None)),
        (r"\b(?:right |just )?before (?:the |you |your )?take ?off\b",
         lambda m: (ast.At(ast.Shifted(p.moment("takeoff"), 0, -0.2)), "takeoff", None)),
        (r"\b(?:on|at|during|for) (?:the |your )?take ?off\b|\b(?:right |just )?(?:as|when|once) (?:you|he|she|they) (?:takes? off|leaves? the (?:ground|floor)|push(?:es)? off)\b",
         lambda m: (ast.At(p.moment("takeoff")), "takeoff", None)),
        (r"\b(?:on|during) the way up\b|\bas you (?:rise|go up)\b",
         lambda m: (ast.FromTo(p.moment("takeoff"), p.moment("top")), None, None)),
        (r"\b(?:on|during) the way down\b|\bas you (?:come|go) down\b|\bcoming down\b",
         lambda m: (ast.FromTo(p.moment("top"), p.moment("land")), None, None)),
        (rf"\b(?:(?:in|for|during|over) )?the (?:last|final) {secs} seconds?\b|\b(?:(?:in|for|during|over) )?the (?:last|final) second\b|^(?:last|final) second\b",
         lambda m: (ast.FromTo(ast.Shifted(ast.End(), 0, -seconds(m.group(1) or "one")), ast.End()), None, None)),
        (rf"\b(?:(?:in|for|during|over) )?the first {secs} seconds?\b|\b(?:(?:in|for|during|over) )?the first second\b",
         lambda m: (ast.FromTo(ast.Start(), ast.Shifted(ast.Start(), 0, seconds(m.group(1) or "one"))), None, None)),
        (rf"\b(?:through|throughout|all through) (?:the |your )?{ev}\b",
         lambda m: (ast.FromTo(ast.Shifted(p.moment(_EVENT_WORDS[m.group(1)]), 0, -AROUND_SECONDS),
                               ast.Shifted(p.moment(_EVENT_WORDS[m.group(1)]), 0, AROUND_SECONDS)), None, None)),
        (rf"\binto (?:the |your )?{ev}\b",
         lambda m: (ast.FromTo(ast.Start(), p.moment(_EVENT_WORDS[m.group(1)])), None, None)),
        (r"\b(?:until|till|up to|to) (?:halfway|half way|the middle)(?: through| point| mark)?\b",
         lambda m: (ast.FromTo(ast.Start(), ast.Middle()), None, None)),
        (r"\bfrom (?:halfway|half way|the middle)(?: through| point| mark)?(?: on(?:wards?)?| to the end)?\b",
         lambda m: (ast.FromTo(ast.Middle(), ast.End()), None, None)),
        (r"\b(?:finish|finishes|end|ends|finishing|ending)(?: up)? (?:with|on|in)\b|\bby the end\b",
         lambda m: (ast.At(ast.End()), None, None)),
    ]
    if re.search(r"\b(?:when|while|as|once|at the moment|the moment) both feet (?:are )?(?:down|planted|on the (?:ground|floor))\b", text):
        raise TranslationError(f"{p.request.instruction!r}: meojax finds the moments of one foot (a landing, a lift-off, a planted stretch), "
                               "not of both at once; say 'as the left foot lands' or 'while the right foot is planted'")
    for pattern, build in contact_rules:
        m = re.search(pattern, text)
        if m:
            timing, event, side = build(m)
            return _When(timing, m.group(0), event, side), _cut(text, m.span())
    m = re.search(r"\b(?:on|at|with|for) (?:the |his |her |your )?(first|second|third|fourth|last) (?:step|stride|footfall) (?:with|of|on|off) "
                  r"(?:the |his |her |your )?(left|right)(?: foot| leg| one)?\b", text)
    if m:  # "on his second step with the right": that foot's own k-th landing
        timing, event, side = _landing(p, m.group(2), m.group(1) if m.group(1) != "first" else None)
        return _When(timing, m.group(0), event, side), _cut(text, m.span())
    m = re.search(r"\b(?:(?:on|at|during|in|for|with|from|by|over|just|only) )*(?:the |his |her |that |your |this )?"
                  r"(first|second|third|fourth|fifth|last|final) (?:step|stride|footfall|foot plant)(?: (?:on(?:wards?)?|to the end))?\b", text)
    if m and c.feet:
        return _step(p, m, text)

    arm = re.search(r"\b(left|right) (?:elbow|arm|hand|wrist|fist|shoulder)\b", text)  # the arm a jab is of
    rules: list[tuple[str, Callable[[re.Match], tuple[ast.Timing, str | None]]]] = [
        (r"\b(?:from|between) frames? (\d+) (?:to|and|until|till) (?:frame )?(\d+)\b",
         lambda m: (ast.FromTo(frame(m.group(1)), frame(m.group(2))), None)),
        (r"\bstarting (?:at |from )?frame (\d+)\b", lambda m: (ast.Starting(frame(m.group(1))), None)),
        (r"\b(?:after|from) frame (\d+)(?: on| onwards| to the end)?\b",
         lambda m: (ast.FromTo(frame(m.group(1)), ast.End()), None)),
        (r"\b(?:before|until|till|up to) frame (\d+)\b", lambda m: (ast.FromTo(ast.Start(), frame(m.group(1))), None)),
        (r"\b(?:at|on|by|around|in|for) frame (\d+)\b|\bframe (\d+)\b",
         lambda m: (ast.At(frame(m.group(1) or m.group(2))), None)),
        (r"\b(?:the whole time|the entire time|all the time|all along|always|the whole way through|the whole way|(?:on |for |with |during )?(?:every|each) (?:step|stride)|"
         r"throughout(?: the (?:whole |entire )?(?:motion|clip|thing|move|movement|animation))?|"
         r"(?:for|during|over|in) the (?:whole|entire) (?:motion|clip|thing|move|movement|animation)|"
         r"(?:for|during|over|in|on|through(?:out)?) this (?:whole |entire )?(?:take|clip|shot|animation|one)|"
         r"(?:for|during) all of it|(?:through |for |during |over )?the whole thing|constantly|at all times|all through)\b",
         lambda m: (ast.Throughout(), None)),
        (r"\b(?:(?:for|during|in|over) )?the first half(?: of (?:the |it )?(?:motion|clip|dance|walk|run|move|animation))?\b|^first half\b",
         lambda m: (ast.FromTo(ast.Start(), ast.Middle()), None)),
        (r"\b(?:(?:for|during|in|over) )?the (?:second|last|back|latter) half(?: of (?:the |it )?(?:motion|clip|dance|walk|run|move|animation))?\b|^(?:second|last) half\b",
         lambda m: (ast.FromTo(ast.Middle(), ast.End()), None)),
        *([(r"\b(?:when|as|once|at|on) (?:the |his |her |that )?jab(?: is)?(?: all the way out| fully out| fully extended| at full extension| lands| hits)?\b",
            lambda m: (ast.At(p.moment(f"furthest_{arm.group(1)}_wrist")), None))] if arm else []),  # "left elbow ... when the jab is all the way out": that arm's
        (rf"\b(?:from|after) (?:the |his |her |that )?{ev}(?:'s)? (?:peaks|tops out|peak|top|apex|height|highest point)\b|"
         rf"\b(?:from|after) the (?:peak|top|apex|height|highest point) of (?:the |his |her |that )?{ev}\b",  # from the height on, not after the action
         lambda m: (ast.FromTo(p.moment(_EVENT_WORDS[m.group(1) or m.group(2)]), ast.End()), _EVENT_WORDS[m.group(1) or m.group(2)])),
        (rf"\b(?:right |just |soon )?after (?:you |the |your |each |that |he |she |they )?{ev}\b",
         lambda m: _after(p, _EVENT_WORDS[m.group(1)])),
        (rf"\b(?:right |just )?before (?:you |the |your |each |that |he |she |they )?{ev}\b",
         lambda m: _before(p, _EVENT_WORDS[m.group(1)], JUST_BEFORE_SECONDS if m.group(0).startswith(("right", "just")) else BEFORE_SECONDS)),
        (rf"\b(?:until|till|up to) (?:you |the |your |he |she |they )?(?:(?:throws?|lands?|does|delivers?|fires?|lets? go of|hits?) (?:the |a |his |her |that |your )?)?{ev}\b",
         lambda m: (ast.FromTo(ast.Start(), p.moment(_EVENT_WORDS[m.group(1)])), None)),  # "until he throws the punch"
        (r"\b(?:at|on|near) the (?:very )?(?:top|peak|apex|height|highest point)(?: of (?:the |your |that )?(?:jump|leap|hop))?\b|"
         r"\b(?:at|on|near) (?:top|peak|apex) of (?:the |your |that |his |her )?(?:jump|leap|hop)\b|"
         r"\b(?:in|at) (?:the )?(?:mid )?air\b|\bmid ?air\b|\bwhile (?:you are |in )?(?:the )?air(?:borne)?\b|\bairborne\b",
         lambda m: (lambda e: (ast.At(p.moment(e)), e))(  # a kick's top is the kick's, not a jump's
             "kick" if (c.action == "kick" or c.action is None and re.search(r"\bkick", p.request.instruction.lower()))
             and re.search(r"\b(?:top|peak|apex|height|highest)\b", m.group(0)) and not re.search(r"\b(?:jump|leap|hop)", m.group(0)) else "top")),
        (rf"\b(?:at|on|near) the (?:very )?(?:top|peak|height|highest point|tip|end|extension) of (?:the |your |that )?{ev}\b",
         lambda m: (ast.At(p.moment(_EVENT_WORDS[m.group(1)])), _EVENT_WORDS[m.group(1)])),
        (rf"\b(?:when|as|while|whenever|once) (?:you |the |your |he |she |they )?(?:are |do |do the |do your |(?:throw|throws|chamber|chambers|fire|fires|deliver|delivers|"
         rf"start|starts|begin|begins) (?:the |your |his |her |a |that )?)?{ev}\b|"
         rf"\b(?:during|at|on|with|in|for|at the moment of|at the time of) (?:the |your |that |each |every |this )?{ev}\b",
         lambda m: (ast.At(p.moment(_EVENT_WORDS[m.group(1) or m.group(2)])), _EVENT_WORDS[m.group(1) or m.group(2)])),
        (r"\b(?:at|in|by|toward|towards|near) the (?:very )?(?:end|finish)(?: of (?:the |it )?(?:motion|clip|move|movement|animation))?\b|"
         r"\b(?:at|on|in) the (?:very )?(?:last|final) frame\b|\bin the end\b|\b(?:the )?(?:last|final|end|ending) (?:pose|frame|position)\b",
         lambda m: (ast.At(ast.End()), None)),
        (r"\b(?:at|in|from) the (?:very )?(?:start|beginning)(?: of (?:the |it )?(?:motion|clip|move|movement|animation))?\b|"
         r"\b(?:at|on|in) the (?:very )?first frame\b|\bto begin with\b|\b(?:the )?(?:first|starting|opening) (?:pose|frame|position)\b",
         lambda m: (ast.At(ast.Start()), None)),
        (r"\b(?:in|at|around|near|about) the middle(?: of (?:the |it |his |her )?(?:motion|clip|move|movement|animation|walk|run|dance|routine|thing))?\b|"
         r"\bhalfway(?: through)?\b|\bmidway\b|^(?:the )?middle of (?:the |it |his |her )?(?:motion|clip|move|movement|animation|walk|run|dance|routine|thing)\b|"
         r"\bmid (?:run|walk|dance|stride|step|motion|clip|routine|move|sequence|spin|turn)\b",
         lambda m: (ast.At(ast.Middle()), None)),
        (r"\b(?:land|landing|the landing)\b", lambda m: (ast.At(p.moment("land")), "land")),
        (r"\b(?:until|till|up to|through to|right to) the (?:very )?end\b|\ball the way through\b|"
         r"\b(?:for |over |during |through )?the rest of (?:the |it|her |his |their |your )?(?:dance|motion|clip|walk|run|routine|move|animation|shot|take)?\b|"
         r"\bfrom (?:then|there|that point|that moment|here) on(?:wards?)?\b",
         lambda m: (ast.Throughout(), None)),
        (r"\b(?:while|as|when) (?:you |he |she |they )?(?:are |is )?(?:dance|dances|dancing|move|moves|moving|walk|walks|walking|run|runs|running|"
         r"jog|jogs|jogging|go|goes|going|throw it|do it|do this|do that|perform|performs|spin|spins|spinning|turn|turns|turning|"
         r"crawl|crawls|crawling|roll|rolls|rolling|flip|flips|flipping|cartwheel|cartwheels|cartwheeling|march|marches|marching)\b|"
         r"\b(?:the )?(?:whole|entire) (?:dance|walk|run|routine|sequence|take|shot|performance|cycle|jump|punch|spin|cartwheel|leap|hop)\b",
         lambda m: (ast.Throughout(), None)),
    ]
    for pattern, build in rules:
        m = re.search(pattern, text)
        if m:
            timing, event = build(m)
            return _When(timing, m.group(0), event), _cut(text, m.span())
    return None, text


def _every_landing(clause: str, ctx: _Context) -> list[str]:
    """"every time the right foot comes down he should dip": one clause per landing of that foot
    (`MotionFacts.feet`), "the first time the right foot comes down ...", "the second time ...";
    the clause itself for any other, or where the facts know no landing of that foot."""
    m = re.search(r"\b(?:every|each) time (?:that |the |his |her |your )?(left|right)(?: foot)? (lands|touches down|hits the (?:ground|floor)|comes (?:back )?down|plants)\b|"
                  r"\bwhenever (?:the |his |her |your )?(left|right)(?: foot)? (lands|touches down|hits the (?:ground|floor)|comes (?:back )?down|plants)\b", clause)
    if m is None:
        return [clause]
    side, verb = m.group(1) or m.group(3), m.group(2) or m.group(4)
    landings = next((f.landings for f in ctx.feet if f.side == side), ())
    if not landings or len(landings) > 4:
        return [clause]
    return [clause[: m.start()] + f"the {nth} time the {side} foot {verb}" + clause[m.end():]
            for nth in ("first", "second", "third", "fourth")[: len(landings)]]


def _step(p: _Program, m: re.Match, text: str) -> tuple[_When, str]:
    """"on the second step", "only the first step", "from the last step on": the k-th step of the motion's
    feet (`MotionFacts.feet`). The steps are the stances in order: the one a clip opens on (one foot planted
    on frame 0, the other not: a walk caught mid-stride) and then each landing of either foot. The moment is
    the step's start; the range, for the statements that need one, runs to the next step's start (or, said
    with "on", to the end). In the clause, the swing foot or leg is the other one, the stance foot this one."""
    feet = p.ctx.feet
    landings = sorted((a, f.side, i + 1) for f in feet for i, a in enumerate(f.landings))
    opening = [f.side for f in feet if f.planted and f.planted[0][0] == 0]
    steps = ([(0, opening[0], 0)] if len(opening) == 1 else []) + landings
    nth = m.group(1)
    k = len(steps) if nth in ("last", "final") else ("first", "second", "third", "fourth", "fifth").index(nth) + 1
    if not steps or k > len(steps):
        raise TranslationError(
            f"'{m.group(0).strip()}': this motion has {len(steps)} step{'s' if len(steps) != 1 else ''} (a stance it opens on and each "
            "landing of either foot); say another step, or the foot: 'as the left foot lands'")

    def start(i: int) -> ast.Moment:
        _, side, j = steps[i]
        return ast.Start() if j == 0 else p.moment(f"lands_{side}" if j == 1 else f"lands_{side}_{j}")

    moment = start(k - 1)
    onward = re.search(r"\b(?:on(?:wards?)?|to the end)$|\bfrom\b", m.group(0))
    p.stretches[moment] = ast.FromTo(moment, start(k) if k < len(steps) and not onward else ast.End())
    stance = steps[k - 1][1]
    swing = "left" if stance == "right" else "right"
    rest = _cut(text, m.span())
    rest = re.sub(r"\b(?:swing|swinging|trailing|free|moving|lifting) (foot|leg|knee|ankle|heel)\b", rf"{swing} \1", rest)
    rest = re.sub(r"\b(?:stance|support|supporting|planted|standing) (foot|leg|knee|ankle|heel)\b", rf"{stance} \1", rest)
    size = re.fullmatch(r"(?:should |needs to |has to |must |to )?(?:be |get )?(?:a bit |a little |much |way |a lot )?(longer|shorter|bigger|smaller)", rest.strip(" ,"))
    if size:  # "only the second step should be longer": the step is what grows
        rest = f"{size.group(1)} steps"
    said = f"{m.group(0).strip()} (the {stance} foot's stance, from frame {steps[k - 1][0]})"
    return _When(ast.At(moment), said), rest


def _landing(p: _Program, side: str, nth: str | None):
    """The moment the `side` foot lands ("as the left foot lands"), or its `nth` landing ("the second time
    the right foot comes down"; "next" is the first, "last" the last)."""
    nth = "last" if nth == "final" else nth
    k = {"second": 2, "third": 3, "fourth": 4}.get(nth or "", 1)
    event = f"lands_{side}" if k == 1 and nth != "last" else f"lands_{side}_{nth if nth == 'last' else k}"
    return ast.At(p.moment(event)), event, side


def _lift(p: _Program, side: str, nth: str):
    """The `nth` time the `side` foot leaves the floor ("on the right foot's second push-off")."""
    k = {"second": 2, "third": 3, "fourth": 4}.get(nth, 1)
    event = f"lifts_{side}" if k == 1 and nth not in ("last", "final") else f"lifts_{side}_{'last' if nth in ('last', 'final') else k}"
    return ast.At(p.moment(event)), event, side


def _done(event: str) -> str:
    """The event at which the action `event` is over: a kick when its foot is back on the floor, a
    jump at its landing; any other at its own moment (a punch's furthest reach)."""
    if event == "kick":
        return "kick_done"
    return "land" if event in ("top", "land") else event


def _after(p: _Program, event: str):
    moment = p.moment(event)
    return ast.FromTo(ast.Shifted(moment, p.ctx.seconds(AFTER_SECONDS)), ast.End()), None


def _before(p: _Program, event: str, seconds: float = BEFORE_SECONDS):
    moment = p.moment(event)
    return ast.FromTo(ast.Shifted(moment, -p.ctx.seconds(seconds)), moment), None


def _describe_timing(w: _When | None) -> str:
    if w is None:
        return ""
    return {ast.At: "at", ast.FromTo: "over", ast.Throughout: "", ast.Starting: "starting at",
            ast.WhilePlanted: "over"}[type(w.timing)] + \
        f" '{w.said}' (`{w.timing.to_text()}`)"


def _is_landing(moment: ast.Moment) -> bool:
    """Whether `moment` is a named touchdown ("land", "lands_left", "lands_right_2", ...)."""
    return isinstance(moment, ast.NamedMoment) and (moment.name == "land" or moment.name.startswith("lands_"))


def _as_range(timing: ast.Timing, p: _Program) -> ast.Timing:
    """A range for a statement that needs one (fix, speed, mirror), from a moment if need be."""
    if isinstance(timing, (ast.FromTo, ast.Throughout, ast.WhilePlanted)):
        return timing
    m = timing.moment
    if isinstance(timing, ast.At) and m in p.stretches:  # "only the second step": the step's own range
        return p.stretches[m]
    h = p.ctx.seconds(AROUND_SECONDS)
    if isinstance(m, ast.Start):
        return ast.FromTo(ast.Start(), ast.Shifted(ast.Start(), h))
    if isinstance(m, ast.End):
        return ast.FromTo(ast.Shifted(ast.End(), -h), ast.End())
    if isinstance(timing, ast.Starting):
        return ast.FromTo(m, ast.End())
    if isinstance(m, ast.FrameAt) and p.ctx.num_frames is not None:
        return ast.FromTo(ast.FrameAt(max(m.frame - h, 0)), ast.FrameAt(min(m.frame + h, p.ctx.num_frames - 1)))
    if _is_landing(m):
        return ast.FromTo(m, ast.Shifted(m, 2 * h))  # "on the landing": the touchdown and what it absorbs, not the flight before
    return ast.FromTo(ast.Shifted(m, -h), ast.Shifted(m, h))


# --------------------------------------------------------------------------- amounts


def _extract_amount(text: str) -> tuple[ast.Amount | None, str, str]:
    """The amount the words give (None: moderate), the text without them, and what was read."""
    exact = [
        (r"\bby (\d+(?:\.\d+)?) ?(?:cm|centimet(?:er|re)s?)\b|\b(\d+(?:\.\d+)?) ?(?:cm|centimet(?:er|re)s?)\b",
         lambda v: ast.ExactAmount(v, "cm")),
        (r"\bby (\d+(?:\.\d+)?) ?(?:m|met(?:er|re)s?)\b|\b(\d+(?:\.\d+)?) ?(?:met(?:er|re)s?)\b",
         lambda v: ast.ExactAmount(round(v * 100, 2), "cm")),
        (r"\bby (\d+(?:\.\d+)?) ?(?:deg|degrees?)\b|\b(\d+(?:\.\d+)?) ?(?:deg|degrees?)\b",
         lambda v: ast.ExactAmount(v, "deg")),
    ]
    for pattern, build in exact:
        m = re.search(pattern, text)
        if m:
            return build(float(m.group(1) or m.group(2))), _cut(text, m.span()), m.group(0)
    levels = [
        ("slightly", r"\b(?:ever so )?(?:slightly|(?:a )?slight|a (?:little|tiny|wee|small) (?:bit )?(?:more )?|a (?:bit|touch|tad|smidge|hair|little)(?: more)?|just a bit|"
                     r"little bit|somewhat|barely|subtly|gently|a small amount|marginally)\b"),
        ("a_lot", r"\b(?:a lot|a ton|lots|loads|heaps|much|way|far|really|very|significantly|a great deal|massively|hugely|"
                  r"dramatically|all the way|as (?:high|far|much|low|wide|hard) as (?:you |he |she |they )?can|super|extremely|a whole lot)\b"),
    ]
    for level, pattern in levels:
        m = re.search(pattern, text)
        if m:
            return ast.NamedAmount(level), _cut(text, m.span()), m.group(0).strip()
    return None, text, ""


def _amount_words(amount: ast.Amount | None, said: str) -> str:
    if amount is None:
        return "by the moderate amount (none was said)"
    return f"{amount.to_text().replace('_', ' ')} ('{said}')"


# --------------------------------------------------------------------------- body parts, directions


# word -> (part, plural)
_PARTS: dict[str, tuple[str, bool]] = {
    "hand": ("wrist", False), "hands": ("wrist", True), "wrist": ("wrist", False), "wrists": ("wrist", True),
    "fist": ("wrist", False), "fists": ("wrist", True), "palm": ("wrist", False), "palms": ("wrist", True),
    "arm": ("arm", False), "arms": ("arm", True),
    "elbow": ("elbow", False), "elbows": ("elbow", True),
    "shoulder": ("shoulder", False), "shoulders": ("shoulder", True),
    "foot": ("ankle", False), "feet": ("ankle", True), "ankle": ("ankle", False), "ankles": ("ankle", True),
    "toe": ("ankle", False), "toes": ("ankle", True), "heel": ("ankle", False), "heels": ("ankle", True),
    "leg": ("leg", False), "legs": ("leg", True), "legged": ("leg", True),
    "knee": ("knee", False), "knees": ("knee", True), "thigh": ("knee", False), "thighs": ("knee", True),
    "hip": ("hip", False), "hips": ("pelvis", False),
    "head": ("head", False), "face": ("head", False), "neck": ("neck", False), "chin": ("neck", False),
    "look": ("neck", False), "looking": ("neck", False), "gaze": ("neck", False), "eyes": ("neck", False),
    "chest": ("chest", False), "torso": ("torso", False), "back": ("torso", False), "spine": ("torso", False),
    "body": ("torso", False), "trunk": ("torso", False),
    "pelvis": ("pelvis", False), "waist": ("pelvis", False), "butt": ("pelvis", False), "bottom": ("pelvis", False),
    "kick": ("kick", False), "kicks": ("kick", False), "kicking": ("kick", False), "punch": ("punch", False),
    "punches": ("punch", False), "punching": ("punch", False), "jab": ("punch", False),
    "jump": ("jump", False), "jumps": ("jump", False), "jumping": ("jump", False), "leap": ("jump", False),
    "hop": ("jump", False),
}
_SIDED = {"wrist", "arm", "elbow", "shoulder", "ankle", "leg", "knee", "hip"}
_ARM_PARTS = {"wrist", "arm", "elbow", "shoulder", "punch"}
_LEG_PARTS = {"ankle", "leg", "knee", "hip", "kick"}

# phrase -> direction; phrases are matched longest first
_DIRECTION_WORDS: dict[str, str] = {
    "out to the side": "outward", "out to the sides": "outward", "to the side": "outward", "to the sides": "outward",
    "out sideways": "outward", "sideways": "outward", "outward": "outward", "outwards": "outward", "wider": "outward",
    "apart": "outward", "spread": "outward", "out": "outward", "away from the body": "outward", "further apart": "outward",
    "by your side": "inward", "by your sides": "inward", "at your side": "inward", "at your sides": "inward",
    "to your side": "inward", "to your sides": "inward", "closer together": "inward", "together": "inward", "inward": "inward", "inwards": "inward", "narrower": "inward",
    "in": "inward", "closer to your body": "inward", "closer to the body": "inward", "closer": "inward",
    "to the left": "left", "leftward": "left", "leftwards": "left", "to the right": "right", "rightward": "right",
    "rightwards": "right",
    "higher": "up", "high": "up", "up": "up", "upward": "up", "upwards": "up", "lift": "up", "lifts": "up",
    "raise": "up", "raised": "up", "elevate": "up", "taller": "up", "hoist": "up", "shrug": "up",
    "lower": "down", "low": "down", "down": "down", "downward": "down", "downwards": "down", "drop": "down",
    "crouch": "down", "squat": "down", "duck": "down", "deeper": "down", "sink": "down",
    "forward": "forward", "forwards": "forward", "further": "forward", "farther": "forward", "ahead": "forward",
    "in front": "forward", "out in front": "forward", "further out": "forward", "further forward": "forward",
    "longer": "forward", "harder": "forward", "reach": "forward", "extended": "forward",
    "backward": "backward", "backwards": "backward", "back": "backward", "behind you": "backward",
    "bend": "flex", "bent": "flex", "flex": "flex", "curl": "flex", "tuck": "flex", "fold": "flex",
    "hunch": "flex", "bow": "flex", "lean forward": "flex", "lean": "flex",
    "straighten": "extend", "straight": "extend", "straighter": "extend", "extend": "extend",
    "stretch": "extend", "lock": "extend", "lock out": "extend", "locked out": "extend", "arch": "extend", "lean back": "extend", "lean backward": "extend",
    "point": "extend", "stiff": "extend",
}
_DIRECTION_PATTERN = re.compile(
    r"\b(" + "|".join(re.escape(w) for w in sorted(_DIRECTION_WORDS, key=len, reverse=True)) + r")\b")

_FILLER_WORDS = {
    "your", "you", "the", "a", "an", "my", "his", "her", "their", "please", "can", "could", "would",
    "will", "make", "made", "get", "do", "it", "that", "this", "more", "bit", "also", "and", "then",
    "too", "to", "of", "with", "be", "is", "are", "now", "so", "try", "let", "us", "keep", "bring",
    "put", "move", "moving", "go", "have", "should", "just", "i", "want", "like", "them", "him",
    "its", "some", "even", "position", "pose", "side", "both", "left", "right", "other", "far", "while",
    "way", "motion", "person", "character", "guy", "as", "at", "on", "in", "for", "from", "much",
    "stay", "stand", "hold", "all", "no", "okay", "ok", "actually", "instead", "little",
    "each", "every", "one", "time", "there", "here", "up", "when", "how", "than", "before", "after",
    "well", "really", "very", "kind", "sort", "slightly", "lot", "whole", "bigger", "big", "wide",
    "need", "needs", "id", "we", "lets", "not", "same", "thing", "quite", "tiny",
    "sorry", "lol", "haha", "pls", "plz", "kinda", "hey", "ah", "oh", "yeah", "nah", "hmm", "hm", "um", "umm", "uh",
}


def _sides_of(clause: str, part: str, plural: bool, ctx: _Context) -> tuple[tuple[str, ...], str]:
    """Which sides a body part is on, and why."""
    if part not in _SIDED:
        return ("",), ""
    if re.search(r"\b(?:standing|supporting|support)\b", clause) and part in _LEG_PARTS and not re.search(r"\b(?:left|right)\b", clause):
        standing = "left" if ctx.kick_side == "right" else "right"
        return (standing,), f"the standing leg is the {standing} one (the {ctx.kick_side} leg kicks)"
    off = re.search(r"\b(?:non ?punching|non ?kicking|free|off|idle|spare)\b", clause)
    if off is not None and part in (_ARM_PARTS if "kick" not in off.group(0) else _LEG_PARTS):
        acting = ctx.kick_side if "kick" in off.group(0) else ctx.punch_side
        other = "left" if acting == "right" else "right"
        return (other,), f"the {off.group(0)} one is the {other} (the {acting} one acts)"
    if re.search(r"\bkicking\b", clause) and part in _LEG_PARTS:
        return (ctx.kick_side,), f"the kicking leg is the {ctx.kick_side} one"
    if re.search(r"\bpunching\b", clause) and part in _ARM_PARTS:
        return (ctx.punch_side,), f"the punching arm is the {ctx.punch_side} one"
    said = re.findall(r"\b(left|right)\b", re.sub(r"\bto the (?:left|right)\b", "", clause))
    if re.search(r"\bboth\b", clause) or (plural and not said):
        return BOTH, "both sides"
    if said:
        return (said[0],), f"the {said[0]} side, as said"
    if re.search(r"\bother\b", clause):
        other = "left" if ctx.side == "right" else "right"
        return (other,), f"the other side than the {ctx.side} one of the context"
    if ctx.said_side:
        return (ctx.side,), f"the {ctx.side} side, from the context"
    if ctx.action in ("kick", "punch"):
        return (ctx.side,), f"the {ctx.side} side, the one that {ctx.action}s most in the motion"
    return (ctx.side,), f"no side was said: the {ctx.side}"


# --------------------------------------------------------------------------- a fresh instruction


_THAN_ORIGINAL = re.compile(r"\b(?:than|compared (?:to|with)) (?:the |in the |it was (?:in the |at )?)?(?:original|source|at first|to begin with|start)\b")
"""A size or speed said against the motion before the edits ("a touch slower than the original")."""


def _fresh(text: str, request: TranslationRequest, ctx: _Context) -> _Program:
    p = _Program(request, ctx)
    understood: list[str] = []
    m = re.search(r"^(?:(?:now )?(?:on|from|to|starting from|go back to|using|take) (?:the )?(original|first (?:motion|one|version)|motion[ _](\d+))(?: motion)?\b ,?)", text)
    if m:
        name = "motion_0" if m.group(2) is None else f"motion_{m.group(2)}"
        if name not in request.names:
            raise TranslationError(f"there is no {name} in this session (it has {', '.join(request.names)})")
        p.loaded = name
        p.load_why = f"'{m.group(0).strip(' ,')}': edit {name}, not the newest motion"
        understood.append(f"edit {name}")
        text = _cut(text, m.span())
    elif re.search(r"\binstead\b", text) and (last := _last_program(request)) is not None:
        p.loaded = last[0].loaded  # "... instead": in place of the last edit, on the motion it started from
        p.load_why = (f"'instead': in place of the edit that made {last[0].saved}, on the motion it started from, "
                      f"{last[0].loaded}")
        understood.append(f"instead of the edit that made {last[0].saved}")
    elif (than := _THAN_ORIGINAL.search(text)) is not None and (last := _last_program(request)) is not None:
        p.loaded = last[0].loaded  # "too slow now, just a little slower than the original": measured from where the last edit started
        p.load_why = (f"'{than.group(0)}': in place of the edit that made {last[0].saved}, on the motion it started from, "
                      f"{last[0].loaded}")
        understood.append(f"in place of the edit that made {last[0].saved}")
    action = ctx.action if ctx.action in ("kick", "punch", "jump") else next((a for a in ("kick", "punch") if re.search(rf"\b{a}", text)), None)
    if action in ("kick", "punch"):  # "once the kicking foot plants again": back down after the action
        text = re.sub(r"\b(lands|plants|touches down|comes (?:back )?down) again\b(?! after)", rf"\1 after the {action}", text)
    if action is not None:  # "before he fires it": the motion's own action, or the one the words name
        text = re.sub(r"\b(before|after|as|when|once) (he|she|they|you) (?:fires?|releases?|lets?|unleash(?:es)?) (?:it|that|them)(?: go| off| loose)?\b",
                      rf"\1 \2 {action}s", text)
    def not_acting(m: re.Match) -> str:
        acting = ctx.punch_side if m.group(1) == "punching" else ctx.kick_side
        return f"{'left' if acting == 'right' else 'right'} {m.group(2)}"

    text = re.sub(r"\b(?:the )?(?:other )?(hand|arm|fist|leg|foot) (?:(?:, )?the one (?:that |which )?|that |which )(?:is not|does not|doesn't) (?:doing the )?"
                  r"(punch|kick)(?:ing)?\b(?: ,(?= is\b| are\b))?", r"the non \2ing \1", text)  # "the other hand, the one that isn't punching", "the arm that isn't punching"
    text = re.sub(r"\bnon ?(punching|kicking) (hand|arm|fist|wrist|elbow|leg|foot|knee)\b", not_acting, text)
    text = re.sub(r"\b(?:the )?(elbow|wrist|hand|fist|shoulder) (?:on|of) (?:the |his |her |your )?(left|right) arm\b|"
                  r"\b(?:the )?(knee|ankle|foot|heel|hip) (?:on|of) (?:the |his |her |your )?(left|right) leg\b",
                  lambda m: f"the {m.group(2) or m.group(4)} {m.group(1) or m.group(3)}", text)  # "the elbow on the left arm": the left elbow
    if action == "punch":  # "when he hits": as the punch lands, not a foot on the floor
        text = re.sub(r"\b(when|as|once|before|after) (he|she|they|you) (?:hits|strikes|connects)\b(?! (?:the )?(?:floor|ground|mat|deck|wall)\b)",
                      r"\1 \2 punches", text)
    action_side = ctx.kick_side if re.search(r"\bkick", text) or ctx.action == "kick" else ctx.punch_side
    text = re.sub(r"\b(?:the )?(arm|hand|leg|foot) on the (?:kicking|punching|acting) side\b", rf"the {action_side} \1", text)
    text = re.sub(r"\b(?:the )?(?:off|guard|guarding|rear|lead) (arm|hand|fist)\b" if action == "punch" else r"\b(?:the )?off (arm|hand|leg|foot)\b",
                  lambda m: f"the {'left' if action_side == 'right' else 'right'} {m.group(1)}", text)  # a boxer's guard hand is the one not punching
    front = "left" if ctx.back == "right" else "right"
    standing = "left" if ctx.kick_side == "right" else "right"
    steps = re.search(r"\b(?:first|second|third|fourth|fifth|last|final) (?:step|stride)\b", text)  # the step's own swing leg (`_step`)
    text = re.sub(r"\b(?:back|rear|hind) (foot|leg|heel|knee)\b" if steps else r"\b(?:back|rear|trailing|hind) (foot|leg|heel|knee)\b",
                  lambda m: f"{ctx.back} {m.group(1)}", text)
    text = re.sub(r"\b(?:front|lead|leading) (foot|leg|heel|knee)\b", lambda m: f"{front} {m.group(1)}", text)
    if action == "kick":
        text = re.sub(r"\b(?:support|supporting|plant|planted|standing) (foot|leg|heel|knee)\b", lambda m: f"{standing} {m.group(1)}", text)
    text = re.sub(r"\b(?:more|less|bigger|smaller|much) up and down\b|\bup and down(?= (?:in|of|through) (?:the |his |her |your )?(?:hips|pelvis|body|walk|run|steps?)\b)",
                  lambda m: m.group(0).replace("up and down", "bounce"), text)
    text = re.sub(r"\b(?:explode|burst|spring|push|power) (?:up )?(?:out of|from|off) (?:the |your )?(?:crouch|squat|floor|ground)\b",
                  "jump higher", text)
    text = re.sub(r"\b(?:land|landing|come down) (?:softly|softer|soft)\b|\b(?:soft|softer) landing\b|\b(?:cushion|soften) (?:the |his |her )?landing\b",
                  "bend your knees more when you land", text)
    p.instead = bool(re.search(r"\binstead\b", text))
    text = re.sub(r"\s*\binstead\b\s*", " ", text).strip(" ,")
    text = re.sub(r"\b(?:like|as if|as though) (?:an? |the )?(?:robot|zombie|boxer|soldier|dancer|ninja|pro|athlete|model)\w*"
                  r"(?: (?:walking|would|does|style))?\b|\b(?:boxer|robot|zombie|soldier) style\b", " ", text).strip(" ,")
    text = re.sub(r" , (?:more |right |about |roughly )?(?:at |to |about |around |up to )?(?:face|head|chin|eye|shoulder|chest|waist|hip|knee) "
                  r"(?:height|level)(?= ,|$)", "", text)  # "raise the left arm out to the side, about shoulder height": how far, said again
    text = re.sub(r" , (?:like|kind of like|sort of like|kinda like) (?:an? |the )\w+(?: \w+)?$", "", text)  # "..., like a guard": what it is, said again
    simile = _SIMILE.search(text)
    if simile is not None:  # "..., like someone's chasing him": why, not what
        understood.append(f"'{simile.group(0).strip(' ,')}' says why: the rest says what to do")
        text = _cut(text, simile.span())

    if not re.search(r" , |\b(?:and|but|then)\b", text) and (turned := _against_complaint(text)) != text:  # the complaint is the whole request
        understood.append(f"'{request.instruction}' says what is wrong: I do the other way")
        text = turned
    parsed = []
    clauses = [(sep if k == 0 else "and", each) for sep, clause in _clauses(text) for k, each in enumerate(_every_landing(clause, ctx))]
    if len(clauses) > 1:
        for sep, clause in [c for c in clauses if _ASIDE.search(c[1])]:
            understood.append(f"'{clause}' rules out or keeps: the other clauses say what to do")
        clauses = [c for c in clauses if not _ASIDE.search(c[1])] or clauses
    foot_named = None  # the last foot a clause named: what a later clause's "as it comes through" means
    for sep, clause in clauses:
        said_foot = (re.findall(r"\b(left|right) (?:foot|leg|ankle)\b", clause.split(" while it ")[0]) or [foot_named])[-1]
        if said_foot is not None:  # "lock the left foot to the floor while it's down": while that foot is planted
            clause = re.sub(r"\bwhile it (?:is |stays )?(?:down|planted|on the (?:ground|floor))\b", f"while the {said_foot} foot is planted", clause)
        if foot_named is not None and not re.search(r"\b(?:left|right) (?:foot|leg|ankle|knee)\b", clause):
            clause = re.sub(r"\bas it (comes|swings|passes)\b", rf"as the {foot_named} foot \1", clause)
            clause = re.sub(r"\b(when|as|once|after|before) it (lands|comes (?:back )?down|touches (?:back )?down|plants|lifts)\b",
                            rf"\1 the {foot_named} foot \2", clause)  # "his left foot slides; keep it planted from when it lands"
        when, rest = _extract_timing(clause, p)
        onward = re.search(r"\b(?:until|till|up to|through to|right to|to) the (?:very )?end\b|\bfrom then on\b|\bfor the rest of (?:it|the \w+)\b", rest)
        if when is not None and isinstance(when.timing, ast.At) and onward is not None:  # "once the left foot lands it stays down till the end"
            when = _When(ast.FromTo(when.timing.moment, ast.End()), f"{when.said} ... {onward.group(0)}", when.event, when.foot)
            rest = _cut(rest, onward.span())
        elif when is not None and isinstance(when.timing, ast.FromTo) and when.timing.end == ast.End() and onward is not None:
            rest = _cut(rest, onward.span())  # "after the kick keep the left foot planted until the end": the end said twice
        if (when is None and (acting := re.search(r"\b(kick|punch)ing (?:foot|leg|knee|ankle|heel|shin|hand|arm|fist|wrist|elbow)\b", clause))
                and not re.search(r"\b(?:exaggerat\w*|bigger|smaller|calmer|energy|swing|amplif\w*)\b", clause)):  # a pose of the acting limb: at its action
            when = _When(ast.At(p.moment(acting.group(1))), f"'{acting.group(0)}': at the {acting.group(1)}", acting.group(1))
        parsed.append((sep, when, rest))
        foot_named = (re.findall(r"\b(left|right) (?:foot|leg|ankle)\b", rest) or [foot_named])[-1]
    for k in range(1, len(parsed)):  # "once the left foot is down, keep it there till the end": from that moment on
        sep, when, rest = parsed[k]
        before = parsed[k - 1][1]
        if (when is not None and isinstance(when.timing, ast.Throughout) and re.search(r"\b(?:until|till|up to|to|through to|right to) the (?:very )?end\b|\brest of\b|\bon(?:wards?)?$", when.said)
                and before is not None and isinstance(before.timing, ast.At)):
            parsed[k] = (sep, _When(ast.FromTo(before.timing.moment, ast.End()), f"{before.said} ... {when.said}", None, before.foot), rest)
        elif (when is not None and isinstance(when.timing, ast.Throughout) and re.search(r"\b(?:until|till|up to|to|through to|right to) the (?:very )?end\b", when.said)
                and before is not None and isinstance(before.timing, ast.FromTo) and before.timing.end == ast.End()):
            parsed[k] = (sep, before, rest)  # "once he's on his feet ..., keep em still till the end": from then on
    timed = [w for _, w, _ in parsed if w is not None]
    if len(timed) > 1:  # "he pops up too quick at the end, once his right foot is planted, slower": the time of the one clause that is no complaint
        own = [w for _, w, rest in parsed if w is not None and not (_COMPLAINT.search(rest) or _ASIDE.search(rest))]
        timed = own if len(own) == 1 else timed
    carry: dict = {}
    previous_event = None
    named = _last_part(request)  # the last sided part named, or edited: what a later clause's "it" means
    named_group = None  # the last group of parts named ("the arms"): what a later clause's "them" means
    kicked = False  # whether `named` is the kicking foot of a kick the clause named ("the kick is too low, get it up")
    for sep, when, rest in parsed:
        said_part = re.findall(r"\b(?:left|right) (?:arm|hand|fist|wrist|elbow|shoulder|leg|foot|knee|ankle|hip)\b|\b(?:knees|elbows|head|pelvis)\b",
                               f"{when.said if when else ''} {rest}")  # ("the head bobs, hold it steady": the head)
        subject = re.sub(r"\b(?:by|to|at|near|beside|next to|toward|towards|on|onto|under|over|above|below|in front of|behind|up to) "
                         r"(?:the |his |her |your |their )?\w+\b", " ", rest)  # "bring it up by his chin": the chin is where, not what
        rest = re.sub(r"\b(straighten|bend|raise|lower|lift|drop|tuck|extend|flex|pin|lock|fix) (?:that|this)\b(?! (?:arm|leg|hand|foot|knee|elbow|one|side|bit|part))",
                      r"\1 it", rest)  # "the kicking leg looks bent, can we straighten that": the leg
        if (named is not None and not said_part and re.search(r"\b(?:it|them)\b", re.sub(r"\b(?:speed|slow|tighten|hurry|quicken) (?:it|them) (?:up|down)\b", "", rest))
                and not _COMPLAINT.search(rest)
                and not any(w in _PARTS for w in _words(re.sub(r"\b(it|them) back\b", r"\1", subject)))):  # "pull it back": the way, not the back
            rest = re.sub(r"\b(?:it|them)\b", f"the {named}", rest, count=1).replace("the the ", "the ")  # "when the right arm goes up, straighten it"
            if kicked and when is None:  # "the kick is like knee height, get it up higher": at the kick
                when = _When(ast.At(p.moment("kick")), "the kick the clause before names", "kick")
        group = re.findall(r"\b(arms|legs|hands|feet|knees|elbows|shoulders)\b", f"{when.said if when else ''} {rest}")
        if not said_part and not group and named_group is not None and re.search(r"\b(?:them|em)\b", rest):
            rest = re.sub(r"\b(?:them|em)\b", f"the {named_group}", rest, count=1)  # "arms are flailing, rein them in": the arms
        elif not said_part and not group and named_group is not None:  # "the arms fly around, make their movement smaller"
            rest = re.sub(r"\btheir (movements?|motions?|swings?|moves)\b", rf"the \1 of the {named_group}", rest, count=1)
            if named_group == "arms":  # "arms r flailing all over, less swing pls"
                rest = re.sub(r"\b(?<!the )swing\b(?! (?:of|the|his|her))", "swing of the arms", rest, count=1)
        named_group = group[-1] if group else named_group
        if named is not None and named.split()[0] in SIDES and not said_part:  # "standing on the left leg, sink into that knee"
            rest = re.sub(r"\bthat (knee|hip|ankle|foot|leg|elbow|wrist|hand|arm|shoulder|side)\b", rf"the {named.split()[0]} \1", rest)
        kicked = kicked and not said_part
        named = said_part[-1] if said_part else named
        if not said_part and re.search(r"\b(?:kick|kicks)\b", rest) and re.search(r"\b(?:is|looks|too|like|barely)\b", rest):
            named, kicked = f"{ctx.kick_side} foot", True  # "the kick is like knee height, get that foot up higher": the kicking foot
        bare = re.fullmatch(r"(?:(?:a bit|a little|much|way|a lot|and|also|even) )*(?:higher|lower|further|farther|wider)(?: too| as well)?", rest)
        tempo_only = re.fullmatch(r"(?:(?:a bit|a little|much|way|a lot|and) )*(?:faster|quicker|slower|snappier)(?: too| as well)?", rest)
        acted = next((a for a, e in _ACTION_EVENT.items() if e == previous_event), None)
        if when is None and bare and named is not None:  # "move the right hand forward and higher": that hand
            rest = f"the {named} {rest}"
        elif when is None and (bare or tempo_only) and acted is not None:  # "the kick faster and higher", "kick higher and faster": the kick
            rest = f"{acted} {rest}"
        if when is None and sep == "then" and previous_event is not None:
            when = _When(_after(p, previous_event)[0], f"then: after the {previous_event}")
        elif (when is None and len(timed) == 1 and len(parsed) > 1 and not _names_action(rest) and sep != "then"
              and not timed[0].said.startswith("by ")  # "..., and have him staring at his feet by the end": that clause's deadline
              and not re.search(r"\b(?:the (?:whole |entire )?(?:getup|get up|dance|routine|roll|crawl|cartwheel|spin|flip|backflip|walk|run|motion|"
                                r"clip|thing|combo|sequence|animation)|everything|it all)\b", rest)):  # "speed the getup up ..., turn his head at the end": all of it
            when = timed[0]  # one time said for the whole instruction
        if when is None and p.instead and len(parsed) == 1 and (replaced := _last_program(request)) is not None:
            timings = {e.timing for e in replaced[1].edits if isinstance(getattr(e, "timing", None), (ast.At, ast.FromTo, ast.Starting, ast.WhilePlanted))}
            if len(timings) == 1:  # "nah scrap that, lean forward instead": at the time of the edit it replaces
                _keep_lets(p, [st for st in replaced[1].statements if isinstance(st, ast.Let)])
                when = _When(timings.pop(), "the time of the edit it replaces")
        if when is None and re.search(r"^(?:keep|stay|remain|always|continue)\b", rest):
            when = _When(ast.Throughout(), "keep ... (no time said: the whole motion)")
        if not [w for w in _words(rest) if w not in _FILLER_WORDS] and not _FIX_WORDS.search(rest):
            continue
        if len(parsed) > 1 and (_COMPLAINT.search(rest) or _ASIDE.search(rest)):
            understood.append(f"'{rest}' says what is wrong, or what to leave: the other clauses say what to do")
            continue  # the clause only says when ("on landing, ..."): the others take its time
        _refuse_unread_time(rest, p, understood)
        if (when is not None and when.event == "land" and ctx.action == "jump" and isinstance(when.timing, ast.At)
                and re.search(r"\b(?:sink|sinks|lower|bend|bends|crouch|squat|absorb|soft|softer|softly|deeper|dip)\b", rest)):
            when = _When(ast.At(p.moment("land_low")), when.said, "land", when.foot)  # the body settles after the touchdown
        if when is not None:
            understood.append(f"the time {_describe_timing(when)}")
            if when.foot is not None:  # "on the right foot's push-off, drive the other knee up": the left
                other = "left" if when.foot == "right" else "right"
                rest = re.sub(r"\b(?:the )?other (knee|leg|foot|hip|ankle|heel|thigh)\b", lambda m: f"the {other} {m.group(1)}", rest)
            if when.foot is not None and not any(w in _PARTS for w in _words(rest)) and not re.search(r"\b(?:he|she|they|you|him|her|them)\b", rest):
                carry["part"] = ("ankle", False, when.foot)  # "on the right foot's next step, lift it" (but "... he should sink": the body)
        made = len(p.edits)
        _clause(rest, p, when, understood, carry)
        complaint = _complained(rest)
        if complaint is not None and any(_direction_of(e) in complaint[1] for _, e in p.edits[made:]):
            # "the elbow is way too straight, crank it bent" read as more of what is wrong: that is the complaint, not the request
            p.edits[made:] = [(why, e) for why, e in p.edits[made:] if _direction_of(e) not in complaint[1]]
            understood.append(f"'{complaint[0]}' says what is wrong, not what to do")
        previous_event = ((when.event if when is not None and when.event else _action_event(rest)) or previous_event
                          or _ACTION_EVENT.get(ctx.action or ""))
    if not p.edits:  # every clause was an aside or a time ("actually, make it the right" with no edit before)
        raise _fail(request.instruction, understood, "what to change", _HOW)
    return p


_TOO = {
    "high": "lower", "low": "higher", "far forward": "backward", "forward": "backward", "far back": "forward", "back": "forward",
    "backward": "forward", "backwards": "forward", "far down": "up", "down": "up", "far up": "down", "up": "down",
    "bent": "straighter", "straight": "bent more", "locked": "bent more", "close together": "further apart",
    "close to the body": "out to the side", "close to his body": "out to the side", "close to her body": "out to the side",
    "far apart": "closer together", "apart": "closer together", "wide": "narrower", "narrow": "wider", "long": "shorter", "short": "longer",
    "far left": "to the right", "far to the left": "to the right", "far right": "to the left", "far to the right": "to the left",
    "far out": "in", "out": "in", "far in": "out", "bouncy": "less bouncy", "springy": "less bouncy", "upright": "leaning forward",
}
_COMPLAINED = (
    (r"too (?:straight|locked|stiff|rigid)", {"extend"}), (r"too bent", {"flex"}),
    (r"too (?:high|far up)", {"up"}), (r"too (?:low|far down)", {"down"}),
    (r"too (?:far )?forward|too far (?:out )?in front|sticks? (?:way |right |too far )?(?:out )?in front", {"forward"}),
    (r"too (?:far )?back(?:ward)?s?", {"backward"}),
    (r"too (?:wide|far out|far apart)|(?:sticks?|flaps?|pokes?) (?:way |right )?out(?! in front)", {"outward", "abduct"}),
    (r"too (?:close|narrow|tucked)", {"inward", "adduct"}),
    (r"too (?:fast|quick|rushed)", {"faster"}), (r"too slow", {"slower"}),
    (r"too (?:upright|tall|straight up)", {"backward", "extend"}),
    (r"^(?:the |his |her |their )?(?:guard(?: s| is)?|(?:hands?|fists?|arms?|head|chin) (?:is|are)) (?:down|low|dropping|dropped|sagging)$", {"down"}),  # "guard's down": how it is now
)


def _complained(clause: str) -> tuple[str, set[str]] | None:
    """(the words, the directions) of what a clause says is wrong ("the elbow is way too straight",
    "his arm sticks out in front"), unless it is said as a limit ("but not too high"); None if it
    says no such thing. An edit the clause makes in one of these directions is more of what is
    wrong."""
    said, ways = [], set()
    for pattern, directions in _COMPLAINED:
        m = re.search(rf"\b(?:way |a bit |a little |a tad |much |kind of |kinda |just |so )?(?:{pattern})\b", clause)
        if m is not None and not re.search(r"\b(?:not|never|without|no)\b(?: \w+){0,3} $", clause[: m.start()]):
            said.append(m.group(0))
            ways |= directions
    return (", ".join(said), ways) if said else None


_TOO_PATTERN = re.compile(r"\b(?:way |a bit |a little |a tad |much |slightly |kind of |kinda |just )?too (" + "|".join(sorted(_TOO, key=len, reverse=True)) + r")\b|"
                          r"\b(forward|back|backward|backwards|up|down|out|apart) (?:way |a bit |a little )?too (?:much|far)\b")


def _against_complaint(text: str) -> str:
    """A complaint of too much in one direction ("he leans too far forward", "the left hand is too high at
    the end", "the knees are too bent") as the request the other way ("... backward", "... lower", "...
    straighter"); the text as it is where it says no such thing."""
    if re.search(r"\b(?:not|never|no)\b", text):
        return text
    text = re.sub(r"\b(?:the |his |her |their )?(stride|strides|steps?) (?:is |are |look |looks |seem |seems )?(?:way |a bit |a little |kind of |kinda )?too (long|short|big|small)\b",
                  lambda m: f"{'shorter' if m.group(2) in ('long', 'big') else 'longer'} {m.group(1)}", text)
    text = re.sub(r"\b(?:(?:he|she|they|his back|her back|the back|his posture|her posture) )?(?:is |are |looks |seems |gets )?(?:way |a bit |a little |kind of |kinda )?too "
                  r"(?:hunched|slouched|slouchy|bent over|stooped|folded)(?: over| forward)?\b", "stand tall", text)
    m = _TOO_PATTERN.search(text)
    if m is None:
        return text
    word = m.group(1) or m.group(2)
    return f"{text[:m.start()]}{_TOO[word]}{text[m.end():]}"


_QUALIFIER = re.compile(r"(?:on |with |for )?(?:(?:both|each|all|the|his|her|your|their) )?(?:left |right |other )?(?:arms?|legs?|hands?|feet|foot|sides?|knees?|elbows?|ones?)(?: too)?")
"""A clause that only says which parts ("both arms", "the left one"): it belongs to the clause before."""
_COMPLAINT = re.compile(r"^(?:(?:he|she|they|it|its|this|that|there) (?!should|needs?|has to|must|could|would|can|will)"
                        r"(?=.*\b(?:too|so|keeps?|kind of|sort of|looks?|seems?|feels?|dropping|drops|sagging|limp|stiff|floppy|staring|stares|slumped|slouching|hunched|"
                        r"weird|wrong|off|bad|not enough|drifts?|slides?|rushed|sloppy|dead|lifeless|robotic|scraping|scrapes|dragging|"
                        r"catching|wandering|wanders|barely|hardly|hangs there|doing nothing)\b)|(?:feels?|looks?|seems?) (?:\w+ )?(?:rushed|off|wrong|weird|stiff|limp|dead|robotic|sloppy|floaty|slow|heavy)$|"
                        r"(?:the |his |her )?(?:left |right )?(?:elbow|elbows|knee|knees)(?:'s| is| are| looks?| seems?| feels?)? (?:\w+ ){0,2}too (?:straight|locked|stiff|rigid|bent)\b|"
                        r"(?:he|she|they) (?:is |are )?not \w+ing\b|"  # "he's not spotting the kick"
                        r"(?:the |his |her )?(?:(?:left|right) )?(?:arm|leg|elbow|knee)s? (?:locks?|snaps?|goes) (?:out )?(?:dead |fully |completely |bone )?straight\b.*$|"  # "his right arm locks dead straight"
                        r"(?:it|its|the|his|her)(?: (?:left|right))?(?: (?:foot|feet|toes?|heel|heels))? (?:is |are )?(?:kinda |kind of |sort of |just |still )?"
                        r"(?:scuffs?|scuffing|scrapes|scraping|drags|dragging|clips|clipping|catches|catching|trips|tripping)\b.*$|"  # "its scuffing the floor"
                        r"(?:he|she|they) (?:is |are )?(?:kind of |kinda |sort of |just |still |really |always )?(?!going\b|getting\b|trying\b|doing\b)\w+ing\b(?!.*\b(?:should|needs?|must|has to|instead|more|less|higher|lower)\b)|"  # "she's craning her neck up at the sky"
                        r"(?:the |his |her )?(?:left |right )?(?:arm|arms|leg|legs|hand|hands) (?:just )?(?:hangs?|dangles?|sits?) there\b|"
                        r"(?:the |his |her )?(?:left |right )?(?:arm|arms|leg|legs) (?:barely|hardly) (?:moves?|swings?|does anything)\b|"
                        r"(?:he|she|they|it) (?:is |are |was |looks |seems |feels )?(?:so |really |very |totally )?(?:exhausted|tired|nervous|scared|afraid|anxious|"
                        r"drunk|injured|hurt|weak|sad|angry|happy|excited|confident|sneaky|cold)\b|"
                        r"(?!not\b|but\b)(?:the |his |her |its )?\w+ \w+ing\b.*\btoo (?:much|far|high|low|fast|slow|big|early|late)\b|"
                        r"(?:the |his |her |its |that |this )?(?!not\b|but\b|make\b|get\b|bring\b|keep\b)\w+(?: \w+)? (?:is |are |was |looks? |seems? |feels? |sits? |gets? |goes |comes )?"
                        r"(?:up |down |out |in )?(?:way |a bit |a little |kinda |kind of |just |much )?too (?:high|low|close|wide|narrow|short|long|bent|straight|small|big|early|late|upright)"
                        r"(?: (?:on|at|in|during|when|as) [\w ]+)?$|"
                        r"(?:the |his |her |that |this )?\w+(?: \w+)? reads? (?:as )?(?:\w+ )?(?:tiny|small|weak|flat|stiff|big|wrong|off|fake|slow|floaty|quick|fast|rushed|short)\b|"
                        r"(?:the |his |her )?(?:knees|elbows|arms|legs|knee|elbow) (?:are|is|look|looks|feel|feels) (?:so |too |all )?(?:locked|stiff|rigid|straight)$|"
                        r"(?:the |his |her )?(?:(?:left|right|swing|other) )?(?:foot|feet|toes?) (?:barely|hardly|just|only just) (?:clears?|gets? over|lifts? off) (?:the )?(?:floor|ground)$|"
                        r"(?:the |his |her )?(?:arms|legs|hands|feet) (?:are |get |go )?(?:a bit |all )?out of sync\b|"
                        r"(?:the |his |her )?(?:arms|legs|hands|feet) (?:are |keep )?(?:doing|do) (?:two |their own )?(?:different|separate) things\b|"
                        r"(?:the |his |her )?(?:end |final |last |start |starting |first |opening )?pose (?:is|looks|feels|seems) .+$|"
                        r"(?:is|are|looks|feels|seems) .+$|"  # "end pose is stiff": the subject taken as the time, what is wrong left
                        r"(?:the |his |her )?(?:arms|legs|hands|feet) (?:are |keep )?(?:flailing|flapping|flopping|flying|waving|jerking)"
                        r"(?: around| about| all over(?: the place)?| everywhere| wildly| too much)?$|"
                        r"(?:the |his |her )?(?:(?:left|right) )?(?:arm|leg|elbow|knee)s? (?:ends?|is|are|looks?|stays?|still looks?) (?:up )?(?:all |too |so |kinda |kind of |a bit |still )*"
                        r"(?:bent|straight|stiff|locked|floppy|limp)$|"
                        r"(?:the |his |her |that |this )?\w+(?: \w+){0,3} (?:is|are|was|looks|feels|seems|drags) (?:too |so |way too |a bit |kinda |really |kind of )?"
                        r"(?:sluggish|slow|rushed|floaty|draggy|sloppy|stiff|limp|dead|robotic|heavy|lazy|late|early|weak|flat|lifeless|"
                        r"boring|awkward|unnatural|wooden|off|wrong|bad|weird|fake|tiny|small|lame|meh|busy|much)$|"
                        r"(?:the |his |her )?(?:(?:left|right|other) )?(?:hand|hands|arm|arms|head|leg|legs) (?:is |are )?(?:just )?(?:kinda |kind of |sort of )?"
                        r"(?:hanging|dangling|doing nothing|dead|dead weight|limp|floppy|flopping|lifeless)(?: there| around| down)?(?: (?:on|at|during|in|when|through) [\w ]+)?$|"
                        r"(?:the |his |her )?(?:kick|punch|jab|jump|foot|hand)\w* (?:is |only )?(?:like |barely |only |just )?(?:at |up to )?(?:knee|waist|hip|belly|chest|shoulder|head) (?:height|level|high)$|"
                        r"(?:the |his |her )?(?:head|hips|pelvis|body|torso|chest|shoulders?|arms?|hands?|legs?|feet|foot) (?:is |are |keeps? )?"
                        r"(?:bob|bobbing|bobs|wobble|wobbling|wobbles|wander|wanders|wandering|drift|drifts|drifting|sway|swaying|sways|jitter|jitters|jittering|"
                        r"shake|shaking|shakes|jerking|shift|shifts|shifting|flopping)"
                        r"(?: around| about| all over(?: the place)?| everywhere| too much| a lot| so much)*$|"
                        r"(?:the |his |her )?(?:(?:left|right) )?(?:hand|arm|elbow|hands|arms|elbows|foot|feet|leg|legs|knee|knees) (?:are |is |keeps? )?"
                        r"(?:flaps?|flapping|flails?|flailing|flares? out|flaring(?: out)?|flared out|winging out|sticks? out|sticking out|pokes? out|swings? out|hangs? out|"
                        r"keeps? (?:coming|flying|popping) (?:out|up|off))\b.*$)")
"""A clause that says what is wrong with the motion ("he's dropping his eyes", "he's too upright", "it
looks limp"), beside one that says what to do about it; "that kick needs to be higher" is a request."""
_ASIDE = re.compile(r"^(?:not|rather than|instead of) (?:the |his |her |your |at |in )?\w+$|^(?:at |keep )?(?:the )?same (?:speed|pace|tempo|timing)$|^(?:do not|never) let (?:the |his |her |that |it\b)?(?:\w+ ){0,2}(?:drop|fall|sink|come down|go down)(?: right away| immediately| so (?:fast|soon|quickly)| too (?:fast|soon|early))?$|^(?:make it |do )?(?:a )?double (?:kick|punch)$|^(?:(?:a |like a |in a )?(?:boxer |boxing |boxers |fighter |fighters |fighting )?guard|defen[cs]e|hands up)$|^more (?:drive|power|oomph|commitment|intent|snap)(?: (?:into|behind) (?:it|that|the \w+))?$|^(?:keep )?(?:his |her |the )?eyes on (?:the |his |her )?(?:target|opponent|prize|enemy)$|^(?:like )?(?:a |an )?(?:proper |real |actual )?(?:long jump|high jump)$|^(?:he |she |they )?(?:walks?|runs?|moves?|looks?|dances?) like (?:a |an )?(?:robot|zombie|statue|stick|puppet|plank)$|^(?:he|she|they) (?:is |are )?all (?:arm|arms|leg|legs)(?: right now| now)?$|^(?:fix|do) (?:both|them both|the two)$|^(?:the )?rest (?:stays?|is|can stay|should stay|remains?|plays?) (?:at )?(?:normal|regular|the same|as is|fine|untouched)(?: speed| pace| tempo)?$|^(?:put|get|throw) (?:his|her|their|your) (?:body )?weight (?:behind|into) (?:it|that|the \w+)$|^(?:the |his |her )?(?:left |right )?(?:foot|leg) is (?:his |her |the )?(?:pivot|plant|base|standing)(?: foot| leg)?\b.*$|^bro$|^(?:and )?(?:no|without) (?:push ?off|pushing off|toe ?off|lift ?off|lifting)$|^(?:do not|without) (?:rush|hurry|speed up|slow down|change|touch|move|"
                    r"mess with|alter|lose|break|ruin)\w*(?: (?:the |his |her |your |its |that |this )?\w+(?: \w+)?)?(?: (?:after|before) (?:it|that|this))?(?: though)?$|^(?:leave|keep) (?:the |that |this |it |everything |the rest|what |whatever )"
                    r"(?:\w+ ){0,3}(?:alone|as (?:it )?is|untouched|unchanged|the same)$|^(?:keep|love|like) (?:that|this|it)$|"
                    r"^(?:more |right |about |roughly )?(?:at |to |about |around |up to )?(?:face|head|chin|eye|shoulder|chest|waist|hip|knee) (?:height|level)$|"
                    r"^(?:the |his |her |that |this )?\w+(?: \w+)?(?: one)? (?:is |are )?(?:fine|good|ok|okay|great|perfect)(?: as (?:it )?is)?$|"
                    r"^keep (?:the |his |her )?(?:walk|run|kick|punch|jump|dance|motion|clip|rest|timing|pace|cadence|tempo|rhythm|speed|step rate)"
                    r"(?: (?:exactly |just )?(?:as (?:it )?is|where it is|the same|unchanged|constant))?$|"
                    r"^(?:the |his |her )?\w+ (?:can|should|will|may) (?:stay|remain|be) (?:like|as|the way|how) (?:they|it|he|she) (?:are|is|were|was)$|"
                    r"^(?:the |his |her )?(?:legs|arms|feet|hands|head|rest|body|hips|torso) (?:stay|stays|remain|remains|untouched|unchanged|stay the same|"
                    r"stay as (?:they|it) (?:are|is))$|"
                    r"^(?:then )?(?:face|look|looking|facing) (?:front|forward|ahead)(?: again)?$|^(?:then )?back to (?:normal|neutral|the front)$|"
                    r"^(?:then )?(?:straighten|stand|come|sit|get) (?:him |her )?(?:back )?up(?: again| straight)?$|"
                    r"^(?:the )?same (?:\w+ ){0,2}(?:kick|punch|jump|move|motion|thing|dance|walk|spin)$|"
                    r"^(?:i want |so )?(?:it|this|that|he|she|him|her) (?:to )?(?:reads?|looks?|feels?) (?:more )?like (?:an? |the )?\w+$|"
                    r"^(?:that|this|the) (?:\w+ ){0,3}(?:move|movement|motion|bit|part|gesture|thing)$|"
                    r"^(?:(?:the|his|her|both|and) )?feet (?:stay|stays|remain|kept|keep|should stay) (?:glued|planted|put|down|where they are|on the (?:ground|floor))(?: where they are)?$|"
                    r"^(?:but )?(?:keep|leave) (?:the |his |her |their |both )?(?:hands|arms|head|upper body|torso|chest|legs|rest|body|hips|shoulders)(?: \w+)? "
                    r"(?:where (?:they|it) (?:are|is|were|was)|as (?:they|it) (?:are|is|were|was)|as is|the same|unchanged|untouched|alone)$|"
                    r"^(?:the |his |her )?(?:other |standing |support |planted )?(?:foot|leg) (?:stays?|remains?|should stay) (?:where it is|put|planted|down|glued)$")
"""A clause that rules an alternative out ("not the gut") or keeps what is there ("leave the second half
alone", "keep that")."""


def _clause(text: str, p: _Program, when: _When | None, understood: list[str], carry: dict) -> None:
    for handler in _HANDLERS:
        if handler(text, p, when, understood):
            return
    _directional(text, p, when, understood, carry)


_HEAD_WORDS = frozenset({
    "faster", "slower", "quicker", "speed", "pause", "stop", "freeze", "hold", "wait", "keep", "plant", "pin", "lock",
    "mirror", "guard", "cover", "protect", "block", "lean", "look", "turn", "twist",
    "glance", "hunch", "slouch", "crouch", "squat", "bend", "raise", "lift", "lower", "drop", "straighten", "swing", "pump",
    "stride", "strides", "step", "steps", "bounce", "energy", "exaggerate", "tuck", "put", "place", "touch",
    "slap", "tap", "reach", "throw", "stand", "sit", "shrug", "stretch", "extend", "kick", "punch", "jump", "eyes", "chin",
    "slow", "fast", "quick", "hurry", "rush", "linger", "copy", "flip", "stoop", "arch", "nod", "tilt", "tip", "bob",
    "widen", "spread", "cross", "point", "open", "close", "hang", "higher", "further", "farther", "wider",
})
"""Words that begin a request of their own: a clause split off without one belongs to the clause
before ("arms up and out to the side")."""


def _clauses(text: str) -> list[tuple[str, str]]:
    """The instruction's requests, each with the word that joined it to the one before ("" for the
    first, "then" after "and then" / "then", "and" otherwise)."""
    pieces = re.split(r"\s*(,? and then\b|, then\b|\bthen\b|;|, and\b|\band also\b|\bplus\b|\band\b|,? but\b|,)\s*", text)
    out: list[tuple[str, str]] = []
    joiner = ""
    for k, piece in enumerate(pieces):
        if k % 2:
            joiner = "then" if "then" in piece else "and"
            continue
        piece = piece.strip(" ,")
        if not piece:
            continue
        headless = not (set(_words(piece)) & (_HEAD_WORDS | set(_PARTS))) and not _COMPLAINT.search(piece) and not _ASIDE.search(piece)
        if out and _QUALIFIER.fullmatch(piece):  # "tuck the elbows in, both arms": which ones, of the clause before
            out[-1] = (out[-1][0], f"{out[-1][1]} {piece}", out[-1][2])
            continue
        if out and headless and not out[-1][2] and _COMPLAINT.search(out[-1][1]) and _has_edit_words(piece):
            out.append((joiner, piece, False))  # "the jab is too low, bring it up": what is wrong, then what to do about it
        elif out and (headless or out[-1][2]):
            out[-1] = (out[-1][0], f"{out[-1][1]} {'and ' if joiner == 'and' else ', '}{piece}", headless and out[-1][2])
        else:
            out.append((joiner if out else "", piece, headless))
    return [(joiner, piece) for joiner, piece, _ in out] or [("", text)]


def _names_action(text: str) -> bool:
    return bool(re.search(r"\b(?:kick|kicks|punch|punches|jab|jump|jumps|leap|hop)\b", text))


def _action_event(text: str) -> str | None:
    for word in _words(text):
        if word in _EVENT_WORDS and _EVENT_WORDS[word] in ("kick", "punch", "top"):
            return _EVENT_WORDS[word]
    return None


_UNREAD_TIME = re.compile(r"\b(?:before|after|during|while|until|till|whenever|as soon as|once (?:he|she|they|you|it|the|his|her)|take ?off|next step|"
                          r"first step|second step|the way up|the way down|(?:at|on|upon) (?:the )?(?:impact|contact)|"
                          r"(?:when|as) (?:it|that|this|the|his|her|he|she|they|you)(?: \w+){0,3}? (?:swings?|comes?|passes|goes|lands?|touch(?:es)? down|hits?|"
                          r"throws?|steps?|lifts?|leaves?|pushes off|plants?|strikes?|connects?|jumps?|kicks?|punch(?:es)?|turns?|spins?))\b")


def _refuse_unread_time(text: str, p: _Program, understood: list[str]) -> None:
    """A time the words say but no rule read is refused, not dropped: the edit would happen at
    another time than the one asked."""
    m = _UNREAD_TIME.search(re.sub(r"\bthan before\b|\bas before\b", "", text))
    if m:
        raise _fail(p.request.instruction, understood, f"when: '{m.group(0)}' in '{text}'",
                    "Say the time another way: 'when you kick', 'at the top of the jump', 'as the left foot lands', "
                    "'while the right foot is planted', 'in the last second', 'at frame 40', 'the whole time'.")


def _fail(request_text: str, understood: list[str], not_understood: str, how: str) -> TranslationError:
    got = "; ".join(understood) if understood else "nothing I can edit"
    return TranslationError(
        f"I could not turn {request_text!r} into an edit. I understood: {got}. "
        f"I did not understand: {not_understood}. {how}")


_HOW = ("Say a body part (hand, arm, elbow, shoulder, foot, leg, knee, hip, head, chest, waist) with a "
        "side and a direction (higher, lower, forward, back, out to the side, in, bend, straighten), "
        "and when ('when you kick', 'at the end', 'at frame 40', 'the whole time'), e.g. 'raise your "
        "right hand at the end'; or say 'faster', 'stop for a second at frame 50', 'keep your left "
        "foot planted', 'do that with your left arm too'; or write the MEO program yourself.")


# ----- pause


_SAID_SECONDS = {"second": 1, "moment": 0.5, "beat": 0.5, "while": 2, "bit": 0.5, "split second": 0.2, "half second": 0.5,
                 "half a second": 0.5, "a quarter of a second": 0.25, "a third of a second": 1 / 3, "a quarter second": 0.25,
                 "a third second": 1 / 3}
"""Lengths said in words, in seconds ("hold it a beat", "for a third of a second")."""


def _pause(text: str, p: _Program, when: _When | None, understood: list[str]) -> bool:
    if not re.search(r"\b(?:stop|stops|pause|pauses|freeze|freezes|wait|halt|hang|hesitat\w*|hold (?:it|still|that|the pose|the position|there|for)|hold (?:him|her|them)(?: there| still)? for|"
                     r"hold$|hold ,|linger|stay still|stand still)\b", text):
        held = re.search(rf"\bhold (?:the |that |your )?{_EVENT_PATTERN}\b", text)
        if held is None:
            return False
        event = _EVENT_WORDS[held.group(1)]
        when = _When(ast.At(p.moment(event)), held.group(0), event)
    if re.search(r"\b(?:foot|feet|hand|hands|ankle|ankles|wrist|wrists|head|hip|hips|pelvis|waist)\b", text) and \
            re.search(r"\b(?:planted|still|in place|steady|fixed|where)\b", text) and not re.search(r"\b(?:stop|pause|freeze)\b", text):
        return False  # "hold your foot still": a fix
    if re.search(r"\bfreez\w* (?:(?:the |his |her |that |your )?(?:left |right |kicking |punching |standing )?(?:foot|feet|hand|hands|ankle|ankles|wrist|wrists|knee|knees)\b|"
                 r"(?:it|them) where (?:it is|they are))|\bhold (?:it|them) (?:right )?where (?:it is|they are)", text):
        return False  # "freeze the kicking foot at the top", "freeze it where it is": that part held, the rest moving (a fix)
    c = p.ctx
    length = (rf"\bfor {_NUMBER} (second|seconds|sec|secs|frame|frames|moment|moments|beat|beats)\b|"
              r"\b(?:for )?a (second|moment|beat|while|bit|split second|half second)\b(?!(?: ,)? (?:maybe |about |roughly |like |say )?(?:half a|a quarter|a third))|\bfor (second|moment|beat|while|bit)\b|"
              r"\b(?:for |maybe |about |roughly |like |say )?(half a second|a quarter of a second|"
              r"a third of a second|a quarter second|a third second)\b")
    m, whole = re.search(length, text), re.search(length, p.words)
    if whole is not None and (m is None or m.group(3) and whole.group(5)):
        m = whole  # "give him a little hesitation ..., a beat, maybe a third of a second": the length said in a clause of its own
    if m and m.group(1):
        n, unit = _number(m.group(1)), m.group(2)
        frames = round(n) if unit.startswith("frame") else c.seconds(n * (0.5 if unit.startswith(("moment", "beat")) else 1))
        said = m.group(0)
    elif m:
        unit = m.group(3) or m.group(4) or m.group(5)
        frames = c.seconds(_SAID_SECONDS[unit])
        said = m.group(0)
    elif (few := re.search(r"\b(?:a few|a couple(?: of)?|some|a handful of) (?:more |extra )?frames\b", text)) is not None:
        frames, said = c.seconds(0.1 if "couple" in few.group(0) else 0.15), f"{few.group(0)}: about {0.1 if 'couple' in few.group(0) else 0.15:g} s"
    else:
        brief = re.search(r"\b(?:briefly|a little|a bit|shortly|quickly|for a moment)\b", text)
        frames, said = (c.seconds(0.5), brief.group(0)) if brief else (c.seconds(1), "")
    if when is None:  # the action another clause names ("let the punch land and hang there a beat"), else the motion's
        event = _action_event(p.words) or _ACTION_EVENT.get(c.action or "")
        if event is not None:
            timing, where = ast.At(p.moment(event)), f"no time was said: at the {event if event != 'top' else 'top of the jump'}, the height of the motion"
        else:
            timing, where = ast.At(ast.Middle()), "no time was said: the middle of the motion"
    elif isinstance(when.timing, ast.At):
        timing, where = when.timing, f"'{when.said}'"
    elif isinstance(when.timing, ast.Starting):
        timing, where = ast.At(when.timing.moment), f"'{when.said}'"
    elif isinstance(when.timing, ast.FromTo):
        timing, where = ast.At(when.timing.start), f"'{when.said}': where it starts"
    else:
        raise _fail(p.request.instruction, understood, "a pause 'the whole time'",
                    "A pause holds one moment: say where, e.g. 'stop for a second at frame 50'.")
    length = f"'{said}' at {c.fps:g} fps" if said else f"no length was said: a second at {c.fps:g} fps"
    p.add(f"hold the pose at {where}, for {frames} frames ({length}); the motion gets longer",
          ast.Pause(timing, frames))
    return True


# ----- speed


_FASTER = (r"\b(?:faster|quicker|speed (?:it |this |that |things )?up|sped up|hurry|more quickly|quickly|fast|"
           r"quick(?! (?:glance|look|peek|check|turn|nod|shrug|flick|tap))|rapidly|double speed|"
           r"double time|rush(?= (?:the |it\b|through|that|this|everything))|snappier|snappy|more snap|crisper|more pop|brisker|briskly|tighten (?:it |this |that |things )?up|drags|dragging|draggy|too slow|sluggish|plodding|(?:takes|lasts|goes on) (?:forever|ages|an age|too long|way too long)|"
           r"floaty|too floaty)\b")
_SLOWER = (r"\b(?:slower|slow (?:it |this |that |things )?down|stretch (?:(?:it|this|that|things|the (?:air ?time|hang ?time|moment|hold|pause|beat|timing|whole thing|ending|end|start|flight)) )?out(?! (?:the |his |her |your |their )?(?:strides?|steps?|arms?|legs?|hands?|body|torso|spine))|slow motion|more slowly|slowly|slow|half speed|leisurely|take your time|rushed|hurried|rushing|"
           r"(?:give|let) (?:it|this|that|them|him|her) (?:more )?(?:time|room|breathe)|take (?:more|its) time)\b")


_TOO_FAST = re.compile(r"\b(?:(?:too|so|way too|a bit too|kinda too|much too) (?:fast|quick|rushed|hurried|snappy)|rushed|hurried|rushing)\b")
_TOO_SLOW = re.compile(r"\b(?:(?:too|so|way too|a bit too|kinda too|much too) (?:slow|sluggish)|sluggish|drags|dragging|draggy|plodding|"
                       r"(?:takes|lasts|goes on) (?:forever|ages|an age|too long|way too long))\b")
"""A complaint about the tempo says the other way: "the recoil is too fast" asks for it slower."""


def _speed(text: str, p: _Program, when: _When | None, understood: list[str]) -> bool:
    fast, slow = re.search(_FASTER, text), re.search(_SLOWER, text)
    if not fast and not slow:
        return False
    tempo = "faster" if fast and not (slow and slow.start() < fast.start()) else "slower"
    too_fast, too_slow = _TOO_FAST.search(text), _TOO_SLOW.search(text)
    if too_fast or too_slow:
        tempo = "slower" if too_fast else "faster"
        fast, slow = (None, too_fast) if too_fast else (too_slow, None)
    said = (fast if tempo == "faster" else slow).group(0)
    amount, amount_said = None, ""
    m = re.search(rf"\b(twice|two times|2 times|three times|3 times|{_NUMBER} ?(?:x|times)) (?:as )?(?:fast|faster|quick|quicker|slow|slower|the speed|speed)\b|"
                  r"\b(\d+(?:\.\d+)?) ?% (?:faster|slower|quicker)\b|\b(half (?:as fast|as quick|speed|the speed))\b|\b(double (?:speed|time|the speed))\b|"
                  r"\b(?:by |at |about |around |roughly |like )?(\d+(?:\.\d+)?) ?x\b", text)
    if m:
        if m.group(1):
            word = m.group(1)
            factor = 2.0 if word in ("twice", "two times", "2 times") else 3.0 if word in ("three times", "3 times") else _number(m.group(2))
        elif m.group(3):
            factor = 1 + float(m.group(3)) / 100
        elif m.group(4):
            factor, tempo = 2.0, "slower"
        elif m.group(5):
            factor, tempo = 2.0, "faster"
        else:
            factor = float(m.group(6))
        if factor <= 1:
            raise _fail(p.request.instruction, understood, f"a speed factor of {factor:g}",
                        "Say how much faster or slower as a factor above 1, e.g. 'twice as fast' or '1.5x slower'.")
        amount, amount_said = ast.ExactAmount(factor, "x"), m.group(0)
    elif re.search(r"\bslow motion\b", text):
        amount, amount_said = ast.NamedAmount("a_lot"), "slow motion"
    else:
        amount, _, amount_said = _extract_amount(text)
    phase = re.search(r"\b(wind ?up|windup|anticipation|prep|preparation|chamber|recoil|follow ?through|retraction|recovery)\b", text)
    named = next((_PARTS[w][0] for w in _words(text) if w in _PARTS and _PARTS[w][0] in _ACTION_EVENT), None)
    action = named or p.ctx.action
    crouch = re.search(r"\b(?:crouch|squat|dip)\b", text) if p.ctx.action == "jump" and when is None else None
    if crouch is not None:  # "the crouch drags, tighten it": the jump's crouch, from the start to the take-off
        timing, where = ast.FromTo(ast.Start(), p.moment("takeoff")), f"'{crouch.group(0)}': the crouch, from the start to the take-off"
    elif phase is not None and (when is None and action in _ACTION_EVENT
                              or when is not None and isinstance(when.timing, ast.At) and when.event is not None):
        event = when.event if when is not None else _ACTION_EVENT[action]
        moment = when.timing.moment if when is not None else p.moment(event)  # the movement before that moment, or after it
        if phase.group(1).startswith(("wind", "anti", "prep", "cham")):
            timing, where = ast.FromTo(ast.Start(), moment), f"'{phase.group(1)}': from the start to the {event}"
        else:
            timing, where = ast.FromTo(moment, ast.End()), f"'{phase.group(1)}': from the {event} to the end"
    elif when is not None:
        if isinstance(when.timing, ast.At) and when.event is not None and re.match(r"(?:after|from|since|once)\b", when.said):
            timing = ast.FromTo(when.timing.moment, ast.End())  # "everything after the right foot's last plant drags, tighten it up"
            where = f"'{when.said}': from then to the end"
        elif isinstance(when.timing, ast.At) and when.event == "land" and re.search(r"\blanding\b", when.said):
            timing = ast.FromTo(when.timing.moment, ast.End())  # "slow down the landing": the touchdown and what follows it
            where = f"'{when.said}': from the touchdown to the end"
        elif isinstance(when.timing, ast.At) and when.event is not None:
            timing = ast.FromTo(ast.Start(), when.timing.moment)
            where = f"'{when.said}': the lead-up, from the start to the {when.event}"
        else:
            timing = _as_range(when.timing, p)
            where = f"'{when.said}'"
    elif (both := _both_actions(text, p)) is not None:
        timing, where = both
    elif named is not None:
        timing = ast.FromTo(ast.Start(), p.moment(_ACTION_EVENT[named]))
        where = f"'{named} {tempo}': the {named} itself, from the start to its height"
    else:
        timing, where = ast.Throughout(), "no part of the motion was named: all of it"
    if isinstance(timing, ast.Throughout) and any(isinstance(old, ast.Speed) and old.tempo == tempo for _, old in p.edits):
        return True  # "the kick needs more snap, make it quicker": the retime a clause before wrote, said again
    new = ast.Speed(tempo, amount, timing)
    for k, (_, old) in enumerate(p.edits):  # "in slo-mo, roughly half speed": one retime, the exact amount if one is said
        if isinstance(old, ast.Speed) and old.timing == timing and old.tempo == tempo:
            if isinstance(amount, ast.ExactAmount):
                p.edits[k] = (f"'{said}': retime {where}, {_amount_words(amount, amount_said)}", new)
            return True
    p.add(f"'{said}': retime {where}, {_amount_words(amount, amount_said)}", new)
    return True


def _both_actions(text: str, p: _Program) -> tuple[ast.Timing, str] | None:
    """"slow down the punches", "the kicks": from a little before the first to a little after the last,
    one for each side (the punches: each wrist furthest from the body; the kicks: each ankle highest), in
    the order the motion's facts have them; None for words of one action or a motion without facts."""
    m = re.search(r"\b(punches|jabs|kicks)\b", text)
    facts = p.request.motion_facts
    if m is None or facts is None:
        return None
    joint, query = ("ankle", "highest") if m.group(1) == "kicks" else ("wrist", "furthest_from_body")
    order = sorted((getattr(facts.joint(f"{s}_{joint}"), query).frame, s) for s in SIDES)
    first, last = (p.moment(f"{'highest' if query == 'highest' else 'furthest'}_{s}_{joint}") for _, s in order)
    h = 0.15  # seconds either side: the wind-up into the first and the follow-through of the last
    return (ast.FromTo(ast.Shifted(first, 0, -h), ast.Shifted(last, 0, h)),
            f"'the {m.group(1)}': from just before the {order[0][1]} {joint}'s to just after the {order[1][1]} {joint}'s")


# ----- mirror


def _mirror(text: str, p: _Program, when: _When | None, understood: list[str]) -> bool:
    swap = re.search(r"\b(kick|punch|jab|step|lead|throw|do|perform|hit|deliver|land|strike)\w* (?:it |that |this |the (?:punch|kick|jab|move|strike) )?"
                     r"(?:with|off|on) (?:the |your |his |her )?(left|right|other) (leg|foot|arm|hand|fist)\b", text)
    if swap is not None and (p.instead or not re.search(r"\b(?:same|too|also|as well|both)\b", text)):
        kind = "leg" if swap.group(3) in ("leg", "foot") else "arm"
        c = p.ctx
        acting = c.kick_side if kind == "leg" else c.punch_side
        new = {"other": "left" if acting == "right" else "right"}.get(swap.group(2), swap.group(2))
        if new == acting:
            raise _fail(p.request.instruction, understood, f"the {new} {kind} already does it",
                        f"Say the other side: the {'left' if new == 'right' else 'right'} {kind}.")
        timing = _as_range(when.timing, p) if when is not None else ast.Throughout()
        p.add(f"'{swap.group(0)}': the whole motion mirrored, left for right, so the {new} {kind} does what the "
              f"{acting} one did (and the rest of the body follows, as it would)", ast.Mirror("body", timing))
        return True
    swapped = {s.limb for _, s in p.edits if isinstance(s, ast.Mirror)}
    if re.search(r"\b(?:left|right)(?: (?:arm|leg|hand|foot|one))? (?:does|do|doing|gets|takes|copies|mirrors) (?:the |his |her )?(?:left|right)\b", text) \
            and ({"left_arm", "right_arm"} <= swapped or {"left_leg", "right_leg"} <= swapped):
        return True  # "swap the arms around: left arm does the right's swing ...": what the swap already says
    swap = re.search(r"\bswap (?:the |his |her |your )?(arms|legs)(?: around| over| round)?\b", text)
    if swap is not None:  # "swap the arms around": each does the other's movement, mirrored
        kind = swap.group(1)[:-1]
        timing = _as_range(when.timing, p) if when is not None else ast.Throughout()
        p.add(f"'{swap.group(0)}': the left {kind} does the right {kind}'s movement, mirrored ...", ast.Mirror(f"left_{kind}", timing))
        p.add(f"... and the right {kind} the left {kind}'s", ast.Mirror(f"right_{kind}", timing))
        return True
    whole = re.search(r"\b(?:mirror|flip|reflect)\w* (?:the |this |it |everything)?(?:whole |entire )?(?:motion|thing|animation|clip|"
                      r"it|everything|move)?(?: left (?:to|for) right| to the other side| horizontally)?\b|"
                      r"\b(?:do|perform) (?:it|this|that|the whole thing) (?:on|with|to) the (?:other|opposite) side\b|"
                      r"^(?:mirror|flip|reflect)(?:ed)?$", text)  # "mirror the whole walk", its time cut off
    copy = re.search(r"\b(left|right) (arm|leg|hand|foot)s? (?:should |to |must )?(?:just )?(?:be )?(?:do|does|doing|copy|copies|copying|follow|follows|following|match|matches|"
                     r"matching|mirror|mirrors|mirroring|repeat|repeats)\w* (?:exactly )?(?:just )?(?:what(?:ever)? )?(?:the |his |her |your )?(left|right)(?: (?:arm|leg|hand|foot|one)\b| (?:does|do|did)\b|$)", text)
    onto = re.search(r"\b(?:copy|put|give|transfer)\w* (?:the |his |her |your )?(left|right) (arm|leg|hand|foot)s?(?: movement| motion| moves)? (?:onto|to|on|over to|for) "
                     r"(?:the |his |her |your )?(left|right)(?: (?:arm|leg|hand|foot|one|side)\b|(?! \w+\b(?<!\band)(?<!\btoo)(?<!\bat)(?<!\bin)(?<!\bfrom)(?<!\bduring)(?<!\bthroughout)))", text)
    onto_it = re.search(r"\b(?:copy|put|give|transfer)\w* (?:the |his |her |your )?(left|right) (arm|leg|hand|foot)s?(?: movement| motion| moves)? "
                        r"(?:over )?(?:onto|to|on|over to|across to|into) (?:it|that|that one|the other(?: one| side| arm| leg| hand| foot)?)$", text)
    if onto_it is not None:  # "the left arm looks off, copy the right arm over to it": the other one follows
        kind = "leg" if onto_it.group(2) in ("leg", "foot") else "arm"
        follower = "left" if onto_it.group(1) == "right" else "right"
        timing = _as_range(when.timing, p) if when is not None else ast.Throughout()
        p.add(f"'{onto_it.group(0)}': the {follower} {kind} does the {onto_it.group(1)} {kind}'s movement, mirrored",
              ast.Mirror(f"{follower}_{kind}", timing))
        return True
    # (follower, leader): "copy the right arm's movement onto the left arm", "the left arm copies the right arm"
    for m, follower, leader in ((onto, 3, 1), (copy, 1, 3)):
        if m is not None and m.group(follower) != m.group(leader):
            kind = "leg" if m.group(2) in ("leg", "foot") else "arm"
            timing = _as_range(when.timing, p) if when is not None else ast.Throughout()
            p.add(f"'{m.group(0)}': the {m.group(follower)} {kind} does the {m.group(leader)} {kind}'s movement, mirrored",
                  ast.Mirror(f"{m.group(follower)}_{kind}", timing))
            return True
    other_side = re.search(r"\b(?:same|that|the) (?:\w+ )?(?:kick|punch|jab|move|motion|thing)\b.*\b(?:other|opposite) (?:leg|arm|side|hand|foot)\b|"
                           r"^(?:can we |could we |let us |lets )?(?:have (?:him |her |them )?)?(?:have|do|try) (?:it|this|that) (?:off|on|from|with) the (?:other|opposite) (?:leg|arm|side|hand|foot)\b|"
                           r"\blefty\b|\bleft[- ](?:handed|footed)\b|\bright[- ](?:handed|footed)\b|\bsouthpaw\b|"
                           r"\b(?:left|right)[- ]?(?:leg|legged|foot|footed|arm|armed|hand|handed)(?: (?:spin|spinning|round|roundhouse|front|side|back|jump|jumping|high|low))? (?:kick|punch|jab)\b|"
                           r"\bswap (?:it|this|that|sides|it around)\b(?! (?:arms|legs))|"
                           r"\b(?:flip|mirror|switch) (?:it|this|that)\b.*\b(?:starts?|starting|steps?|stepping|leads?|leading) (?:off )?(?:on|with) the (?:other|opposite) (?:foot|leg|side|hand)\b", text)
    if other_side is None and not re.search(r"\b(?:too|also|as well|both)\b", text):  # "do the same kick with the left leg": the kick on
        # that side (both legs cannot kick at once; an arm can punch with the other, `mirror left_arm` below)
        other_side = re.search(r"\b(?:same|that|the) (?:same )?kick (?:with|on|off) (?:the |your |his |her )?(?:left|right) (?:leg|foot)\b", text)
    if other_side is not None:
        said = other_side.group(0)
        acting = p.ctx.kick_side if re.search(r"kick|foot|leg", said) else p.ctx.punch_side
        wanted = "left" if re.search(r"left|lefty|southpaw", said) else "right" if "right" in said else None
        if wanted is None or wanted != acting:
            timing = _as_range(when.timing, p) if when is not None else ast.Throughout()
            p.add(f"'{said}': the whole motion mirrored, left for right, so the other side does it", ast.Mirror("body", timing))
            return True
    reverse = re.search(r"\b(?:go|goes|going|travel\w*|mov\w+|head\w*|turn\w*|spin\w*|roll\w*) (?:the )?(?:other|opposite) (?:way|direction)\b", text)
    if reverse is not None and not re.search(r"\b(?:arm|arms|hand|hands|leg|legs|foot|feet|fist|fists|head)\b", text):
        timing = _as_range(when.timing, p) if when is not None else ast.Throughout()
        p.add(f"'{reverse.group(0)}': the whole motion mirrored, left for right, so it goes the other way", ast.Mirror("body", timing))
        return True
    if whole is not None and re.fullmatch(r"(?:(?:a|the|in|as a|like a) )?mirror(?:ed)?(?: image)?(?: of it)?", text.strip(" ,")) \
            and any(isinstance(s, ast.Mirror) for _, s in p.edits):
        return True  # "the left arm does what the right one does, mirror image": what the clause before says
    if whole is not None and not re.search(r"\b(?:arm|arms|hand|hands|leg|legs|foot|feet|fist|fists)\b", text):
        timing = _as_range(when.timing, p) if when is not None else ast.Throughout()
        p.add(f"'{whole.group(0)}': the whole motion mirrored, left for right, its path too", ast.Mirror("body", timing))
        return True
    sync = re.search(r"\b(?:swing|move|pump)\w* (?:both |your |the )?(?:arms|hands|legs) together\b|"
                     r"\b(?:synchroni[sz]e|sync|in sync|in unison|mirror|mirrored|symmetric|symmetrical|symmetrically|match|matching|"
                     r"double up|with both (?:arms|hands|fists|legs|feet))\b", text)
    also = re.search(r"\b(?:too(?! much| far| high| low| fast| slow| big| small| stiff| early| late)|as well|also|the same|same thing|likewise|copy)\b", text)
    if also and (not re.search(r"\b(?:arm|arms|hand|hands|fist|fists|leg|legs|foot|feet|side)\b", text)
                 or _DIRECTION_PATTERN.search(re.sub(r"\b(?:do|same|too|as well|also|copy)\b", "", text))):
        also = None
    if not sync and not also:
        return False
    c = p.ctx
    if re.search(r"\b(?:leg|legs|foot|feet|knee|knees)\b", text):
        kind = "leg"
    elif re.search(r"\b(?:arm|arms|hand|hands|elbow|elbows|fist|fists)\b", text):
        kind = "arm"
    else:
        kind = "leg" if c.action in ("kick", "walk") else "arm"
    acting = c.kick_side if kind == "leg" and not c.said_side else c.punch_side if kind == "arm" and not c.said_side else c.side
    said = re.findall(r"\b(left|right)\b", text)
    doer = re.search(r"\bwith (?:the |your )?(left|right) (?:arm|hand|fist|leg|foot)\b|\b(left|right) (?:arm|hand|fist|leg|foot) (?:too|as well|also)\b|"
                     r"\bmatch (?:the |your )?(left|right)\b", text)
    if doer is not None:
        follower = doer.group(1) or doer.group(2) or doer.group(3)
        why = f"the {follower} {kind} as said"
    elif said:
        follower = said[0]
        why = f"the {follower} {kind} as said"
    elif re.search(rf"\b(?:left|right) {kind}s? (?:copy|copies|mirror|mirrors|match|matches|follow|follows)\b", p.words):
        return True  # "i want them in sync - have the left arm copy the right": the other clause says which one follows
    else:  # "the other arm", "synchronise your arms": the limb that does not lead follows
        follower = "left" if acting == "right" else "right"
        why = f"the {follower} {kind}, the one that does not lead (the {acting} {kind} does the action)"
    limb = f"{follower}_{kind}"
    if when is None:
        timing, where = ast.Throughout(), "the whole motion"
    else:
        timing, where = _as_range(when.timing, p), f"'{when.said}'"
    p.add(f"'{(sync or also).group(0)}': {why} copies the mirrored movement of the opposite {kind}, over {where}",
          ast.Mirror(limb, timing))
    return True


# ----- fix


_FIX_WORDS = re.compile(
    r"\b(?:planted|plant|still|in place|steady|fixed|fix|freeze|freezes|frozen|pinned|pin|anchored|anchor|lock|locked|stuck|glued|glue|nailed|nail|cemented|rooted|"
    r"where (?:it is|they are)|on the (?:ground|floor) the whole|(?:flat )?on the (?:ground|floor) (?:until|till|up to|from|the whole)|"
    r"keep (?:it|them|that foot|(?:the |his |her |your )?(?:left |right )?(?:foot|feet|heel|heels)) (?:there|down|put)|keep (?:the |his |her )?(?:head|pelvis|hips|chest) (?:put|there)|stays? down|stays? (?:on the (?:ground|floor)|planted)|keep (?:\w+ ){1,4}flat on the (?:ground|floor)|stays? put|not (?:go|move|wander) anywhere|"
    r"do not (?:move|lift|slide|travel|budge|drift)|not (?:move|lift|slide|travel|budge|drift)|stop (?:moving|sliding|skating)|no (?:sliding|skating|hopping|slipping)|"
    r"(?:do not|never) let (?:\w+ ){1,4}(?:move|slide|lift|budge|drift|slip|skate|wander|creep|leave the (?:ground|floor))|(?:keep|kept) (?:\w+ ){1,3}stuck)\b")
_FOOT_SLIP = re.compile(r"\b(?:foot|feet|heel|heels|ankle|ankles) (?:\w+ )?(?:slides?|sliding|skates?|skating|slips?|slipping|drifts?|drifting|squirms?|squirming|wiggles?|wiggling|"
                        r"wanders?|wobbles?|moves? around|shuffles?|hops?|hopping|skids?|skidding|swims?|swimming)\b")


def _fix(text: str, p: _Program, when: _When | None, understood: list[str]) -> bool:
    m = _FIX_WORDS.search(text) or _FOOT_SLIP.search(text)
    if not m or re.search(r"\b(?:elbow|elbows|knee|knees|arm|arms|leg|legs)(?:'s| is| are| looks?| seems?| feels?)? (?:\w+ ){0,2}(?:too )?locked\b", text):
        return False  # "left elbow's a bit too locked": straight, not held in place
    if not any(w in _PARTS for w in _words(text)) and re.search(r"\b(?:it|them|that|there)\b", text):
        if when is not None and when.foot is not None:  # "once the left foot is down, keep it there"
            text = f"{text} {when.foot} foot"
        elif any(isinstance(s, ast.Fix) for _, s in p.edits):
            return True  # "his back foot slides around, pin it": the fix the clause before wrote
    joints, why_side = _effectors(text, p, default="ankle")
    if not joints:
        return False
    if when is None:
        timing, where = ast.Throughout(), "the whole motion (no time was said)"
    else:
        timing, where = _as_range(when.timing, p), f"'{when.said}'"
    held = _held_for(text, when.timing.moment) if when is not None and isinstance(when.timing, ast.At) else None
    if held is not None:  # "at the top for a third of a second": from that moment, for that long
        timing, where = ast.FromTo(when.timing.moment, held[0]), f"'{when.said}' {held[1]}"
    for j in joints:
        foot = next((f for f in p.ctx.feet if j == f"{f.side}_ankle"), None)
        landings = foot.landings if foot is not None else ()
        if timing == ast.FromTo(ast.NamedMoment("risen"), ast.End()) and landings:  # "once he's on his feet, keep them still":
            p.add(f"'{m.group(0)}': keep {j} where it is in the world from its last landing (frame {landings[-1]}) to the end; {why_side}",
                  ast.Fix(ast.Joint(j), ast.FromTo(ast.FrameAt(landings[-1]), ast.End())))  # from where each foot comes to rest
            continue
        p.edits = [(w, e) for w, e in p.edits if not (isinstance(e, ast.Fix) and e.joint == ast.Joint(j))]  # the later clause says when
        if (foot is not None and re.search(r"\bplanted on the floor\b", text)
                and (isinstance(timing, ast.Throughout) or isinstance(timing, ast.FromTo) and timing.start == ast.Start())
                and not any(a <= p.ctx.seconds(0.1) for a, _ in foot.planted)):  # "keep the right foot on the ground the whole time", and it starts in the air
            p.add(f"'{m.group(0)}': the {foot.side} foot is in the air at frame 0, so it cannot be kept where it is: put {j} on the "
                  f"ground over {where} instead; {why_side}", ast.Place(ast.Joint(j), "on", ast.Ground(), None, timing))
            continue
        if timing == ast.WhilePlanted(ast.Joint(j)) and foot is not None and len(foot.planted) > 1:
            # "lock it while it's down": every time it is down (`while F planted` is the first stretch; each later one
            # is the first after the frame before it starts)
            for k, (a, _) in enumerate(foot.planted):
                stretch = ast.WhilePlanted(ast.Joint(j), ast.After(ast.FrameAt(a - 1)) if k else None)
                p.add(f"'{m.group(0)}': keep {j} where it is in the world while it is down, stance {k + 1} of {len(foot.planted)} "
                      f"(from frame {a}); {why_side}", ast.Fix(ast.Joint(j), stretch))
            continue
        p.add(f"'{m.group(0)}': keep {j} where it is in the world over {where}; {why_side}", ast.Fix(ast.Joint(j), timing))
    return True  # (a "risen" the feet's own landings took the place of is left out with the unused lets: `_used_lets`)


def _held_for(text: str, moment: ast.Point) -> tuple[ast.Shifted, str] | None:
    """(`moment` shifted by the length the text says, the words) for "for about a third of a second",
    "for 10 frames"; None if it says none."""
    m = re.search(rf"\bfor (?:about |roughly |around |maybe |just )?(?:{_NUMBER} (seconds?|frames?)|(half a second|a third of a second|"
                  r"a quarter of a second)|a (second|moment|beat))\b", text)
    if m is None:
        return None
    if m.group(1) is None:
        return ast.Shifted(moment, 0, round(_SAID_SECONDS[m.group(3) or m.group(4)], 3)), m.group(0)
    n = _number(m.group(1))
    return (ast.Shifted(moment, 0, n) if m.group(2).startswith("second") else ast.Shifted(moment, max(1, round(n)))), m.group(0)


def _effectors(clause: str, p: _Program, *, default: str | None) -> tuple[list[str], str]:
    """The effector joints a clause names (hands, feet, head, pelvis), with the sides."""
    for word in _words(clause):
        if word in _PARTS:
            part, plural = _PARTS[word]
            if part in ("wrist", "ankle", "arm", "leg"):
                part = {"arm": "wrist", "leg": "ankle"}.get(part, part)
                sides, why = _sides_of(clause, part, plural, p.ctx)
                return [f"{s}_{part}" for s in sides], why
            if part in ("head", "pelvis"):
                return [part], ""
    if default is None:
        return [], ""
    sides, why = _sides_of(clause, default, re.search(r"\bfeet\b", clause) is not None, p.ctx)
    return [f"{s}_{default}" for s in sides], why


# ----- guard the face


def _guard(text: str, p: _Program, when: _When | None, understood: list[str]) -> bool:
    m = re.search(r"\b(?:guard|cover|protect|shield|block)(?:s|ing)? (?:your |the |his |her )?(?:face|head|chin)\b|\b(?:keep |get |put )?(?:your )?guard up\b|\b(?:(?:left|right|both) )?(?:hand|hands|fist|fists)(?: up)? (?:up )?(?:to|by|near|at|beside|next to|in front of) (?:your |the |his |her )?(?:face|chin)\b", text)
    if not m:
        return False
    rest = text if re.search(r"\b(?:hand|hands|fist|fists)\b", m.group(0)) else _cut(text, m.span())
    said = re.findall(r"\b(left|right)\b", rest)
    if said and not re.search(r"\bhands\b", rest):
        joints, why = [f"{said[0]}_wrist"], f"with the {said[0]} hand, as said"
    elif re.search(r"\b(?:other|one) hand\b", rest):
        other = "left" if p.ctx.side == "right" else "right"
        joints, why = [f"{other}_wrist"], f"with the {other} hand (the other one)"
    else:
        joints, why = ["left_wrist", "right_wrist"], "with both hands"
    amount, _, amount_said = _extract_amount(rest)
    if amount is None and re.search(r"\b(?:by|near|at|beside|next to|to) (?:your |the |his |her )?(?:face|chin)\b", m.group(0)):
        amount, amount_said = ast.NamedAmount("slightly"), f"'{m.group(0)}': close to it"
    if when is None:
        timing, where = ast.Throughout(), "the whole motion (no time was said)"
    else:
        timing, where = when.timing, f"'{when.said}'"
    for j in joints:
        p.add(f"'{m.group(0)}' {why}: the hand in front of the head, over {where}; clearance {_amount_words(amount, amount_said)}",
              ast.Place(ast.Joint(j), "in_front_of", ast.Joint("head"), amount, timing))
    return True


# ----- place one joint relative to another


_RELATIONS = [
    (r"\b(?:above|over the top of|over|on top of|higher than)\b", "above"),
    (r"\b(?:below|under|underneath|beneath|lower than)\b", "below"),
    (r"\b(?:in front of|ahead of|before)\b", "in_front_of"),
    (r"\b(?:behind|in back of)\b", "behind"),
    (r"\b(?:beside|next to|by the side of|alongside|at the side of|up by|by)\b", "beside"),
    (r"\b(?:towards|toward)\b", "towards"),
    (r"\b(?:away from)\b", "away_from"),
    (r"\b(?:onto|on|touching|touches|touch|against|to)\b", "on"),
]
_TARGETS = {
    "you": "spine3", "yourself": "spine3", "body": "spine3",
    "head": "head", "face": "head", "chin": "head", "ear": "head", "ears": "head", "cheek": "head", "forehead": "head", "neck": "neck", "chest": "spine3",
    "belly": "spine1", "back": "spine2", "stomach": "spine1", "waist": "pelvis", "pelvis": "pelvis", "hip": "hip",
    "hips": "hip", "knee": "knee", "knees": "knee", "shoulder": "shoulder", "shoulders": "shoulder",
    "elbow": "elbow", "foot": "foot", "feet": "foot", "toes": "foot", "toe": "foot", "ankle": "ankle",
    "ankles": "ankle", "hand": "wrist", "hands": "wrist", "wrist": "wrist", "ground": "ground", "floor": "ground",
}


def _overhead(text: str, p: _Program, when: _When | None, understood: list[str]) -> bool:
    """"throw both arms straight up", "fling the right arm up over his head": the shoulders flexed
    all the way (an arm goes over the head by its shoulder, not by its hand reaching a point)."""
    m = re.search(r"\b(?:(both|left|right) )?(arm|arms)\b(?: (?:straight|right|all the way) up| up (?:over|above) (?:your |his |her |the )?head| overhead| straight up overhead)\b", text)
    if m is None or not re.search(r"\b(?:throw|throws|fling|flings|shoot|shoots|raise|raises|put|puts|get|stick|sticks|thrust)\b", text):
        return False
    sides = SIDES if m.group(1) in (None, "both") and m.group(2) == "arms" else (m.group(1),) if m.group(1) in SIDES else (p.ctx.side,)
    timing, where = _default_moment(p, when)
    over = re.search(r"\b(?:over|above) (?:your |his |her |their |the )?head\b|\boverhead\b", text)
    for side in sides:
        p.add(f"'{m.group(0)}': the {side} arm up over the head, the shoulder flexed toward its limit, {where}",
              ast.Rotate(ast.Joint(f"{side}_shoulder"), ast.Direction("flex"), ast.NamedAmount("a_lot"), timing))
        if over is not None:  # "... straight up over her head": the hand ends above it, whatever the body's pose
            p.add(f"'{over.group(0)}': the {side} hand above the head, {where}",
                  ast.Place(ast.Joint(f"{side}_wrist"), "above", ast.Joint("head"), None, timing))
    return True


def _place(text: str, p: _Program, when: _When | None, understood: list[str]) -> bool:
    text = re.sub(r"\b(?:over ?head|over your head|above your head)\b", "above head", text)
    other = re.search(r"\b(foot|hand|knee|wrist|elbow)\b.*\b(?:behind|in front of|beside|next to|above|below|against) (?:the |your |his |her )?(?:left|right|other)$", text)
    if other is not None:  # "the left foot tucked behind the right": the right one, the heel for a foot
        text = f"{text} {'ankle' if other.group(1) == 'foot' else other.group(1)}"
    touch = re.search(r"\b(?:touch|slap|tap|hit|pat|scratch|rub)(?:es|s|ing)? (?:your |the )?(?:(?:top|back|side|front) of (?:your |his |her |their |the )?)?(?:(left|right) )?(\w+)"
                      r"(?: with (?:your |the |both |his |her )?(.+))?$", text)  # "scratch the top of his head with his right hand"
    if touch and touch.group(2) in _TARGETS:
        target_side, target_word = touch.group(1), touch.group(2)
        if touch.group(3) is not None:
            mover_text = touch.group(3)
        elif set(_words(text[: touch.start()])) & set(_PARTS):  # "have the right foot touch the floor"
            mover_text = text[: touch.start()]
        else:  # "touch your toes": with the hands, both where the target is a pair or the ground
            pair = target_side is None and target_word in ("toes", "feet", "knees", "ground", "floor", "head", "shoulders", "hips")
            mover_text = "both hands" if pair else "hand"
        relation, said_relation = "on", "touch"
    else:
        for pattern, relation in _RELATIONS:
            m = re.search(pattern + r" (?:your |the |my |his |her )?(?:(left|right|other) )?(\w+)\b", text)
            if m and m.group(2) in _TARGETS:
                if relation == "on" and m.group(0).startswith("to ") and m.group(2) not in ("chest", "head", "face", "knee", "knees", "ground", "floor", "chin"):
                    continue
                break
        else:
            return False
        mover_text = text[: m.start()]
        target_side, target_word = m.group(1), m.group(2)
        said_relation = m.group(0)
        if not any(w in _PARTS for w in _words(mover_text)):
            mover_text = text[m.end():]  # "with your hand above your head" ... mover after
    if re.search(r"\b(?:knee|knees)\b", mover_text) and _TARGETS[target_word] == "spine3":
        return False  # knee to chest: a hip and knee flexion
    target_phrase = said_relation if not touch else touch.group(0).split(" with ")[0]
    elsewhere = re.findall(r"\b(left|right)\b", text.replace(target_phrase, " "))
    if not re.search(r"\b(?:left|right|both)\b", mover_text) and len(set(elsewhere)) == 1:
        mover_text = f"{mover_text} {elsewhere[0]}"  # "hand on your hip as you walk, the left one"
    movers, why_side = _effectors(mover_text, p, default=None)
    if not movers:
        if re.search(r"\b(?:arm|arms)\b", text):
            movers, why_side = _effectors(text.replace("arm", "hand"), p, default=None)
        if not movers:
            return False
    target_name = _TARGETS[target_word]
    amount, _, amount_said = _extract_amount(text)
    if amount is None and relation == "behind" and target_name in ("head", "neck"):
        amount, amount_said = ast.NamedAmount("slightly"), "behind the head: just behind it"
    if amount is None and relation == "beside" and re.match(r"(?:up )?by\b", said_relation):
        amount, amount_said = ast.NamedAmount("slightly"), f"{said_relation}: close beside it"
    if relation == "on":
        amount = None
    if amount is None and said_relation.startswith("on top of"):
        amount, amount_said = ast.ExactAmount(5, "cm"), "on top of: just above"
    c = p.ctx
    default_event = _ACTION_EVENT.get(c.action or "")
    for mover in movers:
        side = mover.split("_")[0] if "_" in mover else c.side
        if target_name == "ground":
            target = ast.Ground()
        elif target_name in ("hip", "knee", "shoulder", "elbow", "foot", "ankle", "wrist"):
            if target_side in SIDES:
                tside = target_side
            elif target_side == "other" or target_name == "wrist":
                tside = "left" if side == "right" else "right"
            else:
                tside = side
            target = ast.Joint(f"{tside}_{target_name}")
        else:
            target = ast.Joint(target_name)
        if target == ast.Joint(mover):
            raise _fail(p.request.instruction, understood, f"placing {mover} relative to itself",
                        "Name another body part as the target, e.g. 'put your left hand on your right knee'.")
        if when is not None:
            timing, where = when.timing, f"'{when.said}'"
        elif default_event is not None:
            timing = ast.At(p.moment(default_event))
            where = f"no time was said: at the {'top of the jump' if default_event == 'top' else default_event}"
        else:
            timing, where = ast.Throughout(), "no time was said: the whole motion"
        p.add(f"'{said_relation}': {mover} {relation.replace('_', ' ')} {target.to_text()}, {where}"
              + (f"; {why_side}" if why_side else "") + (f"; clearance {_amount_words(amount, amount_said)}" if relation != "on" else ""),
              ast.Place(ast.Joint(mover), relation, target, amount, timing))
    return True


# ----- knee to chest, tuck


def _knee_to_chest(text: str, p: _Program, when: _When | None, understood: list[str]) -> bool:
    if re.search(r"\b(?:elbow|elbows|arm|arms|hand|hands|chin|head)\b", text):
        return False  # "tuck the elbows in": an arm's move
    m = re.search(r"\b(?:knee|knees|leg|legs)\b(?: up)?(?: (?:way |much |a lot |a bit |a little |even )?(?:more|further|higher|closer|tighter))?(?: up)? (?:to|towards|toward|into|up to) (?:your |the |his |her )?chest\b|\btuck(?:s|ed)?\b(?: (?:your |the )?(?:(?:left|right) )?(?:knee|knees|legs|leg))?( up)?", text)
    if not m:
        return False
    plural = bool(re.search(r"\b(?:knees|legs)\b", text)) or m.group(0).startswith("tuck") and not re.search(r"\b(?:knee|leg)\b", text)
    sides, why_side = _sides_of(text, "knee", plural, p.ctx)
    amount, _, amount_said = _extract_amount(text)
    if amount is None:
        amount, amount_said = ast.NamedAmount("a_lot"), "to the chest: all the way"
    timing, where = _default_moment(p, when)
    if isinstance(timing, ast.FromTo) and _is_landing(timing.end):
        timing = ast.FromTo(timing.start, ast.Shifted(timing.end, 0, -0.1))  # untucked by the touchdown: the feet land where the source plants them
        where += ", until 0.1 s before the touchdown"
    for s in sides:
        p.add(f"'{m.group(0)}': bring the {s} thigh up toward the chest ({why_side}), {where}; "
              f"{_amount_words(amount, amount_said)}", ast.Rotate(ast.Joint(f"{s}_hip"), ast.Direction("flex"), amount, timing))
        p.add(f"and fold the {s} knee so the shin comes along", ast.Rotate(ast.Joint(f"{s}_knee"), ast.Direction("flex"), amount, timing))
    return True


def _default_moment(p: _Program, when: _When | None, *, posture: bool = False) -> tuple[ast.Timing, str]:
    if when is not None:
        return when.timing, f"'{when.said}'"
    event = _ACTION_EVENT.get(p.ctx.action or "")
    if event is None or posture:
        return ast.Throughout(), "no time was said: the whole motion"
    return ast.At(p.moment(event)), f"no time was said: at the {'top of the jump' if event == 'top' else event}, the height of the motion"


# ----- a body part and a direction


def _directional(text: str, p: _Program, when: _When | None, understood: list[str], carry: dict | None = None) -> None:
    """Body parts and directions, clause by clause; `carry` keeps the part (and its side) a later
    clause's pronoun means ("raise your left hand ... and lower it")."""
    carry = {} if carry is None else carry
    clauses = [c.strip(" ,") for c in re.split(r"\s*(?:,|\band then\b|\bthen\b|\band also\b|\bwhile also\b|\band\b|\bplus\b)\s*", text)]
    clauses = [c for c in clauses if c]
    last_part: tuple[str, bool, str] | None = carry.get("part")
    last_direction: str | None = None
    made = 0
    for clause in clauses:
        amount, clause_wo_amount, amount_said = _extract_amount(clause)
        part_hit = next(((w, _PARTS[w]) for w in _words(clause_wo_amount) if w in _PARTS), None)
        direction_hit = _DIRECTION_PATTERN.search(_strip_part_words(clause_wo_amount))
        if part_hit is None and direction_hit is None:
            if all(w in _FILLER_WORDS for w in _words(clause)):
                continue
            unknown = [w for w in _words(clause) if w not in _FILLER_WORDS]
            raise _fail(p.request.instruction, understood, f"'{' '.join(unknown)}' (no body part or direction I know)", _HOW)
        if part_hit is not None:
            word, (part, plural) = part_hit
            said_side = re.findall(r"\b(left|right)\b", re.sub(r"\bto the (?:left|right)\b", "", clause_wo_amount))
            last_part = (part, plural, said_side[0] if said_side else "")
            carry["part"] = last_part
        elif last_part is not None:
            part, plural, side = last_part
            word = part
            if side and not re.search(r"\b(?:left|right)\b", clause_wo_amount):
                clause_wo_amount = f"{clause_wo_amount} {side}"  # "lower it": the side said before
        else:
            part, plural, word = _implied_part(clause_wo_amount, direction_hit.group(1), p)
        found = [d.group(1) for d in _DIRECTION_PATTERN.finditer(_strip_part_words(clause_wo_amount))]
        if len(found) > 1:  # "reach higher": the way to go, not the word for going
            found = [w for w in found if w not in ("reach", "longer", "harder", "extended", "lift", "raise", "tuck")] or found
        directions = [_DIRECTION_WORDS[w] for w in found]
        if not directions:
            if last_direction is None:
                raise _fail(p.request.instruction, understood, f"which way to move the {word} in '{clause}'",
                            "Say a direction: higher, lower, forward, back, out to the side, in, bend or straighten.")
            directions = [last_direction]
        last_direction = directions[0]
        understood.append(f"the {word}")
        _part_edit(p, part, plural, directions, clause_wo_amount, amount, amount_said, when, word, understood)
        made += 1
    if not made:
        raise _fail(p.request.instruction, understood, "what to change", _HOW)


def _strip_part_words(clause: str) -> str:
    # "back" names the torso in "arch your back" but a direction in "move your arm back"; body
    # words are removed before directions are read, except that one when it follows a limb.
    return re.sub(r"\b(?:your|my|the) back\b", " ", clause)


def _implied_part(clause: str, direction_word: str, p: _Program) -> tuple[str, bool, str]:
    """No body part named: "get lower" moves the body; "higher" alone the action's limb."""
    if re.search(r"\b(?:stand|sit|straighten) (?:up )?(?:straight|straighter|tall|taller|up)\b", clause):
        return "torso", False, "upper body"
    if re.search(r"\b(?:get|go|stay|be|crouch|squat|duck|sink|stand|deeper|body|sit|stance)\b", clause) or \
            _DIRECTION_WORDS[direction_word] in ("down",) and p.ctx.action in (None, "walk"):
        return "pelvis", False, "body"
    if _DIRECTION_WORDS[direction_word] in ("flex", "extend") and re.search(r"\b(?:lean|bend|bow|hunch|arch|forward|over)\b", clause):
        return "torso", False, "upper body"
    action = {"kick": "kick", "punch": "punch", "jump": "jump"}.get(p.ctx.action or "")
    if action is None:
        raise _fail(p.request.instruction, [], f"which body part to move {direction_word}",
                    "Name the body part, e.g. 'raise your left hand' or 'lift your right foot'.")
    return action, False, action


_ROTATION_FOR: dict[tuple[str, str], tuple[str, str]] = {
    # (part, direction) -> (joint, rotate direction); joint "" = the part's own sided joint
    ("arm", "up"): ("shoulder", "flex"), ("arm", "forward"): ("shoulder", "flex"),
    ("arm", "backward"): ("shoulder", "extend"), ("arm", "outward"): ("shoulder", "abduct"),
    ("arm", "inward"): ("shoulder", "adduct"), ("arm", "down"): ("shoulder", "adduct"),
    ("arm", "flex"): ("elbow", "flex"), ("arm", "extend"): ("elbow", "extend"),
    ("elbow", "flex"): ("elbow", "flex"), ("elbow", "extend"): ("elbow", "extend"),
    ("elbow", "up"): ("shoulder", "abduct"), ("elbow", "outward"): ("shoulder", "abduct"),
    ("elbow", "inward"): ("shoulder", "adduct"), ("elbow", "down"): ("shoulder", "adduct"),
    ("shoulder", "flex"): ("shoulder", "flex"), ("shoulder", "extend"): ("shoulder", "extend"),
    ("shoulder", "up"): ("collar", "abduct"), ("shoulder", "down"): ("collar", "adduct"), ("shoulder", "backward"): ("collar", "extend"),
    ("shoulder", "forward"): ("collar", "flex"), ("shoulder", "outward"): ("shoulder", "abduct"),
    ("leg", "outward"): ("hip", "abduct"), ("leg", "inward"): ("hip", "adduct"),
    ("leg", "forward"): ("hip", "flex"), ("leg", "backward"): ("hip", "extend"),
    ("leg", "flex"): ("knee", "flex"), ("leg", "extend"): ("knee", "extend"),
    ("knee", "up"): ("hip", "flex"), ("knee", "forward"): ("hip", "flex"), ("knee", "backward"): ("hip", "extend"),
    ("knee", "outward"): ("hip", "abduct"), ("knee", "inward"): ("hip", "adduct"), ("knee", "down"): ("hip", "extend"),
    ("knee", "flex"): ("knee", "flex"), ("knee", "extend"): ("knee", "extend"),
    ("hip", "flex"): ("hip", "flex"), ("hip", "extend"): ("hip", "extend"), ("hip", "up"): ("hip", "flex"),
    ("hip", "outward"): ("hip", "abduct"), ("hip", "inward"): ("hip", "adduct"),
    ("ankle", "flex"): ("ankle", "flex"), ("ankle", "extend"): ("ankle", "extend"),
    ("wrist", "flex"): ("wrist", "flex"), ("wrist", "extend"): ("wrist", "extend"),
    ("neck", "flex"): ("neck", "flex"), ("neck", "extend"): ("neck", "extend"),
    ("neck", "up"): ("neck", "extend"), ("neck", "down"): ("neck", "flex"),
    ("neck", "forward"): ("neck", "flex"), ("neck", "backward"): ("neck", "extend"),
    ("head", "flex"): ("neck", "flex"), ("head", "extend"): ("neck", "extend"),
    ("torso", "flex"): ("spine1", "flex"), ("torso", "extend"): ("spine1", "extend"),
    ("torso", "forward"): ("spine1", "flex"), ("torso", "backward"): ("spine1", "extend"),
    ("torso", "up"): ("spine1", "extend"), ("torso", "down"): ("spine1", "flex"),
    ("chest", "up"): ("spine3", "extend"), ("chest", "outward"): ("spine3", "extend"),
    ("chest", "forward"): ("spine3", "extend"), ("chest", "extend"): ("spine3", "extend"),
    ("chest", "flex"): ("spine3", "flex"), ("chest", "down"): ("spine3", "flex"),
    ("chest", "backward"): ("spine3", "flex"),
}
_TRANSLATED = {"wrist": "wrist", "ankle": "ankle", "leg": "ankle", "head": "head", "pelvis": "pelvis", "arm": "wrist",
               "kick": "ankle", "punch": "wrist", "jump": "pelvis"}
_TRANSLATE_DIRS = {"up", "down", "forward", "backward", "left", "right", "outward", "inward"}
_POSTURE = {"pelvis", "torso", "chest", "neck", "head"}


def _part_edit(p: _Program, part: str, plural: bool, directions: list[str], clause: str,
               amount, amount_said: str, when: _When | None, word: str, understood: list[str]) -> None:
    c = p.ctx
    if part in ("arm", "elbow") and "up" in directions and "outward" in directions:
        directions = ["outward"]  # "arms up and out to the side": raise them sideways
    if part == "head" and re.search(r"\blook\b", clause):
        part = "neck"
    spatial = [d for d in directions if d in _TRANSLATE_DIRS]
    if spatial and (part in ("kick", "punch", "jump", "arm", "leg", "wrist", "ankle", "pelvis")):
        directions = spatial  # "stretch your arms out to the side": where to, not how
    direction = directions[0]
    if part in ("kick", "punch", "jump"):
        said = re.findall(r"\b(left|right)\b", re.sub(r"\bto the (?:left|right)\b", "", clause))
        side = said[0] if said else c.kick_side if part == "kick" else c.punch_side
        joint = {"kick": f"{side}_ankle", "punch": f"{side}_wrist", "jump": "pelvis"}[part]
        event = _ACTION_EVENT[part]
        if direction in ("extend", "flex") and part != "jump":  # "lock out the punching arm": its elbow
            hinge = f"{side}_{'knee' if part == 'kick' else 'elbow'}"
            timing = when.timing if when is not None else ast.At(p.moment(event))
            level = amount if amount is not None else ast.NamedAmount("a_lot") if re.search(r"\b(?:fully|lock|all the way|completely)\b", clause) else None
            p.add(f"'{word} {direction}': the {hinge.replace('_', ' ')} ({direction}) at the {part}; {_amount_words(level, amount_said)}",
                  ast.Rotate(ast.Joint(hinge), ast.Direction(direction), _rotate_amount(level), timing))
            return
        if direction not in _TRANSLATE_DIRS:
            raise _fail(p.request.instruction, understood, f"'{direction}' for the {part}",
                        f"Say how the {part} should change: higher, lower, further, wider.")
        if when is None:
            timing, where = ast.At(p.moment(event)), f"at the {'top of the jump' if part == 'jump' else part}"
        else:
            timing, where = when.timing, f"'{when.said}'"
        p.add(f"'{word} {_direction_said(direction)}': move the {joint.replace('_', ' ')} "
              f"({'the leg that kicks' if part == 'kick' else 'the hand that punches' if part == 'punch' else 'the whole body'}) "
              f"{direction} {where}, {_amount_words(amount, amount_said)}",
              ast.Translate(ast.Joint(joint), ast.Direction(direction), amount, timing))
        return
    sides, why_side = _sides_of(clause, part, plural, c)
    posture = (part in _POSTURE and not (part == "head" and direction in _TRANSLATE_DIRS)) or bool(re.search(r"\btuck", clause))
    if re.search(r"\bstraighten", clause) and amount is None and part in ("leg", "knee", "arm", "elbow"):
        amount, amount_said = ast.NamedAmount("a_lot"), "straighten: all but straight"
    if re.search(r"\bshrug", clause) and amount is None:
        amount, amount_said = ast.ExactAmount(35.0, "deg"), "a shrug: the collars turn the shoulders well up"
    timing, where = _default_moment(p, when, posture=posture)
    rotation = _ROTATION_FOR.get((part, direction))
    if part in _TRANSLATED and direction in _TRANSLATE_DIRS and not (part == "leg" and direction in ("outward", "inward", "forward", "backward")) \
            and not (part == "arm" and direction not in ("up", "down", "forward")):  # an arm out or back: the shoulder swings
        base = _TRANSLATED[part]
        for s in sides:
            joint = f"{s}_{base}" if base in _SIDED or base in ("wrist", "ankle") else base
            p.add(f"'{word}' {_direction_said(direction)}: move the {joint.replace('_', ' ')} {direction} "
                  f"by inverse kinematics{'; ' + why_side if why_side else ''}; {where}; {_amount_words(amount, amount_said)}",
                  ast.Translate(ast.Joint(joint), ast.Direction(direction), _translate_amount(amount), timing))
        return
    if rotation is None:
        raise _fail(p.request.instruction, understood, f"moving the {word} '{direction}'",
                    f"The {word} can go: " + ", ".join(sorted({d for (pt, d) in _ROTATION_FOR if pt == part} | (_TRANSLATE_DIRS if part in _TRANSLATED else set()))) + ".")
    joint_base, rot = rotation
    for s in sides:
        joint = f"{s}_{joint_base}" if s else joint_base
        if rot not in ROTATABLE.get(joint, ()):
            raise _fail(p.request.instruction, understood, f"rotating {joint} {rot}",
                        f"{joint} rotates: {', '.join(ROTATABLE.get(joint, ()))}.")
        p.add(f"'{word}' {_direction_said(direction)}: rotate the {joint.replace('_', ' ')} ({rot}) toward its limit"
              f"{'; ' + why_side if why_side else ''}; {where}; {_amount_words(amount, amount_said)}",
              ast.Rotate(ast.Joint(joint), ast.Direction(rot), _rotate_amount(amount), timing))


def _translate_amount(amount):
    if isinstance(amount, ast.ExactAmount) and amount.unit != "cm":
        raise TranslationError(f"a move is measured in centimetres, not '{amount.to_text()}': say e.g. 'by 10 cm'")
    return amount


def _rotate_amount(amount):
    if isinstance(amount, ast.ExactAmount) and amount.unit != "deg":
        raise TranslationError(f"a rotation is measured in degrees, not '{amount.to_text()}': say e.g. 'by 30 degrees'")
    return amount


def _direction_said(direction: str) -> str:
    return {"up": "higher", "down": "lower", "forward": "forward", "backward": "back",
            "outward": "out to the side", "inward": "in", "flex": "bent", "extend": "straightened",
            "left": "to the left", "right": "to the right", "abduct": "out", "adduct": "in"}.get(direction, direction)


# ----- looking and turning, in the character's frame


def _look(text: str, p: _Program, when: _When | None, understood: list[str]) -> bool:
    """"look over your left shoulder", "eyes left", "chin up", "look down at your feet", "twist the
    upper body to the left": `turn` of the head, neck or spine toward the character's own side."""
    if re.search(r"\b(?:bob|bobs|bobbing|bounce|bouncing|bouncy)\b", text):
        return False  # "keep the head level, no bobbing": the size of a movement
    tip = re.search(r"\b(?:tip|tilt|throw|drop|nod)\w* (?:your |the )?(?:head|chin) (back|backward|backwards|forward|down|up)\b|"
                    r"\b(tuck)\w* (?:in )?(?:your |the |his |her )?chin\b", text)
    if tip is not None:
        direction = "up" if tip.group(1) in ("back", "backward", "backwards", "up") else "down"
        amount, _, amount_said = _extract_amount(text)
        timing, where = _default_moment(p, when, posture=True)
        p.add(f"'{tip.group(0)}': tip the head {direction} about its own left-right axis, {where}; "
              f"{_amount_words(amount, amount_said)}", ast.Turn(ast.Joint("head"), ast.Direction(direction), amount, timing))
        return True
    if re.search(r"\b(?:tilt|cock)\w* (?:your |the )?head\b", text):
        raise _fail(p.request.instruction, understood, "a sideways tilt of the head",
                    "MEO turns the head left or right (about the vertical) and up or down: say 'turn your head to the left' "
                    "or 'look up'.")
    if re.search(r"\b(?:look|looks|looking|glance|glances|glancing|peek|peeks|check|checks)\b(?: \w+){0,3} over (?:your |the |his |her |their )?shoulder\b", text):
        raise _fail(p.request.instruction, understood, "which shoulder to look over",
                    "Say the side: 'look over your left shoulder' or 'look over your right shoulder'.")
    head = re.search(r"\b(?:look|looks|looking|glance|glances|glanced|glancing|gaze|eyes|head|chin|face)\b", text)
    others = re.sub(r"\bover (?:your |the |his |her |their )?(?:left |right )?shoulder\b|\bat (?:your |the )?feet\b", "", text)
    if head is not None and head.group(0) in ("head", "chin", "face") and re.search(
            r"\b(?:hand|hands|arm|arms|fist|fists|wrist|wrists|elbow|elbows|foot|feet|leg|legs|knee|knees|hip|hips|"
            r"shoulder|shoulders|ankle|ankles|toe|toes)\b", others):
        head = None  # "your hand above your head": the head is where, not what, moves
    torso = re.search(r"\b(?:twist|turn|rotate|swivel)\w* (?:your |the |his |her )?(?:upper body|torso|chest|shoulders|trunk|upper half)\b|"
                      r"\bopen\w* (?:up )?(?:the |your |his |her )?(?:upper body|torso|chest|shoulders|trunk)(?: up)? (?:to|toward|towards) (?:the )?(?:left|right)\b|"
                      r"\b(?:upper body|torso|chest|trunk|shoulders) (?:twisted|turned)\b", text)
    if head is None and torso is None:
        return False
    side = re.findall(r"\b(left|right)\b", text)
    vertical = re.search(r"\b(up|upward|upwards|down|downward|downwards|at (?:your |the )?feet|at the (?:floor|ground)|at the sky)\b", text)
    over = re.search(r"\bover (?:your |the |his |her |their )?(left|right) shoulder\b|\bbehind (?:you|him|her)\b", text)
    amount, _, amount_said = _extract_amount(text)
    if torso is not None:
        if not side:
            return False
        s = side[0]
        timing, where = _default_moment(p, when, posture=True)
        if isinstance(amount, ast.ExactAmount) and amount.unit == "deg":  # "30 degrees": the chest's turn, shared by the two joints
            amount = ast.ExactAmount(amount.value / 2, "deg")
        for j in ("spine2", "spine3"):
            p.add(f"'{torso.group(0)}' to the {s}: turn {j} toward the character's own {s} (half the turn each), {where}",
                  ast.Turn(ast.Joint(j), ast.Direction(s), amount, timing))
        return True
    if over is not None or (side and not vertical):
        s = (over.group(1) if over is not None and over.group(1) else side[0] if side else None)
        if s is None:
            return False
        if re.search(r"\b(?:tilt|lean|cock)\b", text):
            return False  # a tilt of the head is not a turn
        timing, where = _default_moment(p, when, posture=True)
        if over is not None:
            p.add(f"'{over.group(0)}': the head turns far toward the character's {s} ... {where}",
                  ast.Turn(ast.Joint("neck"), ast.Direction(s), amount, timing))
            p.add("... the head itself turns the rest of the way", ast.Turn(ast.Joint("head"), ast.Direction(s), amount, timing))
            if not re.search(r"\bglanc\w*\b", text):  # a glance is the head's alone
                p.add("... and the chest turns a little with it", ast.Turn(ast.Joint("spine3"), ast.Direction(s), ast.NamedAmount("slightly"), timing))
        else:
            p.add(f"'{head.group(0)} {s}': turn the head toward the character's own {s} (about the vertical), {where}; "
                  f"{_amount_words(amount, amount_said)}", ast.Turn(ast.Joint("head"), ast.Direction(s), amount, timing))
        return True
    if vertical is None:
        return False
    word = vertical.group(1)
    direction = "up" if word.startswith("up") or "sky" in word else "down"
    if head.group(0) not in ("look", "looks", "looking", "glance", "glances", "glanced", "glancing", "gaze", "eyes", "head", "chin"):
        return False
    if re.search(r"\b(?:hand|hands|arm|arms|foot|leg|knee|hip|hips|wrist|elbow|shoulder)\b", re.sub(r"\bat (?:your |the )?feet\b", "", text)):
        return False  # "put your hands up by your face": not the head's
    far = re.search(r"\bat (?:your |the )?feet\b|\bat the (?:floor|ground)\b", word)
    if amount is None and far:
        amount, amount_said = ast.NamedAmount("a_lot"), "at the feet: far down"
    if amount is None and head.group(0) == "chin":
        amount, amount_said = ast.NamedAmount("slightly"), "the chin: a small tilt"
    timing, where = _default_moment(p, when, posture=True)
    p.add(f"'{head.group(0)} ... {word}': tip the head {direction} about the character's left-right axis, {where}; "
          f"{_amount_words(amount, amount_said)}", ast.Turn(ast.Joint("head"), ast.Direction(direction), amount, timing))
    if amount == ast.NamedAmount("a_lot"):
        p.add("and the neck comes along a little", ast.Turn(ast.Joint("neck"), ast.Direction(direction), ast.NamedAmount("slightly"), timing))
    return True


# ----- posture: leaning, hunching, standing tall


def _lean(text: str, p: _Program, when: _When | None, understood: list[str]) -> bool:
    m = re.search(r"\b(?:lean|leans|leaning|lean in|hunch\w*|slouch\w*|stoop\w*|attack it|bend (?:forward|over)|sit (?:back|into it)|(?:tilt|tip)\w* (?:him |her |them |the body |the torso |your body |the upper body |his upper body |her upper body )?over|"
                  r"stand (?:up )?(?:tall|taller|straight|straighter|up straight)|upright|chest out|proud)\b", text)
    if m is None or re.search(r"\b(?:hand|hands|arm|arms|leg|legs|foot|feet|knee|knees|head)\b", text):
        return False
    said = m.group(0)
    amount, _, amount_said = _extract_amount(text)
    if re.search(r"\b(?:stand|upright|chest out|proud)\b", said):
        direction = "backward"
        amount = amount or ast.NamedAmount("slightly")
        amount_said = amount_said or "standing tall: a small lean back from the hips up"
        timing, where = _default_moment(p, when, posture=True)
        if not re.search(r"\b(?:hunch\w*|slouch\w*|stoop\w*|slump\w*)\b", p.words):  # out of a hunch: the back alone
            p.add(f"'{said}': the knees straighten a little, so the body rises over the planted feet, {where}",
                  ast.Rotate(ast.Group("knees"), ast.Direction("extend"), ast.NamedAmount("slightly"), timing))
    elif re.search(r"\b(?:back|backward|backwards|away)\b", text):
        direction = "backward"
    elif side := re.findall(r"\b(left|right)\b", text):
        direction = side[0]
    else:
        direction = "forward"  # lean in, into the run, hunch, slouch, attack it
        if amount is None and re.search(r"\b(?:hunch\w*|slouch\w*|stoop\w*|bend) (?:right |way |all the way )?over\b|\bdoubled? over\b", text):
            amount, amount_said = ast.NamedAmount("a_lot"), f"'{said} over': folded well forward"
    timing, where = _default_moment(p, when, posture=True)
    p.add(f"'{said}': tilt the upper body {direction} in the character's frame (spine1-3 sharing it), {where}; "
          f"{_amount_words(amount, amount_said)}", ast.Lean(ast.Direction(direction), amount, timing))
    return True


# ----- the size of a movement, and the distance travelled


_SHRINK = {"slightly": 0.8, None: 0.6, "moderate": 0.6, "a_lot": 0.4}
"""Factors of a smaller movement, by the words' amount (a larger one writes the named amount)."""


_FACTOR = re.compile(r"\b(?:(twice|double|two times|2 times|three times|triple|3 times)|(half|halve|halved)|a (third|quarter) (less|more)|"
                     r"(\d+(?:\.\d+)?) ?(?:x|times)|(\d+(?:\.\d+)?) ?% (more|less|bigger|smaller|longer|shorter|further|farther)|"
                     r"by (?:like |about |around |roughly |maybe |say )?(?:a|one) (third|quarter))\b")
"""A size said as a factor: "double it", "twice the distance", "to half", "a third less", "1.5x", "20% more"."""


def _factor(text: str) -> tuple[float, str] | None:
    m = _FACTOR.search(text)
    if m is None:
        return None
    if m.group(1):
        value = 3.0 if m.group(1) in ("three times", "triple", "3 times") else 2.0
    elif m.group(2):
        value = 0.5
    elif m.group(3):
        part = 1 / 3 if m.group(3) == "third" else 0.25
        value = 1 + part if m.group(4) == "more" else 1 - part
    elif m.group(5):
        value = float(m.group(5))
    elif m.group(8):  # "cut it down by a third", "lengthen them by a quarter"
        part = 1 / 3 if m.group(8) == "third" else 0.25
        value = 1 - part if re.search(r"\b(?:cut|trim|reduce|shorten|shrink|less|shorter|smaller|down|lower|slower)\w*\b", text) else 1 + part
    else:
        value = 1 + float(m.group(6)) / 100 * (1 if m.group(7) in ("more", "bigger", "longer", "further", "farther") else -1)
    return round(value, 2), m.group(0)


def _scale_amount(amount, bigger: bool, said: str, factor: tuple[float, str] | None = None):
    """The `scale` amount: the `factor` said (`_factor`), else the amount's words, a smaller
    movement's as a factor under 1 (`_SHRINK`)."""
    if factor is not None:
        return ast.ExactAmount(factor[0], "x"), f"'{factor[1]}': {factor[0]:g}x"
    if isinstance(amount, ast.ExactAmount):
        return amount, said
    level = amount.level if isinstance(amount, ast.NamedAmount) else None
    if bigger:
        return amount, said
    return ast.ExactAmount(_SHRINK[level], "x"), f"{said or 'smaller'}: {_SHRINK[level]:g}x"


def _size(text: str, p: _Program, when: _When | None, understood: list[str]) -> bool:
    """"bigger arm swing", "more bounce", "more energy", "calmer", "exaggerate the wind-up": `scale`
    of a movement about its own smooth path."""
    steady = re.search(r"\b(?:no|not|don't|do not|without|stop|less|level|steady|steadier|still)\b[^,]*\b(?:bob|bobs|bobbing|bounce|bouncing)\b|"
                       r"\b(?:bob|bobs|bobbing|bounce|bouncing|bounces)\b[^,]*\b(?:less|so much|too much|a lot)\b|\b(?:head|body) level\b", text)
    if steady is not None:
        amount, _, amount_said = _extract_amount(text)
        amount, amount_said = _scale_amount(amount if amount is not None else ast.NamedAmount("a_lot"), False,
                                            amount_said or "no bobbing")
        timing, where = (_as_range(when.timing, p), f"'{when.said}'") if when is not None else (ast.Throughout(), "the whole motion")
        p.add(f"'{steady.group(0)}': the pelvis's bounce, which the head rides on, smaller, over {where}; "
              f"{_amount_words(amount, amount_said)}", ast.Scale(ast.Joint("pelvis"), amount, timing))
        return True
    less = bool(re.search(r"\b(?:less|smaller|tone (?:it |that |(?:the |his |her )?(?:left |right )?\w+ )?down|tone down|reduce|subtler|calmer|calm|gentler|busy|halve|"
                         r"softer|relaxed|more relaxed|subdued|lazier|lazy|tired|too much|smoother|quieter|"
                         r"less aggressive|not so|dial (?:it |that )?(?:back|down))\b", text))
    more = bool(re.search(r"\b(?:more|bigger|larger|wider|exaggerat\w*|pump|amplify|stronger|harder|livelier|lively|sell|"
                         r"energetic|dynamic|vigorous|bouncier|springier|punchier|over the top)\b", text))
    overall = re.search(r"\b(?:dial (?:it |that |this )?(?:back|down)|tone (?:it |this )?down|way too much|too much|overdone|over the top|"
                        r"(?:really )?go for it|double it|twice as big|half as big)\b", text)
    factor = _factor(text)
    if overall is not None or (factor is not None and not _DIRECTION_PATTERN.search(text)):
        more = more or bool(re.search(r"\bgo for it\b", text)) or (factor is not None and factor[0] > 1)
        less = less or (factor is not None and factor[0] < 1)
    swing = re.search(r"\b(?:arm ?swings?|swing of the arms|swing (?:your |the )?arms|arms swing|pump (?:your |the |those |his |her |both |(?:his |her )?both )?arms|arms? pump\w*|"
                      r"arm movements?|(?:movements?|motions?|gestures?) (?:with|of) (?:the |your )?arms|arms\b.* their (?:movements?|motions?|swings?)|"
                      r"(?:left|right) arm\b.*\bswing|arms\b.*\b(?:less|more|smaller|bigger) swing)\b", text)
    if swing is None and not _DIRECTION_PATTERN.search(text):  # "swing the left arm a lot more": its swing
        swing = re.search(r"\bswing (?:the |your |his |her )?(?:left|right) arm\b", text)
    if swing is None and (overall is not None or factor is not None) and not _DIRECTION_PATTERN.search(text):
        swing = re.search(r"\b(?:with|of|in) (?:the |his |her |your )?arms\b", text)
    if swing is None:  # "make the arms go bigger", "tone the arms down"
        swing = re.search(r"\b(?:the |his |her |your )?arms (?:go |look |get |move )?(?:bigger|larger|wider|smaller)\b|\b(?:tone|calm|quiet|settle|tame)\w* (?:down )?(?:both of )?(?:the |his |her |your )?arms\b|"
                          r"\barms (?:are |is )?(?:way |so |a bit |much )?too (?:busy|much|big|wild|active)\b", text)
    moves = re.search(r"\b(?:pump|swing|work)\w* (?:the |his |her )?legs\b|\btone (?:the |his |her )?(?:left |right )?(?:legs|feet|arm|leg|hands)(?: \w+)? down\b|\b(?:arm|arms|leg|legs|feet|hands) move (?:way |a lot |a bit |a little |much )?(?:less|more)\b|\b(?:bigger|larger|smaller|more|less) (?:moves|movements|motions)\b|\b(?:moves|movements|motions) (?:go |look |get )?(?:bigger|larger|smaller)\b|"
                      r"\b(?:kick|punch|leg|arm) (?:go |goes |look |looks |get |gets )?(?:bigger|larger|smaller)\b|"  # "make the kick bigger"
                      r"\b(?:bigger|larger|smaller|wider|more|less) (?:(?:left|right) )?(?:leg|legs|arm) (?:swings?|movements?|motions?)\b", text)  # "bigger right leg swing"
    bounce = re.search(r"\b(?:bounce|bouncy|bouncier|bob|bobbing|spring|springy|springier)\b", text)
    energy = re.search(r"\b(?:energy|energetic|lively|livelier|dynamic|vigorous|aggressive|intense|intensity|calm|calmer|oomph|juice|pizzazz|"
                       r"sell (?:it|the \w+)|busy|"
                       r"relaxed|gentler|subdued|lazier|lazy|tired|punchier|wind ?up|windup|anticipation|exaggerat\w*)\b", text)
    if not (swing or bounce or energy or overall or moves) or not (less or more or (energy and re.search(r"\b(?:calm|calmer|relaxed|gentler|subdued|lazier|lazy|tired|energetic|lively|livelier|dynamic|vigorous|punchier)\b", text))):
        return False
    bigger = not less
    amount, _, amount_said = _extract_amount(re.sub(r"\b(?:too much|so much|it is too much)\b", "", text))
    if amount is None and re.search(r"\bexaggerat", text):
        amount, amount_said = ast.NamedAmount("a_lot"), "exaggerate: twice the size"
    amount, amount_said = _scale_amount(amount, bigger, amount_said, factor)
    last = p.edits[-1][1] if p.edits else None
    if isinstance(last, ast.Scale) and not (swing or bounce or energy or moves) and re.search(r"\b(?:it|that|this)\b", text):
        # "too much hip bounce on the landing, dial it back by about half": how much, of the clause before
        why = p.edits[-1][0].split("; ")[0]
        p.edits[-1] = (f"{why}; {_amount_words(amount, amount_said)} (said in '{text.strip(' ,')}'); planted feet stay planted",
                       dataclasses.replace(last, amount=amount))
        return True
    sides = set(re.findall(r"\b(left|right) (?:arm|hand)s?\b", text))
    if swing and len(sides) == 1 and not re.search(r"\bboth\b", text):  # "the right arm pump needs to be way bigger"
        side = sides.pop()
        part, what = ast.BodyPart(f"{side}_arm"), f"the {side} arm's swing"
    elif swing:
        part, what = ast.Group("arms"), "the arms' swing"
    elif bounce:
        part, what = ast.Joint("pelvis"), "the pelvis's bounce"
    else:
        action = next((_PARTS[w][0] for w in _words(text) if w in _PARTS and _PARTS[w][0] in ("kick", "punch")), None)
        c = p.ctx
        if action == "kick" or (action is None and c.action == "kick" and re.search(r"\bkick", text)):
            part, what = ast.BodyPart(f"{c.kick_side}_leg"), f"the kick (the {c.kick_side} leg)"
        elif action == "punch" and bigger:
            part, what = ast.BodyPart(f"{c.punch_side}_arm"), f"the punch (the {c.punch_side} arm)"
        elif action in ("kick", "punch"):  # a calmer kick or punch: it reaches less far, at its height
            joint = f"{c.kick_side}_ankle" if action == "kick" else f"{c.punch_side}_wrist"
            direction = "down" if action == "kick" else "backward"
            when_at = when.timing if when is not None and isinstance(when.timing, ast.At) else ast.At(p.moment(action))
            p.add(f"a calmer {action}: the {joint.replace('_', ' ')} reaches less far at the {action}'s height; "
                  f"{_amount_words(None, '')}", ast.Translate(ast.Joint(joint), ast.Direction(direction), None, when_at))
            return True
        elif re.search(r"\bfootwork\b|\blegs\b|(?<!left )(?<!right )\bleg (?:swings?|movements?|motions?)\b", text):
            part, what = ast.Group("legs"), "the legs' movement"
        elif re.search(r"\barms\b", text):  # "arms are flailing all over the place, rein them in"
            part, what = ast.Group("arms"), "the arms' movement"
        elif (limb := re.search(r"\b(left|right) (arm|hand|leg|foot)\b", text)) is not None:  # "the left arm is flailing, tone it down"
            kind = "arm" if limb.group(2) in ("arm", "hand") else "leg"
            part, what = ast.BodyPart(f"{limb.group(1)}_{kind}"), f"the {limb.group(1)} {kind}'s movement"
        else:
            part, what = ast.BodyPart("body"), "the whole body's movement"
    if when is not None:
        timing, where = _as_range(when.timing, p), f"'{when.said}'"
    elif re.search(r"\b(?:wind ?up|windup|anticipation|preparation|chamber)\b", text) and p.ctx.action in ("kick", "punch", "jump"):
        event = _ACTION_EVENT[p.ctx.action]
        timing, where = ast.FromTo(ast.Start(), p.moment(event)), f"the wind-up: from the start to the {event}"
    else:
        timing, where = ast.Throughout(), "the whole motion"
    p.add(f"{'larger' if bigger else 'smaller'}: {what} about its own smooth path, over {where}; "
          f"{_amount_words(amount, amount_said)}; planted feet stay planted", ast.Scale(part, amount, timing))
    return True


def _percent(before: str, part: float) -> str:
    """A bare percentage as a factor, read with the words before it in its clause: "tone it down
    like 30%" is 0.7x, "turn it up 20%" 1.2x, "scale it to 70%" (or no word of a way) 0.7x."""
    before = re.split(r"[,.;]", before)[-1]
    if re.search(r"\b(?:to|at)(?: (?:like|about|around|roughly|maybe|~))? $", before):
        return f"{part:g}x"
    if re.search(r"\b(?:down|less|reduce\w*|cut|trim\w*|smaller|shrink\w*|lower|back off|dial\w*|decrease\w*|drop|shorter|narrower)\b", before):
        return f"{1 - part:g}x"
    if re.search(r"\b(?:up|more|increase\w*|boost\w*|bigger|extra|further|farther|longer|larger|wider)\b", before):
        return f"{1 + part:g}x"
    return f"{part:g}x"


def _travel(text: str, p: _Program, when: _When | None, understood: list[str]) -> bool:
    """"longer strides", "cover more ground", "shorter steps", "jump further": `scale path`."""
    grow = re.search(r"\b(?:longer|bigger|wider|larger|long|big|huge|lengthen\w*|stretch(?:ed)? out(?: (?:the |your ))?) (?:strides?|steps?|paces?)\b|"
                     r"\b(?:strides?|steps?) (?:longer|bigger)\b|\bstretch(?:ed)? out (?:the |your |his |her )?strides?\b|"
                     r"\b(?:lengthen\w*|extend\w*|open\w* up) (?:the |your |his |her |their )?(?:strides?|steps?|gait)\b|\b(?:cover|covers|eat up|eats up|gain|gains) (?:more|a lot more) (?:ground|floor|distance|space)\b|"
                     r"\b(?:travel\w*|go|goes|get|gets|jump\w*|leap\w*|hop|hops|move\w*|step|steps|walk\w*|run|runs|running|jog\w*|carried|carry|carries|taken|thrown|roll|rolls|crawl|crawls|cartwheel|cartwheels) (?:further|farther)(?: forward)?\b|"
                     r"\bmore (?:distance|ground)\b|\bstep (?:in |out )?(?:deeper|further|farther|longer|bigger)\b|"
                     r"\b(?:go|goes|travel\w*|jump\w*|carry|carried|move\w*|crawl\w*|roll\w*|cartwheel\w*|walk\w*|run\w*|step\w*|hop\w*|leap\w*) (?:twice|two times|three times|\d+ times|\d+(?:\.\d+)?x) as far\b|"
                     r"\b\d+(?:\.\d+)? ?% (?:further|farther)\b|"
                     r"\b(?:twice|double|two times|2 times|three times) (?:the |as much )?(?:distance|ground|travel)\b|"
                     r"\b(?:cover|covers|eat up|eats up|take up|takes up|use|uses) (?:roughly |about |around |like )?(?:twice|double|two times) (?:the |as much )?(?:floor )?(?:space|ground|distance|floor)\b", text)
    shrink = re.search(r"\b(?:shorter|smaller|tiny|baby|little|short|small|shorten\w*(?: (?:the |your ))?) (?:strides?|steps?|paces?)\b|"
                       r"\bshorten\w* (?:the |your |his |her |their )?(?:strides?|steps?|roll|cartwheel|crawl|lunge|leap|hop|slide|travel)\b|\bsteps? (?:in )?(?:way |much |far )?too (?:far|much)\b|\b(?:cut|trim|shorten|reduce)\w* (?:that |the |this |his |her |those |these )?(?:step|steps|stride|strides)(?: down| back)?\b|\bcover less (?:ground|distance)\b|\bless distance\b|\b(?:more )?on the spot\b|\bin place\b|\b(?:barely|hardly|scarcely) (?:gets? |goes |moves? |travels? )?anywhere\b|"
                       r"\bin one place\b|\bdrifts? (?:forward |ahead )?(?:way |far |a bit )?too (?:much|far)(?: forward| ahead)?\b|\b(?:closer|nearer) to where (?:he|she|they|you) (?:started|starts|began|start)\b|\b(?:travel|go|jump) less far\b|"
                       r"\b(?:not|don't|do not|less)\b[^,]*\b(?:drift|travel|move|go)\w* (?:forward |ahead )?(?:as|so) (?:much|far)\b|"
                       r"\b(?:drift|travel)\w* less\b|\b(?:drift|travel|go)\w* (?:way |much |far )?too far\b|\btighter (?:cartwheel|turn|spin|circle|path)\b|\bhalf (?:the |as much )?(?:distance|ground|travel|strides?|steps?)\b|"
                       r"\b(?:gets?|go|goes|travel\w*|cover\w*|mov\w+|steps?) (?:only )?(?:about |roughly |around |maybe )?half as far\b|"
                       r"\b(?:halve|half) (?:the |her |his |that |its )?(?:drift|drifting|wandering|travel|distance)\b", text)
    factor = _factor(text)
    extra = re.search(r"\b(?:another|an extra|extra|additional|a further)? ?(\d+(?:\.\d+)?) ?(m|meters?|metres?|cm)( (?:more|further|farther|extra|less|shorter))?"
                      r"(?: (?:of )?(?:distance|travel|ground))?\b", text)
    if (extra is not None and (extra.group(3) or re.search(r"\b(?:another|extra|additional|further)\b|\bof (?:distance|travel|ground)\b", extra.group(0)))
            and not re.search(r"\b(?:foot|feet|hand|hands|knee|head|arm|leg|kick|punch|wrist|ankle|strides?|steps?)\b", text)
            and re.search(r"\b(?:distance|travel\w*|ground|far|further|farther|go|goes|roll\w*|crawl\w*|cartwheel\w*|walk\w*|run\w*|jump\w*|leap\w*)\b", text)):
        # "needs another half meter of distance on it": a length added to what the pelvis travels
        metres = float(extra.group(1)) / (100 if extra.group(2) == "cm" else 1)
        minus = bool(extra.group(3) and re.search(r"less|shorter", extra.group(3)))
        travel = p.ctx.travel
        if travel is None or travel < 0.2:
            raise _fail(p.request.instruction, understood, f"'{extra.group(0)}' on a motion that travels "
                        f"{0 if travel is None else travel:.2f} m", "meojax scales the distance a motion travels; this one barely "
                        "moves from where it starts, so say how the steps should change instead ('longer strides').")
        new = travel - metres if minus else travel + metres
        if new <= 0.05:
            raise _fail(p.request.instruction, understood, f"'{extra.group(0)}' from {travel:.2f} m of travel",
                        f"The motion travels {travel:.2f} m; say less than that, or a factor ('half as far').")
        factor = (round(new / travel, 2), f"{travel:.2f} m of travel {'less' if minus else 'and'} {metres:g} m: {new:.2f} m")
        grow, shrink = (None, extra) if minus else (extra, None)
    if not grow and not shrink and factor is not None and re.search(r"\b(?:travel|travels|distance|ground)\b", text):
        grow, shrink = (_FACTOR.search(text), None) if factor[0] > 1 else (None, _FACTOR.search(text))
    if not grow and not shrink:
        return False
    said = (grow or shrink).group(0)
    if re.search(r"\b(?:travel|go|goes|move|moves|drift|drifts|walk|walks|run|runs|step|steps|jump|jumps|ground)\w* (?:further |farther |more |less )?"
                 r"(?:to the |toward (?:the |his |her )?|towards (?:the |his |her )?)?(?:left|right|sideways|side|backward|backwards)\b", text):
        raise _fail(p.request.instruction, understood, f"a direction for '{said}'",
                    "meojax scales the distance travelled along the motion's own path (longer or shorter), not its direction: "
                    "say 'cover more ground' or 'shorter steps'.")
    barely = r"\b(?:barely|hardly|scarcely) (?:gets? |goes |going |moves? |moving |travels? |travelling )?"
    amount, _, amount_said = _extract_amount(re.sub(barely + r"anywhere\b", "", text) if grow else text)  # "he barely goes anywhere ..., way more ground": a lot more
    spot = re.search(r"\b(?:on the spot|in one place|in place)\b|" + barely + r"(?:anywhere|forward)\b", text)
    if spot and factor is None and not grow:  # "marching on the spot", "barely gets anywhere": almost no travel
        amount, factor = None, (0.25, f"{spot.group(0)}: almost no travel")
    if re.search(r"\bbaby\b|\btiny\b", said) and amount is None:
        amount, amount_said = ast.NamedAmount("a_lot"), said
    amount, amount_said = _scale_amount(amount, bool(grow), amount_said, factor)
    if when is not None and (not isinstance(when.timing, ast.At) or when.timing.moment in p.stretches):
        timing, where = _as_range(when.timing, p), f"'{when.said}'"
    else:  # "step in deeper with the punch": the steps that carry it, not a moment
        timing, where = ast.Throughout(), "the whole motion" + (f" ('{when.said}' names the action, not a stretch)" if when else "")
    p.add(f"'{said}': the distance travelled {'longer' if grow else 'shorter'}, the steps with it, over {where}; "
          f"{_amount_words(amount, amount_said)}", ast.Scale(ast.BodyPart("path"), amount, timing))
    return True


def _stance(text: str, p: _Program, when: _When | None, understood: list[str]) -> bool:
    """"wider stance", "feet further apart": the ankles out to their sides (their plants move)."""
    m = re.search(r"\b(wider|broader|bigger|narrower|closer) stance\b|\bstance (wider|narrower)\b|\b(widen|narrow)\w* (?:the |his |her |your |their )?stance\b|"
                  r"\bfeet (?:further |wider )?(apart|together|closer)\b|\bspread (?:your |the )?feet\b", text)
    if m is None:
        return False
    said = next((g for g in m.groups() if g), "wider")
    direction = "inward" if said in ("narrower", "closer", "together", "narrow") else "outward"
    amount, _, amount_said = _extract_amount(text)
    timing, where = _default_moment(p, when, posture=True)
    for side in SIDES:
        p.add(f"'{m.group(0)}': the {side} foot {direction} (away from the midline: {direction == 'outward'}), {where}; "
              f"{_amount_words(amount, amount_said)}",
              ast.Translate(ast.Joint(f"{side}_ankle"), ast.Direction(direction), _translate_amount(amount), timing))
    return True


def _action_size(text: str, p: _Program, when: _When | None, understood: list[str]) -> bool:
    """"a bigger jump", "a smaller kick", "less of a kick": the action's height (its reach, for a punch)."""
    m = re.search(r"\b(bigger|larger|huge|higher|smaller|little|tiny|less of an?|more of an?) (jump|kick|punch|jab|hop|leap)\b", text)
    if m is None:
        return False
    grow = m.group(1) in ("bigger", "larger", "huge", "higher", "more of a", "more of an")
    action = {"jab": "punch", "hop": "jump", "leap": "jump"}.get(m.group(2), m.group(2))
    c = p.ctx
    joint = {"kick": f"{c.kick_side}_ankle", "punch": f"{c.punch_side}_wrist", "jump": "pelvis"}[action]
    direction = {"kick": "up", "punch": "forward", "jump": "up"}[action]
    if not grow:
        direction = {"up": "down", "forward": "backward"}[direction]
    event = _ACTION_EVENT[action]
    amount, _, amount_said = _extract_amount(text)
    timing = when.timing if when is not None else ast.At(p.moment(event))
    p.add(f"'{m.group(0)}': the {joint.replace('_', ' ')} {direction} at the {action}'s height; {_amount_words(amount, amount_said)}",
          ast.Translate(ast.Joint(joint), ast.Direction(direction), _translate_amount(amount), timing))
    return True


_HANDLERS = (_pause, _speed, _mirror, _fix, _guard, _look, _lean, _stance, _travel, _size, _action_size, _overhead, _place, _knee_to_chest)
"""The clause handlers, in order: the first that reads a clause writes its statements; a clause none
reads goes to `_directional` (`_clause`)."""
