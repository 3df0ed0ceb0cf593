"""Quality figures of the edit engine on a benchmark of (motion, program) pairs (paper section 5.3).

A benchmark is a folder of `.meo` files, one pair each. The header comments name the source motion
and say the edit in words:

    # source: deepmimic:kick                  (or `bandai:<clip name>` from the dataset cache, or a path)
    # context: A person does a kick with the right leg.
    # instruction: "Can you get that kick higher?"
    load motion_0
    ...
    save motion_1

`evaluate(items, engines, reference_features=...)` runs every pair through every engine (an infill
strategy: "diffusion", its ablations "diffusion-single" and "diffusion:STEPS", "spline", each an
`Infiller` or a name `apply` knows) and measures, on joint positions:

* Fidelity-Auto: the fraction of the statements' fidelity checks (`metrics.fidelity_checks`,
  docs/language.md "What each statement must achieve") that pass, pooled over all statements of the
  pairs that ran. The "unchanged frames" check is not a statement's: it is reported on its own;
* G-MPJPE between the source and the edited motion (rigid alignment, metres). A `speed` or `pause`
  changes the length; such a pair is compared on the source's timeline, each source frame against
  the edited frame it became (`ApplyResult.frame_map`), so the figure measures the pose change and
  not the retime. `g_mpjpe_same_length` gives the mean over the pairs that kept their length;
* FID_g of the edited set and of the source set, each against a reference set of real clips
  (`reference_features`: by default 1000 training clips of the Bandai cache, as the paper's 1000
  ground-truth motions);
* foot skating of edited and source motions (`metrics.foot_skate`), jerk alike. Foot skating
  counts contact steps faster than a fixed speed, so a slowed-down pair skates less by
  construction; compare each pair with its own source;
* on the transition windows alone (given `window_reference`): each pair's changed stretches
  (`Plan.window()`, mapped through the frame map; `SEGMENT_MIN_FRAMES` or more), FID_g and
  FID_k (`metrics.fid_k`, kinetic features: speed and acceleration) against real windows of
  the same lengths (`reference_windows`), beside the sources' stretches at the same places.
  Whole-clip features dilute a transition among untouched frames, and fractions of frames do not
  see a joint that jitters; on the windows the infill is all there is, and FID_k sees how it moves;
* keyframe error: how far the IK-moved joint is from its target at the frames the program pins
  (`translate` targets, `place` goals as the engine computes them, `fix` positions);
* failures: pairs whose program raised, with the message.

Our FID_g is not on the paper's scale: the reference set is Bandai mocap, not AMASS, and the
paper does not say whether it normalised the features; compare the edited set with the source set
here, and the paper's ratios (4.95 / 4.33 for its engine, 8.05 / 4.33 for spline infill) with ours.

The paper's figures are on its own data (AMASS sources and MDM / MoMask baselines) and are shown
beside ours as anchors, not as targets to match: `PAPER`.

The package, one concept a module: `benchmark` (the format, `load_benchmark`), `dataset` (the
dataset cache), `reference` (the real clips and windows measured against), `engines`, `run`
(`evaluate` and its results), `report` (the table and the plot).
"""

from __future__ import annotations

from .benchmark import STATEMENT_KINDS as STATEMENT_KINDS
from .benchmark import BenchmarkItem as BenchmarkItem
from .benchmark import load_benchmark as load_benchmark
from .benchmark import read_header as read_header
from .dataset import BUILD_COMMAND as BUILD_COMMAND
from .dataset import DEFAULT_DATASET as DEFAULT_DATASET
from .dataset import open_dataset as open_dataset
from .engines import Engine as Engine
from .engines import as_engines as as_engines
from .reference import FEATURES_VERSION as FEATURES_VERSION
from .reference import REFERENCE_CLIPS as REFERENCE_CLIPS
from .reference import WINDOWS_PER_SEGMENT as WINDOWS_PER_SEGMENT
from .reference import Segments as Segments
from .reference import reference_features as reference_features
from .reference import reference_windows as reference_windows
from .report import PAPER as PAPER
from .report import format_table as format_table
from .report import plot_result as plot_result
from .run import SEGMENT_MIN_FRAMES as SEGMENT_MIN_FRAMES
from .run import UNCHANGED as UNCHANGED
from .run import EngineSummary as EngineSummary
from .run import EvalResult as EvalResult
from .run import PairResult as PairResult
from .run import evaluate as evaluate
