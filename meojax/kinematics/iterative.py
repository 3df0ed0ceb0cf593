"""Iterative IK for several position targets at once: Levenberg-Marquardt on axis-angle offsets.

The unknowns are one axis-angle offset per free joint, applied in the joint's local frame
(q_j = q_input_j * exp(theta_j)), and optionally a root translation. The cost is

    sum_k w_k |p_k(theta, root) - target_k|^2 + sum_j lambda_j |theta_j|^2 + lambda_root |d_root|^2,

so the regulariser pulls toward the input pose exactly (theta = 0 is the input), and a target out
of reach ends at the weighted least-squares compromise. Pins are targets at a joint's current
position (`pin_targets`). The Jacobian is `jax.jacfwd` of forward kinematics; the iterations are a
`lax.fori_loop` with the usual accept/reject damping schedule, so the solve is jittable,
vmappable over frames and differentiable with respect to the targets.
"""

from __future__ import annotations

from typing import Mapping, NamedTuple

import jax
import jax.numpy as jnp
import jax.scipy.linalg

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
    w = jnp.ones(joints.shape, positions.dtype) if w is None else jnp.broadcast_to(jnp.asarray(w, positions.dtype), joints.shape)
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
    damping: float = 1e-2,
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
    mask = is_free.astype(dtype)
    reg = jnp.broadcast_to(jnp.asarray(regularization, dtype), (J,))
    # unknowns: x = [theta (J*3), root offset (3)]
    prior = jnp.concatenate([jnp.repeat(reg, 3), jnp.full((3,), root_regularization if move_root else 1.0, dtype)])
    free = jnp.concatenate([jnp.repeat(mask, 3), jnp.full((3,), 1.0 if move_root else 0.0, dtype)])
    sqrt_w = jnp.sqrt(jnp.maximum(targets.weights.astype(dtype), 0.0))[:, None]
    goal = targets.positions.astype(dtype)

    def pose(x):
        x = x * free
        theta = x[: 3 * J].reshape(J, 3)
        q = rot.quat_normalize(rot.quat_multiply(quats, rot.axis_angle_to_quat(theta)))
        return q, root + x[3 * J :]

    def residual(x):
        _, P = forward_kinematics(skeleton, *pose(x))
        return ((P[targets.joints] - goal) * sqrt_w).reshape(-1)

    def cost(x):
        r = residual(x)
        return jnp.dot(r, r) + jnp.dot(prior * x, x)

    n = 3 * J + 3
    eye = jnp.eye(n, dtype=dtype)

    def step(_, state):
        x, mu, c = state
        r = residual(x)
        Jac = jax.jacfwd(residual)(x) * free
        gradient = Jac.T @ r + prior * x
        H = Jac.T @ Jac + jnp.diag(prior)
        dx = -jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(H + mu * eye), gradient) * free
        x_new = x + dx
        c_new = cost(x_new)
        better = jnp.isfinite(c_new) & (c_new < c)
        return (
            jnp.where(better, x_new, x),
            jnp.clip(jnp.where(better, mu / 3.0, mu * 4.0), 1e-7, 1e4),
            jnp.where(better, c_new, c),
        )

    x0 = jnp.zeros((n,), dtype)
    x, _, _ = jax.lax.fori_loop(0, iterations, step, (x0, jnp.asarray(damping, dtype), cost(x0)))
    q, new_root = pose(x)
    return jnp.where(is_free[:, None], q, quats_in), new_root
