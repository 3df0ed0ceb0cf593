"""An infiller run at its own frame rate whatever the clip's: resampled there and back.

The diffusion models see motion at `features.FEATURE_FPS`; an edit's clip comes at any rate.
`AtFrameRate(infiller, fps)` is an `Infiller` that answers a problem at any rate by running
`infiller` on the problem resampled to `fps`:

1. the problem's source, and its motion as edited (the target on the known frames, the source
   elsewhere), are resampled to `fps` (`motion.resample`: the root linearly, rotations by slerp);
2. a frame there is free when both source frames around it are free and no known frame is next
   to it (a known frame between two frames there pins both, so the answer passes through it: the
   change tapers to zero at a window's edges); the frames next to a known frame are known;
   padding runs from the first frame whose source frame before it is padding;
3. what the infiller changed there (its answer less the resampled source) is resampled back and
   applied to the source. Bringing back the change, not the answer, keeps resampling there and
   back from smoothing the source itself;
4. `enforce_constraints` copies the known and untouched frames exactly.

With a `seed` (an infiller, such as the spline, whose answer `infiller` refines), the seed's
answer stands in for the source and the motion as edited: it is what `infiller` is given (as
both) and what the change comes back onto. At `fps` itself no frame is resampled.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import jax
import jax.numpy as jnp

from .. import rotations as rot
from ..motion import Motion, resample
from .base import InfillProblem, Infiller, check_problem, enforce_constraints


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class AtFrameRate:
    """`infiller` run at `fps` on a problem at any frame rate (the module docstring)."""

    infiller: Infiller
    """The infiller to run at `fps`; a pytree's arrays are this one's."""
    fps: float = dataclasses.field(metadata=dict(static=True))
    """The rate `infiller` sees."""
    seed: Callable[[InfillProblem], Motion] | None = dataclasses.field(default=None, metadata=dict(static=True))
    """The motion `infiller` starts from, for a problem at its own rate (None: the problem's own)."""

    def __call__(self, problem: InfillProblem, key: jax.Array) -> Motion:
        check_problem(problem)
        given = problem
        if self.seed is not None:
            seed = self.seed(problem)
            given = problem.replace(source=seed, target=seed)
        fps = problem.source.fps
        if abs(fps - self.fps) <= 1e-6:
            return enforce_constraints(problem, self.infiller(given, key))
        there = resampled(given, self.fps)
        out = self.infiller(there, key)
        src, base = there.source, given.source
        change = Motion(out.root - src.root, rot.quat_multiply(out.rotations, rot.quat_conjugate(src.rotations)), self.fps)
        change = resample(change, fps)
        idx = jnp.minimum(jnp.arange(problem.num_frames), change.num_frames - 1)
        back = Motion(base.root + change.root[idx], rot.quat_multiply(change.rotations[idx], base.rotations), fps)
        return enforce_constraints(problem, back)


def resampled(problem: InfillProblem, fps: float) -> InfillProblem:
    """`problem` at `fps` (steps 1 and 2 of the module docstring)."""
    rate = problem.source.fps
    T = problem.num_frames
    source = resample(problem.source, fps)
    target = resample(enforce_constraints(problem, problem.source), fps)
    n = source.num_frames
    free = problem.free & ~problem.known  # known wins; padding is never free (`InfillProblem`)
    src_t = jnp.arange(n) * (rate / fps)
    lo = jnp.clip(jnp.floor(src_t).astype(jnp.int32), 0, T - 1)
    hi = jnp.clip(lo + 1, 0, T - 1)
    u = jnp.arange(T) * (fps / rate)
    pinned = jnp.zeros(n, bool)
    for idx in (jnp.floor(u), jnp.ceil(u)):
        pinned = pinned.at[jnp.clip(idx.astype(jnp.int32), 0, n - 1)].max(problem.known)
    free_there = free[lo] & free[hi] & ~pinned
    if problem.padding is None:
        return InfillProblem(source, target, pinned, free_there)
    padding = (problem.padding & ~free)[lo] & ~free_there
    return InfillProblem(source, target, pinned & ~padding, free_there, padding)
