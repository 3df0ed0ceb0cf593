"""meojax for Blender: edit the active armature's action with words or an MEO program.

A panel in the 3D view's sidebar (N, tab "meojax"). "Edit" writes the armature's current action
to a temporary BVH, runs the `meojax edit` command on it as a subprocess, and brings the result
back onto the same armature as a new action ("motion_1: kick higher"), bone by bone by name; the
original action is left as it was. The armature's actions form a stack, motion_0 (the action it
started from) ... motion_N, listed in the panel: click one to make it the active action, and the
next edit starts from it.

This module runs inside Blender's own Python: it imports neither meojax nor JAX, only bpy and the
standard library. It needs the `meojax` command (found on PATH, or the path set in the add-on's
preferences, which `meojax blender install` writes).

How the motion travels. Blender's BVH exporter writes the armature's own space, which is z up for
every armature Blender's importer made (it applies the axis rotation to the bones), and meojax
reads BVH y up; so the add-on writes the BVH itself: the world-space motion of every bone, y up,
in the scene's units, at the scene's frame rate, every bone a joint (its head), named as the bone
(whitespace -> "_"). meojax writes its result on the same skeleton, and the add-on reads it back
and sets each bone's pose so that the bone turns in the world as the joint of the same name does
(and the root goes where the result's root goes): a world-space transfer that works whatever the
bones' rolls are. Bones the result does not have keep their own curves.
"""

bl_info = {
    "name": "meojax",
    "author": "meojax",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "3D Viewport > Sidebar (N) > meojax",
    "description": "Edit an armature's animation with words or an MEO program (runs the meojax command)",
    "category": "Animation",
}

import builtins
import contextlib
import math
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import warnings

import bpy
from bpy.props import CollectionProperty, EnumProperty, IntProperty, PointerProperty, StringProperty
from mathutils import Euler, Matrix, Quaternion, Vector

ADDON = __name__
TEMP_PREFIX = "meojax_blender_"
"""Temporary folders of a running edit start with this (in tempfile.gettempdir())."""

# Blender's world is z up; BVH (and meojax) y up: (x, y, z) -> (x, z, -y), as Blender's BVH
# importer's axis_forward='-Z', axis_up='Y' undone
TO_BVH = Matrix(((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), (0.0, -1.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)))
FROM_BVH = TO_BVH.transposed()
EULER_MODES = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
MAX_NAME_BYTES = 63
"""The longest ID name Blender keeps, in UTF-8 bytes."""


class MeojaxAddonError(Exception):
    """A problem to report to the user in one line."""


# ----------------------------------------------------------------------------------------------
# finding the meojax command


def preferences(context=None):
    addon = (context or bpy.context).preferences.addons.get(ADDON)
    return addon.preferences if addon is not None else None


def meojax_command(context=None) -> str:
    """The meojax executable: the add-on preference, else `meojax` on PATH, else the usual places."""
    prefs = preferences(context)
    given = (prefs.meojax_path.strip() if prefs is not None else "")
    if given:
        path = bpy.path.abspath(given)
        if not os.path.isfile(path):
            raise MeojaxAddonError(f"the meojax command set in the add-on's preferences is not there: {path}")
        return path
    found = shutil.which("meojax")
    if found:
        return found
    for candidate in (os.path.expanduser("~/.local/bin/meojax"), os.path.expanduser("~/.local/bin/meojax.exe")):
        if os.path.isfile(candidate):
            return candidate
    raise MeojaxAddonError("meojax not found: run `meojax blender install`, or set its path in Preferences > Add-ons > meojax")


# ----------------------------------------------------------------------------------------------
# Blender's BVH importer on Debian's Blender 3.4 (Python 3.11)


def _python_refuses_rU() -> bool:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            open(os.devnull, "rU").close()
    except ValueError:
        return True
    return False


@contextlib.contextmanager
def bvh_importer_fix():
    """Blender 3.4's BVH importer opens files in mode 'rU', which Python 3.11 refuses: while the
    block runs, `open` drops the 'U'. Does nothing where Python still accepts 'rU'."""
    if not _python_refuses_rU():
        yield
        return
    original = builtins.open

    def open_without_U(file, mode="r", *args, **kwargs):
        if isinstance(mode, str) and "U" in mode:
            mode = mode.replace("U", "") or "r"
        return original(file, mode, *args, **kwargs)

    builtins.open = open_without_U
    try:
        yield
    finally:
        builtins.open = original


def import_bvh(filepath: str, *, scale: float = 1.0, update_scene: bool = True):
    """Blender's BVH importer (y up, as meojax writes), working on Debian's Blender too; returns
    the new armature object."""
    with bvh_importer_fix():
        bpy.ops.import_anim.bvh(filepath=filepath, axis_forward="-Z", axis_up="Y", global_scale=scale,
                                frame_start=1, use_fps_scale=False, update_scene_fps=update_scene,
                                update_scene_duration=update_scene, rotate_mode="NATIVE")
    return bpy.context.view_layer.objects.active


# ----------------------------------------------------------------------------------------------
# actions: the legacy API (Blender < 4.4) and layered actions (4.4 and later)


def action_fcurves(action, obj=None) -> list:
    """The F-curves of `action` (for `obj`'s slot where actions are layered)."""
    if getattr(action, "is_action_layered", False) and hasattr(action, "layers"):
        slot = None
        if obj is not None and obj.animation_data is not None and obj.animation_data.action == action:
            slot = getattr(obj.animation_data, "action_slot", None)
        bags = [bag for layer in action.layers for strip in layer.strips for bag in getattr(strip, "channelbags", ())]
        if slot is not None:
            bags = [bag for bag in bags if getattr(bag, "slot", None) == slot] or bags
        return [fc for bag in bags for fc in bag.fcurves]
    if hasattr(action, "fcurves"):
        return list(action.fcurves)
    return []


def new_fcurve(action, obj, data_path: str, index: int, group: str):
    """A new F-curve on `action`, which is assigned to `obj`."""
    if not hasattr(action, "fcurve_ensure_for_datablock"):  # before 4.4
        return action.fcurves.new(data_path, index=index, action_group=group)
    # 4.4+: creates the layer, the strip and the slot, and assigns the slot; a group from 5.0 on
    if "group_name" in action.bl_rna.functions["fcurve_ensure_for_datablock"].parameters:
        return action.fcurve_ensure_for_datablock(obj, data_path, index=index, group_name=group)
    fc = action.fcurve_ensure_for_datablock(obj, data_path, index=index)
    if group:
        for layer in action.layers:
            for strip in layer.strips:
                for bag in getattr(strip, "channelbags", ()):
                    if any(c == fc for c in bag.fcurves):
                        fc.group = bag.groups.get(group) or bag.groups.new(group)
                        return fc
    return fc


def assign_action(obj, action) -> None:
    if obj.animation_data is None:
        obj.animation_data_create()
    obj.animation_data.action = action
    ad = obj.animation_data
    if action is not None and hasattr(ad, "action_slot") and getattr(ad, "action_slot", None) is None:
        slots = list(getattr(ad, "action_suitable_slots", ())) or list(getattr(action, "slots", ()))
        if slots:
            ad.action_slot = slots[0]


def action_frame_range(action) -> tuple[int, int]:
    start, end = action.frame_range
    return int(math.floor(start + 0.5)), int(math.floor(end + 0.5))


def keyframes_of(action, obj=None) -> dict:
    """{(data_path, index): [(frame, value), ...]} of an action, for comparing."""
    out = {}
    for fc in action_fcurves(action, obj):
        out[(fc.data_path, fc.array_index)] = [tuple(kp.co) for kp in fc.keyframe_points]
    return out


# ----------------------------------------------------------------------------------------------
# the armature as BVH: written here, y up, world space


def _bvh_names(bones) -> dict:
    """Bone name -> BVH joint name (whitespace -> '_', unique)."""
    names, used = {}, set()
    for bone in bones:
        base = "_".join(bone.name.split()) or "bone"
        name, k = base, 1
        while name in used:
            k += 1
            name = f"{base}_{k}"
        used.add(name)
        names[bone.name] = name
    return names


def _hierarchy(arm) -> list:
    """The armature's bones, parents before children, roots in the armature's order."""
    out = []

    def walk(bone):
        out.append(bone)
        for child in bone.children:
            walk(child)

    for bone in arm.bones:
        if bone.parent is None:
            walk(bone)
    return out


def _channels_order(pose_bone) -> str:
    return pose_bone.rotation_mode if pose_bone.rotation_mode in EULER_MODES else "ZXY"


def _fmt(x: float) -> str:
    s = f"{x:.6f}"
    return "0.000000" if s == "-0.000000" else s


def write_bvh(context, obj, filepath: str, frame_start: int, frame_end: int) -> dict:
    """Write `obj`'s evaluated motion over the frames to `filepath` as BVH, y up, in world
    space; returns what reading the result back needs (the bone <-> joint names, the object's
    world matrix used)."""
    scene = context.scene
    arm = obj.data
    bones = _hierarchy(arm)
    if not bones:
        raise MeojaxAddonError(f"{obj.name} has no bones")
    names = _bvh_names(bones)
    world = obj.matrix_world.copy()  # constant over the clip: object animation is carried along as it is
    to_bvh = TO_BVH @ world
    rest_head = {b.name: to_bvh @ b.head_local for b in bones}
    rest_rot = {b.name: (world @ b.matrix_local).to_quaternion() for b in bones}
    frames = list(range(frame_start, frame_end + 1))
    current = scene.frame_current
    sampled = []  # per frame: {bone: (bvh position, bvh global rotation quaternion)}
    try:
        for f in frames:
            scene.frame_set(f)
            pose = {}
            for b in bones:
                pb = obj.pose.bones[b.name]
                pos = to_bvh @ pb.head
                # the bone's turn from rest, in the world, then in BVH axes
                turn = (world @ pb.matrix).to_quaternion() @ rest_rot[b.name].inverted()
                pose[b.name] = (pos, (TO_BVH.to_quaternion() @ turn @ TO_BVH.to_quaternion().inverted()).normalized())
            sampled.append(pose)
    finally:
        scene.frame_set(current)

    # position channels: the roots, and any bone that leaves its rest offset
    size = max((rest_head[b.name] - rest_head[bones[0].name]).length for b in bones) or 1.0
    moving = set()
    for b in bones:
        if b.parent is None:
            moving.add(b.name)
            continue
        if b.use_connect:
            continue
        rest_offset = rest_head[b.name] - rest_head[b.parent.name]
        for pose in sampled:
            parent_pos, parent_rot = pose[b.parent.name]
            offset = parent_rot.inverted() @ (pose[b.name][0] - parent_pos)
            if (offset - rest_offset).length > 1e-4 * size:  # float32 pose matrices drift by ~1e-5
                moving.add(b.name)
                break

    lines = ["HIERARCHY"]
    roots = [b for b in bones if b.parent is None]
    dummy = None
    if len(roots) > 1:  # BVH has one root: a still one above the armature's roots
        dummy = "meojax_root"
        while dummy in names.values():
            dummy += "_"
        lines += [f"ROOT {dummy}", "{", "  OFFSET 0 0 0", "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]

    def joint(b, depth):
        pad = "  " * depth
        pb = obj.pose.bones[b.name]
        order = _channels_order(pb)
        head = rest_head[b.name] - (rest_head[b.parent.name] if b.parent else Vector())
        kind = "ROOT" if depth == 0 else "JOINT"
        lines.append(f"{pad}{kind} {names[b.name]}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET {_fmt(head.x)} {_fmt(head.y)} {_fmt(head.z)}")
        rot = " ".join(f"{axis}rotation" for axis in order)
        if b.name in moving:
            lines.append(f"{pad}  CHANNELS 6 Xposition Yposition Zposition {rot}")
        else:
            lines.append(f"{pad}  CHANNELS 3 {rot}")
        if b.children:
            for child in b.children:
                joint(child, depth + 1)
        else:
            tail = to_bvh @ b.tail_local - rest_head[b.name]
            lines.extend([f"{pad}  End Site", pad + "  {", f"{pad}    OFFSET {_fmt(tail.x)} {_fmt(tail.y)} {_fmt(tail.z)}", pad + "  }"])
        lines.append(pad + "}")

    for root in roots:
        joint(root, 1 if dummy else 0)
    if dummy:
        lines.append("}")
    fps = scene.render.fps / scene.render.fps_base
    lines += ["MOTION", f"Frames: {len(frames)}", f"Frame Time: {1.0 / fps:.9f}"]
    previous = {}
    for pose in sampled:
        row = ["0 0 0 0 0 0"] if dummy else []
        for b in bones:
            pos, rot = pose[b.name]
            if b.parent is not None:
                parent_pos, parent_rot = pose[b.parent.name]
                local = parent_rot.inverted() @ rot
                pos = parent_rot.inverted() @ (pos - parent_pos)
            else:
                local = rot
            order = _channels_order(obj.pose.bones[b.name])
            euler = local.to_matrix().to_euler(order[::-1], previous.get(b.name, Euler((0, 0, 0), order[::-1])))
            previous[b.name] = euler
            values = [pos.x, pos.y, pos.z] if b.name in moving else []
            values += [math.degrees(getattr(euler, axis.lower())) for axis in order]
            row.append(" ".join(_fmt(v) for v in values))
        lines.append(" ".join(row))
    with open(filepath, "w", encoding="utf-8", newline="\n") as fh:
        fh.write("\n".join(lines) + "\n")
    return {"names": names, "world": world, "frames": len(frames)}


# ----------------------------------------------------------------------------------------------
# the result, read back


def read_bvh(filepath: str) -> dict:
    """A BVH file: joints (name, parent index, offset, channels), the frame time and the frames'
    channel values."""
    with open(filepath, encoding="utf-8") as fh:
        tokens = fh.read().split()
    i = 0
    joints, stack = [], []

    def take():
        nonlocal i
        if i >= len(tokens):
            raise MeojaxAddonError(f"{os.path.basename(filepath)}: the BVH ends early")
        i += 1
        return tokens[i - 1]

    if take().upper() != "HIERARCHY":
        raise MeojaxAddonError(f"{os.path.basename(filepath)}: not a BVH file")
    while True:
        tok = take()
        up = tok.upper()
        if up in ("ROOT", "JOINT"):
            joints.append({"name": take(), "parent": stack[-1] if stack else -1, "offset": None, "channels": [], "end": None})
            if take() != "{":
                raise MeojaxAddonError(f"{os.path.basename(filepath)}: expected {{ after a joint's name")
            stack.append(len(joints) - 1)
        elif up == "END":
            take()  # Site
            take()  # {
            take()  # OFFSET
            end = Vector((float(take()), float(take()), float(take())))
            take()  # }
            joints[stack[-1]]["end"] = end
        elif up == "OFFSET":
            joints[stack[-1]]["offset"] = Vector((float(take()), float(take()), float(take())))
        elif up == "CHANNELS":
            joints[stack[-1]]["channels"] = [take() for _ in range(int(take()))]
        elif tok == "}":
            stack.pop()
        elif up == "MOTION":
            break
        else:
            raise MeojaxAddonError(f"{os.path.basename(filepath)}: unexpected {tok!r} in the hierarchy")
    take()  # Frames:
    count = int(take())
    take()  # Frame
    take()  # Time:
    frame_time = float(take())
    width = sum(len(j["channels"]) for j in joints)
    values = [float(t) for t in tokens[i:i + count * width]]
    if len(values) < count * width:
        raise MeojaxAddonError(f"{os.path.basename(filepath)}: fewer frames than the file declares")
    return {"joints": joints, "frame_time": frame_time, "frames": [values[k * width:(k + 1) * width] for k in range(count)]}


def bvh_world_poses(bvh: dict) -> list:
    """Per frame, per joint name: (turn from rest: a world-space quaternion in BVH axes, the
    joint's position), and the rest positions."""
    joints = bvh["joints"]
    rest = []
    for j in joints:
        offset = j["offset"] or Vector()
        rest.append(offset.copy() if j["parent"] < 0 else rest[j["parent"]] + offset)
    poses = []
    for values in bvh["frames"]:
        k = 0
        rots, positions, pose = [], [], {}
        for index, j in enumerate(joints):
            translation = (j["offset"] or Vector()).copy()
            rot = Quaternion()
            for channel in j["channels"]:
                value = values[k]
                k += 1
                axis, kind = channel[0].upper(), channel[1:].lower()
                if kind == "position":
                    translation["XYZ".index(axis)] = value
                elif kind == "rotation":
                    rot = rot @ Quaternion(Vector((axis == "X", axis == "Y", axis == "Z")), math.radians(value))
            if j["parent"] < 0:
                rots.append(rot)
                positions.append(translation)
            else:
                p = j["parent"]
                rots.append(rots[p] @ rot)
                positions.append(positions[p] + rots[p] @ translation)
            pose[j["name"]] = (rots[index], positions[index])
        poses.append(pose)
    return poses, {j["name"]: rest[n] for n, j in enumerate(joints)}


def _path(bone_name: str, prop: str) -> str:
    return f'pose.bones["{bpy.utils.escape_identifier(bone_name)}"].{prop}'


TRANSFORM_PROPS = ("location", "rotation_quaternion", "rotation_euler", "rotation_axis_angle", "scale")


def _basis_from_curves(pb, curves: dict, frame: float) -> Matrix:
    """A pose bone's local (basis) matrix at `frame` from the curves it has (its current values
    where it has none)."""

    def values(prop, current):
        out = list(current)
        for n in range(len(out)):
            fc = curves.get((_path(pb.name, prop), n))
            if fc is not None:
                out[n] = fc.evaluate(frame)
        return out

    loc = Vector(values("location", pb.location))
    if pb.rotation_mode == "QUATERNION":
        rot = Quaternion(values("rotation_quaternion", pb.rotation_quaternion)).normalized()
    elif pb.rotation_mode == "AXIS_ANGLE":
        angle, *axis = values("rotation_axis_angle", pb.rotation_axis_angle)
        rot = Quaternion(Vector(axis), angle)
    else:
        rot = Euler(values("rotation_euler", pb.rotation_euler), pb.rotation_mode).to_quaternion()
    scale = Vector(values("scale", pb.scale))
    return Matrix.Translation(loc) @ rot.to_matrix().to_4x4() @ Matrix.Diagonal(scale.to_4d())


def _copy_fcurve(src, action, obj):
    dst = new_fcurve(action, obj, src.data_path, src.array_index, src.group.name if src.group else "")
    n = len(src.keyframe_points)
    dst.keyframe_points.add(n)
    for attr in ("co", "handle_left", "handle_right"):
        buf = [0.0] * (2 * n)
        src.keyframe_points.foreach_get(attr, buf)
        dst.keyframe_points.foreach_set(attr, buf)
    for a, b in zip(src.keyframe_points, dst.keyframe_points):
        b.interpolation = a.interpolation
        b.handle_left_type = a.handle_left_type
        b.handle_right_type = a.handle_right_type
    dst.extrapolation = src.extrapolation
    dst.update()


def _key_curves(action, obj, group: str, data_path: str, columns: list, frames: list) -> None:
    for index, column in enumerate(columns):
        fc = new_fcurve(action, obj, data_path, index, group)
        fc.keyframe_points.add(len(frames))
        fc.keyframe_points.foreach_set("co", [x for f, v in zip(frames, column) for x in (f, v)])
        for kp in fc.keyframe_points:
            kp.interpolation = "LINEAR"
        fc.update()


def transfer(obj, source_action, result_path: str, exported: dict, name: str, frame_start: int):
    """A new action on `obj` named `name`: `source_action`, with each bone that the BVH at
    `result_path` has (by name) turning in the world as its joint does; returns (the action, the
    number of bones moved, the number of frames)."""
    bvh = read_bvh(result_path)
    poses, rest_bvh = bvh_world_poses(bvh)
    if not poses:
        raise MeojaxAddonError("meojax wrote no frames")
    names = exported["names"]  # bone -> BVH joint name
    world = exported["world"]
    world_inv = world.inverted()
    result_channels = {j["name"]: j["channels"] for j in bvh["joints"]}
    bones = _hierarchy(obj.data)
    matched = [b for b in bones if names.get(b.name) in rest_bvh]
    if not matched:
        raise MeojaxAddonError(f"the result has none of {obj.name}'s bone names (it has {', '.join(list(rest_bvh)[:4])} ...)")
    matched_names = {b.name for b in matched}
    source_curves = {(fc.data_path, fc.array_index): fc for fc in action_fcurves(source_action, obj)}

    action = bpy.data.actions.new(name)
    try:
        previous_action = obj.animation_data.action if obj.animation_data else None
        assign_action(obj, action)
        # what the result does not move stays as it was: other bones, custom properties, the object
        replaced = {_path(n, p) for n in matched_names for p in TRANSFORM_PROPS}
        for fc in [fc for fc in source_curves.values() if fc.data_path not in replaced]:
            _copy_fcurve(fc, action, obj)

        frames = [frame_start + k for k in range(len(poses))]
        q_bvh = FROM_BVH.to_quaternion()
        world_q = world.to_quaternion()
        keys = {b.name: {"loc": [], "rot": [], "scale": []} for b in matched}
        previous_rot = {}
        for f, pose in zip(frames, poses):
            pose_mats = {}
            for b in bones:
                pb = obj.pose.bones[b.name]
                parent_mat = pose_mats.get(b.parent.name) if b.parent else None
                if b.name not in matched_names:
                    basis = _basis_from_curves(pb, source_curves, f)
                    if b.parent:
                        pose_mats[b.name] = b.convert_local_to_pose(basis, b.matrix_local, parent_matrix=parent_mat, parent_matrix_local=b.parent.matrix_local)
                    else:
                        pose_mats[b.name] = b.convert_local_to_pose(basis, b.matrix_local)
                    continue
                joint = names[b.name]
                turn_bvh, pos_bvh = pose[joint]
                # the joint's turn from rest: BVH axes -> world -> the armature's space
                turn = world_q.inverted() @ q_bvh @ turn_bvh @ q_bvh.inverted() @ world_q
                rot3 = turn.to_matrix() @ b.matrix_local.to_3x3().normalized()
                # where its head goes: the result's joint (roots, joints with position channels),
                # else where its parent carries it
                if b.parent is None or "Xposition" in result_channels.get(joint, ()):
                    head = world_inv @ (FROM_BVH @ pos_bvh)
                else:
                    head = parent_mat @ (b.parent.matrix_local.inverted() @ b.head_local)
                target = Matrix.Translation(head) @ rot3.to_4x4()
                if b.parent:
                    basis = b.convert_local_to_pose(target, b.matrix_local, parent_matrix=parent_mat, parent_matrix_local=b.parent.matrix_local, invert=True)
                    pose_mats[b.name] = b.convert_local_to_pose(basis, b.matrix_local, parent_matrix=parent_mat, parent_matrix_local=b.parent.matrix_local)
                else:
                    basis = b.convert_local_to_pose(target, b.matrix_local, invert=True)
                    pose_mats[b.name] = b.convert_local_to_pose(basis, b.matrix_local)
                loc, rot, scale = basis.decompose()
                k = keys[b.name]
                k["loc"].append(loc)
                k["scale"].append(scale)
                mode = pb.rotation_mode
                if mode in EULER_MODES:
                    e = rot.to_euler(mode, previous_rot[b.name]) if b.name in previous_rot else rot.to_euler(mode)
                    previous_rot[b.name] = e
                    k["rot"].append(tuple(e))
                else:
                    if b.name in previous_rot and rot.dot(previous_rot[b.name]) < 0:
                        rot.negate()
                    previous_rot[b.name] = rot
                    if mode == "AXIS_ANGLE":
                        axis, angle = rot.to_axis_angle()
                        k["rot"].append((angle, *axis))
                    else:
                        k["rot"].append(tuple(rot))
        for b in matched:
            pb = obj.pose.bones[b.name]
            k = keys[b.name]
            if not b.use_connect:
                _key_curves(action, obj, b.name, _path(b.name, "location"), [list(c) for c in zip(*k["loc"])], frames)
            prop = {"QUATERNION": "rotation_quaternion", "AXIS_ANGLE": "rotation_axis_angle"}.get(pb.rotation_mode, "rotation_euler")
            _key_curves(action, obj, b.name, _path(b.name, prop), [list(c) for c in zip(*k["rot"])], frames)
            if any((_path(b.name, "scale"), n) in source_curves for n in range(3)):
                _key_curves(action, obj, b.name, _path(b.name, "scale"), [list(c) for c in zip(*k["scale"])], frames)
    except BaseException:
        assign_action(obj, previous_action)
        bpy.data.actions.remove(action)
        raise
    action.use_fake_user = True
    return action, len(matched), len(frames)


# ----------------------------------------------------------------------------------------------
# the stack of motions on an armature


def stack_index(obj, action) -> int:
    for n, item in enumerate(obj.meojax_motions):
        if item.action == action:
            return n
    return -1


def action_name(index: int, label: str) -> str:
    name = f"motion_{index}: {' '.join(label.split())}"
    if len(name.encode("utf-8")) > MAX_NAME_BYTES:
        while len((name + "...").encode("utf-8")) > MAX_NAME_BYTES:
            name = name[:-1]
        name = name.rstrip() + "..."
    return name


# ----------------------------------------------------------------------------------------------
# an edit: export, run meojax, bring the result back


class Job:
    """One `meojax edit` run for one armature."""

    def __init__(self, context, obj, settings):
        self.obj_name = obj.name
        action = obj.animation_data.action if obj.animation_data else None
        if action is None:
            raise MeojaxAddonError(f"{obj.name} has no action to edit")
        if obj.mode == "EDIT":
            raise MeojaxAddonError(f"{obj.name} is in Edit Mode: leave it (Tab) to edit its motion")
        self.source_name = action.name
        program = bpy.path.abspath(settings.program).strip() if settings.program.strip() else ""
        instruction = " ".join(settings.instruction.split())
        if program:
            if not os.path.isfile(program):
                raise MeojaxAddonError(f"no such program file: {program}")
            self.label = os.path.splitext(os.path.basename(program))[0]
        elif instruction:
            self.label = instruction
        else:
            raise MeojaxAddonError("say what to change (the instruction), or choose a .meo program")
        exe = meojax_command(context)
        self.frame_start, frame_end = action_frame_range(action)
        self.tmp = tempfile.mkdtemp(prefix=TEMP_PREFIX)
        try:
            self.source_bvh = os.path.join(self.tmp, "source.bvh")
            self.result_bvh = os.path.join(self.tmp, "result.bvh")
            self.exported = write_bvh(context, obj, self.source_bvh, self.frame_start, frame_end)
            cmd = [exe, "edit", self.source_bvh]
            if program:
                cmd += ["-p", program]
                with open(program, encoding="utf-8", errors="replace") as fh:
                    self.program_text = fh.read()
            else:
                cmd += ["--say", instruction, "--llm", settings.llm]
                if settings.context.strip():
                    cmd += ["--context", " ".join(settings.context.split())]
                self.program_text = ""
            cmd += ["--infill", settings.infill, "-o", self.result_bvh]
            self.cmd = cmd
        except BaseException:
            self.cleanup()
            raise
        self.proc = None
        self.out_lines, self.err_lines = [], []
        self.threads = []

    def start(self) -> None:
        flags = getattr(subprocess, "CREATE_NO_WINDOW", 0) if sys.platform == "win32" else 0
        # meojax runs in its own Python: none of Blender's Python settings
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONHOME", "PYTHONPATH")}
        try:
            self.proc = subprocess.Popen(self.cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                         text=True, encoding="utf-8", errors="replace", creationflags=flags, env=env)
        except OSError as e:
            self.cleanup()
            raise MeojaxAddonError(f"cannot run {self.cmd[0]}: {e.strerror or e}") from None
        for stream, lines in ((self.proc.stdout, self.out_lines), (self.proc.stderr, self.err_lines)):
            t = threading.Thread(target=self._read, args=(stream, lines), daemon=True)
            t.start()
            self.threads.append(t)

    @staticmethod
    def _read(stream, lines) -> None:
        for line in stream:
            lines.append(line.rstrip("\n"))

    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def progress(self) -> str:
        said = [line for line in list(self.err_lines) if line.strip()]
        return said[-1].replace(self.tmp + os.sep, "") if said else "starting meojax ..."

    def wait(self) -> int:
        rc = self.proc.wait()
        for t in self.threads:
            t.join(timeout=5)
        return rc

    def cancel(self) -> None:
        if self.running():
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.cleanup()

    def error(self) -> str:
        lines = [line.strip() for line in self.err_lines if line.strip()]
        errors = [line for line in lines if line.startswith("meojax: error:")]
        if errors:
            return "\n".join(errors)
        return lines[-1] if lines else f"meojax exited with status {self.proc.returncode}"

    def finish(self, context):
        """Bring the result onto the armature; returns (info message, new action)."""
        try:
            rc = self.wait()
            if rc != 0 or not os.path.isfile(self.result_bvh):
                raise MeojaxAddonError(self.error())
            obj = bpy.data.objects.get(self.obj_name)
            if obj is None or obj.type != "ARMATURE":
                raise MeojaxAddonError(f"the armature {self.obj_name} is gone")
            source = bpy.data.actions.get(self.source_name)
            if source is None:
                raise MeojaxAddonError(f"the action {self.source_name} is gone")
            if not self.program_text:
                self.program_text = "\n".join(line for line in self.out_lines if not line.startswith("wrote "))
            stack = obj.meojax_motions
            if source is not None and stack_index(obj, source) < 0:
                item = stack.add()
                item.action = source
                item.label = source.name
            name = action_name(len(stack), self.label)
            action, moved, frames = transfer(obj, source, self.result_bvh, self.exported, name, self.frame_start)
            item = stack.add()
            item.action = action
            item.label = self.label
            item.program = self.program_text
            done = [line for line in self.out_lines if line.startswith("wrote ")]
            keyframes = done[-1].split("; ", 1)[1] if done and "; " in done[-1] else ""
            return f"{action.name}: {frames} frames, {moved} bones" + (f"; {keyframes}" if keyframes else ""), action
        finally:
            self.cleanup()

    def cleanup(self) -> None:
        shutil.rmtree(self.tmp, ignore_errors=True)


_running: dict = {}
"""Armature name -> the Job running for it (one at a time each)."""


def _redraw(context) -> None:
    wm = context.window_manager
    for window in getattr(wm, "windows", ()):
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                area.tag_redraw()


def _status(context, text) -> None:
    workspace = getattr(context, "workspace", None)
    if workspace is not None and hasattr(workspace, "status_text_set"):
        workspace.status_text_set(text)


def _edit_target(context):
    obj = context.active_object
    if obj is None or obj.type != "ARMATURE":
        return None
    return obj


# ----------------------------------------------------------------------------------------------
# Blender's side: properties, operators, the panel


class MeojaxSettings(bpy.types.PropertyGroup):
    instruction: StringProperty(name="Instruction", description="What should change, in words (e.g. kick higher)")
    program: StringProperty(name="Program", subtype="FILE_PATH",
                            description="A .meo program to apply; when set it is used instead of the instruction")
    context: StringProperty(name="Context", description="What the clip shows (e.g. a person kicks with the right leg), for the translator")
    infill: EnumProperty(name="Infill", items=(("spline", "Spline", "the clip's own motion, displaced through the edit (meojax's default)"),
                                               ("diffusion", "Diffusion", "meojax's learned in-betweener")), default="spline")
    llm: EnumProperty(name="Translator", items=(("offline", "Offline", "meojax's offline translator: no network"),
                                                ("anthropic", "Anthropic", "the Anthropic API (ANTHROPIC_API_KEY in Blender's environment)")),
                      default="offline")


class MeojaxMotion(bpy.types.PropertyGroup):
    action: PointerProperty(type=bpy.types.Action)
    label: StringProperty()
    program: StringProperty()


class MeojaxPreferences(bpy.types.AddonPreferences):
    bl_idname = ADDON

    meojax_path: StringProperty(name="meojax command", subtype="FILE_PATH",
                                description="The meojax executable (empty: `meojax` on PATH)")

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "meojax_path")
        try:
            layout.label(text=f"Runs: {meojax_command(context)}")
        except MeojaxAddonError as e:
            layout.label(text=str(e), icon="ERROR")


class MEOJAX_OT_edit(bpy.types.Operator):
    """Edit the active armature's action with meojax: the result becomes a new action"""

    bl_idname = "meojax.edit"
    bl_label = "Edit"
    bl_options = {"REGISTER", "UNDO"}

    _timer = None
    _job = None

    @classmethod
    def poll(cls, context):
        obj = _edit_target(context)
        return obj is not None and obj.animation_data is not None and obj.animation_data.action is not None and obj.name not in _running

    def _prepare(self, context):
        obj = _edit_target(context)
        try:
            return Job(context, obj, context.scene.meojax)
        except MeojaxAddonError as e:
            self.report({"ERROR"}, str(e))
            return None

    def _done(self, context, job):
        _running.pop(job.obj_name, None)
        try:
            message, _ = job.finish(context)
        except MeojaxAddonError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, message)
        return {"FINISHED"}

    def _started(self, context):
        """The edit's job, its meojax running; None (reported) if it could not start."""
        job = self._prepare(context)
        if job is None:
            return None
        try:
            job.start()
        except MeojaxAddonError as e:
            self.report({"ERROR"}, str(e))
            return None
        return job

    def execute(self, context):  # from a script, or without a window: waits for meojax
        job = self._started(context)
        return {"CANCELLED"} if job is None else self._done(context, job)

    def invoke(self, context, event):  # from the panel: runs in the background, Esc cancels
        if context.window is None:
            return self.execute(context)
        job = self._started(context)
        if job is None:
            return {"CANCELLED"}
        self._job = job
        _running[job.obj_name] = job
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.25, window=context.window)
        wm.modal_handler_add(self)
        _status(context, f"meojax: {job.progress()} (Esc cancels)")
        _redraw(context)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        try:
            return self._modal(context, event)
        except Exception:  # a bug: stop meojax, clean up, and let Blender show the traceback
            self._stop(context)
            self._job.cancel()
            _running.pop(self._job.obj_name, None)
            raise

    def _modal(self, context, event):
        job = self._job
        if event.type == "ESC" and event.value == "PRESS":
            self._stop(context)
            job.cancel()
            _running.pop(job.obj_name, None)
            self.report({"WARNING"}, "meojax: edit cancelled")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        if job.running():
            _status(context, f"meojax: {job.progress()} (Esc cancels)")
            _redraw(context)
            return {"PASS_THROUGH"}
        self._stop(context)
        return self._done(context, job)

    def _stop(self, context):
        if self._timer is not None:
            context.window_manager.event_timer_remove(self._timer)
            self._timer = None
        _status(context, None)
        _redraw(context)

    def cancel(self, context):  # Blender closing the window or the file while it runs
        if self._job is not None:
            self._job.cancel()
            _running.pop(self._job.obj_name, None)
        self._stop(context)


class MEOJAX_OT_use_motion(bpy.types.Operator):
    """Make this motion the armature's active action (the next edit starts from it)"""

    bl_idname = "meojax.use_motion"
    bl_label = "Use motion"
    bl_options = {"REGISTER", "UNDO"}

    index: IntProperty(default=0, min=0)

    @classmethod
    def poll(cls, context):
        return _edit_target(context) is not None

    def execute(self, context):
        obj = _edit_target(context)
        stack = obj.meojax_motions
        if self.index >= len(stack) or stack[self.index].action is None:
            self.report({"ERROR"}, f"no motion_{self.index} on {obj.name}")
            return {"CANCELLED"}
        assign_action(obj, stack[self.index].action)
        return {"FINISHED"}


class MEOJAX_OT_import_bvh(bpy.types.Operator):
    """Import a BVH onto a new armature with Blender's importer (y up; works on Debian's Blender 3.4 too)"""

    bl_idname = "meojax.import_bvh"
    bl_label = "Import BVH"
    bl_options = {"REGISTER", "UNDO"}

    filepath: StringProperty(subtype="FILE_PATH")
    filter_glob: StringProperty(default="*.bvh", options={"HIDDEN"})

    def invoke(self, context, event):
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        try:
            import_bvh(self.filepath)
        except (OSError, RuntimeError, ValueError) as e:
            self.report({"ERROR"}, f"{os.path.basename(self.filepath)}: {e}")
            return {"CANCELLED"}
        return {"FINISHED"}


class VIEW3D_PT_meojax(bpy.types.Panel):
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "meojax"
    bl_label = "meojax"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.meojax
        obj = _edit_target(context)
        if obj is None:
            layout.label(text="Select an armature", icon="INFO")
            layout.operator("meojax.import_bvh", icon="IMPORT")
            return
        layout.label(text=obj.name, icon="ARMATURE_DATA")
        col = layout.column(align=True)
        col.label(text="Instruction")
        col.prop(settings, "instruction", text="")
        col = layout.column(align=True)
        col.label(text="Program (.meo)")
        col.prop(settings, "program", text="")
        col = layout.column(align=True)
        col.label(text="Context: what the clip shows")
        col.prop(settings, "context", text="")
        split = layout.split(factor=0.3)
        split.label(text="Infill")
        split.row().prop(settings, "infill", expand=True)
        split = layout.split(factor=0.3)
        split.active = not settings.program.strip()
        split.label(text="Words")
        split.row().prop(settings, "llm", expand=True)
        job = _running.get(obj.name)
        if job is not None:
            box = layout.box()
            box.label(text=f"meojax: {job.progress()}", icon="SORTTIME")
            box.label(text="Esc cancels")
        else:
            row = layout.row()
            row.scale_y = 1.4
            row.operator("meojax.edit", icon="PLAY")
        stack = obj.meojax_motions
        current = obj.animation_data.action if obj.animation_data else None
        if stack:
            layout.label(text="Motions")
            col = layout.column(align=True)
            for n, item in enumerate(stack):
                if item.action is None:
                    col.label(text=f"motion_{n}: (deleted)")
                    continue
                text = f"motion_{n}: {item.label}" if n else f"motion_0: {item.action.name}"
                op = col.operator("meojax.use_motion", text=text, depress=(item.action == current),
                                  icon="ACTION" if item.action == current else "BLANK1")
                op.index = n
            active = next((item for item in stack if item.action == current), None)
            statements = [line.split("#", 1)[0].strip() for line in (active.program if active else "").splitlines()]
            statements = [line for line in statements if line]
            if statements:  # the program that made the active motion, without its comments
                box = layout.box()
                col = box.column(align=True)
                for line in statements[:12]:
                    col.label(text=line)
        elif current is not None:
            layout.label(text=f"motion_0: {current.name}", icon="ACTION")


classes = (MeojaxSettings, MeojaxMotion, MeojaxPreferences, MEOJAX_OT_edit, MEOJAX_OT_use_motion,
           MEOJAX_OT_import_bvh, VIEW3D_PT_meojax)


@bpy.app.handlers.persistent
def _cancel_on_load(*_args):
    """Opening another file: stop the edits still running (their armatures are going away)."""
    for job in list(_running.values()):
        job.cancel()
    _running.clear()


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.app.handlers.load_pre.append(_cancel_on_load)
    bpy.types.Scene.meojax = PointerProperty(type=MeojaxSettings)
    bpy.types.Object.meojax_motions = CollectionProperty(type=MeojaxMotion)


def unregister():
    _cancel_on_load()
    if _cancel_on_load in bpy.app.handlers.load_pre:
        bpy.app.handlers.load_pre.remove(_cancel_on_load)
    del bpy.types.Object.meojax_motions
    del bpy.types.Scene.meojax
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
