"""`EditTrace`: what an edit did besides its poses, so it can be written back onto a source's own
skeleton: the time warps it applied (`speed`, `pause`) and the world goals it aimed joints at.

Writers on a source's skeleton (`io.rig` for BVH, `io.amass`, `io.deepmimic`) read it with the
edited motion. The warps are applied in order, as the engine applies them, so that a frame the
edit left alone comes out of `warp_motion(source, trace)` bit for bit as it comes out of the edit.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import MotionFormatError
from ..motion import Motion


@dataclasses.dataclass(frozen=True)
class Goal:
    """A joint the edit aimed at a place in the world, on frames of the edited motion."""

    joint: str
    """The SMPL joint that was aimed."""
    frames: tuple[int, ...]
    """Frames of the edited motion where the goal holds."""
    kind: str
    """``move`` (a displacement from where the joint was: `translate`, `place ... ground`), ``fix``
    (held where it was at the first frame) or ``place`` (put in relation to another joint)."""
    target: str | None = None
    """For ``place``: the joint it is placed in relation to."""


@dataclasses.dataclass(frozen=True)
class EditTrace:
    """The time warps and world goals of an edit (or of a session's chain of edits), in order."""

    warps: tuple[np.ndarray, ...] = ()
    """Each a (frames out,) float array: output frame u shows the motion before it at time
    warps[k][u] (`edits.timewarp`). Applied first to last."""
    goals: tuple[Goal, ...] = ()
    """The goals, their frames in the final edited motion's timeline."""

    def then(self, later: "EditTrace", frame_map: np.ndarray) -> "EditTrace":
        """This edit followed by `later`, whose input was this edit's output; `frame_map` takes
        this edit's output frames to `later`'s output frames."""
        moved = tuple(dataclasses.replace(g, frames=tuple(sorted({int(frame_map[f]) for f in g.frames})))
                      for g in self.goals)
        return EditTrace(self.warps + later.warps, moved + later.goals)

    @property
    def retimed(self) -> bool:
        return bool(self.warps)


def warp_motion(motion: Motion, trace: EditTrace) -> Motion:
    """`motion` through the trace's warps, exactly as the engine retimes an edit."""
    from ..edits import apply_warp

    for warp in trace.warps:
        motion = apply_warp(motion, warp)
    return motion


def unchanged_frames(before: Motion, after: Motion, tolerance: float = 1e-6) -> np.ndarray:
    """(frames,) True where `after` holds `before`'s pose: every root coordinate (metres) and
    quaternion component within `tolerance` (an edit leaves frames outside its windows bit for bit
    as they were; the tolerance forgives a session's float32 round trip through its files)."""
    if before.num_frames != after.num_frames:
        raise ValueError(f"{before.num_frames} frames against {after.num_frames}: warp the source first")
    d_root = np.abs(np.asarray(before.root, np.float64) - np.asarray(after.root, np.float64)).max(-1)
    qa, qb = np.asarray(before.rotations, np.float64), np.asarray(after.rotations, np.float64)
    d_q = np.minimum(np.abs(qa - qb).max(-1), np.abs(qa + qb).max(-1)).max(-1)  # q and -q are one rotation
    return (d_root <= tolerance) & (d_q <= tolerance)


def resample_linear(values: np.ndarray, trace: EditTrace) -> np.ndarray:
    """(frames, ...) values through the warps by linear interpolation (whole times exact)."""
    return _resample(values, trace, lambda a, b, w: a * (1 - w) + b * w)


def resample_quaternions(q: np.ndarray, trace: EditTrace) -> np.ndarray:
    """(frames, ..., 4) unit quaternions (w, x, y, z) through the warps by slerp (whole times exact)."""
    return _resample(q, trace, _slerp)


def _resample(values: np.ndarray, trace: EditTrace, mix) -> np.ndarray:
    """`values` through each warp in turn: each output frame is `mix(a, b, w)` of the frames either
    side of its time, or one of them itself where the time is whole."""
    out = np.asarray(values, np.float64)
    for warp in trace.warps:
        t = np.clip(np.asarray(warp, np.float64), 0, len(out) - 1)
        i0 = np.clip(np.floor(t).astype(int), 0, max(len(out) - 2, 0))
        i1 = np.minimum(i0 + 1, len(out) - 1)
        w = (t - i0).reshape((-1,) + (1,) * (out.ndim - 1))
        a, b = out[i0], out[i1]
        out = np.where(w == 0, a, np.where(w == 1, b, mix(a, b, w)))
    return out


def _slerp(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    b = np.where((a * b).sum(-1, keepdims=True) < 0, -b, b)
    cos = np.clip((a * b).sum(-1, keepdims=True), -1.0, 1.0)
    theta = np.arccos(cos)
    s = np.sin(theta)
    small = s < 1e-9
    wa = np.where(small, 1 - w, np.sin((1 - w) * theta) / np.where(small, 1, s))
    wb = np.where(small, w, np.sin(w * theta) / np.where(small, 1, s))
    mixed = wa * a + wb * b
    return mixed / np.linalg.norm(mixed, axis=-1, keepdims=True)


def warped_source(source: Motion, edited: Motion, trace: EditTrace, out_path) -> Motion:
    """`source` through the trace's warps, once `edited` is known to be an edit of it that can be
    written: finite, as long as the warped source and at its frame rate. The writers onto a
    source's own format start here."""
    if not (np.isfinite(np.asarray(edited.root)).all() and np.isfinite(np.asarray(edited.rotations)).all()):
        raise MotionFormatError(out_path, "the motion holds NaN values; nothing was written")
    warped = warp_motion(source, trace)
    if edited.num_frames != warped.num_frames or edited.fps != source.fps:
        raise MotionFormatError(out_path, f"the edit has {edited.num_frames} frames at {edited.fps:g} fps, its source "
                                          f"through the trace {warped.num_frames} at {source.fps:g}: not this "
                                          "source's edit, or not its trace")
    return warped


def source_rows(num_frames: int, trace: EditTrace) -> np.ndarray:
    """(frames out,) int: the source frame each output frame shows exactly (a whole-number time at
    every warp, so `resample_linear` and `resample_quaternions` return that frame as it is), or -1
    where it lies between frames. num_frames: the source's frames. Writers take these rows from the
    source file itself, so that retiming changes no number of a frame it does not blend."""
    rows = np.arange(num_frames)
    for warp in trace.warps:
        n = len(rows)
        t = np.clip(np.asarray(warp, np.float64), 0, n - 1)
        i0 = np.clip(np.floor(t).astype(int), 0, max(n - 2, 0))
        i1 = np.minimum(i0 + 1, n - 1)
        w = t - i0
        rows = np.where(w == 0, rows[i0], np.where(w == 1, rows[i1], -1))
    return rows


def changed_joints(before: Motion, after: Motion, tolerance: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Where `after` changed `before`, joint by joint, by `unchanged_frames`' measure: (frames, 22)
    True where a joint's rotation moved by more than `tolerance` (q and -q alike), and (frames,)
    True where the root moved by more than `tolerance` metres. A frame is unchanged where neither
    says so."""
    if before.num_frames != after.num_frames:
        raise ValueError(f"{before.num_frames} frames against {after.num_frames}: warp the source first")
    d_root = np.abs(np.asarray(before.root, np.float64) - np.asarray(after.root, np.float64)).max(-1)
    qa, qb = np.asarray(before.rotations, np.float64), np.asarray(after.rotations, np.float64)
    d_q = np.minimum(np.abs(qa - qb).max(-1), np.abs(qa + qb).max(-1))
    return d_q > tolerance, d_root > tolerance
