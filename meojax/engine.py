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
4. infill the windows (`infill`: spline now; the diffusion model later, behind the same
   interface); every frame outside them is copied exactly;
5. clean up foot contact inside the windows: a foot planted in the source stays planted (unless
   the program moves that leg), and no foot goes below the floor;
6. retime: `speed` and `pause` warp the timeline (`edits.timewarp`); the motion changes length.
"""

from __future__ import annotations

import dataclasses
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from .constraints import compile_program, resolve
from .constraints.plan import (
    FixTarget, MirrorTarget, PauseTarget, PlaceTarget, Plan, ResolvedConstraint, RetimeTarget,
    RotateTarget, TranslateTarget, motion_positions,
)
from .edits import apply_warp, frame_map, pause, retime
from .edits.spatial import CONTACT_MARGIN, limit_of, mirror_limb, move_effector, rotate_toward_limit
from .errors import EditError, MeojaxError
from .infill import InfillProblem, Infiller, SplineInfill, window_margin
from .kinematics import LEFT_LEG, RIGHT_LEG, forward_kinematics, two_bone_ik
from .language import Program, parse
from .motion import Motion
from .skeleton import FOOT_CONTACT_HEIGHT, JOINT_INDEX, SMPL22

J = JOINT_INDEX
_LEG_JOINTS = ({J[n] for n in ("left_hip", "left_knee", "left_ankle", "left_foot")},
               {J[n] for n in ("right_hip", "right_knee", "right_ankle", "right_foot")})
_IMPORTANT_JOINTS = tuple(J[n] for n in ("left_wrist", "right_wrist", "left_ankle", "right_ankle"))
IMPORTANT_RANGE_M = 0.4
"""A hand or foot whose height (or distance from the pelvis) spans this much over the clip has
its extremes kept as important frames."""
IMPORTANT_CLEARANCE = 4
"""Important frames this close to an edited frame are not kept (the edit decides them)."""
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


def apply(program: str | Program, motion: Motion, *, infill: str | Infiller = "spline", seed: int = 0,
          key: jax.Array | None = None, preserve: tuple[int, ...] = (), window_seconds: float = 0.5,
          session_names=None) -> ApplyResult:
    """Run an MEO `program` on `motion`.

    infill: "spline" (cubic Hermite displacement; the default until the diffusion model ships) or
    an `Infiller`. seed / key: the PRNG key of a stochastic infiller. preserve: frames of `motion`
    to keep as they are inside the windows (e.g. frames edited earlier in a session).
    """
    if isinstance(program, str):
        program = parse(program, session_names=session_names)
    infiller = _infiller(infill)
    if motion.num_frames < 2:
        raise EditError(f"the motion has {motion.num_frames} frame; an edit needs at least 2")
    plan = resolve(compile_program(program), motion)
    T = motion.num_frames
    P_src = motion_positions(motion)

    n = _bucket(T)
    q = _pad(jnp.asarray(motion.rotations), n)
    root = _pad(jnp.asarray(motion.root), n)
    known = np.zeros(T, bool)
    edited_legs = [False, False]
    for c in plan.constraints:
        if isinstance(c.target, (RetimeTarget, PauseTarget)):
            continue
        frames, q, root = _apply_constraint(c, q, root, P_src)
        if not (np.isfinite(np.asarray(q)).all() and np.isfinite(np.asarray(root)).all()):
            raise EditError(f"line {c.line}: `{c.statement}` gave no valid pose at frames {frames[0]}-{frames[-1]}")
        known[frames] = True
        for side in (0, 1):
            edited_legs[side] |= bool({J[j] for j in c.joints} & _LEG_JOINTS[side])

    margin = window_margin(motion.fps, window_seconds)
    window = _dilate(known, margin)
    important = _important_frames(P_src, window & ~_dilate(known, IMPORTANT_CLEARANCE))
    preserved = sorted(set(np.flatnonzero(important).tolist()) | {f for f in preserve if 0 <= f < T and window[f] and not known[f]})
    keep = known.copy()
    keep[preserved] = True
    padded_source = Motion(_pad(motion.root, n), _pad(motion.rotations, n), motion.fps)
    problem = InfillProblem(padded_source, Motion(root, q, motion.fps), _pad_mask(keep, n), _pad_mask(window & ~keep, n))
    rng = key if key is not None else jax.random.PRNGKey(seed)
    out = _run_infill(infiller, problem, rng)
    out = _clean_feet(motion, out, P_src, window & ~keep, edited_legs)[:T]

    keyframes = np.flatnonzero(known)
    to_output = np.arange(T)
    for c in sorted((c for c in plan.constraints if isinstance(c.target, (RetimeTarget, PauseTarget))), key=lambda c: -c.frames[0]):
        n = out.num_frames
        if isinstance(c.target, RetimeTarget):
            first, last = c.frames
            factor = c.target.factor if c.target.tempo == "faster" else 1.0 / c.target.factor
            warp = retime(n, first, last, factor)
        else:
            warp = pause(n, c.frames[0], c.target.frames)
        out = apply_warp(out, warp)
        mapping = np.asarray(frame_map(warp, n))
        to_output = mapping[to_output]
        keyframes = mapping[keyframes]
        keyframes = np.union1d(keyframes, mapping[np.arange(c.frames[0], c.frames[-1] + 1)])
    if not (np.isfinite(np.asarray(out.root)).all() and np.isfinite(np.asarray(out.rotations)).all()):
        raise EditError("the infilled motion holds NaN values; please report this program and motion")
    return ApplyResult(out, sorted(int(k) for k in keyframes), plan, program, preserved, to_output)


def _infiller(infill) -> Infiller:
    if infill == "spline":
        return SplineInfill()
    if infill == "diffusion":
        raise MeojaxError("the diffusion infiller is not shipped yet; use infill='spline'")
    if callable(infill):
        return infill
    raise MeojaxError(f"unknown infill {infill!r}: use 'spline' or an Infiller")


def _bucket(T: int) -> int:
    """Kernels run on clips padded to a power of two (at least 64 frames), so clips of many lengths
    share one compiled kernel; padding frames repeat the last frame and are never edited."""
    return max(64, 1 << (T - 1).bit_length())


def _pad(a: jax.Array, n: int) -> jax.Array:
    return jnp.concatenate([a, jnp.repeat(a[-1:], n - a.shape[0], axis=0)]) if n > a.shape[0] else a


def _pad_mask(m: np.ndarray, n: int) -> jnp.ndarray:
    return jnp.asarray(np.concatenate([m, np.zeros(n - len(m), bool)]))


@jax.jit
def _run_infill(infiller, problem, key):
    return infiller(problem, key)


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


def _gather_index(frames: np.ndarray) -> jnp.ndarray:
    """The edited frames, padded to a power of two by repeating the last one, so a kernel compiles
    once per size class, not once per range length."""
    n = 1 << (len(frames) - 1).bit_length()
    return jnp.asarray(np.concatenate([frames, np.full(n - len(frames), frames[-1])]))


def _apply_constraint(c: ResolvedConstraint, q, root, P_src):
    """Edit the poses of the frames `c` covers; only those frames are computed."""
    frames = _frames_of(c)
    idx = _gather_index(frames)
    t = c.target
    joint = J[c.joints[0]] if c.joints else None
    if isinstance(t, RotateTarget):
        axis, limit = limit_of(c.joints[0], c.node.direction)
        fraction = t.fraction if t.fraction is not None else 0.0
        degrees = t.degrees if t.degrees is not None else 0.0
        new_q = _rotate_all(q[idx], jnp.asarray(axis), limit, fraction, degrees, joint=joint)
        return frames, q.at[idx].set(new_q), root
    if isinstance(t, MirrorTarget):
        return frames, q.at[idx].set(_mirror_all(q[idx], joints=tuple(J[j] for j in c.joints))), root
    goals = np.asarray(P_src[:, joint], np.float32).copy()
    if isinstance(t, TranslateTarget):
        goals[list(t.frames)] = t.target
    elif isinstance(t, PlaceTarget):
        goals[list(t.frames)] = _place_goals(c, t, P_src)
    elif isinstance(t, FixTarget):
        goals[frames] = t.position
    else:
        raise AssertionError(f"unhandled constraint {c.kind}")
    new_q, new_root = _move_all(q[idx], root[idx], jnp.asarray(goals)[idx], joint=joint)
    return frames, q.at[idx].set(new_q), root.at[idx].set(new_root)


def _body_axes(P: np.ndarray):
    """(forward, left) horizontal unit vectors per frame, from hips and shoulders."""
    across = P[:, J["left_hip"]] - P[:, J["right_hip"]] + P[:, J["left_shoulder"]] - P[:, J["right_shoulder"]]
    fwd = np.cross(across, [0.0, 1.0, 0.0])
    fwd[:, 1] = 0
    fwd /= np.maximum(np.linalg.norm(fwd, axis=-1, keepdims=True), 1e-9)
    return fwd, np.cross([0.0, 1.0, 0.0], fwd)


def _place_goals(c: ResolvedConstraint, t: PlaceTarget, P_src: np.ndarray) -> np.ndarray:
    frames = list(t.frames)
    jp = t.joint_position
    up = np.array([0.0, 1.0, 0.0])
    d = t.clearance_m + PLACE_MARGIN_M
    if t.target_position is None:  # the ground
        floor = np.array([0.0, FOOT_CONTACT_HEIGHT, 0.0])
        tp = jp * [1, 0, 1] + floor
    else:
        tp = t.target_position
    fwd, left = _body_axes(P_src[frames])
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


@partial(jax.jit, static_argnames=("joint",))
def _rotate_all(q, axis, limit, fraction, degrees, *, joint):
    return jax.vmap(lambda qq: rotate_toward_limit(qq, joint, axis, limit, fraction, degrees))(q)


@partial(jax.jit, static_argnames=("joints",))
def _mirror_all(q, *, joints):
    return jax.vmap(lambda qq: mirror_limb(qq, joints))(q)


@partial(jax.jit, static_argnames=("joint",))
def _move_all(q, root, goals, *, joint):
    return jax.vmap(lambda a, b, g: move_effector(a, b, joint, g))(q, root, goals)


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


def _clean_feet(source: Motion, motion: Motion, P_src: np.ndarray, free: np.ndarray, edited_legs) -> Motion:
    """Inside the infilled frames: feet planted in the source stay where they were (legs the
    program edits are left alone), and no foot goes below the floor."""
    if not free.any():
        return motion
    T, n = len(P_src), motion.num_frames
    lowest = np.stack([P_src[:, [J["left_ankle"], J["left_foot"]], 1].min(1), P_src[:, [J["right_ankle"], J["right_foot"]], 1].min(1)], 1)
    speed = np.zeros((T, 2))
    for k, a in enumerate((J["left_ankle"], J["right_ankle"])):
        speed[1:, k] = np.linalg.norm(np.diff(P_src[:, a], axis=0), axis=-1) * source.fps
    planted = (lowest < FOOT_CONTACT_HEIGHT + CONTACT_MARGIN) & (speed < 0.5) & free[:, None]
    planted &= ~np.array(edited_legs)[None, :]
    ankles = np.zeros((n, 2, 3), np.float32)
    ankles[:T] = P_src[:, [J["left_ankle"], J["right_ankle"]]]
    planted = np.concatenate([planted, np.zeros((n - T, 2), bool)])
    q, root = _feet_kernel(motion.rotations, motion.root, jnp.asarray(ankles), jnp.asarray(planted), _pad_mask(free, n))
    return motion.replace(rotations=q, root=root)


@jax.jit
def _feet_kernel(q, root, ankles, planted, free):
    def one(qq, rr, ank, plant, is_free):
        for k, chain in enumerate((LEFT_LEG, RIGHT_LEG)):
            qq = jnp.where(plant[k], two_bone_ik(SMPL22, qq, rr, chain, ank[k]), qq)
        _, P = forward_kinematics(SMPL22, qq, rr)
        for k, (a, f) in enumerate(((J["left_ankle"], J["left_foot"]), (J["right_ankle"], J["right_foot"]))):
            deficit = FOOT_CONTACT_HEIGHT - jnp.minimum(P[a, 1], P[f, 1])
            lifted = two_bone_ik(SMPL22, qq, rr, (LEFT_LEG, RIGHT_LEG)[k], P[a] + jnp.array([0.0, 1.0, 0.0]) * deficit)
            qq = jnp.where(is_free & (deficit > 0.01), lifted, qq)
        return qq

    return jax.vmap(one)(q, root, ankles, planted, free), root
