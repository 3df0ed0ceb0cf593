"""Writing an edit back onto the source's own skeleton: your rig in, your rig out.

An edit happens on the canonical SMPL-22 skeleton. To give it back on the rig it came from, each
canonical joint's change of world rotation, D_j = W_edit_j W_source_j^T, is applied to the source
joint mapped to it (new world rotation D_j times the old), and the pelvis moves by the canonical
root's change scaled back into the file's units. Joints the map does not know (fingers, twist
bones, extra spine joints, toes beyond the map) keep their local rotations, so they follow their
parents. Bone directions of mapped bones then match the canonical result's; bone lengths are the
rig's own, so a joint the edit aimed at a place in the world (`translate`, `place`, `fix`) and
a foot the edit kept planted are put back there on the rig by a two-bone solve on its own limb
(`_reach`), eased in and out so nothing pops.

Frames the edit left alone come out with the source's numbers, as written in the file. A retimed
edit (`speed`, `pause`) resamples every channel, unmapped ones included, through the same time
warps (`io.trace`). The hierarchy is copied from the source as it was written: joint names,
offsets, channel order, End Sites, units; the frame time too.
"""

from __future__ import annotations

import dataclasses
import io
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..errors import MotionFormatError
from ..kinematics.reference import forward_kinematics_np, matrix_to_quat_np, quat_to_matrix_np
from ..motion import Motion
from ..skeleton import JOINT_INDEX, JOINT_LIMITS, JOINTS, SMPL22
from .bvh import BVHData, bvh_local_transforms, matrix_to_euler_np, read_bvh, world_transforms
from .trace import EditTrace, resample_linear, resample_quaternions, unchanged_frames, warped_source

_LIMBS = {  # an effector the solve can place, and the two joints it turns (upper, middle)
    "left_wrist": ("left_shoulder", "left_elbow"), "right_wrist": ("right_shoulder", "right_elbow"),
    "left_ankle": ("left_hip", "left_knee"), "right_ankle": ("right_hip", "right_knee"),
    "left_foot": ("left_hip", "left_knee"), "right_foot": ("right_hip", "right_knee"),
}
HELD_M = 0.001
"""A canonical ankle within this of where it was on a frame the edit changed is a held foot."""
EASE_SECONDS = 0.15
"""Corrections on the rig are eased in and out over this long either side of the frames they hold."""


@dataclasses.dataclass(frozen=True)
class RigReport:
    """How closely the rig that was written meets the edit's goals."""

    joints: int
    """Joints in the file (End Sites not counted)."""
    mapped: int
    """Of those, joints mapped to SMPL-22 (the rest follow their parents)."""
    changed_frames: int
    """Frames written with the edit's values; the rest are the source's numbers."""
    goal_error_m: dict[str, float]
    """Per goal joint (SMPL name), the largest distance from its goal on the rig, in metres."""
    held_drift_m: float
    """The largest distance a foot that the edit kept planted moved from its place on the rig."""


def save_onto(source: str | Path, edited, path: str | Path, *, trace: EditTrace | None = None,
              mapping: Mapping[str, str] | None = None, scale: float | None = None):
    """Write `edited` (a Motion, or an `ApplyResult`/`EditResult`, whose trace is then used) in
    the format and on the skeleton of `source`, the file (or ``deepmimic:NAME``) it was loaded
    from. `mapping` and `scale`: as given to `load`. Returns a `RigReport` for a BVH source.
    A meojax ``.npz`` source is canonical already: it is written as `save` writes."""
    if not isinstance(edited, Motion):
        trace = edited.trace if trace is None else trace
        edited = edited.motion
    trace = trace or EditTrace()
    text = str(source)
    if text.startswith("deepmimic:") or text.lower().endswith(".txt"):
        from .deepmimic import save_deepmimic_onto

        return save_deepmimic_onto(text, edited, trace, path)
    suffix = Path(text).suffix.lower()
    if suffix == ".bvh":
        return save_bvh_onto(source, edited, trace, path, mapping=mapping, scale=scale)
    if suffix == ".npz":
        from .formats import save
        from .npz import read_npz_arrays

        if "format" in read_npz_arrays(Path(text)):
            return save(edited, path)
        from .amass import save_amass_onto

        return save_amass_onto(source, edited, trace, path)
    raise MotionFormatError(source, "cannot write onto this source: use a .bvh, .npz or deepmimic:NAME source")


SKELETONS = ("auto", "source", "canonical")


def save_edit(edited, path: str | Path, source: str | Path | None = None, *, trace: EditTrace | None = None,
              skeleton: str = "auto", mapping: Mapping[str, str] | None = None, scale: float | None = None):
    """Write an edit where its user wants it: on the source's own skeleton when `path` is in the
    source's own format (a .bvh of a .bvh, an .npz of an AMASS .npz, a DeepMimic .txt/.json of
    ``deepmimic:NAME``), else on SMPL-22 as `save` writes. skeleton: ``auto`` (that rule),
    ``source`` (the same, but an error where the formats differ) or ``canonical`` (always SMPL-22)."""
    from .formats import save

    if skeleton not in SKELETONS:
        raise MotionFormatError(path, f"unknown skeleton {skeleton!r}: use {', '.join(SKELETONS)}")
    motion = edited if isinstance(edited, Motion) else edited.motion
    if skeleton == "canonical" or source is None:
        if skeleton == "source":
            raise MotionFormatError(path, "--skeleton source needs the source file the motion was read from")
        return save(motion, path)
    if same_format(source, path):
        return save_onto(source, edited, path, trace=trace, mapping=mapping, scale=scale)
    if skeleton == "source":
        raise MotionFormatError(path, f"a {Path(str(path)).suffix or 'file'} cannot hold the skeleton of "
                                      f"{source}: write a {_own_suffix(source)} (or use --skeleton canonical)")
    return save(motion, path)


def _own_suffix(source) -> str:
    text = str(source)
    return ".txt or .json" if text.startswith("deepmimic:") else Path(text).suffix.lower()


def same_format(source, path) -> bool:
    """Whether `path` is written in the format `source` was read from."""
    out = Path(str(path)).suffix.lower()
    text = str(source)
    if text.startswith("deepmimic:") or text.lower().endswith(".txt"):
        return out in (".txt", ".json")
    return out == Path(text).suffix.lower()


# --------------------------------------------------------------------------- BVH


def save_bvh_onto(source: str | Path, edited: Motion, trace: EditTrace, path: str | Path, *,
                  mapping: Mapping[str, str] | None = None, scale: float | None = None) -> RigReport:
    """`edited` written on the skeleton of the BVH file `source` (see the module docstring)."""
    from .atomic import atomic_write_bytes
    from .formats import load_with_report
    from .names import detect_map

    source = Path(source)
    canonical, report = load_with_report(source, mapping=mapping, scale=scale)  # as the edit's input was loaded
    text = source.read_text(errors="replace")
    bvh = read_bvh(source, text)
    _, joint_map = detect_map(source, bvh.names, mapping)
    before = warped_source(canonical, edited, trace, path)
    rig = _Rig(bvh, joint_map)
    rows = _Channels.of(bvh, trace)
    keep = unchanged_frames(before, edited) & rows.whole
    values, written = rig.transfer(rows, before, edited, report.scale, trace, keep)
    head = text[: text.index("MOTION")]
    out = io.StringIO()
    out.write(head)
    out.write(f"MOTION\nFrames: {edited.num_frames}\nFrame Time: {_frame_time_text(text, bvh)}\n")
    lines = _frame_lines(text, bvh.num_frames)
    for u in range(edited.num_frames):
        if keep[u]:
            out.write(lines[rows.index[u]] + "\n")
        else:
            out.write(" ".join(f"{v:.9g}" for v in values[u]) + "\n")
    atomic_write_bytes(path, out.getvalue().encode())
    return written


def _frame_time_text(text: str, bvh: BVHData) -> str:
    for line in text[text.index("MOTION"):].splitlines()[1:4]:
        key, _, value = line.partition(":")
        if key.strip().lower() == "frame time":
            return value.strip()
    return f"{bvh.frame_time:.9g}"


def _frame_lines(text: str, num_frames: int) -> list[str]:
    """The frame rows of the MOTION section, as written (without the line ends)."""
    lines = text[text.index("MOTION"):].splitlines()[1:]
    meta = 0
    while meta < 2:
        if lines[0].strip():
            meta += 1
        lines = lines[1:]
    rows = [ln.strip() for ln in lines if ln.strip()]
    return rows[:num_frames]


@dataclasses.dataclass(frozen=True)
class _Channels:
    """The file's channel values through the edit's time warps: (frames out, channels)."""

    values: np.ndarray
    """Channel values per output frame (degrees, file units); whole-time frames exactly the file's."""
    index: np.ndarray
    """(frames out,) the nearest source frame of each output frame."""
    whole: np.ndarray
    """(frames out,) True where an output frame shows a source frame itself (no interpolation)."""
    local_rotations: np.ndarray
    """(frames out, joints, 3, 3) local rotations."""
    local_translations: np.ndarray
    """(frames out, joints, 3) local translations."""

    @staticmethod
    def of(bvh: BVHData, trace: EditTrace) -> "_Channels":
        T = bvh.num_frames
        time = resample_linear(np.arange(T, dtype=np.float64), trace)
        index = np.clip(np.round(time).astype(int), 0, T - 1)
        whole = np.abs(time - index) < 1e-6
        R, t = bvh_local_transforms(bvh)
        if not trace.retimed:
            return _Channels(bvh.frames.copy(), index, whole, R, t)
        q = resample_quaternions(matrix_to_quat_np(R), trace)
        R = quat_to_matrix_np(q)
        t = resample_linear(t, trace)
        values = resample_linear(bvh.frames, trace)  # positions; angles are redone below
        col = 0
        for j, chans in enumerate(bvh.channels):
            rot_cols = [col + k for k, c in enumerate(chans) if c.endswith("rotation")]
            if rot_cols:
                order = "".join(c[0] for c in chans if c.endswith("rotation"))
                angles = _nearest_euler(R[:, j], order, values[:, rot_cols])
                values[:, rot_cols] = angles
            col += len(chans)
        values[whole] = bvh.frames[index[whole]]
        return _Channels(values, index, whole, R, t)


def _nearest_euler(R: np.ndarray, order: str, reference_deg: np.ndarray) -> np.ndarray:
    """Angles (degrees) in `order` giving R, of the two equivalent triples (and their turns by
    360) the one nearest `reference_deg`: curves stay continuous and near the source's."""
    a = np.rad2deg(matrix_to_euler_np(R, order))
    b = np.stack([a[:, 0] + 180.0, 180.0 - a[:, 1], a[:, 2] + 180.0], -1)
    out = []
    for cand in (a, b):
        cand = reference_deg + (cand - reference_deg + 180.0) % 360.0 - 180.0
        out.append(cand)
    dist = [np.abs(c - reference_deg).sum(-1) for c in out]
    return np.where((dist[0] <= dist[1])[:, None], out[0], out[1])


class _Rig:
    """A BVH skeleton and its map to SMPL-22."""

    def __init__(self, bvh: BVHData, joint_map: Mapping[str, str | None]):
        self.bvh = bvh
        index = {n: i for i, n in enumerate(bvh.names)}
        self.of = {j: index[joint_map[j]] for j in JOINTS if joint_map.get(j) is not None}
        """SMPL joint -> source joint index."""
        self.canonical = {s: JOINT_INDEX[j] for j, s in self.of.items()}
        """Source joint index -> canonical joint index."""
        self.parents = bvh.parents
        self.children = {j: [c for c, p in enumerate(bvh.parents) if p == j] for j in range(len(bvh.names))}

    def subtree(self, j: int) -> list[int]:
        out, todo = [], [j]
        while todo:
            k = todo.pop()
            out.append(k)
            todo.extend(self.children[k])
        return sorted(out)

    def transfer(self, rows: _Channels, before: Motion, edited: Motion, scale: float, trace: EditTrace,
                 keep: np.ndarray) -> tuple[np.ndarray, RigReport]:
        """The channel values (frames out, channels) of the edit on this rig, and how close it came;
        frames of `keep` are left as `rows` has them."""
        bvh = self.bvh
        W_b, P_b = forward_kinematics_np(SMPL22, quat_to_matrix_np(np.asarray(before.rotations, np.float64)),
                                         np.asarray(before.root, np.float64))
        W_e, P_e = forward_kinematics_np(SMPL22, quat_to_matrix_np(np.asarray(edited.rotations, np.float64)),
                                         np.asarray(edited.root, np.float64))
        R_loc, t_loc = rows.local_rotations, rows.local_translations.copy()
        R_src, P_src = world_transforms(bvh.parents, R_loc, t_loc)
        # world rotations: mapped joints turn by their canonical joint's change, the rest follow
        D = W_e @ np.swapaxes(W_b, -1, -2)
        R_new = np.empty_like(R_src)
        for j, p in enumerate(bvh.parents):
            k = self.canonical.get(j)
            if k is not None and not bvh.is_end_site(j):
                R_new[:, j] = D[:, k] @ R_src[:, j]
            else:
                R_new[:, j] = R_loc[:, j] if p < 0 else R_new[:, p] @ R_loc[:, j]
        # the pelvis moves by the canonical root's change, in file units
        pelvis = self.of["pelvis"]
        shift = (np.asarray(edited.root, np.float64) - np.asarray(before.root, np.float64)) / scale
        mover = pelvis
        while mover >= 0 and not any(c.endswith("position") for c in bvh.channels[mover]):
            mover = bvh.parents[mover]
        if mover >= 0:
            p = bvh.parents[mover]
            Rp = np.broadcast_to(np.eye(3), shift.shape[:1] + (3, 3)) if p < 0 else R_new[:, p]
            t_loc[:, mover] += np.einsum("tji,tj->ti", Rp, shift)  # R_parent^T shift
        L_new = self._locals(R_new)
        _, P_new = world_transforms(bvh.parents, L_new, t_loc)

        # goals and held feet, reached on the rig's own limbs
        fps = edited.fps
        ease = max(int(round(EASE_SECONDS * fps)), 1)
        changed = ~keep
        goal_error: dict[str, float] = {}
        targets: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for g in trace.goals:
            if g.joint not in _LIMBS or g.joint not in self.of or not all(u in self.of for u in _LIMBS[g.joint]):
                continue
            j, e = JOINT_INDEX[g.joint], self.of[g.joint]
            frames = np.array(g.frames, int)
            move = P_src[:, e] + (P_e[:, j] - P_b[:, j]) / scale
            goal = move[frames]
            if g.kind == "fix":
                goal = np.broadcast_to(goal[:1], goal.shape)
            elif g.kind == "place" and g.target in self.of:
                k = JOINT_INDEX[g.target]
                goal = P_new[frames, self.of[g.target]] + (P_e[frames, j] - P_e[frames, k]) / scale
            weight, target = targets.get(g.joint, (np.zeros(len(move)), move.copy()))
            correction = np.zeros_like(move)
            correction[frames] = goal - move[frames]
            w = np.zeros(len(move))
            w[frames] = 1.0
            w, correction = _spread(w, correction, ease)
            targets[g.joint] = (np.maximum(weight, w * changed), np.where(w[:, None] > 0, move + correction, target))
        held = {}
        for side in ("left", "right"):
            name = f"{side}_ankle"
            if name not in self.of or name in targets or not all(u in self.of for u in _LIMBS[name]):
                continue
            j, e = JOINT_INDEX[name], self.of[name]
            still = changed & (np.linalg.norm(P_e[:, j] - P_b[:, j], axis=-1) < HELD_M)
            if still.any():
                w, _ = _spread(still.astype(float), np.zeros((len(still), 3)), ease)
                # held where it was; on the frames easing in and out, displaced as the canonical foot is
                targets[name] = (w * changed, P_src[:, e] + (P_e[:, j] - P_b[:, j]) / scale)
                held[name] = still
        for name, (weight, target) in targets.items():
            upper, middle = (self.of[u] for u in _LIMBS[name])
            hinge = _LIMBS[name][1]
            # a straight limb bends the way its canonical joint flexes (the rig's bones point the same way)
            flex = np.einsum("tij,j->ti", W_e[:, JOINT_INDEX[hinge]], np.asarray(JOINT_LIMITS[(hinge, "flex")].axis, np.float64))
            R_new, P_new = self._reach(R_new, t_loc, upper, middle, self.of[name], target, weight, -flex)
        for g in trace.goals:
            if g.joint in targets:
                frames = np.array(g.frames, int)
                t = targets[g.joint][1][frames]
                err = np.linalg.norm(P_new[frames, self.of[g.joint]] - t, axis=-1).max() * scale
                goal_error[g.joint] = max(goal_error.get(g.joint, 0.0), float(err))
        drift = 0.0
        for name, still in held.items():
            e = self.of[name]
            drift = max(drift, float(np.linalg.norm(P_new[still, e] - P_src[still, e], axis=-1).max() * scale))

        values = rows.values.copy()
        L_new = self._locals(R_new)
        col = 0
        for j, chans in enumerate(bvh.channels):
            rot_cols = [col + k for k, c in enumerate(chans) if c.endswith("rotation")]
            pos_cols = [(col + k, "XYZ".index(c[0])) for k, c in enumerate(chans) if c.endswith("position")]
            if rot_cols and j in self.canonical:
                order = "".join(c[0] for c in chans if c.endswith("rotation"))
                values[np.ix_(changed, rot_cols)] = _nearest_euler(L_new[changed, j], order, values[np.ix_(changed, rot_cols)])
            if j == mover:
                for c, axis in pos_cols:
                    values[changed, c] = t_loc[changed, j, axis]
            col += len(chans)
        report = RigReport(sum(not bvh.is_end_site(j) for j in range(len(bvh.names))),
                           sum(not bvh.is_end_site(j) for j in self.canonical), int(changed.sum()), goal_error, drift)
        return values, report

    def _locals(self, R_world: np.ndarray) -> np.ndarray:
        L = np.empty_like(R_world)
        for j, p in enumerate(self.parents):
            L[:, j] = R_world[:, j] if p < 0 else np.swapaxes(R_world[:, p], -1, -2) @ R_world[:, j]
        return L

    def _reach(self, R_world, t_loc, upper: int, middle: int, effector: int, target: np.ndarray, weight: np.ndarray,
               straight_axis: np.ndarray):
        """Turn the limb (`upper` and `middle` with everything below them, rigidly) so that
        `effector` reaches `target` on frames of weight 1 (eased where less): bend at the middle
        joint to the target's distance, then swing at the upper joint onto it."""
        frames = np.flatnonzero(weight > 0)
        if not len(frames):
            return R_world, world_transforms(self.parents, self._locals(R_world), t_loc)[1]
        R_world = R_world.copy()
        w = weight[frames]
        _, P = world_transforms(self.parents, self._locals(R_world[frames]), t_loc[frames])
        a, b, c, g = P[:, upper], P[:, middle], P[:, effector], target[frames]
        l1, l2 = np.linalg.norm(b - a, axis=-1), np.linalg.norm(c - b, axis=-1)
        d = np.clip(np.linalg.norm(g - a, axis=-1), np.abs(l1 - l2) + 1e-6, l1 + l2 - 1e-6)
        u, v = a - b, c - b
        n = np.cross(u, v)
        n_len = np.linalg.norm(n, axis=-1)
        bent = n_len > 1e-6 * np.maximum(l1 * l2, 1e-12)
        n = np.where(bent[:, None], n / np.maximum(n_len, 1e-12)[:, None], straight_axis[frames])
        theta = np.arccos(np.clip(np.sum(u * v, -1) / np.maximum(l1 * l2, 1e-12), -1, 1))
        wanted = np.arccos(np.clip((l1**2 + l2**2 - d**2) / np.maximum(2 * l1 * l2, 1e-12), -1, 1))
        bend = _axis_angle(n, (wanted - theta) * w * bent)
        for k in self.subtree(middle):
            R_world[frames, k] = bend @ R_world[frames, k]
        _, P = world_transforms(self.parents, self._locals(R_world[frames]), t_loc[frames])
        a, c = P[:, upper], P[:, effector]
        x, y = c - a, g - a
        axis = np.cross(x, y)
        s = np.linalg.norm(axis, axis=-1)
        angle = np.arctan2(s, np.sum(x * y, -1))
        swing = _axis_angle(axis / np.maximum(s, 1e-12)[:, None], angle * w * (s > 1e-12))
        for k in self.subtree(upper):
            R_world[frames, k] = swing @ R_world[frames, k]
        return R_world, world_transforms(self.parents, self._locals(R_world), t_loc)[1]


def _axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    K = np.zeros(axis.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -axis[..., 2], axis[..., 1], -axis[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = axis[..., 2], -axis[..., 1], axis[..., 0]
    s, c = np.sin(angle)[..., None, None], np.cos(angle)[..., None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def _spread(weight: np.ndarray, value: np.ndarray, frames: int) -> tuple[np.ndarray, np.ndarray]:
    """A weight of 1 on some frames, falling linearly to 0 over `frames` frames either side, and
    each frame's value taken from the nearest frame of weight 1."""
    on = np.flatnonzero(weight >= 1.0)
    if not len(on):
        return weight, value
    T = len(weight)
    idx = np.arange(T)
    nearest = on[np.clip(np.searchsorted(on, idx), 0, len(on) - 1)]
    before = on[np.clip(np.searchsorted(on, idx) - 1, 0, len(on) - 1)]
    nearest = np.where(np.abs(before - idx) < np.abs(nearest - idx), before, nearest)
    dist = np.abs(nearest - idx)
    w = np.clip(1.0 - dist / (frames + 1), 0.0, 1.0)
    return np.maximum(weight, w), value[nearest] * w[:, None]
