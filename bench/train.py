"""Training throughput: the Lightning pipeline against a bare PyTorch loop, side by side.

For lstm_freq_jerk and transformer: the same net (same initial weights), the same batches
(the DataModule's train loader), the same loss, optimiser, gradient clipping and
deterministic algorithms; only the loop differs. Each side runs `--epochs` epochs (of at
most `--batches` batches), twice, in alternation (bare, Lightning, bare, Lightning); the
faster epoch of each side counts, to damp other load on the machine. Prints each epoch time; the last line is `ratio=<smaller ratio>`
(Lightning samples/s over bare samples/s; the target is >= 0.9).

    python bench/train.py [--data data/fixed.h5] [--epochs 3] [--batches 0 (all)]

Without data/fixed.h5 a synthetic dataset is written to a temporary folder.
"""

from __future__ import annotations

import argparse
import copy
import logging
import tempfile
import time
import warnings
from pathlib import Path

import lightning as L
import torch
import torch.nn.functional as F

from structure_learning.models import MODEL_LEVEL
from structure_learning.pairs import unordered_pair_mask
from structure_learning.training.datamodules import ObjectDataModule, PairDataModule
from structure_learning.training.lightning_module import StructureModule
from structure_learning.training.run import _quiet_lightning

MODELS = ("lstm_freq_jerk", "transformer")
BATCH = {"lstm_freq_jerk": 256, "transformer": 16}


class EpochTimer(L.Callback):
    def __init__(self):
        self.times: list[float] = []

    def on_train_epoch_start(self, trainer, module):
        self._t = time.perf_counter()

    def on_train_epoch_end(self, trainer, module):
        self.times.append(time.perf_counter() - self._t)


def n_samples(batch: dict, level: str) -> int:
    return len(batch["label"]) if level == "pair" else len(batch["episode"])


def bare_epochs(module: StructureModule, loader, epochs: int, batches: int, level: str):
    net = module.net
    opt = torch.optim.AdamW(net.parameters(), lr=module.hparams.lr, weight_decay=1e-4)
    times, samples = [], 0
    for epoch in range(epochs):
        loader.sampler.set_epoch(epoch)
        t = time.perf_counter()
        samples = 0
        for b, batch in enumerate(loader):
            if b >= batches:
                break
            logits = net(*(batch[k] for k in module.inputs))
            if level == "pair":
                target = batch["label"]
            else:
                m = unordered_pair_mask(batch["mask"])
                logits, target = logits[m], batch["adjacency"][m]
            loss = F.binary_cross_entropy_with_logits(logits, target)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), 1.0)
            opt.step()
            samples += n_samples(batch, level)
        times.append(time.perf_counter() - t)
    return times, samples


def lightning_epochs(module: StructureModule, dm, epochs: int, batches: int):
    timer = EpochTimer()
    trainer = L.Trainer(
        accelerator="cpu",
        devices=1,
        max_epochs=epochs,
        limit_train_batches=batches,
        limit_val_batches=0,
        num_sanity_val_steps=0,
        gradient_clip_val=1.0,
        deterministic=True,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        callbacks=[timer],
    )
    trainer.fit(module, datamodule=dm)
    return timer.times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data/fixed.h5")
    ap.add_argument("--epochs", type=int, default=3)
    ap.add_argument("--batches", type=int, default=0, help="per epoch; 0: the whole split")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    # the Trainer runs with deterministic=True (as conf/trainer/default.yaml); the bare loop too
    torch.use_deterministic_algorithms(True)
    warnings.filterwarnings("ignore")
    _quiet_lightning()
    for name in ("lightning.pytorch.utilities.rank_zero", "lightning.fabric.utilities.seed"):
        logging.getLogger(name).setLevel(logging.WARNING)
    path = Path(args.data)
    # as conf/train.yaml
    features = {"nperseg": 58, "stride": 8, "scaling": "dataset", "range": [-1.0, 1.0]}
    if not path.is_file():
        from structure_learning.data.synthetic import write_synthetic_datasets

        tmp = Path(tempfile.mkdtemp(prefix="bench_train_"))
        path = write_synthetic_datasets(tmp, n_per_family=40, t=200)["fixed"]
        print(f"{args.data} not found; using a synthetic dataset {path}")
    ratios = []
    for name in MODELS:
        level = MODEL_LEVEL[name]
        cls = PairDataModule if level == "pair" else ObjectDataModule
        dm = cls(path, "unseen", features, batch_size=BATCH[name], seed=0)
        dm.setup()
        L.seed_everything(0, verbose=False)
        base = StructureModule(name, {}, lr=1e-3, scheduler="none", k_max=dm.k_max)
        loader = dm.train_dataloader()
        batches = min(args.batches or len(loader), len(loader))
        bare_t, light_t, samples = [], [], 0
        for _ in range(2):  # alternate, so both sides see the same background load
            bare, samples = bare_epochs(copy.deepcopy(base), loader, args.epochs, batches, level)
            bare_t += bare
            light_t += lightning_epochs(copy.deepcopy(base), dm, args.epochs, batches)
        bare_sps, light_sps = samples / min(bare_t), samples / min(light_t)
        ratio = light_sps / bare_sps
        ratios.append(ratio)
        unit = "pairs" if level == "pair" else "episodes"
        print(f"{name}: {samples} {unit} per epoch ({batches} batches of {BATCH[name]})")
        print(f"  bare loop epochs (s): {' '.join(f'{t:.2f}' for t in bare_t)}")
        print(f"  lightning epochs (s): {' '.join(f'{t:.2f}' for t in light_t)}")
        print(f"  samples/s bare {bare_sps:.1f} lightning {light_sps:.1f} ratio {ratio:.3f}")
    print(f"ratio={min(ratios):.3f}")


if __name__ == "__main__":
    main()
