"""The run directory: what a training run writes, and how everything else reads it back.

One home for the format (docs/CONTRACTS.md lists the keys), used by training (writes it),
robustness evaluation and the report (read it: `find_runs`, `read_predictions`) and export
(packages its best checkpoint):

    <run dir>/config.yaml            the resolved config (CONFIG)
    <run dir>/metrics.json           test metrics and the run's facts (METRICS; RUN_KEYS at least)
    <run dir>/predictions.h5         per test episode: probabilities and ground truth (PREDICTIONS)
    <run dir>/checkpoints/best.ckpt  Lightning checkpoints (CHECKPOINTS, BEST, LAST), each with a
                                     `structure_learning` block (CHECKPOINT_BLOCK_KEYS)

Checkpoints are only ever loaded with `torch.load(weights_only=True)` (`load_training_checkpoint`,
and `checkpoint_globals` around Lightning's own loads), so no code from a file runs. Also the
config id that groups runs differing only by seed. No Lightning here: torch is imported when a
checkpoint is read.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import re
import subprocess
import warnings
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import h5py
import numpy as np
from omegaconf import DictConfig, OmegaConf

from structure_learning.inference.readers import InputError

CONFIG = "config.yaml"
METRICS = "metrics.json"
PREDICTIONS = "predictions.h5"
CHECKPOINTS = "checkpoints"
BEST = "best.ckpt"
LAST = "last.ckpt"
OVERRIDES = ".hydra/overrides.yaml"
#: the keys of metrics.json in order; TRAINING_KEYS of the kind of run come after episode_counts
METRICS_KEYS = (
    "model",
    "data",
    "kinematics",
    "seed",
    "config_id",
    "trainer",
    "corrupt",
    "threshold",
    "test",
    "test_counts",
    "per_family_f1",
    "per_substructure_f1",
    "per_n_keypoints_f1",
    "per_n_objects_f1",
    "miss_rate_by_length",
    "val_threshold",
    "pair_counts",
    "episode_counts",
    "dataset",
    "run_time_s",
    "versions",
    "git_commit",
)
TRAINING_KEYS = {
    "trained": ("history", "best_val_f1", "best_epoch", "best_checkpoint", "epochs"),
    "checkpoint": ("history", "best_val_f1", "evaluated_checkpoint", "epochs"),
    "physics": ("history", "best_val_f1", "cv_threshold", "epochs"),
}
#: what a metrics.json must hold to count as a training run (and to be put in a table cell)
RUN_KEYS = ("model", "data", "kinematics", "seed", "config_id")
#: the `structure_learning` block every checkpoint of StructureModule carries
CHECKPOINT_BLOCK_KEYS = (
    "model",
    "model_kwargs",
    "level",
    "inputs",
    "features",
    "k_max",
    "threshold",
)
#: the per-test-episode arrays of predictions.h5, and its attributes
PREDICTION_ARRAYS = (
    "probs",
    "adjacency",
    "n_keypoints",
    "object_id",
    "links",
    "link_mean_length",
    "structure",
    "substructure",
    "episode",
    "keypoints",
)
PREDICTION_ATTRS = ("model", "data", "kinematics", "seed", "dataset", "threshold")


class CheckpointError(InputError):
    """A training checkpoint (.ckpt) that is not one of ours; the message is one line."""


# -- writing: config id, versions, metrics.json, predictions.h5 --------------------------------

#: top-level config keys that do not change what a run computes (or only its seed)
#: (and `checkpoint`: an evaluated checkpoint's seed is in its path; `init`: the file's content
#: counts, not where it lies)
CONFIG_ID_EXCLUDE = ("seed", "paths", "hydra", "resume", "checkpoint", "records", "init")


def config_id(cfg: DictConfig) -> str:
    """12 hex digits: hash of the resolved config without the keys of CONFIG_ID_EXCLUDE, and
    with the sha256 of the `init=` file a training starts from, where one is given."""
    c = OmegaConf.create(OmegaConf.to_container(cfg, resolve=False))
    OmegaConf.set_struct(c, False)
    for key in list(c.get("paths") or {}):
        c.paths[key] = f"<paths.{key}>"  # keep interpolations resolvable, values neutral
    c.seed = 0
    c.pop("hydra", None)
    d = OmegaConf.to_container(c, resolve=True)
    for key in CONFIG_ID_EXCLUDE:
        d.pop(key, None)
    if cfg.get("init"):
        from hydra.utils import to_absolute_path

        init = Path(to_absolute_path(str(cfg.init)))
        d["init_sha256"] = _sha256(init) if init.is_file() else str(cfg.init)
    text = json.dumps(d, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def git_commit() -> str | None:
    """The commit of the repository this package runs from, with "-dirty" when tracked files
    differ from it; None outside a git checkout (an installed wheel)."""
    root = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True
        )
        if head.returncode != 0:
            return None
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
        )
    except OSError:
        return None
    return head.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


# -- run records: the small committed trace of a run (`records=DIR`) ---------------------------


def record_path(
    records: str | Path, model: str, data: str, kinematics: str, cid: str, seed
) -> Path:
    """<records>/<data>-<kinematics>-<model>-<config id>/seed<seed>: one folder per run, holding
    its resolved config (without paths and hydra) and its metrics.json."""
    return Path(records) / f"{data}-{kinematics}-{model}-{cid}" / f"seed{int(seed)}"


def write_record(records: str | Path, cfg: DictConfig, metrics: dict) -> Path:
    """Copy a finished run's config and metrics into its record folder (a few KB)."""
    folder = record_path(
        records, metrics["model"], metrics["data"], metrics["kinematics"],
        metrics["config_id"], metrics["seed"],
    )  # fmt: skip
    folder.mkdir(parents=True, exist_ok=True)
    c = OmegaConf.to_container(cfg, resolve=True)
    for key in ("paths", "hydra"):
        c.pop(key, None)
    (folder / CONFIG).write_text(OmegaConf.to_yaml(OmegaConf.create(c)))
    write_metrics(folder / METRICS, metrics)  # last: a record with metrics.json is complete
    return folder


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


def read_predictions(
    path: str | Path, names: Sequence[str], rows: Sequence[int] | None = None
) -> dict[str, np.ndarray]:
    """The arrays `names` of a predictions.h5 (strings decoded), only the rows `rows` (episode
    rows of the file, any order) where given, plus its attrs `threshold` and `dataset`."""
    out: dict[str, np.ndarray] = {}
    with h5py.File(path, "r") as f:
        for name in names:
            if rows is None:
                a = f[name][()]
            else:  # HDF5 reads increasing rows; give them back in the order asked
                order = np.asarray(rows, dtype=np.int64)
                unique, back = np.unique(order, return_inverse=True)
                a = f[name][unique.tolist()][back] if len(order) else f[name][:0]
            if a.dtype.kind in "OS":
                a = np.array([s.decode() if isinstance(s, bytes) else s for s in a], dtype=object)
            out[name] = a
        out["threshold"] = np.float64(f.attrs.get("threshold", 0.5))
        out["dataset"] = str(f.attrs.get("dataset", ""))
    return out


# -- checkpoints: loaded with weights only --------------------------------------------------


def _library_globals() -> list:
    """The only classes a training checkpoint may hold besides tensors and plain Python: the
    pieces of a NumPy array and scalar. Checkpoints written before the RNG state was stored as
    plain lists hold NumPy's RNG state (a uint32 array) and NumPy floats; these classes rebuild
    data only, never call anything else."""
    import numpy as np

    try:
        from numpy._core import multiarray
    except ImportError:  # numpy < 2
        from numpy.core import multiarray
    return [
        np.ndarray,
        np.dtype,
        multiarray._reconstruct,
        multiarray.scalar,
        np.dtypes.UInt32DType,
        np.dtypes.Float64DType,
    ]


@contextmanager
def checkpoint_globals():
    """Around Lightning's own `weights_only=True` loads (resume, testing the best checkpoint):
    allow `_library_globals()` and nothing else."""
    import torch

    with torch.serialization.safe_globals(_library_globals()):
        yield


def load_training_checkpoint(path: str | os.PathLike) -> dict:
    """A Lightning checkpoint of StructureModule, loaded with `torch.load(weights_only=True)`,
    so no code from the file runs; CheckpointError (one line naming the file) for a missing,
    truncated or foreign file, or one that holds anything but tensors and plain Python."""
    import torch

    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist")
    try:
        with checkpoint_globals(), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            content = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:  # a weights-only load refused something in the file
        found = re.search(r"GLOBAL (\S+)", str(e))
        what = f"'{found.group(1)}'" if found else "a Python object"
        raise CheckpointError(
            f"checkpoint {path} is not one of structure-learning's training: it holds {what}, "
            "which is never loaded"
        ) from None
    except Exception:  # not a zip or pickle at all, or a truncated one
        raise CheckpointError(
            f"checkpoint {path} cannot be read: not a torch checkpoint, or truncated"
        ) from None
    info = content.get("structure_learning") if isinstance(content, dict) else None
    if not isinstance(info, dict) or not isinstance(content.get("state_dict"), dict):
        raise CheckpointError(
            f"checkpoint {path} is not one of structure-learning's training "
            "(it has no 'structure_learning' entry)"
        )
    if not isinstance(info.get("model"), str) or not isinstance(info.get("model_kwargs"), dict):
        raise CheckpointError(f"checkpoint {path}: its 'structure_learning' entry is incomplete")
    if not all(isinstance(v, torch.Tensor) for v in content["state_dict"].values()):
        raise CheckpointError(f"checkpoint {path}: its state_dict holds something besides tensors")
    return content


def find_best_checkpoint(run_dir: Path) -> Path:
    """The best checkpoint of a training run folder (`checkpoints/best.ckpt` as train.py
    writes it, else the one the ModelCheckpoint callback recorded as best)."""
    folder = run_dir / CHECKPOINTS
    ckpts = sorted(folder.glob("*.ckpt")) if folder.is_dir() else sorted(run_dir.glob("*.ckpt"))
    if not ckpts:
        raise CheckpointError(
            f"{run_dir} holds no Lightning checkpoint (no checkpoints/*.ckpt): is it the run "
            "folder of `python train.py`?"
        )
    names = {p.name: p for p in ckpts}
    if BEST in names:
        return names[BEST]
    if LAST in names:
        last = load_training_checkpoint(names[LAST])
        for state in (last.get("callbacks") or {}).values():
            best = Path(str(state.get("best_model_path", "")) if isinstance(state, dict) else "")
            if best.name in names and best.name != LAST:
                return names[best.name]
    others = [p for p in ckpts if p.name != LAST]
    if len(others) == 1:
        return others[0]
    if not others:
        return names[LAST]
    raise CheckpointError(
        f"{run_dir} holds several checkpoints ({', '.join(p.name for p in ckpts)}) and none is "
        "marked best; pass the one to export"
    )


def checkpoint_block(**values) -> dict:
    """The `structure_learning` block of a checkpoint (CHECKPOINT_BLOCK_KEYS, no others)."""
    if set(values) != set(CHECKPOINT_BLOCK_KEYS):
        raise ValueError(f"a checkpoint block has exactly the keys {CHECKPOINT_BLOCK_KEYS}")
    return {k: values[k] for k in CHECKPOINT_BLOCK_KEYS}


def net_state_dict(checkpoint: dict) -> dict:
    """The plain model's weights from a Lightning checkpoint of StructureModule."""
    return {k[4:]: v for k, v in checkpoint["state_dict"].items() if k.startswith("net.")}


def load_net(path, map_location="cpu"):
    """(model in eval mode, the checkpoint's `structure_learning` block) from a checkpoint;
    CheckpointError (one line) for a file that is not one."""
    from structure_learning.models import build_model

    ckpt = load_training_checkpoint(path)
    info = ckpt["structure_learning"]
    net = build_model(info["model"], **info["model_kwargs"])
    net.load_state_dict(net_state_dict(ckpt))
    return net.to(map_location).eval(), info


# -- reading: runs, and what a run folder says about itself -----------------------------------


class RunError(ValueError):
    """A metrics.json that cannot be read as a training run; the message is one line."""


@dataclass
class Run:
    """One finished training run: its directory and the contents of its metrics.json."""

    path: Path
    metrics: dict

    @property
    def key(self) -> tuple[str, str, str, str]:
        """(model, data, kinematics, config_id): runs differing only by seed share it."""
        m = self.metrics
        return (str(m["model"]), str(m["data"]), str(m["kinematics"]), str(m["config_id"]))

    @property
    def seed(self) -> int:
        return int(self.metrics["seed"])

    @property
    def predictions(self) -> Path | None:
        p = self.path / PREDICTIONS
        return p if p.is_file() else None

    def dataset(self) -> str | None:
        """The dataset file the run was tested on (metrics.json or predictions.h5), if known."""
        if self.metrics.get("dataset"):
            return str(self.metrics["dataset"])
        if self.predictions is None:
            return None
        try:
            with h5py.File(self.predictions, "r") as f:
                value = f.attrs.get("dataset")
        except OSError:
            return None
        return None if value is None else str(value)


def load_run(metrics_path: Path) -> Run:
    """Read one metrics.json; raises RunError when it lacks the fields a cell needs."""
    try:
        metrics = json.loads(metrics_path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise RunError(f"{metrics_path} is not readable JSON ({err})") from None
    if not isinstance(metrics, dict):
        raise RunError(f"{metrics_path} does not hold a JSON object")
    missing = [k for k in RUN_KEYS if k not in metrics]
    if missing:
        raise RunError(f"{metrics_path} lacks {', '.join(missing)}; it is not a training run")
    return Run(path=metrics_path.parent, metrics=metrics)


def find_runs(dirs: Sequence[str | os.PathLike]) -> tuple[list[Run], list[str]]:
    """Every run under `dirs` (searched recursively), and one-line notes on files skipped."""
    runs, notes = [], []
    seen: set[Path] = set()
    for d in dirs:
        d = Path(d)
        if not d.exists():
            continue
        paths = [d] if d.is_file() else sorted(d.rglob(METRICS))
        for p in paths:
            p = p.resolve()
            if p in seen:
                continue
            seen.add(p)
            try:
                runs.append(load_run(p))
            except RunError as err:
                notes.append(str(err))
    return runs, notes


def run_facts(run_dir: Path) -> dict:
    """What a run folder says about the run: metrics.json, the train command, T of its data."""
    facts: dict = {"metrics": {}, "card": {}, "train_command": "", "n_frames": None}
    metrics_file = run_dir / METRICS
    if metrics_file.is_file():
        try:
            m = json.loads(metrics_file.read_text())
        except (OSError, ValueError):
            m = {}
        facts["metrics"] = dict(m.get("test") or {})
        keys = ("data", "kinematics", "seed", "trainer", "config_id", "run_time_s")
        facts["card"] = {k: m[k] for k in keys if k in m}
        if "versions" in m:
            facts["card"]["versions"] = m["versions"]
        if isinstance(m.get("threshold"), (int, float)):  # the cut its test metrics used
            facts["threshold"] = float(m["threshold"])
    overrides = run_dir / OVERRIDES
    if overrides.is_file():
        import yaml

        try:
            args = yaml.safe_load(overrides.read_text()) or []
            facts["train_command"] = " ".join(["python train.py", *map(str, args)])
        except (OSError, yaml.YAMLError):
            pass
    predictions = run_dir / PREDICTIONS
    if predictions.is_file():
        try:
            with h5py.File(predictions, "r") as f:
                facts["n_frames"] = int(f["keypoints"].shape[1])
        except (OSError, KeyError, IndexError):
            pass
    return facts
