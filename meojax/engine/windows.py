"""The transition windows around the keyframes, and the source's important frames inside them.

An edit changes its keyframes and, to move into and out of them, the frames within the transition
window (`Plan.transition_frames` on each side, `infill.base.TRANSITION_SECONDS` unless the edit
asks for another). Inside a window the source's important frames are kept as they are: the frames
where a hand or foot reaches a large extremum over the clip (the paper's rule for frames worth
keeping), and the frames the caller asks to preserve (such as frames edited earlier in a
session). The infiller rewrites the rest of the window (`free`); every frame outside every window
is copied bit for bit.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..skeleton import JOINT_INDEX as J

IMPORTANT_RANGE_M = 0.4
"""A hand or foot whose height (or distance from the pelvis) spans this much over the clip has
its extremes kept as important frames."""
IMPORTANT_CLEARANCE = 4
"""Important frames this close to an edited frame are not kept (the edit decides them)."""
IMPORTANT_JOINTS = tuple(J[n] for n in ("left_wrist", "right_wrist", "left_ankle", "right_ankle"))


@dataclasses.dataclass(frozen=True)
class Window:
    """Which frames of one motion (its own T frames) the infill keeps and which it rewrites."""

    keep: np.ndarray
    """(T,) bool: the keyframes and the preserved frames inside the window."""
    free: np.ndarray
    """(T,) bool: the window's other frames, which the infiller rewrites."""
    preserved: list[int]
    """Sorted frames kept from the source inside the window (important or asked for)."""


def dilate(mask: np.ndarray, margin: int) -> np.ndarray:
    """(T,) bool: `mask` widened by `margin` frames on each side, clipped to the clip."""
    idx = np.flatnonzero(mask)
    out = np.zeros_like(mask)
    for f in idx:  # edits touch few frames; ranges are contiguous, so this stays small
        out[max(f - margin, 0): f + margin + 1] = True
    return out


def important_frames(P: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """Frames among `candidates` where a hand or foot reaches a large extremum over the clip: its
    lowest and highest frame relative to the pelvis if its height spans at least
    `IMPORTANT_RANGE_M`, its closest and furthest if its horizontal distance from the pelvis does
    (the paper's rule for frames worth keeping). `P`: (T, 22, 3) the source's joint positions."""
    out = np.zeros(len(P), bool)
    rel = P - P[:, :1]
    for j in IMPORTANT_JOINTS:
        for signal in (rel[:, j, 1], np.linalg.norm(rel[:, j, [0, 2]], axis=-1)):
            if signal.max() - signal.min() >= IMPORTANT_RANGE_M:
                for f in (int(np.argmin(signal)), int(np.argmax(signal))):
                    out[f] |= bool(candidates[f])
    return out


def transition_window(known: np.ndarray, margin: int, P: np.ndarray, preserve=()) -> Window:
    """The window of one motion: its keyframes `known` (T,) widened by `margin` frames, the
    important frames of its source positions `P` (T, 22, 3) and the frames of `preserve` inside
    it kept, the rest of it free."""
    T = len(known)
    window = dilate(known, margin)
    important = important_frames(P, window & ~dilate(known, IMPORTANT_CLEARANCE))
    kept = sorted(set(np.flatnonzero(important).tolist()) | {f for f in preserve if 0 <= f < T and window[f] and not known[f]})
    keep = known.copy()
    keep[kept] = True
    return Window(keep, window & ~keep, kept)


def batch_windows(known: np.ndarray, margins, P_src, preserve) -> tuple[np.ndarray, np.ndarray, list[list[int]]]:
    """(keep, free, preserved) of a padded batch: `known` (B, n) the keyframes, one margin, source
    positions and tuple of frames to preserve per motion; padding frames are neither kept nor free."""
    keep, free, preserved = np.zeros(known.shape, bool), np.zeros(known.shape, bool), []
    for b, (margin, P, frames) in enumerate(zip(margins, P_src, preserve)):
        T = len(P)
        w = transition_window(known[b, :T], margin, P, frames)
        keep[b, :T], free[b, :T] = w.keep, w.free
        preserved.append(w.preserved)
    return keep, free, preserved
