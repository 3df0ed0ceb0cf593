"""The canonical SMPL-22 skeleton: names, tree, rest pose, joint limits, left/right mirror map.

The rest pose follows SMPL's convention (T-pose, Y up, facing +Z, the character's left on +X), so
AMASS axis-angle poses apply to it directly. Bone directions are SMPL's neutral template,
symmetrised; bone lengths, and the placement of the hips and collars around the
spine, are the medians over the Bandai-Namco clips after mapping
(`experiments/measure_bone_lengths.py` recomputes them).
"""

from __future__ import annotations

import dataclasses
from functools import cached_property

import numpy as np

JOINTS: tuple[str, ...] = (
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar",
    "right_collar", "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist",
)
PARENTS: tuple[int, ...] = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19)
JOINT_INDEX = {name: i for i, name in enumerate(JOINTS)}


def _mirror_name(name: str) -> str:
    if name.startswith("left_"):
        return "right_" + name[5:]
    if name.startswith("right_"):
        return "left_" + name[6:]
    return name


MIRROR: tuple[int, ...] = tuple(JOINT_INDEX[_mirror_name(n)] for n in JOINTS)
"""MIRROR[j] is the joint that j becomes when the body is reflected left to right."""

# Rest-pose bone directions (child minus parent) of SMPL's neutral template, left side; the right
# side is the reflection x -> -x and the midline is set to x = 0.
_SMPL_BONES_LEFT: dict[str, tuple[float, float, float]] = {
    "left_hip": (0.0695, -0.0914, -0.0043),
    "spine1": (0.0, 0.1199, -0.0162),
    "left_knee": (0.0345, -0.3819, 0.0161),
    "spine2": (0.0, 0.1360, 0.0174),
    "left_ankle": (-0.0159, -0.4146, -0.0524),
    "spine3": (0.0, 0.0540, 0.0033),
    "left_foot": (0.0329, -0.0603, 0.1190),
    "neck": (0.0, 0.2120, -0.0270),
    "left_collar": (0.0433, 0.1315, -0.0380),
    "head": (0.0, 0.0690, 0.0481),
    "left_shoulder": (0.1277, 0.0223, -0.0054),
    "left_elbow": (0.2607, -0.0110, -0.0208),
    "left_wrist": (0.2476, 0.0087, -0.0019),
}

# Median bone lengths (metres) over the Bandai-Namco clips (experiments/measure_bone_lengths.py).
BONE_LENGTHS: dict[str, float] = {
    "left_hip": 0.0683, "spine1": 0.1574, "left_knee": 0.3908, "spine2": 0.0644,
    "left_ankle": 0.4099, "spine3": 0.0256, "left_foot": 0.1175, "neck": 0.1638,
    "left_collar": 0.1392, "head": 0.0646, "left_shoulder": 0.0535, "left_elbow": 0.2433,
    "left_wrist": 0.2229,
}


# At the two branching joints the Bandai rig's geometry is kept, so that one rigid pelvis (chest)
# fits the source's hips and spine (collars and neck) at once: the median Bandai offset in a frame
# whose y axis runs along the spine bone leaving that joint (experiments/measure_bone_lengths.py).
_BRANCHES_ALONG_SPINE: dict[str, tuple[str, tuple[float, float, float]]] = {
    "left_hip": ("spine1", (0.0647, -0.0219, 0.0)),
    "left_collar": ("neck", (0.0498, 0.1299, -0.0024)),
}


def _along(up: np.ndarray, v: np.ndarray) -> np.ndarray:
    """v given in a frame whose y is `up` (rotated about x only, as the spine tilts forward/back)."""
    up = up / np.linalg.norm(up)
    y, z = up, np.cross(np.array([1.0, 0.0, 0.0]), up)
    return v[0] * np.array([1.0, 0.0, 0.0]) + v[1] * y + v[2] * z


def _rest_offsets() -> np.ndarray:
    offsets = np.zeros((len(JOINTS), 3))
    for j, name in enumerate(JOINTS[1:], start=1):
        left = name.replace("right_", "left_")
        if left in _BRANCHES_ALONG_SPINE:
            spine, v = _BRANCHES_ALONG_SPINE[left]
            d = _along(np.array(_SMPL_BONES_LEFT[spine]), np.array(v))
        else:
            d = np.array(_SMPL_BONES_LEFT[left])
        d = d / np.linalg.norm(d) * BONE_LENGTHS[left]
        if name.startswith("right_"):
            d[0] = -d[0]
        offsets[j] = d
    return offsets


@dataclasses.dataclass(frozen=True, eq=False)
class Skeleton:
    """A static kinematic tree: hashable, so it can be a static argument of jitted functions."""

    names: tuple[str, ...]
    """Joint names; parents come before children."""
    parents: tuple[int, ...]
    """Parent index of each joint, -1 for the root."""
    offsets: tuple[tuple[float, float, float], ...]
    """Rest offset of each joint from its parent in metres (the parent's frame at rest = world)."""

    @property
    def num_joints(self) -> int:
        return len(self.names)

    @cached_property
    def offsets_array(self) -> np.ndarray:
        return np.asarray(self.offsets, np.float64)

    @cached_property
    def rest_positions(self) -> np.ndarray:
        """(joints, 3) world positions in the rest pose with the root at the origin."""
        p = np.zeros((self.num_joints, 3))
        for j, parent in enumerate(self.parents):
            if parent >= 0:
                p[j] = p[parent] + self.offsets_array[j]
        return p

    @cached_property
    def children(self) -> tuple[tuple[int, ...], ...]:
        return tuple(tuple(c for c, p in enumerate(self.parents) if p == j) for j in range(self.num_joints))

    @cached_property
    def leg_length(self) -> float:
        """Hip to ankle, straight (the scale by which root motion is retargeted)."""
        i = self.names.index
        return float(np.linalg.norm(self.offsets_array[i("left_knee")]) + np.linalg.norm(self.offsets_array[i("left_ankle")]))

    def index(self, name: str) -> int:
        return self.names.index(name)

    def __hash__(self):
        return hash((self.names, self.parents, self.offsets))

    def __eq__(self, other):
        return isinstance(other, Skeleton) and (self.names, self.parents, self.offsets) == (other.names, other.parents, other.offsets)


SMPL22 = Skeleton(JOINTS, PARENTS, tuple(tuple(float(x) for x in row) for row in _rest_offsets()))
"""The canonical skeleton every `Motion` lives on."""

FOOT_CONTACT_HEIGHT = 0.042
"""Height (m) of the lowest foot joint (ankle or toe base) when the foot stands on the floor: the
median over Bandai clips of the 5th percentile of that height. Joints are inside the foot, so a
planted foot's joints are above y = 0 by about this much."""

FOOT_CONTACT_MARGIN = 0.03
"""How far (m) above `FOOT_CONTACT_HEIGHT` a foot's lowest joint may be and still touch the floor."""
FOOT_PLANTED_SPEED = 0.5
"""The speed (m/s) under which a foot on the floor counts as planted rather than moving over it."""

FOOT_JOINTS = tuple(JOINT_INDEX[n] for n in ("left_ankle", "right_ankle", "left_foot", "right_foot"))


def foot_planted(lowest, speed):
    """The planted-foot rule: True where a foot's lowest joint (ankle or toe base) is within
    `FOOT_CONTACT_MARGIN` of its planted height and the foot moves slower than
    `FOOT_PLANTED_SPEED`. `lowest` (m) and `speed` (m/s) broadcast; NumPy or JAX arrays alike (the
    engine's foot cleanup and the infill's contact features measure the speed each their own way)."""
    return (lowest < FOOT_CONTACT_HEIGHT + FOOT_CONTACT_MARGIN) & (speed < FOOT_PLANTED_SPEED)


@dataclasses.dataclass(frozen=True)
class JointLimit:
    """How far a joint can rotate in one anatomical direction, in its local frame (SMPL axes).

    The local frame at rest is the world frame of the T-pose: x to the character's left, y up,
    z forward. A right-side joint's axis is the reflection of its left twin's (x -> -x), which flips
    the sign of rotations about y and z.
    """

    axis: tuple[float, float, float]
    """Unit rotation axis in the joint's local frame; positive angle = this direction."""
    limit_deg: float
    """The largest angle from the rest pose in this direction (anatomical range of motion)."""


def _limits_table() -> dict[tuple[str, str], JointLimit]:
    X, Y, Z = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)
    neg = lambda a: tuple(-c for c in a)  # noqa: E731
    # Left side (and midline), positive angle about the axis moves in the named direction.
    # Values: common clinical range-of-motion tables (AAOS), rounded.
    left = {
        ("left_hip", "flex"): (neg(X), 120), ("left_hip", "extend"): (X, 30),
        ("left_hip", "abduct"): (Z, 45), ("left_hip", "adduct"): (neg(Z), 30),
        ("left_hip", "twist_in"): (neg(Y), 40), ("left_hip", "twist_out"): (Y, 45),
        ("left_knee", "flex"): (X, 140), ("left_knee", "extend"): (neg(X), 5),
        ("left_ankle", "flex"): (neg(X), 20), ("left_ankle", "extend"): (X, 50),  # dorsi- / plantar-flexion
        ("left_ankle", "twist_in"): (neg(Z), 35), ("left_ankle", "twist_out"): (Z, 20),  # inversion / eversion
        ("left_collar", "flex"): (neg(Y), 20), ("left_collar", "extend"): (Y, 20),
        ("left_collar", "abduct"): (Z, 30), ("left_collar", "adduct"): (neg(Z), 10),
        ("left_shoulder", "flex"): (neg(Y), 170), ("left_shoulder", "extend"): (Y, 60),
        ("left_shoulder", "abduct"): (Z, 90), ("left_shoulder", "adduct"): (neg(Z), 90),
        ("left_shoulder", "twist_in"): (neg(X), 70), ("left_shoulder", "twist_out"): (X, 90),
        ("left_elbow", "flex"): (neg(Y), 145), ("left_elbow", "extend"): (Y, 5),
        ("left_elbow", "twist_in"): (neg(X), 80), ("left_elbow", "twist_out"): (X, 80),  # pronation / supination
        ("left_wrist", "flex"): (neg(Z), 80), ("left_wrist", "extend"): (Z, 70),  # palm down in the T-pose
        ("left_wrist", "abduct"): (neg(Y), 20), ("left_wrist", "adduct"): (Y, 30),
    }
    midline = {}
    for j, scale in (("spine1", 0.4), ("spine2", 0.3), ("spine3", 0.3), ("neck", 0.5), ("head", 0.5)):
        full = {"flex": 80, "extend": 30, "abduct": 35, "adduct": 35, "twist_in": 45, "twist_out": 45}
        if j in ("neck", "head"):
            full = {"flex": 50, "extend": 60, "abduct": 45, "adduct": 45, "twist_in": 80, "twist_out": 80}
        axes = {"flex": X, "extend": neg(X), "abduct": Z, "adduct": neg(Z), "twist_in": Y, "twist_out": neg(Y)}
        for d, a in axes.items():
            midline[(j, d)] = (a, full[d] * scale)
    table: dict[tuple[str, str], JointLimit] = {}
    for (name, direction), (axis, deg) in left.items():
        table[(name, direction)] = JointLimit(axis, float(deg))
        mirrored = (axis[0], -axis[1], -axis[2])
        table[(name.replace("left_", "right_"), direction)] = JointLimit(mirrored, float(deg))
    for key, (axis, deg) in midline.items():
        table[key] = JointLimit(axis, float(deg))
    return table


JOINT_LIMITS: dict[tuple[str, str], JointLimit] = _limits_table()
"""(joint, direction) -> JointLimit, for the directions of the MEO `rotate` statement."""
