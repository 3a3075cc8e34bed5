"""Dataset generator: random planar MJCF arms tracked by IK in MuJoCo, recorded to HDF5."""

from pathlib import Path

__all__ = ["shared_dir"]

_HERE = Path(__file__).resolve().parent


def shared_dir(name: str) -> Path:
    """The folder `conf` or `mjcf_templates`. Their one source is the repository's top level;
    a wheel carries a copy inside this package (setup.py), which an installed package reads."""
    for folder in (_HERE / name, _HERE.parent / name):
        if folder.is_dir():
            return folder
    raise FileNotFoundError(f"{name}/ is neither in {_HERE} nor in {_HERE.parent}")
