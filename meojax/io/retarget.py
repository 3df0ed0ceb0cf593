"""Retargeting: a motion on any humanoid skeleton -> the canonical SMPL-22 skeleton.

Every canonical bone takes the world direction of its counterpart in the source (exactly, for bones
whose joints are mapped), and every joint keeps the source joint's twist: the source's world rotation
is carried over through a fixed calibration (the rotation that takes the source's rest pose onto
the canonical T-pose), then swung so the bone points where the source bone points. Joints with
several children (pelvis, chest) take the best fit of all their bones (Wahba's problem). The root
moves by the source's pelvis path scaled by the ratio of leg lengths, and the lowest foot keeps the
source's height above the floor on every frame (the floor is y = 0, a planted foot's lowest
joint at `FOOT_CONTACT_HEIGHT`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import numpy as np

from ..kinematics.reference import forward_kinematics_np, matrix_to_quat_np
from ..motion import Motion, motion_from_arrays
from ..skeleton import FOOT_CONTACT_HEIGHT, JOINTS, SMPL22


class SkeletonError(ValueError):
    """A source skeleton that cannot be retargeted; the loader names the file."""


@dataclasses.dataclass(frozen=True)
class SourceMotion:
    """A motion on a source skeleton, already through the source's own forward kinematics."""

    names: tuple[str, ...]
    """Source joint names (End Sites included, as ``"<joint>/End Site"``)."""
    parents: tuple[int, ...]
    """Parent of each source joint, -1 for the root."""
    rest_positions: np.ndarray
    """(J, 3) world positions with every local rotation the identity (the file's rest pose)."""
    world_rotations: np.ndarray
    """(T, J, 3, 3) world rotation of every source joint."""
    world_positions: np.ndarray
    """(T, J, 3) world position of every source joint, in source units, y up."""
    fps: float
    """Frames per second."""


@dataclasses.dataclass(frozen=True)
class RetargetReport:
    """How faithful a retargeting was (computed on the result, against the source)."""

    bone_angle_mean_deg: float
    """Mean angle between each source bone's world direction and the retargeted bone's, over the
    canonical bones whose two joints are both mapped to distinct source joints."""
    bone_angle_max_deg: float
    """The worst such angle over all bones and frames."""
    scale: float
    """Source units -> metres applied to the root path."""
    contact_height_mean_m: float
    """Mean height of the canonical foot joints (the lowest of each foot) on frames where the
    source foot touches the floor (>0: floating, <0: sinking), relative to the source's."""
    contact_height_max_m: float
    """Largest absolute such difference."""


def wahba(src: np.ndarray, dst: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Rotations R (..., 3, 3) minimising sum_k w_k |R src_k - dst_k|^2; src, dst (..., K, 3)."""
    B = np.einsum("k,...ki,...kj->...ij", weights, dst, src)
    U, _, Vt = np.linalg.svd(B)
    d = np.sign(np.linalg.det(U @ Vt))
    D = np.ones(U.shape[:-1])
    D[..., -1] = np.where(d == 0, 1.0, d)
    return (U * D[..., None, :]) @ Vt


def swing(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest rotations (..., 3, 3) taking unit directions a onto b."""
    v = np.cross(a, b)
    c = np.sum(a * b, -1)
    K = np.zeros(v.shape + (3,))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    # Rodrigues with (1 - c) / s^2 = 1 / (1 + c); antiparallel bones (c = -1) do not occur after calibration
    f = 1.0 / np.maximum(1.0 + c, 1e-9)
    return np.eye(3) + K + (K @ K) * f[..., None, None]


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _effective_children(j: int, mapped: Sequence[int | None], rest: np.ndarray, _from: int | None = None) -> list[int]:
    """Canonical descendants of j whose source joints give j a bone direction: looking through
    joints that are unmapped or sit exactly on j in the source (a bone of zero length)."""
    origin = mapped[j] if _from is None else _from
    out = []
    for c in SMPL22.children[j]:
        if mapped[c] is not None and np.linalg.norm(rest[mapped[c]] - rest[origin]) > 1e-9:
            out.append(c)
        else:
            out.extend(_effective_children(c, mapped, rest, origin))
    return out


_HINGES = (("left_hip", "left_knee", "left_ankle"), ("right_hip", "right_knee", "right_ankle"),
           ("left_shoulder", "left_elbow", "left_wrist"), ("right_shoulder", "right_elbow", "right_wrist"))
_MIN_HINGE_SPREAD = np.deg2rad(5.0)


def _rotvec_np(R: np.ndarray) -> np.ndarray:
    q = matrix_to_quat_np(R)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2 * np.arctan2(s, q[..., :1])
    return q[..., 1:] * np.where(s > 1e-9, angle / np.maximum(s, 1e-9), 2.0)


def _about(axis: np.ndarray, angle: float) -> np.ndarray:
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _align_hinges(W: np.ndarray, rest_can: np.ndarray) -> None:
    """Fix the twist of each limb so its hinge (knee, elbow) bends about the canonical flexion axis.

    The calibration from the rest pose fixes a bone's twist only up to the source rig's convention
    (Bandai's right limbs, for one, are turned half a turn from its left ones). A knee or elbow
    bends about one axis, so the clip itself shows that axis: the direction along which the hinge's
    rotation vector varies most (a constant offset, such as a rest pose bent differently from
    ours, does not count), signed toward the side it bends furthest. Both bones of the limb turn
    about their own rest direction by the angle that brings that axis onto the canonical flexion
    axis; bone directions and world positions do not change. Clips whose hinge hardly moves
    (spread under 5 degrees) keep the calibration.
    """
    from ..skeleton import JOINT_LIMITS

    idx = JOINTS.index
    for upper, mid, end in _HINGES:
        u, m, e = idx(upper), idx(mid), idx(end)
        rv = _rotvec_np(np.swapaxes(W[:, u], -1, -2) @ W[:, m])
        r = _unit(rest_can[e] - rest_can[m])
        rv = rv - np.outer(rv @ r, r)
        centred = rv - rv.mean(0)
        if len(rv) < 3 or np.sqrt(np.linalg.eigvalsh(centred.T @ centred / len(rv))[-1]) < _MIN_HINGE_SPREAD:
            continue
        a = np.linalg.eigh(centred.T @ centred)[1][:, -1]
        p = rv @ a
        if abs(np.percentile(p, 95)) < abs(np.percentile(p, 5)):
            a = -a
        flex = np.asarray(JOINT_LIMITS[(mid, "flex")].axis)
        flex = _unit(flex - r * (flex @ r))
        beta = np.arctan2(np.cross(flex, a) @ r, flex @ a)  # the turn about r taking flex onto a
        r_upper = _unit(rest_can[m] - rest_can[u])
        W[:, u] = W[:, u] @ _about(r_upper, beta)
        W[:, m] = W[:, m] @ _about(r, beta)


def retarget(source: SourceMotion, joint_map: Mapping[str, str | None], scale: float | None = None,
             refloor: bool = True) -> tuple[Motion, RetargetReport]:
    """Retarget `source` onto SMPL-22. `joint_map`: SMPL joint -> source joint name (or None).
    refloor: move the floor to y = 0 from the feet (off for files already on the canonical skeleton)."""
    sk = SMPL22
    index = {n: i for i, n in enumerate(source.names)}
    mapped = [index[joint_map[n]] if joint_map.get(n) is not None else None for n in JOINTS]
    src_children = {j: [c for c, p in enumerate(source.parents) if p == j] for j in range(len(source.names))}
    R_src, P_src, rest = source.world_rotations, source.world_positions, source.rest_positions
    T = R_src.shape[0]
    rest_can = sk.rest_positions

    if scale is None:
        def leg(side):
            h, k, a = (rest[mapped[JOINTS.index(f"{side}_{b}")]] for b in ("hip", "knee", "ankle"))
            return np.linalg.norm(k - h) + np.linalg.norm(a - k)
        legs = 0.5 * (leg("left") + leg("right"))
        if not legs > 1e-9 * max(np.abs(rest).max(), 1.0):
            raise SkeletonError("its legs have no length in the rest pose (the hip, knee and ankle OFFSETs are zero)")
        scale = sk.leg_length / legs

    # Calibration: G[j] takes the source joint's rest frame to the canonical T-pose frame.
    G: list[np.ndarray | None] = [None] * sk.num_joints
    for j in range(sk.num_joints):
        s = mapped[j]
        if s is None:
            continue
        kids = _effective_children(j, mapped, rest)
        if kids:
            v = _unit(np.stack([rest[mapped[c]] - rest[s] for c in kids]))
            r = _unit(np.stack([rest_can[c] - rest_can[j] for c in kids]))
            G[j] = swing(v[0], r[0]) if len(kids) == 1 else wahba(v, r, np.ones(len(kids)))
        else:
            # a leaf: align the source's own continuation (first non-zero child offset) with the
            # canonical bone's continuation; without one, inherit the nearest mapped ancestor's calibration
            cont = next((rest[c] - rest[s] for c in src_children[s] if np.linalg.norm(rest[c] - rest[s]) > 1e-9), None)
            p = sk.parents[j]
            while p >= 0 and G[p] is None:
                p = sk.parents[p]
            if cont is None:
                G[j] = G[p] if p >= 0 else np.eye(3)
            else:
                r = np.array([0.0, 1.0, 0.0]) if JOINTS[j] == "head" else _unit(rest_can[j] - rest_can[sk.parents[j]])
                G[j] = swing(_unit(cont), r)

    W = np.zeros((T, sk.num_joints, 3, 3))
    for j in range(sk.num_joints):
        s = mapped[j]
        if s is None:
            W[:, j] = W[:, sk.parents[j]]
            continue
        W_ref = R_src[:, s] @ G[j].T
        kids = _effective_children(j, mapped, rest)
        if len(kids) >= 2:
            d = _unit(np.stack([P_src[:, mapped[c]] - P_src[:, s] for c in kids], 1))
            r = _unit(np.stack([rest_can[c] - rest_can[j] for c in kids]))
            w = np.linalg.norm(np.stack([rest_can[c] - rest_can[j] for c in kids]), axis=-1)
            W[:, j] = wahba(np.broadcast_to(r, d.shape), d, w)
        elif len(kids) == 1:
            c = kids[0]
            d = _unit(P_src[:, mapped[c]] - P_src[:, s])
            r = _unit(rest_can[c] - rest_can[j])
            W[:, j] = swing(_unit(np.einsum("tij,j->ti", W_ref, r)), d) @ W_ref
        else:
            W[:, j] = W_ref

    _align_hinges(W, rest_can)

    L = np.empty_like(W)
    L[:, 0] = W[:, 0]
    for j in range(1, sk.num_joints):
        L[:, j] = np.swapaxes(W[:, sk.parents[j]], -1, -2) @ W[:, j]

    root = P_src[:, mapped[0]] * scale
    _, P_can = forward_kinematics_np(sk, L, root)
    feet = [[JOINTS.index(f"{side}_{b}") for b in ("ankle", "foot")] for side in ("left", "right")]
    src_feet = [[mapped[f] for f in pair if mapped[f] is not None] for pair in feet]
    h_src = np.stack([P_src[:, pair, 1].min(1) for pair in src_feet], 1) * scale  # (T, 2) lowest point of each foot
    h_can = np.stack([P_can[:, pair, 1].min(1) for pair in feet], 1)
    lift = h_src.min(1) - h_can.min(1)
    # the source's floor may not be at y = 0, nor its foot joints at our height above the floor
    floor_shift = FOOT_CONTACT_HEIGHT - np.percentile(h_src.min(1), 5) if refloor else 0.0
    h_src = h_src + floor_shift
    lift = lift + floor_shift
    root = root + lift[:, None] * np.array([0.0, 1.0, 0.0])
    P_can = P_can + lift[:, None, None] * np.array([0.0, 1.0, 0.0])
    h_can = h_can + lift[:, None]

    # report: bone directions against the source, foot heights on the source's contact frames
    angles = []
    for j in range(sk.num_joints):
        if mapped[j] is None:
            continue
        # bones present in both skeletons: a canonical bone whose two joints are distinct in the source
        for c in _effective_children(j, mapped, rest):
            if sk.parents[c] != j:
                continue
            d_src = _unit(P_src[:, mapped[c]] - P_src[:, mapped[j]])
            d_can = _unit(P_can[:, c] - P_can[:, j])
            angles.append(np.degrees(np.arccos(np.clip(np.sum(d_src * d_can, -1), -1, 1))))
    angles = np.concatenate(angles)
    floor = np.percentile(h_src, 5)
    vel = np.zeros_like(h_src)
    for k, pair in enumerate(src_feet):
        p = P_src[:, pair].mean(1) * scale
        vel[1:, k] = np.linalg.norm(np.diff(p, axis=0), axis=-1) * source.fps
    contact = (h_src < floor + 0.03) & (vel < 0.3)
    diff = (h_can - h_src)[contact] if contact.any() else np.zeros(1)
    report = RetargetReport(float(angles.mean()), float(angles.max()), float(scale), float(diff.mean()), float(np.abs(diff).max()))
    return motion_from_arrays(root, matrix_to_quat_np(L), source.fps), report
