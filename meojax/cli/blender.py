"""`meojax blender`: the Blender add-on.

    meojax blender install [--blender PATH] [--meojax PATH]   # install and enable it in Blender
    meojax blender zip -o meojax_blender.zip                   # for Preferences > Add-ons > Install
"""

from __future__ import annotations


def add_blender_parser(sub) -> None:
    p = sub.add_parser("blender", help="the Blender add-on: install it into Blender, or write its zip")
    which = p.add_subparsers(dest="blender_command", required=True)
    q = which.add_parser("install", help="install and enable the add-on in Blender (its user scripts and preferences)")
    q.add_argument("--blender", help="the Blender executable (default: blender on PATH, or the usual install places)")
    q.add_argument("--meojax", help="the meojax command the add-on runs (default: this one)")
    q.set_defaults(func=cmd_install)
    q = which.add_parser("zip", help="write the add-on as a zip, for Blender's Preferences > Add-ons > Install")
    q.add_argument("-o", "--output", default="meojax_blender.zip", help="the zip to write (default meojax_blender.zip)")
    q.set_defaults(func=cmd_zip)


def cmd_install(args) -> int:
    from ..blender import MODULE, find_blender, install, meojax_executable

    blender = find_blender(args.blender)
    meojax = args.meojax or meojax_executable()
    where = install(blender, meojax)
    print(f"installed the meojax add-on ({MODULE}) with {blender}: {where}")
    print(f"it runs {meojax}; in Blender: 3D view > Sidebar (N) > meojax")
    return 0


def cmd_zip(args) -> int:
    from ..blender import write_zip

    path = write_zip(args.output)
    print(f"wrote {path}: Blender > Edit > Preferences > Add-ons > Install, then enable meojax")
    return 0
