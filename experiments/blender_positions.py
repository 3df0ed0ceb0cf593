"""Run inside Blender: import a BVH with Blender's own importer and write the world position of
every bone's head (= every BVH joint) on every frame, in the BVH's axes (y up), as JSON.

    blender -b --python-exit-code 1 -P experiments/blender_positions.py -- IN.bvh OUT.json

`tests/test_blender.py` uses it to check that meojax's BVH output opens in Blender with the joints
where `mj.joint_positions` says.
"""

import builtins
import json
import sys

import bpy

_open = builtins.open


def _open_without_rU(file, mode="r", *args, **kwargs):
    # Blender's BVH importer opens files in mode 'rU', which Python 3.11 no longer accepts
    return _open(file, mode.replace("U", ""), *args, **kwargs)


def main() -> None:
    src, out = sys.argv[sys.argv.index("--") + 1:][:2]
    builtins.open = _open_without_rU
    try:
        bpy.ops.import_anim.bvh(filepath=src, axis_forward="-Z", axis_up="Y", global_scale=1.0,
                                frame_start=1, use_fps_scale=False, rotate_mode="NATIVE")
    finally:
        builtins.open = _open
    arm = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
    scene = bpy.context.scene
    start, end = int(arm.animation_data.action.frame_range[0]), int(arm.animation_data.action.frame_range[1])
    frames = []
    for f in range(start, end + 1):
        scene.frame_set(f)
        joints = {}
        for bone in arm.pose.bones:
            x, y, z = arm.matrix_world @ bone.head
            joints[bone.name] = [x, z, -y]  # Blender is z up; back to the BVH's y up
        frames.append(joints)
    with _open(out, "w") as fh:
        json.dump(frames, fh)


main()
