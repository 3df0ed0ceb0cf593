"""The diffusion infiller: the trained root and body models behind the `Infiller` interface.

An edit's transition windows sit anywhere in a clip of any length and frame rate, while the models
see `WINDOW` frames at `FEATURE_FPS`. So, for one `InfillProblem`:

1. the spline infill (`spline`) fills the free frames first: it is the seed that sampling is
   blended toward (paper 4.3.5), and the fallback wherever no window reaches. The frames past
   the clip's end (`InfillProblem.padding`) hold its last frame as edited (`seed`);
2. a clip at another frame rate is sampled at `FEATURE_FPS` (`rate.AtFrameRate`: the seed
   resampled there, and what sampling changed brought back);
3. `Frames` says which frames each stage is given, which it samples and which are kept: the
   known frames (the edit's keyframes and the untouched source) and the frames earlier windows
   infilled are given; the free frames are sampled and kept; the frames past the clip's end are
   given, but for the first `context` of them after a known last frame, which the body samples
   and throws away;
4. windows are placed one after another, each `context` frames before the first free frame not
   yet infilled (fewer where that lets one window take a whole free run with its context on
   both sides, `window_start`): the window is encoded relative to its first frame and sampled
   (`sampling.infill_window`); the free frames up to `end_margin` before its end are kept (the
   rest wait for the next window, which sees these as context). It is a `lax.while_loop`, so a
   clip costs as many windows as its edits need; a clip shorter than a window is padded to one;
5. the decoded window is warped through its known frames: whatever it misses there is spread
   over the free runs as a smooth displacement (`spline.spline_infill` with the decoded window
   as the source). Decoding integrates the root's planar velocity from the window's first frame,
   so after a free run the root has drifted from the known frames; and where a clip is unlike
   the training data (a pelvis far higher or lower than Bandai's), the sample may not meet its
   context. The warp makes every seam continuous; for a sample that meets it, it changes nothing;
6. the feet the body model says are planted are held where they land on the free frames,
   eased on and off (`contacts.lock_feet`; the labels on known frames are the motion's own);
7. `enforce_constraints` copies the known and untouched frames exactly (`AtFrameRate` ends with it).

All of it is one pure function of the problem and a key: it jits, vmaps over a batch of
problems, and is reproducible from the seed.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp

from ..errors import MeojaxError
from ..motion import Motion
from . import checkpoint
from .base import InfillProblem, check_problem
from .config import ModelConfig
from .contacts import EASE_FRAMES, lock_feet
from .features import FEATURE_FPS, SLICES, WINDOW, Normalizer, decode, encode, start_of
from .rate import AtFrameRate
from .sampling import DEFAULT_SMOOTH as DEFAULT_SMOOTH, DEFAULT_STEPS as DEFAULT_STEPS, Sampler
from .spline import spline_infill

_STATIC = dict(static=True)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True, eq=False)  # eq=False: hashed by identity, so jax.jit(infiller) works
class DiffusionInfill:
    """The `Infiller` with the trained models. `DiffusionInfill.load()` gives the shipped one."""

    params: dict
    """{"body": ..., "root": ...}: the two models' parameters."""
    normalizer: Normalizer
    """The features' normaliser the models were trained with."""
    body: ModelConfig = dataclasses.field(default=ModelConfig(), metadata=_STATIC)
    """The body denoiser's shape."""
    root: ModelConfig = dataclasses.field(default=ModelConfig(), metadata=_STATIC)
    """The root model's shape."""
    sampler: Sampler = dataclasses.field(default=Sampler(), metadata=_STATIC)
    """How each window is sampled: steps, eta, blend, stages, filter, mirror averaging."""
    context: int = dataclasses.field(default=16, metadata=_STATIC)
    """Known frames a window starts with before its first free frame."""
    end_margin: int = dataclasses.field(default=8, metadata=_STATIC)
    """Free frames this close to a window's end are left to the next window."""
    foot_lock: bool = dataclasses.field(default=True, metadata=_STATIC)
    """Hold the feet the model says are planted on the free frames (`contacts.lock_feet`)."""
    foot_ease: int = dataclasses.field(default=EASE_FRAMES, metadata=_STATIC)
    """Frames over which each hold is eased on and off."""

    @staticmethod
    def load(directory=None, **settings) -> "DiffusionInfill":
        """The weights in `directory` (default: the ones shipped in the package), with `settings`:
        the `Sampler`'s (steps, eta, blend, two_stage, smooth, mirror) and this class's (context,
        end_margin, foot_lock, foot_ease)."""
        w = checkpoint.load(directory) if directory is not None else checkpoint.load()
        return DiffusionInfill(w.params, w.normalizer, w.body, w.root).replace(**settings)

    def replace(self, **changes) -> "DiffusionInfill":
        """A copy with `changes`, the `Sampler`'s settings among them."""
        sampling = {k: changes.pop(k) for k in [k for k in changes if k in _SAMPLER_FIELDS]}
        if sampling:
            changes["sampler"] = dataclasses.replace(self.sampler, **sampling)
        return dataclasses.replace(self, **changes)

    def __call__(self, problem: InfillProblem, key: jax.Array) -> Motion:
        check_problem(problem)
        return AtFrameRate(self._sample, FEATURE_FPS, seed=seed)(problem, key)

    def _sample(self, problem: InfillProblem, key: jax.Array) -> Motion:
        """A problem at `FEATURE_FPS` whose source holds the `seed`, infilled window by window
        (steps 3 to 6 of the module docstring; `AtFrameRate` keeps the known and untouched frames)."""
        n = problem.num_frames
        motion, free, padding = _pad_to_window(problem.source, *_free_and_padding(problem))
        frames = Frames.of(free, padding, self.context)
        N = motion.num_frames
        keep = WINDOW - self.context - self.end_margin
        max_windows = math.ceil(N / keep) + 1

        def cond(carry):
            i, _, _, _, done = carry
            return (i < max_windows) & ~done.all()

        def body(carry):
            i, root, q, contacts, done = carry
            s = window_start(done, self.context, self.end_margin)
            window = lambda a: jax.lax.dynamic_slice_in_dim(a, s, WINDOW)  # noqa: E731
            win = Motion(window(root), window(q), FEATURE_FPS)
            done_w = window(done)
            new, new_contacts = self._window(win, jax.tree.map(window, frames), done_w, jax.random.fold_in(key, i))
            t = s + jnp.arange(WINDOW)
            take = ~done_w & ((t < s + WINDOW - self.end_margin) | (s + WINDOW >= N))
            root_w = jnp.where(take[:, None], new.root, win.root)
            q_w = jnp.where(take[:, None, None], new.rotations, win.rotations)
            root = jax.lax.dynamic_update_slice_in_dim(root, root_w, s, 0)
            q = jax.lax.dynamic_update_slice_in_dim(q, q_w, s, 0)
            c_w = jnp.where((done_w | take)[:, None], new_contacts, window(contacts))
            contacts = jax.lax.dynamic_update_slice_in_dim(contacts, c_w, s, 0)
            done = jax.lax.dynamic_update_slice_in_dim(done, done_w | take, s, 0)
            return i + 1, root, q, contacts, done

        init = (jnp.int32(0), motion.root, motion.rotations, jnp.zeros((N, 4), motion.root.dtype), ~frames.free)
        _, root, q, contacts, _ = jax.lax.while_loop(cond, body, init)
        out = Motion(root, q, FEATURE_FPS)
        if self.foot_lock:
            out = lock_feet(out, contacts, ~frames.free, ease=self.foot_ease)
        return Motion(out.root[:n], out.rotations[:n], FEATURE_FPS)

    def _window(self, win: Motion, frames: "Frames", done: jax.Array, key: jax.Array) -> tuple[Motion, jax.Array]:
        """One window infilled, and its (WINDOW, 4) foot contacts (the model's on the frames it
        samples, the motion's own elsewhere): `win` holds the frames `done` (known, or infilled
        by earlier windows) and the seed elsewhere; `frames`, the window's."""
        from .sampling import infill_window  # Flax, needed only to trace (see `meojax.kernels`)

        root_given, body_given = frames.given(done)
        given = self.normalizer.normalize(encode(win))
        x = infill_window(self.params, self.body, self.root, given, root_given, body_given, key, sampler=self.sampler,
                          normalizer=self.normalizer)
        features = self.normalizer.denormalize(x)
        out = decode(features, *start_of(win))
        contacts = jnp.where(frames.tail[:, None], self.normalizer.denormalize(given), features)[:, SLICES["contacts"]]
        # warp the decoded window through its known frames (step 5 of the module docstring)
        return spline_infill(InfillProblem(out, win, body_given, ~body_given)), contacts


_SAMPLER_FIELDS = frozenset(f.name for f in dataclasses.fields(Sampler))


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Frames:
    """What each frame of a clip at `FEATURE_FPS` is to the two stages: the one place that decides
    which frames are given (context), which are sampled and which are kept, the frames past the
    clip's end (`InfillProblem.padding`) included. A frame is given when it is done (known, or
    infilled by an earlier window), but for the `tail`."""

    free: jax.Array
    """Bool[Array, "N"] the frames to sample and keep."""
    tail: jax.Array
    """Bool[Array, "N"] where the clip ends on a known frame, the first `context` frames past its
    end. The root model is given them: it was trained with known frames at both ends of a window,
    and with nothing known after the clip it wanders (its path's error in LaFAN1's setting, one
    known frame after a 30-frame gap, doubled). The body samples them like free frames, so that
    it does not see the character stop dead after its last frame; they are thrown away, and
    their contacts are the held frame's. The held frames beyond are the window's known edge.
    Where a free run reaches the clip's end, every frame past it is given: the seed's last frame
    held is what the run ends on (the body, with nothing after it, would walk on where the root
    stops)."""

    @staticmethod
    def of(free: jax.Array, padding: jax.Array, context: int) -> "Frames":
        """The frames of a clip whose `free` frames are to be infilled; `padding`: its frames past
        the end, never free."""
        return Frames(free, padding & (jnp.cumsum(padding) <= context) & ~free[_last_frame(padding)])

    def given(self, done: jax.Array) -> tuple[jax.Array, jax.Array]:
        """(root stage's, body stage's) given frames (T,) of a clip or window whose frames `done`
        are known or infilled already."""
        return done, done & ~self.tail


def seed(problem: InfillProblem) -> Motion:
    """What sampling starts from and is blended toward: the spline infill, its frames past the
    clip's end holding the clip's last frame as edited, not as it was, so that a window that runs
    past the end of an edit there does not take the source's last pose for its context."""
    out = spline_infill(problem)
    padding = _free_and_padding(problem)[1]
    last = _last_frame(padding)
    return Motion(jnp.where(padding[:, None], out.root[last], out.root),
                  jnp.where(padding[:, None, None], out.rotations[last], out.rotations), out.fps)


def _free_and_padding(problem: InfillProblem) -> tuple[jax.Array, jax.Array]:
    """The frames to infill (free and not known: known wins) and the frames past the clip's end
    (never free; all False without padding)."""
    free = problem.free & ~problem.known
    return free, jnp.zeros_like(free) if problem.padding is None else problem.padding & ~free


def _pad_to_window(motion: Motion, free: jax.Array, padding: jax.Array) -> tuple[Motion, jax.Array, jax.Array]:
    """A clip shorter than a window, padded to one with its last frame (padding, not free)."""
    pad = max(WINDOW - motion.num_frames, 0)
    if not pad:
        return motion, free, padding
    motion = Motion(jnp.concatenate([motion.root, jnp.repeat(motion.root[-1:], pad, 0)]),
                    jnp.concatenate([motion.rotations, jnp.repeat(motion.rotations[-1:], pad, 0)]), motion.fps)
    return motion, jnp.concatenate([free, jnp.zeros(pad, bool)]), jnp.concatenate([padding, jnp.ones(pad, bool)])


def _last_frame(padding: jax.Array) -> jax.Array:
    """The clip's last frame: the one before the first frame of `padding` (0 when there is none)."""
    return jnp.maximum(jnp.argmax(padding) - 1, 0)


def window_start(done: jax.Array, context: int, end_margin: int) -> jax.Array:
    """Where the next window starts, given the frames `done` (N,) (known, or infilled by earlier
    windows; N >= WINDOW): `context` frames before the first frame not done. A free run too long
    for `context` frames on both sides but short enough for `end_margin` on both is taken whole,
    the rest of the window split between its sides (a 45-frame gap gets 10 frames before and 9
    after, where 16 before would leave it 3 after); a longer run is taken a window at a time."""
    N = done.shape[0]
    t = jnp.arange(N)
    first = jnp.argmin(done)
    run = jnp.min(jnp.where(done & (t > first), t, N)) - first
    spare = WINDOW - run
    past = jnp.where((spare < 2 * context) & (spare >= 2 * end_margin), spare - spare // 2, context)
    return jnp.clip(first - past, 0, N - WINDOW)


SETTINGS = {"smooth": (float, 0, 10), "blend": (float, 0, 1), "eta": (float, 0, 1), "foot_lock": (bool, 0, 1), "foot_ease": (int, 0, 30),
            "mirror": (bool, 0, 1)}
"""Settings an infill name may set after ':' (`from_name`): (type, lowest, highest); a
bool is written as the whole number 0 or 1."""


def from_name(name: str, weights=None) -> DiffusionInfill:
    """The infill names `apply` accepts for the diffusion engine: "diffusion" (two-stage, default
    steps), "diffusion-single" (the single-stage ablation), either with "-unfiltered" (the
    models' own samples, `smooth=0`), then any of ":STEPS" ("diffusion:1000" runs the paper's
    1000-step ancestral sampler, eta = 1) and ":NAME=VALUE" for the `SETTINGS`
    ("diffusion:smooth=1:foot_lock=0", "diffusion:mirror=0"). `weights`: a folder of exported weights
    (`meojax train --export-to DIR`) instead of the shipped ones."""
    base, *parts = name.split(":")
    unfiltered = base.endswith("-unfiltered")
    base = base.removesuffix("-unfiltered")
    if base not in ("diffusion", "diffusion-single"):
        raise MeojaxError(f"unknown infill {name!r}: use 'spline', 'diffusion', 'diffusion-single' (each diffusion name may end in "
                          "-unfiltered, :STEPS and :NAME=VALUE)")
    settings = {"two_stage": base == "diffusion"}
    if unfiltered:
        settings["smooth"] = 0.0
    for part in parts:
        key, eq, value = part.partition("=")
        if not eq:
            if not part.isdigit() or not 1 <= int(part) <= 1000:
                raise MeojaxError(f"infill {name!r}: the step count after ':' must be a whole number from 1 to 1000")
            settings["steps"] = int(part)
            if int(part) == 1000:
                settings.setdefault("eta", 1.0)
            continue
        if key not in SETTINGS:
            raise MeojaxError(f"infill {name!r}: unknown setting {key!r}; use one of {', '.join(SETTINGS)}")
        kind, lo, hi = SETTINGS[key]
        try:
            number = (float if kind is float else int)(value)
        except ValueError:
            number = None
        if number is None or not lo <= number <= hi:  # (nan fails both comparisons)
            what = "a number" if kind is float else "a whole number"
            raise MeojaxError(f"infill {name!r}: {key} must be {what} from {lo} to {hi}, got {value!r}")
        settings[key] = kind(number)
    return DiffusionInfill.load(weights, **settings)
