"""The diffusion infiller: the trained root and body models behind the `Infiller` interface.

An edit's transition windows sit anywhere in a clip of any length and frame rate, while the models
see `WINDOW` frames at `FEATURE_FPS`. So, for one `InfillProblem`:

1. the spline infill (`spline`) fills the free frames first: it is the seed that sampling is
   blended toward (paper 4.3.5), and the fallback wherever no window reaches;
2. a clip at another frame rate is resampled to `FEATURE_FPS` (a frame there is free when both
   neighbouring source frames are and neither is known: the change tapers to zero at the edges);
3. windows are placed one after another, each `context` frames before the first free frame not
   yet infilled (fewer where that lets one window take a whole free run with its context on
   both sides, `window_start`): the window is encoded relative to its first frame, its known
   frames (the edit's keyframes, the untouched source, and frames infilled by earlier windows)
   given, the rest sampled (`sampling.infill_window`, each prediction averaged with its mirror
   image's); the free frames up to `end_margin` before its end are kept (the rest wait for the
   next window, which sees these as context). It is a `lax.while_loop`, so a clip costs as many
   windows as its edits need. Frames past the end of a clip that ends on a known frame
   (`InfillProblem.padding`; a clip shorter than a window is padded too) are not context: the
   body samples the first `context` of them like free frames, so that it does not see the
   character stop dead after its last frame, and they are thrown away (`sampling.infill_window`);
4. the decoded window is warped through its known frames: whatever it misses there is spread
   over the free runs as a smooth displacement (`spline.spline_infill` with the decoded window
   as the source). Decoding integrates the root's planar velocity from the window's first frame,
   so after a free run the root has drifted from the known frames; and where a clip is unlike
   the training data (a pelvis far higher or lower than Bandai's), the sample may not meet its
   context. The warp makes every seam continuous; for a sample that meets it, it changes nothing;
5. the feet the body model says are planted are held where they land on the free frames,
   eased on and off (`contacts.lock_feet`; the labels on known frames are the motion's own);
6. what sampling changed is resampled back onto the seed, and `enforce_constraints` copies the
   known and untouched frames exactly.

All of it is one pure function of the problem and a key: it jits, vmaps over a batch of
problems, and is reproducible from the seed.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp

from .. import rotations as rot
from ..errors import MeojaxError
from ..motion import Motion, resample
from . import checkpoint
from .base import InfillProblem, check_problem, enforce_constraints
from .contacts import EASE_FRAMES, lock_feet
from .features import FEATURE_FPS, SLICES, WINDOW, Normalizer, decode, encode, start_of
from .config import ModelConfig
from .spline import spline_infill

DEFAULT_STEPS = 10
"""DDIM steps by default (chosen by measurement: see the model card)."""

DEFAULT_SMOOTH = 1.0
"""Sigma (frames at `FEATURE_FPS`) of the filter on each stage's window, by default (chosen on the
in-betweening benchmark: see the model card)."""


@dataclasses.dataclass(frozen=True, eq=False)  # eq=False: hashed by identity, so jax.jit(infiller) works
class DiffusionInfill:
    """The `Infiller` with the trained models. `DiffusionInfill.load()` gives the shipped one."""

    params: dict
    normalizer: Normalizer
    body: ModelConfig = ModelConfig()
    root: ModelConfig = ModelConfig()
    steps: int = DEFAULT_STEPS
    """DDIM steps (1000 with eta = 1 is the paper's sampler)."""
    eta: float = 0.0
    blend: float = 0.1
    """Weight of the spline seed at the first step (falls linearly to 0)."""
    two_stage: bool = True
    """Root model first, then the body (paper 4.3.6); False infills both with the body model."""
    context: int = 16
    """Known frames a window starts with before its first free frame."""
    end_margin: int = 8
    """Free frames this close to a window's end are left to the next window."""
    smooth: float = DEFAULT_SMOOTH
    """Sigma (frames at `FEATURE_FPS`) of a Gaussian filter along time on each stage's window, the
    known frames holding their values, before the warp (`sampling.smooth_in_time`); 0: none, the
    models' own samples."""
    foot_lock: bool = True
    """Hold the feet the model says are planted on the free frames (`contacts.lock_feet`)."""
    foot_ease: int = EASE_FRAMES
    """Frames over which each hold is eased on and off."""
    mirror: bool = True
    """Average each model prediction with the mirror image of its prediction for the mirrored
    window (`sampling.mirror_normalised`); False: one prediction, half the model's work."""

    @staticmethod
    def load(directory=None, **settings) -> "DiffusionInfill":
        """The weights in `directory` (default: the ones shipped in the package), with sampler
        `settings` (steps, eta, blend, two_stage, context, end_margin, smooth, foot_lock, foot_ease, mirror)."""
        w = checkpoint.load(directory) if directory is not None else checkpoint.load()
        return DiffusionInfill(w.params, w.normalizer, w.body, w.root, **settings)

    def replace(self, **changes) -> "DiffusionInfill":
        return dataclasses.replace(self, **changes)

    def __call__(self, problem: InfillProblem, key: jax.Array) -> Motion:
        check_problem(problem)
        seed = spline_infill(problem)
        fps = problem.source.fps
        free = problem.free & ~problem.known
        padding = jnp.zeros_like(free) if problem.padding is None else problem.padding & ~free
        # the padding holds the clip's last frame as edited, not as it was: a window that runs
        # past the end of an edit there does not take the source's last pose for its context
        last = _last_frame(padding)
        seed = Motion(jnp.where(padding[:, None], seed.root[last], seed.root),
                      jnp.where(padding[:, None, None], seed.rotations[last], seed.rotations), fps)
        if abs(fps - FEATURE_FPS) > 1e-6:
            motion = resample(seed, FEATURE_FPS)
            n = motion.num_frames
            src_t = jnp.arange(n) * (fps / FEATURE_FPS)
            lo = jnp.clip(jnp.floor(src_t).astype(jnp.int32), 0, free.shape[0] - 1)
            hi = jnp.clip(lo + 1, 0, free.shape[0] - 1)
            # a known frame between two frames here pins both (the seed passes through it there)
            u = jnp.arange(free.shape[0]) * (FEATURE_FPS / fps)
            pinned = jnp.zeros(n, bool)
            for idx in (jnp.floor(u), jnp.ceil(u)):
                pinned = pinned.at[jnp.clip(idx.astype(jnp.int32), 0, n - 1)].max(problem.known)
            free30 = free[lo] & free[hi] & ~pinned
            padding30 = padding[lo] & ~free30  # from the first padding frame on
        else:
            motion, free30, padding30 = seed, free, padding
        out = self._infill_30(motion, free30, padding30, key)
        if abs(fps - FEATURE_FPS) > 1e-6:
            # bring back what sampling changed, not the resampled motion, so that resampling
            # there and back does not smooth the seed itself
            change = Motion(out.root - motion.root, rot.quat_multiply(out.rotations, rot.quat_conjugate(motion.rotations)), FEATURE_FPS)
            change = resample(change, fps)
            idx = jnp.minimum(jnp.arange(problem.num_frames), change.num_frames - 1)
            out = Motion(seed.root + change.root[idx], rot.quat_multiply(change.rotations[idx], seed.rotations), fps)
        return enforce_constraints(problem, out)

    def _infill_30(self, motion: Motion, free: jax.Array, padding: jax.Array, key: jax.Array) -> Motion:
        """Infill the `free` frames of a clip at `FEATURE_FPS` window by window (`padding`: the
        frames past its end, see `InfillProblem.padding`)."""
        n = motion.num_frames
        pad = max(WINDOW - n, 0)
        if pad:  # a clip shorter than a window: padded with its last frame
            motion = Motion(jnp.concatenate([motion.root, jnp.repeat(motion.root[-1:], pad, 0)]),
                            jnp.concatenate([motion.rotations, jnp.repeat(motion.rotations[-1:], pad, 0)]), FEATURE_FPS)
            free = jnp.concatenate([free, jnp.zeros(pad, bool)])
            padding = jnp.concatenate([padding, jnp.ones(pad, bool)])
        N = n + pad
        # Padding is sampled where the clip ends on a known frame, up to `context` frames of it:
        # the models were trained with known frames at both ends of every window, and the held
        # last frame beyond is that edge. Where a free run reaches the clip's end, the seed's
        # last frame held is what the run ends on (the body, with nothing after it, would walk
        # on where the root stops).
        padding = padding & (jnp.cumsum(padding) <= self.context) & ~free[_last_frame(padding)]
        keep = WINDOW - self.context - self.end_margin
        max_windows = math.ceil(N / keep) + 1

        def cond(carry):
            i, _, _, _, done = carry
            return (i < max_windows) & ~done.all()

        def body(carry):
            i, root, q, contacts, done = carry
            s = window_start(done, self.context, self.end_margin)
            win = Motion(jax.lax.dynamic_slice_in_dim(root, s, WINDOW), jax.lax.dynamic_slice_in_dim(q, s, WINDOW), FEATURE_FPS)
            done_w = jax.lax.dynamic_slice_in_dim(done, s, WINDOW)  # padding is always done, never known
            pad_w = jax.lax.dynamic_slice_in_dim(padding, s, WINDOW)
            new, new_contacts = self._window(win, done_w & ~pad_w, pad_w, jax.random.fold_in(key, i))
            t = s + jnp.arange(WINDOW)
            take = ~done_w & ((t < s + WINDOW - self.end_margin) | (s + WINDOW >= N))
            root_w = jnp.where(take[:, None], new.root, win.root)
            q_w = jnp.where(take[:, None, None], new.rotations, win.rotations)
            root = jax.lax.dynamic_update_slice_in_dim(root, root_w, s, 0)
            q = jax.lax.dynamic_update_slice_in_dim(q, q_w, s, 0)
            c_w = jnp.where((done_w | take)[:, None], new_contacts, jax.lax.dynamic_slice_in_dim(contacts, s, WINDOW))
            contacts = jax.lax.dynamic_update_slice_in_dim(contacts, c_w, s, 0)
            done = jax.lax.dynamic_update_slice_in_dim(done, done_w | take, s, 0)
            return i + 1, root, q, contacts, done

        init = (jnp.int32(0), motion.root, motion.rotations, jnp.zeros((N, 4), motion.root.dtype), ~free)
        _, root, q, contacts, _ = jax.lax.while_loop(cond, body, init)
        out = Motion(root, q, FEATURE_FPS)
        if self.foot_lock:
            out = lock_feet(out, contacts, ~free, ease=self.foot_ease)
        return Motion(out.root[:n], out.rotations[:n], FEATURE_FPS)

    def _window(self, win: Motion, known_frames: jax.Array, padding: jax.Array, key: jax.Array) -> tuple[Motion, jax.Array]:
        """One window infilled, and its (WINDOW, 4) foot contacts (the model's on the free frames,
        the motion's own elsewhere): `win` holds the known frames and the seed elsewhere;
        `padding`, its frames past the clip's end (sampled, and thrown away by the caller)."""
        from .sampling import infill_window  # Flax, needed only to trace (see `meojax.kernels`)

        given = self.normalizer.normalize(encode(win))
        x = infill_window(self.params, self.body, self.root, given, known_frames, key,
                          steps=self.steps, eta=self.eta, blend=self.blend, two_stage=self.two_stage, smooth=self.smooth,
                          normalizer=self.normalizer, mirror=self.mirror, padding=padding)
        features = self.normalizer.denormalize(x)
        out = decode(features, *start_of(win))
        contacts = jnp.where(padding[:, None], self.normalizer.denormalize(given), features)[:, SLICES["contacts"]]
        # warp the decoded window through its known frames (step 4 of the module docstring)
        return spline_infill(InfillProblem(out, win, known_frames, ~known_frames)), contacts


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


jax.tree_util.register_dataclass(
    DiffusionInfill, data_fields=["params", "normalizer"],
    meta_fields=["body", "root", "steps", "eta", "blend", "two_stage", "context", "end_margin", "smooth", "foot_lock", "foot_ease", "mirror"],
)


SETTINGS = {"smooth": (float, 0, 10), "blend": (float, 0, 1), "eta": (float, 0, 1), "foot_lock": (bool, 0, 1), "foot_ease": (int, 0, 30),
            "mirror": (bool, 0, 1)}
"""Sampler settings an infill name may set after ':' (`from_name`): (type, lowest, highest); a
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
