"""What a training run writes next to its checkpoints: metrics.json and predictions.h5
(formats in docs/CONTRACTS.md), and the config id that groups runs differing only by seed."""

from __future__ import annotations

import hashlib
import json
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import h5py
import numpy as np
from omegaconf import DictConfig, OmegaConf

#: top-level config keys that do not change what a run computes (or only its seed)
CONFIG_ID_EXCLUDE = ("seed", "paths", "hydra", "resume")
INACTIVE_UNLESS_SET = ("corrupt", "augment")
DATA_OPTION_KEYS = (
    "noise",
    "missing",
    "drop_frames",
    "n_frames",
    "similarity",
    "remove",
    "merge",
)


def config_id(cfg: DictConfig) -> str:
    """12 hex digits: hash of the resolved config without seed, paths, hydra and resume."""
    c = OmegaConf.create(OmegaConf.to_container(cfg, resolve=False))
    OmegaConf.set_struct(c, False)
    for key in list(c.get("paths") or {}):
        c.paths[key] = f"<paths.{key}>"  # keep interpolations resolvable, values neutral
    c.seed = 0
    c.pop("hydra", None)
    d = OmegaConf.to_container(c, resolve=True)
    for key in CONFIG_ID_EXCLUDE:
        d.pop(key, None)
    for key in INACTIVE_UNLESS_SET:  # runs from before these options keep their id
        group = d.get(key) or {}
        if isinstance(group.get("camera"), dict) and not group["camera"].get("enabled"):
            group.pop("camera")  # a camera that is off (the default) changes nothing
        if not group.get("camera") and not any(group.get(k) for k in DATA_OPTION_KEYS):
            d.pop(key, None)
    d.pop("checkpoint", None)  # an evaluated checkpoint's seed is in its path
    text = json.dumps(d, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def versions() -> dict[str, str]:
    out = {}
    for name, dist in [
        ("structure_learning", "structure-learning"),
        ("torch", "torch"),
        ("lightning", "lightning"),
        ("torchmetrics", "torchmetrics"),
        ("numpy", "numpy"),
        ("mujoco", "mujoco"),
    ]:
        try:
            out[name] = version(dist)
        except PackageNotFoundError:
            out[name] = None
    return out


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x


def write_metrics(path: str | Path, metrics: dict) -> Path:
    path = Path(path)
    path.write_text(json.dumps(_jsonable(metrics), indent=2) + "\n")
    return path


def write_predictions(path: str | Path, arrays: dict[str, np.ndarray], attrs: dict) -> Path:
    """One row per test episode; string arrays are stored as HDF5 strings."""
    path = Path(path)
    with h5py.File(path, "w") as f:
        for name, a in arrays.items():
            a = np.asarray(a)
            if a.dtype == object or a.dtype.kind in "US":
                f.create_dataset(name, data=np.asarray(a, dtype=object), dtype=h5py.string_dtype())
            else:
                f.create_dataset(name, data=a, compression="gzip" if a.size > 4096 else None)
        for key, value in attrs.items():
            f.attrs[key] = value
    return path
