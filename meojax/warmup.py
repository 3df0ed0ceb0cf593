"""`meojax warmup`: compile the edit kernels for the common clip lengths ahead of time.

The kernels an edit runs depend on the clip's length bucket (`engine.length_bucket`), its frame
rate and the batch size, not on the clip itself. Warming up runs real edits (a hand or a foot
moved at one frame: the statement kinds most programs use) on a standing clip of each bucket, one
clip at a time, with the kernel store on (`meojax.kernels`), so that later edits of clips of those
lengths only load what was compiled here.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

import numpy as np

from .infill.config import EDIT_INFILL

log = logging.getLogger(__name__)
EFFECTORS = ("right_ankle", "left_ankle", "right_wrist", "left_wrist")


def standing_clip(frames: int, fps: float):
    """A clip of `frames` frames standing in the rest pose, feet on the floor."""
    from .motion import Motion
    from .skeleton import FOOT_CONTACT_HEIGHT, SMPL22

    rest = SMPL22.rest_positions
    root = np.tile([0.0, FOOT_CONTACT_HEIGHT - rest[:, 1].min(), 0.0], (frames, 1)).astype(np.float32)
    q = np.zeros((frames, SMPL22.num_joints, 4), np.float32)
    q[..., 0] = 1.0
    return Motion(root, q, fps)


def buckets(frames) -> list[int]:
    """The length buckets (`engine.length_bucket`) that clips of these lengths fall in, sorted."""
    from .engine import length_bucket

    return sorted({length_bucket(max(int(f), 2)) for f in frames})


def warmup(frames, *, fps: float = 30.0, infill=EDIT_INFILL, effectors=EFFECTORS,
           progress: Callable[[int, int, str], None] | None = None) -> list[int]:
    """Run the warm-up edits for clips of `frames` lengths; the buckets warmed up, sorted. Each
    step is logged (logger "meojax.warmup", INFO) and, given `progress`, reported to it as
    `progress(done, total, text)` before it runs, and once more when all are done (done == total);
    nothing is printed (`meojax warmup` shows these lines)."""
    from .engine import apply

    warmed = buckets(frames)
    total, done = len(warmed) * len(effectors), 0

    def report(text: str) -> None:
        log.info(text)
        if progress is not None:
            progress(done, total, text)

    for n in warmed:
        clip = standing_clip(n, fps)
        for joint in effectors:
            report(f"warming up: {n}-frame clips, moving the {joint.replace('_', ' ')}")
            apply(f"load motion_0\ntranslate {joint} up by 10cm at frame {n // 2}\nsave motion_1", clip, infill=infill)
            done += 1
    report(f"ready: the edit kernels for {', '.join(map(str, warmed))}-frame clips at {fps:g} fps")
    return warmed
