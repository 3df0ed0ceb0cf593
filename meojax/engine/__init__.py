"""`apply`: an MEO program and a motion in, the edited motion out.

The path, each step a function of its inputs:

1. parse and check the program (`language`), compile it into a constraint graph and resolve it on
   the motion into a plan: every moment a frame, every constraint its frames and targets
   (`constraints`);
2. build the keyframes: each pose constraint edits the poses of its frames, by rotation toward a
   joint limit, IK to a target, or mirroring (`edits.spatial`);
3. mark the transition windows around the edited frames (about half a second each side) and keep
   the source's important frames inside them (large extrema of the hands and feet, and frames
   the caller asks to preserve, such as frames edited earlier in a session);
4. infill the windows (`infill`: the diffusion models by default, or the spline, behind one
   interface); every frame outside them is copied exactly;
5. clean up foot contact inside the windows: a foot planted in the source stays planted (unless
   the program moves that leg), and no foot goes below the floor;
6. retime: `speed` and `pause` warp the timeline (`edits.timewarp`); the motion changes length.
"""

from __future__ import annotations

import dataclasses
import inspect

import jax
import jax.numpy as jnp
import numpy as np

from .constraints import compile_program, resolve
from .constraints.plan import (
    FixTarget, MirrorTarget, PauseTarget, PlaceTarget, Plan, ResolvedConstraint, RetimeTarget,
    RotateTarget, TranslateTarget, motion_positions,
)
from .edits import apply_warp, frame_map, pause, retime
from .edits.spatial import CONTACT_MARGIN, hold_effector, limit_of, mirror_limb, move_effector, rotate_toward_limit
from .errors import EditError, MeojaxError
from .infill import InfillProblem, Infiller, SplineInfill, window_margin
from .infill.diffusion import from_name
from .io.trace import EditTrace, Goal
from .kernels import kernel
from .kinematics import LEFT_LEG, RIGHT_LEG, forward_kinematics, two_bone_ik
from .language import Program, parse
from . import rotations as rot
from .motion import Motion, body_axes_from_positions
from .skeleton import FOOT_CONTACT_HEIGHT, JOINT_INDEX, SMPL22

J = JOINT_INDEX
_GOAL_TARGETS = (TranslateTarget, PlaceTarget, FixTarget)
_LEG_JOINTS = ({J[n] for n in ("left_hip", "left_knee", "left_ankle", "left_foot")},
               {J[n] for n in ("right_hip", "right_knee", "right_ankle", "right_foot")})
_IMPORTANT_JOINTS = tuple(J[n] for n in ("left_wrist", "right_wrist", "left_ankle", "right_ankle"))
IMPORTANT_RANGE_M = 0.4
"""A hand or foot whose height (or distance from the pelvis) spans this much over the clip has
its extremes kept as important frames."""
IMPORTANT_CLEARANCE = 4
"""Important frames this close to an edited frame are not kept (the edit decides them)."""
GOAL_SWEEPS = 3
"""Passes over the statements with world goals when a program has several (see `apply_batch`)."""
FOOT_EASE_SECONDS = 0.15
"""A foot kept planted is eased onto and off the plant over this long (see `_ease`)."""
PLACE_MARGIN_M = 0.02
"""Placements aim this far past the clearance, so that "at least the clearance" holds."""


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
    """Frames of the input kept from the source inside the transition windows (important frames)."""
    frame_map: np.ndarray
    """(input frames,) the frame of the edited motion that each input frame became (retimes and
    pauses move frames; without them this is the identity)."""
    trace: EditTrace = EditTrace()
    """The edit's time warps and world goals, for writing it back onto the source's own skeleton
    (`meojax.io.save_onto`)."""


def apply(program: str | Program, motion: Motion, *, infill: str | Infiller = "diffusion", seed: int = 0,
          key: jax.Array | None = None, preserve: tuple[int, ...] = (), window_seconds: float = 0.5,
          session_names=None) -> ApplyResult:
    """Run an MEO `program` on `motion`.

    infill: "diffusion" (the shipped models, two stages, `infill.diffusion.DEFAULT_STEPS` DDIM
    steps), "diffusion-single" (the single-stage ablation), either with ":STEPS" ("diffusion:1000"
    is the paper's ancestral sampler), "spline" (cubic Hermite displacement), or an `Infiller`. seed / key: the PRNG key of a stochastic infiller. preserve: frames of `motion`
    to keep as they are inside the windows (e.g. frames edited earlier in a session).
    """
    return apply_batch(program, [motion], infill=infill, seed=seed, key=key, preserve=[preserve],
                       window_seconds=window_seconds, session_names=session_names)[0]


def apply_batch(program: str | Program, motions, *, infill: str | Infiller = "diffusion", seed: int = 0,
                key: jax.Array | None = None, preserve=None, window_seconds: float = 0.5,
                session_names=None, sharding=None) -> list[ApplyResult]:
    """Run one program on many motions at once (all at one frame rate): the keyframe solves, the
    infill and the foot cleanup each run as one jitted, vmapped call over the whole batch.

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
    fps = motions[0].fps
    if any(m.fps != fps for m in motions):
        raise MeojaxError("every motion of a batch must have the same frame rate; resample them first")
    for m in motions:
        if m.num_frames < 2:
            raise EditError(f"the motion has {m.num_frames} frame; an edit needs at least 2")
    graph = compile_program(program)
    plans = [resolve(graph, m) for m in motions]
    P_src = [motion_positions(m) for m in motions]
    lengths = [m.num_frames for m in motions]
    B, n = len(motions), length_bucket(max(lengths))
    # the keyframe stage works on host arrays: gathers and scatters here would each be a kernel
    src_q = np.stack([_pad(np.asarray(m.rotations), n) for m in motions])
    src_root = np.stack([_pad(np.asarray(m.root), n) for m in motions])
    q, root = src_q.copy(), src_root.copy()
    rng = _host_key(key, seed)
    # every motion gets the same key: a motion's result does not depend on the batch it is in
    keys = np.broadcast_to(rng, (B,) + rng.shape)
    if sharding is None:  # load the infill and foot kernels while the keyframes are solved
        _prefetch(infiller, B, n, fps, rng)
    known = np.zeros((B, n), bool)
    edited_legs = [False, False]
    pose_steps = [k for k, c in enumerate(plans[0].constraints) if not isinstance(c.target, (RetimeTarget, PauseTarget))]
    # Statements apply in program order. Statements with a goal in the world (translate, place,
    # fix) then run again, so that one whose IK moved the body (a far reach shifts the pelvis and
    # spine) does not undo another's goal at the same frame; relative ones (rotate, mirror) run once.
    goal_steps = [k for k in pose_steps if isinstance(plans[0].constraints[k].target, _GOAL_TARGETS)]
    for sweep, steps in enumerate([pose_steps] + [goal_steps] * (GOAL_SWEEPS - 1 if len(goal_steps) > 1 else 0)):
        for k in steps:
            c0 = plans[0].constraints[k]
            current = _positions_now(q, root, lengths) if isinstance(c0.target, PlaceTarget) else None
            batch_frames, q, root = _apply_constraint([p.constraints[k] for p in plans], q, root, P_src, current)
            bad = ~(np.isfinite(np.asarray(q)).all(axis=(1, 2, 3)) & np.isfinite(np.asarray(root)).all(axis=(1, 2)))
            if bad.any():
                b = int(np.flatnonzero(bad)[0])
                fr = batch_frames[b]
                raise EditError(f"line {c0.line}: `{c0.statement}` gave no valid pose at frames {fr[0]}-{fr[-1]}")
            for b, fr in enumerate(batch_frames):
                known[b, fr] = True
            for side in (0, 1):
                edited_legs[side] |= bool({J[j] for j in c0.joints} & _LEG_JOINTS[side])

    margin = window_margin(fps, window_seconds)
    preserve = preserve if preserve is not None else [()] * B
    keep, free, preserved = np.zeros((B, n), bool), np.zeros((B, n), bool), []
    for b, T in enumerate(lengths):
        window = _dilate(known[b, :T], margin)
        important = _important_frames(P_src[b], window & ~_dilate(known[b, :T], IMPORTANT_CLEARANCE))
        kept = sorted(set(np.flatnonzero(important).tolist()) | {f for f in preserve[b] if 0 <= f < T and window[f] and not known[b, f]})
        preserved.append(kept)
        keep[b, :T] = known[b, :T]
        keep[b, kept] = True
        free[b, :T] = window & ~keep[b, :T]

    source = Motion(root=src_root, rotations=src_q, fps=fps)
    padding = np.arange(n)[None, :] >= np.asarray(lengths)[:, None]
    problem = InfillProblem(source, Motion(root, q, fps), keep, free, padding)
    if sharding is not None:
        problem, keys = jax.device_put((problem, keys), sharding)
    out = Motion(*_run_infill(infiller, problem, keys), fps)
    out = _clean_feet(source, out, P_src, free, edited_legs, sharding)

    results = []
    out_root, out_q = np.asarray(out.root), np.asarray(out.rotations)
    for b, T in enumerate(lengths):
        motion_b = Motion(jnp.asarray(out_root[b, :T]), jnp.asarray(out_q[b, :T]), fps)
        motion_b, keyframes, to_output = _retime(motion_b, plans[b], np.flatnonzero(known[b, :T]))
        if not (np.isfinite(np.asarray(motion_b.root)).all() and np.isfinite(np.asarray(motion_b.rotations)).all()):
            raise EditError("the infilled motion holds NaN values; please report this program and motion")
        results.append(ApplyResult(motion_b, sorted(int(f) for f in keyframes), plans[b], program, preserved[b], to_output,
                                   edit_trace(plans[b], to_output)))
    return results


def prefetch(motions, *, infill: str | Infiller = "diffusion", seed: int = 0, key: jax.Array | None = None) -> None:
    """Start loading the compiled kernels that an edit of `motions` (one batch) will need, in the
    background, when compiled kernels are kept across processes (`meojax.kernels.enable`; the
    command line does this as soon as a clip is read). Otherwise it does nothing."""
    from . import kernels

    motions = list(motions)
    if kernels.store() is None or not motions:
        return
    rng = _host_key(key, seed)
    _prefetch(make_infiller(infill), len(motions), length_bucket(max(m.num_frames for m in motions)), motions[0].fps, rng)


def _prefetch(infiller, B: int, n: int, fps: float, rng: np.ndarray) -> None:
    q, root = np.zeros((B, n, len(SMPL22.names), 4), np.float32), np.zeros((B, n, 3), np.float32)
    mask = np.zeros((B, n), bool)
    problem = InfillProblem(Motion(root, q, fps), Motion(root, q, fps), mask, mask, mask)
    _run_infill.prefetch(infiller, problem, np.broadcast_to(rng, (B,) + rng.shape))
    _feet_kernel.prefetch(q, root, q, root, np.zeros((B, n, 2), np.float32), mask)


def _retime(motion: Motion, plan: Plan, keyframes: np.ndarray):
    """Apply the plan's `speed` and `pause` statements; returns the motion, its keyframes and the
    input -> output frame map."""
    to_output = np.arange(plan.num_frames)
    for warp, n in _warps(plan):
        motion = apply_warp(motion, warp)
        mapping = np.asarray(frame_map(warp, n))
        to_output = mapping[to_output]
        # a retime sets no pose: the keyframes stay the frames whose poses statements set (a
        # session keeps those in later edits; pinning a whole retimed segment would stiffen them)
        keyframes = mapping[keyframes]
    return motion, keyframes, to_output


def edit_trace(plan: Plan, to_output: np.ndarray) -> EditTrace:
    """The plan's time warps and world goals (their frames in the edited motion)."""
    goals = []
    for c in plan.constraints:
        t = c.target
        if not isinstance(t, _GOAL_TARGETS):
            continue
        frames = tuple(sorted({int(to_output[f]) for f in _frames_of(c)}))
        if isinstance(t, PlaceTarget) and t.target_position is not None:
            goals.append(Goal(c.joints[0], frames, "place", t.target))
        else:
            goals.append(Goal(c.joints[0], frames, "fix" if isinstance(t, FixTarget) else "move"))
    return EditTrace(tuple(np.asarray(w) for w, _ in _warps(plan)), tuple(goals))


def output_frames(plan: Plan) -> np.ndarray:
    """(input frames,) the frame of the edited motion that each input frame becomes, from the plan
    alone: what `ApplyResult.frame_map` holds."""
    to_output = np.arange(plan.num_frames)
    for warp, n in _warps(plan):
        to_output = np.asarray(frame_map(warp, n))[to_output]
    return to_output


def _warps(plan: Plan):
    """The plan's `speed` and `pause` statements as time warps, last segment first so that earlier
    frame numbers stay valid: (warp, frames before it)."""
    n = plan.num_frames
    for c in sorted((c for c in plan.constraints if isinstance(c.target, (RetimeTarget, PauseTarget))), key=lambda c: -c.frames[0]):
        if isinstance(c.target, RetimeTarget):
            first, last = c.frames
            factor = c.target.factor if c.target.tempo == "faster" else 1.0 / c.target.factor
            warp = retime(n, first, last, factor)
        else:
            warp = pause(n, c.frames[0], c.target.frames)
        yield warp, n
        n = int(warp.shape[0])


def make_infiller(infill) -> Infiller:
    if infill == "spline":
        return SplineInfill()
    if infill in ("slerp", "zero-velocity"):  # the in-betweening baselines (`infill.baselines`)
        from .infill.baselines import InterpolationInfill, ZeroVelocityInfill

        return InterpolationInfill() if infill == "slerp" else ZeroVelocityInfill()
    if isinstance(infill, str) and infill.startswith("diffusion"):
        return from_name(infill)
    if callable(infill):
        # a plain function is not a pytree: Partial carries it through jit as static data
        return jax.tree_util.Partial(infill) if inspect.isfunction(infill) else infill
    raise MeojaxError(f"unknown infill {infill!r}: use 'diffusion', 'spline', 'slerp', 'zero-velocity' or an Infiller")


def length_bucket(T: int) -> int:
    """Kernels run on clips padded to a power of two (at least 64 frames), so clips of many lengths
    share one compiled kernel; padding frames repeat the last frame and are never edited."""
    return max(64, 1 << (T - 1).bit_length())


def _pad(a: np.ndarray, n: int) -> np.ndarray:
    return np.concatenate([a, np.repeat(a[-1:], n - a.shape[0], axis=0)]) if n > a.shape[0] else a


def _host_key(key, seed: int) -> np.ndarray:
    """The infill's PRNG key as a host array: `key` (a raw uint32 key or a typed one) if given."""
    if key is None:
        return prng_key(seed)
    if jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        key = jax.random.key_data(key)
    return np.asarray(key)


def prng_key(seed: int) -> np.ndarray:
    """`jax.random.PRNGKey(seed)` (the default threefry key) as a host array, without running a
    JAX operation: the key of a seed in [0, 2**32) is [0, seed]."""
    if 0 <= seed < 2**32:
        return np.array([0, seed], np.uint32)
    return np.asarray(jax.random.PRNGKey(seed))


@kernel("engine.infill", label=lambda infiller, problems, keys: f"the infill kernels for {problems.free.shape[1]}-frame clips")
def _run_infill(infiller, problems, keys):
    out = jax.vmap(infiller)(problems, keys)
    return out.root, out.rotations


def _dilate(mask: np.ndarray, margin: int) -> np.ndarray:
    idx = np.flatnonzero(mask)
    out = np.zeros_like(mask)
    for f in idx:  # edits touch few frames; ranges are contiguous, so this stays small
        out[max(f - margin, 0): f + margin + 1] = True
    return out


# --------------------------------------------------------------------------- constraints -> keyframes


def _frames_of(c: ResolvedConstraint) -> np.ndarray:
    if c.timing == "range":
        return np.arange(c.frames[0], c.frames[1] + 1)
    return np.array([c.frames[-1]])  # `at`: the frame; `starting`: the frame the pose is reached


def _gather_index(batch_frames: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(motion, frame) index pairs of every edited frame of the batch, padded to a power of two by
    repeating the last pair, so a kernel compiles once per size class, not once per range length."""
    b = np.concatenate([np.full(len(f), i) for i, f in enumerate(batch_frames)])
    f = np.concatenate(batch_frames)
    size = 1 << (len(f) - 1).bit_length()
    pad = size - len(f)
    return np.concatenate([b, np.full(pad, b[-1])]), np.concatenate([f, np.full(pad, f[-1])])


def _positions_now(q, root, lengths) -> list[np.ndarray]:
    """Joint positions of the poses edited so far, per motion (to re-aim placements at joints
    that other statements moved)."""
    P = np.asarray(_fk_batch(q, root), np.float64)
    return [P[b, :T] for b, T in enumerate(lengths)]


@kernel("engine.fk", label=lambda q, root: "the forward-kinematics kernel")
def _fk_batch(q, root):
    return forward_kinematics(SMPL22, q, root)[1]


def _apply_constraint(cs: list[ResolvedConstraint], q, root, P_src, P_now):
    """Edit the poses of the frames each motion's constraint covers (the same statement resolved
    on each motion of the batch); only those frames are computed. A placement aims at its target
    joint where it is now (`P_now`), after the statements before it."""
    c = cs[0]
    batch_frames = [_frames_of(ci) for ci in cs]
    bi, fi = _gather_index(batch_frames)
    joint = J[c.joints[0]] if c.joints else None
    if isinstance(c.target, RotateTarget):
        axis, limit = limit_of(c.joints[0], c.node.direction)
        fraction = c.target.fraction if c.target.fraction is not None else 0.0
        degrees = c.target.degrees if c.target.degrees is not None else 0.0
        # the joint, axis and amounts are arguments: one rotation kernel serves every joint
        new_q = _rotate_all(q[bi, fi], np.int32(joint), np.asarray(axis, np.float32), np.float32(limit), np.float32(fraction), np.float32(degrees))
        return batch_frames, _scatter(q, bi, fi, new_q), root
    if isinstance(c.target, MirrorTarget):
        return batch_frames, _scatter(q, bi, fi, _mirror_all(q[bi, fi], np.array([J[j] for j in c.joints], np.int32))), root
    goals = np.zeros(q.shape[:2] + (3,), np.float32)
    for b, (ci, P) in enumerate(zip(cs, P_src)):
        goals[b, : len(P)] = P[:, joint]
        t = ci.target
        if isinstance(t, TranslateTarget):
            goals[b, list(t.frames)] = t.target
        elif isinstance(t, PlaceTarget):
            goals[b, list(t.frames)] = place_goals(ci, t, P, P_now[b])
        elif isinstance(t, FixTarget):
            goals[b, batch_frames[b]] = t.position
        else:
            raise AssertionError(f"unhandled constraint {ci.kind}")
    new_q, new_root = _move_all(q[bi, fi], root[bi, fi], goals[bi, fi], joint=joint, hold=isinstance(c.target, FixTarget))
    return batch_frames, _scatter(q, bi, fi, new_q), _scatter(root, bi, fi, new_root)


def _scatter(a: np.ndarray, bi: np.ndarray, fi: np.ndarray, values) -> np.ndarray:
    out = a.copy()
    out[bi, fi] = np.asarray(values)
    return out


def place_goals(c: ResolvedConstraint, t: PlaceTarget, P_src: np.ndarray, P_now: np.ndarray | None = None) -> np.ndarray:
    """The world positions a `place` statement sends its joint to, per frame of `t.frames`: the
    relation's offset from the target joint as it is in `P_now` (default: the source), the body
    axes of the source."""
    frames = list(t.frames)
    jp = t.joint_position
    up = np.array([0.0, 1.0, 0.0])
    d = t.clearance_m + PLACE_MARGIN_M
    if t.target_position is None:  # the ground
        floor = np.array([0.0, FOOT_CONTACT_HEIGHT, 0.0])
        tp = jp * [1, 0, 1] + floor
    else:
        tp = (P_now if P_now is not None else P_src)[frames][:, J[t.target]]
    fwd, left = body_axes_from_positions(P_src[frames])
    name = c.joints[0]
    side = 1.0 if name.startswith("left_") else -1.0 if name.startswith("right_") else 1.0
    to_target = tp - jp
    dist = np.linalg.norm(to_target, axis=-1, keepdims=True)
    toward = to_target / np.maximum(dist, 1e-9)
    return {
        "above": lambda: tp + up * d,
        "below": lambda: tp - up * d,
        "in_front_of": lambda: tp + fwd * d,
        "behind": lambda: tp - fwd * d,
        "beside": lambda: tp + left * side * d,
        "towards": lambda: jp + toward * np.minimum(t.clearance_m, dist),
        "away_from": lambda: jp - toward * t.clearance_m,
        "on": lambda: tp,
    }[t.relation]()


@kernel("engine.rotate", label=lambda *args: "the rotation kernel")
def _rotate_all(q, joint, axis, limit, fraction, degrees):
    return jax.vmap(lambda qq: rotate_toward_limit(qq, joint, axis, limit, fraction, degrees))(q)


@kernel("engine.mirror", label=lambda *args: "the mirroring kernel")
def _mirror_all(q, joints):
    return jax.vmap(lambda qq: mirror_limb(qq, joints))(q)


@kernel("engine.move", static_argnames=("joint", "hold"), label=lambda *args: "an inverse-kinematics kernel")
def _move_all(q, root, goals, *, joint, hold=False):
    move = hold_effector if hold else move_effector
    return jax.vmap(lambda a, b, g: move(a, b, joint, g))(q, root, goals)


# --------------------------------------------------------------------------- important frames, feet


def _important_frames(P: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """Frames among `candidates` where a hand or foot reaches a large extremum over the clip: its
    lowest and highest frame relative to the pelvis if its height spans at least
    `IMPORTANT_RANGE_M`, its closest and furthest if its horizontal distance from the pelvis does
    (the paper's rule for frames worth keeping)."""
    out = np.zeros(len(P), bool)
    rel = P - P[:, :1]
    for j in _IMPORTANT_JOINTS:
        for signal in (rel[:, j, 1], np.linalg.norm(rel[:, j, [0, 2]], axis=-1)):
            if signal.max() - signal.min() >= IMPORTANT_RANGE_M:
                for f in (int(np.argmin(signal)), int(np.argmax(signal))):
                    out[f] |= bool(candidates[f])
    return out


def _clean_feet(source: Motion, motion: Motion, P_src: list[np.ndarray], free: np.ndarray, edited_legs, sharding=None) -> Motion:
    """Inside the infilled frames: feet planted in the source stay where they were, the ankle
    at its place and the foot turned as it was, so the toe stays too (legs the program edits are
    left alone), and no foot goes below the floor. Batched: (B, n, ...)."""
    if not free.any():
        return motion
    B, n = free.shape
    planted = np.zeros((B, n, 2), bool)
    for b, P in enumerate(P_src):
        T = len(P)
        lowest = np.stack([P[:, [J["left_ankle"], J["left_foot"]], 1].min(1), P[:, [J["right_ankle"], J["right_foot"]], 1].min(1)], 1)
        speed = np.zeros((T, 2))
        for k, a in enumerate((J["left_ankle"], J["right_ankle"])):
            speed[1:, k] = np.linalg.norm(np.diff(P[:, a], axis=0), axis=-1) * source.fps
        planted[b, :T] = (lowest < FOOT_CONTACT_HEIGHT + CONTACT_MARGIN) & (speed < 0.5) & free[b, :T, None]
        planted[b, :T] &= ~np.array(edited_legs)[None, :]
    weight = _ease(planted, max(int(round(FOOT_EASE_SECONDS * source.fps)), 1)) * free[..., None]
    args = (motion.rotations, motion.root, source.rotations, source.root, weight.astype(np.float32), free)
    if sharding is not None:
        args = jax.device_put(args, sharding)
    q, root = _feet_kernel(*args)
    return motion.replace(rotations=q, root=root)


def _ease(planted: np.ndarray, frames: int) -> np.ndarray:
    """(B, n, 2) weights: 1 on planted frames, falling linearly to 0 over `frames` frames on
    either side, so a foot the infill moved is eased onto and off its plant instead of popping."""
    w = planted.astype(np.float32)
    for r in range(1, frames + 1):
        ramp = 1.0 - r / (frames + 1)
        w[:, r:] = np.maximum(w[:, r:], planted[:, :-r] * ramp)
        w[:, :-r] = np.maximum(w[:, :-r], planted[:, r:] * ramp)
    return w


@kernel("engine.feet", label=lambda q, *rest: f"the foot-contact kernel for {q.shape[1]}-frame clips")
def _feet_kernel(q, root, src_q, src_root, weight, free):
    def one(qq, rr, sq, sr, w, is_free):
        R_src, P_src = forward_kinematics(SMPL22, sq, sr)
        for k, chain in enumerate((LEFT_LEG, RIGHT_LEG)):
            # the ankle back where it was (IK), then the foot turned as it was, so that the toe
            # stays planted too: the ankle's local rotation under the knee's new world rotation
            planted = two_bone_ik(SMPL22, qq, rr, chain, P_src[chain[2]])
            R_knee = forward_kinematics(SMPL22, planted, rr)[0][chain[1]]
            planted = planted.at[chain[2]].set(rot.matrix_to_quat(R_knee.T @ R_src[chain[2]]))
            eased = rot.quat_slerp(qq, planted, w[k])
            qq = jnp.where(w[k] > 0, eased, qq)  # frames left alone stay bit-identical
        _, P = forward_kinematics(SMPL22, qq, rr)
        for k, (a, f) in enumerate(((J["left_ankle"], J["left_foot"]), (J["right_ankle"], J["right_foot"]))):
            deficit = FOOT_CONTACT_HEIGHT - jnp.minimum(P[a, 1], P[f, 1])
            lifted = two_bone_ik(SMPL22, qq, rr, (LEFT_LEG, RIGHT_LEG)[k], P[a] + jnp.array([0.0, 1.0, 0.0]) * deficit)
            # lifted by exactly the deficit, from zero up: a threshold would pop the foot
            qq = jnp.where(is_free & (deficit > 0.0), lifted, qq)
        return qq

    return jax.vmap(jax.vmap(one))(q, root, src_q, src_root, weight, free), root
