"""The in-betweening baselines (Harvey et al. 2020), as `Infiller`s: interpolation and zero velocity.

Across each run of free frames between anchors a < t < b (the frames that are not free: known
frames with the target's pose, the others with the source's), `InterpolationInfill` moves the
root linearly and every local rotation by slerp from the pose at a to the pose at b;
`ZeroVelocityInfill` holds the pose at a. A run that touches the clip's start or end holds the
one anchor it has. Neither reads the source inside the run, so neither can copy it.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from .. import rotations as rot
from ..motion import Motion
from .base import InfillProblem, check_problem, enforce_constraints


def _anchors(problem: InfillProblem):
    """Per frame: the previous and next anchor (clipped into the clip), the weight of the next
    one, and the anchor poses (target on known frames, source on the other anchors)."""
    T = problem.num_frames
    t = jnp.arange(T)
    anchor = ~problem.free | problem.known
    prev = jax.lax.cummax(jnp.where(anchor, t, -1), axis=0)
    next_ = jax.lax.cummin(jnp.where(anchor, t, T), axis=0, reverse=True)
    has_prev, has_next = prev >= 0, next_ < T
    a, b = jnp.where(has_prev, prev, next_).clip(0, T - 1), jnp.where(has_next, next_, prev).clip(0, T - 1)
    w = jnp.where(has_prev & has_next & (b > a), (t - a) / jnp.maximum(b - a, 1), 0.0)
    known = problem.known
    root = jnp.where(known[:, None], problem.target.root, problem.source.root)
    q = jnp.where(known[:, None, None], problem.target.rotations, problem.source.rotations)
    return a, b, w.astype(root.dtype), root, q


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class InterpolationInfill:
    """LERP of the root and SLERP of the local rotations between the anchors around each run."""

    def __call__(self, problem: InfillProblem, key: jax.Array | None = None) -> Motion:
        check_problem(problem)
        a, b, w, root, q = _anchors(problem)
        out_root = root[a] * (1 - w)[:, None] + root[b] * w[:, None]
        out_q = rot.quat_slerp(q[a], q[b], jnp.broadcast_to(w[:, None], q.shape[:2]))
        return enforce_constraints(problem, Motion(out_root, out_q, problem.source.fps))


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class ZeroVelocityInfill:
    """The pose of the anchor before each run, held across it."""

    def __call__(self, problem: InfillProblem, key: jax.Array | None = None) -> Motion:
        check_problem(problem)
        a, _, _, root, q = _anchors(problem)
        return enforce_constraints(problem, Motion(root[a], q[a], problem.source.fps))
