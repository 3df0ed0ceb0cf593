"""`apply`: an MEO program and a motion in, the edited motion out.

The path of an edit, each stage a module of this package and a function of its inputs:

1. parse and check the program (`language`), compile it into a constraint graph and resolve it on
   each motion into a plan: every moment a frame, every constraint its frames and targets
   (`constraints`);
2. `keyframes`: each pose statement edits the poses of its frames, by rotation toward a joint
   limit, IK to a target, or mirroring (`edits.spatial`); then `feet.plant_keyframes` puts the
   feet the source plants back on their plants (unless the program moves that leg there), a
   knee bent on a planted foot lowering the body;
3. `windows`: the transition windows around the edited frames (`TRANSITION_SECONDS` each side
   unless asked otherwise), keeping the source's important frames inside them (large extrema of
   the hands and feet, and frames the caller asks to preserve, such as frames edited earlier in
   a session);
4. `batch`: infill the windows (`infill`: the spline displacement by default, or the diffusion
   models, behind one interface), clips padded to a length bucket, as one vmapped call; every
   frame outside them is copied exactly (a program that only retimes or pauses has no window, and runs no infill);
5. `feet`: clean up foot contact inside the windows: a foot planted in the source stays planted
   (unless the program moves that leg in that plant), and no foot goes below the floor;
6. `retime`: `speed` and `pause` warp the timeline (`edits.timewarp`); the motion changes length.

`apply_batch` runs one program on a batch of motions at one frame rate, each stage once for the
batch (the JAX kernels are written for one pose or one clip and vmapped over it); `apply` is its
batch of one, the same kernels. `apply_many` takes motions of any frame rates and lengths and
batches them (`batch.chunk_sizes`), saying per motion what came of it.
"""

from __future__ import annotations

import dataclasses
import logging
from collections import defaultdict
from collections.abc import Callable, Iterator

import jax
import numpy as np

from ..constraints import compile_program, resolve
from ..constraints.plan import PauseTarget, Plan, RetimeTarget
from ..errors import EditError, MeojaxError
from ..infill import InfillProblem, Infiller
from ..infill.base import TRANSITION_SECONDS, holds_joints
from ..infill.config import EDIT_INFILL
from ..io.trace import EditTrace
from ..kinematics.reference import motion_positions
from ..language import Program, parse
from ..motion import Motion
from .batch import (
    CHUNK, batch_keys, batch_size, chunk_sizes, empty_problem, host_key, length_bucket, make_infiller, pad_batch,
    padding_mask, prng_key, run_infill,
)
from .feet import batch_locks, clean_feet, empty_args, feet_kernel, plant_kernel, plant_keyframes
from .keyframes import fk_kernel, mirror_kernel, move_kernel, place_goals, rotate_kernel, solve_keyframes
from .retime import edit_trace, output_frames, retime_motion
from .windows import batch_windows

__all__ = [
    "ApplyResult", "apply", "apply_batch", "apply_many", "prefetch", "make_infiller", "length_bucket", "prng_key",
    "output_frames", "edit_trace", "place_goals", "KERNELS",
]

log = logging.getLogger(__name__)

KERNELS = (fk_kernel, rotate_kernel, mirror_kernel, move_kernel, plant_kernel, run_infill, feet_kernel)
"""The engine's compiled kernels (`meojax.kernels`), every stage's."""


@dataclasses.dataclass(frozen=True)
class ApplyResult:
    """What `apply` gives back."""

    motion: Motion
    """The edited motion."""
    keyframes: list[int]
    """Sorted frames (of the edited motion) whose poses the program set directly."""
    plan: Plan
    """The resolved plan (frames of the input motion): `plan.explain()` says what was done."""
    program: Program
    """The program that ran."""
    preserved: list[int]
    """Frames of the input kept from the source inside the transition windows: the important
    frames (with the spline, only the limb whose extreme each is) and the frames asked to be
    preserved (whole)."""
    frame_map: np.ndarray
    """(input frames,) the frame of the edited motion that each input frame became (retimes and
    pauses move frames; without them this is the identity)."""
    trace: EditTrace = EditTrace()
    """The edit's time warps and world goals, for writing it back onto the source's own skeleton
    (`meojax.io.save_onto`)."""


def apply(program: str | Program, motion: Motion, *, infill: str | Infiller = EDIT_INFILL, seed: int = 0,
          key: jax.Array | None = None, preserve: tuple[int, ...] = (), window_seconds: float = TRANSITION_SECONDS,
          session_names=None) -> ApplyResult:
    """Run an MEO `program` on `motion`.

    infill: "spline" (the default, `infill.config.EDIT_INFILL`: the source's own motion in each
    window, displaced by a cubic Hermite through the edit, which measures closest to real motion
    on edits), "diffusion" (the shipped models, two stages, `infill.diffusion.DEFAULT_STEPS` DDIM
    steps), "diffusion-single" (the single-stage ablation), either with ":STEPS" ("diffusion:1000"
    is the paper's ancestral sampler), or an `Infiller`.
    seed / key: the PRNG key of a stochastic infiller. preserve: frames of `motion` to keep as
    they are inside the windows (e.g. frames edited earlier in a session). window_seconds: how far
    on each side of an edited frame the motion may change (the result's `plan.window()` says which
    frames that is).
    """
    return apply_batch(program, [motion], infill=infill, seed=seed, key=key, preserve=[preserve],
                       window_seconds=window_seconds, session_names=session_names)[0]


def apply_batch(program: str | Program, motions, *, infill: str | Infiller = EDIT_INFILL, seed: int = 0,
                key: jax.Array | None = None, preserve=None, window_seconds: float = TRANSITION_SECONDS,
                session_names=None, sharding=None) -> list[ApplyResult]:
    """Run one program on many motions at once (all at one frame rate; `apply_many` takes any):
    the keyframe solves, the infill and the foot cleanup each run as one jitted, vmapped call over
    the whole batch.

    sharding: a `jax.sharding.Sharding` for arrays whose leading axis is the batch (for instance
    `NamedSharding(Mesh(jax.devices(), ("batch",)), PartitionSpec("batch"))`); the batch is then
    split across devices. preserve: one tuple of frames per motion. Every motion's infill gets the
    same key (from `seed` or `key`), so a motion's result does not depend on its batch.
    """
    if isinstance(program, str):
        program = parse(program, session_names=session_names)
    infiller = make_infiller(infill)
    motions = list(motions)
    if not motions:
        return []
    fps = _frame_rate(motions)
    graph = compile_program(program)
    plans = [resolve(graph, m, window_seconds=window_seconds) for m in motions]
    P_src = [motion_positions(m) for m in motions]
    lengths = [m.num_frames for m in motions]
    B, n = len(motions), length_bucket(max(lengths))
    # the stages before the infill work on host arrays: gathers and scatters here would each be a kernel
    source = Motion(pad_batch([m.root for m in motions], n), pad_batch([m.rotations for m in motions], n), fps)
    rng = host_key(key, seed)
    keys = batch_keys(rng, B)
    poses = any(not isinstance(c.target, (RetimeTarget, PauseTarget)) for plan in plans for c in plan.constraints)
    if sharding is None and poses:  # load the infill and foot kernels while the keyframes are solved
        _prefetch(infiller, B, n, fps, rng)

    edited = solve_keyframes(plans, source.root, source.rotations, P_src)
    locks = batch_locks(plans, P_src, fps, n)
    edited = plant_keyframes(plans, edited, source, locks)
    margins = [plan.transition_frames for plan in plans]
    keep, free, held, preserved = batch_windows(edited.known, margins, P_src, preserve if preserve is not None else [()] * B)
    if not holds_joints(infiller):  # an important frame is kept whole: a known frame, the source's pose
        whole = held.any(-1)
        keep, free, held = keep | whole, free & ~whole, None
    if free.any():
        problem = InfillProblem(source, Motion(edited.root, edited.rotations, fps), keep, free, padding_mask(lengths, n), held)
        if sharding is not None:
            problem, keys = jax.device_put((problem, keys), sharding)
        out = Motion(*run_infill(infiller, problem, keys), fps)
        out = clean_feet(source, out, locks, free, sharding)
    else:  # nothing to infill (a retime or a pause alone): what the infill's select gives, with no kernel
        out = Motion(np.where(keep[..., None], edited.root, source.root), np.where(keep[..., None, None], edited.rotations, source.rotations), fps)

    out_root, out_q = np.asarray(out.root), np.asarray(out.rotations)
    # jax.device_put of fresh copies: jnp.asarray would compile a copy program per clip length
    return [_result(Motion(jax.device_put(out_root[b, :T].copy()), jax.device_put(out_q[b, :T].copy()), fps), plans[b], program,
                    np.flatnonzero(edited.known[b, :T]), preserved[b]) for b, T in enumerate(lengths)]


def apply_many(program: str | Program, motions, *, infill: str | Infiller = EDIT_INFILL, seed: int = 0,
               key: jax.Array | None = None, window_seconds: float = TRANSITION_SECONDS, session_names=None, most: int = CHUNK,
               on_batch: Callable[[int, int, float], None] | None = None) -> Iterator[tuple[int, ApplyResult | MeojaxError]]:
    """Run one program on any number of motions, of any frame rates and lengths: yields
    (index into `motions`, its `ApplyResult` or the `MeojaxError` that stopped it), as each is done.

    First every motion the program does not fit (a frame past its end) is yielded with its error.
    The rest are grouped by frame rate and length bucket; each group runs through `apply_batch` in
    chunks of at most `most` motions (`batch.chunk_sizes`), each padded to a power of two of
    motions (the last repeated) so that its kernels are shared between runs. A chunk that fails
    runs again motion by motion, so that only the motions at fault fail. `on_batch(motions,
    bucket, fps)` is called before each chunk runs (and each is logged: logger "meojax.engine",
    INFO). The program is parsed and compiled at once (a
    program that does not parse raises here); the edits run as the results are taken.
    """
    if isinstance(program, str):
        program = parse(program, session_names=session_names)
    graph = compile_program(program)
    motions = list(motions)
    options = dict(infill=infill, seed=seed, key=key, window_seconds=window_seconds)

    def run() -> Iterator[tuple[int, ApplyResult | MeojaxError]]:
        groups: dict[tuple, list[int]] = defaultdict(list)
        for i, motion in enumerate(motions):
            try:
                resolve(graph, motion, window_seconds=window_seconds)  # the program fits: its moments and frames exist
            except MeojaxError as e:
                yield i, e
                continue
            groups[(motion.fps, length_bucket(motion.num_frames))].append(i)
        for (fps, bucket), members in sorted(groups.items()):
            start = 0
            for size in chunk_sizes(len(members), most):
                chunk = members[start: start + size]
                start += size
                batch = [motions[i] for i in chunk]
                batch += [batch[-1]] * (batch_size(len(batch)) - len(batch))  # kernels per power of two
                log.info("editing %d clip%s of up to %d frames at %g fps", len(chunk), "s" * (len(chunk) > 1), bucket, fps)
                if on_batch is not None:
                    on_batch(len(chunk), bucket, fps)
                prefetch(batch, infill=infill, seed=seed, key=key)
                try:
                    results: list = apply_batch(program, batch, **options)[: len(chunk)]
                except MeojaxError:  # one motion failed the batch: run them one by one to say which
                    results = [_or_error(lambda i=i: apply(program, motions[i], **options)) for i in chunk]
                yield from zip(chunk, results)

    return run()


def prefetch(motions, *, infill: str | Infiller = EDIT_INFILL, seed: int = 0, key: jax.Array | None = None) -> None:
    """Start loading the compiled kernels that an edit of `motions` (one batch) will need, in the
    background, when compiled kernels are kept across processes (`meojax.kernels.enable`; the
    command line does this as soon as a clip is read). Otherwise it does nothing."""
    from .. import kernels

    motions = list(motions)
    if kernels.store() is None or not motions:
        return
    rng = host_key(key, seed)
    _prefetch(make_infiller(infill), len(motions), length_bucket(max(m.num_frames for m in motions)), motions[0].fps, rng)


def _prefetch(infiller, B: int, n: int, fps: float, rng: np.ndarray) -> None:
    run_infill.prefetch(infiller, empty_problem(B, n, fps, held=holds_joints(infiller)), batch_keys(rng, B))
    feet_kernel.prefetch(*empty_args(B, n))


def _frame_rate(motions: list[Motion]) -> float:
    """The batch's one frame rate; every motion must have at least two frames."""
    fps = motions[0].fps
    if any(m.fps != fps for m in motions):
        raise MeojaxError("every motion of a batch must have the same frame rate; resample them first (or use apply_many)")
    for m in motions:
        if m.num_frames < 2:
            raise EditError(f"the motion has {m.num_frames} frame; an edit needs at least 2")
    return fps


def _result(motion: Motion, plan: Plan, program: Program, keyframes: np.ndarray, preserved: list[int]) -> ApplyResult:
    """One motion's result: retimed, checked and traced."""
    motion, keyframes, to_output = retime_motion(motion, plan, keyframes)
    if not (np.isfinite(np.asarray(motion.root)).all() and np.isfinite(np.asarray(motion.rotations)).all()):
        raise EditError("the infilled motion holds NaN values; please report this program and motion")
    return ApplyResult(motion, sorted(int(f) for f in keyframes), plan, program, preserved, to_output, edit_trace(plan, to_output))


def _or_error(run: Callable[[], ApplyResult]) -> ApplyResult | MeojaxError:
    try:
        return run()
    except MeojaxError as e:
        return e
