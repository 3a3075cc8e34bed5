"""Dataset generator: random planar and spatial MJCF arms tracked by IK in MuJoCo, seen in world
coordinates or through a camera (`arms.camera`), recorded to HDF5."""

from pathlib import Path

from arms.gl import choose_backend

choose_backend()  # before any module of the package imports mujoco

__all__ = ["help_groups", "shared_dir"]

_HERE = Path(__file__).resolve().parent


def shared_dir(name: str) -> Path:
    """The folder `conf` or `mjcf_templates`. Their one source is the repository's top level;
    a wheel carries a copy inside this package (setup.py), which an installed package reads."""
    for folder in (_HERE / name, _HERE.parent / name):
        if folder.is_dir():
            return folder
    raise FileNotFoundError(f"{name}/ is neither in {_HERE} nor in {_HERE.parent}")


def help_groups(*groups: str) -> str:
    """`group: option, option` lines of `groups` in the Hydra app being composed: the
    `${help_groups:...}` resolver in the --help templates of conf/arms.yaml and conf/train.yaml,
    which share conf/ and list only their own groups."""
    from hydra.core.global_hydra import GlobalHydra

    if not GlobalHydra.instance().is_initialized():  # resolved outside a Hydra app
        return ", ".join(groups)
    loader = GlobalHydra.instance().config_loader()
    return "\n".join(f"{g}: {', '.join(loader.get_group_options(g))}" for g in groups)
