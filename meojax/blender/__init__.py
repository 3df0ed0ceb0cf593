"""The Blender add-on, shipped as package data: `meojax_blender/` is the add-on itself (it runs
inside Blender and imports neither meojax nor JAX); this module writes its zip and installs it
into a Blender (`meojax blender zip`, `meojax blender install`). Imports nothing heavy."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from ..errors import MeojaxError

MODULE = "meojax_blender"
"""The add-on's module name in Blender."""

ADDON_DIR = Path(__file__).resolve().with_name(MODULE)

INSTALLED = "meojax-addon-installed"
"""What the install script prints, followed by where the add-on went, once it is enabled and saved."""

_INSTALL_SCRIPT = """
import sys, bpy
zip_path, module, exe = sys.argv[sys.argv.index("--") + 1:][:3]
bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
bpy.ops.preferences.addon_enable(module=module)
addon = bpy.context.preferences.addons.get(module)
if addon is None:
    raise SystemExit("the add-on did not enable")
addon.preferences.meojax_path = exe
bpy.ops.wm.save_userpref()
print("%s", bpy.utils.user_resource("SCRIPTS", path="addons"), "Blender", bpy.app.version_string)
""" % INSTALLED


def addon_files() -> list[Path]:
    """The add-on's files (no caches), in a fixed order."""
    return sorted(p for p in ADDON_DIR.rglob("*") if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc")


def write_zip(path: str | Path) -> Path:
    """A zip that Blender's Preferences > Add-ons > Install accepts: the folder meojax_blender/."""
    path = Path(path)
    if path.is_dir():
        path = path / f"{MODULE}.zip"
    files = addon_files()
    if not files:
        raise MeojaxError(f"the add-on's files are missing from {ADDON_DIR} (a broken install of meojax?)")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for f in files:
            info = zipfile.ZipInfo(f"{MODULE}/{f.relative_to(ADDON_DIR).as_posix()}", date_time=(2024, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, f.read_bytes())
    os.replace(tmp, path)
    return path


def _usual_blenders() -> list[str]:
    if sys.platform == "darwin":
        return ["/Applications/Blender.app/Contents/MacOS/Blender"]
    if sys.platform == "win32":
        root = Path(os.environ.get("ProgramFiles", r"C:\Program Files")) / "Blender Foundation"
        return [str(p) for p in sorted(root.glob("Blender*/blender.exe"), reverse=True)]
    return ["/snap/bin/blender", "/usr/bin/blender"]


def find_blender(given: str | None = None) -> str:
    """The Blender executable: `given`, else `blender` on PATH, else the usual install places."""
    if given:
        found = shutil.which(given) or (given if Path(given).is_file() else None)
        if found is None:
            raise MeojaxError(f"--blender {given}: no such program")
        return found
    found = shutil.which("blender")
    if found:
        return found
    for candidate in _usual_blenders():
        if Path(candidate).is_file():
            return candidate
    raise MeojaxError("Blender not found: give its executable with --blender PATH")


def meojax_executable() -> str:
    """The `meojax` command that runs this code, for the add-on to run."""
    argv0 = Path(sys.argv[0]) if sys.argv and sys.argv[0] else None
    if argv0 is not None and argv0.name.lower() in ("meojax", "meojax.exe") and argv0.is_file():
        return str(argv0.resolve())
    beside = Path(sys.executable).with_name("meojax.exe" if sys.platform == "win32" else "meojax")
    if beside.is_file():
        return str(beside)
    found = shutil.which("meojax")
    if found:
        return str(Path(found).resolve())
    raise MeojaxError("cannot tell where the meojax command is: give it with --meojax PATH")


def install(blender: str | None = None, meojax: str | None = None, *, timeout: float = 300) -> str:
    """Install and enable the add-on in the user's Blender (its user scripts and preferences;
    BLENDER_USER_CONFIG / BLENDER_USER_SCRIPTS move them), with the meojax command written into
    its preferences; returns where it went."""
    blender = find_blender(blender)
    meojax = str(Path(meojax).resolve()) if meojax else meojax_executable()
    if not Path(meojax).is_file():
        raise MeojaxError(f"--meojax {meojax}: no such file")
    with tempfile.TemporaryDirectory(prefix="meojax_addon_") as tmp:
        zip_path = write_zip(Path(tmp) / f"{MODULE}.zip")
        cmd = [blender, "-b", "--python-exit-code", "1", "--python-expr", _INSTALL_SCRIPT, "--", str(zip_path), MODULE, meojax]
        try:
            done = subprocess.run(cmd, capture_output=True, text=True, encoding="utf-8", errors="replace", timeout=timeout, stdin=subprocess.DEVNULL)
        except subprocess.TimeoutExpired:
            raise MeojaxError(f"{blender} did not finish installing the add-on in {timeout:g} s") from None
        except OSError as e:
            raise MeojaxError(f"cannot run {blender}: {e.strerror or e}") from None
    said = [line for line in done.stdout.splitlines() if line.startswith(INSTALLED)]
    if done.returncode != 0 or not said:
        lines = [line for line in (done.stderr + done.stdout).splitlines() if line.strip()]
        why = next((line for line in reversed(lines) if "Error" in line or "error" in line), lines[-1] if lines else f"exit status {done.returncode}")
        raise MeojaxError(f"{blender} could not install the add-on: {why.strip()}")
    return said[-1][len(INSTALLED):].strip()
