"""What meojax cannot do, and the nearest thing it can: the requests MEO has no words for, each with
the refusal a translator gives instead of an edit that is not what was asked.

`declined(instruction)` finds the first such request in an instruction (already normalised by the
offline translator: lower case, plain spaces). The offline translator refuses with it before it
reads anything else, so a request that is partly impossible is refused whole rather than edited in
part. The same table is what the language model's prompt describes as the requests to decline.
"""

from __future__ import annotations

import dataclasses
import re

from .base import DeclinedRequest


@dataclasses.dataclass(frozen=True)
class Decline:
    """A kind of request MEO cannot express."""

    pattern: str
    """A regular expression over the normalised instruction."""
    cannot: str
    """What cannot be done, and why (the skeleton, the language)."""
    nearest: str
    """The nearest thing meojax can do, with its words."""
    motions: bool = False
    """Whether the pattern names motions ("cartwheel"), which may be the motion there is."""

    def refusal(self, said: str) -> DeclinedRequest:
        """The refusal of a request that said it in the words `said`."""
        return DeclinedRequest(f"'{said}': {self.cannot}", self.nearest)


DECLINES: tuple[Decline, ...] = (
    Decline(r"\b(?:fingers?|thumbs?|knuckles?|clench\w*|fist (?:tighter|clenched)|open (?:your |the )?hands?|"
            r"spread (?:your |the )?fingers|point (?:with )?(?:your |the )?(?:index )?finger|make a fist|grip)\b",
            "the skeleton has no fingers: each hand is one joint, the wrist",
            "move or bend the hand as a whole, e.g. 'bend your right wrist' or 'raise your right hand'"),
    Decline(r"\b(?:smile|smiling|frown\w*|blink\w*|wink\w*|mouth|lips?|eyebrows?|facial|expression|grimace|jaw|"
            r"eyes? (?:closed|open|shut)|close (?:your |the )?eyes)\b",
            "the skeleton has no face: the head is one joint",
            "turn the head, or tip it up or down, e.g. 'look down' or 'chin up'"),
    Decline(r"\b(?:play|run|do|show)\b[^,]*\b(?:backwards?|in reverse)\b|(?<!but )\bin reverse\b|\brewind\w*\b|"  # ("a superhero landing but in reverse": a likeness)
            r"\breversed? (?:the )?(?:clip|motion|animation|it|order|whole thing)\b|\bplay (?:it|the (?:clip|motion|animation)) back\b",
            "a motion cannot be played backwards",
            "its speed can change ('slower', 'twice as fast'), or a pose can be held ('pause at the end')"),
    Decline(r"\b(?:hair|ponytail|pony tail|braids?|pigtails?|cape|scarf|skirt|dress|sleeves?|coat|jacket|cloth|tail|tails|wings?)\b",
            "the skeleton has no hair, tail or clothes to move: it is 22 joints, pelvis to head, hands and feet",
            "move the head or body under it instead, e.g. 'more bounce' or 'bob the head more'"),
    Decline(r"\b(?:shirt|pants|trousers|clothes|clothing|costume|colou?r|red|blue|green|texture|hat|shoes?|"
            r"lighting|camera angle|background)\b",
            "meojax edits the motion of a skeleton, not its look",
            "change how it moves: where a part goes, when, and how fast"),
    Decline(r"\b(?:sword|balls?(?! of)|box|chair|table|wall|stairs?|ladder|cup|bottle|bag|bat|racket|gun|"
            r"shield|prop|object|door|rope|ledge|platform|bench|hurdle|obstacle|briefcase|suitcase|umbrella|phone|book|"
            r"cane|staff|spear|knife|axe|hammer|bucket|tray|mug|flag|torch|guitar|microphone|baton|wand|barbell|"
            r"dumbbells?|backpack|basket|broom|shovel)\b|"
            r"(?:^|, |\bto |\band )(?:carry|hold|wield|grab|pick up) (?:a|an) "
            r"(?!(?:beat|pose|moment|second|bit|little|lot|touch|tad|while|frame|breath|pause|step|half|quarter|third|"
            r"split|fraction|couple|few|deep|low|high|wide|big|small|longer|short|punch|kick|jab|hook|uppercut|cross|look|"
            r"glance|lunge|spin|turn|twist|jump|hop|leap|skip|stance|crouch|squat|bow|wave|nod|shrug|lean|rest|stop|freeze|"
            r"stretch|reach|swing|dip|bounce|stride|guard|position|shape|line|balance|rhythm)\b)\w+",
            "there are no objects or props in the scene, only the character and the floor",
            "place a hand or foot where the object would be, e.g. 'put your right hand in front of your chest' "
            "or 'raise your right foot by 30 cm'"),
    Decline(r"\b(?:another|second|other) (?:person|character|dancer|partner|fighter|opponent)\b|"
            r"\b(?:partner|opponent|crowd|audience|together with)\b",
            "meojax edits one character, not another character beside it", "edit this character's motion"),
    Decline(r"\b(?:turn (?:it|the \w+|this) into|make (?:it|this) into|replace (?:it|the \w+) with|instead of "
            r"(?:walking|running|kicking|jumping|punching)|(?:do|into) a (?:back ?flip|front ?flip|cartwheel|somersault|"
            r"handstand|split|moonwalk|dance|breakdance)|backflip|back flip|front flip|frontflip|somersault|cartwheel|"
            r"handstand|moonwalk|breakdance)\b",
            "meojax edits the motion it has, it does not make another kind of motion (a backflip from a walk)",
            "change a part of this motion: its height, reach, speed or timing", motions=True),
    Decline(r"\b(?:spin|turn|rotate) (?:around )?(?:\d+|two|three|four|several|many) times\b|\b(?:spin|twirl) (?:around|in the air)\b|"
            r"\bturn around\b|\bface the other way\b|\b(?:land|lands|landing|end|ends|ending|finish|finishes|finishing|stop|stops|come out|comes out)(?: up)? "
            r"facing (?:forward|front|the front|ahead|left|right|backwards?|the other way|away|the camera)\b|\bturn (?:your |the )?(?:whole )?body around\b|\b(?:do )?a (?:full )?(?:360|180)\b",
            "meojax cannot turn the whole body around: the pelvis keeps its heading",
            "turn the upper body or the head, e.g. 'turn the torso to the left' or 'look over your left shoulder'"),
    Decline(r"\b(?:wind(?! up\b)|windy|gravity|ice|icy|slippery|underwater|under water|in water|mud|muddy|snow|on the moon|zero g|low gravity|"
            r"physics|a push|gets? pushed|shoved|knocked (?:back|over|down))\b",
            "meojax edits the character's motion, not the world around it: there is no wind, ground or physics to change",
            "move the body the way it would react, e.g. 'lean back', 'shorter steps' or 'slow the walk down'"),
    Decline(r"\bzoom\w*|\bclose ?up\b|\bpan (?:to|across|over)\b|\b(?:the )?shadows?\b|\brender\w*\b|\bfield of view\b",
            "meojax edits the motion, not the shot: it has no camera, light or rendering",
            "change how the character moves, e.g. 'turn your head to the left'"),
    Decline(r"\b(?:toward|towards|at|to) the (?:camera|viewer|audience|screen)\b|(?<!on )(?<!for )(?<!on the )\bcamera\b",
            "meojax does not know where the camera is",
            "turn to the character's own left or right, e.g. 'turn your head to the left'"),
    Decline(r"\b(?:sound|music|beat of the|rhythm of the|sync (?:it |this )?(?:to|with) the (?:music|song)|audio)\b",
            "meojax has no music to follow", "retime a part of the motion, e.g. 'kick faster' or 'pause for a second at frame 40'"),
    Decline(r"\b(?:taller|shorter|longer|bigger|smaller|fatter|thinner|heavier|lighter) (?:character|person|guy|body|legs|arms)\b|"
            r"\b(?:longer|shorter) (?:legs|arms|bones)\b|\bresize\b|\bproportions?\b|\b(?:twice|two times|three times|half) as (?:tall|short)\b",
            "the skeleton's proportions are the user's rig: meojax does not change them",
            "change where the parts go, e.g. 'reach further' or 'longer strides'"),
    Decline(r"\b(?:fly(?! around| about| all over| everywhere| out| off)|flying(?! around| about| all over| everywhere)|(?<!hand )(?<!hands )(?<!foot )(?<!feet )(?<!heel )(?<!arm )(?<!leg )(?<!toe )float(?!y)\w*|levitate\w*|hover\w*|teleport\w*|walk on the (?:wall|ceiling)|through the (?:floor|wall))\b",
            "meojax keeps the character on the floor it has and under gravity's timing",
            "lift the body for a moment, e.g. 'jump higher', or hold a pose ('pause at the top')"),
    Decline(r"\b(?:loops? (?:seamlessly|cleanly|smoothly|perfectly)|(?:seamless|clean|perfect|smooth) loop|cycles? (?:seamlessly|cleanly)|"
            r"(?:last|final|end) (?:frame|pose) (?:match|matches|line up with|lines up with|be the same as|equal) (?:the )?(?:first|start)|"
            r"(?:match|line up) the (?:last|final|end) (?:frame|pose) (?:with|to) the (?:first|start))\b",
            "meojax does not make a clip loop: it edits poses at moments of this motion, and has no statement that joins "
            "its end to its start",
            "set the last pose by parts, e.g. 'raise your right hand at the end', or keep a part where it is ('keep the left foot "
            "planted')"),
    Decline(r"\b(?:loop|again and again|twice in a row|do it (?:twice|three times)|"
            r"(?:two|three|four) (?:kicks|punches|jumps|steps) in a row|add (?:a|another) (?:kick|punch|jump|step))\b",
            "meojax edits the motion it has; it does not add or repeat movements",
            "change the movement that is there, e.g. its height, its speed, or hold it longer ('pause at the kick')"),
)
"""What cannot be done, most specific first."""


def declined(text: str, context: str = "") -> tuple[Decline, str] | None:
    """The first request of `text` (normalised) that meojax cannot do, with the words that said it.
    Words that name what the motion already is (`context`, normalised: "a person does a cartwheel")
    are not a request for another motion: "the cartwheel should travel less" edits this one."""
    for decline in DECLINES:
        for m in re.finditer(decline.pattern, text):
            named = re.sub(r"^(?:do|into) an? ", "", m.group(0))
            if context and re.search(rf"\b{re.escape(named)}", context):
                continue
            if decline.motions and named == m.group(0) and (re.search(_THIS_MOTION, text[: m.start()]) or m.start() == 0 and re.match(
                    r" (?:barely|is|looks|feels|goes|needs|should|travels|has|seems|could|must)\b", text[m.end():])):
                continue  # "the cartwheel should travel less", "a tighter cartwheel", "cartwheel barely goes anywhere": this motion
            return decline, m.group(0)
    return None


_THIS_MOTION = r"(?:\b(?:the|his|her|their|your|this|that|its) (?:\w+ )?|^\w+er )$"
"""What comes before a motion's name when the name means the motion there is: a definite word, and
at most one word between ("the cartwheel", "his whole cartwheel"), or a comparative that opens the
instruction ("tighter cartwheel, ..."); "do a cartwheel" and "backflip at the end" ask for another."""
