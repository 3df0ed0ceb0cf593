"""Spline infilling by displacement mapping (motion warping, Witkin & Popovic 1995).

Rather than interpolating poses, which would erase the source's motion detail inside the windows,
interpolate the *displacement* of the edit from the source and add it back:

    root:     d(t) = target(t) - source(t)                        output = source(t) + d(t)
    joint j:  d(t) = log(target(t) * conj(source(t)))  (axis-angle)  output = exp(d(t)) * source(t)

The displacement is given on the anchor frames, the frames that are not free: a known frame
carries the edit's displacement, every other anchor (the context around a window) carries zero.
Across a run of free frames between anchors a < t < b it is the cubic Hermite spline

    s = (t - a) / (b - a),  h = b - a
    d(t) = (2s^3 - 3s^2 + 1) d_a + (s^3 - 2s^2 + s) h m_a + (-2s^3 + 3s^2) d_b + (s^3 - s^2) h m_b

with tangents (displacement per frame) m_k = (d_n - d_p) / (n - p) at a known anchor k whose
previous and next anchors p < k < n are both known (Catmull-Rom on the non-uniform anchor
spacing), and m_k = 0 otherwise: at context frames, and at a keyframe with context on either side,
so the displacement eases out of the source and into and out of each isolated keyframe. The curve
is C1 at every anchor and passes through every anchor's displacement. A run that touches the start
or end of the clip has an anchor on one side only; the displacement holds that anchor's value out
to the edge (frames past the clip's end, `InfillProblem.padding`, are no anchors). Rotational
displacements are interpolated in the tangent space at the identity (log map, exp map back),
never as quaternion components.

A joint held on a free frame (`InfillProblem.held`: an important frame's limb) is an anchor of its
own three channels there, with zero displacement (the pelvis's position with its rotation), so the
rest of the body moves through that frame with the edit.

Each channel finds its previous and next anchor with a cumulative max / min over the anchor mask,
so the whole infill is a handful of gathers and element-wise ops: jittable for a static clip
length, no loop over frames, and vmappable over a batch of problems.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import jax
import jax.numpy as jnp

from .. import rotations as rot
from ..motion import Motion
from .base import InfillProblem, check_problem, enforce_constraints


def _column(mask, like):
    return mask.reshape(mask.shape + (1,) * (like.ndim - 1))


def displacement(problem: InfillProblem) -> tuple[jax.Array, jax.Array]:
    """The edit's displacement on every frame before interpolation: (T, 3) root offsets and
    (T, 22, 3) axis-angle rotation offsets; exactly zero on frames that are not known."""
    known = problem.known
    src, tgt = problem.source, problem.target
    # unknown frames of the target may hold anything (even NaN): swap in the source before any
    # arithmetic, so neither their values nor their gradients reach the result
    tgt_root = jnp.where(_column(known, src.root), tgt.root, src.root)
    tgt_rot = jnp.where(_column(known, src.rotations), tgt.rotations, src.rotations)
    d_root = tgt_root - src.root
    d_rot = rot.quat_to_axis_angle(rot.quat_multiply(tgt_rot, rot.quat_conjugate(src.rotations)))
    d_rot = jnp.where(_column(known, d_rot), d_rot, 0.0)
    return d_root, d_rot


def hermite_displacement(d: jax.Array, anchor: jax.Array, known: jax.Array) -> jax.Array:
    """Interpolate per-frame values `d` (T, ...) given on the `anchor` frames across the others,
    by the cubic Hermite spline of the module docstring (tangents from `known`)."""
    T = anchor.shape[0]
    t = jnp.arange(T)
    prev = jax.lax.cummax(jnp.where(anchor, t, -1), axis=0)  # last anchor <= t, or -1
    next_ = jax.lax.cummin(jnp.where(anchor, t, T), axis=0, reverse=True)  # first anchor >= t, or T

    # tangents at the anchors, from the neighbouring anchors strictly before and after
    p = jnp.concatenate([jnp.array([-1]), prev[:-1]])
    n = jnp.concatenate([next_[1:], jnp.array([T])])
    pc, nc = jnp.clip(p, 0, T - 1), jnp.clip(n, 0, T - 1)
    catmull_rom = known & (p >= 0) & (n < T) & known[pc] & known[nc]
    gap = jnp.maximum(n - p, 1).astype(d.dtype)
    m = jnp.where(_column(catmull_rom, d), (d[nc] - d[pc]) / _column(gap, d), 0.0)

    has_prev, has_next = prev >= 0, next_ < T
    a, b = jnp.clip(prev, 0, T - 1), jnp.clip(next_, 0, T - 1)
    h = jnp.maximum(b - a, 1).astype(d.dtype)
    s = (t - a).astype(d.dtype) / h  # 0 on an anchor itself (a = b = t)
    s = jnp.where(has_prev, s, 1.0)  # before the first anchor: hold its value
    s = jnp.where(has_next, s, 0.0)  # after the last anchor: hold its value
    s2, s3 = s * s, s * s * s
    h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
    def col(x):
        return _column(x, d)

    out = col(h00) * d[a] + col(h10 * h) * m[a] + col(h01) * d[b] + col(h11 * h) * m[b]
    return jnp.where(col(has_prev | has_next), out, 0.0)  # no anchor at all: nothing to move


def spline_infill(problem: InfillProblem) -> Motion:
    """Displacement-mapping infill of `problem` (see the module docstring)."""
    check_problem(problem)
    src = problem.source
    anchor = problem.known | ~problem.free
    if problem.padding is not None:  # past the clip's end: a run to the end holds its displacement
        anchor = anchor & ~problem.padding
    d_root, d_rot = displacement(problem)
    if problem.held is None:
        d = jnp.concatenate([d_root, d_rot.reshape(d_rot.shape[0], -1)], axis=-1)  # one spline for all 69 channels
        d = hermite_displacement(d, anchor, problem.known)
        d_root, d_rot = d[:, :3], d[:, 3:].reshape(d_rot.shape)
    else:  # one spline per joint (the pelvis's position with its rotation), each with its own anchors
        held = problem.held & problem.free[:, None]
        parts = jnp.concatenate([d_root[:, None], d_rot], axis=1)  # (T, 23, 3)
        anchors = anchor[:, None] | jnp.concatenate([held[:, :1], held], axis=1)
        parts = jax.vmap(hermite_displacement, in_axes=(1, 1, None), out_axes=1)(parts, anchors, problem.known)
        d_root, d_rot = parts[:, 0], parts[:, 1:]
    warped = Motion(src.root + d_root, rot.quat_multiply(rot.axis_angle_to_quat(d_rot), src.rotations), src.fps)
    return enforce_constraints(problem, warped)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class SplineInfill:
    """The `Infiller` that ships first: displacement mapping with a cubic Hermite spline.
    Deterministic (the key is ignored); also the initial guess the diffusion infiller blends
    toward (paper section 4.3.5). It holds single joints (`InfillProblem.held`)."""

    holds_joints: ClassVar[bool] = True

    def __call__(self, problem: InfillProblem, key: jax.Array | None = None) -> Motion:
        del key
        return spline_infill(problem)
