"""Render a motion (and optionally a second one to compare with) as an animated stick figure.

One matplotlib figure (Agg, no pyplot) is built once and its artists are updated frame by frame;
the frames go to a GIF (Pillow) or an MP4 (imageio-ffmpeg). The file is written to a temporary
file beside the target and renamed into place, so a failure leaves no partial file.

Conventions: the world is y up, metres; it is drawn on matplotlib's 3D axes as (x, -z, y), which
puts y on the vertical and is a rotation (plain (x, z, y) would mirror the scene, swapping the
character's left and right on screen).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import MeojaxError
from ..io.atomic import atomic_target
from ..skeleton import FOOT_JOINTS, JOINTS, PARENTS, SMPL22

SUPPORTED_FORMATS = (".gif", ".mp4")
LAYOUTS = ("beside", "overlay")
DEFAULT_LABELS = ("edited", "source")
MAX_DEFAULT_FPS = 30.0
"""Without `fps`, at most this many frames per second of output (and never more than the clip's)."""

# Look.
BACKGROUND = "#f5f4f0"
LEFT_COLOR = "#1f6fd1"  # the character's left side: blue
RIGHT_COLOR = "#e0452b"  # the character's right side: red-orange
SPINE_COLOR = "#34343c"  # pelvis, spine, neck, head: charcoal
GHOST_COLOR = "#8c8c8c"
GHOST_ALPHA = 0.45
GRID_COLOR = (0.45, 0.45, 0.43)
TEXT_COLOR = "#2b2b30"
ELEVATION_DEG = 16.0
AZIMUTH_OFFSET_DEG = 35.0
"""Without a main direction of movement, the camera is in front, turned this far to the left."""
CAMERA_FRONT_DEG = 35.0
"""The side-on camera is turned this far from the side toward the character's front."""
BESIDE_OFFSET_M = 1.0
NOSE_LENGTH_M = 0.13
CAMERA_SMOOTHING_S = 0.6
"""Standard deviation (seconds) of the Gaussian that smooths the pelvis path the camera follows."""
CAMERA_MAX_LAG_M = 0.6
"""The view centre stays within this horizontal distance of the pelvis, however fast it moves."""
GRID_STEP_M = 0.5
GRID_RADIUS_M = 3.5
VIEW_HALF_RANGE = 0.78
"""Half the side of the viewed cube, in body heights (constant zoom)."""
LABEL_MARGIN = 0.02
"""The titles keep this far from the frame's sides (a fraction of its width)."""
LABEL_GAP_PX = 14.0
"""The least space between the two titles of a comparison side by side (pixels at 480 high)."""

_HEAD = JOINTS.index("head")
_PELVIS = JOINTS.index("pelvis")
_BONES = tuple((p, c) for c, p in enumerate(PARENTS) if p >= 0)
_UNMARKED = tuple(JOINTS.index(n) for n in ("spine1", "spine2", "spine3"))


def _marked_ends(parent: int, child: int) -> list[int]:
    """Which ends of a bone line carry a joint dot (0: parent, 1: child)."""
    if child == _HEAD:  # its line's marker is the big head; the neck's dot comes from the neck bone
        return [1]
    return [end for end, j in ((0, parent), (1, child)) if j not in _UNMARKED]


def _chains() -> tuple[tuple[int, ...], ...]:
    """The tree as unbranched polylines (each drawn as one stroke, so translucency does not pile up)."""
    children = [[c for c, p in enumerate(PARENTS) if p == j] for j in range(len(PARENTS))]
    chains, stack = [], [(0, c) for c in children[0]]
    while stack:
        start, j = stack.pop()
        chain = [start, j]
        while len(children[j]) == 1:
            j = children[j][0]
            chain.append(j)
        chains.append(tuple(chain))
        stack.extend((j, c) for c in children[j])
    return tuple(chains)


_CHAINS = _chains()
_NAN_ROW = np.full((1, 3), np.nan)


def _path(chains, brk: int, tail=()) -> np.ndarray:
    """Row indices that draw the chains as one polyline, a break (row `brk`, NaN) between them."""
    return np.array([j for c in chains for j in (brk, *c)][1:] + list(tail))


_CHAIN_PATH = _path(_CHAINS, len(JOINTS))
"""Into [positions; NaN]."""
_GHOST_PATH = _path(_CHAINS, len(JOINTS) + 1, (len(JOINTS) + 1, _HEAD, len(JOINTS)))
"""Into [positions; nose; NaN]: the chains, then head -> nose."""
_GHOST_HEAD_AT = len(_GHOST_PATH) - 2


def _side_color(joint: int) -> str:
    name = JOINTS[joint]
    return LEFT_COLOR if name.startswith("left_") else RIGHT_COLOR if name.startswith("right_") else SPINE_COLOR


def _to_plot(p: np.ndarray) -> np.ndarray:
    """World (x, y, z), y up -> plot (x, -z, y), z up (a proper rotation)."""
    return np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)


def _gaussian_smooth(x: np.ndarray, sigma_frames: float) -> np.ndarray:
    """Smooth (T, d) along time with edge padding."""
    if sigma_frames < 0.5 or len(x) < 2:
        return x.copy()
    r = int(math.ceil(3 * sigma_frames))
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma_frames) ** 2)
    k /= k.sum()
    padded = np.concatenate([np.repeat(x[:1], r, 0), x, np.repeat(x[-1:], r, 0)])
    return np.stack([np.convolve(padded[:, i], k, mode="valid") for i in range(x.shape[1])], axis=1)


def _facing(P: np.ndarray) -> np.ndarray:
    """Unit horizontal forward (world x, z) of the body over the clip, from hips and shoulders."""
    i = JOINTS.index
    across = P[:, i("left_hip")] - P[:, i("right_hip")] + P[:, i("left_shoulder")] - P[:, i("right_shoulder")]
    fwd = np.stack([-across[:, 2], across[:, 0]], -1)  # (across x up) in (x, z)
    fwd /= np.maximum(np.linalg.norm(fwd, axis=1, keepdims=True), 1e-9)
    mean = fwd.mean(0)
    if np.linalg.norm(mean) < 0.3:  # turning on the spot: take the start
        mean = fwd[: max(1, min(len(fwd), 15))].mean(0)
    n = np.linalg.norm(mean)
    return mean / n if n > 1e-6 else np.array([0.0, 1.0])


_EFFECTORS = tuple(
    JOINTS.index(n) for n in ("left_wrist", "right_wrist", "left_ankle", "right_ankle", "left_foot", "right_foot")
)


def _camera_direction(P: np.ndarray) -> np.ndarray:
    """Horizontal unit vector (world x, z) from the body toward the camera.

    The camera looks across the clip's main horizontal direction of movement (the principal axis of
    the hands' and feet's paths relative to the pelvis, and of the pelvis's own travel), so that a
    punch or a kick is seen from the side rather than end-on; it is turned CAMERA_FRONT_DEG toward
    the character's front so the face and both sides stay readable, and sits on the side of the limb
    that moves most. Without a clear main direction it is the three-quarter front view.
    """
    fwd = _facing(P)
    left = np.array([fwd[1], -fwd[0]])  # facing +z, the left is +x
    th = math.radians(AZIMUTH_OFFSET_DEG)
    three_quarter = math.cos(th) * fwd + math.sin(th) * left
    xz = P[..., [0, 2]]
    rel = xz[:, list(_EFFECTORS)] - xz[:, None, _PELVIS]
    rel = rel - rel.mean(0)
    travel = xz[:, _PELVIS] - xz[:, _PELVIS].mean(0)
    samples = np.concatenate([rel.reshape(-1, 2), travel])
    cov = samples.T @ samples / len(samples)
    evals, evecs = np.linalg.eigh(cov)
    if evals[1] < 0.02**2 or evals[1] < 1.5 * evals[0]:
        return three_quarter
    u = evecs[:, 1]
    if u @ fwd < 0:
        u = -u
    n = np.array([-u[1], u[0]])
    # the side of the limb that moves most (left limbs are effectors 0, 2, 4)
    spread = (rel**2).sum(axis=(0, 2))
    on_left = spread[0::2].sum() >= spread[1::2].sum()
    if (n @ left > 0) != on_left:
        n = -n
    a = math.radians(CAMERA_FRONT_DEG)
    return math.sin(a) * u + math.cos(a) * n


def _frame_step(src_fps: float, out_fps: float) -> float:
    """Source frames per output frame, snapped to a whole number within 1% (so that a BVH's
    0.033333 s frame time plays every frame at 30 fps, and 120 fps takes every 4th)."""
    r = src_fps / out_fps
    return float(round(r)) if r >= 0.99 and abs(r - round(r)) < 0.01 * r else r


def _frame_indices(num_frames: int, step: float, n_out: int) -> np.ndarray:
    """Source frame shown at each output frame (held at the last one past the end)."""
    return np.minimum(np.floor(np.arange(n_out) * step + 1e-6).astype(int), num_frames - 1)


def _frames_needed(num_frames: int, step: float) -> int:
    return int(math.floor((num_frames - 1) / step + 1e-6)) + 1


def _positions_and_nose(motion) -> tuple[np.ndarray, np.ndarray]:
    """World joint positions (T, 22, 3) and the tip of a short nose on the head (T, 3).

    The nose points where the chest faces (square to the shoulder line), tipped with the neck; it is
    built from positions because a leaf joint's twist (the head's, the neck's about its bone) moves
    no joint and is arbitrary in retargeted clips.
    """
    from ..kinematics import joint_positions

    P = np.asarray(joint_positions(motion), np.float64)
    i = JOINTS.index
    up = P[:, _HEAD] - P[:, i("neck")]
    up /= np.maximum(np.linalg.norm(up, axis=-1, keepdims=True), 1e-9)
    across = P[:, i("left_shoulder")] - P[:, i("right_shoulder")]
    fwd = np.cross(across, up)
    fwd /= np.maximum(np.linalg.norm(fwd, axis=-1, keepdims=True), 1e-9)
    return P, P[:, _HEAD] + NOSE_LENGTH_M * fwd


def _check_motion(motion, what: str) -> None:
    from ..motion import Motion

    if not isinstance(motion, Motion):
        raise MeojaxError(f"render: {what} must be a meojax.Motion, got {type(motion).__name__}")
    if motion.num_frames < 1:
        raise MeojaxError(f"render: {what} has no frames")


def _mp4_writer_module():
    try:
        import imageio.v2 as imageio
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        raise MeojaxError(
            "writing .mp4 needs imageio and imageio-ffmpeg: pip install meojax[video] (or write a .gif)"
        ) from None
    return imageio


def render(
    motion,
    path,
    *,
    compare=None,
    labels=DEFAULT_LABELS,
    fps: float | None = None,
    size: tuple[int, int] = (640, 480),
    layout: str = "beside",
) -> None:
    """Render `motion` to an animated `.gif` or `.mp4` at `path`.

    compare: a second Motion drawn as a translucent grey ghost; `layout="beside"` puts it 1 m to
    the screen's left of the main one, `layout="overlay"` draws it in place, behind. When the two
    differ in length, the shorter holds its last frame until the longer ends.
    labels: (main, compare) names shown on the frames; with no `compare`, labels[0] is shown only
    when it differs from the default.
    fps: frames per second of output; the clip is subsampled to it (default: the clip's rate, at
    most 30). size: (width, height) in pixels (an MP4's odd dimension is padded by one pixel).
    Each frame shows "frame i / T": the main clip's 0-based frame index (as MEO programs count) and
    its length. The file appears whole or not at all.
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in SUPPORTED_FORMATS:
        raise MeojaxError(f"render: cannot write {path.name!r}: supported formats are {', '.join(SUPPORTED_FORMATS)}")
    if layout not in LAYOUTS:
        raise MeojaxError(f"render: layout must be one of {', '.join(map(repr, LAYOUTS))}, got {layout!r}")
    _check_motion(motion, "motion")
    if compare is not None:
        _check_motion(compare, "compare")
    try:
        width, height = (int(size[0]), int(size[1]))
    except (TypeError, ValueError, IndexError):
        raise MeojaxError(f"render: size must be (width, height) in pixels, got {size!r}") from None
    if not (16 <= width <= 8192 and 16 <= height <= 8192):
        raise MeojaxError(f"render: size must be between 16 and 8192 pixels a side, got {size!r}")
    if fps is not None and not (fps > 0 and math.isfinite(fps)):
        raise MeojaxError(f"render: fps must be positive, got {fps!r}")
    labels = (labels,) if isinstance(labels, str) else tuple(str(s) for s in labels)
    labels = labels[:2] + DEFAULT_LABELS[len(labels):]
    imageio = _mp4_writer_module() if ext == ".mp4" else None

    P, nose = _positions_and_nose(motion)
    Q, qnose = _positions_and_nose(compare) if compare is not None else (None, None)
    src_fps = max(motion.fps, compare.fps) if compare is not None else motion.fps
    step = _frame_step(motion.fps, float(fps) if fps is not None else min(src_fps, MAX_DEFAULT_FPS))
    out_fps = motion.fps / step
    n_out = _frames_needed(motion.num_frames, step)
    if compare is not None:
        cmp_step = _frame_step(compare.fps, out_fps)
        n_out = max(n_out, _frames_needed(compare.num_frames, cmp_step))
    idx_main = _frame_indices(motion.num_frames, step, n_out)
    idx_cmp = _frame_indices(compare.num_frames, cmp_step, n_out) if compare is not None else None

    scene = _Scene(
        P, Q, nose, qnose, motion.fps, compare.fps if compare is not None else None, idx_main, idx_cmp, out_fps,
        width, height, layout, labels, show_main_label=compare is not None or labels[0] != DEFAULT_LABELS[0],
    )
    try:
        with atomic_target(path, suffix=ext) as tmp:
            frames = (scene.draw(k) for k in range(n_out))
            if ext == ".gif":
                _write_gif(str(tmp), frames, n_out, out_fps, scene)
            else:
                _write_mp4(str(tmp), frames, out_fps, imageio)
    finally:
        scene.close()


def _gif_durations(n: int, fps: float) -> list[int]:
    """Per-frame durations in ms, multiples of 10 (GIF's unit), whose running sum tracks n / fps."""
    ends = np.round(np.arange(1, n + 1) * (100.0 / fps)).astype(int) * 10
    d = np.diff(np.concatenate([[0], ends]))
    return [int(max(v, 10)) for v in d]


def _write_gif(tmp: str, frames, n: int, fps: float, scene: "_Scene") -> None:
    from PIL import Image

    # One palette for the whole clip, taken from a few frames, so colours do not flicker.
    samples = sorted({0, n // 2, n - 1})
    strip = np.concatenate([scene.draw(k) for k in samples], axis=0)
    palette = Image.fromarray(strip).quantize(colors=255, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], duration=_gif_durations(n, fps),
                   loop=0, optimize=False, disposal=1)


def _write_mp4(tmp: str, frames, fps: float, imageio) -> None:
    import warnings

    with warnings.catch_warnings():
        # ffmpeg runs as a subprocess (fork and exec at once, started with the first frame); JAX's
        # at-fork hook warns about every fork, which is harmless here
        warnings.filterwarnings("ignore", message=r"os\.fork\(\) was called", category=RuntimeWarning)
        writer = imageio.get_writer(tmp, format="FFMPEG", mode="I", fps=fps, codec="libx264", quality=8,
                                    pixelformat="yuv420p", macro_block_size=1, ffmpeg_log_level="error")
        try:
            for f in frames:
                h, w = f.shape[:2]
                if h % 2 or w % 2:  # yuv420p needs even dimensions
                    f = np.pad(f, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")
                writer.append_data(f)
        finally:
            writer.close()


def _fit_text(artist, text: str, max_px: float, renderer, suffix: str = "") -> None:
    """Set `artist` to `text` + `suffix`, the middle of `text` cut to an ellipsis as far as needed
    for it to be at most `max_px` wide."""

    def width(s: str) -> float:
        artist.set_text(s + suffix)
        return artist.get_window_extent(renderer).width

    if width(text) <= max_px:
        return
    lo, hi = 0, len(text) - 1  # characters of `text` kept: lo always fits
    while lo < hi:
        n = (lo + hi + 1) // 2
        if width(_ellipsized(text, n)) <= max_px:
            lo = n
        else:
            hi = n - 1
    width(_ellipsized(text, lo))


def _ellipsized(text: str, keep: int) -> str:
    """`text` with all but `keep` of its characters cut from the middle, where an ellipsis stands
    (a file name keeps its start and its extension)."""
    head = (keep + 1) // 2
    return text[:head] + "\u2026" + text[len(text) - (keep - head):]


def _spread_labels(centres, widths, gap: float, lo: float, hi: float) -> np.ndarray:
    """Horizontal centres of two labels, from where each would be (`centres`): moved apart, each
    by half, until there is `gap` between them, then together until both lie within [lo, hi]
    (which they do when their widths and the gap add up to no more than hi - lo)."""
    c, w = np.asarray(centres, np.float64).copy(), np.asarray(widths, np.float64)
    a, b = (0, 1) if c[0] <= c[1] else (1, 0)  # a: the one on the left
    overlap = (w[a] + w[b]) / 2 + gap - (c[b] - c[a])
    if overlap > 0:
        c[a] -= overlap / 2
        c[b] += overlap / 2
    c += max(0.0, lo - (c[a] - w[a] / 2))
    c += min(0.0, hi - (c[b] + w[b] / 2))
    return c


class _Scene:
    """The figure and its artists, built once; `draw` poses them for one frame and rasterises."""

    def __init__(
        self, P, Q, nose, qnose, fps, cmp_fps, idx_main, idx_cmp, out_fps, width, height, layout, labels,
        show_main_label,
    ):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.markers import MarkerStyle
        from matplotlib.path import Path as MPath
        from matplotlib.transforms import Affine2D
        from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the 3d projection)
        from mpl_toolkits.mplot3d.art3d import Line3DCollection

        self.P, self.fps = P, fps
        self.idx_main, self.idx_cmp, self.out_fps = idx_main, idx_cmp, out_fps
        self.layout, self.labels = layout, labels
        self.width, self.height = width, height
        rest = SMPL22.rest_positions
        body_height = float(rest[:, 1].max() - rest[:, 1].min()) + 0.1  # + the top of the head
        beside = Q is not None and layout == "beside"
        self.half = VIEW_HALF_RANGE * body_height + (0.5 * BESIDE_OFFSET_M if beside else 0.0)

        # Camera: fixed elevation and azimuth (see _camera_direction), following the pelvis.
        d = _camera_direction(P)
        cam = np.array([d[0], -d[1]])  # plot xy
        self.azim = math.degrees(math.atan2(cam[1], cam[0]))
        a, e = math.radians(self.azim), math.radians(ELEVATION_DEG)
        self.toward_camera = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
        screen_right = np.array([-math.sin(a), math.cos(a), 0.0])  # plot coordinates

        self.Pp = _to_plot(P)
        self.nose = _to_plot(nose)
        self.Qp = self.qnose = None
        if Q is not None:
            self.Qp, self.qnose = _to_plot(Q), _to_plot(qnose)
            if layout == "beside":
                self.Qp = self.Qp - BESIDE_OFFSET_M * screen_right
                self.qnose = self.qnose - BESIDE_OFFSET_M * screen_right
        self._camera_path(cmp_fps)
        self.floor_view = 0.42 * body_height  # height of the view centre above the floor
        self.label_height = body_height + 0.1

        dpi = 100.0
        fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi, facecolor=BACKGROUND)
        self.canvas = FigureCanvasAgg(fig)
        self.fig = fig
        ax = fig.add_axes((0.0, 0.0, 1.0, 1.0), projection="3d", computed_zorder=False)
        ax.set_facecolor(BACKGROUND)
        ax.set_axis_off()
        ax.view_init(elev=ELEVATION_DEG, azim=self.azim)
        ax.set_proj_type("persp", focal_length=1.6)
        ax.set_box_aspect((1, 1, 1), zoom=1.6)
        self.ax = ax
        scale = height / 480.0
        self.scale = scale

        # Floor grid: world-fixed lines near the view centre, fading with distance.
        self.grid = Line3DCollection([], linewidths=0.9 * scale, zorder=1)
        ax.add_collection3d(self.grid, autolim=False)

        # Shadows: the bones squashed onto the floor, plus a darker blob under each foot.
        flat = MarkerStyle(MPath.unit_circle().transformed(Affine2D().scale(1.0, max(0.25, math.sin(e)))))
        # Each is one path (chains joined by NaN breaks), so overlapping strokes do not darken.
        stroke = dict(solid_capstyle="round", solid_joinstyle="round", linewidth=7.0 * scale)
        (self.shadow,) = ax.plot([0], [0], [0], color=(0, 0, 0, 0.09), zorder=2, **stroke)
        self.feet_shadow = [ax.plot([0], [0], [0], marker=flat, markersize=15 * scale, linestyle="none",
                                    markeredgewidth=0, zorder=3)[0] for _ in FOOT_JOINTS[:2]]
        self.ghost_shadow = self.ghost = None
        if Q is not None:
            (self.ghost_shadow,) = ax.plot([0], [0], [0], color=(0, 0, 0, 0.05), zorder=2, **stroke)
            # The ghost (comparison): one translucent grey path (with its nose) behind the main figure.
            (self.ghost,) = ax.plot([0], [0], [0], color=GHOST_COLOR, alpha=GHOST_ALPHA, zorder=4, marker="o",
                                    markevery=[_GHOST_HEAD_AT], markersize=13 * scale, markeredgewidth=0,
                                    **{**stroke, "linewidth": 5.5 * scale})

        # The main figure: one line per bone (depth-sorted each frame) with a dot at both ends, so the
        # dot at a joint shows whichever of its bones is drawn last (no dots on the short spine links,
        # which would only make a string of beads).
        self.bones = []
        for parent, child in _BONES:
            color = _side_color(child)
            (line,) = ax.plot([0, 0], [0, 0], [0, 0], color=color, linewidth=6.0 * scale, solid_capstyle="round",
                              marker="o", markevery=_marked_ends(parent, child),
                              markersize=(15 if child == _HEAD else 6.5) * scale,
                              markerfacecolor=color if child == _HEAD else "white", markeredgecolor=color,
                              markeredgewidth=1.8 * scale)
            self.bones.append(line)
        (self.nose_line,) = ax.plot([0, 0], [0, 0], [0, 0], color=SPINE_COLOR, linewidth=4.0 * scale,
                                    solid_capstyle="round")
        (self.pelvis_dot,) = ax.plot([0], [0], [0], marker="o", markersize=7.5 * scale, markerfacecolor="white",
                                     markeredgecolor=SPINE_COLOR, markeredgewidth=1.8 * scale, linestyle="none")

        # The 3D axes fit a square inside the figure; let the scene use the whole frame.
        for artist in (*ax.lines, *ax.collections):
            artist.set_clip_on(False)

        # Text.
        fs = 11 * scale
        self.counter = fig.text(0.02, 0.025, "", fontsize=fs, color=TEXT_COLOR, family="monospace")
        line = 1.45 * fs / (72.0 / dpi * height)  # one text line, in figure heights
        fig.text(0.98, 0.025 + line, "\u25cf left side", fontsize=fs, color=LEFT_COLOR, ha="right", weight="bold")
        fig.text(0.98, 0.025, "\u25cf right side", fontsize=fs, color=RIGHT_COLOR, ha="right", weight="bold")
        self.head_labels = []
        renderer = self.canvas.get_renderer()
        self.label_margin = LABEL_MARGIN * width
        self.label_gap = LABEL_GAP_PX * scale
        whole = width - 2 * self.label_margin  # the widest a title may be
        title = dict(fontsize=12 * scale, weight="bold")
        if Q is not None and layout == "beside":
            # above each figure, in screen space (placed each frame by _place_head_labels), each at
            # most half the frame wide, so that the two always fit side by side
            for text, color in ((labels[0], TEXT_COLOR), (labels[1], GHOST_COLOR)):
                t = fig.text(0.5, 0.5, "", color=color, ha="center", va="bottom", **title)
                _fit_text(t, text, (whole - self.label_gap) / 2, renderer)
                self.head_labels.append(t)
            extents = [t.get_window_extent(renderer) for t in self.head_labels]
            self.head_label_widths = np.array([e.width for e in extents])
            self.head_label_top = (1.0 - LABEL_MARGIN) * height - max(e.height for e in extents)
            """The highest a title's baseline may be, for the title to stay inside the frame."""
        elif Q is not None:
            _fit_text(fig.text(0.02, 0.96, "", color=TEXT_COLOR, va="top", **title), labels[0], whole, renderer)
            _fit_text(fig.text(0.02, 0.96 - line * 12 / 11, "", color=GHOST_COLOR, va="top", **title),
                      labels[1], whole, renderer, suffix=" (grey)")
        elif show_main_label:
            _fit_text(fig.text(0.02, 0.96, "", color=TEXT_COLOR, va="top", **title), labels[0], whole, renderer)

    def _camera_path(self, cmp_fps) -> None:
        """The smoothed horizontal pelvis path of each motion (plot x, y), per source frame."""

        def follow(pelvis, fps):
            smooth = _gaussian_smooth(pelvis, CAMERA_SMOOTHING_S * fps)
            lag = smooth - pelvis
            n = np.linalg.norm(lag, axis=1, keepdims=True)
            return pelvis + lag * np.minimum(1.0, CAMERA_MAX_LAG_M / np.maximum(n, 1e-9))

        self._main_centre = follow(self.Pp[:, _PELVIS, :2], self.fps)
        self._cmp_centre = follow(self.Qp[:, _PELVIS, :2], cmp_fps) if self.Qp is not None else None

    def _centre(self, i: int, j: int | None) -> np.ndarray:
        c = self._main_centre[i]
        if j is not None:
            c = 0.5 * (c + self._cmp_centre[j])
        return np.array([c[0], c[1], self.floor_view])

    def _grid_segments(self, centre: np.ndarray):
        step, r = GRID_STEP_M, GRID_RADIUS_M
        sub = step / 2.0
        x0 = math.floor((centre[0] - r) / step) * step
        y0 = math.floor((centre[1] - r) / step) * step
        lines = np.arange(0, 2 * r / step + 2) * step
        pieces = np.arange(0, 2 * r / sub + 2) * sub
        xs, ys = x0 + lines, y0 + lines
        px, py = x0 + pieces, y0 + pieces
        # segments along y at each x, and along x at each y
        X, Pc = np.meshgrid(xs, py[:-1], indexing="ij")
        a = np.stack([X, Pc, np.zeros_like(X)], -1).reshape(-1, 3)
        b = a + [0.0, sub, 0.0]
        Y, Pr = np.meshgrid(ys, px[:-1], indexing="ij")
        c = np.stack([Pr, Y, np.zeros_like(Y)], -1).reshape(-1, 3)
        d = c + [sub, 0.0, 0.0]
        seg = np.concatenate([np.stack([a, b], 1), np.stack([c, d], 1)])
        mid = seg.mean(1)[:, :2] - centre[:2]
        dist = np.linalg.norm(mid, axis=1) / r
        alpha = 0.6 * np.clip(1.0 - dist**2, 0.0, 1.0) ** 2
        keep = alpha > 0.01
        colors = np.concatenate([np.tile(GRID_COLOR, (keep.sum(), 1)), alpha[keep, None]], 1)
        return seg[keep], colors

    @staticmethod
    def _flat_chains(p: np.ndarray) -> np.ndarray:
        """The skeleton squashed onto the floor as one NaN-broken polyline (n, 3)."""
        flat = np.concatenate([p, _NAN_ROW])[_CHAIN_PATH]
        flat[:, 2] = np.where(np.isnan(flat[:, 2]), np.nan, 0.0)
        return flat

    def _pose(self, k: int, i: int, total: int, j: int | None) -> None:
        ax = self.ax
        c = self._centre(i, j)
        h = self.half
        ax.set_xlim(c[0] - h, c[0] + h)
        ax.set_ylim(c[1] - h, c[1] + h)
        ax.set_zlim(c[2] - h, c[2] + h)

        seg, colors = self._grid_segments(c)
        self.grid.set_segments(seg)
        self.grid.set_color(colors)

        p = self.Pp[i]
        bones = np.stack([p[[a for a, _ in _BONES]], p[[b for _, b in _BONES]]], 1)
        self.shadow.set_data_3d(*self._flat_chains(p).T)
        for line, foot in zip(self.feet_shadow, FOOT_JOINTS[:2]):
            f = p[foot]
            lift = max(0.0, f[2] - 0.08)
            a = 0.30 * max(0.0, 1.0 - lift / 0.5)
            line.set_data_3d([f[0]], [f[1]], [0.0])
            line.set_color((0, 0, 0, a))

        depth = bones.mean(1) @ self.toward_camera  # larger = nearer the camera
        order = np.argsort(depth)
        for rank, b in enumerate(order):
            line = self.bones[b]
            seg = bones[b]
            line.set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
            line.set_zorder(10 + rank)
        self.pelvis_dot.set_data_3d([p[_PELVIS, 0]], [p[_PELVIS, 1]], [p[_PELVIS, 2]])
        self.pelvis_dot.set_zorder(10 + len(order))
        head_line = self.bones[_BONES.index((PARENTS[_HEAD], _HEAD))]
        nose = np.stack([p[_HEAD], self.nose[i]])
        self.nose_line.set_data_3d(nose[:, 0], nose[:, 1], nose[:, 2])
        # in front of the head dot when the face points at the camera, behind it otherwise
        toward = (self.nose[i] - p[_HEAD]) @ self.toward_camera > 0
        self.nose_line.set_zorder(head_line.get_zorder() + (0.5 if toward else -0.5))

        if self.Qp is not None:
            q = self.Qp[j]
            self.ghost.set_data_3d(*np.concatenate([q, self.qnose[j][None], _NAN_ROW])[_GHOST_PATH].T)
            self.ghost_shadow.set_data_3d(*self._flat_chains(q).T)
            if self.head_labels:
                self._place_head_labels(p, q, i, j)

        self.counter.set_text(f"frame {i} / {total}   {k / self.out_fps:5.2f} s")

    def _place_head_labels(self, p, q, i: int, j: int) -> None:
        """Each title above its figure, over its smoothed path (raised only when a joint rises
        higher), moved apart just enough not to overlap and kept inside the frame."""
        from mpl_toolkits.mplot3d import proj3d

        anchors = np.array([(*track, max(self.label_height, pose[:, 2].max() + 0.12))
                            for pose, track in ((p, self._main_centre[i]), (q, self._cmp_centre[j]))])
        self.ax.apply_aspect()  # as drawing does (it fits the axes' square into the frame)
        xs, ys, _ = proj3d.proj_transform(*anchors.T, self.ax.get_proj())
        pixels = self.ax.transData.transform(np.column_stack([xs, ys]))
        centres = _spread_labels(pixels[:, 0], self.head_label_widths, self.label_gap,
                                 self.label_margin, self.width - self.label_margin)
        for lab, x, y in zip(self.head_labels, centres, pixels[:, 1]):
            lab.set_position((x / self.width, min(y, self.head_label_top) / self.height))

    def draw(self, k: int) -> np.ndarray:
        """The RGB image (height, width, 3) of output frame k."""
        j = None if self.idx_cmp is None else int(self.idx_cmp[k])
        self._pose(k, int(self.idx_main[k]), self.P.shape[0], j)
        self.canvas.draw()
        img = np.asarray(self.canvas.buffer_rgba())[..., :3]
        if img.shape[:2] != (self.height, self.width):  # rounding of the figure size
            out = np.empty((self.height, self.width, 3), np.uint8)
            out[:] = img[: self.height, : self.width][:1, :1]
            hh, ww = min(self.height, img.shape[0]), min(self.width, img.shape[1])
            out[:hh, :ww] = img[:hh, :ww]
            img = out
        return img.copy()

    def close(self) -> None:
        self.fig.clear()
