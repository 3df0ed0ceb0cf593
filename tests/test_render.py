"""Rendering: GIF / MP4 files with the right frames and size, comparisons, sides on screen, atomic writes."""

import subprocess
import sys
import tarfile

import jax.numpy as jnp
import numpy as np
import pytest
from PIL import Image

import meojax as mj
from meojax import rotations as rot
from meojax.render import render
from meojax.render import skeleton_plot as sp

from _shared import need_data

SMALL = (200, 150)


@pytest.fixture(scope="module")
def walk():
    """4 s of CMU 01_01 at 30 fps (120 frames)."""
    m = mj.load(need_data("fixtures", "cmu_01_01.bvh"))
    return m[::4][:120]  # every 4th frame of a 120 fps clip: 30 fps


@pytest.fixture(scope="module")
def kick():
    name = "Bandai-Namco-Research-Motiondataset-1/data/dataset-1_kick_normal_001.bvh"
    with tarfile.open(need_data("bandai", "dataset-1.tar.gz")) as tf:
        text = tf.extractfile(name).read().decode()
    motion, _ = mj.io.formats.load_bvh(name, text=text)
    return motion


def t_pose(num_frames=1, fps=30.0, root=None, wave=False) -> mj.Motion:
    """The rest T-pose facing +Z; `wave` swings the left arm up and down; `root` (T, 3) moves it."""
    q = np.zeros((num_frames, 22, 4), np.float32)
    q[..., 0] = 1.0
    if wave:
        angle = np.sin(np.linspace(0, 2 * np.pi, num_frames)) * 1.2
        aa = np.zeros((num_frames, 3), np.float32)
        aa[:, 2] = angle  # about z: the left arm up / down
        q[:, mj.JOINTS.index("left_shoulder")] = np.asarray(rot.axis_angle_to_quat(jnp.asarray(aa)))
    if root is None:
        root = np.tile([0.0, 0.95, 0.0], (num_frames, 1))
    return mj.Motion(jnp.asarray(root, jnp.float32), jnp.asarray(q), fps)


def gif_frames(path) -> tuple[list[np.ndarray], list[int]]:
    im = Image.open(path)
    frames, durations = [], []
    for k in range(im.n_frames):
        im.seek(k)
        frames.append(np.asarray(im.convert("RGB")))
        durations.append(im.info["duration"])
    return frames, durations


def color_mask(img: np.ndarray, hex_color: str, tol: int = 40) -> np.ndarray:
    rgb = np.array([int(hex_color[i : i + 2], 16) for i in (1, 3, 5)])
    return np.abs(img.astype(int) - rgb).max(-1) < tol


# --- without the shared data -------------------------------------------------------------------


def test_left_side_is_on_the_screen_right_when_facing_the_camera(tmp_path):
    """Seen from the front, the character's left arm (blue) is right of its right arm (red): the
    plot must not mirror the world."""
    out = tmp_path / "tpose.gif"
    render(t_pose(), out, size=(320, 240))
    (img,), _ = gif_frames(out)
    body = img[: int(0.8 * img.shape[0])]  # above the colour key in the corner
    left, right = color_mask(body, sp.LEFT_COLOR), color_mask(body, sp.RIGHT_COLOR)
    assert left.sum() > 100 and right.sum() > 100
    assert np.nonzero(left)[1].mean() > np.nonzero(right)[1].mean() + 20


@pytest.mark.parametrize("labels", [("kick_higher.bvh", "deepmimic:kick"),
                                    ("kick_higher.bvh", "kick_source_original.bvh"),
                                    ("a_very_long_file_name_for_the_edited_kick_v12_final.bvh",
                                     "another_extremely_long_name_of_the_source_take_0001.bvh")])
def test_the_two_titles_beside_do_not_overlap_and_stay_in_the_frame(tmp_path, labels):
    """`meojax render A --compare B` titles each figure with its file's name: the two are 1 m
    apart, closer than two file names are wide, so the titles move apart (and a long one is
    cut in the middle) instead of being drawn over each other."""
    out = tmp_path / "titles.gif"
    render(t_pose(2), out, compare=t_pose(2), labels=labels)
    img = gif_frames(out)[0][0]
    rows = np.unique(np.nonzero(color_mask(img, sp.GHOST_COLOR, tol=12))[0])  # the ghost is lighter
    top = rows[: np.argmax(np.diff(rows) > 2) + 1]  # the topmost run of rows: the titles, above the heads
    assert len(top) > 5
    band = img[top.min(): top.max() + 1].astype(int)
    background = np.array([int(sp.BACKGROUND[i: i + 2], 16) for i in (1, 3, 5)])
    inked = np.nonzero((np.abs(band - background).max(-1) > 30).any(0))[0]
    # the columns with ink, in groups apart by more than the space between two letters: two titles
    groups = np.split(inked, np.nonzero(np.diff(inked) > 5)[0] + 1)
    assert len(groups) == 2, [(g.min(), g.max()) for g in groups]
    dark = np.nonzero(color_mask(band, sp.TEXT_COLOR, tol=40).any(0))[0]
    assert groups[1].min() <= dark.min() and dark.max() <= groups[1].max()  # the main title: on the right
    assert groups[0].min() > 0 and groups[1].max() < img.shape[1] - 1  # both inside the frame


def test_titles_are_cut_in_the_middle_to_fit():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3.2, 2.4), dpi=100)
    renderer = FigureCanvasAgg(fig).get_renderer()
    t = fig.text(0, 0, "", fontsize=12)
    sp._fit_text(t, "short.bvh", 150, renderer)
    assert t.get_text() == "short.bvh"
    name = "another_extremely_long_name_of_the_source_take_0001.bvh"
    sp._fit_text(t, name, 150, renderer, suffix=" (grey)")
    cut = t.get_text()
    assert t.get_window_extent(renderer).width <= 150 and cut.endswith("\u2026" + cut.split("\u2026")[1])
    assert name.startswith(cut.split("\u2026")[0]) and cut.endswith(".bvh (grey)") and len(cut) > 12
    assert list(sp._spread_labels([100, 110], [60, 40], 10, 0, 320)) == [75, 135]  # apart, each by half
    assert list(sp._spread_labels([20, 30], [60, 40], 10, 5, 320)) == [35, 95]  # then inside the frame
    assert list(sp._spread_labels([300, 50], [60, 40], 10, 0, 330)) == [300, 50]  # far enough apart already


def test_camera_follows_a_travelling_character(tmp_path):
    root = np.stack([np.linspace(0, 6, 40), np.full(40, 0.95), np.zeros(40)], -1)
    out = tmp_path / "travel.gif"
    render(t_pose(40, root=root), out, size=SMALL)
    frames, _ = gif_frames(out)
    for img in (frames[0], frames[-1]):
        body = color_mask(img, sp.SPINE_COLOR) | color_mask(img, sp.LEFT_COLOR) | color_mask(img, sp.RIGHT_COLOR)
        cols = np.nonzero(body[: int(0.8 * img.shape[0])])[1]
        assert len(cols) > 30
        assert abs(cols.mean() - img.shape[1] / 2) < 0.25 * img.shape[1]  # still near the middle


def test_unknown_extension_names_the_supported_ones_and_writes_nothing(tmp_path):
    with pytest.raises(mj.MeojaxError, match=r"\.gif.*\.mp4"):
        render(t_pose(), tmp_path / "clip.avi")
    assert list(tmp_path.iterdir()) == []


def test_bad_arguments_are_meojax_errors(tmp_path):
    with pytest.raises(mj.MeojaxError, match="layout"):
        render(t_pose(), tmp_path / "a.gif", layout="stacked")
    with pytest.raises(mj.MeojaxError, match="Motion"):
        render(np.zeros((3, 22, 3)), tmp_path / "a.gif")
    with pytest.raises(mj.MeojaxError, match="fps"):
        render(t_pose(), tmp_path / "a.gif", fps=0)
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(mj.MeojaxError, match="folder"):
        render(t_pose(), blocker / "a.gif")  # its folder cannot be created: a file is in the way
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_a_missing_folder_is_created(tmp_path):
    render(t_pose(), tmp_path / "new" / "a.gif")
    assert (tmp_path / "new" / "a.gif").exists()


def test_a_failure_mid_render_leaves_no_file_and_keeps_the_old_one(tmp_path, monkeypatch):
    real_draw = sp._Scene.draw
    calls = []

    def failing_draw(self, k):
        calls.append(k)
        if len(calls) > 5:
            raise RuntimeError("disk on fire")
        return real_draw(self, k)

    monkeypatch.setattr(sp._Scene, "draw", failing_draw)
    with pytest.raises(RuntimeError, match="disk on fire"):
        render(t_pose(20, wave=True), tmp_path / "new.gif", size=SMALL)
    assert list(tmp_path.iterdir()) == []
    old = tmp_path / "old.mp4"
    old.write_bytes(b"previous render")
    calls.clear()
    if _has_ffmpeg():
        with pytest.raises(RuntimeError, match="disk on fire"):
            render(t_pose(20, wave=True), old, size=SMALL)
        assert old.read_bytes() == b"previous render"
        assert [p.name for p in tmp_path.iterdir()] == ["old.mp4"]


def test_mp4_without_imageio_ffmpeg_says_how_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # makes the import fail
    with pytest.raises(mj.MeojaxError, match=r"pip install meojax\[video\]"):
        render(t_pose(), tmp_path / "a.mp4")
    assert list(tmp_path.iterdir()) == []


def test_gif_durations_keep_the_frame_rate():
    for fps in (30.0, 24.0, 25.0, 12.5):
        d = sp._gif_durations(90, fps)
        assert all(v % 10 == 0 and v >= 10 for v in d)
        assert abs(sum(d) - 90 / fps * 1000) <= 10


@pytest.mark.parametrize("fps, frames", [(30.0, 47), (24.0, 41), (30.0, 90)])
def test_a_gif_read_back_plays_at_the_clip_rate(tmp_path, fps, frames):
    """A GIF's delays are hundredths of a second: 30 fps cannot be one constant delay (30 ms
    plays 10 % fast), so the frames alternate 30/40 ms and the running time keeps up."""
    out = tmp_path / "rate.gif"
    render(t_pose(frames, fps=fps, wave=True), out, size=SMALL)
    _, durations = gif_frames(out)
    assert len(durations) == frames
    assert abs(sum(durations) - frames / fps * 1000) <= 10
    running = np.cumsum(durations)
    assert np.abs(running - np.arange(1, len(running) + 1) / fps * 1000).max() <= 10


def test_written_file_has_a_normal_mode(tmp_path):
    out = tmp_path / "mode.gif"
    render(t_pose(), out, size=SMALL)
    assert out.stat().st_mode & 0o044  # readable by others under the usual umask, unlike mkstemp's 0600


def test_import_meojax_does_not_import_matplotlib():
    code = "import sys, meojax, meojax.render; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# --- on real motion ----------------------------------------------------------------------------


def test_gif_has_one_frame_per_source_frame_and_the_size(walk, tmp_path):
    clip = walk[:45]
    out = tmp_path / "walk.gif"
    render(clip, out, size=SMALL)
    frames, durations = gif_frames(out)
    assert len(frames) == 45
    assert frames[0].shape == (SMALL[1], SMALL[0], 3)
    assert abs(sum(durations) - 45 / clip.fps * 1000) <= 10


def test_frames_change_over_time(walk, tmp_path):
    out = tmp_path / "walk.gif"
    render(walk[:60], out, size=SMALL)
    frames, _ = gif_frames(out)
    diffs = [np.abs(frames[k].astype(int) - frames[k + 10]).mean() for k in range(0, 50, 10)]
    assert min(diffs) > 0.5


def test_fps_subsamples(walk, tmp_path):
    out = tmp_path / "sub.gif"
    render(walk[:60], out, fps=10, size=SMALL)  # 2 s at 10 fps
    frames, durations = gif_frames(out)
    assert len(frames) == 20
    assert set(durations) == {100}
    full = mj.load(need_data("fixtures", "cmu_01_01.bvh"))[:120]  # 1 s at 120 fps -> 30 fps by default
    render(full, out, size=SMALL)
    assert len(gif_frames(out)[0]) == 30


@pytest.mark.parametrize("layout", ["beside", "overlay"])
def test_comparison_renders_max_length_with_a_grey_ghost(kick, tmp_path, layout):
    edited, source = kick[30:60], kick[30:80]  # 30 and 50 frames: the edited one holds its last frame
    out = tmp_path / f"cmp_{layout}.gif"
    render(edited, out, compare=source, labels=("mine", "theirs"), layout=layout, size=(320, 240))
    frames, _ = gif_frames(out)
    assert len(frames) == 50
    alone = tmp_path / "alone.gif"
    render(edited, alone, size=(320, 240))
    single, _ = gif_frames(alone)
    # the ghost adds grey pixels that the single render lacks
    def greyish(img):
        return (np.ptp(img.astype(int), axis=-1) < 12) & (img.mean(-1) > 150) & (img.mean(-1) < 215)

    assert greyish(frames[10]).sum() > greyish(single[10]).sum() + 150
    # past the edited clip's end its pose is held while the source still moves
    late = [f[: int(0.85 * f.shape[0])] for f in frames[35:50:7]]
    assert np.abs(late[0].astype(int) - late[-1]).mean() > 0.2


@pytest.mark.filterwarnings("ignore:os.fork:RuntimeWarning")  # the reader's ffmpeg subprocess
def test_mp4_writes(walk, tmp_path):
    if not _has_ffmpeg():
        pytest.skip("imageio-ffmpeg is not installed (pip install meojax[video])")
    import imageio.v2 as imageio

    out = tmp_path / "walk.mp4"
    render(walk[:30], out, size=(202, 151))  # odd height: padded to even for yuv420p
    reader = imageio.get_reader(out)
    try:
        frames = [f for f in reader]
        assert reader.get_meta_data()["fps"] == pytest.approx(30, abs=0.1)
    finally:
        reader.close()
    assert len(frames) == 30
    assert frames[0].shape[:2] == (152, 202)
    assert np.abs(frames[0].astype(int) - frames[-1]).mean() > 0.5


def _has_ffmpeg() -> bool:
    try:
        import imageio  # noqa: F401
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        return False
    return True
