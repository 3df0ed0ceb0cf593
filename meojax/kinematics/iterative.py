"""Iterative IK for several position targets at once: Levenberg-Marquardt on axis-angle offsets.

The unknowns are one axis-angle offset per free joint, applied in the joint's local frame
(q_j = q_input_j * exp(theta_j)), and optionally a root translation. The cost is

    sum_k w_k |p_k(theta, root) - target_k|^2 + sum_j lambda_j |theta_j|^2 + lambda_root |d_root|^2,

so the regulariser pulls toward the input pose exactly (theta = 0 is the input), and a target out
of reach ends at the weighted least-squares compromise. Pins are targets at a joint's current
position (`pin_targets`).

Each iteration costs one forward-kinematics pass: the Jacobian is the geometric one (a joint's
world rotation axis crossed with the lever to each target, times the SO(3) right Jacobian of its
axis-angle offset), which equals `jax.jacfwd` of FK (tested) without pushing 69 tangents through
the tree, and the damped normal equations are solved by Woodbury in the small space of target
coordinates. The iterations are a `lax.fori_loop` with the usual accept/reject damping schedule,
so the solve is jittable, vmappable over frames and differentiable with respect to the targets.
"""

from __future__ import annotations

from typing import Mapping, NamedTuple

import jax
import jax.numpy as jnp
import jax.scipy.linalg
import numpy as np

from .. import rotations as rot
from ..skeleton import Skeleton
from .fk import forward_kinematics


class IKTargets(NamedTuple):
    """Position targets for `solve_ik` (a pytree: vmap over frames with in_axes=0)."""

    joints: jax.Array
    """Int[Array, "targets"] joint indices."""
    positions: jax.Array
    """Float[Array, "targets 3"] world positions in metres."""
    weights: jax.Array
    """Float[Array, "targets"] relative weights of the squared position errors."""


def ik_targets(targets, weights=None) -> IKTargets:
    """Normalise targets: a mapping {joint index: (3,) position}, a tuple (joints (K,),
    positions (K, 3)[, weights (K,)]), or an `IKTargets`. `weights`: scalar, (K,) or None (= 1)."""
    if isinstance(targets, IKTargets):
        joints, positions, w = targets
    elif isinstance(targets, Mapping):
        joints = jnp.asarray(list(targets.keys()), jnp.int32)
        positions = jnp.stack([jnp.asarray(p) for p in targets.values()])
        w = None
    else:
        joints, positions, *rest = targets
        w = rest[0] if rest else None
    joints = jnp.asarray(joints, jnp.int32)
    positions = jnp.asarray(positions)
    if weights is not None:
        w = weights
    w = jnp.ones((), positions.dtype) if w is None else jnp.asarray(w, positions.dtype)
    w = jnp.broadcast_to(w, joints.shape)
    return IKTargets(joints, positions, w)


def pin_targets(skeleton: Skeleton, quats: jax.Array, root: jax.Array, joints, weight: float = 1.0) -> IKTargets:
    """Targets that hold `joints` (static sequence of indices) where they are in this pose."""
    joints = jnp.asarray(tuple(joints), jnp.int32)
    _, P = forward_kinematics(skeleton, quats, root)
    return IKTargets(joints, P[joints], jnp.full(joints.shape, weight, P.dtype))


def merge_targets(*targets) -> IKTargets:
    """Concatenate several target sets (each anything `ik_targets` accepts)."""
    parts = [ik_targets(t) for t in targets]
    return IKTargets(*(jnp.concatenate([p[i] for p in parts]) for i in range(3)))


def _skew(v):
    """(..., 3) -> (..., 3, 3) with skew(a) @ b = a x b."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    o = jnp.zeros_like(x)
    return jnp.stack([jnp.stack([o, -z, y], -1), jnp.stack([z, o, -x], -1), jnp.stack([-y, x, o], -1)], -2)


def _right_jacobian(theta):
    """SO(3) right Jacobian (..., 3, 3): Exp(theta + d) = Exp(theta) Exp(J_r(theta) d) to first order."""
    t2 = jnp.sum(theta * theta, -1)[..., None, None]
    small = t2 < 1e-6
    t2s = jnp.where(small, 1.0, t2)
    t = jnp.sqrt(t2s)
    a = jnp.where(small, 0.5 - t2 / 24.0, (1.0 - jnp.cos(t)) / t2s)
    b = jnp.where(small, 1.0 / 6.0 - t2 / 120.0, (t - jnp.sin(t)) / (t2s * t))
    K = _skew(theta)
    return jnp.eye(3, dtype=theta.dtype) - a * K + b * (K @ K)


def _ancestry(skeleton: Skeleton) -> np.ndarray:
    """(joints, joints) bool: [k, j] when joint j is k or one of k's ancestors (j moves k)."""
    table = np.eye(skeleton.num_joints, dtype=bool)
    for k, parent in enumerate(skeleton.parents):
        if parent >= 0:
            table[k] |= table[parent]
    return table


def _pose(quats, root, x):
    """Rotations q * exp(theta) and the root moved by the last three unknowns."""
    theta = x[:-3].reshape(-1, 3)
    return rot.quat_normalize(rot.quat_multiply(quats, rot.axis_angle_to_quat(theta))), root + x[-3:]


def _linearize(skeleton: Skeleton, quats, root, x, joints, goal, sqrt_w, free, prior):
    """Residuals (3K,), their Jacobian (3K, 3J + 3) and the cost at the unknowns x (one FK).

    d p_k / d theta_j = -skew(p_k - p_j) R_world_j J_r(theta_j) for every joint j that moves k;
    d p_k / d root = I.
    """
    J, K = skeleton.num_joints, goal.shape[0]
    R_world, P = forward_kinematics(skeleton, *_pose(quats, root, x))
    p = P[joints]
    r = ((p - goal) * sqrt_w[:, None]).reshape(-1)
    moves = jnp.asarray(_ancestry(skeleton), x.dtype)[joints]  # (K, J)
    lever = _skew(p[:, None, :] - P[None, :, :])  # (K, J, 3, 3)
    axes = R_world @ _right_jacobian(x[: 3 * J].reshape(J, 3))  # (J, 3, 3)
    blocks = -jnp.einsum("kjab,jbc->kjac", lever, axes) * (moves * sqrt_w[:, None])[..., None, None]
    jac_theta = blocks.transpose(0, 2, 1, 3).reshape(3 * K, 3 * J)
    jac_root = jnp.broadcast_to(jnp.eye(3, dtype=x.dtype), (K, 3, 3)) * sqrt_w[:, None, None]
    jac = jnp.concatenate([jac_theta, jac_root.reshape(3 * K, 3)], axis=1) * free
    return r, jac, jnp.dot(r, r) + jnp.dot(prior * x, x)


def solve_ik(
    skeleton: Skeleton,
    quats: jax.Array,
    root: jax.Array,
    targets,
    *,
    weights=None,
    free_joints: jax.Array | None = None,
    move_root: bool = False,
    iterations: int = 20,
    damping: float = 0.1,
    regularization=1e-4,
    root_regularization: float = 1e-2,
) -> tuple[jax.Array, jax.Array]:
    """Move joints to position targets, keeping the pose near the input.

    Args:
      skeleton: static skeleton.
      quats: Float[Array, "joints 4"] input local rotations (w, x, y, z).
      root: Float[Array, "3"] input root position.
      targets: {joint: Float[Array, "3"]}, (joints Int[Array, "targets"], positions
        Float[Array, "targets 3"][, weights Float[Array, "targets"]]) or `IKTargets`.
      weights: optional scalar or Float[Array, "targets"], overriding the targets' weights.
      free_joints: Bool[Array, "joints"] which joints may rotate (default: all, the pelvis's world
        orientation included); the others keep their input rotation exactly.
      move_root: static; whether the root may translate.
      iterations: static number of damped Gauss-Newton steps.
      damping: initial Levenberg-Marquardt damping (m^2 per rad^2); it adapts per step.
      regularization: scalar or Float[Array, "joints"], the cost of rotating a joint away from its
        input, in m^2 per rad^2 (1e-4: one radian costs as much as one centimetre of error).
      root_regularization: the cost per m^2 of moving the root (when `move_root`).

    Returns:
      (Float[Array, "joints 4"] rotations, Float[Array, "3"] root).
    """
    targets = ik_targets(targets, weights)
    dtype = quats.dtype
    J = skeleton.num_joints
    quats_in = quats
    quats = rot.quat_normalize(quats)
    root = jnp.asarray(root, dtype)
    is_free = jnp.ones((J,), bool) if free_joints is None else jnp.asarray(free_joints, bool)
    # unknowns x = [theta (joints * 3), root offset (3)]; prior = the regulariser's diagonal
    prior = jnp.concatenate([
        jnp.repeat(jnp.broadcast_to(jnp.asarray(regularization, dtype), (J,)), 3),
        jnp.full((3,), root_regularization if move_root else 1.0, dtype),
    ])
    free = jnp.concatenate([jnp.repeat(is_free.astype(dtype), 3), jnp.full((3,), 1.0 if move_root else 0.0, dtype)])
    sqrt_w = jnp.sqrt(jnp.maximum(targets.weights.astype(dtype), 0.0))
    goal = targets.positions.astype(dtype)
    K = goal.shape[0]

    def linearize(x):
        return _linearize(skeleton, quats, root, x, targets.joints, goal, sqrt_w, free, prior)

    def step(_, state):
        # evaluate the candidate, keep it if it lowers the cost, then propose the next one
        x, r, jac, c, mu, x_try = state
        r_try, jac_try, c_try = linearize(x_try)
        better = jnp.isfinite(c_try) & (c_try < c)
        keep = lambda new, old: jnp.where(better, new, old)  # noqa: E731
        x, r, jac, c = keep(x_try, x), keep(r_try, r), keep(jac_try, jac), keep(c_try, c)
        mu = jnp.clip(jnp.where(better, mu / 3.0, mu * 4.0), 1e-7, 1e4)
        # (D + J^T J)^-1 g by Woodbury, D = prior + mu: a (3K, 3K) solve instead of (3J+3)^2
        g = jac.T @ r + prior * x
        inv_d = 1.0 / (prior + mu)
        S = jnp.eye(3 * K, dtype=dtype) + (jac * inv_d) @ jac.T
        inner = jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(S), jac @ (inv_d * g))
        dx = -(inv_d * g - inv_d * (jac.T @ inner)) * free
        return x, r, jac, c, mu, x + dx

    n = 3 * J + 3
    zeros = jnp.zeros((n,), dtype)
    state = (zeros, jnp.zeros((3 * K,), dtype), jnp.zeros((3 * K, n), dtype), jnp.asarray(jnp.inf, dtype),
             jnp.asarray(3.0 * damping, dtype), zeros)
    x = jax.lax.fori_loop(0, iterations + 1, step, state)[0]
    q, new_root = _pose(quats, root, x)
    return jnp.where(is_free[:, None], q, quats_in), new_root
