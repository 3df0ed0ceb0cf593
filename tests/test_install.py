"""Install: meojax built as a user gets it (sdist, then a wheel from the sdist, as `python -m build`
does), installed into a fresh virtual environment and run from a folder outside the checkout. The
grammar, the DeepMimic clips, the weights and the studio's page must come from the installed
package, not the checkout.

Marked `install`. It builds offline with this environment's setuptools (`--no-build-isolation`);
the fresh environment has no packages of its own: a .pth file lends it this environment's
site-packages for the dependencies, whose own .pth files (the editable install's finder among
them) Python does not read there, so the checkout's meojax cannot be imported from it."""

import shutil
import site
import subprocess
import sys
import sysconfig
import tarfile
import zipfile
from pathlib import Path

import pytest
from _shared import xla_flags

pytestmark = pytest.mark.install

REPO = Path(__file__).resolve().parents[1]
SOURCE = ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md", "LICENSE", "grammar", "meojax")
"""What the build reads: the files git tracks at the top, and the package."""
CLIPS = ("walk", "run", "jump", "kick", "spinkick", "punch", "backflip", "cartwheel", "crawl", "dance_a",
         "dance_b", "spin", "roll", "getup_facedown", "getup_faceup")


def _run(argv, **kw):
    done = subprocess.run([str(a) for a in argv], capture_output=True, text=True, timeout=600, **kw)
    assert done.returncode == 0, f"{' '.join(map(str, argv))} exited {done.returncode}:\n{done.stdout[-2000:]}\n{done.stderr[-3000:]}"
    return done


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel, built from an sdist of a copy of the working tree (the checkout gets no build/)."""
    import setuptools

    if int(setuptools.__version__.split(".")[0]) < 77:  # pyproject.toml's build-system requires
        pytest.skip(f"needs setuptools>=77 to build offline (this environment has {setuptools.__version__}): "
                    "pip install -e '.[test]' again")
    tmp = tmp_path_factory.mktemp("build")
    src = tmp / "src"
    src.mkdir()
    for name in SOURCE:
        if (REPO / name).is_dir():
            shutil.copytree(REPO / name, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
        else:
            shutil.copy2(REPO / name, src / name)
    dist = tmp / "dist"
    sdist = _run([sys.executable, "-c", "import sys; from setuptools import build_meta as b; print(b.build_sdist(sys.argv[1]))",
                  dist], cwd=src).stdout.split()[-1]
    with tarfile.open(dist / sdist) as tf:
        tf.extractall(tmp / "unpacked", filter="data")
    (unpacked,) = (tmp / "unpacked").iterdir()
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index", "-q", "-w", dist, unpacked])
    (whl,) = dist.glob("meojax-*.whl")
    return whl


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> Path:
    """A fresh virtual environment with the wheel installed (no index, no dependencies: those are
    this environment's, lent through a .pth file); its `bin/` folder."""
    env = tmp_path_factory.mktemp("env") / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", env])
    purelib = Path(_run([env / "bin" / "python", "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"]).stdout.strip())
    lent = [p for p in dict.fromkeys([sysconfig.get_path("purelib"), sysconfig.get_path("platlib"), *site.getsitepackages()])
            if Path(p).is_dir()]
    (purelib / "_meojax_test_dependencies.pth").write_text("".join(f"{p}\n" for p in lent))
    check = "import importlib.util as u, sys; import lark; sys.exit(u.find_spec('meojax') is not None)"
    _run([env / "bin" / "python", "-c", check], cwd=env)  # the dependencies are there, meojax is not yet
    _run([sys.executable, "-m", "pip", "--python", env / "bin" / "python", "install", "--no-deps", "--no-index", "-q", wheel])
    return env / "bin"


@pytest.fixture
def elsewhere(tmp_path) -> tuple[Path, dict]:
    """A folder outside the checkout holding kick_higher.meo, and an environment for the commands."""
    import os

    shutil.copy(REPO / "experiments" / "programs" / "kick_higher.meo", tmp_path / "kick_higher.meo")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "MEOJAX_", "VIRTUAL_ENV"))}
    env.update(MEOJAX_COMPILE_CACHE="0", MEOJAX_CACHE_DIR=str(tmp_path / "cache"), XLA_FLAGS=xla_flags())
    return tmp_path, env


def test_the_wheel_carries_the_grammar_the_clips_and_their_licences(wheel):
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        assert z.read("meojax/language/meo.lark") == (REPO / "grammar" / "meo.lark").read_bytes()
        for clip in CLIPS:
            assert z.read(f"meojax/io/data/deepmimic/humanoid3d_{clip}.txt") == \
                (REPO / "meojax" / "io" / "data" / "deepmimic" / f"humanoid3d_{clip}.txt").read_bytes(), clip
        assert "zlib license" in z.read("meojax/io/data/deepmimic/LICENSE").decode()
        licences = {n.split("/licenses/", 1)[1] for n in names if "/licenses/" in n}
    assert {"LICENSE", "meojax/io/data/deepmimic/LICENSE"} <= licences
    assert "meojax/io/data/deepmimic/humanoid.urdf" in names
    assert {"meojax/infill/weights/infill.msgpack", "meojax/infill/weights/infill.json",
            "meojax/studio/static/index.html", "meojax/studio/static/favicon.svg",
            "meojax/studio/static/vendor/three/three.module.min.js"} <= names
    assert not any(n.startswith(("grammar/", "tests/", "experiments/")) for n in names)


def test_the_installed_package_is_imported_not_the_checkout(installed, elsewhere):
    cwd, env = elsewhere
    code = ("import meojax, meojax.language.parser as p, meojax.io.deepmimic as d, meojax.infill.checkpoint as c;"
            "print(meojax.__file__, p.GRAMMAR_PATH, d._find_data(), c.WEIGHTS_DIR, sep='\\n')")
    paths = _run([installed / "python", "-c", code], cwd=cwd, env=env).stdout.split("\n")[:4]
    root = installed.parent.resolve()
    for path in paths:
        assert Path(path).resolve().is_relative_to(root), (path, root)
    assert Path(paths[1]).name == "meo.lark" and Path(paths[1]).parent.name == "language"


def test_meojax_explain_runs_outside_the_checkout(installed, elsewhere):
    cwd, env = elsewhere
    done = _run([installed / "meojax", "explain", "deepmimic:kick", "-p", "kick_higher.meo"], cwd=cwd, env=env)
    assert "right_ankle" in done.stdout, done.stdout


def test_meojax_edit_runs_outside_the_checkout(installed, elsewhere):
    cwd, env = elsewhere
    _run([installed / "meojax", "edit", "deepmimic:kick", "-p", "kick_higher.meo", "-o", "out.bvh", "--infill", "spline",
          "--quiet"], cwd=cwd, env=env)
    out = cwd / "out.bvh"
    assert out.is_file() and out.read_text().startswith("HIERARCHY")
