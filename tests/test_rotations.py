"""Laws of the rotation algebra: round trips, group axioms, and finiteness at the singular points."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from meojax import rotations as r

rng = np.random.default_rng(0)
Q = r.quat_normalize(jnp.asarray(rng.normal(size=(500, 4)), jnp.float32))
# the singular points: identity and half turns about each axis and a diagonal
SPECIAL = jnp.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [0, 0.5**0.5, 0.5**0.5, 0]], jnp.float32)


def close_rot(a, b, tol=1e-5):
    np.testing.assert_allclose(np.asarray(r.quat_to_matrix(a)), np.asarray(r.quat_to_matrix(b)), atol=tol)


@pytest.mark.parametrize("q", [Q, SPECIAL])
def test_matrix_round_trip(q):
    close_rot(r.matrix_to_quat(r.quat_to_matrix(q)), q)


@pytest.mark.parametrize("q", [Q, SPECIAL])
def test_axis_angle_round_trip(q):
    close_rot(r.axis_angle_to_quat(r.quat_to_axis_angle(q)), q)


@pytest.mark.parametrize("q", [Q, SPECIAL])
def test_sixd_round_trip(q):
    close_rot(r.sixd_to_quat(r.quat_to_sixd(q)), q)


@pytest.mark.parametrize("order", ["xyz", "xzy", "yxz", "yzx", "zxy", "zyx"])
def test_euler_round_trip(order):
    R = r.quat_to_matrix(Q)
    np.testing.assert_allclose(np.asarray(r.euler_to_matrix(r.matrix_to_euler(R, order), order)), np.asarray(R), atol=2e-5)


def test_euler_is_intrinsic_in_written_order():
    a = jnp.array([0.3, -0.2, 0.5])
    R = r.euler_to_matrix(a, "zxy")
    expect = r.euler_to_matrix(jnp.array([0.3, 0, 0]), "zxy") @ r.euler_to_matrix(jnp.array([0, -0.2, 0]), "zxy") @ r.euler_to_matrix(jnp.array([0, 0, 0.5]), "zxy")
    np.testing.assert_allclose(np.asarray(R), np.asarray(expect), atol=1e-6)


def test_group_laws():
    a, b, c = Q[:100], Q[100:200], Q[200:300]
    close_rot(r.quat_multiply(r.quat_multiply(a, b), c), r.quat_multiply(a, r.quat_multiply(b, c)))
    close_rot(r.quat_multiply(a, r.quat_conjugate(a)), r.quat_identity((100,)))
    np.testing.assert_allclose(np.asarray(r.quat_to_matrix(r.quat_multiply(a, b))), np.asarray(r.quat_to_matrix(a) @ r.quat_to_matrix(b)), atol=1e-5)
    v = jnp.asarray(rng.normal(size=(100, 3)), jnp.float32)
    np.testing.assert_allclose(np.asarray(r.quat_rotate(a, v)), np.asarray(jnp.einsum("nij,nj->ni", r.quat_to_matrix(a), v)), atol=1e-5)


def test_slerp_endpoints_and_midpoint():
    a, b = Q[:50], Q[50:100]
    close_rot(r.quat_slerp(a, b, 0.0), a)
    close_rot(r.quat_slerp(a, b, 1.0), b)
    mid = r.quat_slerp(a, b, 0.5)
    np.testing.assert_allclose(np.asarray(r.quat_angle(r.quat_multiply(r.quat_conjugate(a), mid))),
                               np.asarray(r.quat_angle(r.quat_multiply(r.quat_conjugate(mid), b))), atol=1e-4)


def test_between_takes_u_to_v():
    u = jnp.asarray(rng.normal(size=(100, 3)), jnp.float32)
    v = jnp.concatenate([jnp.asarray(rng.normal(size=(98, 3)), jnp.float32), -u[98:]])  # two antiparallel cases
    q = r.quat_between(u, v)
    got = r.quat_rotate(q, u / jnp.linalg.norm(u, axis=-1, keepdims=True))
    np.testing.assert_allclose(np.asarray(got), np.asarray(v / jnp.linalg.norm(v, axis=-1, keepdims=True)), atol=1e-5)


FUNCS = {
    "axis_angle_to_quat": (r.axis_angle_to_quat, [jnp.zeros(3), jnp.array([jnp.pi, 0, 0])]),
    "quat_to_axis_angle": (r.quat_to_axis_angle, list(SPECIAL)),
    "matrix_to_quat": (r.matrix_to_quat, [r.quat_to_matrix(q) for q in SPECIAL]),
    "sixd_to_matrix": (r.sixd_to_matrix, [r.matrix_to_sixd(r.quat_to_matrix(q)) for q in SPECIAL]),
    "quat_slerp": (lambda q: r.quat_slerp(q, q, 0.3), list(SPECIAL)),
    "quat_angle": (r.quat_angle, list(SPECIAL)),
}


@pytest.mark.parametrize("name", FUNCS)
def test_finite_values_and_gradients_at_singular_points(name):
    f, inputs = FUNCS[name]
    for x in inputs:
        assert np.isfinite(np.asarray(f(x))).all()
        g = jax.grad(lambda x: jnp.sum(f(x) * jnp.arange(1, f(x).size + 1).reshape(f(x).shape)))(x)
        assert np.isfinite(np.asarray(g)).all(), f"{name} gradient at {x}"
