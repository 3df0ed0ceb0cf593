"""`meojax.cluster` on a local Dask cluster of two worker processes started here: the outputs are
those of a local `apply_many` of the same program (byte for byte), a broken file is reported with
its reason and the rest finished, and a rerun skips what is done.

Bit-identical, not within a tolerance: the workers run the same kernels on the same batches
(`apply_many`'s policy, two clips of the 64-frame bucket per batch), loaded from the kernel store
the reference filled here (a stored kernel computes what the plain one does,
test_kernels.test_an_edit_is_bit_identical_with_the_kernel_store), and XLA's flags are the same in
every process (the workers inherit the environment conftest sets). Sharing the store also keeps
the test quick: the kernels are compiled once, here, and the workers only load them."""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed", reason="Dask distributed is not installed (pip install 'meojax[cluster]')")

import meojax as mj
from meojax import kernels
from meojax.cluster import INSTALL, edit_files
from meojax.errors import DSLError, MeojaxError

PROGRAM = """load motion_0
let kick = when right_ankle highest
translate right_ankle up at kick
save motion_1
"""
CLIPS = ("kick", "walk", "run")  # 30 fps, at most 64 frames: one length bucket, one kernel shape


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                  silence_logs=logging.ERROR) as local, distributed.Client(local) as client:
        yield client


@pytest.fixture(scope="module")
def clips(tmp_path_factory):
    """Four .npz clips of one bucket (the DeepMimic kick, walk, run and the first 60 frames of the
    punch) and a broken BVH, in one folder."""
    folder = tmp_path_factory.mktemp("sources")
    for name in CLIPS:
        mj.save(mj.load(f"deepmimic:{name}"), folder / f"{name}.npz")
    mj.save(mj.load("deepmimic:punch")[:60], folder / "punch60.npz")
    (folder / "broken.bvh").write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n")
    return folder


@pytest.fixture(scope="module")
def reference(clips, tmp_path_factory):
    """(sources, folder of outputs, kernel store): the same edit in this process, `apply_many` two
    clips at a time, written by `save_edit`, with the kernel store that the workers then load from."""
    from meojax.engine import apply_many
    from meojax.io.rig import save_edit

    out, cache = tmp_path_factory.mktemp("reference"), tmp_path_factory.mktemp("cache")
    sources = sorted(str(p) for p in clips.glob("*.npz"))
    kernels.enable(cache)
    try:
        motions = [mj.load(s) for s in sources]
        for i, result in apply_many(PROGRAM, motions, infill="spline", most=2):
            save_edit(result, out / Path(sources[i]).with_suffix(".bvh").name, sources[i])
    finally:
        kernels.disable()
    return sources, out, cache


def _same_outputs(sources, out, reference) -> None:
    for source in sources:
        name = Path(source).with_suffix(".bvh").name
        assert (out / name).read_bytes() == (reference / name).read_bytes(), name


def test_a_cluster_edit_is_the_local_edit_reports_the_broken_file_and_a_rerun_skips(cluster, clips, reference, tmp_path):
    sources, expected, cache = reference
    broken, out = str(clips / "broken.bvh"), tmp_path / "out"

    report = edit_files([str(clips / "*")], PROGRAM, out, address=cluster, infill="spline", batch_size=2,
                        cache_dir=cache)
    assert sorted(report.done) == sources and report.batches == 2 and report.workers == 2
    assert list(report.failed) == [broken] and "MOTION" in report.failed[broken]
    assert not report.skipped and report.clips_per_second > 0
    _same_outputs(sources, out, expected)
    assert "4 of 5 clips" in report.summary() and f"{broken}: " in report.summary()

    again = edit_files([str(clips / "*")], PROGRAM, out, address=cluster, infill="spline", batch_size=2,
                       cache_dir=cache)
    assert not again.done and sorted(again.skipped) == sources and list(again.failed) == [broken]
    assert again.batches == 0

    other = edit_files([str(clips / "*")], PROGRAM, out, address=cluster, infill="spline", batch_size=2,
                       cache_dir=cache, seed=1)  # another job: nothing of the first counts as done for it
    assert sorted(other.done) == sources and not other.skipped


def test_the_command_line_edits_on_the_cluster_and_a_rerun_skips(cluster, clips, reference, tmp_path, monkeypatch, capsys):
    from meojax.cli.main import main

    sources, expected, cache = reference
    monkeypatch.setenv("MEOJAX_COMPILE_CACHE", "1")  # the command line's store, which the workers use too
    monkeypatch.setenv("MEOJAX_CACHE_DIR", str(cache))
    program, out = tmp_path / "kick.meo", tmp_path / "out"
    program.write_text(PROGRAM)
    two = sources[:2]  # one batch of two: the shape the reference compiled
    argv = ["edit", *two, str(clips / "broken.bvh"), "-p", str(program), "-o", f"{out}/", "--infill", "spline",
            "--cluster", cluster.scheduler.address, "--quiet"]
    assert main(argv) == 1  # one clip failed
    captured = capsys.readouterr()
    assert "edited 2 of 3 clips on 2 workers" in captured.out and "1 failed" in captured.out
    assert captured.err.strip().startswith(str(clips / "broken.bvh"))
    _same_outputs(two, out, expected)
    assert main(argv) == 1
    assert "edited 0 of 3 clips" in capsys.readouterr().out


def test_a_wrong_program_fails_on_the_client_before_the_cluster_is_reached(clips, tmp_path):
    with pytest.raises(DSLError, match="lft_knee"):  # the address is never dialled
        edit_files([str(clips / "kick.npz")], "load motion_0\nrotate lft_knee flex at end\nsave motion_1\n", tmp_path,
                   address="tcp://127.0.0.1:9")


def test_without_dask_the_error_says_what_to_install(clips, tmp_path, monkeypatch, capsys):
    from meojax.cli.main import main

    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed raises ImportError
    with pytest.raises(MeojaxError, match=r"pip install 'meojax\[cluster\]'"):
        edit_files([str(clips / "kick.npz")], PROGRAM, tmp_path, address="local:2")
    program = tmp_path / "kick.meo"
    program.write_text(PROGRAM)
    assert main(["edit", str(clips / "kick.npz"), "-p", str(program), "-o", f"{tmp_path}/out/", "--cluster", "local:2"]) == 2
    assert capsys.readouterr().err == f"meojax: error: {INSTALL}\n"
