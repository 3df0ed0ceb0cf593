"""Run inside Blender with a window (under Xvfb) by tests/test_blender_addon.py, with the add-on
installed and enabled:

    xvfb-run blender --enable-event-simulate --python tests/blender_addon_modal.py -- SOURCE.bvh OUT.json

The panel's way: the Edit operator invoked runs meojax in the background (a modal operator
polling it on a timer, its progress in the status bar) and brings the result back when it ends;
a second edit cancelled with Esc stops meojax and leaves nothing behind.
"""

import json
import os
import sys
import tempfile

import bpy

import meojax_blender as addon

SOURCE, OUT = sys.argv[sys.argv.index("--") + 1:][:2]
bpy.context.preferences.use_preferences_save = False
bpy.context.preferences.view.show_splash = False
report = {"progress": []}


def view3d():
    for window in bpy.context.window_manager.windows:
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                return window, area, next(r for r in area.regions if r.type == "WINDOW")


def finish():
    report["leftovers"] = sorted(n for n in os.listdir(tempfile.gettempdir()) if n.startswith(addon.TEMP_PREFIX))
    with open(OUT, "w") as fh:
        json.dump(report, fh)
    bpy.ops.wm.quit_blender()


def start():
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    arm = addon.import_bvh(SOURCE)
    settings = bpy.context.scene.meojax
    settings.instruction, settings.infill = "kick higher", "spline"
    window, area, region = view3d()
    with bpy.context.temp_override(window=window, area=area, region=region):
        report["invoked"] = sorted(bpy.ops.meojax.edit("INVOKE_DEFAULT"))
    report["running"] = arm.name in addon._running
    bpy.app.timers.register(wait, first_interval=0.5)


def wait():
    arm = bpy.data.objects["kick"]
    job = addon._running.get(arm.name)
    if job is not None:
        report["progress"].append(job.progress())
        return 0.5 if len(report["progress"]) < 400 else finish()
    report["stack"] = [m.action.name for m in arm.meojax_motions]
    report["active"] = arm.animation_data.action.name
    window, area, region = view3d()  # a second edit, cancelled with Esc
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.meojax.edit("INVOKE_DEFAULT")
    report["second"] = addon._running.get(arm.name)
    report["second_tmp"] = report["second"].tmp
    bpy.app.timers.register(escape, first_interval=0.3)  # meojax is still starting
    return None


def escape():
    window, _, _ = view3d()
    window.event_simulate("MOUSEMOVE", "NOTHING", x=400, y=400)
    window.event_simulate("ESC", "PRESS", x=400, y=400)
    bpy.app.timers.register(cancelled, first_interval=1.0)


def cancelled():
    arm = bpy.data.objects["kick"]
    job = report.pop("second")
    report["cancelled_running"] = arm.name in addon._running
    report["cancelled_returncode"] = job.proc.returncode
    report["cancelled_tmp_left"] = os.path.isdir(report.pop("second_tmp"))
    report["stack_after"] = [m.action.name for m in arm.meojax_motions]
    report["actions_after"] = sorted(a.name for a in bpy.data.actions)
    finish()


bpy.app.timers.register(start, first_interval=1.0)
