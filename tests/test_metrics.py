"""Quality measures: G-MPJPE against rigid-motion laws and an independent (Horn quaternion) fit,
FID_g against its closed forms and scipy's sqrtm, the geometric features against poses built to
switch them, the kinetic features against constant-velocity and constant-acceleration motions and
their symmetries, FID_k's standardisation, and foot skating, jerk, keyframe error and the
in-betweening figures (L2P, L2Q, NPSS) against hand-computed cases."""

import math

import numpy as np
import pytest
import scipy.linalg
from _shared import need_data

import meojax as mj
from meojax import metrics
from meojax.metrics import geometric
from meojax.skeleton import FOOT_CONTACT_HEIGHT, JOINT_INDEX, SMPL22

J = JOINT_INDEX
NAME = {name: i for i, name in enumerate(metrics.FEATURE_NAMES)}
VELOCITY_KINDS = ("fast", "move", "nmove")


def random_rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def standing(frames: int = 10) -> np.ndarray:
    """The rest T-pose standing on the floor (lowest joint at FOOT_CONTACT_HEIGHT), held still."""
    rest = SMPL22.rest_positions.copy()
    rest[:, 1] += FOOT_CONTACT_HEIGHT - rest[:, 1].min()
    return np.repeat(rest[None], frames, axis=0)


@pytest.fixture(scope="module")
def clips():
    need_data("deepmimic")
    out = {}
    for name in ("walk", "kick", "jump"):
        m = mj.load(f"deepmimic:{name}")
        out[name] = (np.asarray(mj.joint_positions(m), np.float64), m.fps)
    return out


# ----------------------------------------------------------------------------------------- G-MPJPE


def horn_rotation(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Horn 1987: the best rotation is the top eigenvector (a quaternion) of a 4x4 symmetric matrix."""
    s = source - source.mean(0)
    t = target - target.mean(0)
    S = s.T @ t
    (sxx, sxy, sxz), (syx, syy, syz), (szx, szy, szz) = S
    N = np.array([
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ])
    w, x, y, z = np.linalg.eigh(N)[1][:, -1]
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


@pytest.mark.parametrize("seed", range(3))
def test_g_mpjpe_of_rigidly_moved_copy_is_zero(seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(20, 22, 3))
    b = a @ random_rotation(rng).T + rng.normal(scale=3.0, size=3)
    assert metrics.g_mpjpe(a, b) < 1e-10


def test_g_mpjpe_of_noisy_copy_is_the_expected_noise_norm():
    rng = np.random.default_rng(1)
    sigma = 0.01
    a = rng.normal(size=(60, 22, 3))
    b = (a + rng.normal(scale=sigma, size=a.shape)) @ random_rotation(rng).T + np.array([1.0, 0.0, -2.0])
    # E|n| for n ~ N(0, sigma^2 I_3) is sigma * sqrt(8 / pi); 6 of 3960 dofs go into the fit.
    assert metrics.g_mpjpe(a, b) == pytest.approx(sigma * math.sqrt(8 / math.pi), rel=0.03)


def test_g_mpjpe_is_nonnegative_and_symmetric():
    rng = np.random.default_rng(2)
    for _ in range(5):
        a, b = rng.normal(size=(2, 8, 22, 3))
        ab, ba = metrics.g_mpjpe(a, b), metrics.g_mpjpe(b, a)
        assert ab > 0
        assert ab == pytest.approx(ba, rel=1e-9)


def test_g_mpjpe_two_points_by_hand():
    # A 1 m segment against a 2 m one: centred and turned onto it, each end is 0.5 m off (no scale).
    a = np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]])
    b = np.array([[[5.0, 5.0, 5.0], [5.0, 7.0, 5.0]]])
    assert metrics.g_mpjpe(a, b) == pytest.approx(0.5, abs=1e-12)
    assert metrics.g_mpjpe(a, 3 * a) == pytest.approx(1.0, abs=1e-12)  # 3 m: each end 1 m off


def test_g_mpjpe_rejects_mismatched_shapes():
    with pytest.raises(ValueError):
        metrics.g_mpjpe(np.zeros((4, 22, 3)), np.zeros((5, 22, 3)))


@pytest.mark.parametrize("seed", range(4))
def test_kabsch_matches_horn_quaternion_fit(seed):
    rng = np.random.default_rng(10 + seed)
    src = rng.normal(size=(50, 3))
    dst = src @ random_rotation(rng).T + rng.normal(size=3) + rng.normal(scale=0.3, size=src.shape)
    R, t = metrics.kabsch(src, dst)
    R_horn = horn_rotation(src, dst)
    np.testing.assert_allclose(R, R_horn, atol=1e-9)
    np.testing.assert_allclose(t, dst.mean(0) - R_horn @ src.mean(0), atol=1e-9)
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_kabsch_never_reflects():
    # The mirror image is matched best by a reflection; the fit must still be a proper rotation,
    # and the best one (Horn's method only ever returns rotations).
    rng = np.random.default_rng(3)
    src = rng.normal(size=(30, 3)) * np.array([3.0, 2.0, 1.0])
    dst = src * np.array([-1.0, 1.0, 1.0])
    R, _ = metrics.kabsch(src, dst)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(R, horn_rotation(src, dst), atol=1e-9)


def test_kabsch_recovers_a_known_rigid_motion():
    rng = np.random.default_rng(4)
    R_true, t_true = random_rotation(rng), rng.normal(size=3)
    src = rng.normal(size=(10, 22, 3))
    R, t = metrics.kabsch(src, src @ R_true.T + t_true)
    np.testing.assert_allclose(R, R_true, atol=1e-12)
    np.testing.assert_allclose(t, t_true, atol=1e-12)


# -------------------------------------------------------------------------------------------- FID_g


def fid_with_scipy(a, b):
    mu = a.mean(0) - b.mean(0)
    sa, sb = np.cov(a, rowvar=False), np.cov(b, rowvar=False)
    return mu @ mu + np.trace(sa + sb - 2 * np.real(scipy.linalg.sqrtm(sa @ sb)))


def feature_like(rng, n, dims=32):
    """Fractions in [0, 1] with some columns constant: singular covariances, as real features give."""
    x = rng.beta(2.0, 5.0, size=(n, dims))
    x[:, [4, 5]] = 0.0
    x[:, 31] = 1.0
    return x


@pytest.mark.parametrize("n", [10, 200])  # fewer and more motions than dimensions
def test_fid_of_identical_sets_is_zero(n):
    a = feature_like(np.random.default_rng(n), n)
    assert abs(metrics.fid_g(a, a)) < 1e-6
    assert abs(metrics.fid_g(a, a[::-1])) < 1e-6


def test_fid_with_equal_covariances_is_the_mean_distance():
    rng = np.random.default_rng(5)
    a = feature_like(rng, 100)
    delta = rng.normal(scale=0.1, size=32)
    assert metrics.fid_g(a, a + delta) == pytest.approx(float(delta @ delta), rel=1e-9)


def test_fid_is_positive_for_different_sets_and_symmetric():
    rng = np.random.default_rng(6)
    a, b = feature_like(rng, 80), feature_like(rng, 120) ** 2 + 0.05
    ab, ba = metrics.fid_g(a, b), metrics.fid_g(b, a)
    assert ab > 0
    assert ab == pytest.approx(ba, rel=1e-9)


def test_fid_matches_scipy_sqrtm_when_well_conditioned():
    rng = np.random.default_rng(7)
    a = rng.normal(size=(400, 6)) @ rng.normal(size=(6, 6))
    b = rng.normal(size=(300, 6)) @ rng.normal(size=(6, 6)) + 0.3
    assert metrics.fid_g(a, b) == pytest.approx(fid_with_scipy(a, b), rel=1e-8)


def test_fid_of_one_dimensional_gaussians_by_hand():
    # For scalars: (mu_a - mu_b)^2 + (s_a - s_b)^2 with s the standard deviations.
    a = np.array([[0.0], [2.0]])  # mean 1, var 2
    b = np.array([[3.0], [3.0], [9.0], [9.0]])  # mean 6, var 12
    assert metrics.fid_g(a, b) == pytest.approx(25.0 + (math.sqrt(2.0) - math.sqrt(12.0)) ** 2, rel=1e-12)


# -------------------------------------------------------------------------------- kinetic features and FID_k


def kinetic(p, fps=30.0):
    """The three groups of `kinetic_features`, each (..., 22)."""
    f = metrics.kinetic_features(p, fps)
    return f[..., :22], f[..., 22:44], f[..., 44:]


def test_kinetic_features_of_a_constant_velocity_and_a_constant_acceleration():
    fps = 30.0
    t = (np.arange(20) / fps)[:, None, None]
    v, a = np.array([0.6, -0.8, 1.2]), np.array([0.0, -9.81, 2.0])
    h, y, acc = kinetic(standing(20) + v * t, fps)
    np.testing.assert_allclose(h, 0.5 * (0.6**2 + 1.2**2), rtol=1e-9)
    np.testing.assert_allclose(y, 0.5 * 0.8**2, rtol=1e-9)
    np.testing.assert_allclose(acc, 0.0, atol=1e-9)
    _, _, acc = kinetic(standing(20) + 0.5 * a * t**2, fps)
    np.testing.assert_allclose(acc, np.linalg.norm(a), rtol=1e-9)
    assert metrics.kinetic_features(standing(), fps).shape == (66,) == (len(metrics.KINETIC_FEATURE_NAMES),)
    np.testing.assert_array_equal(metrics.kinetic_features(standing(), fps), 0.0)


def test_kinetic_features_ignore_a_move_and_a_turn_about_the_vertical(clips):
    p, fps = clips["walk"]
    turn = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # 90 degrees about y
    moved = (p @ turn.T) + np.array([3.0, 0.2, -1.0])
    np.testing.assert_allclose(metrics.kinetic_features(moved, fps), metrics.kinetic_features(p, fps), rtol=1e-9, atol=1e-12)


def test_kinetic_features_scale_with_fps_and_batch(clips):
    p, fps = clips["kick"]
    np.testing.assert_allclose(metrics.kinetic_features(p, 2 * fps), 4 * metrics.kinetic_features(p, fps), rtol=1e-12)
    n = len(p) // 2
    both = metrics.kinetic_features(np.stack([p[:n], p[n : 2 * n]]), fps)
    np.testing.assert_allclose(both[1], metrics.kinetic_features(p[n : 2 * n], fps))
    with pytest.raises(ValueError, match="3 frames"):
        metrics.kinetic_features(p[:2], fps)


def test_fid_k_is_zero_on_the_reference_and_blind_to_units():
    rng = np.random.default_rng(8)
    ref = rng.gamma(2.0, size=(60, 66))
    ref[:, 3] = 1.0  # a constant column is centred, not divided by zero
    other = rng.gamma(2.5, size=(40, 66))
    assert abs(metrics.fid_k(ref, ref)) < 1e-6
    scale = rng.uniform(0.01, 100.0, size=66)
    scale[3] = 1.0  # (the constant column has no unit to be blind to)
    assert metrics.fid_k(other * scale, ref * scale) == pytest.approx(metrics.fid_k(other, ref), rel=1e-6)
    assert metrics.fid_k(other, ref) > 0
    with pytest.raises(ValueError):
        metrics.fid_k(other, ref[:1])


def test_fid_k_sees_jitter_that_fid_g_barely_sees(clips):
    """Windows of real clips against the same windows with 1 cm of per-frame noise on every joint:
    the noise leaves the poses, and so most geometric features, as they were, but not the
    accelerations."""
    rng = np.random.default_rng(9)
    windows = [(p[s : s + 30], fps) for p, fps in clips.values() for s in range(0, len(p) - 30, 15)]
    clean_k = np.stack([metrics.kinetic_features(w, fps) for w, fps in windows])
    noisy = [(w + rng.normal(scale=0.01, size=w.shape), fps) for w, fps in windows]
    noisy_k = np.stack([metrics.kinetic_features(w, fps) for w, fps in noisy])
    half = len(windows) // 2
    base_k = metrics.fid_k(clean_k[:half], clean_k[half:])
    assert metrics.fid_k(noisy_k[:half], clean_k[half:]) > 10 * base_k
    clean_g = np.stack([metrics.geometric_features(w, fps) for w, fps in windows])
    noisy_g = np.stack([metrics.geometric_features(w, fps) for w, fps in noisy])
    assert metrics.fid_g(noisy_g[:half], clean_g[half:]) < 10 * metrics.fid_g(clean_g[:half], clean_g[half:])


# -------------------------------------------------------------------------------- geometric features


def test_feature_table_is_the_references_32_with_skeleton_constants():
    assert len(metrics.GEOMETRIC_FEATURES) == 32 == len(set(metrics.FEATURE_NAMES))
    kinds = [f.kind for f in metrics.GEOMETRIC_FEATURES]
    assert kinds.count("fast") == 5 and kinds.count("angle") == 9
    rest = SMPL22.rest_positions
    assert geometric.HUMERUS_LENGTH == pytest.approx(np.linalg.norm(rest[J["left_shoulder"]] - rest[J["left_elbow"]]))
    assert geometric.HIP_WIDTH == pytest.approx(np.linalg.norm(rest[J["left_hip"]] - rest[J["right_hip"]]))


def test_features_are_fractions_with_one_value_per_feature(clips):
    for p, fps in clips.values():
        f = metrics.geometric_features(p, fps)
        assert f.shape == (32,)
        assert np.all((f >= 0) & (f <= 1))
        per_frame = metrics.geometric_feature_frames(p, fps)
        assert per_frame.shape == (len(p) - 1, 32) and per_frame.dtype == bool


def scalar_feature(f, now, prev, fps):
    """One feature at one frame, from its definition, point by point (the oracle for the vectorised code)."""
    def at(q, name):
        virtual = {"zero": [0.0, 0.0, 0.0], "y_unit": [0.0, 1.0, 0.0], "minus_y_unit": [0.0, -1.0, 0.0],
                   "y_min": [0.0, q[:, 1].min(), 0.0]}
        return np.array(virtual[name]) if name in virtual else q[J[name]]
    x = [at(now, n) for n in f.points]
    if f.kind == "plane":
        n = np.cross(x[2] - x[0], x[1] - x[0])
        return (x[3] - x[0]) @ n / np.linalg.norm(n) > f.threshold
    if f.kind == "nplane":
        n = x[1] - x[0]
        return (x[3] - x[2]) @ n / np.linalg.norm(n) > f.threshold
    if f.kind == "angle":
        u, v = x[1] - x[0], x[3] - x[2]
        angle = math.degrees(math.acos(np.clip(u @ v / np.linalg.norm(u) / np.linalg.norm(v), -1, 1)))
        return f.threshold[0] < angle < f.threshold[1]
    y = [at(prev, n) for n in f.points]
    if f.kind == "fast":
        return np.linalg.norm(x[0] - y[0]) * fps > f.threshold
    if f.kind == "move":
        d = x[1] - x[0]
        return ((x[2] - x[0]) - (y[2] - y[0])) @ d / np.linalg.norm(d) * fps > f.threshold
    d = np.cross(x[2] - x[0], x[1] - x[0])
    return ((x[3] - x[0]) - (y[3] - y[0])) @ d / np.linalg.norm(d) * fps > f.threshold


def test_vectorised_features_match_a_frame_by_frame_evaluation(clips):
    p, fps = clips["kick"]
    frames = metrics.geometric_feature_frames(p, fps)
    expected = [[scalar_feature(f, p[t], p[t - 1], fps) for f in metrics.GEOMETRIC_FEATURES] for t in range(1, len(p))]
    np.testing.assert_array_equal(frames, np.array(expected))


def test_features_of_a_batch_equal_each_clips(clips):
    p, fps = clips["walk"]
    batch = np.stack([p[:30], p[5:35], p[9:39]])
    np.testing.assert_array_equal(metrics.geometric_features(batch, fps), [metrics.geometric_features(x, fps) for x in batch])


def test_a_still_pose_has_no_velocity_features():
    f = metrics.geometric_features(standing(), 30.0)
    for feature, value in zip(metrics.GEOMETRIC_FEATURES, f, strict=True):
        if feature.kind in VELOCITY_KINDS:
            assert value == 0.0, feature.name
        else:
            assert value in (0.0, 1.0), feature.name  # a held pose: each relation is on or off throughout


def test_raising_a_hand_over_the_head_sets_wrist_above_neck():
    still = standing()
    raised = still.copy()
    hl, forearm = geometric.HUMERUS_LENGTH, SMPL22.offsets_array[J["right_wrist"]]
    shoulder = raised[:, J["right_shoulder"]]
    raised[:, J["right_elbow"]] = shoulder + [0.0, hl, 0.0]
    raised[:, J["right_wrist"]] = shoulder + [0.0, hl + np.linalg.norm(forearm), 0.0]
    before, after = metrics.geometric_features(still, 30.0), metrics.geometric_features(raised, 30.0)
    assert before[NAME["right_wrist_above_neck"]] == 0.0
    assert after[NAME["right_wrist_above_neck"]] == 1.0
    assert after[NAME["left_wrist_above_neck"]] == 0.0
    assert before[NAME["right_elbow_bent"]] == after[NAME["right_elbow_bent"]] == 0.0  # straight arm


def test_bending_the_knee_and_lifting_the_thigh():
    p = standing()
    hip, knee_len = p[:, J["right_hip"]], np.linalg.norm(SMPL22.offsets_array[J["right_knee"]])
    p[:, J["right_knee"]] = hip + [0.0, 0.0, knee_len]  # thigh forward, horizontal
    p[:, J["right_ankle"]] = p[:, J["right_knee"]] + [0.0, -0.4, 0.0]  # shin hanging: knee at 90 degrees
    f = metrics.geometric_features(p, 30.0)
    assert f[NAME["right_thigh_raised"]] == f[NAME["right_knee_bent"]] == 1.0
    assert f[NAME["left_thigh_raised"]] == f[NAME["left_knee_bent"]] == 0.0


def test_walking_sets_the_foot_moving_features(clips):
    p, fps = clips["walk"]
    f = metrics.geometric_features(p, fps)
    for name in ("right_ankle_fast", "left_ankle_fast", "right_knee_bent", "left_knee_bent"):
        assert f[NAME[name]] > 0.1, name
    assert f[NAME["pelvis_fast"]] > 0.9  # walking pace is above 2.3 humerus lengths per second
    assert f[NAME["spine_horizontal"]] == 0.0


def test_features_ignore_a_turn_about_the_vertical_and_a_step_on_the_floor(clips):
    p, fps = clips["kick"]
    c, s = math.cos(0.7), math.sin(0.7)
    turn = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    moved = p @ turn.T + [3.0, 0.0, -1.0]
    np.testing.assert_array_equal(metrics.geometric_feature_frames(moved, fps), metrics.geometric_feature_frames(p, fps))


def test_only_velocity_features_depend_on_fps(clips):
    p, fps = clips["jump"]
    slow, fast = metrics.geometric_features(p, fps), metrics.geometric_features(p, 4 * fps)
    for i, feature in enumerate(metrics.GEOMETRIC_FEATURES):
        if feature.kind in VELOCITY_KINDS:
            assert fast[i] >= slow[i], feature.name  # same displacements in less time
        else:
            assert fast[i] == slow[i], feature.name
    assert fast[NAME["pelvis_fast"]] > slow[NAME["pelvis_fast"]]


def test_features_need_two_frames_of_22_joints():
    with pytest.raises(ValueError):
        metrics.geometric_features(standing(1), 30.0)
    with pytest.raises(ValueError):
        metrics.geometric_features(np.zeros((5, 24, 3)), 30.0)


# ------------------------------------------------------------------------ foot skating, jerk, keys


def test_a_still_standing_pose_does_not_skate():
    assert metrics.foot_skate(standing(), 30.0) == 0.0


def test_a_pose_sliding_on_the_floor_skates_every_contact_frame():
    p = standing(20)
    p[..., 2] += 0.5 / 30.0 * np.arange(20)[:, None]  # 0.5 m/s forward, feet on the floor
    assert metrics.foot_skate(p, 30.0) == 1.0
    # the same displacements spread over 10x the time: 5 cm/s, below the default threshold
    assert metrics.foot_skate(p, 3.0) == 0.0


def test_sliding_in_the_air_is_not_skating():
    p = standing(20)
    p[..., 1] += 0.5
    p[..., 0] += 0.05 * np.arange(20)[:, None]
    assert metrics.foot_skate(p, 30.0) == 0.0


def test_one_sliding_foot_of_two_is_half():
    p = standing(20)
    for j in ("left_ankle", "left_foot"):
        p[:, J[j], 0] += 0.01 * np.arange(20)  # 0.3 m/s sideways
    assert metrics.foot_skate(p, 30.0) == pytest.approx(0.5)


def test_real_clips_skate_sometimes(clips):
    for name, (p, fps) in clips.items():
        assert 0.0 < metrics.foot_skate(p, fps) < 1.0, name


def test_jerk_of_a_cubic_is_six_times_its_leading_coefficient():
    fps = 30.0
    t = np.arange(12) / fps
    c3 = np.array([0.5, -2.0, 1.0])
    traj = c3 * t[:, None] ** 3 + np.array([1.0, 0.0, 3.0]) * t[:, None] ** 2 - t[:, None] + 4.0
    p = np.repeat(traj[:, None, :], 22, axis=1)
    assert metrics.jerk(p, fps) == pytest.approx(6.0 * np.linalg.norm(c3), rel=1e-6)
    assert metrics.jerk(standing(), fps) == 0.0


def test_keyframe_error_by_hand():
    p = standing(5)
    targets = [p[2, J["right_wrist"]] + [0.0, 0.3, 0.0], p[4, J["left_ankle"]] + [0.1, 0.0, 0.0]]
    assert metrics.keyframe_error(p, [2, 4], ["right_wrist", "left_ankle"], targets) == pytest.approx(0.2)
    assert metrics.keyframe_error(p, [2, 4], [J["right_wrist"], J["left_ankle"]], targets) == pytest.approx(0.2)
    assert metrics.keyframe_error(p, [3], ["head"], [p[3, J["head"]]]) == 0.0
    with pytest.raises(ValueError):
        metrics.keyframe_error(p, [1, 2], ["head"], [[0.0, 0.0, 0.0]])


def test_the_inbetweening_figures_by_hand():
    """L2P is the per-frame norm of all joints' errors (z-normalised by `std`), L2Q the same on
    sign-continuous quaternions, so a sequence and its sign-flipped copy agree; NPSS is zero on
    the same spectrum."""
    P = np.zeros((2, 3, 22, 3))
    moved = P.copy()
    moved[:, :, J["head"], 0] = 0.1
    assert metrics.l2p(moved, P) == pytest.approx(0.1)
    assert metrics.l2p(moved, P, np.full((22, 3), 0.5)) == pytest.approx(0.2)
    rng = np.random.default_rng(0)
    Q = rng.normal(size=(2, 6, 22, 4))
    Q /= np.linalg.norm(Q, axis=-1, keepdims=True)
    flipped = np.where(rng.random((2, 6, 22, 1)) < 0.5, -Q, Q)
    flipped[:, 0] = Q[:, 0]  # the same sign where the sequences start
    continuous = metrics.sign_continuous(Q)
    assert metrics.l2q(metrics.sign_continuous(flipped), continuous) == 0.0
    assert ((continuous[:, 1:] * continuous[:, :-1]).sum(-1) >= 0).all()
    assert metrics.npss(Q, Q) == 0.0 and metrics.npss(Q, flipped) >= 0.0
