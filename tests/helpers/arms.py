"""Helpers of the arms tests: compose the generator config, make small files, hash them."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir

from arms.dataset import generate_dataset

CONF = str(Path(__file__).resolve().parents[2] / "conf")
SMALL = ["episodes_per_structure=2", "T=40", "workers=1", "progress=false"]


def arms_config(*overrides: str):
    """The generator config composed as `python -m arms` composes it."""
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose(config_name="arms", overrides=list(overrides))


def make(path: Path, *overrides: str) -> Path:
    return generate_dataset(arms_config(*SMALL, f"out={path}", *overrides), quiet=True)


def file_hash(path: Path) -> str:
    """Hash of every array and split of a dataset file."""
    import h5py

    h = hashlib.sha256()

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            h.update(name.encode())
            a = obj[()]
            h.update(
                repr(a.tolist()).encode()
                if a.dtype.kind == "O"
                else np.ascontiguousarray(a).tobytes()
            )

    with h5py.File(path, "r") as f:
        f.visititems(visit)
    return h.hexdigest()
