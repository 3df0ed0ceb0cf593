"""Time warps: `speed` and `pause` as monotone maps from output frames to source time.

A warp is plain data, `source_time: (num_output_frames,) float`: output frame `u` shows the source
motion at the (fractional) time `source_time[u]`. The builders (`retime`, `pause`) take Python
numbers, so the output length is a static int known before tracing; `compose`, `apply_warp` and
`frame_map` are pure `jnp` and jit and vmap freely.

Several retimes in one program combine by composition. Each later warp is written in the timeline
the earlier ones produced, so move its frames there first with `frame_map`:

    w1 = retime(T, 10, 40, 2.0)
    fm = frame_map(w1)
    w2 = retime(w1.shape[0], int(fm[60]), int(fm[90]), 0.5)
    motion = apply_warp(motion, compose(w2, w1))    # w1 first, then w2
"""

from __future__ import annotations

import functools
import math
import operator

import jax
import jax.numpy as jnp

from .. import rotations as rot
from ..errors import EditError
from ..motion import Motion


def identity_warp(num_frames: int) -> jax.Array:
    """The warp that changes nothing: (num_frames,) with source_time[u] = u."""
    return jnp.arange(num_frames, dtype=jnp.float32)


def retime(num_frames: int, first: int, last: int, factor: float, *, blend_frames: float = 8.0) -> jax.Array:
    """Play source frames [first, last] `factor` times faster (factor < 1: slower).

    The segment lasts round((last - first) / factor) output frames (half up, at least one). Frames
    before `first` keep their timing exactly; frames after `last` keep it, shifted by the change in
    length. At each end of the segment, inside it, the speed ramps from 1 to a plateau along a
    monotone cubic, so the speed has no jump at `first` or `last`; the plateau runs a little further
    from 1 than `factor` to make up for the ramps. A ramp spans about `blend_frames` frames (the
    geometric mean of its output and source spans, capped at a quarter of the segment);
    `blend_frames=0` gives a hard, piecewise-linear retime.

    The ramps are built so that retiming the new segment back by 1 / factor nearly inverts this
    warp (see `_ramp`), which keeps a faster-then-slower round trip within a frame.

    Returns source_time: (num_frames - (last - first) + duration,), strictly increasing, equal to
    `first` and `last` exactly at output frames `first` and `first + duration`.
    """
    num_frames, first, last = (_whole(x, "a retime") for x in (num_frames, first, last))
    if not 0 <= first < last < num_frames:
        raise EditError(
            f"a retimed segment needs 0 <= first < last <= {num_frames - 1} (the motion's last frame), "
            f"got frames {first} to {last}"
        )
    factor = _number(factor, "a speed factor")
    if not (math.isfinite(factor) and factor > 0):
        raise EditError(f"a speed factor must be a positive number, got {factor!r}")
    blend_frames = _number(blend_frames, "blend_frames")
    if not blend_frames >= 0:
        raise EditError(f"blend_frames must be at least 0, got {blend_frames}")

    source_len = last - first
    duration = max(1, math.floor(source_len / factor + 0.5))  # half up, not banker's rounding
    size = min(blend_frames, source_len / 4, duration / 4)
    if size > 0:
        plateau, ramp_out, ramp_src = _ramp(source_len, duration, size)
        end_slope = 1.0
    else:  # one straight line through the same four knots
        plateau = source_len / duration
        ramp_out, ramp_src, end_slope = duration / 3, source_len / 3, plateau
    knots_u = [first, first + ramp_out, first + duration - ramp_out, first + duration]
    knots_s = [first, first + ramp_src, last - ramp_src, last]
    slopes = [end_slope, plateau, plateau, end_slope]
    num_out = num_frames - source_len + duration
    return _retime_kernel(num_out, first, first + duration, source_len - duration, knots_u, knots_s, slopes)


def pause(num_frames: int, frame: int, hold: int, *, ease_frames: float = 4.0) -> jax.Array:
    """Hold the pose of source frame `frame` for `hold` extra frames.

    Output frames frame .. frame + hold all show source frame `frame` exactly (the original one and
    `hold` copies), so the motion gets exactly `hold` frames longer. Over `ease_frames` frames on
    either side the motion slows into the hold and speeds out of it along a cubic (end slopes 1 and
    0), so it does not stop dead. An ease that keeps its frames' own count must average speed 1
    while reaching 0, so it briefly runs at up to 4/3 speed; `ease_frames=0` stops and starts dead.
    Frames further than the ease from the hold keep their timing (shifted by `hold` after it).

    Returns source_time: (num_frames + hold,), non-decreasing, flat exactly on the hold.
    """
    num_frames, frame, hold = (_whole(x, "a pause") for x in (num_frames, frame, hold))
    if not 0 <= frame < num_frames:
        raise EditError(f"a pause needs a frame in 0..{num_frames - 1}, got {frame}")
    if hold < 0:
        raise EditError(f"a pause lasts 0 or more frames, got {hold}")
    ease_frames = _number(ease_frames, "ease_frames")
    if not ease_frames >= 0:
        raise EditError(f"ease_frames must be at least 0, got {ease_frames}")
    ease_in = min(ease_frames, float(frame))
    ease_out = min(ease_frames, float(num_frames - 1 - frame))
    return _pause_kernel(num_frames + hold, frame, hold, ease_in, ease_out)


@jax.jit
def compose(outer: jax.Array, inner: jax.Array) -> jax.Array:
    """The warp that applies `inner` first, then `outer`: apply_warp(apply_warp(m, inner), outer)
    is apply_warp(m, compose(outer, inner)) up to interpolation.

    `outer` is written in `inner`'s output frames; the result is `inner` read at `outer`'s times,
    by linear interpolation, with `outer`'s length. Where `outer` lands on whole frames this is
    exact, so composition is associative there; elsewhere associative up to the linear
    interpolation error of `inner` (a small fraction of a frame for the warps built here).
    """
    return _sample_linear(inner, outer)


@jax.jit
def apply_warp(motion: Motion, source_time: jax.Array) -> Motion:
    """The motion sampled at `source_time` (clipped to the clip): root linearly, rotations by slerp
    between the frames either side. Whole-number times return those frames bit for bit."""
    T = motion.num_frames
    t = jnp.clip(source_time, 0, T - 1)
    i0 = jnp.clip(jnp.floor(t).astype(jnp.int32), 0, max(T - 2, 0))
    i1 = jnp.minimum(i0 + 1, T - 1)
    w = (t - i0).astype(motion.root.dtype)
    root = motion.root[i0] * (1 - w)[:, None] + motion.root[i1] * w[:, None]
    q0, q1 = motion.rotations[i0], motion.rotations[i1]
    wq = jnp.broadcast_to(w[:, None], q0.shape[:-1])
    q = rot.quat_slerp(q0, q1, wq)
    # slerp renormalises (and may flip the sign), which moves the last bits; keep whole frames as they were
    q = jnp.where((wq == 0)[..., None], q0, jnp.where((wq == 1)[..., None], q1, q))
    return Motion(root, q, motion.fps)


def frame_map(source_time: jax.Array, num_source_frames: int | None = None) -> jax.Array:
    """For each source frame, the output frame whose source time is nearest (ties: the earlier).

    Returns (num_source_frames,) int32: moves a keyframe written for the source motion onto the
    warped one. A paused frame maps to the first frame of its hold. `num_source_frames` defaults
    to round(source_time[-1]) + 1, which needs a concrete warp; pass it under jit.
    """
    if num_source_frames is None:
        num_source_frames = int(round(float(source_time[-1]))) + 1
    return _nearest_frames(source_time, _whole(num_source_frames, "frame_map"))


# --------------------------------------------------------------------------- kernels and helpers


def _ramp(source_len: int, duration: int, size: float) -> tuple[float, float, float]:
    """(plateau speed, ramp span in output frames, ramp span in source frames) for a segment of
    `source_len` source frames played over `duration` output frames.

    The ramp is the cubic Hermite from speed 1 to speed `plateau` whose secant (mean speed) is
    sqrt(plateau), spanning size / sqrt(secant) output and size * sqrt(secant) source frames.
    Swapping source and output (the inverse retime, plateau -> 1 / plateau) swaps the two spans
    and inverts the secant, so the inverse retime's ramp covers the same box, reflected: the round
    trip deviates from the identity only inside that box, by a few hundredths of a frame. (A linear
    speed ramp, secant (1 + plateau) / 2, has no such symmetry; its round trip drifts by half a
    frame.) Beyond 9x the secant is raised to keep both slopes within 3x of it, Fritsch and
    Carlson's box for a monotone cubic.

    The plateau solves plateau * (duration - 2 ramp_out) = source_len - 2 ramp_src, increasing in
    the plateau while size <= a quarter of each length, so bisection (in Python: these are the
    static numbers that fix the knots) finds it.
    """

    def excess(v):
        s = _secant(v)
        return v * (duration - 2 * size / math.sqrt(s)) - (source_len - 2 * size * math.sqrt(s))

    lo, hi = 1e-9, 1e9
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if excess(mid) > 0 else (mid, hi)
    plateau = math.sqrt(lo * hi)
    s = _secant(plateau)
    return plateau, size / math.sqrt(s), size * math.sqrt(s)


def _secant(plateau: float) -> float:
    return max(math.sqrt(plateau), plateau / 3, 1 / 3)


@functools.partial(jax.jit, static_argnums=0)
def _retime_kernel(num_out, first, end, shift, knots_u, knots_s, slopes):
    u = identity_warp(num_out)
    inside = _monotone_cubic(jnp.asarray(knots_u, u.dtype), jnp.asarray(knots_s, u.dtype), jnp.asarray(slopes, u.dtype), u)
    # identity and shift written out, so those frames are whole numbers exactly
    return jnp.where(u <= first, u, jnp.where(u >= end, u + shift, inside))


@functools.partial(jax.jit, static_argnums=0)
def _pause_kernel(num_out, frame, hold, ease_in, ease_out):
    u = identity_warp(num_out)
    end = frame + hold
    into = _monotone_cubic(jnp.stack([frame - ease_in, frame]), jnp.stack([frame - ease_in, frame]), jnp.array([1.0, 0.0]), u)
    out_of = _monotone_cubic(jnp.stack([end, end + ease_out]), jnp.stack([frame, frame + ease_out]), jnp.array([0.0, 1.0]), u)
    warp = jnp.where(u <= frame, u, u - hold)
    warp = jnp.where((u > frame - ease_in) & (u < frame), into, warp)
    warp = jnp.where((u > end) & (u < end + ease_out), out_of, warp)
    return jnp.where((u >= frame) & (u <= end), jnp.asarray(frame, u.dtype), warp)


@functools.partial(jax.jit, static_argnums=1)
def _nearest_frames(source_time, num_source_frames):
    n = source_time.shape[0]
    k = jnp.arange(num_source_frames, dtype=source_time.dtype)
    hi = jnp.clip(jnp.searchsorted(source_time, k, side="left"), 0, n - 1)
    lo = jnp.maximum(hi - 1, 0)
    nearer_lo = jnp.abs(source_time[lo] - k) <= jnp.abs(source_time[hi] - k)
    return jnp.where(nearer_lo, lo, hi).astype(jnp.int32)


def _whole(x, what: str) -> int:
    """A frame count or index as a Python int: it sets the warp's length, so it must be concrete."""
    try:
        return operator.index(x)
    except TypeError:
        raise EditError(f"{what} needs whole frame numbers known before tracing, got {x!r}") from None


def _number(x, what: str) -> float:
    try:
        return float(x)
    except (TypeError, jax.errors.ConcretizationTypeError):
        raise EditError(f"{what} must be a number known before tracing, got {x!r}") from None


def _sample_linear(values: jax.Array, t: jax.Array) -> jax.Array:
    """values (N, ...) read at fractional indices t (M,), clipped to [0, N - 1] -> (M, ...)."""
    n = values.shape[0]
    t = jnp.clip(t, 0, n - 1)
    i0 = jnp.clip(jnp.floor(t).astype(jnp.int32), 0, max(n - 2, 0))
    i1 = jnp.minimum(i0 + 1, n - 1)
    w = (t - i0).reshape(t.shape + (1,) * (values.ndim - 1)).astype(values.dtype)
    return values[i0] * (1 - w) + values[i1] * w


def _monotone_cubic(xk: jax.Array, yk: jax.Array, mk: jax.Array, x: jax.Array) -> jax.Array:
    """Cubic Hermite through knots (xk, yk) with slopes mk, at x (clamped to the knots' range).

    Each interval's end slopes are first limited to [0, 3 x its secant] (Fritsch and Carlson's
    box), which makes the curve monotone wherever the knots are. The warps here pass slopes
    already inside the box, so the limiter leaves them alone and the curve stays C1.
    """
    h = jnp.diff(xk)
    safe_h = jnp.where(h > 0, h, 1.0)  # an empty interval is never evaluated; keep it finite
    secant = jnp.diff(yk) / safe_h
    m0 = jnp.clip(mk[:-1], 0.0, 3 * secant)
    m1 = jnp.clip(mk[1:], 0.0, 3 * secant)

    x = jnp.clip(x, xk[0], xk[-1])
    i = jnp.clip(jnp.searchsorted(xk, x, side="right", method="compare_all") - 1, 0, xk.shape[0] - 2)
    t = (x - xk[i]) / safe_h[i]
    t2, t3 = t * t, t * t * t
    return (
        (2 * t3 - 3 * t2 + 1) * yk[i]
        + (t3 - 2 * t2 + t) * h[i] * m0[i]
        + (-2 * t3 + 3 * t2) * yk[i + 1]
        + (t3 - t2) * h[i] * m1[i]
    )
