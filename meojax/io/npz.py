"""Reading `.npz` archives safely, and the checks their arrays pass: each array read only after
its header is checked against the bytes the archive holds for it, never a pickle (`formats` for
meojax's own motions, `amass` for AMASS)."""

from __future__ import annotations

import math
import zipfile
from pathlib import Path

import numpy as np

from ..errors import MotionFormatError, shown
from ..limits import MAX_FILE_BYTES, MAX_FPS, MIN_FPS


def read_npz_arrays(path: Path) -> dict[str, np.ndarray]:
    """The arrays of an .npz, each read only after its header is checked against the bytes the
    archive holds for it (so a header cannot ask for more memory than the file gives), and only
    if numbers or text; never a pickle."""
    try:
        return _read_archive(path)
    except MotionFormatError:
        raise
    except Exception as e:  # damaged bytes reach zipfile, zlib and struct in many ways
        raise MotionFormatError(path, f"not a readable .npz file ({type(e).__name__}: {shown(e, 120)})") from None


def _read_archive(path: Path) -> dict[str, np.ndarray]:
    arrays = {}
    with zipfile.ZipFile(path) as archive:
        members = [m for m in archive.infolist() if m.filename.endswith(".npy")]
        if sum(m.file_size for m in members) > MAX_FILE_BYTES:
            raise MotionFormatError(path, f"its arrays unpack to more than {MAX_FILE_BYTES:,} bytes")
        for member in members:
            name = member.filename[:-4]
            with archive.open(member) as f:
                version = np.lib.format.read_magic(f)
                if version not in _NPY_HEADERS:
                    raise MotionFormatError(path, f"'{shown(name)}' is in .npy format {version}; meojax reads 1.0 and 2.0")
                shape, fortran, dtype = _NPY_HEADERS[version](f)
                if dtype.hasobject:
                    raise MotionFormatError(path, f"'{shown(name)}' is an array of Python objects, which meojax never unpickles")
                if dtype.kind not in "biufU":
                    raise MotionFormatError(path, f"'{shown(name)}' holds {dtype} values, neither real numbers nor text")
                expected = math.prod(shape) * dtype.itemsize
                if expected != member.file_size - f.tell():
                    raise MotionFormatError(path, f"'{shown(name)}' claims {shape} values that the file does not hold: it is damaged")
                a = np.frombuffer(f.read(), dtype=dtype)  # exactly the bytes the header was checked against
                arrays[name] = a.reshape(shape[::-1]).transpose() if fortran else a.reshape(shape)
    return arrays


_NPY_HEADERS = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}


def number(path, data, name: str, default: float | None = None) -> float:
    if name not in data:
        if default is None:
            raise MotionFormatError(path, f"missing '{name}'")
        return default
    a = data[name]
    if a.size != 1 or a.dtype.kind not in "biuf":
        raise MotionFormatError(path, f"'{name}' must be one number, found {a.dtype} of shape {a.shape}")
    return float(a.reshape(()))


def float_array(path, data, name: str) -> np.ndarray:
    a = data[name]
    if a.dtype.kind not in "iuf":
        raise MotionFormatError(path, f"'{name}' holds {a.dtype} values, not numbers")
    return finite(path, name, a.astype(np.float64))


def finite(path, name, a: np.ndarray) -> np.ndarray:
    if a.size and not np.isfinite(a).all():
        raise MotionFormatError(path, f"'{name}' holds NaN or infinite values")
    return a


def checked_fps(path, fps: float) -> float:
    if not (math.isfinite(fps) and MIN_FPS <= fps <= MAX_FPS):
        raise MotionFormatError(path, f"fps is {fps:g}: a frame rate must be {MIN_FPS:g} to {MAX_FPS:g} frames per second")
    return fps


def unit_quaternions(path, name: str, q: np.ndarray) -> np.ndarray:
    norms = np.linalg.norm(q, axis=-1)
    if (norms < 1e-6).any():
        frame, joint = np.argwhere(norms < 1e-6)[0][:2]
        raise MotionFormatError(path, f"'{name}' holds a zero quaternion (frame {frame}, joint {joint}), which is no rotation")
    return q
