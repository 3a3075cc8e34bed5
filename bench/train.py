"""Training throughput: the Lightning pipeline against a bare PyTorch loop, side by side.

    python -m bench.train [--data data/fixed.h5] [--epochs 3] [--batches 0 (all)] [--threads 1]

For lstm_freq_jerk and transformer: the same net (same initial weights), the same batches
(the DataModule's train loader of the file's `unseen` split), the same loss, optimiser,
gradient clipping and deterministic algorithms; only the loop differs. Each side runs
`--epochs` epochs (of at most `--batches` batches), twice, in alternation (bare, Lightning,
bare, Lightning); the faster epoch of each side counts, to damp other load on the machine.
Wall seconds. Prints each epoch time, then the figures `ratio_<model>=` (Lightning samples/s
over bare samples/s) and `ratio=` (the smaller of the two; the target is >= 0.9).

Without --data, data/fixed.h5 (`make dataset`), or where it does not exist a small synthetic
dataset written to a temporary folder.
"""

from __future__ import annotations

import copy
import logging
import tempfile
import warnings
from pathlib import Path

import lightning as L
import torch
import torch.nn.functional as F

from bench.common import CLOCKS, INPUT_ERRORS, ROOT, figure, parser
from structure_learning.data import DataError
from structure_learning.models import MODEL_LEVEL
from structure_learning.pairs import unordered_pair_mask
from structure_learning.training.datamodules import ObjectDataModule, PairDataModule
from structure_learning.training.lightning_module import StructureModule

MODELS = ("lstm_freq_jerk", "transformer")
BATCH = {"lstm_freq_jerk": 256, "transformer": 16}
CLOCK = CLOCKS["wall"]


class EpochTimer(L.Callback):
    def __init__(self):
        self.times: list[float] = []

    def on_train_epoch_start(self, trainer, module):
        self._t = CLOCK()

    def on_train_epoch_end(self, trainer, module):
        self.times.append(CLOCK() - self._t)


def n_samples(batch: dict, level: str) -> int:
    return len(batch["label"]) if level == "pair" else len(batch["episode"])


def bare_epochs(module: StructureModule, loader, epochs: int, batches: int, level: str):
    net = module.net
    opt = torch.optim.AdamW(net.parameters(), lr=module.hparams.lr, weight_decay=1e-4)
    times, samples = [], 0
    for epoch in range(epochs):
        loader.sampler.set_epoch(epoch)
        t = CLOCK()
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
        times.append(CLOCK() - t)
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


def throughput(path: Path, epochs: int, batches_max: int) -> list[float]:
    """Lightning samples/s over bare samples/s for each of MODELS on the dataset `path`."""
    # as conf/train.yaml
    features = {"nperseg": 58, "stride": 8, "scaling": "dataset", "range": [-1.0, 1.0]}
    ratios = []
    for name in MODELS:
        level = MODEL_LEVEL[name]
        cls = PairDataModule if level == "pair" else ObjectDataModule
        dm = cls(path, "unseen", features, batch_size=BATCH[name], seed=0)
        dm.setup()
        L.seed_everything(0, verbose=False)
        base = StructureModule(name, {}, lr=1e-3, scheduler="none", k_max=dm.k_max)
        loader = dm.train_dataloader()
        batches = min(batches_max or len(loader), len(loader))
        bare_t, light_t, samples = [], [], 0
        for _ in range(2):  # alternate, so both sides see the same background load
            bare, samples = bare_epochs(copy.deepcopy(base), loader, epochs, batches, level)
            bare_t += bare
            light_t += lightning_epochs(copy.deepcopy(base), dm, epochs, batches)
        bare_sps, light_sps = samples / min(bare_t), samples / min(light_t)
        ratios.append(light_sps / bare_sps)
        unit = "pairs" if level == "pair" else "episodes"
        print(f"{name}: {samples} {unit} per epoch ({batches} batches of {BATCH[name]})")
        print(f"  bare loop epochs (s): {' '.join(f'{t:.2f}' for t in bare_t)}")
        print(f"  lightning epochs (s): {' '.join(f'{t:.2f}' for t in light_t)}")
        print(f"  samples/s bare {bare_sps:.1f} lightning {light_sps:.1f}", flush=True)
    return ratios


def main(argv: list[str] | None = None) -> int:
    ap = parser("bench.train", __doc__)
    ap.add_argument("--data", default=None, help="a dataset file (default: data/fixed.h5)")
    ap.add_argument("--epochs", type=int, default=3)
    ap.add_argument("--batches", type=int, default=0, help="per epoch; 0: the whole split")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    if args.epochs < 1 or args.batches < 0 or args.threads < 1:
        ap.error("--epochs and --threads take 1 or more, --batches 0 or more")
    torch.set_num_threads(args.threads)
    # the Trainer runs with deterministic=True (as conf/trainer/default.yaml); the bare loop too
    torch.use_deterministic_algorithms(True)
    warnings.filterwarnings("ignore")
    for name in (
        "lightning.pytorch",
        "lightning.pytorch.utilities.rank_zero",
        "lightning.fabric.utilities.seed",
    ):
        logging.getLogger(name).setLevel(logging.WARNING)  # adverts and notes are INFO lines
    with tempfile.TemporaryDirectory(prefix="bench_train_") as tmp:
        path = Path(args.data) if args.data else ROOT / "data" / "fixed.h5"
        if args.data is None and not path.is_file():
            from structure_learning.data.synthetic import write_synthetic_datasets

            path = write_synthetic_datasets(tmp, n_per_family=40, t=200)["fixed"]
            print("data/fixed.h5 not found (make dataset); a synthetic dataset instead")
        elif not path.is_file():
            return ap.fail(f"{path}: no such dataset file")
        try:
            ratios = throughput(path, args.epochs, args.batches)
        except (*INPUT_ERRORS, DataError) as err:
            return ap.fail(str(err))
    for name, ratio in zip(MODELS, ratios):
        figure(f"ratio_{name}", ratio, ".3f")
    figure("ratio", min(ratios), ".3f")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
