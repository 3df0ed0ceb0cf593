"""The 32 boolean geometric features of Müller et al. 2005, and the FID_g between feature sets.

"Efficient content-based retrieval of motion capture data" (Müller, Röder, Clausen, SIGGRAPH 2005)
describes a pose by boolean relations between body points: on which side of a plane a joint lies
(`plane`, `nplane`), whether an angle lies in a range (`angle`), whether a joint moves fast (`fast`) or
in a direction (`move`, `nmove`). The paper's FID_g uses the 32 of them that fairmotion
(`tasks/clustering/features/manual.py`) and AIST++ (`aist_plusplus/features/manual.py`, Li et al. 2021)
compute; `GEOMETRIC_FEATURES` lists them in that order, on SMPL-22 joint names, with the same
arguments and thresholds, and evaluates each the way that code does:

* every feature is evaluated at frames 1 .. T-1 (velocities are backward differences from the frame
  before), and the per-motion vector is the fraction of those frames where it holds;
* `move(j1, j2, j3, j4)` is the velocity of j3 relative to j1 along j1 -> j2: the reference code
  passes its third point, not its fourth, as the moving joint. With it, features 4 and 5 (the
  spine's own stretching rate) are practically never true; kept so that the feature space is the
  reference's;
* normals and plane orientations follow the reference's argument order, which is not mirrored
  between left and right, so some left/right pairs test opposite directions (see the names);
* `y_min` is the lowest of the 22 joints in the frame (the reference also has SMPL's two hand
  joints, which are lower than the wrists only when a hand is the lowest point).

Two deliberate differences: velocities use the motion's `fps` (the reference divides by a fixed
1/120 s whatever the frame rate), and the body-size constants come from the canonical skeleton
`SMPL22`, not from SMPL's template.
"""

from __future__ import annotations

import dataclasses
from typing import Literal, TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..skeleton import JOINT_INDEX, JOINTS, SMPL22

if TYPE_CHECKING:  # the arrays' shapes, for readers and type checkers (no import at run time)
    from jaxtyping import Float

_REST = SMPL22.rest_positions


def _rest_distance(a: str, b: str) -> float:
    return float(np.linalg.norm(_REST[JOINT_INDEX[a]] - _REST[JOINT_INDEX[b]]))


HUMERUS_LENGTH = _rest_distance("left_shoulder", "left_elbow")
"""hl (0.243 m): shoulder to elbow on `SMPL22`, the unit of most thresholds (distances in hl,
speeds in hl/s)."""
SHOULDER_WIDTH = _rest_distance("left_shoulder", "right_shoulder")
"""sw (0.205 m): between the two shoulder (SMPL `*_shoulder`, the arm root) joints of `SMPL22`."""
HIP_WIDTH = _rest_distance("left_hip", "right_hip")
"""hw (0.129 m): between the two hip joints of `SMPL22`."""

Kind = Literal["plane", "nplane", "angle", "fast", "move", "nmove"]

# Points that are not joints: the origin, the unit vectors up and down, and (0, lowest joint y, 0).
_VIRTUAL = ("zero", "y_unit", "minus_y_unit", "y_min")
_POINT_INDEX = {**JOINT_INDEX, **{name: len(JOINTS) + i for i, name in enumerate(_VIRTUAL)}}


@dataclasses.dataclass(frozen=True)
class GeometricFeature:
    """One boolean relation between body points, evaluated per frame."""

    name: str
    """What it says about the pose, on the canonical skeleton (facing +z, left on +x)."""
    kind: Kind
    """`plane`: p in front of the plane through (a, b, c), normal (c - a) x (b - a), by > threshold;
    `nplane`: p beyond the plane with normal n1 -> n2 through point a, by > threshold;
    `angle`: the angle between j1 -> j2 and k1 -> k2 strictly inside (low, high) degrees;
    `fast`: the joint's speed above threshold;
    `move`: j3's velocity relative to j1, along j1 -> j2, above threshold (j4 unused, as in the reference);
    `nmove`: j4's velocity relative to j1, along (j3 - j1) x (j2 - j1), above threshold."""
    points: tuple[str, ...]
    """The joints (SMPL-22 names) or virtual points, in the reference's argument order."""
    threshold: float | tuple[float, float]
    """Metres (plane, nplane), m/s (fast, move, nmove), or a (low, high) range in degrees (angle)."""


def _features() -> tuple[GeometricFeature, ...]:
    hl, sw, hw = HUMERUS_LENGTH, SHOULDER_WIDTH, HIP_WIDTH
    F = GeometricFeature
    return (
        F("right_wrist_moving_backward", "nmove", ("neck", "right_hip", "left_hip", "right_wrist"), 1.8 * hl),
        F("left_wrist_moving_forward", "nmove", ("neck", "left_hip", "right_hip", "left_wrist"), 1.8 * hl),
        F("right_wrist_above_neck", "nplane", ("spine3", "neck", "neck", "right_wrist"), 0.2 * hl),
        F("left_wrist_above_neck", "nplane", ("spine3", "neck", "neck", "left_wrist"), 0.2 * hl),
        # The reference's "wrist moving up" pair; its `move` reads the third point, so both slots
        # measure how fast spine1 -> spine3 lengthens, and the wrist is never read.
        F("spine_stretching_r", "move", ("spine1", "spine3", "spine3", "right_wrist"), 1.8 * hl),
        F("spine_stretching_l", "move", ("spine1", "spine3", "spine3", "left_wrist"), 1.8 * hl),
        F("right_elbow_bent", "angle", ("right_elbow", "right_shoulder", "right_elbow", "right_wrist"), (0.0, 110.0)),
        F("left_elbow_bent", "angle", ("left_elbow", "left_shoulder", "left_elbow", "left_wrist"), (0.0, 110.0)),
        F("wrists_far_apart_sideways", "nplane", ("left_shoulder", "right_shoulder", "left_wrist", "right_wrist"), 2.5 * sw),
        F("wrists_separating", "move", ("left_wrist", "right_wrist", "right_wrist", "left_wrist"), 1.4 * hl),
        F("left_wrist_moving_along_right_wrist_to_pelvis", "move", ("right_wrist", "pelvis", "left_wrist", "pelvis"), 1.4 * hl),
        F("right_wrist_moving_along_left_wrist_to_pelvis", "move", ("left_wrist", "pelvis", "right_wrist", "pelvis"), 1.4 * hl),
        F("right_wrist_fast", "fast", ("right_wrist",), 2.5 * hl),
        F("left_wrist_fast", "fast", ("left_wrist",), 2.5 * hl),
        F("right_ankle_in_front_of_left_leg", "plane", ("pelvis", "left_hip", "left_foot", "right_ankle"), 0.38 * hl),
        F("left_ankle_behind_right_leg", "plane", ("pelvis", "right_hip", "right_foot", "left_ankle"), 0.38 * hl),
        F("right_ankle_raised", "nplane", ("zero", "y_unit", "y_min", "right_ankle"), 1.2 * hl),
        F("left_ankle_raised", "nplane", ("zero", "y_unit", "y_min", "left_ankle"), 1.2 * hl),
        F("ankles_far_apart_sideways", "nplane", ("left_hip", "right_hip", "left_ankle", "right_ankle"), 2.1 * hw),
        F("right_knee_bent", "angle", ("right_knee", "right_hip", "right_knee", "right_ankle"), (0.0, 110.0)),
        F("left_knee_bent", "angle", ("left_knee", "left_hip", "left_knee", "left_ankle"), (0.0, 110.0)),
        F("right_ankle_fast", "fast", ("right_ankle",), 2.5 * hl),
        F("left_ankle_fast", "fast", ("left_ankle",), 2.5 * hl),
        F("right_upper_arm_raised", "angle", ("neck", "pelvis", "right_shoulder", "right_elbow"), (25.0, 180.0)),
        F("left_upper_arm_raised", "angle", ("neck", "pelvis", "left_shoulder", "left_elbow"), (25.0, 180.0)),
        F("right_thigh_raised", "angle", ("neck", "pelvis", "right_hip", "right_knee"), (50.0, 180.0)),
        F("left_thigh_raised", "angle", ("neck", "pelvis", "left_hip", "left_knee"), (50.0, 180.0)),
        F("pelvis_in_front_of_ankles_neck_plane", "plane", ("right_ankle", "neck", "left_ankle", "pelvis"), 0.5 * hl),
        F("spine_horizontal", "angle", ("neck", "pelvis", "zero", "y_unit"), (70.0, 110.0)),
        F("right_wrist_low", "nplane", ("zero", "minus_y_unit", "y_min", "right_wrist"), -1.2 * hl),
        F("left_wrist_low", "nplane", ("zero", "minus_y_unit", "y_min", "left_wrist"), -1.2 * hl),
        F("pelvis_fast", "fast", ("pelvis",), 2.3 * hl),
    )


GEOMETRIC_FEATURES: tuple[GeometricFeature, ...] = _features()
"""The 32 features, in the order of fairmotion / AIST++ `extract_manual_features`."""
FEATURE_NAMES: tuple[str, ...] = tuple(f.name for f in GEOMETRIC_FEATURES)

_TINY = 1e-12


def _dot_unit(v: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """v . direction / |direction|, NaN where the direction is degenerate (NaN compares False, as
    the reference's 0/0 does)."""
    norm = np.linalg.norm(direction, axis=-1)
    safe = np.where(norm > _TINY, norm, 1.0)
    return np.where(norm > _TINY, np.einsum("...i,...i->...", v, direction) / safe, np.nan)


def _angle_deg(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    # atan2 of |u x v| and u . v: accurate near 0 and 180 degrees, where arccos is not.
    cross = np.linalg.norm(np.cross(u, v), axis=-1)
    dot = np.einsum("...i,...i->...", u, v)
    degenerate = (np.linalg.norm(u, axis=-1) <= _TINY) | (np.linalg.norm(v, axis=-1) <= _TINY)
    return np.where(degenerate, np.nan, np.degrees(np.arctan2(cross, dot)))


def _evaluate(f: GeometricFeature, now: np.ndarray, prev: np.ndarray, fps: float) -> np.ndarray:
    """The feature at every frame of `now` (..., T-1, points, 3), `prev` being the frame before."""
    pts = [_POINT_INDEX[name] for name in f.points]
    at = lambda q, k: q[..., pts[k], :]  # noqa: E731
    with np.errstate(invalid="ignore"):  # NaN from degenerate directions compares False
        if f.kind == "plane":
            a, b, c, p = (at(now, k) for k in range(4))
            return _dot_unit(p - a, np.cross(c - a, b - a)) > f.threshold
        if f.kind == "nplane":
            n1, n2, a, p = (at(now, k) for k in range(4))
            return _dot_unit(p - a, n2 - n1) > f.threshold
        if f.kind == "angle":
            j1, j2, k1, k2 = (at(now, k) for k in range(4))
            low, high = f.threshold
            angle = _angle_deg(j2 - j1, k2 - k1)
            return (angle > low) & (angle < high)
        if f.kind == "fast":
            return np.linalg.norm(at(now, 0) - at(prev, 0), axis=-1) * fps > f.threshold
        if f.kind == "move":
            velocity = (at(now, 2) - at(now, 0)) - (at(prev, 2) - at(prev, 0))
            return _dot_unit(velocity, at(now, 1) - at(now, 0)) * fps > f.threshold
        if f.kind == "nmove":
            velocity = (at(now, 3) - at(now, 0)) - (at(prev, 3) - at(prev, 0))
            normal = np.cross(at(now, 2) - at(now, 0), at(now, 1) - at(now, 0))
            return _dot_unit(velocity, normal) * fps > f.threshold
    raise ValueError(f"unknown geometric feature kind {f.kind!r}")


def _with_virtual_points(p: np.ndarray) -> np.ndarray:
    lead = p.shape[:-2]
    zero = np.zeros(lead + (1, 3))
    up = np.broadcast_to(np.array([0.0, 1.0, 0.0]), lead + (1, 3))
    y_min = zero.copy()
    y_min[..., 0, 1] = p[..., 1].min(-1)
    return np.concatenate([p, zero, up, -up, y_min], axis=-2)


def geometric_feature_frames(p: ArrayLike, fps: float) -> np.ndarray:
    """The 32 features at each frame 1 .. T-1: a boolean array (..., frames - 1, 32).

    `p` is (..., frames, 22, 3) joint positions in metres, y up (leading axes are a batch of clips
    of one length); `fps` converts the per-frame velocities to m/s.
    """
    p = np.asarray(p, np.float64)
    if p.ndim < 3 or p.shape[-2:] != (len(JOINTS), 3):
        raise ValueError(f"geometric features need positions (..., frames, 22, 3), got {p.shape}")
    if p.shape[-3] < 2:
        raise ValueError(f"geometric features need at least 2 frames (velocities), got {p.shape[-3]}")
    q = _with_virtual_points(p)
    now, prev = q[..., 1:, :, :], q[..., :-1, :, :]
    return np.stack([_evaluate(f, now, prev, float(fps)) for f in GEOMETRIC_FEATURES], axis=-1)


def geometric_features(p: Float[ArrayLike, "frames 22 3"], fps: float) -> Float[np.ndarray, "32"]:
    """The motion's geometric feature vector (..., 32): each feature's fraction of frames, in [0, 1].

    `p` is (..., frames, 22, 3) joint positions in metres, y up; see `GEOMETRIC_FEATURES`.
    """
    return geometric_feature_frames(p, fps).mean(axis=-2)


def fid_g(features_a: Float[ArrayLike, "a features"], features_b: Float[ArrayLike, "b features"]) -> float:
    """Fréchet distance between Gaussian fits of two sets of feature vectors, (N, D) and (M, D).

    ||mu_a - mu_b||^2 + Tr(S_a + S_b - 2 (S_a S_b)^(1/2)), with the unbiased sample covariances
    (`np.cov`, as the AIST++ / Bailando evaluation). Tr (S_a S_b)^(1/2) is computed as
    Tr (S_a^(1/2) S_b S_a^(1/2))^(1/2): the two matrices are similar, and the second is symmetric
    positive semi-definite, so symmetric eigendecompositions give it exactly, real, also when the
    covariances are singular (constant features, fewer motions than dimensions). That is the
    usual case here, and where `scipy.linalg.sqrtm` of the non-symmetric product loses accuracy
    and needs an eps * I ridge; no ridge is needed, and none is added. Eigenvalues below zero by
    round-off are clipped to 0.
    """
    a = np.asarray(features_a, np.float64)
    b = np.asarray(features_b, np.float64)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1]:
        raise ValueError(f"fid_g needs two (count, dims) feature sets of one width, got {a.shape} and {b.shape}")
    if len(a) < 2 or len(b) < 2:
        raise ValueError(f"fid_g needs at least 2 feature vectors per set, got {len(a)} and {len(b)}")
    mu_a, mu_b = a.mean(0), b.mean(0)
    cov_a = np.atleast_2d(np.cov(a, rowvar=False))
    cov_b = np.atleast_2d(np.cov(b, rowvar=False))
    w, V = np.linalg.eigh(cov_a)
    sqrt_a = (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T
    middle = sqrt_a @ cov_b @ sqrt_a
    trace_sqrt = np.sqrt(np.clip(np.linalg.eigvalsh(0.5 * (middle + middle.T)), 0.0, None)).sum()
    trace = max(float(np.trace(cov_a) + np.trace(cov_b) - 2.0 * trace_sqrt), 0.0)
    return float(np.sum((mu_a - mu_b) ** 2) + trace)
