"""From a checked MEO program to a plan for the edit engine.

`compile_program` builds the constraint graph (typed nodes for moments and constraints, amounts as
numbers); `resolve` turns it into a `Plan` for one motion: every moment a frame, every constraint
its frames, joints and target, and `Plan.explain()` to say it all in words.
"""

from .graph import AtTiming as AtTiming
from .graph import Constraint as Constraint
from .graph import ConstraintGraph as ConstraintGraph
from .graph import ConstraintNode as ConstraintNode
from .graph import FixNode as FixNode
from .graph import MirrorNode as MirrorNode
from .graph import MomentNode as MomentNode
from .graph import PauseNode as PauseNode
from .graph import PlaceNode as PlaceNode
from .graph import PoseConstraint as PoseConstraint
from .graph import RangeTiming as RangeTiming
from .graph import RetimeNode as RetimeNode
from .graph import RotateNode as RotateNode
from .graph import StartingTiming as StartingTiming
from .graph import TranslateNode as TranslateNode
from .graph import compile_program as compile_program
from .moments import Reached as Reached
from .moments import ResolvedMoment as ResolvedMoment
from .moments import reached_frame as reached_frame
from .moments import resolve_moments as resolve_moments
from .plan import FixTarget as FixTarget
from .plan import MirrorTarget as MirrorTarget
from .plan import PauseTarget as PauseTarget
from .plan import Plan as Plan
from .plan import PlaceTarget as PlaceTarget
from .plan import ResolvedConstraint as ResolvedConstraint
from .plan import RetimeTarget as RetimeTarget
from .plan import RotateTarget as RotateTarget
from .plan import TranslateTarget as TranslateTarget
from .plan import resolve as resolve
from .plan import resolve_positions as resolve_positions
