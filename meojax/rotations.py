"""Rotation algebra in pure `jnp`: quaternions (w, x, y, z), matrices, 6D, axis-angle, Euler.

Every function broadcasts over leading axes and is safe at the identity and at 180 degrees:
no NaN values and no NaN gradients (square roots and divisions are guarded with `jnp.where`).
"""

from __future__ import annotations

import jax.numpy as jnp

_EPS = 1e-8


def _safe_norm(v, axis=-1, keepdims=False):
    """Norm whose gradient is 0 (not NaN) at the zero vector."""
    sq = jnp.sum(v * v, axis=axis, keepdims=keepdims)
    safe = jnp.where(sq > _EPS**2, sq, 1.0)
    return jnp.where(sq > _EPS**2, jnp.sqrt(safe), 0.0)


# --------------------------------------------------------------------------- small products

# Dot products and matrix-vector products of 3-vectors as elementwise products summed, not `@` or
# `jnp.dot`: XLA fuses these with the operations around them, where a dot is a kernel of its own (on
# the CPU each is compiled apart, and the two-bone solve holds dozens). Matrix products stay dots:
# summed elementwise, a chain of them (forward kinematics) is fused into kernels that recompute
# each link, and ran several times slower.

def vdot(a, b):
    """(..., n) . (..., n) -> (...,)."""
    return jnp.sum(a * b, axis=-1)


def matvec(R, v):
    """(..., 3, 3) @ (..., 3) -> (..., 3)."""
    return jnp.sum(R * v[..., None, :], axis=-1)


# --------------------------------------------------------------------------- quaternions

def quat_identity(shape=()):
    return jnp.broadcast_to(jnp.array([1.0, 0.0, 0.0, 0.0]), (*shape, 4))


def quat_normalize(q):
    n = _safe_norm(q, keepdims=True)
    return jnp.where(n > 0, q / jnp.where(n > 0, n, 1.0), quat_identity(q.shape[:-1]))


def quat_conjugate(q):
    return q * jnp.array([1.0, -1.0, -1.0, -1.0], dtype=q.dtype)


def quat_multiply(a, b):
    aw, ax, ay, az = jnp.moveaxis(a, -1, 0)
    bw, bx, by, bz = jnp.moveaxis(b, -1, 0)
    return jnp.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_rotate(q, v):
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4)."""
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * jnp.cross(u, v)
    return v + w * t + jnp.cross(u, t)


def quat_canonical(q):
    """The representative with w >= 0 (q and -q are the same rotation)."""
    return jnp.where(q[..., :1] < 0, -q, q)


def quat_to_matrix(q):
    q = quat_normalize(q)
    w, x, y, z = jnp.moveaxis(q, -1, 0)
    return jnp.stack(
        [
            jnp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            jnp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            jnp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def matrix_to_quat(R):
    """Shepperd's method: picks the best-conditioned of four formulas per element."""
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    trace = m00 + m11 + m22
    candidates = jnp.stack(
        [
            jnp.stack([1 + trace, R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1),
            jnp.stack([R[..., 2, 1] - R[..., 1, 2], 1 + m00 - m11 - m22, R[..., 0, 1] + R[..., 1, 0], R[..., 0, 2] + R[..., 2, 0]], -1),
            jnp.stack([R[..., 0, 2] - R[..., 2, 0], R[..., 0, 1] + R[..., 1, 0], 1 - m00 + m11 - m22, R[..., 1, 2] + R[..., 2, 1]], -1),
            jnp.stack([R[..., 1, 0] - R[..., 0, 1], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1], 1 - m00 - m11 + m22], -1),
        ],
        axis=-2,
    )
    diag = jnp.stack([trace, m00, m11, m22], -1)
    best = jnp.argmax(diag, axis=-1)
    q = jnp.take_along_axis(candidates, best[..., None, None], axis=-2)[..., 0, :]
    return quat_canonical(quat_normalize(q))


def axis_angle_to_quat(aa):
    angle = _safe_norm(aa, keepdims=True)
    half = 0.5 * angle
    # sin(x/2)/x -> 1/2 - x^2/48 near zero keeps value and gradient finite
    small = angle < 1e-4
    safe_angle = jnp.where(small, 1.0, angle)
    scale = jnp.where(small, 0.5 - angle**2 / 48.0, jnp.sin(half) / safe_angle)
    return jnp.concatenate([jnp.cos(half), aa * scale], axis=-1)


def quat_to_axis_angle(q):
    q = quat_canonical(quat_normalize(q))
    sin_half = _safe_norm(q[..., 1:], keepdims=True)
    angle = 2.0 * jnp.arctan2(sin_half, q[..., :1])
    small = sin_half < 1e-6
    # near the identity angle/sin(angle/2) -> 2/w; the guards keep the unused branch finite
    scale = jnp.where(small, 2.0 / jnp.where(small, q[..., :1], 1.0), angle / jnp.where(small, 1.0, sin_half))
    return q[..., 1:] * scale


def quat_slerp(a, b, t):
    """Spherical interpolation along the shorter arc; t broadcasts against (...,)."""
    t = jnp.asarray(t)[..., None]
    dot = jnp.sum(a * b, axis=-1, keepdims=True)
    b = jnp.where(dot < 0, -b, b)
    dot = jnp.abs(dot)
    near = dot > 0.9995
    theta = jnp.arccos(jnp.clip(jnp.where(near, 0.5, dot), -1.0, 1.0))
    sin_theta = jnp.sin(theta)
    wa = jnp.where(near, 1 - t, jnp.sin((1 - t) * theta) / sin_theta)
    wb = jnp.where(near, t, jnp.sin(t * theta) / sin_theta)
    return quat_normalize(wa * a + wb * b)


def quat_between(u, v):
    """Smallest rotation taking direction u to direction v (antiparallel: 180 degrees about any normal)."""
    u = u / jnp.maximum(_safe_norm(u, keepdims=True), _EPS)
    v = v / jnp.maximum(_safe_norm(v, keepdims=True), _EPS)
    dot = jnp.sum(u * v, axis=-1, keepdims=True)
    axis = jnp.cross(u, v)
    # for antiparallel vectors pick an axis perpendicular to u
    alt = jnp.where(jnp.abs(u[..., :1]) < 0.9, jnp.cross(u, jnp.array([1.0, 0, 0])), jnp.cross(u, jnp.array([0, 1.0, 0])))
    anti = dot < -1 + 1e-6
    q = jnp.where(anti, jnp.concatenate([jnp.zeros_like(dot), alt], -1), jnp.concatenate([1 + dot, axis], -1))
    return quat_normalize(q)


def quat_angle(q):
    """Rotation angle in [0, pi]."""
    q = quat_normalize(q)
    return 2.0 * jnp.arctan2(_safe_norm(q[..., 1:]), jnp.abs(q[..., 0]))


# --------------------------------------------------------------------------- matrices, 6D, axis-angle

def axis_angle_to_matrix(aa):
    return quat_to_matrix(axis_angle_to_quat(aa))


def matrix_to_axis_angle(R):
    return quat_to_axis_angle(matrix_to_quat(R))


def matrix_to_sixd(R):
    """The first two columns, flattened column-major: (..., 6) (Zhou et al. 2019)."""
    return jnp.concatenate([R[..., :, 0], R[..., :, 1]], axis=-1)


def sixd_to_matrix(d6):
    """Gram-Schmidt back to a rotation; degenerate input falls back to the identity columns."""
    a1, a2 = d6[..., :3], d6[..., 3:]
    n1 = _safe_norm(a1, keepdims=True)
    b1 = jnp.where(n1 > 0, a1 / jnp.where(n1 > 0, n1, 1.0), jnp.array([1.0, 0, 0]))
    a2 = a2 - jnp.sum(b1 * a2, -1, keepdims=True) * b1
    n2 = _safe_norm(a2, keepdims=True)
    fallback = jnp.cross(b1, jnp.where(jnp.abs(b1[..., :1]) < 0.9, jnp.array([1.0, 0, 0]), jnp.array([0, 0, 1.0])))
    b2 = jnp.where(n2 > 0, a2 / jnp.where(n2 > 0, n2, 1.0), fallback / jnp.maximum(_safe_norm(fallback, keepdims=True), _EPS))
    b3 = jnp.cross(b1, b2)
    return jnp.stack([b1, b2, b3], axis=-1)


def quat_to_sixd(q):
    return matrix_to_sixd(quat_to_matrix(q))


def sixd_to_quat(d6):
    return matrix_to_quat(sixd_to_matrix(d6))


# --------------------------------------------------------------------------- Euler angles

_AXIS = {"x": 0, "y": 1, "z": 2}


def _elementary(axis: int, angle):
    c, s = jnp.cos(angle), jnp.sin(angle)
    o, z = jnp.ones_like(angle), jnp.zeros_like(angle)
    rows = {
        0: [[o, z, z], [z, c, -s], [z, s, c]],
        1: [[c, z, s], [z, o, z], [-s, z, c]],
        2: [[c, -s, z], [s, c, z], [z, z, o]],
    }[axis]
    return jnp.stack([jnp.stack(r, -1) for r in rows], -2)


def euler_to_matrix(angles, order: str):
    """Intrinsic rotations in the written order: order "zxy" gives R = Rz(a0) @ Rx(a1) @ Ry(a2).

    This is the BVH convention: channels listed as Zrotation Xrotation Yrotation.
    Angles in radians, (..., 3).
    """
    order = order.lower()
    R = _elementary(_AXIS[order[0]], angles[..., 0])
    for k in (1, 2):
        R = R @ _elementary(_AXIS[order[k]], angles[..., k])
    return R


def matrix_to_euler(R, order: str):
    """Inverse of `euler_to_matrix` for the six Tait-Bryan orders (the ones BVH channels use)."""
    order = order.lower()
    i, j, k = (_AXIS[c] for c in order)
    if len({i, j, k}) != 3:
        raise ValueError(f"rotation order {order!r} must name x, y and z once each")
    # R = Ri(a) Rj(b) Rk(c); parity decides signs
    sign = 1.0 if (j - i) % 3 == 1 else -1.0
    b = jnp.arcsin(jnp.clip(sign * R[..., i, k], -1.0, 1.0))
    a = jnp.arctan2(-sign * R[..., j, k], R[..., k, k])
    c = jnp.arctan2(-sign * R[..., i, j], R[..., i, i])
    # gimbal lock: |R[i,k]| ~ 1, fold everything into a
    lock = jnp.abs(R[..., i, k]) > 1 - 1e-7
    a_lock = jnp.arctan2(sign * R[..., k, j], R[..., j, j])
    a = jnp.where(lock, a_lock, a)
    c = jnp.where(lock, 0.0, c)
    return jnp.stack([a, b, c], axis=-1)
