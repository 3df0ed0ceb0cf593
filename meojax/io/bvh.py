"""BVH text in and out, at the level of the file: a hierarchy of joints with channels, and frames.

`read_bvh` gives a `BVHData` on the file's own skeleton; `bvh_world_transforms` runs its forward
kinematics (float64 NumPy); retargeting to the canonical skeleton lives in `retarget.py`.
Conventions: rotation channels compose intrinsically in the order written (``Zrotation Xrotation
Yrotation`` is R = Rz Rx Ry, degrees); position channels replace the joint's OFFSET.
"""

from __future__ import annotations

import dataclasses
import io
from pathlib import Path

import numpy as np

from ..errors import MotionFormatError, shown
from ..limits import MAX_FILE_NUMBER, MAX_FPS, MAX_FRAMES, MIN_FPS

_CHANNELS = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")


@dataclasses.dataclass(frozen=True)
class BVHData:
    """A BVH file as written: joints in file order, parents before children."""

    names: tuple[str, ...]
    """Joint names; an End Site is named ``"<parent>/End Site"``."""
    parents: tuple[int, ...]
    """Index of each joint's parent, -1 for the root."""
    offsets: np.ndarray
    """(joints, 3) rest offsets from the parent, in file units."""
    channels: tuple[tuple[str, ...], ...]
    """Channel names of each joint (End Sites have none)."""
    frame_time: float
    """Seconds per frame."""
    frames: np.ndarray
    """(num_frames, num_channels) the motion block, in file units and degrees."""

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    @property
    def num_frames(self) -> int:
        return self.frames.shape[0]

    def is_end_site(self, j: int) -> bool:
        return self.names[j].endswith("/End Site")


def read_bvh(path: str | Path, text: str | None = None) -> BVHData:
    """Parse a BVH file (or its `text`, with `path` naming it in errors)."""
    if text is None:
        try:
            text = Path(path).read_text(errors="replace")
        except OSError as e:
            raise MotionFormatError(path, f"cannot read the file ({e.strerror})") from None
    head, sep, motion = text.partition("MOTION")
    if not sep:
        raise MotionFormatError(path, "no MOTION section: the file is truncated or not a BVH file")
    tokens = head.split()
    if not tokens or tokens[0] != "HIERARCHY":
        raise MotionFormatError(path, "a BVH file must start with HIERARCHY")

    names: list[str] = []
    parents: list[int] = []
    offsets: list[tuple[float, float, float]] = []
    channels: list[tuple[str, ...]] = []
    stack: list[int] = []
    pending: int | None = None  # joint declared, waiting for its '{'
    i = 1

    def need(n: int, what: str):
        if i + n > len(tokens):
            raise MotionFormatError(path, f"the hierarchy ends inside {what}: the file is truncated")

    def number(tok: str, what: str) -> float:
        try:
            v = float(tok)
        except ValueError:
            raise MotionFormatError(path, f"expected a number in {what}, found {shown(tok)!r}") from None
        if not abs(v) <= MAX_FILE_NUMBER:
            raise MotionFormatError(path, f"{what} has the value {shown(tok)!r}; a BVH holds numbers up to {MAX_FILE_NUMBER:g}")
        return v

    while i < len(tokens):
        tok = tokens[i]
        if tok in ("ROOT", "JOINT"):
            need(2, tok)
            if (tok == "ROOT") != (not stack) :
                raise MotionFormatError(path, f"{tok} {shown(tokens[i + 1])} is at the wrong level (one ROOT, JOINTs inside it)")
            names.append(tokens[i + 1])
            parents.append(stack[-1] if stack else -1)
            offsets.append((0.0, 0.0, 0.0))
            channels.append(())
            pending = len(names) - 1
            i += 2
        elif tok == "End":
            need(2, "an End Site")
            if not stack:
                raise MotionFormatError(path, "End Site outside any joint")
            names.append(f"{names[stack[-1]]}/End Site")
            parents.append(stack[-1])
            offsets.append((0.0, 0.0, 0.0))
            channels.append(())
            pending = len(names) - 1
            i += 2
        elif tok == "{":
            if pending is None:
                raise MotionFormatError(path, "unexpected '{' in the hierarchy")
            stack.append(pending)
            pending = None
            i += 1
        elif tok == "}":
            if not stack:
                raise MotionFormatError(path, "unbalanced '}' in the hierarchy")
            stack.pop()
            i += 1
        elif tok == "OFFSET":
            need(4, "an OFFSET")
            if not stack:
                raise MotionFormatError(path, "OFFSET outside any joint")
            what = f"the OFFSET of {shown(names[stack[-1]])}"
            offsets[stack[-1]] = tuple(number(t, what) for t in tokens[i + 1 : i + 4])
            i += 4
        elif tok == "CHANNELS":
            need(2, "a CHANNELS line")
            j = stack[-1] if stack else None
            if j is None:
                raise MotionFormatError(path, "CHANNELS outside any joint")
            try:
                n = int(tokens[i + 1])
            except ValueError:
                raise MotionFormatError(path, f"CHANNELS of {shown(names[j])} must give a count, found {shown(tokens[i + 1])!r}") from None
            need(2 + n, f"the CHANNELS of {shown(names[j])}")
            chans = tuple(tokens[i + 2 : i + 2 + n])
            for c in chans:
                if c not in _CHANNELS:
                    raise MotionFormatError(path, f"unknown channel {shown(c)!r} on joint {shown(names[j])} (known: {', '.join(_CHANNELS)})")
            if len(set(chans)) != len(chans):
                raise MotionFormatError(path, f"joint {shown(names[j])} repeats a channel")
            channels[j] = chans
            i += 2 + n
        else:
            raise MotionFormatError(path, f"unexpected {shown(tok)!r} in the hierarchy")
    if stack:
        raise MotionFormatError(path, "the hierarchy is not closed (missing '}')")
    if not names:
        raise MotionFormatError(path, "the hierarchy has no joints")

    num_channels = sum(len(c) for c in channels)
    lines = motion.splitlines()
    meta: dict[str, str] = {}
    k = 0
    while k < len(lines) and len(meta) < 2:
        line = lines[k].strip()
        k += 1
        if not line:
            continue
        key, _, value = line.partition(":")
        meta[key.strip().lower()] = value.strip()
    try:
        declared = int(meta["frames"])
        frame_time = float(meta["frame time"])
    except (KeyError, ValueError):
        raise MotionFormatError(path, "the MOTION section needs 'Frames: N' and 'Frame Time: T' lines") from None
    if declared <= 0:
        raise MotionFormatError(path, "the motion has zero frames")
    if declared > MAX_FRAMES:
        raise MotionFormatError(path, f"the file declares {declared} frames; meojax reads motions of up to {MAX_FRAMES} frames")
    if not 1 / MAX_FPS <= frame_time <= 1 / MIN_FPS:
        raise MotionFormatError(path, f"Frame Time must be {1 / MAX_FPS:g} to {1 / MIN_FPS:g} seconds "
                                      f"({MIN_FPS:g} to {MAX_FPS:g} fps), found {meta['frame time'][:40]!r}")
    if not num_channels:
        raise MotionFormatError(path, "the hierarchy has no CHANNELS: the file moves nothing")
    body = "\n".join(lines[k:])
    try:
        values = np.loadtxt(io.StringIO(body), dtype=np.float64, ndmin=2)
    except ValueError:
        rows = (line.split() for line in body.splitlines() if line.strip())
        for frame, row in enumerate(rows):
            if len(row) != num_channels:
                raise MotionFormatError(path, f"frame {frame} holds {len(row)} values where the hierarchy's {num_channels} channels "
                                              "need one each: the file is truncated or damaged") from None
        raise MotionFormatError(path, "the frame data holds something that is not a number") from None
    if values.shape[0] < declared:
        raise MotionFormatError(path, f"the file declares {declared} frames but holds {values.shape[0]}: it is truncated")
    if values.shape[1] != num_channels:
        raise MotionFormatError(path, f"each frame must hold {num_channels} values (the channels of the hierarchy), found {values.shape[1]}")
    values = values[:declared]
    if not (np.abs(values) <= MAX_FILE_NUMBER).all():  # also NaN
        bad = int(np.argwhere(~(np.abs(values) <= MAX_FILE_NUMBER))[0, 0])
        raise MotionFormatError(path, f"frame {bad} holds NaN, infinite or huge values (more than {MAX_FILE_NUMBER:g})")
    return BVHData(tuple(names), tuple(parents), np.asarray(offsets, np.float64), tuple(channels), frame_time, values)


def _elementary(axis: str, angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros(angle.shape + (3, 3))
    a, b = {"X": (1, 2), "Y": (2, 0), "Z": (0, 1)}[axis]
    k = 3 - a - b
    R[..., k, k] = 1
    R[..., a, a] = c
    R[..., b, b] = c
    R[..., a, b] = -s
    R[..., b, a] = s
    return R


def bvh_local_transforms(bvh: BVHData) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame local rotation matrices (T, J, 3, 3) and translations (T, J, 3) of every joint."""
    T, J = bvh.num_frames, len(bvh.names)
    R = np.broadcast_to(np.eye(3), (T, J, 3, 3)).copy()
    t = np.broadcast_to(bvh.offsets, (T, J, 3)).copy()
    col = 0
    for j, chans in enumerate(bvh.channels):
        for c in chans:
            v = bvh.frames[:, col]
            if c.endswith("position"):
                t[:, j, "XYZ".index(c[0])] = v
            else:
                R[:, j] = R[:, j] @ _elementary(c[0], np.deg2rad(v))
            col += 1
    return R, t


def bvh_world_transforms(bvh: BVHData) -> tuple[np.ndarray, np.ndarray]:
    """World rotations (T, J, 3, 3) and positions (T, J, 3) in file units (float64 reference FK)."""
    return world_transforms(bvh.parents, *bvh_local_transforms(bvh))


def world_transforms(parents, R_local: np.ndarray, t_local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World rotations (T, J, 3, 3) and positions (T, J, 3) of a tree (parents before children)
    from its local rotations (T, J, 3, 3) and translations (T, J, 3)."""
    R_world = np.empty_like(R_local)
    p_world = np.empty_like(t_local)
    for j, p in enumerate(parents):
        if p < 0:
            R_world[:, j], p_world[:, j] = R_local[:, j], t_local[:, j]
        else:
            R_world[:, j] = R_world[:, p] @ R_local[:, j]
            p_world[:, j] = p_world[:, p] + np.einsum("tij,tj->ti", R_world[:, p], t_local[:, j])
    return R_world, p_world


def matrix_to_euler_np(R: np.ndarray, order: str) -> np.ndarray:
    """Angles (radians) a, b, c with R = R_order[0](a) R_order[1](b) R_order[2](c), float64."""
    i, j, k = ("XYZ".index(c) for c in order.upper())
    sign = 1.0 if (j - i) % 3 == 1 else -1.0
    b = np.arcsin(np.clip(sign * R[..., i, k], -1.0, 1.0))
    a = np.arctan2(-sign * R[..., j, k], R[..., k, k])
    c = np.arctan2(-sign * R[..., i, j], R[..., i, i])
    lock = np.abs(R[..., i, k]) > 1 - 1e-12
    a = np.where(lock, np.arctan2(sign * R[..., k, j], R[..., j, j]), a)
    c = np.where(lock, 0.0, c)
    return np.stack([a, b, c], -1)


def write_bvh(path: str | Path, names, parents, offsets, root_positions, local_rotations, fps: float,
              order: str = "ZXY", end_sites: dict[int, np.ndarray] | None = None) -> None:
    """Write a BVH: the root with 6 channels, every other joint with 3 rotation channels.

    local_rotations: (T, J, 3, 3); root_positions: (T, 3); offsets (J, 3), in the units to write.
    end_sites: joint index -> End Site offset for leaves. The file appears whole or not at all.
    """
    end_sites = end_sites or {}
    children = {j: [c for c, p in enumerate(parents) if p == j] for j in range(len(names))}
    rot_names = " ".join(f"{a}rotation" for a in order.upper())
    out: list[str] = ["HIERARCHY"]

    def emit(j: int, depth: int):
        pad = "  " * depth
        out.append(f"{pad}{'ROOT' if parents[j] < 0 else 'JOINT'} {names[j]}")
        out.append(f"{pad}{{")
        out.append(f"{pad}  OFFSET {offsets[j][0]:.9g} {offsets[j][1]:.9g} {offsets[j][2]:.9g}")
        if parents[j] < 0:
            out.append(f"{pad}  CHANNELS 6 Xposition Yposition Zposition {rot_names}")
        else:
            out.append(f"{pad}  CHANNELS 3 {rot_names}")
        for c in children[j]:
            emit(c, depth + 1)
        if not children[j]:
            e = end_sites.get(j, np.zeros(3))
            out.append(f"{pad}  End Site")
            out.append(f"{pad}  {{")
            out.append(f"{pad}    OFFSET {e[0]:.9g} {e[1]:.9g} {e[2]:.9g}")
            out.append(f"{pad}  }}")
        out.append(f"{pad}}}")

    emit(0, 0)
    # channel columns follow the order in which joints were written (depth first)
    written = [ln.split()[1] for ln in out if ln.lstrip().startswith(("ROOT ", "JOINT "))]
    index = [names.index(n) for n in written]
    angles = np.rad2deg(matrix_to_euler_np(np.asarray(local_rotations, np.float64), order))
    cols = [np.asarray(root_positions, np.float64)] + [angles[:, j] for j in index]
    frames = np.concatenate(cols, axis=1)
    out.append("MOTION")
    out.append(f"Frames: {frames.shape[0]}")
    out.append(f"Frame Time: {1.0 / fps:.9g}")
    buf = io.StringIO()
    np.savetxt(buf, frames, fmt="%.9g")
    atomic_write_text(path, "\n".join(out) + "\n" + buf.getvalue())


def atomic_write_text(path: str | Path, text: str) -> None:
    from .atomic import atomic_write_bytes

    atomic_write_bytes(path, text.encode())
