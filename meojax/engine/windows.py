"""The transition windows around the keyframes, and the source's important frames inside them.

An edit changes its keyframes and, to move into and out of them, the frames within the transition
window (`Plan.transition_frames` on each side, `infill.base.TRANSITION_SECONDS` unless the edit
asks for another). Inside a window the source's important frames are kept: the frames where a hand
or foot reaches a large extremum over the clip (the paper's rule for frames worth keeping), and the
frames the caller asks to preserve (such as frames edited earlier in a session). An important
frame keeps what makes it important, the limb whose extreme it is: the joints from the pelvis
(its position too) down to that hand or foot (`limb_joints`), held to the source
(`InfillProblem.held`), while the rest of the body moves through it with the edit, so that an arm
raised near a foot's extreme has the whole window to rise in. A preserved frame keeps the whole
pose. The infiller rewrites the rest of the window (`free`); every frame outside every window is
copied bit for bit.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..kinematics.fk import path_joints
from ..skeleton import JOINT_INDEX as J
from ..skeleton import SMPL22

IMPORTANT_RANGE_M = 0.4
"""A hand or foot whose height (or distance from the pelvis) spans this much over the clip has
its extremes kept as important frames."""
IMPORTANT_CLEARANCE = 4
"""Important frames this close to an edited frame are not kept (the edit decides them)."""
IMPORTANT_JOINTS = tuple(J[n] for n in ("left_wrist", "right_wrist", "left_ankle", "right_ankle"))


def limb_joints(joint: int) -> np.ndarray:
    """(22,) bool: what places `joint` relative to the pelvis and poses it: its ancestors from the
    pelvis, itself and its descendants (for an ankle: pelvis, hip, knee, ankle and foot)."""
    out = np.zeros(len(SMPL22.names), bool)
    out[path_joints(SMPL22, [joint])] = True
    below = np.zeros_like(out)
    for child, parent in enumerate(SMPL22.parents):  # parents come before children
        below[child] = parent >= 0 and (parent == joint or below[parent])
    return out | below


@dataclasses.dataclass(frozen=True)
class Window:
    """Which frames of one motion (its own T frames) the infill keeps and which it rewrites."""

    keep: np.ndarray
    """(T,) bool: the keyframes and the preserved frames inside the window."""
    free: np.ndarray
    """(T,) bool: the window's other frames, which the infiller rewrites."""
    held: np.ndarray
    """(T, 22) bool: on the free frames, the joints held to the source: the limb of each
    important frame (`important_holds`)."""
    preserved: list[int]
    """Sorted frames kept from the source inside the window (important or asked for)."""


def dilate(mask: np.ndarray, margin: int) -> np.ndarray:
    """(T,) bool: `mask` widened by `margin` frames on each side, clipped to the clip."""
    idx = np.flatnonzero(mask)
    out = np.zeros_like(mask)
    for f in idx:  # edits touch few frames; ranges are contiguous, so this stays small
        out[max(f - margin, 0): f + margin + 1] = True
    return out


def important_holds(P: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """(T, 22) bool: on frames among `candidates` where a hand or foot reaches a large extremum
    over the clip, that limb's joints (`limb_joints`): its lowest and highest frame relative to the
    pelvis if its height spans at least `IMPORTANT_RANGE_M`, its closest and furthest if its
    horizontal distance from the pelvis does (the paper's rule for frames worth keeping). `P`:
    (T, 22, 3) the source's joint positions."""
    out = np.zeros((len(P), P.shape[1]), bool)
    rel = P - P[:, :1]
    for j in IMPORTANT_JOINTS:
        for signal in (rel[:, j, 1], np.linalg.norm(rel[:, j, [0, 2]], axis=-1)):
            if signal.max() - signal.min() >= IMPORTANT_RANGE_M:
                for f in (int(np.argmin(signal)), int(np.argmax(signal))):
                    if candidates[f]:
                        out[f] |= limb_joints(j)
    return out


def important_frames(P: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """(T,) bool: the frames of `important_holds`."""
    return important_holds(P, candidates).any(-1)


def transition_window(known: np.ndarray, margin: int, P: np.ndarray, preserve=()) -> Window:
    """The window of one motion: its keyframes `known` (T,) widened by `margin` frames; inside it
    the frames of `preserve` kept whole, the limbs of the important frames of its source positions
    `P` (T, 22, 3) held, the rest free."""
    T = len(known)
    window = dilate(known, margin)
    held = important_holds(P, window & ~dilate(known, IMPORTANT_CLEARANCE))
    asked = sorted(f for f in preserve if 0 <= f < T and window[f] and not known[f])
    keep = known.copy()
    keep[asked] = True
    held[keep] = False
    free = window & ~keep
    return Window(keep, free, held, sorted(set(np.flatnonzero(held.any(-1)).tolist()) | set(asked)))


def batch_windows(known: np.ndarray, margins, P_src, preserve) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[list[int]]]:
    """(keep, free, held, preserved) of a padded batch: `known` (B, n) the keyframes, one margin,
    source positions and tuple of frames to preserve per motion; padding frames are neither kept
    nor free."""
    keep, free, preserved = np.zeros(known.shape, bool), np.zeros(known.shape, bool), []
    held = np.zeros(known.shape + (len(SMPL22.names),), bool)
    for b, (margin, P, frames) in enumerate(zip(margins, P_src, preserve)):
        T = len(P)
        w = transition_window(known[b, :T], margin, P, frames)
        keep[b, :T], free[b, :T], held[b, :T] = w.keep, w.free, w.held
        preserved.append(w.preserved)
    return keep, free, held, preserved
