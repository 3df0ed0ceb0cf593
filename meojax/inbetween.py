"""The in-betweening benchmark: how well an infill engine reconstructs real motion (LaFAN1's
protocol, Harvey et al. 2020; `../shared/docs/inbetweening.md`).

    meojax eval --task inbetween [--clips PATH ...] [--infill zero-velocity slerp spline diffusion]

Windows start every `STRIDE` frames of held-out clips (the Bandai validation split, or any clips
given). In each, `past` frames are known, a gap of n free frames follows (`GAPS`), then `future`
known frames (`SETTINGS`: LaFAN1's 10 and 1, and 16 and 16, the context an edit has). Every gap
length uses the same windows. The problem an engine gets holds the truth on the known frames and
interpolation across the gap (LERP root, SLERP local rotations), so the truth never reaches it
through a seed; it is padded to the engine's length bucket and run through the `Infiller`
exactly as `engine.apply` runs it (`jax.vmap`, one key for every window).

Figures on the gap frames (`metrics.inbetween` has L2P, L2Q and NPSS), each window centred on the
truth's root (XZ) and turned to face +Z at its last past frame:

- L2P: per frame, the L2 norm of all joints' global position errors, z-normalised per
  coordinate by the statistics of training windows (LaFAN1's unitless figure), and the same norm
  in metres;
- L2Q: the same over global rotations as quaternions, each sequence sign-continuous in time;
- NPSS: the power-weighted earth mover's distance between the truth's and the result's power
  spectra of the global quaternions over the gap (Gopalakrishnan et al. 2019);
- foot skate: the mean horizontal speed (m/s) of each foot's lowest joint on the frame pairs
  where the truth's foot is on the floor (`metrics.contact_steps`);
- jerk: the mean magnitude of the positions' third difference (m/s^3) over stencils that touch
  the gap.

Foot skate and jerk are also given for the truth. Every figure is also given as a ratio to the
interpolation baseline of the same run ("slerp").
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from .errors import MeojaxError
from .metrics.inbetween import l2p, l2q, npss, sign_continuous
from .skeleton import SMPL22

GAPS = (5, 15, 30, 45)
SETTINGS = ((10, 1), (16, 16))
"""(past, future) known frames around the gap."""
STRIDE = 40
FPS = 30.0
BATCH = 64
"""Windows per call of an engine (the last call padded with repeats)."""
STATS_WINDOWS = 2000
"""Training windows the z-normalisation statistics are taken over (at most)."""
DEFAULT_ENGINES = ("zero-velocity", "slerp", "spline", "diffusion")
STD_FLOOR = 1e-3
"""Metres: the least standard deviation a coordinate is z-normalised by (real motion's are centimetres)."""

PUBLISHED = {  # L2P on LaFAN1 as a ratio to interpolation, at gaps 5 / 15 / 30 / 45 (docs/inbetweening.md)
    "RMI (Harvey 2020)": (0.62, 0.52, 0.55, 0.65),
    "Δ-interpolator (Oreshkin 2023)": (0.35, 0.37, 0.43, None),
    "TST (Qin 2022)": (0.28, 0.32, 0.39, 0.49),
    "SILK (Akhoundi 2025)": (0.35, 0.30, 0.36, 0.46),
}
FIGURES = ("l2p", "l2p_m", "l2q", "npss", "foot_skate", "jerk")


@dataclasses.dataclass(frozen=True)
class Windows:
    """The truth of every window of one setting, (W, past + max gap + future, ...), at 30 fps."""

    root: np.ndarray
    rotations: np.ndarray
    past: int
    future: int
    clips: tuple[str, ...]
    """The clip of each window."""


def windows(clips: Sequence[tuple[str, object]], past: int, future: int, *, stride: int = STRIDE, gap: int = max(GAPS)) -> Windows:
    """Every window of `past + gap + future` frames starting every `stride` frames of each
    (name, Motion) clip."""
    length = past + gap + future
    roots, rots, names = [], [], []
    for name, m in clips:
        root, q = np.asarray(m.root, np.float32), np.asarray(m.rotations, np.float32)
        for s in range(0, len(root) - length + 1, stride):
            roots.append(root[s: s + length])
            rots.append(q[s: s + length])
            names.append(name)
    if not roots:
        raise MeojaxError(f"no clip is long enough for an in-betweening window of {length} frames")
    return Windows(np.stack(roots), np.stack(rots), past, future, tuple(names))


def interpolate(root: np.ndarray, q: np.ndarray, past: int, gap: int) -> tuple[np.ndarray, np.ndarray]:
    """(W, L, ...) windows with the gap replaced by LERP / SLERP between its two known frames."""
    a, b = past - 1, past + gap
    w = (np.arange(1, gap + 1) / (gap + 1))[None, :, None]
    root = root.copy()
    root[:, past: past + gap] = root[:, a: a + 1] * (1 - w) + root[:, b: b + 1] * w
    qa, qb = q[:, a: a + 1].astype(np.float64), q[:, b: b + 1].astype(np.float64)
    qb = np.where((qa * qb).sum(-1, keepdims=True) < 0, -qb, qb)
    dot = np.clip((qa * qb).sum(-1, keepdims=True), -1.0, 1.0)
    theta = np.arccos(dot)
    sin = np.sin(theta)
    ww = w[..., None]
    near = sin < 1e-6
    wa = np.where(near, 1 - ww, np.sin((1 - ww) * theta) / np.where(near, 1.0, sin))
    wb = np.where(near, ww, np.sin(ww * theta) / np.where(near, 1.0, sin))
    mid = wa * qa + wb * qb
    q = q.copy()
    q[:, past: past + gap] = (mid / np.linalg.norm(mid, axis=-1, keepdims=True)).astype(q.dtype)
    return root, q


def run_engine(infiller, truth_root: np.ndarray, truth_q: np.ndarray, past: int, gap: int, *, seed: int = 0,
               progress: Callable[[int], None] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The engine's answer on every window, through the `Infiller` as `engine.apply` calls it."""
    from .engine.batch import length_bucket, pad_batch, prng_key, run_infill
    from .infill import InfillProblem
    from .motion import Motion

    W, L = truth_root.shape[:2]
    src_root, src_q = interpolate(truth_root, truth_q, past, gap)
    n = length_bucket(L)
    known = np.zeros((BATCH, n), bool)
    known[:, :past] = known[:, past + gap: L] = True
    free = np.zeros((BATCH, n), bool)
    free[:, past: past + gap] = True
    padding = np.broadcast_to(np.arange(n) >= L, (BATCH, n))
    keys = np.broadcast_to(prng_key(seed), (BATCH, 2))
    out_root, out_q = np.empty_like(truth_root), np.empty_like(truth_q)
    for i in range(0, W, BATCH):
        idx = np.minimum(np.arange(i, i + BATCH), W - 1)
        source = Motion(pad_batch(src_root[idx], n), pad_batch(src_q[idx], n), FPS)  # the truth on the known frames: also the target
        root, q = run_infill(infiller, InfillProblem(source, source, known, free, padding), keys)
        take = min(BATCH, W - i)
        out_root[i: i + take] = np.asarray(root)[:take, :L]
        out_q[i: i + take] = np.asarray(q)[:take, :L]
        if progress is not None:
            progress(take)
    return out_root, out_q


# ------------------------------------------------------------------------------------------ figures


def _global(root: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World rotations (W, L, 22, 3, 3) and positions (W, L, 22, 3), float64."""
    from .kinematics.reference import forward_kinematics_np, quat_to_matrix_np

    return forward_kinematics_np(SMPL22, quat_to_matrix_np(q), np.asarray(root, np.float64))


def _canonical(R: np.ndarray, P: np.ndarray, reference: np.ndarray, frame: int) -> tuple[np.ndarray, np.ndarray]:
    """Positions and global rotations as quaternions of each window, centred on the root (XZ)
    and turned to face +Z at `frame` of `reference` (positions (W, L, 22, 3): the truth's)."""
    from .kinematics.reference import matrix_to_quat_np
    from .motion import body_axes_from_positions

    fwd, _ = body_axes_from_positions(reference[:, frame])
    yaw = np.arctan2(fwd[:, 0], fwd[:, 2])  # turning by -yaw about +y sends forward to +z
    c, s = np.cos(yaw), np.sin(yaw)
    turn = np.zeros((len(yaw), 3, 3))
    turn[:, 0, 0], turn[:, 0, 2], turn[:, 1, 1], turn[:, 2, 0], turn[:, 2, 2] = c, -s, 1.0, s, c
    centre = reference[:, frame, 0] * np.array([1.0, 0.0, 1.0])
    P = np.einsum("wij,wlkj->wlki", turn, P - centre[:, None, None])
    Q = matrix_to_quat_np(np.einsum("wij,wlkjm->wlkim", turn, R))
    return P, Q


@dataclasses.dataclass(frozen=True)
class Statistics:
    """Per-coordinate mean and standard deviation (22, 3) of canonical global positions over
    training windows: LaFAN1's z-normalisation."""

    mean: np.ndarray
    std: np.ndarray
    windows: int
    source: str


def statistics(clips: Sequence[tuple[str, object]], past: int = 10, *, source: str, limit: int = STATS_WINDOWS) -> Statistics:
    w = windows(clips, past, 1)
    step = max(1, len(w.root) // limit)
    R, P = _global(w.root[::step], w.rotations[::step])
    P, _ = _canonical(R, P, P, past - 1)
    flat = P.reshape(-1, len(SMPL22.names), 3)
    # a coordinate that barely varies (a synthetic clip's) is scaled as if it varied by STD_FLOOR:
    # dividing by less would blow float32 rounding of the positions up into the figure
    return Statistics(flat.mean(0), np.maximum(flat.std(0), STD_FLOOR), len(w.root[::step]), source)


def figures(truth_root, truth_q, root, q, past: int, gap: int, stats: Statistics) -> dict:
    """The figures of one engine on one setting and gap (module docstring), and the truth's own
    foot skate and jerk."""
    from .metrics.contact import contact_steps

    Rt, Pt = _global(truth_root, truth_q)
    R, P = _global(root, q)
    P, Q = _canonical(R, P, Pt, past - 1)
    Pt, Qt = _canonical(Rt, Pt, Pt, past - 1)
    gap_frames = slice(past, past + gap)
    Qt_c, Q_c = sign_continuous(Qt), sign_continuous(Q)
    n = npss(Qt_c[:, gap_frames].reshape(len(P), gap, -1), Q_c[:, gap_frames].reshape(len(P), gap, -1))
    # frame pairs (t - 1, t) that touch the gap: t from past to past + gap
    pairs = slice(past - 1, past + gap)
    skate, skate_truth = [], []
    for w in range(len(P)):
        contact, truth_speed = contact_steps(Pt[w], FPS)
        _, speed = contact_steps(P[w], FPS)
        c = contact[pairs]
        if c.any():
            skate.append(speed[pairs][c].mean())
            skate_truth.append(truth_speed[pairs][c].mean())
    # third differences k..k+3 that touch the gap: k from past - 3 to past + gap - 1
    lo, hi = max(past - 3, 0), past + gap
    d3 = np.diff(P, n=3, axis=1)[:, lo:hi] * FPS ** 3
    d3t = np.diff(Pt, n=3, axis=1)[:, lo:hi] * FPS ** 3
    return {"l2p": l2p(P[:, gap_frames], Pt[:, gap_frames], stats.std), "l2p_m": l2p(P[:, gap_frames], Pt[:, gap_frames]),
            "l2q": l2q(Q_c[:, gap_frames], Qt_c[:, gap_frames]), "npss": n,
            "foot_skate": float(np.mean(skate)) if skate else float("nan"),
            "jerk": float(np.linalg.norm(d3, axis=-1).mean()),
            "truth_foot_skate": float(np.mean(skate_truth)) if skate_truth else float("nan"),
            "truth_jerk": float(np.linalg.norm(d3t, axis=-1).mean()),
            "contact_windows": len(skate)}


# ------------------------------------------------------------------------------------------ the run


@dataclasses.dataclass
class InbetweenResult:
    rows: list[dict]
    """One per (setting, gap, engine): the figures and their ratios to "slerp"."""
    windows: dict[str, int]
    """Windows per setting."""
    clips: int
    stats: Statistics

    def to_json(self, path: str | Path) -> None:
        from .io.atomic import atomic_write_bytes

        data = {"task": "inbetween", "clips": self.clips, "windows": self.windows,
                "normalisation": {"windows": self.stats.windows, "source": self.stats.source},
                "published_l2p_ratios": PUBLISHED, "rows": self.rows}
        atomic_write_bytes(path, json.dumps(data, indent=1, default=lambda x: None if isinstance(x, float) and not math.isfinite(x) else x).encode())


def evaluate(clips: Sequence[tuple[str, object]], engines: Sequence[tuple[str, object]], *, stats: Statistics,
             settings=SETTINGS, gaps=GAPS, seed: int = 0, limit: int | None = None, progress=None, say=None) -> InbetweenResult:
    """Run every engine (name, Infiller) on every setting and gap of `clips` (name, Motion at
    30 fps); "slerp" is added when missing, as the figures' denominator. `progress(n)` is told
    of every n windows done, `say(text)` of every engine run begun."""
    from .engine import make_infiller

    engines = list(engines)
    if "slerp" not in [name for name, _ in engines]:
        engines.insert(0, ("slerp", "slerp"))
    engines = [(name, make_infiller(spec)) for name, spec in engines]
    rows, counts = [], {}
    for past, future in settings:
        w = windows(clips, past, future)
        if limit is not None:
            w = dataclasses.replace(w, root=w.root[:limit], rotations=w.rotations[:limit], clips=w.clips[:limit])
        counts[f"P{past}/F{future}"] = len(w.root)
        for gap in gaps:
            L = past + gap + future
            truth_root, truth_q = w.root[:, :L], w.rotations[:, :L]
            base = None
            for name, infiller in engines:
                if say is not None:
                    say(f"P{past}/F{future}, gap {gap}: {name} on {len(truth_root)} windows")
                root, q = run_engine(infiller, truth_root, truth_q, past, gap, seed=seed, progress=progress)
                f = figures(truth_root, truth_q, root, q, past, gap, stats)
                row = {"past": past, "future": future, "gap": gap, "engine": name, "windows": len(truth_root), **f}
                rows.append(row)
                if name == "slerp":
                    base = row
            for row in rows[-len(engines):]:
                for k in FIGURES:
                    row[f"{k}_vs_slerp"] = row[k] / base[k] if base[k] else float("nan")
    return InbetweenResult(rows, counts, len({c for c, _ in clips}), stats)


def format_tables(result: InbetweenResult) -> str:
    """Per setting: L2P as a ratio to SLERP by gap beside the published anchors, then each
    figure's absolute values."""
    lines = [f"In-betweening: {result.clips} clips; windows {', '.join(f'{k}: {v}' for k, v in result.windows.items())}; "
             f"L2P z-normalised over {result.stats.windows} windows of {result.stats.source}"]
    for setting in result.windows:
        past, future = (int(x[1:]) for x in setting.split("/"))
        rows = [r for r in result.rows if r["past"] == past and r["future"] == future]
        gaps = sorted({r["gap"] for r in rows})
        engines = list(dict.fromkeys(r["engine"] for r in rows))
        cell = {(r["engine"], r["gap"]): r for r in rows}
        lines.append("")
        lines.append(f"{setting} ({past} past frames known, {future} future): L2P as a ratio to SLERP, by gap")
        head = f"{'engine':<30}" + "".join(f"{g:>8}" for g in gaps)
        lines.append(head)
        lines.append("-" * len(head))
        for e in engines:
            lines.append(f"{e:<30}" + "".join(f"{cell[(e, g)]['l2p_vs_slerp']:>8.3f}" for g in gaps))
        if (past, future) == (10, 1):
            for name, ratios in PUBLISHED.items():
                by_gap = dict(zip(GAPS, ratios))
                lines.append(f"{name + ' (LaFAN1)':<30}" + "".join(f"{by_gap[g]:>8.2f}" if by_gap.get(g) else f"{'-':>8}" for g in gaps))
        lines.append("")
        lines.append(f"{setting}: gap, engine, L2P, L2P (m), L2Q, NPSS, foot skate (m/s; truth), jerk (m/s^3; truth)")
        for g in gaps:
            for e in engines:
                r = cell[(e, g)]
                lines.append(f"{g:>4}  {e:<28}{r['l2p']:>8.3f}{r['l2p_m']:>8.3f}{r['l2q']:>8.3f}{r['npss']:>8.4f}"
                             f"{r['foot_skate']:>8.3f} ({r['truth_foot_skate']:.3f}){r['jerk']:>8.1f} ({r['truth_jerk']:.1f})")
    return "\n".join(lines)


def plot(result: InbetweenResult, path: str | Path) -> None:
    """L2P as a ratio to SLERP by gap, one panel per setting, the published LaFAN1 anchors
    dashed beside the engines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .io.atomic import atomic_target

    settings = list(result.windows)
    fig, axes = plt.subplots(1, len(settings), figsize=(6 * len(settings), 4.2), squeeze=False)
    for ax, setting in zip(axes[0], settings):
        past, future = (int(x[1:]) for x in setting.split("/"))
        rows = [r for r in result.rows if r["past"] == past and r["future"] == future]
        for e in dict.fromkeys(r["engine"] for r in rows):
            pts = sorted((r["gap"], r["l2p_vs_slerp"]) for r in rows if r["engine"] == e)
            ax.plot(*zip(*pts), marker="o", label=e)
        for name, ratios in PUBLISHED.items():
            pts = [(g, r) for g, r in zip(GAPS, ratios) if r is not None]
            ax.plot(*zip(*pts), linestyle="--", linewidth=1, alpha=0.7, label=f"{name} (LaFAN1)")
        ax.set_title(f"{setting}: {past} past, {future} future frames known")
        ax.set_xlabel("gap (frames at 30 fps)")
        ax.set_ylabel("L2P / SLERP's")
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0][-1].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    with atomic_target(path, suffix=Path(path).suffix) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
