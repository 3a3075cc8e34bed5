"""`train(cfg)`: one training run from a composed Hydra config (the body of `train.py`).

Builds the DataModule the model's level needs, the plain model by name, the LightningModule,
callbacks, loggers and trainer from the config; fits (resuming from the run directory's
last checkpoint with `resume=true`); tests once with the best checkpoint; writes
`metrics.json`, `predictions.h5` and `config.yaml` into `paths.output_dir` (the format:
`structure_learning.training.runs`). Every kind of run (trained, `checkpoint=` evaluated,
physics baseline) ends in the same scoring tail, `finish_run`.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import lightning as L
import numpy as np
import torch
from hydra.utils import instantiate, to_absolute_path
from omegaconf import DictConfig, OmegaConf

from arms import help_groups
from structure_learning import metrics as M
from structure_learning.data import DataError
from structure_learning.data.augment import augment as augment_spec
from structure_learning.data.corruption import corrupt_episodes, corruption
from structure_learning.data.episodes import ALL, pair_counts
from structure_learning.models import (
    MODEL_LEVEL,
    MODELS,
    is_physics,
    model_config,
    needs_context,
    reads_positions_only,
)
from structure_learning.training.datamodules import ObjectDataModule, PairDataModule
from structure_learning.training.lightning_module import StructureModule
from structure_learning.training.runs import (
    CHECKPOINTS,
    CONFIG,
    LAST,
    METRICS,
    PREDICTIONS,
    CheckpointError,
    checkpoint_globals,
    config_id,
    git_commit,
    load_training_checkpoint,
    net_state_dict,
    record_path,
    versions,
    write_metrics,
    write_predictions,
    write_record,
)

log = logging.getLogger(__name__)


def _dirname(overrides: str) -> str:
    """A run directory name from Hydra's override_dirname ('' -> 'default')."""
    return overrides.replace("/", "-") or "default"


OmegaConf.register_new_resolver("sl_dirname", _dirname, replace=True)
OmegaConf.register_new_resolver("help_groups", help_groups, replace=True)  # train.py --help


class _DropAdverts(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return "litlogger" not in record.getMessage()


def _quiet_lightning() -> None:
    """Drop Lightning's advert line and a deprecation warning it triggers in torch itself."""
    for name in ("lightning.pytorch.utilities.rank_zero", "lightning.pytorch"):
        logging.getLogger(name).addFilter(_DropAdverts())
    warnings.filterwarnings("ignore", message=r".*isinstance\(treespec, LeafSpec\).*")


def dataset_path(cfg: DictConfig) -> Path:
    return Path(to_absolute_path(str(cfg.paths.data_dir))) / str(cfg.data.file)


def build_datamodule(
    cfg: DictConfig, ckpt: dict | None = None
) -> PairDataModule | ObjectDataModule:
    name = cfg.model.name
    if name not in MODEL_LEVEL:
        raise DataError(f"unknown model '{name}'; known models: {', '.join(MODELS)}")
    aug = _augment(cfg)
    kwargs = dict(
        path=dataset_path(cfg),
        split=str(cfg.data.split),
        features=feature_settings(cfg, ckpt),
        batch_size=int(cfg.model.batch_size),
        eval_batch_size=cfg.model.get("eval_batch_size"),
        num_workers=int(cfg.loader.num_workers),
        pin_memory=bool(cfg.loader.pin_memory),
        seed=int(cfg.seed),
        corrupt=_container(cfg.get("corrupt")),
        augment=aug,
        # models of raw positions read 3-D keypoints too; the feature models x-y only
        dims=(2, 3) if reads_positions_only(name) else (2,),
    )
    try:
        spec = augment_spec(aug)
    except ValueError as err:
        raise DataError(str(err)) from None
    # an object-level feature model (the transformer) sees each batch through its mask, so
    # removed keypoints reach it; every other option changes raw positions its features do not
    # read again
    if MODEL_LEVEL[name] == "object" and not reads_positions_only(name):
        spec = dataclasses.replace(spec, remove=0.0)
    if spec.active and not reads_positions_only(name):
        raise DataError(
            f"augment (fresh noise per training batch) needs a model that reads raw keypoints, "
            f"such as relational; model {name} reads features: corrupt the training part once "
            f"instead (corrupt.parts=[train,val,test])"
        )
    if MODEL_LEVEL[name] == "pair":
        return PairDataModule(
            **kwargs,
            context=needs_context(name),
            group_by_episode=bool(cfg.model.get("group_by_episode", False)),
        )
    return ObjectDataModule(**kwargs)


def _augment(cfg: DictConfig) -> dict:
    """The `augment` options (a model's config sets its own: the transformer's `copies` and
    `remove`, conf/model/*.yaml)."""
    return _container(cfg.get("augment")) or {}


def feature_settings(cfg: DictConfig, ckpt: dict | None = None) -> dict:
    """cfg.features with the model's own reading of them (`model.features`, e.g. the
    transformer's log PSD) over it; a checkpoint to evaluate (`ckpt`, loaded) brings the ranges
    of `scaling: dataset` fitted on its own training data (the DataModule fits them on the
    training part otherwise)."""
    features = OmegaConf.to_container(cfg.features, resolve=True)
    own = _container(cfg.model.get("features")) or {}
    unknown = sorted(set(own) - set(features))
    if unknown:
        raise DataError(
            f"model.features.{unknown[0]} is not a feature setting; use one of "
            f"{', '.join(sorted(features))}"
        )
    features.update(own)
    if ckpt is not None and features.get("fitted_ranges") is None:
        info = ckpt.get("structure_learning")
        theirs = info.get("features") if isinstance(info, dict) else None
        if isinstance(theirs, dict) and theirs.get("scaling") == features.get("scaling"):
            features["fitted_ranges"] = theirs.get("fitted_ranges")
    return features


def _container(node) -> dict | None:
    return OmegaConf.to_container(node, resolve=True) if node is not None else None


def model_kwargs(cfg: DictConfig, k_max: int) -> dict:
    """The model's config fields; `k_max: null` becomes the dataset's K_max."""
    name = cfg.model.name
    kwargs = OmegaConf.to_container(cfg.model.net, resolve=True) or {}
    fields = {f.name for f in dataclasses.fields(MODELS[name][1])}
    if "k_max" in fields:
        if kwargs.get("k_max") is None:
            kwargs["k_max"] = k_max
        elif int(kwargs["k_max"]) < k_max:
            raise DataError(
                f"model {name} has model.net.k_max={kwargs['k_max']} but the data has up to "
                f"{k_max} keypoints per episode; set model.net.k_max=null"
            )
    try:
        model_config(name, **kwargs)
    except (TypeError, ValueError) as err:
        raise DataError(str(err)) from None
    return kwargs


def _train_links(dm) -> tuple[float, float]:
    """(links, pairs) over the valid pairs of the training part."""
    n = dm.tensors.n_keypoints[dm.parts["train"]]
    pos = float(dm.tensors.adjacency[dm.parts["train"]].sum()) / 2
    return pos, float((n * (n - 1) // 2).sum())


def _pos_weight(value, dm) -> float | None:
    """`auto`: negatives / positives over the training pairs (balanced BCE)."""
    if value in (None, "none", "null"):
        return None
    if value == "auto":
        pos, pairs = _train_links(dm)
        return (pairs - pos) / max(pos, 1.0)
    return float(value)


def _output_bias(value, dm) -> float | None:
    """`prior`: the log-odds of the training share of links, so that training starts at the
    loss of the class prior instead of spending its first epochs getting there."""
    if value in (None, "none", "null"):
        return None
    if value == "prior":
        pos, pairs = _train_links(dm)
        return float(np.log(max(pos, 1.0) / max(pairs - pos, 1.0)))
    return float(value)


def build_module(cfg: DictConfig, dm) -> StructureModule:
    """The untrained LightningModule of `cfg` for the set-up DataModule `dm` (its K_max, its
    fitted feature ranges, the training share of links for `output_bias: prior`)."""
    m = cfg.model
    return StructureModule(
        model=m.name,
        model_kwargs=model_kwargs(cfg, dm.k_max),
        lr=float(m.lr),
        weight_decay=float(m.weight_decay),
        scheduler=m.get("scheduler", "cosine"),
        warmup_epochs=int(m.get("warmup_epochs", 0)),
        pos_weight=_pos_weight(m.get("pos_weight"), dm),
        threshold=fixed_threshold(cfg),  # the validation metrics while training
        features=dict(dm.features),  # with the ranges fitted on the training part
        k_max=dm.k_max,
        output_bias=_output_bias(m.get("output_bias"), dm),
    )


def _is_terminal() -> bool:
    return sys.stdout.isatty()


class EpochLine(L.Callback):
    """One line per epoch on stdout, where Lightning's progress bar would fill a log file with
    carriage returns: the run's name (runs of a sweep print side by side), epoch, train loss,
    val F1, val AP (of this epoch's validation), seconds."""

    def __init__(self, name: str = ""):
        self.prefix = f"[{name}] " if name else ""
        self._tic = time.perf_counter()
        self._val = None

    def on_train_epoch_start(self, trainer, pl_module) -> None:
        self._tic = time.perf_counter()
        self._val = None

    def on_validation_end(self, trainer, pl_module) -> None:  # the epoch's metrics are logged
        if not trainer.sanity_checking:
            m = trainer.callback_metrics
            self._val = (m.get("val_f1"), m.get("val_ap"))

    def on_train_epoch_end(self, trainer, pl_module) -> None:
        if not trainer.is_global_zero:
            return
        loss = trainer.callback_metrics.get("train_loss_epoch")
        f1, ap = self._val or (None, None)
        text = [f"{name} {'-' if v is None else f'{float(v):.4f}'}" for name, v in
                [("train loss", loss), ("val F1", f1), ("val AP", ap)]]  # fmt: skip
        seconds = time.perf_counter() - self._tic
        print(
            f"{self.prefix}epoch {trainer.current_epoch}: {', '.join(text)}, {seconds:.1f} s",
            flush=True,
        )


def build_trainer(cfg: DictConfig, callbacks: list, **kwargs) -> L.Trainer:
    """The trainer of `cfg.trainer`. `enable_progress_bar: null` (the default) shows Lightning's
    bar when stdout is a terminal and one `EpochLine` per epoch otherwise (sweeps, log files);
    `false` gives the lines, `true` the bar."""
    bar = cfg.trainer.get("enable_progress_bar")
    bar = _is_terminal() if bar is None else bool(bar)
    lines = [] if bar else [EpochLine(run_name(cfg))]
    return instantiate(
        cfg.trainer, callbacks=[*callbacks, *lines], enable_progress_bar=bar, **kwargs
    )


def _instantiate_all(group: DictConfig | None) -> list:
    if not group:
        return []
    return [instantiate(c) for c in group.values() if c is not None and "_target_" in c]


def train(cfg: DictConfig) -> tuple[dict, dict]:
    """One run. Returns (metrics as written to metrics.json, objects: cfg, datamodule,
    module, trainer, probs); with `records=DIR` a run whose record exists is not run again:
    its recorded metrics and no objects."""
    done = existing_record(cfg)
    if done is not None:
        print(f"record {done.parent} exists: run skipped", flush=True)
        return json.loads(done.read_text()), {}
    if is_physics(str(cfg.model.name)):
        if cfg.get("init"):
            raise DataError(f"init= starts a network's weights; model {cfg.model.name} has none")
        return fit_physics(cfg)
    start = time.perf_counter()
    _quiet_lightning()
    if cfg.get("threads"):
        torch.set_num_threads(int(cfg.threads))
    out_dir = Path(cfg.paths.output_dir)
    # checkpoint=<file>: loaded once, for its fitted feature ranges and then its weights
    ckpt = _check_checkpoint(_checkpoint_path(cfg)) if cfg.get("checkpoint") else None
    init = _init_file(cfg)  # init=<packaged .pt>: its weights start the training
    if init is not None:  # the input scaling its weights were trained with
        ckpt = {"structure_learning": {"features": init.feature_config}}
    dm = build_datamodule(cfg, ckpt)
    dm.setup()  # bad input fails here, before anything is written
    L.seed_everything(int(cfg.seed), workers=True, verbose=False)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / CONFIG).write_text(OmegaConf.to_yaml(cfg, resolve=True))
    counts = dm.pair_counts
    print(
        f"pairs ({dm.path.name}, split {dm.split}): "
        + ", ".join(f"{p} {counts[p]}" for p in ("train", "val", "test")),
        flush=True,
    )
    module = build_module(cfg, dm)
    if init is not None:
        module = _start_from(init, module, dm)
    if cfg.get("checkpoint"):
        return _evaluate_checkpoint(cfg, dm, module, start, ckpt)
    if dm.split == ALL:
        raise DataError(f"split '{ALL}' has no training part; it is for checkpoint=<file> runs")

    ckpt_path = None
    if cfg.get("resume"):
        last = out_dir / CHECKPOINTS / LAST
        if last.is_file():
            _check_checkpoint(last, "; remove it to start afresh")
            ckpt_path = str(last)
            print(f"resuming from {last}", flush=True)
        else:
            print(f"resume=true but {last} does not exist; starting afresh", flush=True)
    callbacks = _instantiate_all(cfg.get("callbacks"))
    loggers = _instantiate_all(cfg.get("logger"))
    trainer = build_trainer(cfg, callbacks, logger=loggers or False)
    # Lightning loads the checkpoints itself (resume, then the best one for testing):
    # weights only, so no code from a file runs
    with checkpoint_globals():
        trainer.fit(module, datamodule=dm, ckpt_path=ckpt_path, weights_only=True)
        ckpt_cb = trainer.checkpoint_callback
        best = getattr(ckpt_cb, "best_model_path", "") if ckpt_cb is not None else ""
        trainer.test(
            module, datamodule=dm, ckpt_path=best or None, verbose=False, weights_only=True
        )

    # -- predictions and metrics over every valid test pair, from the best checkpoint ------
    run = tested_run(dm, module, start)
    run.val_cut = validation_cut(trainer, module, dm)  # the same weights on the val part
    # the epoch checkpointing picked: best selection score, ties to the earlier
    best_row = max(
        module.history, key=lambda r: M.selection_score(r["val_f1"], r["val_ap"]), default=None
    )
    training = {
        "history": module.history,
        "best_val_f1": best_row["val_f1"] if best_row else None,
        "best_epoch": best_row["epoch"] if best_row else None,
        "best_checkpoint": best or None,
        "epochs": int(trainer.current_epoch),
    }
    # under DDP every rank tested everything; one writes
    metrics = finish_run(cfg, run, training, write=trainer.is_global_zero)
    objects = {
        "cfg": cfg, "datamodule": dm, "module": module, "trainer": trainer, "probs": run.probs
    }  # fmt: skip
    return metrics, objects


def existing_record(cfg: DictConfig) -> Path | None:
    """The metrics.json of this run's record under `records`, where it exists."""
    if not cfg.get("records"):
        return None
    m = cfg.model
    path = record_path(
        to_absolute_path(str(cfg.records)), m.name, cfg.data.name, cfg.kinematics.name,
        config_id(cfg), cfg.seed,
    ) / METRICS  # fmt: skip
    return path if path.is_file() else None


def _checkpoint_path(cfg: DictConfig) -> Path:
    return Path(to_absolute_path(str(cfg.checkpoint)))


def _evaluate_checkpoint(cfg: DictConfig, dm, module: StructureModule, start: float, ckpt: dict):
    """`checkpoint=<file>` (`ckpt`, loaded): no training; the test part scored with the
    checkpoint's weights (model and feature settings must match the command line's)."""
    path = _checkpoint_path(cfg)
    info = ckpt["structure_learning"]
    mine = module.hparams
    for key, theirs, ours in [
        ("model", info["model"], mine.model),
        ("model.net", info["model_kwargs"], dict(mine.model_kwargs)),
    ]:
        if key == "model.net":  # k_max follows the data; the rest must agree
            theirs = {k: v for k, v in theirs.items() if k != "k_max"}
            ours = {k: v for k, v in ours.items() if k != "k_max"}
        if theirs != ours:
            raise DataError(f"checkpoint {path} has {key}={theirs}, the command line {ours}")
    if info.get("level") == "pair" and info.get("features") != dict(mine.features):
        raise DataError(f"checkpoint {path} was trained with other features: {info['features']}")
    k_ckpt = info["model_kwargs"].get("k_max")
    if k_ckpt is not None and not isinstance(k_ckpt, int):
        raise DataError(f"checkpoint {path} has model.net.k_max={k_ckpt!r}, not a number")
    if k_ckpt is not None and k_ckpt < dm.k_max:
        raise DataError(
            f"checkpoint {path} ({info['model']}) takes at most {k_ckpt} keypoints; the data "
            f"have up to {dm.k_max}"
        )
    if k_ckpt is not None:
        module = StructureModule(**{**dict(mine), "model_kwargs": info["model_kwargs"]})
    try:
        module.net.load_state_dict(net_state_dict(ckpt))
    except RuntimeError:  # names or shapes of the weights differ from the model's
        raise DataError(
            f"checkpoint {path}: its weights do not fit model {info['model']} with these "
            f"model.net settings"
        ) from None
    trainer = build_trainer(cfg, [], logger=False, enable_checkpointing=False)
    trainer.test(module, datamodule=dm, verbose=False)
    run = tested_run(dm, module, start)
    run.val_cut = validation_cut(trainer, module, dm)
    training = {
        "history": list(ckpt.get("history", [])),
        "best_val_f1": None,
        "evaluated_checkpoint": str(path),
        "epochs": 0,
    }
    metrics = finish_run(cfg, run, training)
    return metrics, {"cfg": cfg, "datamodule": dm, "module": module, "probs": run.probs}


def _init_file(cfg: DictConfig):
    """The packaged model file of `init=`, loaded safely (inference.packaged.load_packaged:
    weights only), or None; DataError in one line for a file that is not one."""
    if not cfg.get("init"):
        return None
    if cfg.get("checkpoint"):
        raise DataError("init= (weights to train from) and checkpoint= (weights to test) exclude "
                        "each other; give one")  # fmt: skip
    from structure_learning.inference.packaged import ModelFileError, load_packaged

    try:
        return load_packaged(to_absolute_path(str(cfg.init)))
    except ModelFileError as err:
        raise DataError(f"init: {err}") from None


def _start_from(init, module: StructureModule, dm) -> StructureModule:
    """`module` with the weights of `init` (a PackagedModel): its model and model.net must be
    the run's (k_max follows the data up to the file's; a joined relational file's planar
    weights start a model without `projected` or `spatial`) and, for feature models, its
    features."""
    mine = module.hparams
    if init.model != mine.model:
        raise DataError(f"init {init.path} holds model {init.model}; pass model={init.model}")
    ours = dict(mine.model_kwargs)
    joined = {n for n in ("projected", "spatial") if not ours.get(n)}  # sets the run has not
    skip = {"k_max"} | joined
    try:  # every field, defaults filled in, so a file that names fewer compares alike
        theirs = dataclasses.asdict(model_config(init.model, **init.model_kwargs))
    except (TypeError, ValueError) as err:
        raise DataError(f"init {init.path}: its model.net does not build: {err}") from None
    run = dataclasses.asdict(model_config(mine.model, **ours))
    diff = sorted(k for k in (set(theirs) | set(run)) - skip if theirs.get(k) != run.get(k))
    if diff:
        raise DataError(
            f"init {init.path} has "
            + ", ".join(f"model.net.{k}={theirs.get(k)!r} (this run: {run.get(k)!r})" for k in diff)
            + "; give the file's settings"
        )
    if not reads_positions_only(mine.model):
        drop = ("fitted_ranges", "cache")
        a = {k: v for k, v in init.feature_config.items() if k not in drop}
        b = {k: v for k, v in dict(mine.features).items() if k not in drop}
        if a != b:
            diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
            raise DataError(
                f"init {init.path} was trained with other features: "
                + ", ".join(f"features.{k}={a.get(k)!r} (this run: {b.get(k)!r})" for k in diff)
            )
    k_file = init.model_kwargs.get("k_max")
    if k_file is not None:
        if int(k_file) < dm.k_max:
            raise DataError(
                f"init {init.path} takes at most {k_file} keypoints; the data have up to {dm.k_max}"
            )
        module = StructureModule(**{**dict(mine), "model_kwargs": {**ours, "k_max": k_file}})
    state = {k: v for k, v in init.state_dict.items() if k.split(".", 1)[0] not in joined}
    try:
        module.net.load_state_dict(state)
    except RuntimeError:  # names or shapes of the weights differ from the model's
        raise DataError(
            f"init {init.path}: its weights do not fit model {init.model} with these model.net "
            "settings"
        ) from None
    print(f"training starts from the weights of {init.path}", flush=True)
    return module


def _check_checkpoint(path: Path, hint: str = "") -> dict:
    """The checkpoint at `path` loaded safely (weights only), or DataError in one line."""
    try:
        return load_training_checkpoint(path)
    except CheckpointError as err:
        raise DataError(f"{err}{hint}") from None


def _n_objects(object_id: np.ndarray, n_keypoints: np.ndarray) -> np.ndarray:
    """Distinct objects among each episode's valid keypoints: object_id [N, K] -> [N]."""
    return np.array([len(set(o[:n].tolist())) for o, n in zip(object_id, n_keypoints)])


@dataclass
class TestedRun:
    """What a run scored: probabilities `probs` [N_test, K, K] of the test part of `split` of
    the dataset file `path` (its `episodes`, split into `parts`), and how long it has taken."""

    path: Path
    split: str
    episodes: object  # arms.schema.Episodes
    parts: dict[str, np.ndarray]
    probs: np.ndarray
    start: float
    # (threshold, validation F1 at it): the F1-best cut on the validation part, None if none
    val_cut: tuple[float, float] | None = None

    def test(self, name: str) -> np.ndarray:
        """Dataset array `name` of the test episodes."""
        return self.episodes.arrays[name][self.parts["test"]]

    @property
    def n_keypoints(self) -> np.ndarray:
        return self.test("n_keypoints").astype(np.int64)


def fixed_threshold(cfg: DictConfig) -> float:
    """`model.threshold` as a number: the cut of the reported test metrics and of the
    validation metrics while training."""
    value = cfg.model.get("threshold", 0.5)
    try:
        return float(value)
    except (TypeError, ValueError):
        raise DataError(f"model.threshold must be a probability, not {value!r}") from None


def validation_cut(trainer, module: StructureModule, dm) -> tuple[float, float] | None:
    """(threshold, F1) of the F1-best cut over every valid pair of the validation part, with
    the module's weights as they are (the best checkpoint, after testing); None without one."""
    val_eps = dm.parts["val"]
    if len(val_eps) == 0:
        return None
    module.log_test = False  # predictions only: the loggers keep the test part's metrics
    try:
        trainer.test(module, dataloaders=dm.val_dataloader(), verbose=False)
    finally:
        module.log_test = True
    n_kp = dm.episodes.arrays["n_keypoints"][val_eps].astype(np.int64)
    probs = module.test_probabilities(val_eps, dm.k_max, n_kp)
    return M.f1_best_threshold(probs, dm.episodes.arrays["adjacency"][val_eps], n_kp)


def tested_run(dm, module: StructureModule, start: float) -> TestedRun:
    """The test predictions the LightningModule collected, over the DataModule's test part."""
    test_eps = dm.parts["test"]
    n_kp = dm.episodes.arrays["n_keypoints"][test_eps].astype(np.int64)
    probs = module.test_probabilities(test_eps, dm.k_max, n_kp)
    return TestedRun(dm.path, dm.split, dm.episodes, dm.parts, probs, start)


def scores(run: TestedRun, threshold: float, miss_rate_bins: int) -> dict:
    """The test metrics of metrics.json over every valid pair of the test part."""
    probs, n_kp = run.probs, run.n_keypoints
    adjacency, object_id = run.test("adjacency"), run.test("object_id")
    test = M.link_metrics(probs, adjacency, n_kp, threshold)
    test["inter_structure_fp_rate"] = M.inter_structure_fp_rate(
        probs, adjacency, n_kp, object_id, threshold
    )

    def f1_by(groups) -> dict:
        return M.per_family_f1(probs, adjacency, n_kp, groups, threshold)

    mean_len = M.link_mean_length(run.test("link_length"))
    return {
        "test": {
            k: test[k]
            for k in ("precision", "recall", "f1", "ap", "inter_structure_fp_rate", "n_pairs")
        },
        "test_counts": {k: test[k] for k in ("tp", "fp", "fn")},
        "per_family_f1": f1_by(run.test("structure")),
        "per_substructure_f1": f1_by(run.test("substructure")),
        # keyed by the count as text (JSON keys): F1 against the size of the scene
        "per_n_keypoints_f1": f1_by(n_kp.astype(str)),
        "per_n_objects_f1": f1_by(_n_objects(object_id, n_kp).astype(str)),
        "miss_rate_by_length": M.miss_rate_by_length(
            probs, run.test("links"), mean_len, miss_rate_bins, threshold
        ),
    }


def _identity(cfg: DictConfig) -> dict:
    m = cfg.model
    return {
        "model": str(m.name),
        "data": str(cfg.data.name),
        "kinematics": str(cfg.kinematics.name),
        "seed": int(cfg.seed),
    }


def run_name(cfg: DictConfig) -> str:
    """The run in a few words (model, data, kinematics, seed), as epoch lines start."""
    who = _identity(cfg)
    return f"{who['model']} {who['data']} {who['kinematics']} seed {who['seed']}"


def run_metrics(cfg: DictConfig, run: TestedRun, training: dict) -> dict:
    """metrics.json of a run (docs/CONTRACTS.md): who it is, its test scores, `training`."""
    threshold = fixed_threshold(cfg)
    parts = run.parts
    return {
        **_identity(cfg),
        "config_id": config_id(cfg),
        "trainer": _trainer_choice(cfg),
        "corrupt": corruption(_container(cfg.get("corrupt"))).describe(),
        "threshold": threshold,
        **scores(run, threshold, int(cfg.get("miss_rate_bins", 5))),
        "val_threshold": _val_threshold(cfg, run),
        "pair_counts": pair_counts(run.episodes.arrays["n_keypoints"], parts),
        "episode_counts": {p: int(len(parts[p])) for p in ("train", "val", "test")},
        **training,
        "dataset": str(run.path),
        "run_time_s": time.perf_counter() - run.start,
        "versions": versions(),
        "git_commit": git_commit(),
    }


def _val_threshold(cfg: DictConfig, run: TestedRun) -> dict | None:
    """The F1-best cut of the validation part, and the test metrics at it and at the fixed
    cut (`model.threshold`): the same weights under both decision rules; None without a
    validation part."""
    if run.val_cut is None:
        return None
    cut, val_f1 = run.val_cut

    def at(threshold: float) -> dict:
        test = M.link_metrics(run.probs, run.test("adjacency"), run.n_keypoints, threshold)
        return {k: test[k] for k in ("precision", "recall", "f1")}

    fixed = fixed_threshold(cfg)
    return {
        "threshold": cut,
        "val_f1": val_f1,
        "test": at(cut),
        "fixed_threshold": fixed,
        "test_at_fixed": at(fixed),
    }


def prediction_arrays(run: TestedRun) -> dict[str, np.ndarray]:
    """predictions.h5 of a run: one row per test episode (runs.PREDICTION_ARRAYS)."""
    return {
        "probs": run.probs,
        "adjacency": run.test("adjacency").astype(np.uint8),
        "n_keypoints": run.n_keypoints.astype(np.int16),
        "object_id": run.test("object_id").astype(np.int16),
        "links": run.test("links").astype(np.int16),
        "link_mean_length": M.link_mean_length(run.test("link_length")),
        "structure": run.test("structure"),
        "substructure": run.test("substructure"),
        "episode": run.parts["test"].astype(np.int64),
        "keypoints": run.test("keypoints").astype(np.float32),
    }


def finish_run(cfg: DictConfig, run: TestedRun, training: dict, write: bool = True) -> dict:
    """The scoring tail of every run (trained, evaluated checkpoint, physics): metrics.json and
    predictions.h5 into `paths.output_dir` (when `write`), one line on stdout; the metrics."""
    metrics = run_metrics(cfg, run, training)
    if not write:
        return metrics
    out_dir = Path(cfg.paths.output_dir)
    write_metrics(out_dir / METRICS, metrics)
    attrs = {
        **_identity(cfg),
        "dataset": str(run.path),
        "threshold": metrics["threshold"],
    }
    write_predictions(out_dir / PREDICTIONS, prediction_arrays(run), attrs)
    if cfg.get("records"):  # the run's small record, kept (and committed) apart from run dirs
        write_record(to_absolute_path(str(cfg.records)), cfg, metrics)
    t = metrics["test"]
    print(
        f"test {cfg.model.name} on {run.path.name}/{run.split}: f1 {t['f1']:.4f} precision "
        f"{t['precision']:.4f} recall {t['recall']:.4f} ap {t['ap']:.4f} "
        f"({t['n_pairs']} pairs) -> {out_dir / METRICS}",
        flush=True,
    )
    return metrics


def fit_physics(cfg: DictConfig) -> tuple[dict, dict]:
    """A physics baseline run (`model=rigidity` or `rigidity_tree`): no training; the cv
    threshold is fitted on the train and validation parts (or given as
    `model.cv_threshold`), then the test part is scored like any trained model."""
    from structure_learning.data.episodes import load_episodes, split_indices
    from structure_learning.models import rigidity

    start = time.perf_counter()
    path = dataset_path(cfg)
    split = str(cfg.data.split)
    episodes = load_episodes(path)
    parts = split_indices(episodes, split)
    try:
        spec = corruption(_container(cfg.get("corrupt")))
    except ValueError as err:
        raise DataError(str(err)) from None
    episodes = corrupt_episodes(episodes, parts, spec)
    out_dir = Path(cfg.paths.output_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / CONFIG).write_text(OmegaConf.to_yaml(cfg, resolve=True))
    arrays = episodes.arrays
    fit_on = np.concatenate([parts["train"], parts["val"]])
    cv_threshold = cfg.model.get("cv_threshold", "fit")
    if cv_threshold == "fit" and len(fit_on) == 0:
        raise DataError(
            f"split '{split}' has no training part to fit the cv threshold on; give "
            f"model.cv_threshold=<value> (the cv_threshold of a run's metrics.json)"
        )
    if cv_threshold == "fit":
        cv_threshold = rigidity.fit_threshold(
            {k: arrays[k][fit_on] for k in ("keypoints", "adjacency", "n_keypoints")}
        )
    cv_threshold = float(cv_threshold)
    test_kp = arrays["keypoints"][parts["test"]]
    if cfg.model.name == "rigidity_tree":
        probs = rigidity.rigidity_tree_probs(test_kp, cv_threshold)
    else:
        probs = rigidity.rigidity_probs(test_kp, cv_threshold)
    counts = pair_counts(arrays["n_keypoints"], parts)
    print(
        f"pairs ({path.name}, split {split}): "
        + ", ".join(f"{p} {counts[p]}" for p in ("train", "val", "test"))
        + f"; cv threshold {cv_threshold:.3g}",
        flush=True,
    )
    training = {"history": [], "best_val_f1": None, "cv_threshold": cv_threshold, "epochs": 0}
    metrics = finish_run(cfg, TestedRun(path, split, episodes, parts, probs, start), training)
    return metrics, {"cfg": cfg, "probs": probs}


def _trainer_choice(cfg: DictConfig) -> str:
    """The trainer profile's name (from Hydra's choices when running under Hydra)."""
    try:
        from hydra.core.hydra_config import HydraConfig

        return str(HydraConfig.get().runtime.choices.get("trainer", "default"))
    except (ImportError, ValueError):
        return str(cfg.get("trainer_profile", "default"))
