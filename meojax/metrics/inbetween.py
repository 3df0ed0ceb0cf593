"""The in-betweening figures of LaFAN1 (Harvey et al. 2020): L2P, L2Q and NPSS.

Each takes a batch of windows (W, T, ...) of global positions or rotations, the result's and the
truth's, on the frames to measure (the gap); `meojax.inbetween` runs the protocol around them
(the windows, their canonical frame, the z-normalisation statistics).
"""

from __future__ import annotations

import numpy as np


def l2p(P: np.ndarray, P_truth: np.ndarray, std: np.ndarray | None = None) -> float:
    """Per frame, the L2 norm of every joint's global position error (W, T, J, 3), each
    coordinate divided by `std` (J, 3) when given (LaFAN1's z-normalisation: a unitless figure),
    in the positions' units without; the mean over windows and frames."""
    error = P - P_truth
    if std is not None:
        error = error / std
    return float(np.linalg.norm(error.reshape(*error.shape[:2], -1), axis=-1).mean())


def l2q(Q: np.ndarray, Q_truth: np.ndarray) -> float:
    """Per frame, the L2 norm of every joint's global rotation error as quaternions (W, T, J, 4),
    each sequence made sign-continuous in time first (`sign_continuous`, over the whole window,
    not only the frames measured); the mean over windows and frames."""
    return float(np.linalg.norm((Q - Q_truth).reshape(*Q.shape[:2], -1), axis=-1).mean())


def sign_continuous(Q: np.ndarray) -> np.ndarray:
    """Quaternions (W, L, J, 4) with signs flipped so each joint's sequence is continuous in time."""
    Q = Q.copy()
    for t in range(1, Q.shape[1]):
        flip = (Q[:, t] * Q[:, t - 1]).sum(-1, keepdims=True) < 0
        Q[:, t] = np.where(flip, -Q[:, t], Q[:, t])
    return Q


def npss(truth: np.ndarray, pred: np.ndarray) -> float:
    """Normalised power-spectrum similarity of (W, T, ...) sequences (Gopalakrishnan et al. 2019):
    per window and feature, the L1 distance between the cumulative normalised power spectra over
    time, weighted by the truth's power, then averaged over windows."""
    truth, pred = truth.reshape(*truth.shape[:2], -1), pred.reshape(*pred.shape[:2], -1)
    pt = np.abs(np.fft.rfft(truth, axis=1)) ** 2
    pp = np.abs(np.fft.rfft(pred, axis=1)) ** 2
    total_t, total_p = pt.sum(1), pp.sum(1)
    ct = np.cumsum(pt / np.maximum(total_t[:, None], 1e-12), axis=1)
    cp = np.cumsum(pp / np.maximum(total_p[:, None], 1e-12), axis=1)
    emd = np.abs(ct - cp).sum(1)  # (W, D)
    weights = np.maximum(total_t, 1e-12)
    return float(((emd * weights).sum(1) / weights.sum(1)).mean())
