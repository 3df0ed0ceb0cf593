"""Run inside Blender by tests/test_blender_addon.py, with the add-on installed and enabled:

    blender -b --python-exit-code 1 --python tests/blender_addon_check.py -- ARGS.json

ARGS.json: {"source": BVH, "program": .meo, "bad": .meo with an error, "export": where to write
the BVH the add-on sends to meojax (for the test to run meojax on it itself), "out": JSON of what
happened, "say": [instruction, context] or null, "twisted": true for a rig that is not as
Blender's BVH importer makes it}. Imports the source onto an armature, edits it with the panel's
operator, and writes down the actions, the keyframes and the bones' world positions (y up, as
BVH) on every frame of the edited action.
"""

import json
import math
import os
import sys
import tempfile

import bpy
from mathutils import Matrix

import meojax_blender as addon


def world_positions(arm, action):
    """Per frame of `action` on `arm`: {bone: head position in BVH axes}."""
    addon.assign_action(arm, action)
    start, end = addon.action_frame_range(action)
    scene = bpy.context.scene
    out = []
    for f in range(start, end + 1):
        scene.frame_set(f)
        out.append({b.name: list(addon.TO_BVH @ (arm.matrix_world @ b.head)) for b in arm.pose.bones})
    return out


def twist(arm):
    """A rig unlike the importer's: the bones rolled (so their axes are not the BVH's), the
    object moved, turned and scaled 2x, rotations as quaternions (the importer's option)."""
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    for n, bone in enumerate(arm.data.edit_bones):
        bone.roll += 0.3 + 0.7 * n
    bpy.ops.object.mode_set(mode="OBJECT")
    arm.matrix_world = Matrix.Translation((2.0, 0.5, 0.0)) @ Matrix.Rotation(math.radians(30), 4, "Z") @ Matrix.Scale(2.0, 4)


def leftovers():
    return sorted(n for n in os.listdir(tempfile.gettempdir()) if n.startswith(addon.TEMP_PREFIX))


def main():
    args = json.load(open(sys.argv[sys.argv.index("--") + 1]))
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    if args.get("twisted"):
        with addon.bvh_importer_fix():
            bpy.ops.import_anim.bvh(filepath=args["source"], axis_forward="-Z", axis_up="Y", rotate_mode="QUATERNION",
                                    update_scene_fps=True, update_scene_duration=True)
        arm = bpy.context.view_layer.objects.active
        twist(arm)
    else:
        arm = addon.import_bvh(args["source"])
    original = arm.animation_data.action
    original_name = original.name
    before = addon.keyframes_of(original, arm)
    start, end = addon.action_frame_range(original)
    addon.write_bvh(bpy.context, arm, args["export"], start, end)  # what the operator sends meojax
    report = {"fps": bpy.context.scene.render.fps / bpy.context.scene.render.fps_base, "frames": [start, end],
              "prefs_meojax": addon.preferences().meojax_path}

    settings = bpy.context.scene.meojax
    settings.program = args["program"]
    settings.infill = "spline"
    report["edit"] = sorted(bpy.ops.meojax.edit())
    edited = arm.animation_data.action
    report["edited_name"] = edited.name
    report["edited_frames"] = list(addon.action_frame_range(edited))
    report["stack"] = [(m.action.name, m.label) for m in arm.meojax_motions]
    report["positions"] = world_positions(arm, edited)
    report["original_positions"] = world_positions(arm, original)
    addon.assign_action(arm, edited)

    # a program with a syntax error: meojax's one line, nothing created, the armature as it was
    actions = sorted(a.name for a in bpy.data.actions)
    settings.program = args["bad"]
    try:
        bpy.ops.meojax.edit()
        report["bad"] = None
    except RuntimeError as e:
        report["bad"] = str(e)
    report["bad_actions_unchanged"] = sorted(a.name for a in bpy.data.actions) == actions
    report["bad_active"] = arm.animation_data.action.name
    report["bad_stack"] = len(arm.meojax_motions)

    if args.get("say"):  # in words, from the active motion_1
        settings.program = ""
        settings.instruction, settings.context = args["say"]
        report["say"] = sorted(bpy.ops.meojax.edit())
        report["say_name"] = arm.animation_data.action.name
        report["say_program"] = arm.meojax_motions[-1].program
        report["say_positions"] = world_positions(arm, arm.animation_data.action)
        report["stack"] = [(m.action.name, m.label) for m in arm.meojax_motions]

    # switching back: motion_0 is the original action itself
    bpy.ops.meojax.use_motion(index=0)
    report["switched_to"] = arm.animation_data.action.name
    report["original_is_motion_0"] = arm.animation_data.action == original and original.name == original_name
    report["original_unchanged"] = addon.keyframes_of(original, arm) == before
    report["original_users"] = original.users
    report["leftovers"] = leftovers()
    with open(args["out"], "w") as fh:
        json.dump(report, fh)


main()
