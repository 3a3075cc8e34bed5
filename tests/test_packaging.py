"""The packaging works: packages import, the console script runs, and the wheel works from
anywhere once installed (the generator reads conf/ and the scene template from it)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import structure_learning


def test_packages_import():
    import arms  # noqa: F401

    assert structure_learning.__version__ != "0.0.0+unknown"


def _script() -> list[str]:
    exe = shutil.which("structure-learning")
    if exe is None:  # fall back to the venv next to this interpreter
        exe = str(Path(sys.executable).with_name("structure-learning"))
    return [exe]


def test_console_script_version():
    out = subprocess.run(_script() + ["--version"], capture_output=True, text=True, check=True)
    assert structure_learning.__version__ in out.stdout


def test_console_script_help():
    out = subprocess.run(_script() + ["--help"], capture_output=True, text=True, check=True)
    assert "usage: structure-learning" in out.stdout


ROOT = Path(__file__).resolve().parents[1]
#: what a source distribution holds (MANIFEST.in and the packages): the wheel is built from these
SOURCES = ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md", "arms", "structure_learning")
SHARED = ("conf", "mjcf_templates")


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> dict:
    """The wheel of a copy of the sources, installed without dependencies into a folder that
    is put first on PYTHONPATH; commands run from an empty folder elsewhere."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    skip = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for name in SOURCES + SHARED:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name, ignore=skip)
        else:
            shutil.copy2(ROOT / name, src / name)
    pip = [sys.executable, "-m", "pip", "-q", "--disable-pip-version-check"]
    build = [*pip, "wheel", "--no-deps", "--no-build-isolation", "-w", str(tmp / "dist"), str(src)]
    subprocess.run(build, check=True, capture_output=True, timeout=300)
    (wheel,) = (tmp / "dist").glob("structure_learning-*.whl")
    target = tmp / "site"
    install = [*pip, "install", "--no-deps", "--target", str(target), str(wheel)]
    subprocess.run(install, check=True, capture_output=True, timeout=300)
    work = tmp / "work"
    work.mkdir()
    env = {**os.environ, "PYTHONPATH": str(target), "MUJOCO_GL": "osmesa"}
    return {"target": target, "work": work, "env": env}


def _run(installed: dict, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, *args],
        cwd=installed["work"],
        env=installed["env"],
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_the_installed_wheel_carries_conf_and_the_scene_template(installed):
    r = _run(installed, "-c", "import arms, arms.build; print(arms.__file__, arms.build.TEMPLATE)")
    assert r.returncode == 0, r.stderr
    package, template = map(Path, r.stdout.split())
    assert package.is_relative_to(installed["target"]), "the source tree was imported"
    assert template == installed["target"] / "arms" / "mjcf_templates" / "scene.xml"
    assert template.is_file() and (installed["target"] / "arms" / "conf" / "arms.yaml").is_file()


def test_the_generator_runs_from_the_installed_wheel(installed):
    r = _run(installed, "-m", "arms", "list")
    assert r.returncode == 0 and "chain3/tip 3 4" in r.stdout.splitlines(), r.stderr
    out = installed["work"] / "one.h5"
    r = _run(
        installed,
        "-m",
        "arms",
        "dataset=fixed",
        "dataset.families=[chain3]",
        "episodes_per_structure=1",
        "workers=1",
        "progress=false",
        f"out={out}",
    )
    assert r.returncode == 0, r.stderr
    import h5py

    with h5py.File(out) as f:
        assert f["keypoints"].shape[0] == 1 and f.attrs["schema_version"] >= 1
    r = _run(installed, "-m", "arms", "--help")
    assert r.returncode == 0 and "\ndataset: bodies, dynamic, fixed," in r.stdout, r.stderr
    r = _run(installed, "-m", "arms", "dataset=nope")
    assert r.returncode == 2 and "choose one of: bodies, dynamic, fixed" in r.stderr, r.stderr


def test_predict_runs_from_the_installed_wheel(installed):
    t = np.linspace(0, 1, 120)[:, None]
    x = np.stack([np.cos(3 * t + np.arange(4)), np.sin(2 * t + np.arange(4))], -1)
    np.save(installed["work"] / "k.npy", x)
    r = _run(installed, "-m", "structure_learning.inference.cli", "predict", "k.npy")
    assert r.returncode == 0 and "relational" in r.stdout, r.stderr
