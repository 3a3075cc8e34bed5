"""Packaged model files: what `structure-learning predict --checkpoint` and `--model` load.

A packaged model is a `torch.save`d dict of plain tensors and primitives only, so it loads with
`torch.load(weights_only=True)` and no code from the file ever runs:

    format          "structure-learning-model"
    format_version  1
    model           registry name (structure_learning.models.MODELS), e.g. "transformer"
    model_kwargs    fields of the model's config dataclass
    feature_config  fields of structure_learning.features.FeatureConfig
    input           {"n_frames": T the model was trained on, "k_max": keypoint slots or None}
    state_dict      the network's parameters (no Lightning prefix)
    train_command   the command that trained it, e.g. "python train.py model=transformer"
    metrics         test metrics of that run (metrics.json "test"), fractions in [0, 1]
    card            {"data", "kinematics", "seed", "trainer", "config_id", "run_time_s",
                     "threshold", "source", "exported", "versions"} (what the run said)

`structure-learning export RUN_DIR_OR_CKPT --out FILE.pt` writes one from a training run.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import re
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from structure_learning.inference.readers import InputError

FORMAT = "structure-learning-model"
FORMAT_VERSION = 1
#: the folder packaged models ship in; `--model NAME` loads `NAME.pt` from it
PRETRAINED_DIR = Path(__file__).resolve().parents[1] / "pretrained"


class CheckpointError(InputError):
    """A model file that is not one of ours; the message is one line for people."""


@dataclass
class PackagedModel:
    """A packaged model file's content (see the module docstring for the fields)."""

    model: str
    model_kwargs: dict
    feature_config: dict
    state_dict: dict
    input: dict = field(default_factory=dict)
    train_command: str = ""
    metrics: dict = field(default_factory=dict)
    card: dict = field(default_factory=dict)
    path: str | None = None
    sha256: str | None = None

    def to_dict(self) -> dict:
        return {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "model": self.model,
            "model_kwargs": dict(self.model_kwargs),
            "feature_config": dict(self.feature_config),
            "input": dict(self.input),
            "state_dict": dict(self.state_dict),
            "train_command": self.train_command,
            "metrics": dict(self.metrics),
            "card": dict(self.card),
        }


def sha256_file(path: str | os.PathLike) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def save_packaged(model: PackagedModel, path: str | os.PathLike) -> str:
    """Write `model` to `path` (atomically); returns the file's sha256."""
    import torch

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    content = model.to_dict()
    content["state_dict"] = {k: v.detach().cpu().clone() for k, v in model.state_dict.items()}
    torch.save(content, tmp)
    os.replace(tmp, path)
    return sha256_file(path)


def load_packaged(path: str | os.PathLike) -> PackagedModel:
    """Load and check a packaged model file; CheckpointError (one line) if it is not ours."""
    import torch

    path = Path(path)
    if not path.exists():
        raise CheckpointError(f"checkpoint not found: {path}")
    if path.is_dir():
        raise CheckpointError(f"{path} is a folder; pass a packaged model file (.pt)")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # torch's notes on pickle protocols
            content = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:  # a weights-only load refused something in the file
        raise CheckpointError(
            f"{path} is not a structure-learning model file: it does not load safely (it holds "
            "Python objects besides tensors, which are never loaded); make one with "
            "`structure-learning export`"
        ) from None
    except Exception:  # not a zip or pickle at all, or a truncated one
        raise CheckpointError(
            f"{path} is not a structure-learning model file: it does not load safely (not a "
            "torch file, or truncated); make one with `structure-learning export`"
        ) from None
    return _check_content(content, path)


def _check_content(content, path: Path) -> PackagedModel:
    not_ours = f"{path} is not a structure-learning model file"
    if not isinstance(content, dict) or content.get("format") != FORMAT:
        hint = ""
        if isinstance(content, dict) and "pytorch-lightning_version" in content:
            hint = " (it is a Lightning checkpoint: convert it with `structure-learning export`)"
        raise CheckpointError(f"{not_ours}{hint or '; make one with `structure-learning export`'}")
    version = content.get("format_version")
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise CheckpointError(
            f"{path} has model-file format version {version}; this structure-learning reads "
            f"up to {FORMAT_VERSION}: upgrade the package"
        )
    import torch

    from structure_learning.models import MODELS

    name = content.get("model")
    if name not in MODELS:
        raise CheckpointError(
            f"{path} holds model '{name}', which this structure-learning does not know "
            f"(known: {', '.join(MODELS)})"
        )
    for key in ("model_kwargs", "feature_config", "state_dict"):
        if not isinstance(content.get(key), dict):
            raise CheckpointError(f"{not_ours}: field '{key}' is missing or not a mapping")
    if not all(isinstance(v, torch.Tensor) for v in content["state_dict"].values()):
        raise CheckpointError(f"{not_ours}: its state_dict holds something other than tensors")
    return PackagedModel(
        model=name,
        model_kwargs=dict(content["model_kwargs"]),
        feature_config=dict(content["feature_config"]),
        state_dict=dict(content["state_dict"]),
        input=dict(content.get("input") or {}),
        train_command=str(content.get("train_command", "")),
        metrics=dict(content.get("metrics") or {}),
        card=dict(content.get("card") or {}),
        path=str(path),
        sha256=sha256_file(path),
    )


def pretrained_files() -> dict[str, Path]:
    """Packaged models shipped with the package: name -> file."""
    if not PRETRAINED_DIR.is_dir():
        return {}
    return {p.stem: p for p in sorted(PRETRAINED_DIR.glob("*.pt"))}


# -- training checkpoints: what train.py writes, and evaluate, export and resume read ----------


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


# -- export: a training run's Lightning checkpoint -> a packaged model file ---------------------


def find_best_checkpoint(run_dir: Path) -> Path:
    """The best checkpoint of a training run folder (`checkpoints/best.ckpt` as train.py
    writes it, else the one the ModelCheckpoint callback recorded as best)."""
    folder = run_dir / "checkpoints"
    ckpts = sorted(folder.glob("*.ckpt")) if folder.is_dir() else sorted(run_dir.glob("*.ckpt"))
    if not ckpts:
        raise CheckpointError(
            f"{run_dir} holds no Lightning checkpoint (no checkpoints/*.ckpt): is it the run "
            "folder of `python train.py`?"
        )
    names = {p.name: p for p in ckpts}
    if "best.ckpt" in names:
        return names["best.ckpt"]
    if "last.ckpt" in names:
        last = load_training_checkpoint(names["last.ckpt"])
        for state in (last.get("callbacks") or {}).values():
            best = Path(str(state.get("best_model_path", "")) if isinstance(state, dict) else "")
            if best.name in names and best.name != "last.ckpt":
                return names[best.name]
    others = [p for p in ckpts if p.name != "last.ckpt"]
    if len(others) == 1:
        return others[0]
    if not others:
        return names["last.ckpt"]
    raise CheckpointError(
        f"{run_dir} holds several checkpoints ({', '.join(p.name for p in ckpts)}) and none is "
        "marked best; pass the one to export"
    )


def _one_line(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    return (text[0] if text else type(e).__name__)[:200]


def _plain(value):
    """OmegaConf containers and numpy scalars -> plain Python, recursively."""
    import numpy as np

    if isinstance(value, dict) or type(value).__name__ == "DictConfig":
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)) or type(value).__name__ == "ListConfig":
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _run_facts(run_dir: Path) -> dict:
    """What a run folder says about the run: metrics.json, the train command, T of its data."""
    import json

    facts: dict = {"metrics": {}, "card": {}, "train_command": "", "n_frames": None}
    metrics_file = run_dir / "metrics.json"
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
    overrides = run_dir / ".hydra" / "overrides.yaml"
    if overrides.is_file():
        import yaml

        try:
            args = yaml.safe_load(overrides.read_text()) or []
            facts["train_command"] = " ".join(["python train.py", *map(str, args)])
        except (OSError, yaml.YAMLError):
            pass
    predictions = run_dir / "predictions.h5"
    if predictions.is_file():
        import h5py

        try:
            with h5py.File(predictions, "r") as f:
                facts["n_frames"] = int(f["keypoints"].shape[1])
        except (OSError, KeyError, IndexError):
            pass
    return facts


def export_run(source: str | os.PathLike, out: str | os.PathLike) -> tuple[Path, str]:
    """Package a training run (its folder, or one of its .ckpt files) as a model file.

    Returns (path written, its sha256). CheckpointError (one line) for anything that is not a
    checkpoint of `structure_learning.training.lightning_module.StructureModule`.
    """
    from datetime import datetime, timezone

    source = Path(source)
    if not source.exists():
        raise CheckpointError(f"not found: {source}")
    if source.is_dir():
        run_dir, ckpt = source, find_best_checkpoint(source)
    elif source.suffix == ".ckpt":
        ckpt = source
        run_dir = source.parent.parent if source.parent.name == "checkpoints" else source.parent
    else:
        raise CheckpointError(
            f"{source} is neither a training run folder nor a Lightning checkpoint (.ckpt)"
        )
    content = load_training_checkpoint(ckpt)
    info = content["structure_learning"]
    state = {k[4:]: v for k, v in content["state_dict"].items() if k.startswith("net.")}
    facts = _run_facts(run_dir)
    n_frames = facts["n_frames"]
    packaged = PackagedModel(
        model=str(info["model"]),
        model_kwargs=_plain(info.get("model_kwargs") or {}),
        feature_config=_plain(info.get("features") or {}),
        state_dict=state,
        input={"n_frames": n_frames, "k_max": _plain(info.get("k_max"))},
        train_command=facts["train_command"],
        metrics=_plain(facts["metrics"]),
        card={
            **_plain(facts["card"]),
            "threshold": _plain(info.get("threshold", 0.5)),
            "source": str(ckpt),
            "exported": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        },
    )
    # the file must load back into a working network before it is written
    from structure_learning.features import feature_config
    from structure_learning.models import build_model

    try:
        net = build_model(packaged.model, **packaged.model_kwargs)
        net.load_state_dict(state)
        feature_config(packaged.feature_config)
    except (ValueError, RuntimeError, TypeError, KeyError) as e:
        raise CheckpointError(
            f"{ckpt}: its weights do not rebuild the model: {_one_line(e)}"
        ) from None
    out = Path(out)
    sha = save_packaged(packaged, out)
    load_packaged(out)  # what predict will do
    return out, sha
