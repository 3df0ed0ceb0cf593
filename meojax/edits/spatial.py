"""Spatial edits: pure functions from a pose (one frame) to an edited pose, batched over frames.

Each works on one pose — `quats (22, 4)`, `root (3,)` — and is `vmap`ped over the frames an edit
covers. They are what the engine calls to turn a resolved plan into keyframes:

- `rotate_toward_limit`: a joint turned about its anatomical axis (in its local frame) a fraction
  of the way from its current angle to its limit, or by exact degrees; a shoulder's flexion,
  extension swing the arm in the sagittal plane whatever its pose (`swing_of`);
- `move_effector`: a wrist, ankle, foot or head moved to a world target by IK (two-bone for limbs,
  damped least squares up the spine for the head), or the pelvis translated (moved down, the
  feet stay where they are: a crouch);
- `hold_effector`: a joint held exactly where `fix` wants it, the body pulled after a limb that
  cannot reach; `hold_foot`: a foot held whole, its ankle there and the foot turned as it was, so
  that the toe stays too; `place_foot`: a foot put down, moved and turned (flat on the floor);
- `mirror_limb`: a limb takes the mirrored local rotations of the opposite limb.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .. import rotations as rot
from ..kinematics import (
    LEFT_ARM,
    LEFT_LEG,
    RIGHT_ARM,
    RIGHT_LEG,
    forward_kinematics,
    limb_reach,
    solve_ik,
    two_bone_ik,
    two_bone_ik_limbs,
)
from ..skeleton import JOINT_INDEX, JOINT_LIMITS, MIRROR, SMPL22

SK = SMPL22
_J = JOINT_INDEX
LIMB_CHAINS = {
    _J["left_wrist"]: LEFT_ARM, _J["right_wrist"]: RIGHT_ARM,
    _J["left_ankle"]: LEFT_LEG, _J["right_ankle"]: RIGHT_LEG,
}
FOOT_TO_ANKLE = {_J["left_foot"]: _J["left_ankle"], _J["right_foot"]: _J["right_ankle"]}
SPINE_UP = tuple(_J[n] for n in ("spine1", "spine2", "spine3", "neck", "head"))


# --------------------------------------------------------------------------- rotations


def joint_angle(quat: jax.Array, axis: jax.Array) -> jax.Array:
    """The signed angle (radians) of a local rotation about `axis`: its twist component."""
    v = quat[1:] @ axis
    return 2.0 * jnp.arctan2(v, quat[0])


def limit_of(joint: str, direction: str) -> tuple[np.ndarray, float]:
    """The joint's axis for `direction` (local frame) and its limit in radians."""
    lim = JOINT_LIMITS[(joint, direction)]
    return np.asarray(lim.axis, np.float32), float(np.deg2rad(lim.limit_deg))


def rotation_delta(quat: jax.Array, axis: jax.Array, limit: float, fraction: jax.Array, degrees: jax.Array) -> jax.Array:
    """How far to turn about `axis`: `fraction` of the way from the current angle to the limit
    (nothing if already past it) when `fraction` > 0, else exactly `degrees`."""
    current = joint_angle(quat, axis)
    toward = jnp.maximum(limit - current, 0.0) * fraction
    return jnp.where(fraction > 0, toward, jnp.deg2rad(degrees))


SHOULDER_SWINGS = {"flex": ((-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)), "extend": ((1.0, 0.0, 0.0), (0.0, 0.0, -1.0))}
"""The left shoulder's swings, in its parent's frame (x the character's left, y up, z forward):
direction -> (plane axis, toward). Flexion and extension turn the arm about the lateral axis (in
the sagittal plane: a hanging arm goes forward or back, a raised one up or down; the joint-limit
table's axis for them, vertical, is the T-pose's, and twisted a hanging arm). An arm lying along
the lateral axis (a T-pose arm) would only twist about it: it swings toward `toward` instead
(forward, back), the two blended by how far the arm lies along the axis (`swing_toward_limit`).
Abduction and adduction keep the table's forward axis, which is the frontal plane's whatever the
arm's pose. The right shoulder's are the mirror images."""


def swing_of(joint: str, direction: str) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(plane axis, toward, the bone's rest direction), float32, in the joint's parent frame, for
    a direction that swings its limb in a plane (`SHOULDER_SWINGS`); None for the others, which
    turn about their fixed local axis."""
    if not joint.endswith("_shoulder") or direction not in SHOULDER_SWINGS:
        return None
    axis, toward = (np.asarray(v, np.float32) for v in SHOULDER_SWINGS[direction])
    rest = SK.offsets_array[SK.children[_J[joint]][0]].astype(np.float32)
    if joint.startswith("right_"):  # the mirror image: the axis is a pseudovector
        axis, toward = axis * np.float32([1, -1, -1]), toward * np.float32([-1, 1, 1])
    return axis, toward, rest / np.linalg.norm(rest)


def swing_angle(d: jax.Array, axis: jax.Array, toward: jax.Array) -> jax.Array:
    """The angle (radians) of the limb direction `d` in the swing's plane, from hanging straight
    down, positive toward `toward` (for flexion: 0 hanging, 90 degrees forward, 180 overhead).
    The arm's part along the plane axis counts as hanging, so that the angle is defined for an
    arm lying along it (0 there too)."""
    return jnp.arctan2(d @ toward, -d[1] + jnp.abs(d @ axis))


def swing_toward_limit(quats, joint, axis, toward, rest, limit, fraction, degrees) -> jax.Array:
    """Swing `joint`'s limb (rest direction `rest`, parent frame) in the plane of `axis`, toward
    `toward` (`SHOULDER_SWINGS`): `fraction` of the way from its current `swing_angle` (measured
    from the rest pose's, as the limits are) to `limit`, or exactly `degrees`, about the plane's
    axis (the arm's part along that axis kept), an arm lying along it turning toward `toward`
    instead."""
    q = quats[joint]
    d = rot.quat_rotate(q, rest)
    current = swing_angle(d, axis, toward) - swing_angle(rest, axis, toward)
    delta = jnp.where(fraction > 0, jnp.maximum(limit - current, 0.0) * fraction, jnp.deg2rad(degrees))
    # about the plane's axis (the arm's part along it kept: a swing in that plane), or, for an arm
    # lying along that axis, which that would only twist, about the axis that carries it toward
    # `toward`; blended by the fourth power of how far it lies along the axis
    across = jnp.cross(d, toward - (toward @ d) * d)
    n = jnp.linalg.norm(across)
    across = jnp.where(n > 1e-6, across / jnp.maximum(n, 1e-6), axis)
    w = (d @ axis) ** 4
    turn = (1.0 - w) * axis + w * across
    turn = turn / jnp.maximum(jnp.linalg.norm(turn), 1e-6)
    return quats.at[joint].set(rot.quat_multiply(rot.axis_angle_to_quat(turn * delta), q))


def rotate_toward_limit(quats: jax.Array, joint, axis: jax.Array, limit: float, fraction, degrees,
                        toward=None, rest=None) -> jax.Array:
    """Turn `joint` (an int; it may be traced) about its local `axis` (see `rotation_delta`); the
    rest of the pose unchanged. With `toward` and `rest` (`swing_of`; both may be traced, a zero
    `toward` meaning none) the limb swings in its plane instead (`swing_toward_limit`)."""
    q = quats[joint]
    delta = rotation_delta(q, axis, limit, fraction, degrees)
    turned = rot.quat_multiply(rot.axis_angle_to_quat(axis * delta), q)
    out = quats.at[joint].set(turned)
    if toward is None:
        return out
    swung = swing_toward_limit(quats, joint, axis, toward, rest, limit, fraction, degrees)
    return jnp.where(jnp.any(toward != 0), swung, out)


# --------------------------------------------------------------------------- IK moves


def _keep_ankles(quats, root, ankles_world):
    """Re-solve both legs so the ankles go back to `ankles_world` (2, 3)."""
    return two_bone_ik_limbs(SK, quats, root, (LEFT_LEG, RIGHT_LEG), ankles_world)


REACH_TOLERANCE_M = 0.01
"""A limb that ends further than this from its target asks the body to help (see `_reach_with_limb`)."""


LEG_BEND_COST = 1e-3
"""What turning a hip or knee costs a hand's reach (m^2 per rad^2; the spine's and arms' 1e-4): the
legs bend only for what the back and arms cannot reach, a hand to the floor, not to the knees."""


def _reach_with_limb(quats, root, joint: int, target):
    """Two-bone IK on the limb; when the target is out of the limb's reach, the pelvis and spine
    (and, for a leg, both legs, the other foot staying where it is) join in by damped least
    squares from that pose, the pelvis free to shift, as a person leans into a high kick or a far
    reach. Returns (quats, root)."""
    chain = LIMB_CHAINS[joint]
    solved = two_bone_ik(SK, quats, root, chain, target)
    is_leg = joint in (_J["left_ankle"], _J["right_ankle"])
    other = {_J["left_ankle"]: _J["right_ankle"], _J["right_ankle"]: _J["left_ankle"],
             _J["left_wrist"]: _J["right_wrist"], _J["right_wrist"]: _J["left_wrist"]}[joint]
    at = (joint, other, _J["left_ankle"], _J["right_ankle"], _J["pelvis"])
    P = dict(zip(at, forward_kinematics(SK, solved, root, joints=at)[1]))
    miss = jnp.linalg.norm(P[joint] - target)
    free_names = ("pelvis", "spine1", "spine2", "spine3")
    if is_leg:
        free_names += ("left_hip", "left_knee", "right_hip", "right_knee", "left_ankle", "right_ankle")
        targets = (jnp.array([joint, other]), jnp.stack([target, P[other]]), jnp.array([1.0, 4.0]))
    else:
        # both arms are free and the other hand is held where it is, so leaning toward one target
        # does not carry the other hand off its own (two hands edited at one frame)
        free_names += tuple(f"{side}_{b}" for side in ("left", "right") for b in ("collar", "shoulder", "elbow"))
        held = (other, _J["left_ankle"], _J["right_ankle"])
        targets = (jnp.array((joint,) + held), jnp.stack([target] + [P[j] for j in held]), jnp.array([1.0, 1.0, 4.0, 4.0]))
    free = jnp.zeros(SK.num_joints, bool).at[jnp.array([_J[n] for n in free_names])].set(True)
    cost = 1e-4
    if not is_leg:  # a hand reaching below the hips: the legs bend too, last (a crouch to the floor), the feet staying
        legs = jnp.zeros(SK.num_joints, bool).at[jnp.array([_J[f"{side}_{b}"] for side in ("left", "right") for b in ("hip", "knee")])].set(True)
        free = free | (legs & (target[1] < P[_J["pelvis"]][1]))
        cost = jnp.where(legs, LEG_BEND_COST, 1e-4)
    helped, helped_root = solve_ik(SK, solved, root, targets, free_joints=free, move_root=True, iterations=20, regularization=cost)
    far = miss > REACH_TOLERANCE_M
    return jnp.where(far, helped, solved), jnp.where(far, helped_root, root)


def _ankle_for_foot(quats, root, joint: int, target: jax.Array) -> tuple[int, jax.Array]:
    """A foot (toe base) goal as its ankle's goal, moved by the same offset; other joints as given."""
    if joint in FOOT_TO_ANKLE:
        ankle = FOOT_TO_ANKLE[joint]
        P = forward_kinematics(SK, quats, root, joints=(ankle, joint))[1]
        return ankle, P[0] + (target - P[1])
    return joint, target


def move_effector(quats: jax.Array, root: jax.Array, joint: int, target: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Put `joint` at the world `target`; returns the new (quats, root).

    Wrists and ankles: two-bone IK on their limb. Feet (toe bases): the ankle moves by the same
    offset. Head: damped least squares on the spine, neck and head. Pelvis: the root moves; moved
    down, both legs re-solve so the feet keep their world positions (a crouch); moved up, it takes
    the feet with it (a jump).
    """
    joint, target = _ankle_for_foot(quats, root, joint, target)
    if joint in LIMB_CHAINS:
        return _reach_with_limb(quats, root, joint, target)
    if joint == _J["head"]:
        free = jnp.zeros(SK.num_joints, bool).at[jnp.array(SPINE_UP)].set(True)
        return solve_ik(SK, quats, root, {joint: target}, free_joints=free, iterations=15)
    if joint == _J["pelvis"]:
        # lowering the pelvis bends the legs: both feet keep their paths over the floor (a
        # crouch, a crouching walk); raising it takes the feet along (a jump)
        ankles = forward_kinematics(SK, quats, root, joints=(_J["left_ankle"], _J["right_ankle"]))[1]
        crouched = _keep_ankles(quats, target, ankles)
        return jnp.where(target[1] < root[1], crouched, quats), target
    raise ValueError(f"joint {SK.names[joint]} is not an effector")


def hold_effector(quats: jax.Array, root: jax.Array, joint: int, target: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Put `joint` exactly at the world `target`, as `fix` asks: its goal is the hard constraint.

    A wrist or ankle beyond its limb's reach pulls the body after it (the root translates, taking
    the other limbs along: contacts the statement did not ask for give way) until the limb
    reaches, then two-bone IK puts it there. A foot moves its ankle by the same offset; the head
    and pelvis move as in `move_effector`, and the root translates the rest of the way. Returns
    (quats, root)."""
    joint, target = _ankle_for_foot(quats, root, joint, target)
    if joint not in LIMB_CHAINS:  # the head, the pelvis: what the spine cannot take up, the whole body does
        quats, root = move_effector(quats, root, joint, target)
        return quats, root + (target - forward_kinematics(SK, quats, root, joints=(joint,))[1][0])
    chain = LIMB_CHAINS[joint]
    reach = limb_reach(SK, chain)
    to_target = target - forward_kinematics(SK, quats, root, joints=chain[:1])[1][0]
    distance = jnp.linalg.norm(to_target)
    root = root + to_target / jnp.maximum(distance, 1e-9) * jnp.maximum(distance - reach, 0.0)
    return two_bone_ik(SK, quats, root, chain, target), root


def hold_foot(quats: jax.Array, root: jax.Array, ankle: int, target: jax.Array, rotation: jax.Array
              ) -> tuple[jax.Array, jax.Array]:
    """A foot held whole, as `fix` of an ankle or a foot asks: the ankle exactly at the world
    `target` (as `hold_effector` puts it), and the foot turned to the world `rotation` (3, 3) it had
    where the hold began, so that the toe stays where it was too (a planted foot does not pivot
    about its ankle). Returns (quats, root)."""
    return _turn_foot(*hold_effector(quats, root, ankle, target), ankle, rotation)


def place_foot(quats: jax.Array, root: jax.Array, ankle: int, target: jax.Array, rotation: jax.Array
               ) -> tuple[jax.Array, jax.Array]:
    """A foot put down, as `place` of an ankle or a foot on the ground asks: the ankle moved to the
    world `target` as `move_effector` moves it (the other foot staying where it is), the foot turned
    to the world `rotation` (3, 3). Returns (quats, root)."""
    return _turn_foot(*move_effector(quats, root, ankle, target), ankle, rotation)


def _turn_foot(quats, root, ankle: int, rotation):
    R = forward_kinematics(SK, quats, root, joints=(SK.parents[ankle],))[0][0]
    local = rot.matrix_to_quat(R.T @ rotation)
    local = jnp.where(jnp.dot(local, quats[ankle]) < 0, -local, local)  # the sign the pose had
    return quats.at[ankle].set(local.astype(quats.dtype)), root


# --------------------------------------------------------------------------- mirroring

_REFLECT = np.array([1.0, 1.0, -1.0, -1.0], np.float32)


def mirror_limb(quats: jax.Array, joints) -> jax.Array:
    """Each of `joints` (a tuple, or an int array: it may be traced) takes the reflected local
    rotation of its opposite joint."""
    idx = jnp.asarray(joints)
    src = jnp.asarray(MIRROR)[idx]
    return quats.at[idx].set(quats[src] * _REFLECT)
