"""Starting fast: the kernel store (`meojax.kernels`) gives what `jax.jit` gives without tracing
again, the engine's results do not change with it, the weights load without Flax, the grammar
parses the same without its proof, and the command line's light paths do not load JAX."""

import io
import os
import re
import subprocess
import sys
import threading
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import meojax as mj
from meojax import kernels
from meojax.engine import prng_key
from meojax.progress import Progress
from meojax.warmup import standing_clip


@pytest.fixture
def store(tmp_path):
    kernels.enable(tmp_path)
    yield tmp_path / "kernels"
    kernels.disable()
    kernels.on_compile(None)


def _counting_kernel(traces: list, name: str = "test.poly"):
    def poly(x, y, *, power):
        traces.append(1)
        return x ** power + jnp.sin(y), (x * y).sum()

    return kernels.Kernel(poly, name, static_argnames=("power",))


def test_a_stored_kernel_is_loaded_in_a_new_process_without_tracing(store):
    traces, compiled = [], []
    kernels.on_compile(compiled.append)
    x, y = np.linspace(0, 1, 12, dtype=np.float32).reshape(3, 4), np.ones((3, 4), np.float32)
    first = _counting_kernel(traces)(x, y, power=3)
    assert len(traces) == 1 and len(compiled) == 1 and len(list(store.glob("test.poly-*.jaxexport"))) == 1
    again = _counting_kernel(traces)(x, y, power=3)  # a new Kernel object: what a new process has
    assert len(traces) == 1 and len(compiled) == 1
    expected = jax.jit(lambda a, b: (a ** 3 + jnp.sin(b), (a * b).sum()))(x, y)
    for got in (first, again):
        for a, b in zip(got, expected):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


@pytest.mark.parametrize("change", ["shape", "dtype", "static"])
def test_each_signature_has_its_own_artefact(store, change):
    traces = []
    k = _counting_kernel(traces)
    x = np.ones((2, 3), np.float32)
    k(x, x, power=2)
    other = {"shape": ((np.ones((4, 3), np.float32),) * 2, 2), "dtype": ((x.astype(np.int32), x), 2), "static": ((x, x), 5)}[change]
    k(*other[0], power=other[1])
    assert len(traces) == 2 and len(list(store.glob("*.jaxexport"))) == 2


def test_a_damaged_artefact_is_exported_again(store):
    traces = []
    x = np.arange(6, dtype=np.float32).reshape(2, 3)
    _counting_kernel(traces)(x, x, power=2)
    (path,) = store.glob("*.jaxexport")
    path.write_bytes(b"not a kernel")
    out = _counting_kernel(traces)(x, x, power=2)
    assert len(traces) == 2
    np.testing.assert_allclose(np.asarray(out[0]), x ** 2 + np.sin(x), rtol=1e-6)
    assert path.read_bytes() != b"not a kernel"


def test_inside_a_trace_and_without_a_store_a_kernel_is_plain_jit(store):
    traces = []
    k = _counting_kernel(traces)
    x = np.ones((2, 2), np.float32)
    inner = jax.jit(lambda a: k(a, a, power=2)[1])(x)
    assert float(inner) == 4.0 and not list(store.glob("*.jaxexport"))
    kernels.disable()
    assert float(k(x, x, power=2)[1]) == 4.0 and not list(store.glob("*.jaxexport"))


def test_an_edit_is_bit_identical_with_the_kernel_store(store):
    clip = standing_clip(50, 30.0)
    program = "load motion_0\ntranslate right_wrist up by 15cm at frame 25\nsave motion_1"
    kernels.disable()
    plain = mj.apply(program, clip)
    kernels.enable(store.parent)
    stored = mj.apply(program, clip)  # exported, then run from the export
    assert {p.name.split("-")[0] for p in store.glob("*.jaxexport")} >= {"engine.infill", "engine.feet", "engine.move"}
    np.testing.assert_array_equal(np.asarray(stored.motion.rotations), np.asarray(plain.motion.rotations))
    np.testing.assert_array_equal(np.asarray(stored.motion.root), np.asarray(plain.motion.root))


def test_warmup_leaves_the_kernels_an_edit_of_that_length_needs(store, capfd, caplog):
    """... and, called from Python, says what it does through logging and its callback, printing
    nothing (the kernels it compiles are logged by meojax.kernels)."""
    import logging

    from meojax.warmup import warmup

    steps = []
    with caplog.at_level(logging.INFO, logger="meojax"):
        warmup([40], infill="spline", effectors=("left_wrist",), progress=lambda *step: steps.append(step))
    assert capfd.readouterr() == ("", "")
    assert [s[:2] for s in steps] == [(0, 1), (1, 1)] and steps[-1][2].startswith("ready:")
    said = {(r.name, r.getMessage().split(" ")[0]) for r in caplog.records}
    assert {("meojax.warmup", "warming"), ("meojax.warmup", "ready:"), ("meojax.kernels", "compiling")} <= said
    kept = sorted(p.name for p in store.glob("*.jaxexport"))
    compiled = []
    kernels.on_compile(compiled.append)
    import meojax.engine as engine

    for k in engine.KERNELS:
        k._calls.clear()  # what a new process has: the store, and nothing prepared
    mj.apply("load motion_0\ntranslate left_wrist up by 10cm at frame 20\nsave motion_1", standing_clip(60, 30.0), infill="spline")
    assert compiled == [] and sorted(p.name for p in store.glob("*.jaxexport")) == kept


@pytest.mark.parametrize("seed", [0, 1, 7, 12345, 2**32 - 1])
def test_the_host_prng_key_is_jaxs(seed):
    np.testing.assert_array_equal(prng_key(seed), np.asarray(jax.random.PRNGKey(seed)))


def test_the_weights_read_without_flax_as_flax_reads_them():
    from flax import serialization

    from meojax.infill import checkpoint

    blob = (checkpoint.WEIGHTS_DIR / "infill.msgpack").read_bytes()
    ours, flax_s = jax.tree.flatten(checkpoint.read_msgpack(blob)), jax.tree.flatten(serialization.msgpack_restore(blob))
    assert ours[1] == flax_s[1]
    for a, b in zip(ours[0], flax_s[0]):
        assert a.dtype == b.dtype and np.array_equal(a, b)
    with pytest.raises(mj.MeojaxError, match="cannot be read"):
        checkpoint.read_msgpack(blob[: len(blob) // 2])


def test_the_grammar_parses_the_same_without_its_collision_proof():
    from pathlib import Path

    from meojax.language.parser import grammar

    programs = sorted((Path(__file__).parents[1] / "experiments" / "benchmark").glob("*.meo"))
    assert programs
    for path in programs:
        text = path.read_text()
        assert grammar().parse(text) == grammar(strict=True).parse(text), path.name


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_is_plain_lines_off_a_terminal_a_status_line_on_one_and_nothing_when_quiet():
    plain, tty, quiet = io.StringIO(), _Terminal(), io.StringIO()
    for stream, q in ((plain, False), (tty, False), (quiet, True)):
        p = Progress(stream, quiet=q)
        with p.step("infilling"):
            p.say("compiling the infill kernels for 64-frame clips")
    assert plain.getvalue() == "infilling ...\ncompiling the infill kernels for 64-frame clips\n"
    assert "\r\x1b[Kinfilling ..." in tty.getvalue() and tty.getvalue().endswith("\r\x1b[K")
    assert quiet.getvalue() == ""


class _SlowStream(io.StringIO):
    """A stream whose writes yield to other threads halfway through, as a pipe's may."""

    def write(self, text):
        half = len(text) // 2
        super().write(text[:half])
        time.sleep(0.001)
        return super().write(text[half:])


def test_progress_lines_from_many_threads_stay_whole_and_nothing_follows_the_last_words():
    """Background threads announcing compiles while the command ends with an error: every line
    whole, the error one line, and nothing said after it."""
    stream = _SlowStream()
    p = Progress(stream)
    stop = threading.Event()

    def chatter(n):
        while not stop.is_set():
            p.say(f"compiling kernel {n} (first time only)")

    threads = [threading.Thread(target=chatter, args=(n,)) for n in range(3)]
    for t in threads:
        t.start()
    time.sleep(0.05)
    p.last_words("meojax: error: line 2: frame 500 is outside the motion\n")
    said = stream.getvalue()
    time.sleep(0.05)
    stop.set()
    for t in threads:
        t.join()
    lines = stream.getvalue().splitlines()
    assert stream.getvalue() == said and lines[-1] == "meojax: error: line 2: frame 500 is outside the motion"
    assert all(re.fullmatch(r"compiling kernel \d \(first time only\)", line) for line in lines[:-1]) and len(lines) > 3


@pytest.mark.parametrize("argv", [
    ["--help"], ["edit"], ["edit", "missing.bvh", "-p", "x.meo", "-o", "o.bvh"],
    ["explain", "deepmimic:kick", "-p", "BAD"], ["edit", "deepmimic:kick", "-p", "BAD", "-o", "o.bvh"],
])
def test_help_and_user_errors_answer_without_loading_jax(tmp_path, argv):
    bad = tmp_path / "bad.meo"
    bad.write_text("load motion_0\ntranslate rigt_wrist up at frame 3\nsave motion_1\n")
    argv = [str(bad) if a == "BAD" else a for a in argv]
    code = ("import sys\nfrom meojax.cli.main import main\ntry:\n    status = main(%r)\nexcept SystemExit as e:\n    status = e.code\n"
            "print(status, [m for m in ('jax', 'flax', 'anthropic', 'matplotlib', 'optax') if m in sys.modules])" % argv)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path,
                          env={"MEOJAX_CACHE_DIR": str(tmp_path / "cache"), "PATH": "/usr/bin:/bin"})
    status, loaded = done.stdout.strip().splitlines()[-1].split(" ", 1)
    assert loaded == "[]", done.stderr
    assert status in ("0", "2") and ("--help" in argv) == (status == "0")
    if status == "2":
        assert len(done.stderr.strip().splitlines()) == 1 or done.stderr.startswith("usage")


def test_a_kernel_exported_from_new_source_replaces_the_old_file(store):
    traces = []
    x = np.ones((2, 2), np.float32)
    _counting_kernel(traces)(x, x, power=2)
    (path,) = store.glob("*.jaxexport")
    stale = path.with_name(path.name.rsplit("-", 1)[0] + "-000000000000.jaxexport")
    path.rename(stale)  # what an earlier version of the code left
    _counting_kernel(traces)(x, x, power=2)
    assert len(traces) == 2 and [p.name for p in store.glob("*.jaxexport")] == [path.name]


def test_the_public_names_resolve_lazily_and_import_meojax_loads_no_jax():
    code = ("import sys, meojax as mj\nlight = 'jax' not in sys.modules\nimport meojax.render\n"
            "print(light, callable(mj.render) and not isinstance(mj.render, type(sys)), callable(mj.motion.mirror), "
            "all(hasattr(mj, n) for n in ('apply', 'load', 'save', 'parse', 'Session', 'JOINTS', 'MeojaxError', 'OfflineTranslator')), "
            "'apply' in dir(mj))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.stdout.split() == ["True"] * 5, done.stderr
    with pytest.raises(AttributeError):
        mj.no_such_name


def test_a_typed_key_gives_what_its_seed_gives():
    clip = standing_clip(50, 30.0)
    program = "load motion_0\ntranslate right_wrist up by 15cm at frame 25\nsave motion_1"
    typed, seeded = mj.apply(program, clip, key=jax.random.key(3)), mj.apply(program, clip, seed=3)
    np.testing.assert_array_equal(np.asarray(typed.motion.rotations), np.asarray(seeded.motion.rotations))


def test_field_less_pytrees_of_different_types_get_their_own_programs():
    """JAX compares the structures of two field-less dataclasses of different types as equal (the
    in-betweening baselines and the spline are such), so jit's cache could hand one type's
    program to another; a kernel keeps them apart. 64 types: without that, 5-9 of them got
    another's answer in every run."""
    import dataclasses

    k = kernels.Kernel(lambda infiller, x: infiller(x), "test.fieldless")
    types = [jax.tree_util.register_dataclass(dataclasses.dataclass(frozen=True)(
        type(f"Fieldless{i}", (), {"__call__": lambda self, x, _i=i: x + _i}))) for i in range(64)]
    x = np.zeros(3, np.float32)
    assert [float(k(t(), x)[0]) for t in types] == [float(i) for i in range(64)]


def _store_env(cache) -> dict:
    """The environment of a process a user starts: the store on by default, in `cache`."""
    from _shared import xla_flags

    env = {k: v for k, v in os.environ.items() if k not in ("MEOJAX_COMPILE_CACHE", "JAX_COMPILATION_CACHE_DIR")}
    return {**env, "MEOJAX_CACHE_DIR": str(cache), "JAX_PLATFORMS": "cpu", "XLA_FLAGS": xla_flags()}


def test_the_command_line_and_python_share_one_store_by_default(tmp_path):
    """A Python process keeps its kernels in the command line's store without being told to, and
    each loads what the other compiled: a Python edit, then `meojax edit` of the same clip and
    program, then a Python edit again, each in a fresh process; only the first compiles."""
    program = tmp_path / "p.meo"
    program.write_text("load motion_0\ntranslate right_wrist up by 15cm at frame 20\nsave motion_1\n")
    env = _store_env(tmp_path / "cache")
    code = ("import sys, meojax as mj\nfrom meojax import kernels\ncompiled = []\nkernels.on_compile(compiled.append)\n"
            "mj.apply(open(sys.argv[1]).read(), mj.load('deepmimic:kick'), infill='spline')\n"
            "print(len(compiled), kernels.store())")

    def python_edit():
        done = subprocess.run([sys.executable, "-c", code, str(program)], capture_output=True, text=True, env=env, timeout=600)
        assert done.returncode == 0, done.stderr[-2000:]
        count, where = done.stdout.split()
        assert where == str(tmp_path / "cache" / "kernels")
        return int(count)

    assert python_edit() > 0
    kept = sorted(p.name for p in (tmp_path / "cache" / "kernels").glob("*.jaxexport"))
    cli = subprocess.run([sys.executable, "-m", "meojax.cli.main", "edit", "deepmimic:kick", "-p", str(program), "-o",
                          str(tmp_path / "out.bvh"), "--infill", "spline"], capture_output=True, text=True, env=env, timeout=600)
    assert cli.returncode == 0 and (tmp_path / "out.bvh").exists(), cli.stderr[-2000:]
    assert "compiling" not in cli.stderr, cli.stderr
    assert python_edit() == 0
    assert sorted(p.name for p in (tmp_path / "cache" / "kernels").glob("*.jaxexport")) == kept


def test_a_user_error_ends_the_command_at_once_and_leaves_the_store_whole(tmp_path):
    """`meojax edit` of a frame past the clip's end, the diffusion kernels being prepared in the
    background when the program is found not to fit: its one-line error, status 2, and a store
    with nothing half written (each file a whole kernel, no temporary files)."""
    program = tmp_path / "p.meo"
    program.write_text("load motion_0\ntranslate right_wrist up by 15cm at frame 500\nsave motion_1\n")
    cache = tmp_path / "cache"
    done = subprocess.run([sys.executable, "-m", "meojax.cli.main", "edit", "deepmimic:kick", "-p", str(program), "-o",
                           str(tmp_path / "out.bvh")], capture_output=True, text=True, env=_store_env(cache), timeout=600)
    lines = [line for line in done.stderr.splitlines() if not line.startswith(("reading ", "editing ", "compiling "))]
    assert done.returncode == 2 and len(lines) == 1 and lines[0].startswith("meojax: error:") and "500" in lines[0], done.stderr
    assert not (tmp_path / "out.bvh").exists()
    for path in (cache / "kernels").glob("*") if (cache / "kernels").exists() else ():
        assert path.suffix == ".jaxexport" and not path.name.startswith("."), path.name
        jax.export.deserialize(bytearray(path.read_bytes()))
    assert not [p for p in cache.rglob(".*.tmp")]


def test_a_store_enabled_before_jax_is_imported_is_off_in_jax_once_disabled(tmp_path):
    """`enable` before JAX is imported only sets the environment, which JAX reads at its import;
    `disable` takes it back there and in JAX, so a later compile writes into no folder of the store
    (a test's, removed by then: writing into it crashed a test worker)."""
    code = (
        "import os, sys\n"
        "from meojax import kernels\n"
        f"kernels.enable({str(tmp_path)!r})\n"
        "assert 'jax' not in sys.modules and os.environ['JAX_COMPILATION_CACHE_DIR']\n"
        "import jax\n"
        "assert jax.config.jax_compilation_cache_dir\n"
        "kernels.disable()\n"
        "assert 'JAX_COMPILATION_CACHE_DIR' not in os.environ, os.environ.get('JAX_COMPILATION_CACHE_DIR')\n"
        "assert jax.config.jax_compilation_cache_dir is None, jax.config.jax_compilation_cache_dir\n"
        "jax.jit(lambda x: x + 1)(1.0)\n"
        "print('ok')\n")
    env = {k: v for k, v in os.environ.items() if k != "JAX_COMPILATION_CACHE_DIR"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0 and "ok" in out.stdout, out.stderr[-2000:]
    assert not (tmp_path / "jax").exists() or not any((tmp_path / "jax").iterdir())


def test_kernels_are_traced_in_the_turn_they_were_asked_for_and_a_turn_given_up_passes():
    turns, order = kernels._Turns(), []
    tickets = [turns.take() for _ in range(4)]

    def trace(ticket):
        with turns.turn(ticket):
            order.append(ticket)

    threads = [threading.Thread(target=trace, args=(t,)) for t in (tickets[3], tickets[1], tickets[0])]
    for thread in threads:
        thread.start()
    time.sleep(0.2)
    assert order == [tickets[0], tickets[1]]  # the third turn is not given up yet: the fourth waits
    turns.done(tickets[2])
    for thread in threads:
        thread.join(timeout=5)
    assert order == [tickets[0], tickets[1], tickets[3]]


def test_kernels_compile_with_the_cpu_options_and_a_nested_call_without(store):
    if kernels.compiler_options() is None:
        pytest.skip("this JAX's XLA knows no xla_cpu_use_fusion_emitters: kernels compile with its defaults")
    assert kernels.compiler_options() == kernels.COMPILER_OPTIONS
    k = kernels.kernel("test.nested")(lambda x: x * 2.0)
    outer = jax.jit(lambda x: k(x) + 1.0)  # a kernel inside another's trace is plain jit, with no options
    assert float(outer(jnp.float32(1.0))) == 3.0 and float(k(jnp.float32(2.0))) == 4.0
