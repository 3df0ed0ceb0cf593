"""What the subcommands share: reading a motion, a program and a joint map the way the command
line reports them (one line, before JAX loads where it can), the `--infill` option, frame lists
in words."""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import NUL_IN_PATH, MeojaxError, MotionFormatError, printable, shown


def read_mapping(path: str | None):
    """The joint map of `--map PATH` (a JSON object of SMPL joint -> source joint name), or None."""
    if path is None:
        return None
    wanted = 'the joint map must be a JSON object of SMPL joint -> source joint name, e.g. {"left_knee": "LeftLeg"}'
    if "\x00" in path:
        raise MotionFormatError(path, NUL_IN_PATH)
    try:
        mapping = json.loads(Path(path).read_bytes().decode("utf-8"))
    except OSError as e:
        raise MotionFormatError(path, f"cannot read the joint map ({e.strerror})") from None
    except (ValueError, RecursionError) as e:  # not UTF-8, not JSON, nested too deep
        raise MotionFormatError(path, f"{wanted} ({str(e)[:100]})") from None
    if not isinstance(mapping, dict):
        raise MotionFormatError(path, wanted)
    return mapping


def load_motion(source: str, args):
    """The motion `source` names, read with the options of `args` (`--map`, `--scale`)."""
    if "\x00" in source:
        raise MotionFormatError(source, NUL_IN_PATH)
    if not source.startswith("deepmimic:") and not Path(source).exists():
        raise MotionFormatError(source, "no such file")  # said before loading JAX for the readers
    from ..io import load

    return load(source, mapping=read_mapping(getattr(args, "map", None)), scale=getattr(args, "scale", None))


def read_program(path: str):
    """The parsed program in the file `path`; every problem of it in one error, each on its line."""
    from ..errors import DSLError
    from ..language import parse

    if "\x00" in path:
        raise MeojaxError(f"{shown(printable(path), 300)}: {NUL_IN_PATH}")
    try:
        text = Path(path).read_bytes().decode("utf-8")
    except OSError as e:
        raise MeojaxError(f"{path}: cannot read the program ({e.strerror})") from None
    except UnicodeDecodeError as e:
        raise MeojaxError(f"{path}: not a text file (byte {e.start} is not UTF-8): an MEO program is UTF-8 text") from None
    try:
        return parse(text)
    except DSLError as e:  # every problem, each on its line, after the file's name
        raise MeojaxError("\n".join(f"{path}, {problem.text}" for problem in e.errors)) from None


def infill_option(name: str, weights: str | None):
    """What `--infill NAME [--weights DIR]` asks for: the name itself, or the diffusion engine of
    that name with the weights in DIR."""
    if weights is None:
        return name
    if not name.startswith("diffusion"):
        raise MeojaxError(f"--weights is for the diffusion engines; --infill {name} uses none")
    from ..infill.diffusion import from_name

    return from_name(name, weights)


def frames_text(frames: list[int]) -> str:
    """Sorted frames as runs: "3, 10-14, 20"."""
    if not frames:
        return "none"
    runs, start = [], frames[0]
    for a, b in zip(frames, frames[1:] + [None]):
        if b != a + 1:
            runs.append(f"{start}" if start == a else f"{start}-{a}")
            start = b
    return ", ".join(runs)
