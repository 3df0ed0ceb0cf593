"""Running an `Infiller` over a batch of clips: length buckets, padding, keys, the batching policy.

Kernels run on clips padded to a length bucket (a power of two of at least 64 frames; the padding
repeats the last frame and is never edited), so clips of many lengths share one compiled kernel;
a batch of B clips runs as one `jax.vmap`ped call of the infiller, every clip with the same key,
so that a clip's result does not depend on the batch it is in. The engine (`apply_batch`) and the
in-betweening benchmark (`meojax.inbetween`) both run their infillers through `run_infill`.

The batching policy of many clips (`chunk_sizes`, `batch_size`) lives here too: `apply_many`
groups clips by frame rate and length bucket and runs each group in chunks of at most `CHUNK`,
each padded to a power of two of clips, so that its kernels are shared between runs.
"""

from __future__ import annotations

import inspect

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import MeojaxError
from ..infill import InfillProblem, Infiller, SplineInfill
from ..infill.diffusion import DiffusionInfill, from_name
from ..kernels import kernel
from ..motion import Motion
from ..skeleton import SMPL22

CHUNK = 32
"""Most clips per `apply_batch` call of `apply_many`."""


def make_infiller(infill) -> Infiller:
    """The `Infiller` an infill option names: "diffusion" (the shipped models; "diffusion-single",
    "diffusion:STEPS" and the like, `infill.diffusion.from_name`), "spline", the in-betweening
    baselines "slerp" and "zero-velocity", or an `Infiller` (a plain function too)."""
    if infill == "spline":
        return SplineInfill()
    if infill in ("slerp", "zero-velocity"):  # the in-betweening baselines (`infill.baselines`)
        from ..infill.baselines import InterpolationInfill, ZeroVelocityInfill

        return InterpolationInfill() if infill == "slerp" else ZeroVelocityInfill()
    if isinstance(infill, str) and infill.startswith("diffusion"):
        return from_name(infill)
    if callable(infill):
        # a plain function is not a pytree: Partial carries it through jit as static data
        return jax.tree_util.Partial(infill) if inspect.isfunction(infill) else infill
    raise MeojaxError(f"unknown infill {infill!r}: use 'diffusion', 'spline', 'slerp', 'zero-velocity' or an Infiller")


def length_bucket(T: int) -> int:
    """Kernels run on clips padded to a power of two (at least 64 frames), so clips of many lengths
    share one compiled kernel; padding frames repeat the last frame and are never edited."""
    return max(64, 1 << (T - 1).bit_length())


def pad_frames(a: np.ndarray, n: int) -> np.ndarray:
    """(n, ...) `a` (frames, ...) with its last frame repeated up to `n` frames."""
    return np.concatenate([a, np.repeat(a[-1:], n - a.shape[0], axis=0)]) if n > a.shape[0] else a


def pad_batch(arrays, n: int) -> np.ndarray:
    """(B, n, ...) host array of clips' arrays, each padded to `n` frames (`pad_frames`)."""
    return np.stack([pad_frames(np.asarray(a), n) for a in arrays])


def padding_mask(lengths, n: int) -> np.ndarray:
    """(B, n) True on the frames past each clip's end."""
    return np.arange(n)[None, :] >= np.asarray(lengths)[:, None]


def prng_key(seed: int) -> np.ndarray:
    """`jax.random.PRNGKey(seed)` (the default threefry key) as a host array, without running a
    JAX operation: the key of a seed in [0, 2**32) is [0, seed]."""
    if 0 <= seed < 2**32:
        return np.array([0, seed], np.uint32)
    return np.asarray(jax.random.PRNGKey(seed))


def host_key(key, seed: int) -> np.ndarray:
    """The infill's PRNG key as a host array: `key` (a raw uint32 key or a typed one) if given,
    else the key of `seed`."""
    if key is None:
        return prng_key(seed)
    if jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        key = jax.random.key_data(key)
    return np.asarray(key)


def batch_keys(key: np.ndarray, size: int) -> np.ndarray:
    """The same key for each of `size` clips: a clip's result does not depend on its batch."""
    return np.broadcast_to(key, (size,) + key.shape)


@kernel("engine.infill", label=lambda infiller, problems, keys: f"the infill kernels for {problems.free.shape[1]}-frame clips",
        options=lambda infiller, problems, keys: not isinstance(infiller, DiffusionInfill))
def run_infill(infiller, problems: InfillProblem, keys):
    """(root, rotations) of `infiller` on a batch of problems (B, n, ...), one key per problem.
    The diffusion models compile with XLA's defaults (`kernels.COMPILER_OPTIONS` made the
    transformer's edit of 300 frames slower, and its compile no faster)."""
    out = jax.vmap(infiller)(problems, keys)
    return out.root, out.rotations


def empty_problem(size: int, n: int, fps: float, held: bool = False) -> InfillProblem:
    """A batch of `size` problems of `n` frames holding nothing: the shapes `run_infill` compiles
    for (`Kernel.prefetch`); held: with a `held` mask (as edits give an infiller that
    `holds_joints`)."""
    q, root = np.zeros((size, n, len(SMPL22.names), 4), np.float32), np.zeros((size, n, 3), np.float32)
    mask = np.zeros((size, n), bool)
    return InfillProblem(Motion(root, q, fps), Motion(root, q, fps), mask, mask, mask,
                         np.zeros((size, n, len(SMPL22.names)), bool) if held else None)


def chunk_sizes(n: int, most: int = CHUNK) -> list[int]:
    """How `n` clips of one group are split into `apply_batch` calls: at most `most` each, each
    padded to a power of two (so that its kernels are shared between runs), splitting off the
    largest power of two instead where padding would add more than a quarter."""
    sizes = []
    while n > 0:
        up = 1 << (n - 1).bit_length()
        size = most if n >= most else n if up - n <= up // 4 else up // 2
        sizes.append(size)
        n -= size
    return sizes


def batch_size(n: int) -> int:
    """The batch `n` clips run as: the next power of two (the last clip repeated)."""
    return 1 << (n - 1).bit_length()
