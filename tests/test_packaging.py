"""The packaging works: packages import, the console script runs."""

import shutil
import subprocess
import sys

import structure_learning


def test_packages_import():
    import arms  # noqa: F401

    assert structure_learning.__version__ != "0.0.0+unknown"


def _script() -> list[str]:
    exe = shutil.which("structure-learning")
    if exe is None:  # fall back to the venv next to this interpreter
        exe = str(__import__("pathlib").Path(sys.executable).with_name("structure-learning"))
    return [exe]


def test_console_script_version():
    out = subprocess.run(_script() + ["--version"], capture_output=True, text=True, check=True)
    assert structure_learning.__version__ in out.stdout


def test_console_script_help():
    out = subprocess.run(_script() + ["--help"], capture_output=True, text=True, check=True)
    assert "usage: structure-learning" in out.stdout
