"""Kinetic features and FID_k: how a motion moves, where the geometric features see which poses it holds.

Onuma, Faloutsos and Hodgins (2008, "FMDistance") describe a motion by the kinetic energy and the
energy expenditure of each joint; AIST++ (Li et al. 2021) and Bailando measure the Fréchet distance
between such feature sets as FID_k. Here, per joint of the (frames, 22, 3) positions, per unit mass:

* the mean horizontal kinetic energy, 0.5 (v_x^2 + v_z^2) (J/kg, y up);
* the mean vertical kinetic energy, 0.5 v_y^2;
* the mean energy expenditure, taken as the mean magnitude of the acceleration |a| (m/s^2);

velocities and accelerations are first and second differences of consecutive frames at the motion's
`fps`. `KINETIC_FEATURE_NAMES` names the 66 columns, in that order (the 22 joints' horizontal
energies, then their vertical energies, then their accelerations).

The geometric features are fractions of frames, so a pose that jumps or a joint that jitters costs
them nothing; these averages of speed and acceleration see both. The three groups are on different
scales, so `fid_k` standardises every column by the reference (real) set's mean and standard
deviation before the Fréchet distance, as the Bailando evaluation does with its ground truth: one
scale for every engine measured against the same reference.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..skeleton import JOINTS
from .geometric import fid_g

KINETIC_FEATURE_NAMES = tuple(f"{group}:{j}" for group in ("kinetic_horizontal", "kinetic_vertical", "acceleration") for j in JOINTS)


def kinetic_features(p: ArrayLike, fps: float) -> np.ndarray:
    """(..., 66) kinetic features of (..., frames, 22, 3) joint positions in metres, y up (frames >= 3)."""
    p = np.asarray(p, np.float64)
    if p.shape[-3] < 3:
        raise ValueError(f"kinetic_features needs at least 3 frames, got {p.shape[-3]}")
    v = np.diff(p, axis=-3) * fps
    a = np.diff(p, n=2, axis=-3) * fps**2
    horizontal = 0.5 * (v[..., 0] ** 2 + v[..., 2] ** 2).mean(axis=-2)
    vertical = 0.5 * (v[..., 1] ** 2).mean(axis=-2)
    acceleration = np.linalg.norm(a, axis=-1).mean(axis=-2)
    return np.concatenate([horizontal, vertical, acceleration], axis=-1)


def fid_k(features: ArrayLike, reference: ArrayLike) -> float:
    """Fréchet distance of (N, 66) kinetic features to (M, 66) reference ones, both standardised by
    the reference's column means and standard deviations (a constant column is only centred)."""
    features = np.asarray(features, np.float64)
    reference = np.asarray(reference, np.float64)
    if reference.ndim != 2 or len(reference) < 2:
        raise ValueError(f"fid_k needs a (count, dims) reference set of at least 2 vectors, got {reference.shape}")
    mu, sd = reference.mean(0), reference.std(0)
    sd = np.where(sd > 0, sd, 1.0)
    return fid_g((features - mu) / sd, (reference - mu) / sd)
