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

`structure-learning export RUN_DIR_OR_CKPT --out FILE.pt` writes one from a training run;
`structure-learning join PLANAR.pt PROJECTED.pt [--spatial SPATIAL.pt] --out FILE.pt` joins
relational files into one with `projected: true` (the second file's weights under `projected.`,
its facts in card["projected"]) and, with a third, `spatial: true` (under `spatial.`, facts in
card["spatial"]).
"""

from __future__ import annotations

import hashlib
import os
import pickle
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from structure_learning.inference.readers import InputError
from structure_learning.training.runs import (
    CHECKPOINTS,
    CheckpointError,
    find_best_checkpoint,
    load_training_checkpoint,
    net_state_dict,
    run_facts,
)

FORMAT = "structure-learning-model"
FORMAT_VERSION = 1
#: the folder packaged models ship in; `--model NAME` loads `NAME.pt` from it
PRETRAINED_DIR = Path(__file__).resolve().parents[1] / "pretrained"


class ModelFileError(InputError):
    """A packaged model file (.pt) that is not one of ours; the message is one line for people.
    (A Lightning checkpoint (.ckpt) that is not one of ours is `training.runs.CheckpointError`.)"""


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
    """Write `model` to `path` (atomically); returns the file's sha256. The bytes depend on
    the model alone: serialised in memory first, since `torch.save` to a file names the
    archive's folder after it (here a temporary name with the process id)."""
    import io

    import torch

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    content = model.to_dict()
    content["state_dict"] = {k: v.detach().cpu().clone() for k, v in model.state_dict.items()}
    buffer = io.BytesIO()
    torch.save(content, buffer)
    tmp.write_bytes(buffer.getvalue())
    os.replace(tmp, path)
    return sha256_file(path)


def load_packaged(path: str | os.PathLike) -> PackagedModel:
    """Load and check a packaged model file; ModelFileError (one line) if it is not ours."""
    import torch

    path = Path(path)
    if not path.exists():
        raise ModelFileError(f"checkpoint not found: {path}")
    if path.is_dir():
        raise ModelFileError(f"{path} is a folder; pass a packaged model file (.pt)")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # torch's notes on pickle protocols
            content = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:  # a weights-only load refused something in the file
        raise ModelFileError(
            f"{path} is not a structure-learning model file: it does not load safely (it holds "
            "Python objects besides tensors, which are never loaded); make one with "
            "`structure-learning export`"
        ) from None
    except Exception:  # not a zip or pickle at all, or a truncated one
        raise ModelFileError(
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
        raise ModelFileError(f"{not_ours}{hint or '; make one with `structure-learning export`'}")
    version = content.get("format_version")
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise ModelFileError(
            f"{path} has model-file format version {version}; this structure-learning reads "
            f"up to {FORMAT_VERSION}: upgrade the package"
        )
    import torch

    from structure_learning.models import MODELS

    name = content.get("model")
    if name not in MODELS:
        raise ModelFileError(
            f"{path} holds model '{name}', which this structure-learning does not know "
            f"(known: {', '.join(MODELS)})"
        )
    for key in ("model_kwargs", "feature_config", "state_dict"):
        if not isinstance(content.get(key), dict):
            raise ModelFileError(f"{not_ours}: field '{key}' is missing or not a mapping")
    if not all(isinstance(v, torch.Tensor) for v in content["state_dict"].values()):
        raise ModelFileError(f"{not_ours}: its state_dict holds something other than tensors")
    return PackagedModel(
        model=name,
        model_kwargs=dict(content["model_kwargs"]),
        feature_config={**FEATURES_BEFORE_THEIR_FIELD, **content["feature_config"]},
        state_dict=dict(content["state_dict"]),
        input=dict(content.get("input") or {}),
        train_command=str(content.get("train_command", "")),
        metrics=dict(content.get("metrics") or {}),
        card=dict(content.get("card") or {}),
        path=str(path),
        sha256=sha256_file(path),
    )


#: data files that the runs behind a shipped file read under another name than the one the
#: repository's recipe gave them (`make default-model`): sha256 of the shipped file -> {name in
#: its record: name of the recipe}. The joined relational.pt of 2026-12-18: its planar run read
#: default_mix.h5 as mix_D.h5, its projected run default_mix_projected.h5 as mix_E.h5; the
#: files of 2026-12-24 keep those planar weights (and their record): the second and third
#: entries beside projected weights whose run read default_mix_projected.h5 as
#: default_mix_projected2.h5 (the third with spatial weights too), the last three beside
#: projected and spatial weights whose runs read the recipe's own names, the file of f8d771f,
#: whose projected run read default_mix_projected.h5 as default_mix_projected_still.h5, and the
#: shipped file, whose projected run read it as default_mix_projected_trunks.h5.
RECORDED_NAMES = {
    "8efdda88627f7b9ad8c30e45d1c5063bc7d86d63aa3dd989773c30acee1439fb": {
        "mix_D.h5": "default_mix.h5",
        "mix_E.h5": "default_mix_projected.h5",
    },
    "3400e4555ae3d41b6e0fabe939ed8f9afe318569fb1154f7ce73bc887ef0a1c9": {
        "mix_D.h5": "default_mix.h5",
        "default_mix_projected2.h5": "default_mix_projected.h5",
    },
    "6d223eb1ce0fa95a9cd4e8f51c03cbb20238d9afcbb1fa3aef53cd8726448b8e": {
        "mix_D.h5": "default_mix.h5",
        "default_mix_projected2.h5": "default_mix_projected.h5",
    },
    "c92900db2a37da73fdecd39bdb6af62066d74d39f5ae80c54883223d8f169510": {
        "mix_D.h5": "default_mix.h5",
    },
    "3907ae713d2a5bae9de84d7bd99676bffe02795c1fb651745fb52e908dd58d38": {
        "mix_D.h5": "default_mix.h5",
    },
    "149bb14326ec2c7ba20d3a1725dad68a15f0bd182ff574a918cfaa31a36d1745": {
        "mix_D.h5": "default_mix.h5",
    },
    "fbec472e46039ab720c2b5e6e4a685e33f11bdfe8966f6e440e198260e40299b": {
        "mix_D.h5": "default_mix.h5",
    },
    "2e7721517d8aa6f016d1dbf76bfa88916253cb5b97c6dee3ad2f4069b2190e9a": {
        "mix_D.h5": "default_mix.h5",
        "default_mix_projected_still.h5": "default_mix_projected.h5",
    },
    "071cfd13b26e9c6763cbc45c18afdfde78e7eadc64faf570b684e6eb0f11c1b7": {
        "mix_D.h5": "default_mix.h5",
        "default_mix_projected_trunks.h5": "default_mix_projected.h5",
    },
}


@dataclass
class EvaluatedOn:
    """What a packaged file's test metrics were measured on: the test part of `split` of
    `file` (the name the repository's recipe gives it; `recorded` is the name in the file's
    record where that differs)."""

    file: str
    split: str
    recorded: str | None = None

    def __str__(self) -> str:
        text = f"the test part of {self.file}, split {self.split}"
        return text + (f" (read as {self.recorded})" if self.recorded else "")


def _overrides(train_command: str) -> dict[str, str]:
    words = train_command.split()
    return dict(w.split("=", 1) for w in words if "=" in w and not w.startswith("-"))


def _data_config(name: str) -> dict:
    """conf/data/NAME.yaml as a dict ({} where it is not there)."""
    try:
        import yaml

        from arms import shared_dir

        return yaml.safe_load((shared_dir("conf") / "data" / f"{name}.yaml").read_text()) or {}
    except (ImportError, OSError, ValueError, FileNotFoundError):
        return {}


def tested_on(train_command: str, card: dict, sha256: str | None = None) -> EvaluatedOn | None:
    """The data a run's test metrics come from: its `data.file` and `data.split` overrides,
    else those of its data config (conf/data/<card["data"]>.yaml, with its kinematics); file
    names as the repository's recipe writes them (`RECORDED_NAMES`). None where the record
    does not say."""
    over = _overrides(train_command)
    data = over.get("data", card.get("data"))
    kinematics = over.get("kinematics", card.get("kinematics"))
    conf = _data_config(str(data)) if data else {}
    file = over.get("data.file") or str(conf.get("file", ""))
    if "${kinematics.name}" in file:
        if not kinematics:
            return None
        file = file.replace("${kinematics.name}", str(kinematics))
    split = over.get("data.split") or conf.get("split") or data
    if not file or not split:
        return None
    renamed = RECORDED_NAMES.get(sha256 or "", {}).get(file)
    return EvaluatedOn(renamed or file, str(split), file if renamed else None)


def recipe_command(train_command: str, sha256: str | None = None) -> str:
    """`train_command` with its data file names as the repository's recipe writes them."""
    names = RECORDED_NAMES.get(sha256 or "", {})
    return " ".join(
        f"data.file={names.get(w[10:], w[10:])}" if w.startswith("data.file=") else w
        for w in train_command.split()
    )


#: FeatureConfig fields added after format 1 was defined, each with the value that reproduces
#: what a file written before the field existed was trained with. Without `range` every min-max
#: scaling mapped to [0, 1] (the default then; [-1, 1] since): a file that does not record its
#: range (the shipped lstm_jerk.pt) reads its features in [0, 1], as it was trained.
FEATURES_BEFORE_THEIR_FIELD = {"range": [0.0, 1.0]}


def pretrained_files() -> dict[str, Path]:
    """Packaged models shipped with the package: name -> file."""
    if not PRETRAINED_DIR.is_dir():
        return {}
    return {p.stem: p for p in sorted(PRETRAINED_DIR.glob("*.pt"))}


# -- export: a training run's Lightning checkpoint -> a packaged model file ---------------------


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
        run_dir = source.parent.parent if source.parent.name == CHECKPOINTS else source.parent
    else:
        raise CheckpointError(
            f"{source} is neither a training run folder nor a Lightning checkpoint (.ckpt)"
        )
    content = load_training_checkpoint(ckpt)
    info = content["structure_learning"]
    state = net_state_dict(content)
    facts = run_facts(run_dir)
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
            # the run's reported cut (fitted on validation with model.threshold=val)
            "threshold": _plain(facts.get("threshold", info.get("threshold", 0.5))),
            "source": str(ckpt),
            "exported": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        },
    )
    return _write_checked(
        packaged,
        out,
        lambda reason: CheckpointError(f"{ckpt}: its weights do not rebuild the model: {reason}"),
    )


def _write_checked(model: PackagedModel, out, fail) -> tuple[Path, str]:
    """Write `model` to `out` once its weights rebuild a working network (else raise
    `fail(one-line reason)`), and load the file back as predict will; (path, sha256)."""
    from structure_learning.features import feature_config
    from structure_learning.models import build_model

    try:
        build_model(model.model, **model.model_kwargs).load_state_dict(model.state_dict)
        feature_config(model.feature_config)
    except (ValueError, RuntimeError, TypeError, KeyError) as e:
        raise fail(_one_line(e)) from None
    out = Path(out)
    sha = save_packaged(model, out)
    load_packaged(out)  # what predict will do
    return out, sha


def join_projected(
    planar: str | os.PathLike,
    projected: str | os.PathLike,
    out: str | os.PathLike,
    spatial: str | os.PathLike | None = None,
) -> tuple[Path, str]:
    """One relational model file from two or three: `planar`'s weights with `projected`'s for
    every 2-D scene with a rigid part (`Relational._gated_forward`), `projected`'s alone for the
    2-D scenes that no view makes rigid
    (`RelationalConfig.projected`), and the 3-D scenes through `spatial`'s when given, but those
    of a planar mechanism (`RelationalConfig.spatial`); without it, `planar`'s read every 3-D scene. All must be relational files of one
    configuration with view "rectify". Returns (path written, its sha256); ModelFileError (one
    line) otherwise."""

    parts = {"planar": planar, "projected": projected}
    if spatial is not None:
        parts["spatial"] = spatial
    loaded = {name: load_packaged(path) for name, path in parts.items()}
    for m in loaded.values():
        if m.model != "relational":
            raise ModelFileError(f"{m.path}: a {m.model} model; join takes relational files")
        if m.model_kwargs.get("projected") or m.model_kwargs.get("spatial"):
            raise ModelFileError(f"{m.path} is joined already; join single files")
        if m.model_kwargs.get("view") != "rectify":
            raise ModelFileError(
                f"{m.path}: view {m.model_kwargs.get('view')!r}; join needs 'rectify'"
            )
    a = loaded["planar"]
    for b in loaded.values():
        if a.model_kwargs != b.model_kwargs:
            diff = sorted(
                k
                for k in set(a.model_kwargs) | set(b.model_kwargs)
                if a.model_kwargs.get(k) != b.model_kwargs.get(k)
            )
            raise ModelFileError(
                f"{a.path} and {b.path} differ in {', '.join(diff)}; join needs one configuration"
            )
    state = dict(a.state_dict)
    card = dict(a.card)
    kwargs = dict(a.model_kwargs)
    for name in ("projected", "spatial"):
        b = loaded.get(name)
        if b is None:
            continue
        state.update({f"{name}.{k}": v for k, v in b.state_dict.items()})
        kwargs[name] = True
        card[name] = {
            "file_sha256": b.sha256,
            "train_command": b.train_command,
            "metrics": dict(b.metrics),
            "source": b.card.get("source"),
        }
    joined = PackagedModel(
        model=a.model,
        model_kwargs=kwargs,
        feature_config=dict(a.feature_config),
        state_dict=state,
        input=dict(a.input),
        train_command=a.train_command,
        metrics=dict(a.metrics),
        card=card,
    )
    return _write_checked(
        joined,
        out,
        lambda reason: ModelFileError(f"the joined weights do not rebuild the model: {reason}"),
    )
