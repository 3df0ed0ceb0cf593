"""The MEO language front end: text -> checked `Program` (docs/language.md).

`parse` reads and checks a program; the node classes are the syntax tree; `vocabulary` holds the
words of the language and what they stand for.
"""

from . import vocabulary as vocabulary
from .ast import (
    After as After, Amount as Amount, Anchor as Anchor, At as At, Before as Before,
    Between as Between, Direction as Direction, Edit as Edit, End as End,
    ExactAmount as ExactAmount, Extremum as Extremum, Fix as Fix, FrameAt as FrameAt,
    FromTo as FromTo, Ground as Ground, Joint as Joint, Let as Let, Load as Load, Middle as Middle,
    Mirror as Mirror, Moment as Moment, NamedAmount as NamedAmount, NamedMoment as NamedMoment,
    Node as Node, Pause as Pause, Place as Place, Point as Point, Program as Program,
    Restriction as Restriction, Rotate as Rotate, Save as Save, Shifted as Shifted, Speed as Speed,
    Start as Start, Starting as Starting, Statement as Statement, Throughout as Throughout,
    Timing as Timing, Translate as Translate, Group as Group, BodyPart as BodyPart, Contact as Contact,
    WhilePlanted as WhilePlanted, Turn as Turn, Lean as Lean, Scale as Scale,
)
from .checks import check as check
from .parser import parse as parse, parse_syntax as parse_syntax
