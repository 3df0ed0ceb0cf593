"""Foot skating: how often a foot that stands on the floor slides along it.

Each foot is its ankle and its toe-base joint (`left_ankle`, `left_foot`; right alike). A foot is in
contact between two consecutive frames when its lowest joint is within `height` of the floor (y = 0)
in both; it skates when that joint's horizontal speed between the two frames exceeds
`speed_threshold`. The score is the fraction of contact (foot, frame pair) steps that skate.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..skeleton import FOOT_CONTACT_HEIGHT, FOOT_CONTACT_MARGIN, JOINT_INDEX

CONTACT_HEIGHT_M = FOOT_CONTACT_HEIGHT + FOOT_CONTACT_MARGIN
"""Default contact height (0.072 m): a foot's lowest joint below this is on the floor (the
skeleton's contact rule, which the editor and the infill's contact features use too)."""

SKATE_SPEED_M_S = 0.075
"""Default skating speed: 2.5 mm of horizontal travel per frame at 30 fps, the usual foot-sliding
tolerance for mocap; given as a speed so that it means the same at any frame rate."""

_FEET = (
    (JOINT_INDEX["left_ankle"], JOINT_INDEX["left_foot"]),
    (JOINT_INDEX["right_ankle"], JOINT_INDEX["right_foot"]),
)


def contact_steps(
    p: ArrayLike, fps: float, *, height: float = CONTACT_HEIGHT_M
) -> tuple[np.ndarray, np.ndarray]:
    """Per foot and frame pair: whether it is in contact, and its lowest joint's horizontal speed.

    `p` is (frames, 22, 3); returns two (frames - 1, 2) arrays (feet: left, right), a boolean
    contact mask and the speed in m/s. The lowest joint is chosen on the pair's mean height, so the
    speed is one joint's, not a jump between the ankle and the toe.
    """
    p = np.asarray(p, np.float64)
    if p.ndim != 3 or p.shape[1:] != (len(JOINT_INDEX), 3):
        raise ValueError(f"foot skating needs positions (frames, 22, 3), got {p.shape}")
    feet = p[:, np.array(_FEET)]  # (frames, 2 feet, 2 joints, 3)
    y = feet[..., 1]
    pair_height = 0.5 * (y[1:] + y[:-1])  # (frames - 1, 2, 2)
    lowest = np.argmin(pair_height, axis=-1)[..., None]
    step = np.take_along_axis(feet[1:] - feet[:-1], lowest[..., None], axis=-2)[..., 0, :]
    speed = np.hypot(step[..., 0], step[..., 2]) * float(fps)
    contact = (y[1:].min(-1) < height) & (y[:-1].min(-1) < height)
    return contact, speed


def foot_skate(
    p: ArrayLike, fps: float, *, height: float = CONTACT_HEIGHT_M, speed_threshold: float = SKATE_SPEED_M_S
) -> float:
    """Fraction of contact steps (foot x frame pair) whose foot slides faster than `speed_threshold`.

    `p` is (frames, 22, 3) with the floor at y = 0 (as every `Motion` is loaded); `height` (m) is
    the contact height for a foot's lowest joint, `speed_threshold` (m/s) the horizontal speed above
    which a contact step counts as sliding. 0.0 for a motion that never touches the floor.
    """
    contact, speed = contact_steps(p, fps, height=height)
    n = int(contact.sum())
    if n == 0:
        return 0.0
    return float((contact & (speed > speed_threshold)).sum() / n)
