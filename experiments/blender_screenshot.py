"""A screenshot of Blender with the meojax panel and an edited action (docs/images/blender_panel.png).

Blender must run with a window, so under Xvfb where there is no display; the add-on must be
installed (`meojax blender install`), into a user folder of its own here so that yours is not
touched:

    export BLENDER_USER_CONFIG=/tmp/shot/config BLENDER_USER_SCRIPTS=/tmp/shot/scripts
    .venv/bin/meojax blender install
    .venv/bin/python -c "import meojax as mj; mj.save(mj.load('deepmimic:kick'), '/tmp/shot/kick.bvh')"
    xvfb-run -s "-screen 0 1600x900x24" blender --enable-event-simulate \
        --python experiments/blender_screenshot.py -- /tmp/shot/kick.bvh docs/images/blender_panel.png

It imports the BVH onto an armature, edits it from the panel in words ("kick higher", spline
infill, so that it takes seconds), opens the sidebar's meojax tab, goes to the kick's frame with
the original motion (motion_0) beside it, saves the screenshot and quits. (Blender 3.4 cannot
choose a sidebar tab from Python: with --enable-event-simulate the script clicks it.)
"""

import sys

import bpy

import meojax_blender as addon

SOURCE, OUT = sys.argv[sys.argv.index("--") + 1:][:2]
KICK_FRAME = 23
TAB_FROM_TOP = 160
"""Pixels (at UI scale 1) from the sidebar's top to the middle of its fourth tab, meojax's."""
WIDER = 170
"""Pixels to widen the sidebar by, so that the panel's lines are whole."""
bpy.context.preferences.use_preferences_save = False  # what follows is for this run only
bpy.context.preferences.view.show_splash = False  # read before the splash would open


def view3d():
    for window in bpy.context.window_manager.windows:
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                region = next(r for r in area.regions if r.type == "WINDOW")
                return window, area, region
    raise SystemExit("no 3D view")


def setup():
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    arm = addon.import_bvh(SOURCE)
    arm.name = "kick"
    arm.data.display_type = "STICK"
    arm.show_in_front = True
    settings = bpy.context.scene.meojax
    settings.instruction = "kick higher"
    settings.context = "A person does a side kick with the right leg."
    settings.infill = "spline"
    window, area, region = view3d()
    with bpy.context.temp_override(window=window, area=area, region=region, active_object=arm, object=arm):
        assert bpy.ops.meojax.edit() == {"FINISHED"}
    # the original beside it, as a ghost: a copy of the armature on motion_0, 1 m to the side
    ghost = arm.copy()
    ghost.data = arm.data.copy()
    ghost.animation_data.action = arm.meojax_motions[0].action
    ghost.location.x -= 0.9
    ghost.name = "motion_0"
    bpy.context.collection.objects.link(ghost)
    ghost.select_set(False)
    bpy.context.view_layer.objects.active = arm
    arm.select_set(True)
    start, end = addon.action_frame_range(arm.animation_data.action)
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = start, end
    bpy.context.scene.frame_set(KICK_FRAME)

    space = area.spaces.active
    space.show_region_ui = True
    space.overlay.show_floor = True
    space.shading.type = "SOLID"
    r3d = space.region_3d
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.view3d.view_axis(type="FRONT")
        bpy.ops.view3d.view_all(center=False)
    r3d.view_distance *= 0.9
    bpy.app.timers.register(turn_tabs, first_interval=1.0)
    return None


def turn_tabs():
    """Widen the sidebar (drag its left edge) and click the meojax tab: the tabs run down its right
    edge, Item, Tool, View, meojax."""
    window, area, _ = view3d()
    ui = next(r for r in area.regions if r.type == "UI")
    if not bpy.app.use_event_simulate:
        print("run Blender with --enable-event-simulate to open the meojax tab")
    else:
        scale = bpy.context.preferences.system.ui_scale
        y = ui.y + ui.height // 2
        window.event_simulate("MOUSEMOVE", "NOTHING", x=ui.x + 2, y=y)
        window.event_simulate("LEFTMOUSE", "PRESS", x=ui.x + 2, y=y)
        window.event_simulate("MOUSEMOVE", "NOTHING", x=ui.x - WIDER, y=y)
        window.event_simulate("LEFTMOUSE", "RELEASE", x=ui.x - WIDER, y=y)
        x, y = ui.x + ui.width - int(10 * scale), ui.y + ui.height - int(TAB_FROM_TOP * scale)
        window.event_simulate("MOUSEMOVE", "NOTHING", x=x, y=y)
        window.event_simulate("LEFTMOUSE", "PRESS", x=x, y=y)
        window.event_simulate("LEFTMOUSE", "RELEASE", x=x, y=y)
        window.event_simulate("MOUSEMOVE", "NOTHING", x=x - 400, y=y - 300)  # no tooltip
    bpy.app.timers.register(shoot, first_interval=2.0)
    return None


def shoot():
    window, area, region = view3d()
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.screen.screenshot(filepath=OUT)
    print("wrote", OUT)
    bpy.ops.wm.quit_blender()
    return None


bpy.app.timers.register(setup, first_interval=1.0)
