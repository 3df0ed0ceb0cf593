"""The infill request every infiller answers, and the transition windows around edited frames.

An edit changes a few keyframes; an infiller rewrites the frames around them (the transition
windows, paper section 4.3.3) so that the motion passes through the edited poses plausibly, and
leaves the rest of the clip alone. `InfillProblem` says which frames are pinned to the edit
(`known`) and which may change (`free`); `enforce_constraints` makes the promise about every other
frame exact, so each infiller (spline, diffusion) ends with it.
"""

from __future__ import annotations

import dataclasses
from typing import Protocol, TYPE_CHECKING

import jax
import jax.numpy as jnp

from ..motion import Motion

if TYPE_CHECKING:  # the arrays' shapes, for readers and type checkers (no import at run time)
    from jaxtyping import Array, Bool


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class InfillProblem:
    """What to infill: the source clip, the edited poses, and which frames are pinned or free.

    Frames that are neither `known` nor `free` come out bit-identical to `source`; `known` frames
    come out equal to `target` (known wins where a frame is both, as a keyframe inside its own
    transition window is). A pytree: vmap over a batch of problems of one length and frame rate.
    """

    source: Motion
    """The clip before the edit, (num_frames, ...)."""
    target: Motion
    """Same length as `source`; holds the edited poses on the `known` frames (keyframes and frames
    preserved from earlier edits). Its other frames are ignored and may hold anything."""
    known: Bool[Array, " frames"]
    """Frames whose pose is given by `target`."""
    free: Bool[Array, " frames"]
    """Frames the infiller may change (the transition windows)."""
    padding: jax.Array | None = None
    """Bool[Array, "num_frames"] frames past the clip's end, added so that clips of many lengths
    share one compiled kernel (`engine.length_bucket`): the clip's last frame repeated, neither
    known nor free. They come out as `source` like any other frame, but they are not motion: an
    infiller should not read them as the clip going on (the character standing still after its
    last frame). None: no padding."""
    held: jax.Array | None = None
    """Bool[Array, "num_frames 22"] joints held to the source on free frames: their local
    rotations, and for the pelvis (joint 0) its position too, come out as `source`'s while the rest
    of the frame is infilled (an important frame's limb, `engine.windows`). Only an infiller whose
    `holds_joints` is true is given one; the engine gives any other those frames whole, as known
    frames of the source's pose. None: nothing held."""

    @property
    def num_frames(self) -> int:
        return self.source.num_frames

    def replace(self, **changes) -> "InfillProblem":
        return dataclasses.replace(self, **changes)


def holds_joints(infiller) -> bool:
    """Whether `infiller` reads `InfillProblem.held` (its `holds_joints` attribute)."""
    return bool(getattr(infiller, "holds_joints", False))


class Infiller(Protocol):
    """A strategy that answers an `InfillProblem` with a full motion (the source's frame rate)."""

    def __call__(self, problem: InfillProblem, key: jax.Array) -> Motion:
        """The infilled motion; `key` is the PRNG key of a stochastic infiller (deterministic
        ones ignore it)."""
        ...


def check_problem(problem: InfillProblem) -> None:
    """Shape checks at the seam (static shapes only, so it is safe under jit and vmap)."""
    T = problem.source.root.shape[0]
    shapes = {
        "source.root": (problem.source.root.shape, (T, 3)),
        "source.rotations": (problem.source.rotations.shape, (T, 22, 4)),
        "target.root": (problem.target.root.shape, (T, 3)),
        "target.rotations": (problem.target.rotations.shape, (T, 22, 4)),
        "known": (problem.known.shape, (T,)),
        "free": (problem.free.shape, (T,)),
    }
    if problem.padding is not None:
        shapes["padding"] = (problem.padding.shape, (T,))
    if problem.held is not None:
        shapes["held"] = (problem.held.shape, (T, 22))
    for name, (got, want) in shapes.items():
        if tuple(got) != want:
            raise ValueError(f"InfillProblem.{name} has shape {tuple(got)}, expected {want} (num_frames = {T})")


def enforce_constraints(problem: InfillProblem, motion: Motion) -> Motion:
    """`motion` on the free frames (but `source`'s held joints), `target` on the known frames,
    `source` everywhere else, each copied exactly (a select, not arithmetic), so an infiller's
    rounding never leaks outside its windows."""
    known, free = problem.known, problem.free
    src, tgt = problem.source, problem.target
    free_joints = free[:, None] if problem.held is None else free[:, None] & ~problem.held

    def pick(out, s, t, k, f):
        k = k.reshape(k.shape + (1,) * (out.ndim - k.ndim))
        f = f.reshape(f.shape + (1,) * (out.ndim - f.ndim))
        return jnp.where(k, t, jnp.where(f, out, s))

    return Motion(
        pick(motion.root, src.root, tgt.root, known, free_joints[:, 0]),
        pick(motion.rotations, src.rotations, tgt.rotations, known, free_joints),
        src.fps,
    )


def transition_windows(edited: jax.Array, margin: int | jax.Array) -> jax.Array:
    """Bool[Array, "num_frames"]: the edited frames dilated by `margin` frames on each side,
    clamped to the clip. `margin` may be traced."""
    T = edited.shape[0]
    t = jnp.arange(T)
    last_edit = jax.lax.cummax(jnp.where(edited, t, -T - 1 - margin), axis=0)
    next_edit = jax.lax.cummin(jnp.where(edited, t, 2 * T + 1 + margin), axis=0, reverse=True)
    return (t - last_edit <= margin) | (next_edit - t <= margin)


TRANSITION_SECONDS = 0.5
"""How far (s) on each side of an edited frame the motion may change to move into and out of it,
unless an edit asks for another window (`apply(..., window_seconds=...)`, `Plan.window_seconds`)."""


def window_margin(fps: float, seconds: float = TRANSITION_SECONDS) -> int:
    """Frames in a transition window of `seconds` on each side of an edit, at `fps`."""
    if seconds < 0:
        raise ValueError(f"a transition window cannot be negative, got {seconds} s")
    return int(round(fps * seconds))
